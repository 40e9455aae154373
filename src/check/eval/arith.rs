//! Arithmetic: binary operators on constants, loop indices and symbolic expressions.

use super::index::{ix_combine, ix_scale};
use super::{bx, int_of, Scope, Sym, Ty, Val};
use crate::check::value::{self, shape_str, Num, Value};
use crate::check::Checker;
use crate::error::{codes, Error, OpError};
use crate::ir::{self, IndexExpr, Matrix};
use crate::syntax::ast::{BinOp, Expr, Span, UnOp};
use crate::units::Dim;

impl Checker<'_> {
    /// `-a` and `!a`.
    pub(super) fn eval_unary_op(
        &mut self,
        op: UnOp,
        a: &Expr,
        span: Span,
        sc: &mut Scope,
    ) -> Option<Val> {
        let v = self.eval(a, sc)?;
        match (op, v) {
            (UnOp::Neg, Val::C(Value::Num(n))) => {
                if n.absolute {
                    self.error(
                        Error::new(
                            codes::TEMPERATURE,
                            "cannot negate an absolute temperature",
                            span,
                        )
                        .label("an absolute temperature")
                        .help("write a difference with `delta_K` or `delta_degC`"),
                    );
                    return None;
                }
                Some(Val::C(Value::Num(Num {
                    m: Matrix {
                        data: n.m.data.iter().map(|x| -x).collect(),
                        ..n.m
                    },
                    ..n
                })))
            }
            (UnOp::Neg, Val::S(s)) => Some(Val::S(Sym {
                e: ir::Expr::Neg { arg: bx(s.e) },
                ty: s.ty,
            })),
            (UnOp::Neg, Val::I(ix)) => Some(Val::I(ix_scale(&ix, -1))),
            (UnOp::Not, Val::C(Value::Bool(b))) => Some(Val::C(Value::Bool(!b))),
            (_, v) => {
                let what = self.describe_val(&v);
                self.error(
                    Error::new(
                        codes::TYPE,
                        format!(
                            "cannot apply `{}` to {what}",
                            if op == UnOp::Neg { "-" } else { "!" }
                        ),
                        span,
                    )
                    .label(what),
                );
                None
            }
        }
    }

    /// `a op b`: both operands evaluated (the divisor marked as such), then the rules on
    /// temperatures and affinity, then the arithmetic.
    pub(super) fn eval_binary(
        &mut self,
        op: BinOp,
        a: &Expr,
        b: &Expr,
        span: Span,
        sc: &mut Scope,
    ) -> Option<Val> {
        let va = self.eval(a, sc);
        // A product in a divisor (`E / (R T)`) is not a sensible heat.
        let divisor = matches!(op, BinOp::Div | BinOp::ElemDiv);
        self.in_divisor += usize::from(divisor);
        let vb = self.eval(b, sc);
        self.in_divisor -= usize::from(divisor);
        let (va, vb) = (va?, vb?);
        let locals: Vec<String> = sc
            .vars
            .iter()
            .map(|v| v.name.clone())
            .chain(sc.binders.iter().map(|b| b.0.clone()))
            .chain(sc.unrolled.iter().map(|u| u.0.clone()))
            .collect();
        self.temperature_in_product(op, (a, &va), (b, &vb), &locals)?;
        self.affine_in_problem(op, (a, &va), (b, &vb), span)?;
        self.binary(op, va, vb, span, a.span, b.span)
    }

    /// `a'`: the transpose of a constant or symbolic matrix.
    pub(super) fn eval_transpose(&mut self, a: &Expr, span: Span, sc: &mut Scope) -> Option<Val> {
        match self.eval(a, sc)? {
            Val::C(Value::Num(n)) => Some(Val::C(Value::Num(Num {
                m: value::transpose(&n.m),
                ..n
            }))),
            Val::S(s) => Some(Val::S(Sym {
                ty: Ty {
                    rows: s.ty.cols,
                    cols: s.ty.rows,
                    ..s.ty
                },
                e: ir::Expr::Call {
                    func: ir::Func::Transpose,
                    args: vec![s.e],
                },
            })),
            v => {
                let what = self.describe_val(&v);
                self.error(
                    Error::new(codes::TYPE, format!("cannot transpose {what}"), span).label(what),
                );
                None
            }
        }
    }

    pub(super) fn binary(
        &mut self,
        op: BinOp,
        a: Val,
        b: Val,
        span: Span,
        sa: Span,
        sb: Span,
    ) -> Option<Val> {
        // Dimension and shape errors point at the right operand and label both sides.
        let side = |v: &Val| -> Option<(String, Dim)> {
            match v {
                Val::C(Value::Num(n)) => Some((n.shape_str(), n.dim)),
                Val::S(s) => Some((shape_str(s.ty.rows, s.ty.cols), s.ty.dim)),
                Val::I(_) => Some(("a scalar".into(), Dim::NONE)),
                Val::C(_) => None,
            }
        };
        let (la, lb) = (side(&a), side(&b));
        let place = |e: OpError| {
            let code = e.code;
            match (&la, &lb) {
                (Some((sha, da)), Some((shb, db)))
                    if code == codes::DIMENSION || code == codes::SHAPE =>
                {
                    let (l, r) = if code == codes::DIMENSION {
                        (format!("in {da}"), format!("in {db}"))
                    } else {
                        (sha.clone(), shb.clone())
                    };
                    Error {
                        severity: crate::error::Severity::Error,
                        code,
                        message: e.message,
                        span: sb,
                        label: r,
                        secondary: vec![(sa, l)],
                        notes: vec![],
                        help: e.help,
                    }
                }
                _ => e.at(span),
            }
        };
        match (a, b) {
            (Val::C(Value::Num(x)), Val::C(Value::Num(y))) => match value::binary(op, &x, &y) {
                Ok(n) if n.m.data.iter().any(|v| !v.is_finite()) => {
                    self.error(
                        Error::new(
                            codes::NOT_FINITE,
                            format!(
                                "`{}` gives a result that is not a finite number",
                                op.symbol()
                            ),
                            span,
                        )
                        .label("division by zero or overflow"),
                    );
                    None
                }
                Ok(n) => Some(Val::C(Value::Num(n))),
                Err(e) => {
                    self.error(place(e));
                    None
                }
            },
            (Val::I(x), Val::I(y)) if matches!(op, BinOp::Add | BinOp::Sub) => Some(Val::I(
                ix_combine(&x, &y, if op == BinOp::Add { 1 } else { -1 }),
            )),
            (Val::I(x), Val::C(Value::Num(n)))
                if int_of(&n).is_some() && matches!(op, BinOp::Add | BinOp::Sub | BinOp::Mul) =>
            {
                let k = int_of(&n).unwrap_or(0);
                let konst = IndexExpr {
                    constant: k,
                    terms: vec![],
                };
                Some(Val::I(match op {
                    BinOp::Add => ix_combine(&x, &konst, 1),
                    BinOp::Sub => ix_combine(&x, &konst, -1),
                    _ => ix_scale(&x, k),
                }))
            }
            (Val::C(Value::Num(n)), Val::I(x))
                if int_of(&n).is_some() && matches!(op, BinOp::Add | BinOp::Sub | BinOp::Mul) =>
            {
                let k = int_of(&n).unwrap_or(0);
                let konst = IndexExpr {
                    constant: k,
                    terms: vec![],
                };
                Some(Val::I(match op {
                    BinOp::Add => ix_combine(&konst, &x, 1),
                    BinOp::Sub => ix_combine(&konst, &x, -1),
                    _ => ix_scale(&x, k),
                }))
            }
            (Val::C(other), _) | (_, Val::C(other)) if !matches!(other, Value::Num(_)) => {
                self.error(
                    Error::new(
                        codes::TYPE,
                        format!("cannot use {} in arithmetic", other.describe()),
                        span,
                    )
                    .label(format!("`{}` needs numbers", op.symbol())),
                );
                None
            }
            (a, b) => {
                let x = self.lift(a, sa)?;
                let y = self.lift(b, sb)?;
                match sym_binary(op, x, y) {
                    Ok(s) => Some(Val::S(s)),
                    Err(e) => {
                        self.error(place(e));
                        None
                    }
                }
            }
        }
    }
}

