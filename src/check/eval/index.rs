//! Indexing: loop binders as affine integer index expressions, their ranges and how they
//! print, and `a[i]`, `a[i, j]` of constants and variables.

use super::{int_of, plural, Scope, Sym, Ty, Val};
use crate::check::value::{Num, Value};
use crate::check::Checker;
use crate::error::{codes, Error};
use crate::ir::{self, IndexExpr, Matrix};
use crate::syntax::ast::{Expr, ExprKind, Span};

/// Smallest and largest value of an index expression over the loops.
pub fn index_range(ix: &IndexExpr, loops: &[(String, usize, i64, i64)]) -> (i64, i64) {
    let mut lo = ix.constant;
    let mut hi = ix.constant;
    for (b, c) in &ix.terms {
        if let Some((_, _, l, h)) = loops.iter().find(|(_, id, _, _)| id == b) {
            let (x, y) = (c * l, c * h);
            lo += x.min(y);
            hi += x.max(y);
        }
    }
    (lo, hi)
}

pub fn index_str(ix: &IndexExpr, loops: &[(String, usize, i64, i64)]) -> String {
    let mut s = String::new();
    for (b, c) in &ix.terms {
        let name = loops
            .iter()
            .find(|l| l.1 == *b)
            .map_or("?", |l| l.0.as_str());
        if !s.is_empty() {
            s.push_str(if *c < 0 { " - " } else { " + " });
        } else if *c < 0 {
            s.push('-');
        }
        if c.abs() != 1 {
            s.push_str(&format!("{}*", c.abs()));
        }
        s.push_str(name);
    }
    if ix.constant != 0 || s.is_empty() {
        if s.is_empty() {
            s = ix.constant.to_string();
        } else {
            s.push_str(&format!(
                " {} {}",
                if ix.constant < 0 { "-" } else { "+" },
                ix.constant.abs()
            ));
        }
    }
    s
}

pub(super) fn ix_combine(a: &IndexExpr, b: &IndexExpr, sign: i64) -> IndexExpr {
    let mut terms = a.terms.clone();
    for (id, c) in &b.terms {
        match terms.iter_mut().find(|(i, _)| i == id) {
            Some(t) => t.1 += sign * c,
            None => terms.push((*id, sign * c)),
        }
    }
    terms.retain(|(_, c)| *c != 0);
    terms.sort();
    IndexExpr {
        constant: a.constant + sign * b.constant,
        terms,
    }
}

/// The 1-based row-major position of the element at 1-based `indices` of an array of `shape`:
/// `1 + sum (i_k - 1) * stride_k`, affine in the binders as each index is.
fn ix_flatten(indices: &[IndexExpr], shape: &[usize]) -> IndexExpr {
    let mut acc = IndexExpr {
        constant: 1,
        terms: vec![],
    };
    let mut stride = 1i64;
    for (ix, &n) in indices.iter().zip(shape).rev() {
        let one = IndexExpr {
            constant: 1,
            terms: vec![],
        };
        acc = ix_combine(&acc, &ix_scale(&ix_combine(ix, &one, -1), stride), 1);
        stride *= n as i64;
    }
    acc
}

/// "has 3 elements" for a vector, "is 2 x 3" for an array of several indices.
fn shape_words(shape: &[usize]) -> String {
    if shape.len() == 1 {
        format!("has {}", plural(shape[0], "element"))
    } else {
        let dims: Vec<String> = shape.iter().map(ToString::to_string).collect();
        format!("is {}", dims.join(" x "))
    }
}

pub(super) fn ix_scale(a: &IndexExpr, k: i64) -> IndexExpr {
    let mut terms: Vec<_> = a.terms.iter().map(|(i, c)| (*i, c * k)).collect();
    terms.retain(|(_, c)| *c != 0);
    IndexExpr {
        constant: a.constant * k,
        terms,
    }
}

