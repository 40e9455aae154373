//! Calls of the built-in functions (`eye`, `zeros`, `sqrt`, `min`, `len`, ...).

use super::{int_of, Scope, ScopeKind, Sym, Ty, Val};
use crate::check::value::{self, Num, Value};
use crate::check::Checker;
use crate::error::{codes, Error};
use crate::ir::{self, Matrix};
use crate::syntax::ast::{Arg, ArgValue, Expr, ExprKind, Span};
use crate::units::{self, Dim};

/// A built-in function, by the name it is called with.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Builtin {
    Eye,
    Zeros,
    Ones,
    Diag,
    Sqrt,
    Exp,
    Log,
    Abs,
    Sum,
    Min,
    Max,
    Len,
}

impl Builtin {
    /// Every built-in, in the order "did you mean" suggestions weigh them.
    pub const ALL: [Builtin; 12] = [
        Builtin::Eye,
        Builtin::Zeros,
        Builtin::Ones,
        Builtin::Diag,
        Builtin::Sqrt,
        Builtin::Exp,
        Builtin::Log,
        Builtin::Abs,
        Builtin::Sum,
        Builtin::Min,
        Builtin::Max,
        Builtin::Len,
    ];

    /// The built-in called `name`, if there is one.
    pub fn from_name(name: &str) -> Option<Builtin> {
        Builtin::ALL.into_iter().find(|b| b.name() == name)
    }

    /// The name the built-in is called with.
    pub fn name(self) -> &'static str {
        match self {
            Builtin::Eye => "eye",
            Builtin::Zeros => "zeros",
            Builtin::Ones => "ones",
            Builtin::Diag => "diag",
            Builtin::Sqrt => "sqrt",
            Builtin::Exp => "exp",
            Builtin::Log => "log",
            Builtin::Abs => "abs",
            Builtin::Sum => "sum",
            Builtin::Min => "min",
            Builtin::Max => "max",
            Builtin::Len => "len",
        }
    }

    /// The names of every built-in, for "did you mean" suggestions.
    pub fn names() -> impl Iterator<Item = &'static str> {
        Builtin::ALL.into_iter().map(Builtin::name)
    }
}