/// Arithmetic on symbolic expressions: the same shape, dimension and temperature rules as for
/// constants.
pub fn sym_binary(op: BinOp, a: Sym, b: Sym) -> Result<Sym, OpError> {
    let (ta, tb) = (&a.ty, &b.ty);
    let ty = match op {
        BinOp::Add | BinOp::Sub => {
            if ta.dim != tb.dim {
                return Err(OpError::new(
                    codes::DIMENSION,
                    format!(
                        "cannot {} quantities in {} and {}",
                        if op == BinOp::Add { "add" } else { "subtract" },
                        ta.dim,
                        tb.dim
                    ),
                    format!("{} and {}", ta.dim, tb.dim),
                ));
            }
            let absolute = value::temperature_sum(op, ta.absolute, tb.absolute)?;
            let (r, c) = value::broadcast(
                ta.shape(),
                tb.shape(),
                if op == BinOp::Add { "add" } else { "subtract" },
            )?;
            Ty {
                rows: r,
                cols: c,
                dim: ta.dim,
                absolute,
            }
        }
        BinOp::Mul => {
            let (r, c) = value::product_shape(ta.shape(), tb.shape())?;
            Ty {
                rows: r,
                cols: c,
                dim: ta.dim.mul(&tb.dim),
                absolute: false,
            }
        }
        BinOp::ElemMul | BinOp::ElemDiv => {
            let (r, c) = value::broadcast(ta.shape(), tb.shape(), "combine element-wise")?;
            let dim = if op == BinOp::ElemMul {
                ta.dim.mul(&tb.dim)
            } else {
                ta.dim.div(&tb.dim)
            };
            Ty {
                rows: r,
                cols: c,
                dim,
                absolute: false,
            }
        }
        BinOp::Div => {
            if tb.shape() != (1, 1) {
                return Err(OpError::new(
                    codes::SHAPE,
                    format!("cannot divide by {}", shape_str(tb.rows, tb.cols)),
                    "the divisor must be a scalar",
                ));
            }
            Ty {
                rows: ta.rows,
                cols: ta.cols,
                dim: ta.dim.div(&tb.dim),
                absolute: false,
            }
        }
        BinOp::Pow => {
            let ir::Expr::Const { value } = &b.e else {
                return Err(OpError::new(
                    codes::EXPONENT,
                    "an exponent must be a constant",
                    "this exponent depends on a variable",
                ));
            };
            if !tb.dim.is_none() || !value.is_scalar() {
                return Err(OpError::new(
                    codes::EXPONENT,
                    "an exponent must be a dimensionless scalar",
                    format!("found {} in {}", shape_str(tb.rows, tb.cols), tb.dim),
                ));
            }
            if ta.shape() != (1, 1) {
                return Err(OpError::new(
                    codes::SHAPE,
                    format!("cannot raise {} to a power", shape_str(ta.rows, ta.cols)),
                    "`^` takes a scalar base",
                ));
            }
            let e = value.data[0];
            let dim = value::pow_dim(&ta.dim, e)?;
            return Ok(Sym {
                e: ir::Expr::Pow {
                    base: bx(a.e),
                    exp: e,
                },
                ty: Ty::scalar(dim, false),
            });
        }
    };
    let (l, r) = (bx(a.e), bx(b.e));
    let e = match op {
        BinOp::Add => ir::Expr::Add { lhs: l, rhs: r },
        BinOp::Sub => ir::Expr::Sub { lhs: l, rhs: r },
        BinOp::Mul => ir::Expr::Mul { lhs: l, rhs: r },
        BinOp::ElemMul => ir::Expr::ElemMul { lhs: l, rhs: r },
        BinOp::ElemDiv => ir::Expr::ElemDiv { lhs: l, rhs: r },
        BinOp::Div => ir::Expr::Div { lhs: l, rhs: r },
        BinOp::Pow => {
            return Err(OpError::new(
                codes::EXPONENT,
                "an exponent must be a constant",
                "this power cannot be formed",
            ))
        }
    };
    Ok(Sym { e, ty })
}