/// An index value as an index expression affine in the binders: a loop index as it is, a
/// whole-number constant as a constant; anything else is handed back for the error.
fn affine_index(v: Val) -> Result<IndexExpr, Box<Val>> {
    match v {
        Val::I(ix) => Ok(ix),
        Val::C(Value::Num(n)) if int_of(&n).is_some() => Ok(IndexExpr {
            constant: int_of(&n).unwrap_or(0),
            terms: vec![],
        }),
        other => Err(Box::new(other)),
    }
}

/// A problem variable being indexed: its name, where it is declared and the extent of each
/// index.
struct Indexed {
    name: String,
    decl: Option<Span>,
    shape: Vec<usize>,
}

impl Indexed {
    /// The variable `var` of type `ty` as the scope declares it; a variable declared without
    /// indices has the shape of its type (one index for a vector, two for a matrix).
    fn of(var: usize, ty: &Ty, sc: &Scope) -> Indexed {
        let local = sc.vars.iter().find(|v| v.id == var);
        let name = local.map_or(String::new(), |v| v.name.clone());
        let decl = local.map(|v| v.span);
        let shape = match local.map(|v| v.shape.clone()) {
            Some(s) if !s.is_empty() => s,
            _ if ty.cols == 1 || ty.rows == 1 => vec![ty.rows * ty.cols],
            _ => vec![ty.rows, ty.cols],
        };
        Indexed { name, decl, shape }
    }

    /// `err` with "`x` has 3 elements" at the declaration, when the declaration is known.
    fn declared_here(&self, err: Error) -> Error {
        match self.decl {
            Some(d) => err.secondary(d, format!("`{}` {}", self.name, shape_words(&self.shape))),
            None => err,
        }
    }
}

