//! Statistics of a study's outputs over its samples.

use super::{Scope, Sym, Ty, Val};
use crate::check::Checker;
use crate::error::{codes, Error};
use crate::ir;
use crate::syntax::ast::{ArgValue, ExprKind, Span};
use crate::units;

impl Checker<'_> {
    /// `mean(x)`, `std(x)`, `quantile(x, p)`, `cvar(x, p)`, `prob(a > b)` in a study.
    pub(super) fn eval_statistic(
        &mut self,
        kind: ir::StatKind,
        fname: &crate::syntax::ast::Ident,
        args: &[crate::syntax::ast::Arg],
        span: Span,
        sc: &mut Scope,
    ) -> Option<Val> {
        use ir::StatKind as K;
        let f = kind.name();
        let want = if matches!(kind, K::Quantile | K::Cvar) {
            2
        } else {
            1
        };
        if args.len() != want || args.iter().any(|a| a.name.is_some()) {
            let usage = match kind {
                K::Quantile | K::Cvar => format!("`{f}(expression, probability)`"),
                K::Prob => "`prob(a > b)`".to_string(),
                _ => format!("`{f}(expression)`"),
            };
            self.error(
                Error::new(codes::TOO_MANY_ARGS, format!("write {usage}"), span).label(format!(
                    "{} argument{} given",
                    args.len(),
                    if args.len() == 1 { "" } else { "s" }
                )),
            );
            return None;
        }
        let mut exprs = Vec::new();
        for a in args {
            match &a.value {
                ArgValue::Expr(e) => exprs.push(e),
                ArgValue::Binder(_) => {
                    self.error(
                        Error::new(codes::BINDER, format!("`{f}` takes no binder"), a.span)
                            .label("not an expression"),
                    );
                    return None;
                }
            }
        }
        let mut p = if want == 2 {
            let n = self.eval_num(exprs[1], sc)?;
            let v = n.m.data.first().copied().unwrap_or(f64::NAN);
            if !(n.dim.is_none() && n.m.is_scalar() && v > 0.0 && v < 1.0) {
                self.error(
                    Error::new(
                        codes::VALUE,
                        "the probability must be a number between 0 and 1",
                        exprs[1].span,
                    )
                    .label("for example `5 %` or `0.05`"),
                );
                return None;
            }
            v
        } else {
            0.0
        };
        let inner = exprs[0];
        let (expr, ty) = if kind == K::Prob {
            let ExprKind::Compare(ops, cmp) = &inner.kind else {
                self.error(
                    Error::new(codes::COMPARISON, "`prob` takes a comparison", inner.span)
                        .label("for example `prob(vent.x_SO2 > 100 ppm)`"),
                );
                return None;
            };
            if cmp.len() != 1 {
                self.error(
                    Error::new(codes::COMPARISON, "`prob` takes one comparison", inner.span)
                        .label("split a chain into two `prob`s"),
                );
                return None;
            }
            let v0 = self.eval(&ops[0], sc)?;
            let l = self.lift(v0, ops[0].span)?;
            let v1 = self.eval(&ops[1], sc)?;
            let r = self.lift(v1, ops[1].span)?;
            let (op, opsp) = &cmp[0];
            if !crate::check::items::check_comparable(self, &l, &r, *opsp, ops[0].span, ops[1].span)
            {
                return None;
            }
            use crate::syntax::ast::CmpOp;
            // `p` says whether the limit itself counts (`>=`, `<=`).
            p = if matches!(op, CmpOp::Ge | CmpOp::Le) {
                1.0
            } else {
                0.0
            };
            let (a, b) = match op {
                CmpOp::Gt | CmpOp::Ge => (l.e, r.e),
                CmpOp::Lt | CmpOp::Le => (r.e, l.e),
                _ => {
                    self.error(
                        Error::new(codes::COMPARISON, "`prob` takes an inequality", *opsp)
                            .label("use `<` or `>`"),
                    );
                    return None;
                }
            };
            (
                ir::Expr::Sub {
                    lhs: Box::new(a),
                    rhs: Box::new(b),
                },
                Ty::scalar(units::Dim::NONE, false),
            )
        } else {
            let v = self.eval(inner, sc)?;
            let x = self.lift(v, inner.span)?;
            let absolute = x.ty.absolute && kind != K::Std;
            let ty = Ty::scalar(x.ty.dim, absolute);
            (x.e, ty)
        };
        let slot = match sc.fields.as_mut().and_then(|r| r.statistic(kind, expr, p)) {
            Some(Ok(slot)) => slot,
            Some(Err(why)) => {
                self.error(
                    Error::new(
                        codes::STATISTIC,
                        format!("`{f}` is taken of a per-sample quantity, not of {why}"),
                        span,
                    )
                    .label("nested statistic"),
                );
                return None;
            }
            None => {
                self.error(
                    Error::new(
                        codes::STATISTIC,
                        format!("`{f}` is a statistic over a study's samples"),
                        fname.span,
                    )
                    .label("not available here"),
                );
                return None;
            }
        };
        Some(Val::S(Sym {
            e: ir::Expr::Var { var: slot },
            ty,
        }))
    }
}
