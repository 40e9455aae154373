//! `sum` over binders: unrolled when constant, nested `Expr::Sum`s otherwise, and the limit on
//! how many terms the loops around a statement may expand to.

use super::{bx, Scope, ScopeKind, Sym, Val};
use crate::check::value::{self, Num, Value};
use crate::check::Checker;
use crate::error::{codes, Error};
use crate::ir::{self, Loop};
use crate::syntax::ast::{ArgValue, BinOp, Expr};

/// The most terms the loops and sums of a problem's statement may expand to.
pub const MAX_LOOP_TERMS: u64 = 10_000_000;

/// The number of values the binders in scope take together.
pub fn loop_terms(binders: &[(String, usize, i64, i64)]) -> u64 {
    binders.iter().fold(1u64, |acc, (_, _, lo, hi)| {
        acc.saturating_mul(u64::try_from(hi - lo + 1).unwrap_or(0).max(1))
    })
}

impl Checker<'_> {
    /// `sum(t in lo..hi, body)`, or over several binders `sum(i in 1..I, t in 1..T, body)`:
    /// unrolled when constant, an `Expr::Sum` over a new binder per index otherwise.
    pub(super) fn eval_sum_loop(
        &mut self,
        args: &[crate::syntax::ast::Arg],
        sc: &mut Scope,
    ) -> Option<Val> {
        let (last, binders) = args.split_last()?;
        let mut bs = Vec::new();
        for a in binders {
            let ArgValue::Binder(b) = &a.value else {
                self.error(
                    Error::new(
                        codes::BINDER,
                        if binders.len() == 1 {
                            "the first argument of a two-argument `sum` binds an index"
                        } else {
                            "every argument of `sum` but the last binds an index"
                        },
                        a.span,
                    )
                    .label("expected `name in lo..hi`"),
                );
                return None;
            };
            bs.push(b);
        }
        let ArgValue::Expr(body) = &last.value else {
            self.error(
                Error::new(codes::BINDER, "expected the expression to sum", last.span)
                    .label("a binder here"),
            );
            return None;
        };
        for (k, b) in bs.iter().enumerate() {
            if let Some(first) = bs[..k].iter().find(|a| a.name.name == b.name.name) {
                self.error(
                    Error::new(
                        codes::BOUND_TWICE,
                        format!("the index `{}` is bound twice", b.name.name),
                        b.name.span,
                    )
                    .label("bound again")
                    .secondary(first.name.span, "first bound here"),
                );
                return None;
            }
        }
        if sc.context == ScopeKind::Constant {
            let mut terms = 0usize;
            return Some(Val::C(Value::Num(
                self.constant_sum(&bs, body, sc, &mut terms)?
                    .unwrap_or_else(|| Num::scalar(0.0)),
            )));
        }
        self.sum_over(&bs, body, sc)
    }

    /// The most terms a constant sum may have.
    const MAX_SUM_TERMS: usize = 1_000_000;

    /// A constant sum over the binders `bs`, outermost first, unrolled; `Some(None)` when it
    /// has no terms (an empty inner range adds nothing, whatever the unit of the body).
    fn constant_sum(
        &mut self,
        bs: &[&crate::syntax::ast::Binder],
        body: &Expr,
        sc: &mut Scope,
        terms: &mut usize,
    ) -> Option<Option<Num>> {
        let Some((b, rest)) = bs.split_first() else {
            *terms += 1;
            return self.eval_num(body, sc).map(Some);
        };
        let (lo, hi) = self.eval_range(&b.domain, sc)?;
        let too_many = |this: &mut Self| {
            this.error(
                Error::new(
                    codes::SIZE_LIMIT,
                    "a constant sum over more than a million terms",
                    b.domain.span,
                )
                .label("too many terms"),
            );
        };
        if hi.saturating_sub(lo) >= Self::MAX_SUM_TERMS as i64 {
            too_many(self);
            return None;
        }
        let mut acc: Option<Num> = None;
        for i in lo..=hi {
            if *terms >= Self::MAX_SUM_TERMS {
                too_many(self);
                return None;
            }
            sc.unrolled.push((b.name.name.clone(), i));
            let v = self.constant_sum(rest, body, sc, terms);
            sc.unrolled.pop();
            let Some(v) = v? else {
                continue;
            };
            acc = Some(match acc {
                None => v,
                Some(a) => match value::binary(BinOp::Add, &a, &v) {
                    Ok(s) => s,
                    Err(e) => {
                        self.error(e.at(body.span));
                        return None;
                    }
                },
            });
        }
        Some(acc)
    }

    /// The sum of `body` over the binders `bs`, outermost first, as nested `Expr::Sum`s.
    fn sum_over(
        &mut self,
        bs: &[&crate::syntax::ast::Binder],
        body: &Expr,
        sc: &mut Scope,
    ) -> Option<Val> {
        let Some((b, rest)) = bs.split_first() else {
            return self.eval(body, sc);
        };
        let (lo, hi) = self.eval_range(&b.domain, sc)?;
        let id = self.next_binder();
        sc.binders.push((b.name.name.clone(), id, lo, hi));
        if loop_terms(&sc.binders) > MAX_LOOP_TERMS {
            sc.binders.pop();
            self.error(
                Error::new(
                    codes::SIZE_LIMIT,
                    format!(
                        "this sum, with the loops around it, has more than {} terms",
                        crate::base::fmt::fmt_count(MAX_LOOP_TERMS)
                    ),
                    b.domain.span,
                )
                .label("too many terms"),
            );
            return None;
        }
        let v = self.sum_over(rest, body, sc);
        sc.binders.pop();
        let s = self.lift(v?, body.span)?;
        Some(Val::S(Sym {
            ty: s.ty,
            e: ir::Expr::Sum {
                binder: Loop {
                    binder: id,
                    name: b.name.name.clone(),
                    lo,
                    hi,
                },
                body: bx(s.e),
            },
        }))
    }
}
