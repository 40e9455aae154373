//! Expression evaluation: constants fold to [`Value`]s in SI; expressions over a block's
//! variables become typed symbolic [`ir::Expr`]s; loop binders become integer index
//! expressions. Every error is reported once, at its span, and evaluation goes on elsewhere.

mod arith;
mod builtins;
mod index;
mod literals;
mod names;
mod rules;
mod stats;
mod sums;

pub use arith::sym_binary;
pub use index::{index_range, index_str};
pub use sums::{loop_terms, MAX_LOOP_TERMS};

use super::value::{shape_str, Num, Value};
use super::Checker;
use crate::error::{codes, Error};
use crate::ir::{self, IndexExpr, Loop, Matrix};
use crate::syntax::ast::{Expr, ExprKind, Ident, Span, UnOp};
use crate::units::Dim;

/// Shape and dimension of a symbolic expression.
#[derive(Clone, Debug, PartialEq)]
pub struct Ty {
    pub rows: usize,
    pub cols: usize,
    pub dim: Dim,
    pub absolute: bool,
}

impl Ty {
    pub fn scalar(dim: Dim, absolute: bool) -> Ty {
        Ty {
            rows: 1,
            cols: 1,
            dim,
            absolute,
        }
    }
    pub fn shape(&self) -> (usize, usize) {
        (self.rows, self.cols)
    }
}

#[derive(Clone, Debug, PartialEq)]
pub struct Sym {
    pub e: ir::Expr,
    pub ty: Ty,
}

#[derive(Clone, Debug, PartialEq)]
pub enum Val {
    C(Value),
    S(Sym),
    /// An integer expression in loop binders.
    I(IndexExpr),
}

/// A variable a block declares, visible by name in its expressions.
#[derive(Clone, Debug)]
pub struct LocalVar {
    pub name: String,
    pub ty: Ty,
    pub span: Span,
    pub id: usize,
    /// The extent of each index of a problem variable (`p[i in 1..2, t in 1..3]`: `[2, 3]`);
    /// empty where `ty` says all (scalars, vectors).
    pub shape: Vec<usize>,
}

/// Resolves `base.field` paths (flowsheet streams and blocks) to symbolic variables.
pub trait FieldResolver {
    /// `None` when `base` is not a name this resolver knows.
    fn field(&mut self, base: &Ident, field: &Ident) -> Option<Result<Sym, Error>>;
    /// A longer path, `F1.H.duty`: the names before the last and the last. `None` when the
    /// resolver does not know it.
    fn path(&mut self, _path: &[&Ident]) -> Option<Result<Sym, Error>> {
        None
    }
    fn names(&self) -> Vec<String>;
    /// A name the resolver itself defines (a flowsheet's own parameter), as a symbol.
    fn local(&mut self, _id: &Ident) -> Option<Sym> {
        None
    }
    /// The variable standing for global parameter `name`, for resolvers that keep parameters
    /// symbolic; `None` folds it like a constant.
    fn param_slot(&mut self, _name: &str) -> Option<usize> {
        None
    }
    /// Registers a statistic over a study's samples and gives its slot; `None` where
    /// statistics cannot appear, an error message where this one cannot.
    fn statistic(
        &mut self,
        _kind: ir::StatKind,
        _expr: ir::Expr,
        _p: f64,
    ) -> Option<Result<usize, &'static str>> {
        None
    }
}

/// Everything an expression may refer to besides the global items.
#[derive(Default)]
pub struct Scope<'a> {
    pub vars: Vec<LocalVar>,
    /// Binders in scope, innermost last: (name, id, lo, hi).
    pub binders: Vec<(String, usize, i64, i64)>,
    /// Concrete binder values when a constant `sum` is unrolled.
    pub unrolled: Vec<(String, i64)>,
    pub fields: Option<&'a mut dyn FieldResolver>,
    /// What kind of item the expression belongs to: whether variables may appear, and
    /// whether statistics of study outputs may.
    pub context: ScopeKind,
    /// Set while the base of an index expression is evaluated: a variable of more than two
    /// indices may appear only there.
    pub indexing: bool,
}

/// The item an expression is checked in. A constant expression (a `param`, a bound, a
/// dimension) may name no variable; the others name their own.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum ScopeKind {
    #[default]
    Constant,
    Problem,
    Plant,
    Flowsheet,
    /// A study: its expressions may also take statistics (`mean`, `quantile`, ...) of outputs.
    Study,
}

impl Scope<'_> {
    pub fn loops(&self) -> Vec<Loop> {
        self.binders
            .iter()
            .map(|(n, id, lo, hi)| Loop {
                binder: *id,
                name: n.clone(),
                lo: *lo,
                hi: *hi,
            })
            .collect()
    }
}

fn int_of(n: &Num) -> Option<i64> {
    (n.m.is_scalar() && n.dim.is_none() && n.m.data[0].fract() == 0.0 && n.m.data[0].abs() < 1e12)
        .then(|| n.m.data[0] as i64)
}

pub use crate::base::fmt::plural;

fn bx(e: ir::Expr) -> Box<ir::Expr> {
    Box::new(e)
}