impl Checker<'_> {
    /// `a[i]`, `a[i, j]`: an element or block of a constant, or an element of a variable.
    pub(super) fn eval_index(
        &mut self,
        base: &Expr,
        indices: &[Expr],
        span: Span,
        sc: &mut Scope,
    ) -> Option<Val> {
        sc.indexing = matches!(base.kind, ExprKind::Name(_));
        let b = self.eval(base, sc);
        sc.indexing = false;
        let b = b?;
        let mut ixs = Vec::new();
        for ix in indices {
            let v = self.eval(ix, sc)?;
            ixs.push((v, ix.span));
        }
        match b {
            Val::C(Value::Num(n))
                if ixs.len() == 1 && n.m.is_vector() && matches!(ixs[0].0, Val::I(_)) =>
            {
                // A constant vector picked by a loop index stays symbolic.
                let (Val::I(index), sp) = ixs.pop()? else {
                    return None;
                };
                self.const_vector_at_loop(n, index, sp, base.span, sc)
            }
            Val::C(Value::Num(n))
                if ixs.len() == 2 && ixs.iter().any(|(v, _)| matches!(v, Val::I(_))) =>
            {
                // A constant matrix picked by loop indices (`cost[i, t]`) stays symbolic: one
                // element of its row-major data at an index affine in the binders.
                self.const_matrix_at_loops(n, ixs, base.span, sc)
            }
            Val::C(Value::Num(n)) => self.const_block(n, &ixs, span),
            Val::S(Sym {
                e: ir::Expr::Var { var },
                ty,
            }) => self.var_element(var, &ty, ixs, span, sc),
            other => {
                let what = self.describe_val(&other);
                self.error(
                    Error::new(codes::TYPE, format!("cannot index {what}"), base.span)
                        .label("not a vector or matrix"),
                );
                None
            }
        }
    }

    /// Whether a loop index into a constant stays within its `len` elements over the loops;
    /// reports it at `sp`, with `described` at the constant, when not.
    fn const_index_fits(
        &mut self,
        index: &IndexExpr,
        sp: Span,
        len: usize,
        base_span: Span,
        described: String,
        sc: &Scope,
    ) -> bool {
        let (lo, hi) = index_range(index, &sc.binders);
        if lo < 1 || hi > len as i64 {
            let shown = index_str(index, &sc.binders);
            self.error(
                Error::new(
                    codes::INDEX_RANGE,
                    format!("index `{shown}` takes values {lo}..{hi}, outside 1..{len}"),
                    sp,
                )
                .label("out of range")
                .secondary(base_span, described)
                .note("indices start at 1"),
            );
            return false;
        }
        true
    }

    /// `v[t]` of a constant vector and a loop index: the element, symbolic in the binders.
    fn const_vector_at_loop(
        &mut self,
        n: Num,
        index: IndexExpr,
        sp: Span,
        base_span: Span,
        sc: &Scope,
    ) -> Option<Val> {
        let len = n.m.len();
        if !self.const_index_fits(&index, sp, len, base_span, plural(len, "element"), sc) {
            return None;
        }
        Some(Val::S(Sym {
            e: ir::Expr::ConstElem {
                values: n.m.data,
                index,
            },
            ty: Ty::scalar(n.dim, n.absolute),
        }))
    }

    /// `m[i, t]` of a constant matrix and at least one loop index: the element of its row-major
    /// data, symbolic in the binders.
    fn const_matrix_at_loops(
        &mut self,
        n: Num,
        ixs: Vec<(Val, Span)>,
        base_span: Span,
        sc: &Scope,
    ) -> Option<Val> {
        let shape = [n.m.rows, n.m.cols];
        let mut each = Vec::new();
        for (k, (v, sp)) in ixs.into_iter().enumerate() {
            let index = match affine_index(v) {
                Ok(ix) => ix,
                Err(other) => {
                    let what = self.describe_val(&other);
                    self.error(
                        Error::new(
                            codes::INDEX_TYPE,
                            "beside a loop index, an index into a constant must be a whole number or another loop index",
                            sp,
                        )
                        .label(what)
                        .help("a range picks a block; index its elements one at a time, e.g. with `sum`"),
                    );
                    return None;
                }
            };
            let described = format!("a {} x {} matrix", n.m.rows, n.m.cols);
            if !self.const_index_fits(&index, sp, shape[k], base_span, described, sc) {
                return None;
            }
            each.push(index);
        }
        Some(Val::S(Sym {
            e: ir::Expr::ConstElem {
                values: n.m.data,
                index: ix_flatten(&each, &shape),
            },
            ty: Ty::scalar(n.dim, n.absolute),
        }))
    }

    /// The 0-based rows or columns `start..end` that a constant index (a whole number or a
    /// range) picks along a dimension of `len` elements; reports it when out of range.
    fn const_pick(&mut self, v: &Val, sp: Span, len: usize) -> Option<(usize, usize)> {
        match v {
            Val::C(Value::Num(k)) if int_of(k).is_some() => {
                let i = int_of(k).unwrap_or(0);
                if i < 1 || i as usize > len {
                    self.error(
                        Error::new(
                            codes::INDEX_RANGE,
                            format!("index {i} is out of range 1..{len}"),
                            sp,
                        )
                        .label(format!("the dimension has {len} elements"))
                        .note("indices start at 1"),
                    );
                    return None;
                }
                Some((i as usize - 1, i as usize))
            }
            Val::C(Value::Range(lo, hi)) => {
                if *lo < 1 || *hi as usize > len || lo > hi {
                    self.error(
                        Error::new(
                            codes::INDEX_RANGE,
                            format!("range {lo}..{hi} is out of range 1..{len}"),
                            sp,
                        )
                        .label(format!("the dimension has {len} elements")),
                    );
                    return None;
                }
                Some((*lo as usize - 1, *hi as usize))
            }
            other => {
                let what = self.describe_val(other);
                self.error(
                    Error::new(
                        codes::INDEX_TYPE,
                        "indices into a constant must be constant whole numbers or ranges",
                        sp,
                    )
                    .label(what),
                );
                None
            }
        }
    }

    /// `a[2]`, `m[1..2, 3]` of a constant and constant indices: the element or block, a
    /// constant again.
    fn const_block(&mut self, n: Num, ixs: &[(Val, Span)], span: Span) -> Option<Val> {
        let (rows, cols) = n.m.shape();
        let (r0, r1, c0, c1) = match ixs.len() {
            1 if cols == 1 || rows == 1 => {
                let len = rows.max(cols);
                let (a, z) = self.const_pick(&ixs[0].0, ixs[0].1, len)?;
                if cols == 1 {
                    (a, z, 0, 1)
                } else {
                    (0, 1, a, z)
                }
            }
            2 => {
                let (a, z) = self.const_pick(&ixs[0].0, ixs[0].1, rows)?;
                let (c, d) = self.const_pick(&ixs[1].0, ixs[1].1, cols)?;
                (a, z, c, d)
            }
            k => {
                self.error(
                    Error::new(
                        codes::INDEX_COUNT,
                        format!(
                            "{} takes {} ind{}, found {k}",
                            n.shape_str(),
                            if cols == 1 || rows == 1 { 1 } else { 2 },
                            if cols == 1 || rows == 1 { "ex" } else { "ices" }
                        ),
                        span,
                    )
                    .label("wrong number of indices"),
                );
                return None;
            }
        };
        let mut data = Vec::new();
        for r in r0..r1 {
            for c in c0..c1 {
                data.push(n.m.get(r, c));
            }
        }
        Some(Val::C(Value::Num(Num {
            m: Matrix {
                rows: r1 - r0,
                cols: c1 - c0,
                data,
            },
            ..n
        })))
    }

    /// `x[i]`, `x[i, t]` of a problem variable: one element, at an index affine in the binders.
    fn var_element(
        &mut self,
        var: usize,
        ty: &Ty,
        ixs: Vec<(Val, Span)>,
        span: Span,
        sc: &Scope,
    ) -> Option<Val> {
        let target = Indexed::of(var, ty, sc);
        if ixs.len() != target.shape.len() {
            self.wrong_index_count(&target, ixs.len(), span);
            return None;
        }
        let mut each = Vec::new();
        for (k, (v, sp)) in ixs.into_iter().enumerate() {
            let index = match affine_index(v) {
                Ok(ix) => ix,
                Err(other) => {
                    let what = self.describe_val(&other);
                    self.error(
                        Error::new(
                            codes::INDEX_TYPE,
                            "a variable index must be a whole number or a loop index",
                            sp,
                        )
                        .label(what),
                    );
                    return None;
                }
            };
            if !self.var_index_fits(&target, k, &index, sp, sc) {
                return None;
            }
            each.push(index);
        }
        let index = if each.len() == 1 {
            each.pop()?
        } else {
            ix_flatten(&each, &target.shape)
        };
        Some(Val::S(Sym {
            e: ir::Expr::Elem { var, index },
            ty: Ty::scalar(ty.dim, ty.absolute),
        }))
    }

    /// Reports a variable indexed with `found` indices where it takes another number.
    fn wrong_index_count(&mut self, target: &Indexed, found: usize, span: Span) {
        let name = &target.name;
        let err = Error::new(
            codes::INDEX_COUNT,
            if target.shape.len() == 1 {
                format!("`{name}` is indexed with one index, found {found}")
            } else {
                format!(
                    "`{name}` is indexed with {} indices, found {found}",
                    target.shape.len()
                )
            },
            span,
        )
        .label("wrong number of indices");
        self.error(target.declared_here(err));
    }

    /// Whether index `k` of a variable stays within its extent over the loops; reports it at
    /// `sp` when not.
    fn var_index_fits(
        &mut self,
        target: &Indexed,
        k: usize,
        index: &IndexExpr,
        sp: Span,
        sc: &Scope,
    ) -> bool {
        let name = &target.name;
        let len = target.shape[k];
        let (lo, hi) = index_range(index, &sc.binders);
        if lo < 1 || hi > len as i64 {
            let shown = index_str(index, &sc.binders);
            let of = if target.shape.len() == 1 {
                format!("`{name}`")
            } else {
                format!("index {} of `{name}`", k + 1)
            };
            let err = Error::new(
                codes::INDEX_RANGE,
                if lo == hi {
                    format!("index {lo} is out of range 1..{len} of {of}")
                } else {
                    format!("index `{shown}` takes values {lo}..{hi}, outside 1..{len} of {of}")
                },
                sp,
            )
            .label("out of range")
            .note("indices start at 1");
            self.error(target.declared_here(err));
            return false;
        }
        true
    }
}