impl Checker<'_> {
    pub(super) fn eval_call(
        &mut self,
        callee: &Expr,
        args: &[Arg],
        span: Span,
        sc: &mut Scope,
    ) -> Option<Val> {
        let ExprKind::Name(fname) = &callee.kind else {
            self.error(
                Error::new(
                    codes::NOT_CALLABLE,
                    "only named functions can be called",
                    callee.span,
                )
                .label("not a function name"),
            );
            return None;
        };
        let f = fname.name.as_str();
        if let Some(kind) = ir::StatKind::from_name(f) {
            if sc.context == ScopeKind::Study {
                return self.eval_statistic(kind, fname, args, span, sc);
            }
        }
        let Some(builtin) = Builtin::from_name(f) else {
            return self.unknown_function(f, callee, sc);
        };
        if let Some(a) = args.iter().find(|a| a.name.is_some()) {
            let n = a.name.as_ref().map_or("", |n| n.name.as_str());
            self.error(
                Error::new(
                    codes::UNKNOWN_ARG,
                    format!("`{f}` takes no named arguments"),
                    a.span,
                )
                .label(format!("`{n}:` is not a parameter of `{f}`")),
            );
            return None;
        }
        // `sum(t in 1..T, body)`
        if builtin == Builtin::Sum
            && (args.len() == 2 || (args.len() > 2 && matches!(args[0].value, ArgValue::Binder(_))))
        {
            return self.eval_sum_loop(args, sc);
        }
        let vals = self.call_args(builtin, args, sc)?;
        let (lo, hi) = match builtin {
            Builtin::Zeros | Builtin::Ones => (1, 2),
            Builtin::Min | Builtin::Max => (2, 2),
            Builtin::Eye
            | Builtin::Diag
            | Builtin::Len
            | Builtin::Sum
            | Builtin::Sqrt
            | Builtin::Exp
            | Builtin::Log
            | Builtin::Abs => (1, 1),
        };
        if !self.arity(builtin, vals.len(), lo, hi, span) {
            return None;
        }
        match builtin {
            Builtin::Eye => self.eval_eye(&vals, span),
            Builtin::Zeros | Builtin::Ones => self.eval_filled(builtin, &vals, span),
            Builtin::Diag => self.eval_diag(&vals, span),
            Builtin::Len => self.eval_len(&vals),
            Builtin::Sum => self.eval_sum(vals),
            Builtin::Min | Builtin::Max => self.eval_min_max(builtin, vals, span),
            Builtin::Sqrt | Builtin::Exp | Builtin::Log | Builtin::Abs => {
                self.eval_unary(builtin, vals, span)
            }
        }
    }

    /// The values of a built-in's arguments, each with its span; a binder among them is an
    /// error.
    fn call_args(&mut self, f: Builtin, args: &[Arg], sc: &mut Scope) -> Option<Vec<(Val, Span)>> {
        let f = f.name();
        let mut vals = Vec::new();
        for a in args {
            match &a.value {
                ArgValue::Expr(e) => vals.push((self.eval(e, sc)?, e.span)),
                ArgValue::Binder(b) => {
                    self.error(
                        Error::new(
                            codes::BINDER,
                            format!("`{f}` does not bind an index"),
                            b.name.span,
                        )
                        .label("unexpected binder"),
                    );
                    return None;
                }
            }
        }
        Some(vals)
    }

    /// Whether `given` arguments are between `lo` and `hi` for built-in `f`; reports it when not.
    fn arity(&mut self, f: Builtin, given: usize, lo: usize, hi: usize, span: Span) -> bool {
        let f = f.name();
        if given < lo || given > hi {
            let want = if lo == hi {
                format!("{lo}")
            } else {
                format!("{lo} to {hi}")
            };
            self.error(
                Error::new(
                    codes::TOO_MANY_ARGS,
                    format!(
                        "`{f}` takes {want} argument{}, found {}",
                        if hi == 1 { "" } else { "s" },
                        given
                    ),
                    span,
                )
                .label(format!("{given} given")),
            );
            return false;
        }
        true
    }

    /// A size argument of `eye`, `zeros` or `ones`: a whole number from 0 to 100000.
    fn size_arg(&mut self, f: Builtin, v: &Val, sp: Span) -> Option<usize> {
        let f = f.name();
        match v {
            Val::C(Value::Num(n)) => match int_of(n) {
                Some(i) if (0..=100_000).contains(&i) => Some(i as usize),
                _ => {
                    self.error(
                        Error::new(
                            codes::SIZE_LIMIT,
                            format!("`{f}` needs a size between 0 and 100000"),
                            sp,
                        )
                        .label("not a valid size"),
                    );
                    None
                }
            },
            other => {
                let what = self.describe_val(other);
                self.error(Error::new(codes::TYPE, format!("`{f}` needs a size"), sp).label(what));
                None
            }
        }
    }

    /// Reports a matrix of more than ten million elements at `span`; `None` then.
    fn matrix_fits(&mut self, elements: usize, span: Span) -> Option<()> {
        if elements > crate::check::MAX_MATRIX_ELEMENTS {
            self.error(
                Error::new(codes::SIZE_LIMIT, "matrix too large", span)
                    .label("more than ten million elements"),
            );
            return None;
        }
        Some(())
    }

    /// `eye(n)`: the identity matrix.
    fn eval_eye(&mut self, vals: &[(Val, Span)], span: Span) -> Option<Val> {
        let n = self.size_arg(Builtin::Eye, &vals[0].0, vals[0].1)?;
        self.matrix_fits(n.saturating_mul(n), span)?;
        Some(Val::C(Value::Num(Num::plain(Matrix::identity(n)))))
    }

    /// `zeros(r)`, `zeros(r, c)`, `ones(r)`, `ones(r, c)`: a matrix filled with one value.
    fn eval_filled(&mut self, f: Builtin, vals: &[(Val, Span)], span: Span) -> Option<Val> {
        let r = self.size_arg(f, &vals[0].0, vals[0].1)?;
        let c = if vals.len() > 1 {
            self.size_arg(f, &vals[1].0, vals[1].1)?
        } else {
            1
        };
        self.matrix_fits(r.saturating_mul(c), span)?;
        Some(Val::C(Value::Num(Num::plain(Matrix::filled(
            r,
            c,
            if f == Builtin::Ones { 1.0 } else { 0.0 },
        )))))
    }

    /// `diag(v)`: the square matrix with a constant vector on its diagonal.
    fn eval_diag(&mut self, vals: &[(Val, Span)], span: Span) -> Option<Val> {
        match &vals[0].0 {
            Val::C(Value::Num(n)) if n.m.is_vector() => {
                let k = n.m.len();
                self.matrix_fits(k.saturating_mul(k), span)?;
                let mut m = Matrix::filled(k, k, 0.0);
                for i in 0..k {
                    m.data[i * k + i] = n.m.data[i];
                }
                Some(Val::C(Value::Num(Num { m, ..n.clone() })))
            }
            other => {
                let what = self.describe_val(other);
                self.error(
                    Error::new(codes::TYPE, "`diag` takes a constant vector", vals[0].1)
                        .label(what),
                );
                None
            }
        }
    }

    /// `len(v)`: the number of elements of a vector or matrix, or of values in a range.
    fn eval_len(&mut self, vals: &[(Val, Span)]) -> Option<Val> {
        match &vals[0].0 {
            Val::C(Value::Num(n)) => Some(Val::C(Value::Num(Num::scalar(n.m.len() as f64)))),
            Val::C(Value::Range(lo, hi)) => {
                Some(Val::C(Value::Num(Num::scalar((hi - lo + 1).max(0) as f64))))
            }
            Val::S(s) => Some(Val::C(Value::Num(Num::scalar(
                (s.ty.rows * s.ty.cols) as f64,
            )))),
            other => {
                let what = self.describe_val(other);
                self.error(
                    Error::new(codes::TYPE, "`len` takes a vector or a range", vals[0].1)
                        .label(what),
                );
                None
            }
        }
    }

    /// `sum(v)` of one argument: the sum of its elements.
    fn eval_sum(&mut self, mut vals: Vec<(Val, Span)>) -> Option<Val> {
        let (v, sp) = vals.pop()?;
        match v {
            Val::C(Value::Num(n)) => Some(Val::C(Value::Num(Num {
                m: Matrix::scalar(n.m.data.iter().sum()),
                ..n
            }))),
            Val::S(s) => Some(Val::S(Sym {
                ty: Ty::scalar(s.ty.dim, s.ty.absolute),
                e: ir::Expr::Call {
                    func: ir::Func::Sum,
                    args: vec![s.e],
                },
            })),
            other => {
                let what = self.describe_val(&other);
                self.error(Error::new(codes::TYPE, "`sum` takes a vector", sp).label(what));
                None
            }
        }
    }

    /// Reports a call of something that is not a built-in function (a constructor, a variable, an
    /// unknown name with a suggestion).
    fn unknown_function(&mut self, f: &str, callee: &Expr, sc: &Scope) -> Option<Val> {
        if let Some(kind) = crate::check::constructor_kind(f) {
            self.error(
                Error::new(
                    codes::NOT_CALLABLE,
                    format!("`{f}` builds {kind} and can only be the value of a declaration"),
                    callee.span,
                )
                .label("not a value")
                .help(format!(
                    "declare it on its own, e.g. `{} name = {f}(...)`",
                    kind.split_whitespace().last().unwrap_or("item")
                )),
            );
            return None;
        }
        if self.global_kind(f).is_some() || sc.vars.iter().any(|v| v.name == f) {
            self.error(
                Error::new(
                    codes::NOT_CALLABLE,
                    format!("`{f}` is not a function"),
                    callee.span,
                )
                .label("cannot be called"),
            );
            return None;
        }
        let hint = crate::base::suggest::closest(f, Builtin::names())
            .map(|s| format!("did you mean `{s}`?"));
        self.error(
            Error::new(
                codes::UNKNOWN_CONSTRUCTOR,
                format!("cannot find function `{f}`"),
                callee.span,
            )
            .label("unknown function")
            .help_opt(hint),
        );
        None
    }

    /// `min` and `max` of two arguments in the same unit, element by element.
    fn eval_min_max(
        &mut self,
        which: Builtin,
        mut vals: Vec<(Val, Span)>,
        span: Span,
    ) -> Option<Val> {
        let (f, min) = (which.name(), which == Builtin::Min);
        let (b, sb) = vals.pop()?;
        let (a, sa) = vals.pop()?;
        match (a, b) {
            (Val::C(Value::Num(x)), Val::C(Value::Num(y))) => {
                if x.dim != y.dim {
                    self.error(
                        Error::new(
                            codes::DIMENSION,
                            format!("cannot compare quantities in {} and {}", x.dim, y.dim),
                            span,
                        )
                        .label(format!("`{f}` of different dimensions")),
                    );
                    return None;
                }
                match value::broadcast(x.m.shape(), y.m.shape(), "compare") {
                    Ok(shape) => {
                        let at = |m: &Matrix, i: usize| {
                            if m.is_scalar() {
                                m.data[0]
                            } else {
                                m.data[i]
                            }
                        };
                        let data = (0..shape.0 * shape.1)
                            .map(|i| {
                                if min {
                                    at(&x.m, i).min(at(&y.m, i))
                                } else {
                                    at(&x.m, i).max(at(&y.m, i))
                                }
                            })
                            .collect();
                        Some(Val::C(Value::Num(Num {
                            m: Matrix {
                                rows: shape.0,
                                cols: shape.1,
                                data,
                            },
                            dim: x.dim,
                            absolute: x.absolute,
                        })))
                    }
                    Err(e) => {
                        self.error(e.at(span));
                        None
                    }
                }
            }
            (a, b) => {
                let x = self.lift(a, sa)?;
                let y = self.lift(b, sb)?;
                if x.ty.dim != y.ty.dim {
                    self.error(
                        Error::new(
                            codes::DIMENSION,
                            format!("cannot compare quantities in {} and {}", x.ty.dim, y.ty.dim),
                            span,
                        )
                        .label(format!("`{f}` of different dimensions")),
                    );
                    return None;
                }
                Some(Val::S(Sym {
                    ty: x.ty.clone(),
                    e: ir::Expr::Call {
                        func: if min { ir::Func::Min } else { ir::Func::Max },
                        args: vec![x.e, y.e],
                    },
                }))
            }
        }
    }

    /// `sqrt`, `exp`, `log` and `abs` of one argument: element by element, with the dimension
    /// rules of each (a square root halves the exponents; the others need a dimensionless number).
    fn eval_unary(
        &mut self,
        which: Builtin,
        mut vals: Vec<(Val, Span)>,
        span: Span,
    ) -> Option<Val> {
        let f = which.name();
        let (v, sp) = vals.pop()?;
        let v = match v {
            Val::I(_) => Val::S(self.lift(v, sp)?),
            v => v,
        };
        let (dim, absolute, shape) = match &v {
            Val::C(Value::Num(n)) => (n.dim, n.absolute, n.m.shape()),
            Val::S(s) => (s.ty.dim, s.ty.absolute, s.ty.shape()),
            other => {
                let what = self.describe_val(other);
                self.error(
                    Error::new(codes::TYPE, format!("`{f}` takes a number"), sp).label(what),
                );
                return None;
            }
        };
        let out_dim = match which {
            Builtin::Sqrt => dim.pow(units::Ratio::new(1, 2)),
            Builtin::Abs => dim,
            Builtin::Exp
            | Builtin::Log
            | Builtin::Eye
            | Builtin::Zeros
            | Builtin::Ones
            | Builtin::Diag
            | Builtin::Sum
            | Builtin::Min
            | Builtin::Max
            | Builtin::Len => {
                if !dim.is_none() {
                    self.error(
                        Error::new(
                            codes::NOT_DIMENSIONLESS,
                            format!("`{f}` needs a dimensionless argument, found {dim}"),
                            sp,
                        )
                        .label(format!("in {dim}"))
                        .help("divide by a reference value to make it dimensionless"),
                    );
                    return None;
                }
                Dim::NONE
            }
        };
        let out_abs = which == Builtin::Abs && absolute;
        let Some((func, g)) =
            ir::Func::from_name(f).and_then(|func| func.unary().map(|g| (func, g)))
        else {
            self.error(
                Error::new(
                    codes::UNSUPPORTED,
                    format!("`{f}` cannot be applied here"),
                    span,
                )
                .label("not a function of one number"),
            );
            return None;
        };
        match v {
            Val::C(Value::Num(n)) => {
                let data: Vec<f64> = n.m.data.iter().map(|x| g(*x)).collect();
                if data.iter().any(|x| !x.is_finite()) {
                    self.error(
                        Error::new(codes::NOT_FINITE, format!("`{f}` is undefined here"), span)
                            .label("the result is not a finite number"),
                    );
                    return None;
                }
                Some(Val::C(Value::Num(Num {
                    m: Matrix { data, ..n.m },
                    dim: out_dim,
                    absolute: out_abs,
                })))
            }
            Val::S(s) => Some(Val::S(Sym {
                ty: Ty {
                    rows: shape.0,
                    cols: shape.1,
                    dim: out_dim,
                    absolute: out_abs,
                },
                e: ir::Expr::Call {
                    func,
                    args: vec![s.e],
                },
            })),
            _ => None,
        }
    }
}