impl Checker<'_> {
    /// Evaluates an expression; `None` means an error has been reported.
    pub fn eval(&mut self, e: &Expr, sc: &mut Scope) -> Option<Val> {
        match &e.kind {
            ExprKind::Number { value, unit } => self.eval_number(*value, unit.as_ref(), e.span),
            ExprKind::Str(s) => Some(Val::C(Value::Str(s.clone()))),
            ExprKind::Bool(b) => Some(Val::C(Value::Bool(*b))),
            ExprKind::Name(id) => self.eval_name(id, sc),
            ExprKind::Matrix(rows) => self.eval_matrix(rows, e.span, sc),
            ExprKind::Record(fields) => self.eval_record(fields, sc),
            ExprKind::Unary(UnOp::Neg, a) if matches!(a.kind, ExprKind::Number { .. }) => {
                // `-40 degC` is a negative reading on the scale, not the negation of 40 degC.
                let ExprKind::Number { value, unit } = &a.kind else {
                    return None;
                };
                let neg = Expr {
                    kind: ExprKind::Number {
                        value: -value,
                        unit: unit.clone(),
                    },
                    span: e.span,
                };
                self.eval(&neg, sc)
            }
            ExprKind::Unary(op, a) => self.eval_unary_op(*op, a, e.span, sc),
            ExprKind::Binary(op, a, b) => self.eval_binary(*op, a, b, e.span, sc),
            ExprKind::Compare(..) => {
                self.error(
                    Error::new(codes::COMPARISON, "a comparison is not a value", e.span)
                        .label("comparisons can only be constraints or bounds"),
                );
                None
            }
            ExprKind::Range(lo, hi) => {
                let l = self.eval_int(lo, sc);
                let h = self.eval_int(hi, sc);
                Some(Val::C(Value::Range(l?, h?)))
            }
            ExprKind::PlusMinus(c, h) => self.eval_interval(c.as_deref(), h, e.span, sc),
            ExprKind::Call { callee, args } => {
                let v = self.eval_call(callee, args, e.span, sc)?;
                self.affine_call(&v, e.span)?;
                Some(v)
            }
            ExprKind::Index { base, indices } => self.eval_index(base, indices, e.span, sc),
            ExprKind::Field { base, name } => self.eval_field(base, name, e.span, sc),
            ExprKind::Transpose(a) => self.eval_transpose(a, e.span, sc),
        }
    }

    pub fn describe_val(&self, v: &Val) -> String {
        match v {
            Val::C(c) => c.describe(),
            Val::S(s) => format!(
                "an expression ({} in {})",
                shape_str(s.ty.rows, s.ty.cols),
                s.ty.dim
            ),
            Val::I(_) => "a loop index".into(),
        }
    }

    /// Evaluates to a constant, reporting symbolic values as errors.
    pub fn eval_const(&mut self, e: &Expr, sc: &mut Scope) -> Option<Value> {
        match self.eval(e, sc)? {
            Val::C(v) => Some(v),
            other => {
                let what = self.describe_val(&other);
                self.error(
                    Error::new(codes::NOT_CONSTANT, "expected a constant", e.span)
                        .label(format!("this is {what}")),
                );
                None
            }
        }
    }

    pub fn eval_num(&mut self, e: &Expr, sc: &mut Scope) -> Option<Num> {
        match self.eval_const(e, sc)? {
            Value::Num(n) => Some(n),
            other => {
                self.error(
                    Error::new(codes::TYPE, "expected a number", e.span)
                        .label(format!("found {}", other.describe())),
                );
                None
            }
        }
    }

    pub fn eval_int(&mut self, e: &Expr, sc: &mut Scope) -> Option<i64> {
        let n = self.eval_num(e, sc)?;
        match int_of(&n) {
            Some(i) => Some(i),
            None => {
                self.error(
                    Error::new(codes::TYPE, "expected a whole number", e.span).label(format!(
                        "found {} in {}",
                        if n.m.is_scalar() {
                            format!("{}", n.m.data[0])
                        } else {
                            n.shape_str()
                        },
                        n.dim
                    )),
                );
                None
            }
        }
    }

    pub fn lift(&mut self, v: Val, span: Span) -> Option<Sym> {
        match v {
            Val::S(s) => Some(s),
            Val::C(Value::Num(n)) => Some(Sym {
                ty: Ty {
                    rows: n.m.rows,
                    cols: n.m.cols,
                    dim: n.dim,
                    absolute: n.absolute,
                },
                e: ir::Expr::Const { value: n.m },
            }),
            Val::I(ix) => {
                let mut e = ir::Expr::Const {
                    value: Matrix::scalar(ix.constant as f64),
                };
                for (b, c) in &ix.terms {
                    let term = ir::Expr::Mul {
                        lhs: bx(ir::Expr::Const {
                            value: Matrix::scalar(*c as f64),
                        }),
                        rhs: bx(ir::Expr::Binder { binder: *b }),
                    };
                    e = ir::Expr::Add {
                        lhs: bx(e),
                        rhs: bx(term),
                    };
                }
                Some(Sym {
                    e,
                    ty: Ty::scalar(Dim::NONE, false),
                })
            }
            Val::C(other) => {
                self.error(
                    Error::new(codes::TYPE, "expected a number", span)
                        .label(format!("found {}", other.describe())),
                );
                None
            }
        }
    }

    pub fn eval_range(&mut self, e: &Expr, sc: &mut Scope) -> Option<(i64, i64)> {
        match self.eval_const(e, sc)? {
            Value::Range(lo, hi) => Some((lo, hi)),
            other => {
                self.error(
                    Error::new(codes::INDEX_TYPE, "expected a range `lo..hi`", e.span)
                        .label(format!("found {}", other.describe())),
                );
                None
            }
        }
    }
}
