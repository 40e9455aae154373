//! Expression evaluation: constants fold to [`Value`]s in SI; expressions over a block's
//! variables become typed symbolic [`ir::Expr`]s; loop binders become integer index
//! expressions. Every error is reported once, at its span, and evaluation goes on elsewhere.

use super::value::{self, shape_str, Num, Value};
use super::Checker;
use crate::error::{codes, Error, OpError};
use crate::ir::{self, IndexExpr, Loop, Matrix};
use crate::syntax::ast::{ArgValue, BinOp, Expr, ExprKind, Ident, Span, UnOp};
use crate::units::{self, Dim, UnitError};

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

const BUILTINS: &[&str] = &[
    "eye", "zeros", "ones", "diag", "sqrt", "exp", "log", "abs", "sum", "min", "max", "len",
];

fn int_of(n: &Num) -> Option<i64> {
    (n.m.is_scalar() && n.dim.is_none() && n.m.data[0].fract() == 0.0 && n.m.data[0].abs() < 1e12)
        .then(|| n.m.data[0] as i64)
}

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

fn ix_combine(a: &IndexExpr, b: &IndexExpr, sign: i64) -> IndexExpr {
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

/// The most terms the loops and sums of a problem's statement may expand to.
pub const MAX_LOOP_TERMS: u64 = 10_000_000;

/// The number of values the binders in scope take together.
pub fn loop_terms(binders: &[(String, usize, i64, i64)]) -> u64 {
    binders.iter().fold(1u64, |acc, (_, _, lo, hi)| {
        acc.saturating_mul(u64::try_from(hi - lo + 1).unwrap_or(0).max(1))
    })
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

fn ix_scale(a: &IndexExpr, k: i64) -> IndexExpr {
    let mut terms: Vec<_> = a.terms.iter().map(|(i, c)| (*i, c * k)).collect();
    terms.retain(|(_, c)| *c != 0);
    IndexExpr {
        constant: a.constant * k,
        terms,
    }
}

pub use crate::base::fmt::plural;

fn bx(e: ir::Expr) -> Box<ir::Expr> {
    Box::new(e)
}

impl Checker<'_> {
    /// Evaluates an expression; `None` means an error has been reported.
    pub fn eval(&mut self, e: &Expr, sc: &mut Scope) -> Option<Val> {
        match &e.kind {
            ExprKind::Number { value, unit } => {
                if !value.is_finite() {
                    let label = if value.is_nan() {
                        "too small for a 64-bit float: it would be 0"
                    } else {
                        "too large for a 64-bit float"
                    };
                    self.error(
                        Error::new(codes::VALUE, "number out of range", e.span).label(label),
                    );
                    return None;
                }
                match unit {
                    None => Some(Val::C(Value::Num(Num::scalar(*value)))),
                    Some(u) => {
                        let si = self.resolve_unit(u)?;
                        Some(Val::C(Value::Num(Num {
                            m: Matrix::scalar(si.to_si(*value)),
                            dim: si.dim,
                            absolute: si.absolute,
                        })))
                    }
                }
            }
            ExprKind::Str(s) => Some(Val::C(Value::Str(s.clone()))),
            ExprKind::Bool(b) => Some(Val::C(Value::Bool(*b))),
            ExprKind::Name(id) => self.eval_name(id, sc),
            ExprKind::Matrix(rows) => self.eval_matrix(rows, e.span, sc),
            ExprKind::Record(fields) => {
                let mut out: Vec<(String, Value)> = Vec::new();
                for (k, v) in fields {
                    let val = self.eval_const(v, sc);
                    if let Some(prev) = fields.iter().find(|(k2, _)| {
                        k2.name == k.name && k2.span != k.span && k2.span.start < k.span.start
                    }) {
                        self.error(
                            Error::new(
                                codes::DUPLICATE,
                                format!("field `{}` is given twice", k.name),
                                k.span,
                            )
                            .label("given again here")
                            .secondary(prev.0.span, "first given here"),
                        );
                        continue;
                    }
                    if let Some(val) = val {
                        out.push((k.name.clone(), val));
                    }
                }
                Some(Val::C(Value::Record(out)))
            }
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
            ExprKind::Unary(op, a) => {
                let v = self.eval(a, sc)?;
                match (op, v) {
                    (UnOp::Neg, Val::C(Value::Num(n))) => {
                        if n.absolute {
                            self.error(
                                Error::new(
                                    codes::TEMPERATURE,
                                    "cannot negate an absolute temperature",
                                    e.span,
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
                                    if *op == UnOp::Neg { "-" } else { "!" }
                                ),
                                e.span,
                            )
                            .label(what),
                        );
                        None
                    }
                }
            }
            ExprKind::Binary(op, a, b) => {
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
                self.temperature_in_product(*op, (a, &va), (b, &vb), &locals)?;
                self.affine_in_problem(*op, (a, &va), (b, &vb), e.span)?;
                self.binary(*op, va, vb, e.span, a.span, b.span)
            }
            ExprKind::Compare(..) => {
                self.error(
                    Error::new(codes::TYPE, "a comparison is not a value", e.span)
                        .label("comparisons can only be constraints or bounds"),
                );
                None
            }
            ExprKind::Range(lo, hi) => {
                let l = self.eval_int(lo, sc);
                let h = self.eval_int(hi, sc);
                Some(Val::C(Value::Range(l?, h?)))
            }
            ExprKind::PlusMinus(c, h) => {
                let half = self.eval_num(h, sc)?;
                let centre = match c {
                    Some(c) => self.eval_num(c, sc)?,
                    None => Num {
                        m: Matrix::scalar(0.0),
                        dim: half.dim,
                        absolute: false,
                    },
                };
                if centre.dim != half.dim {
                    self.error(
                        Error::new(
                            codes::DIMENSION,
                            format!(
                                "the centre is in {} but the half-width in {}",
                                centre.dim, half.dim
                            ),
                            e.span,
                        )
                        .label("centre and half-width differ in dimension"),
                    );
                    return None;
                }
                if half.absolute {
                    self.error(
                        Error::new(
                            codes::TEMPERATURE,
                            "the half-width of an interval cannot be an absolute temperature",
                            h.span,
                        )
                        .label("an absolute temperature")
                        .help("write it as a difference, e.g. `+- 5 delta_K`"),
                    );
                    return None;
                }
                if half.m.data.iter().any(|x| *x < 0.0) {
                    self.error(
                        Error::new(
                            codes::VALUE,
                            "the half-width of an interval must not be negative",
                            h.span,
                        )
                        .label("negative half-width"),
                    );
                    return None;
                }
                Some(Val::C(Value::Interval(centre, half)))
            }
            ExprKind::Call { callee, args } => {
                let v = self.eval_call(callee, args, e.span, sc)?;
                self.affine_call(&v, e.span)?;
                Some(v)
            }
            ExprKind::Index { base, indices } => self.eval_index(base, indices, e.span, sc),
            ExprKind::Field { base, name } => self.eval_field(base, name, e.span, sc),
            ExprKind::Transpose(a) => match self.eval(a, sc)? {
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
                        Error::new(codes::TYPE, format!("cannot transpose {what}"), e.span)
                            .label(what),
                    );
                    None
                }
            },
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

    pub fn resolve_unit(&mut self, u: &crate::syntax::ast::UnitExpr) -> Option<units::SiUnit> {
        match units::resolve(u) {
            Ok(si) => Some(si),
            Err(UnitError::Unknown {
                factor,
                symbol,
                suggestion,
            }) => {
                let f = &u.factors[factor];
                // A power written without `^` (`m3`), a gauge pressure (`psig`).
                let digits = symbol.trim_start_matches(|c: char| !c.is_ascii_digit());
                let stem = &symbol[..symbol.len() - digits.len()];
                let hint = if !stem.is_empty()
                    && !digits.is_empty()
                    && digits.chars().all(|c| c.is_ascii_digit())
                    && units::lookup(stem).is_some()
                {
                    Some(format!("powers are written with `^`: `{stem}^{digits}`"))
                } else if let Some(base) = symbol
                    .strip_suffix('g')
                    .filter(|b| ["psi", "bar", "kPa", "MPa", "Pa", "atm"].contains(b))
                {
                    Some(format!("a gauge pressure is not a unit: write the absolute pressure in `{base}` (gauge plus the atmosphere's)"))
                } else {
                    suggestion.map(|s| format!("did you mean `{s}`?"))
                };
                self.error(
                    Error::new(
                        codes::UNKNOWN_UNIT,
                        format!("unknown unit `{symbol}`"),
                        f.span,
                    )
                    .label("not a unit aro knows")
                    .help_opt(hint),
                );
                None
            }
            Err(UnitError::AffineMisuse { factor, symbol }) => {
                let f = &u.factors[factor];
                self.error(
                    Error::new(codes::TEMPERATURE, format!("`{symbol}` is an offset temperature scale and cannot take a prefix or a power"), f.span)
                        .label("offset scale used in a compound unit")
                        .help("write the unit with `K` (or `delta_degC` for a difference)"),
                );
                None
            }
            Err(UnitError::BadExponent { factor }) => {
                self.error(
                    Error::new(
                        codes::EXPONENT,
                        "unit exponent out of range",
                        u.factors[factor].span,
                    )
                    .label("exponents must be small integers or fractions"),
                );
                None
            }
        }
    }

    fn eval_name(&mut self, id: &Ident, sc: &mut Scope) -> Option<Val> {
        if let Some((_, v)) = sc.unrolled.iter().rev().find(|(n, _)| *n == id.name) {
            return Some(Val::C(Value::Num(Num::scalar(*v as f64))));
        }
        if let Some((_, bid, _, _)) = sc.binders.iter().rev().find(|(n, ..)| *n == id.name) {
            return Some(Val::I(IndexExpr {
                constant: 0,
                terms: vec![(*bid, 1)],
            }));
        }
        if let Some(v) = sc.vars.iter().find(|v| v.name == id.name) {
            if sc.context == ScopeKind::Constant {
                self.error(
                    Error::new(
                        codes::NOT_CONSTANT,
                        format!("`{}` is not a constant", id.name),
                        id.span,
                    )
                    .label("a variable cannot appear here")
                    .secondary(v.span, "declared here"),
                );
                return None;
            }
            if v.shape.len() > 2 && !std::mem::take(&mut sc.indexing) {
                self.error(
                    Error::new(
                        codes::SHAPE,
                        format!(
                            "`{}` has {} indices and is used element by element",
                            id.name,
                            v.shape.len()
                        ),
                        id.span,
                    )
                    .label("not a vector or matrix")
                    .secondary(v.span, "declared here")
                    .help(format!(
                        "index it, e.g. `{}[{}]`",
                        id.name,
                        vec!["1"; v.shape.len()].join(", ")
                    )),
                );
                return None;
            }
            return Some(Val::S(Sym {
                e: ir::Expr::Var { var: v.id },
                ty: v.ty.clone(),
            }));
        }
        if let Some(f) = sc.fields.as_mut() {
            if let Some(s) = f.local(id) {
                return Some(Val::S(s));
            }
        }
        if self.is_param(&id.name) {
            if let Some(var) = sc.fields.as_mut().and_then(|f| f.param_slot(&id.name)) {
                let n = match self.global_value(id)?? {
                    Val::C(Value::Num(n)) => n,
                    _ => return None,
                };
                if !n.m.is_scalar() {
                    self.error(
                        Error::new(
                            codes::SHAPE,
                            format!("parameter `{}` is not a number", id.name),
                            id.span,
                        )
                        .label("a flowsheet uses parameters that are numbers"),
                    );
                    return None;
                }
                return Some(Val::S(Sym {
                    e: ir::Expr::Var { var },
                    ty: Ty::scalar(n.dim, n.absolute),
                }));
            }
        }
        if let Some(v) = self.global_value(id) {
            return v;
        }
        let mut names: Vec<String> = sc.vars.iter().map(|v| v.name.clone()).collect();
        names.extend(sc.binders.iter().map(|b| b.0.clone()));
        names.extend(self.global_names());
        if let Some(f) = sc.fields.as_ref() {
            names.extend(f.names());
        }
        let hint = if BUILTINS.contains(&id.name.as_str()) {
            Some(format!(
                "`{}` is a function; call it with arguments",
                id.name
            ))
        } else if units::lookup(&id.name).is_some() && !names.contains(&id.name) {
            Some(format!(
                "`{}` is a unit: a unit sticks to its number, with no spaces around `/` or `*` (`3 m^3/h`)",
                id.name
            ))
        } else {
            crate::base::suggest::closest(&id.name, names.iter().map(String::as_str))
                .map(|s| format!("did you mean `{s}`?"))
        };
        self.error(
            Error::new(
                codes::UNDEFINED,
                format!("cannot find `{}` in this scope", id.name),
                id.span,
            )
            .label("not defined")
            .help_opt(hint),
        );
        None
    }

    fn eval_matrix(&mut self, rows: &[Vec<Expr>], span: Span, sc: &mut Scope) -> Option<Val> {
        let mut problems: Vec<Error> = Vec::new();
        let mut elements: Vec<Vec<Option<(Value, Span)>>> = Vec::new();
        for row in rows {
            let mut r = Vec::new();
            for el in row {
                r.push(match self.eval(el, sc) {
                    Some(Val::C(v)) => Some((v, el.span)),
                    Some(other) => {
                        let what = self.describe_val(&other);
                        problems.push(
                            Error::new(
                                codes::NOT_CONSTANT,
                                "matrix elements must be constants",
                                el.span,
                            )
                            .label(what),
                        );
                        None
                    }
                    None => None,
                });
            }
            elements.push(r);
        }
        self.report_all(problems)?;
        let vals: Vec<Vec<(Value, Span)>> = elements
            .into_iter()
            .map(|r| r.into_iter().collect::<Option<Vec<_>>>())
            .collect::<Option<Vec<_>>>()?;
        let all_refs = vals
            .iter()
            .flatten()
            .all(|(v, _)| matches!(v, Value::Ref(..) | Value::Str(_) | Value::Record(_)));
        if all_refs && vals.iter().flatten().next().is_some() {
            return Some(Val::C(Value::List(
                vals.into_iter().flatten().map(|(v, _)| v).collect(),
            )));
        }
        let cols = vals.first().map_or(0, |r| r.len());
        for (i, r) in vals.iter().enumerate().skip(1) {
            if r.len() != cols {
                let sp = rows[i].first().map_or(span, |f| {
                    f.span.to(rows[i].last().map_or(f.span, |l| l.span))
                });
                self.error(
                    Error::new(
                        codes::SHAPE,
                        format!(
                            "row {} has {} but row 1 has {}",
                            i + 1,
                            plural(r.len(), "element"),
                            cols
                        ),
                        sp,
                    )
                    .label(plural(r.len(), "element"))
                    .secondary(
                        rows[0].first().map_or(span, |f| {
                            f.span.to(rows[0].last().map_or(f.span, |l| l.span))
                        }),
                        plural(cols, "element"),
                    ),
                );
                return None;
            }
        }
        let mut data = Vec::new();
        let mut dim: Option<(Dim, bool, Span)> = None;
        for (v, sp) in vals.iter().flatten() {
            match v {
                Value::Num(n) if n.m.is_scalar() => {
                    match &dim {
                        None => dim = Some((n.dim, n.absolute, *sp)),
                        Some((d, _, first)) if *d != n.dim => {
                            self.error(
                                Error::new(
                                    codes::DIMENSION,
                                    format!(
                                        "matrix elements must share one dimension, found {} and {}",
                                        d, n.dim
                                    ),
                                    *sp,
                                )
                                .label(format!("in {}", n.dim))
                                .secondary(*first, format!("in {d}")),
                            );
                            return None;
                        }
                        _ => {}
                    }
                    data.push(n.m.data[0]);
                }
                other => {
                    self.error(
                        Error::new(codes::TYPE, "matrix elements must be scalars", *sp)
                            .label(other.describe()),
                    );
                    return None;
                }
            }
        }
        let (dim, absolute) = dim.map_or((Dim::NONE, false), |(d, a, _)| (d, a));
        Some(Val::C(Value::Num(Num {
            m: Matrix {
                rows: vals.len(),
                cols,
                data,
            },
            dim,
            absolute,
        })))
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

    /// The rule for absolute temperatures in products (ARCHITECTURE.md, "Absolute temperature
    /// in products"): one written on an offset scale (`degC`, `degF`) cannot be a factor, a
    /// dividend, a divisor or a base, as its value counts from absolute zero (`10 degC` is
    /// 283.15 K); any other absolute temperature multiplied by a quantity per kelvin, where the
    /// temperature cancels (`m * cp * T`), is a warning. `None` after an error.
    fn temperature_in_product(
        &mut self,
        op: BinOp,
        (a, va): (&Expr, &Val),
        (b, vb): (&Expr, &Val),
        locals: &[String],
    ) -> Option<()> {
        let product = matches!(op, BinOp::Mul | BinOp::ElemMul);
        if !product && !matches!(op, BinOp::Div | BinOp::ElemDiv | BinOp::Pow) {
            return Some(());
        }
        let absolute = |v: &Val| match v {
            Val::C(Value::Num(n)) => n.absolute,
            Val::S(s) => s.ty.absolute,
            _ => false,
        };
        let dim = |v: &Val| match v {
            Val::C(Value::Num(n)) => Some(n.dim),
            Val::S(s) => Some(s.ty.dim),
            _ => None,
        };
        let operands = [(a, va, vb), (b, vb, va)];
        for (k, (x, vx, _)) in operands.iter().enumerate() {
            if op == BinOp::Pow && k == 1 || !absolute(vx) {
                continue;
            }
            if let Some((at, unit)) = self.offset_scale(x, 0, locals) {
                let role = match (op, k) {
                    (BinOp::Pow, _) => "raised to a power",
                    (BinOp::Div | BinOp::ElemDiv, 0) => "divided",
                    (BinOp::Div | BinOp::ElemDiv, _) => "a divisor",
                    _ => "multiplied",
                };
                let mut err = Error::new(
                    codes::TEMPERATURE,
                    format!(
                        "an absolute temperature on the `{unit}` scale cannot be {role}"
                    ),
                    x.span,
                )
                .label(match vx {
                    Val::C(Value::Num(n)) if n.m.data.len() == 1 => format!(
                        "this is {} K, counted from absolute zero",
                        value::fmt_num(n.m.data[0])
                    ),
                    _ => "counted from absolute zero".into(),
                })
                .help(format!(
                    "for a difference write `10 delta_{unit}`; where the formula needs the absolute temperature, write it in `K`"
                ));
                if at.start < x.span.start || at.end > x.span.end {
                    err = err.secondary(at, format!("written in `{unit}` here"));
                }
                self.error(err);
                return None;
            }
        }
        if product {
            for (x, vx, vy) in operands {
                let per_kelvin = dim(vy).is_some_and(|d| d.0[3].num < 0);
                if absolute(vx) && per_kelvin && !absolute(vy) && self.in_divisor == 0 {
                    self.warn(
                        Error::warning(
                            codes::TEMPERATURE_PRODUCT,
                            "an absolute temperature multiplied by a quantity per kelvin",
                            x.span,
                        )
                        .label("an absolute temperature: its value counts from 0 K")
                        .note("a sensible heat needs a difference, `m * cp * (T - T_ref)`")
                        .help("for a difference write `(T - T_ref)` or `10 delta_K`; where the absolute temperature is meant (`p V = n R T`), write its difference from absolute zero, `(T - 0 K)`"),
                    );
                    break;
                }
            }
        }
        Some(())
    }

    /// In a problem, a product, quotient or power that the robust counterpart cannot take:
    /// two factors that both depend on uncertain parameters (an uncertain parameter or a
    /// decision rule: quadratic in them), two that both depend on decisions (bilinear), a
    /// divisor or a power base that depends on either. An uncertain parameter times a
    /// here-and-now decision is affine in the parameters and is accepted. `None` after an
    /// error.
    fn affine_in_problem(
        &mut self,
        op: BinOp,
        (a, va): (&Expr, &Val),
        (b, vb): (&Expr, &Val),
        span: Span,
    ) -> Option<()> {
        let Some(kinds) = &self.problem_kinds else {
            return Some(());
        };
        // (decision names, uncertain names, rule names) an operand depends on.
        let deps = |v: &Val| -> (Vec<String>, Vec<String>, Vec<String>) {
            let mut out = (vec![], vec![], vec![]);
            if let Val::S(s) = v {
                let mut ids = s.e.vars();
                ids.sort_unstable();
                ids.dedup();
                for id in ids {
                    let Some((name, dec, unc)) = kinds.get(id) else {
                        continue;
                    };
                    let name = format!("`{name}`");
                    match (dec, unc) {
                        (true, true) => out.2.push(name),
                        (true, false) => out.0.push(name),
                        (false, true) => out.1.push(name),
                        (false, false) => {}
                    }
                }
            }
            out
        };
        let describe = |d: &(Vec<String>, Vec<String>, Vec<String>)| -> String {
            let mut parts = Vec::new();
            if !d.2.is_empty() {
                parts.push(format!("the decision rule {}", d.2.join(", ")));
            }
            if !d.1.is_empty() {
                parts.push(format!("the uncertain {}", d.1.join(", ")));
            }
            if !d.0.is_empty() {
                parts.push(format!("the decision {}", d.0.join(", ")));
            }
            format!("depends on {}", parts.join(" and "))
        };
        let (da, db) = (deps(va), deps(vb));
        let varies = |d: &(Vec<String>, Vec<String>, Vec<String>)| {
            !(d.0.is_empty() && d.1.is_empty() && d.2.is_empty())
        };
        let uncertain =
            |d: &(Vec<String>, Vec<String>, Vec<String>)| !(d.1.is_empty() && d.2.is_empty());
        let decision =
            |d: &(Vec<String>, Vec<String>, Vec<String>)| !(d.0.is_empty() && d.2.is_empty());
        let err = match op {
            BinOp::Mul | BinOp::ElemMul if varies(&da) && varies(&db) => {
                if uncertain(&da) && uncertain(&db) {
                    Some(
                        Error::new(
                            codes::UNSUPPORTED,
                            crate::base::messages::QUADRATIC_IN_UNCERTAIN,
                            span,
                        )
                        .label("not affine in the uncertain parameters")
                        .secondary(a.span, describe(&da))
                        .secondary(b.span, describe(&db))
                        .help("an uncertain parameter may multiply a here-and-now decision (`var`) or a constant, not a decision rule or another uncertain parameter; declare the variable with `var`, or let the rule depend on fewer parameters"),
                    )
                } else if decision(&da) && decision(&db) {
                    Some(
                        Error::new(
                            codes::UNSUPPORTED,
                            crate::base::messages::BILINEAR_IN_DECISIONS,
                            span,
                        )
                        .label("a product of decisions")
                        .secondary(a.span, describe(&da))
                        .secondary(b.span, describe(&db)),
                    )
                } else {
                    None
                }
            }
            BinOp::Div | BinOp::ElemDiv if varies(&db) => Some(
                Error::new(
                    codes::UNSUPPORTED,
                    "division by an expression that depends on decisions or uncertain parameters is not affine",
                    span,
                )
                .label("not affine")
                .secondary(b.span, describe(&db)),
            ),
            // Powers are left to the lowering: a nominal objective may square its terms.
            _ => None,
        };
        match err {
            Some(e) => {
                self.error(e);
                None
            }
            None => Some(()),
        }
    }

    /// In a problem, a function other than `sum` and `transpose` of an expression that depends
    /// on decisions or uncertain parameters is not affine. `None` after an error.
    fn affine_call(&mut self, v: &Val, span: Span) -> Option<()> {
        let (
            Some(_),
            Val::S(Sym {
                e: ir::Expr::Call { func, args },
                ..
            }),
        ) = (&self.problem_kinds, v)
        else {
            return Some(());
        };
        if matches!(func, ir::Func::Sum | ir::Func::Transpose)
            || args.iter().all(|a| a.vars().is_empty())
        {
            return Some(());
        }
        self.error(
            Error::new(
                codes::UNSUPPORTED,
                format!(
                    "`{}` of an expression that depends on decisions or uncertain parameters is not affine",
                    func.name()
                ),
                span,
            )
            .label("not affine")
            .help("a robust problem takes affine expressions; write a bound with an extra variable (`t >= x` and `t >= -x` for `abs(x)`)"),
        );
        None
    }

    /// Where an operand's value was written on an offset temperature scale: a number in
    /// `degC` or `degF`, its negation, an element of such a matrix, or a constant declared so.
    fn offset_scale(
        &self,
        e: &Expr,
        depth: usize,
        locals: &[String],
    ) -> Option<(Span, &'static str)> {
        let scale = |u: &crate::syntax::ast::UnitExpr| -> Option<(Span, &'static str)> {
            match u.factors.as_slice() {
                [f] if f.num == 1 && f.den == 1 && (f.symbol == "degC" || f.symbol == "degF") => {
                    Some((f.span, if f.symbol == "degC" { "degC" } else { "degF" }))
                }
                _ => None,
            }
        };
        if depth > 16 {
            return None;
        }
        match &e.kind {
            ExprKind::Number { unit: Some(u), .. } => scale(u),
            ExprKind::Unary(UnOp::Neg, x) => self.offset_scale(x, depth + 1, locals),
            ExprKind::Index { base, .. } => self.offset_scale(base, depth + 1, locals),
            ExprKind::Matrix(rows) => rows
                .iter()
                .flatten()
                .find_map(|x| self.offset_scale(x, depth + 1, locals)),
            // A local of the block (a variable, a loop index) is not the global constant of
            // its name; a constant's or parameter's own value is read without them.
            ExprKind::Name(id) if locals.contains(&id.name) => None,
            ExprKind::Name(id) => match self.globals.get(&id.name) {
                Some(super::Global::Const { unit, value, .. }) => unit
                    .and_then(scale)
                    .or_else(|| self.offset_scale(value, depth + 1, &[])),
                _ => None,
            },
            _ => None,
        }
    }

    fn binary(&mut self, op: BinOp, a: Val, b: Val, span: Span, sa: Span, sb: Span) -> Option<Val> {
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
                            codes::VALUE,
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

    fn eval_call(
        &mut self,
        callee: &Expr,
        args: &[crate::syntax::ast::Arg],
        span: Span,
        sc: &mut Scope,
    ) -> Option<Val> {
        let ExprKind::Name(fname) = &callee.kind else {
            self.error(
                Error::new(
                    codes::TYPE,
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
        if !BUILTINS.contains(&f) {
            return self.unknown_function(f, callee, sc);
        }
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
        let arity = |lo: usize, hi: usize, this: &mut Self| -> bool {
            if args.len() < lo || args.len() > hi {
                let want = if lo == hi {
                    format!("{lo}")
                } else {
                    format!("{lo} to {hi}")
                };
                this.error(
                    Error::new(
                        codes::TOO_MANY_ARGS,
                        format!(
                            "`{f}` takes {want} argument{}, found {}",
                            if hi == 1 { "" } else { "s" },
                            args.len()
                        ),
                        span,
                    )
                    .label(format!("{} given", args.len())),
                );
                return false;
            }
            true
        };
        // `sum(t in 1..T, body)`
        if f == "sum"
            && (args.len() == 2 || (args.len() > 2 && matches!(args[0].value, ArgValue::Binder(_))))
        {
            return self.eval_sum_loop(args, sc);
        }
        let mut vals = Vec::new();
        for a in args {
            match &a.value {
                ArgValue::Expr(e) => vals.push((self.eval(e, sc)?, e.span)),
                ArgValue::Binder(b) => {
                    self.error(
                        Error::new(
                            codes::TYPE,
                            format!("`{f}` does not bind an index"),
                            b.name.span,
                        )
                        .label("unexpected binder"),
                    );
                    return None;
                }
            }
        }
        let count = |this: &mut Self, v: &Val, sp: Span| -> Option<usize> {
            match v {
                Val::C(Value::Num(n)) => match int_of(n) {
                    Some(i) if (0..=100_000).contains(&i) => Some(i as usize),
                    _ => {
                        this.error(
                            Error::new(
                                codes::VALUE,
                                format!("`{f}` needs a size between 0 and 100000"),
                                sp,
                            )
                            .label("not a valid size"),
                        );
                        None
                    }
                },
                other => {
                    let what = this.describe_val(other);
                    this.error(
                        Error::new(codes::TYPE, format!("`{f}` needs a size"), sp).label(what),
                    );
                    None
                }
            }
        };
        match f {
            "eye" => {
                if !arity(1, 1, self) {
                    return None;
                }
                let n = count(self, &vals[0].0, vals[0].1)?;
                if n.saturating_mul(n) > super::MAX_MATRIX_ELEMENTS {
                    self.error(
                        Error::new(codes::VALUE, "matrix too large", span)
                            .label("more than ten million elements"),
                    );
                    return None;
                }
                Some(Val::C(Value::Num(Num::plain(Matrix::identity(n)))))
            }
            "zeros" | "ones" => {
                if !arity(1, 2, self) {
                    return None;
                }
                let r = count(self, &vals[0].0, vals[0].1)?;
                let c = if vals.len() > 1 {
                    count(self, &vals[1].0, vals[1].1)?
                } else {
                    1
                };
                if r.saturating_mul(c) > super::MAX_MATRIX_ELEMENTS {
                    self.error(
                        Error::new(codes::VALUE, "matrix too large", span)
                            .label("more than ten million elements"),
                    );
                    return None;
                }
                Some(Val::C(Value::Num(Num::plain(Matrix::filled(
                    r,
                    c,
                    if f == "ones" { 1.0 } else { 0.0 },
                )))))
            }
            "diag" => {
                if !arity(1, 1, self) {
                    return None;
                }
                match &vals[0].0 {
                    Val::C(Value::Num(n))
                        if n.m.is_vector()
                            && n.m.len().saturating_mul(n.m.len()) > super::MAX_MATRIX_ELEMENTS =>
                    {
                        self.error(
                            Error::new(codes::VALUE, "matrix too large", span)
                                .label("more than ten million elements"),
                        );
                        None
                    }
                    Val::C(Value::Num(n)) if n.m.is_vector() => {
                        let k = n.m.len();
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
            "len" => {
                if !arity(1, 1, self) {
                    return None;
                }
                match &vals[0].0 {
                    Val::C(Value::Num(n)) => {
                        Some(Val::C(Value::Num(Num::scalar(n.m.len() as f64))))
                    }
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
            "sum" => {
                if !arity(1, 1, self) {
                    return None;
                }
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
            "min" | "max" => {
                if !arity(2, 2, self) {
                    return None;
                }
                self.eval_min_max(f, vals, span)
            }
            _ => {
                // sqrt, exp, log, abs
                if !arity(1, 1, self) {
                    return None;
                }
                self.eval_unary(f, vals, span)
            }
        }
    }

    /// Reports a call of something that is not a built-in function (a constructor, a variable, an
    /// unknown name with a suggestion).
    /// `mean(x)`, `std(x)`, `quantile(x, p)`, `cvar(x, p)`, `prob(a > b)` in a study.
    fn eval_statistic(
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
                        Error::new(codes::TYPE, format!("`{f}` takes no binder"), a.span)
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
                    Error::new(codes::TYPE, "`prob` takes a comparison", inner.span)
                        .label("for example `prob(vent.x_SO2 > 100 ppm)`"),
                );
                return None;
            };
            if cmp.len() != 1 {
                self.error(
                    Error::new(codes::TYPE, "`prob` takes one comparison", inner.span)
                        .label("split a chain into two `prob`s"),
                );
                return None;
            }
            let v0 = self.eval(&ops[0], sc)?;
            let l = self.lift(v0, ops[0].span)?;
            let v1 = self.eval(&ops[1], sc)?;
            let r = self.lift(v1, ops[1].span)?;
            let (op, opsp) = &cmp[0];
            if !super::items::check_comparable(self, &l, &r, *opsp, ops[0].span, ops[1].span) {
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
                        Error::new(codes::UNSUPPORTED, "`prob` takes an inequality", *opsp)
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
                        codes::STRUCTURE,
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
                        codes::STRUCTURE,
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

    fn unknown_function(&mut self, f: &str, callee: &Expr, sc: &Scope) -> Option<Val> {
        if let Some(kind) = super::constructor_kind(f) {
            self.error(
                Error::new(
                    codes::TYPE,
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
                Error::new(codes::TYPE, format!("`{f}` is not a function"), callee.span)
                    .label("cannot be called"),
            );
            return None;
        }
        let hint = crate::base::suggest::closest(f, BUILTINS.iter().copied())
            .map(|s| format!("did you mean `{s}`?"));
        self.error(
            Error::new(
                codes::UNDEFINED,
                format!("cannot find function `{f}`"),
                callee.span,
            )
            .label("unknown function")
            .help_opt(hint),
        );
        None
    }

    /// `sum(t in lo..hi, body)`, or over several binders `sum(i in 1..I, t in 1..T, body)`:
    /// unrolled when constant, an `Expr::Sum` over a new binder per index otherwise.
    fn eval_sum_loop(&mut self, args: &[crate::syntax::ast::Arg], sc: &mut Scope) -> Option<Val> {
        let (last, binders) = args.split_last()?;
        let mut bs = Vec::new();
        for a in binders {
            let ArgValue::Binder(b) = &a.value else {
                self.error(
                    Error::new(
                        codes::TYPE,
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
                Error::new(codes::TYPE, "expected the expression to sum", last.span)
                    .label("a binder here"),
            );
            return None;
        };
        for (k, b) in bs.iter().enumerate() {
            if let Some(first) = bs[..k].iter().find(|a| a.name.name == b.name.name) {
                self.error(
                    Error::new(
                        codes::DUPLICATE,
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
                    codes::VALUE,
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
                    codes::VALUE,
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

    /// `min` and `max` of two arguments in the same unit, element by element.
    fn eval_min_max(&mut self, f: &str, mut vals: Vec<(Val, Span)>, span: Span) -> Option<Val> {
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
                                if f == "min" {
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
                        func: if f == "min" {
                            ir::Func::Min
                        } else {
                            ir::Func::Max
                        },
                        args: vec![x.e, y.e],
                    },
                }))
            }
        }
    }

    /// `sqrt`, `exp`, `log` and `abs` of one argument: element by element, with the dimension
    /// rules of each (a square root halves the exponents; the others need a dimensionless number).
    fn eval_unary(&mut self, f: &str, mut vals: Vec<(Val, Span)>, span: Span) -> Option<Val> {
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
        let out_dim = match f {
            "sqrt" => dim.pow(units::Ratio::new(1, 2)),
            "abs" => dim,
            _ => {
                if !dim.is_none() {
                    self.error(
                        Error::new(
                            codes::DIMENSION,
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
        let out_abs = f == "abs" && absolute;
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
                        Error::new(codes::VALUE, format!("`{f}` is undefined here"), span)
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

    pub fn eval_range(&mut self, e: &Expr, sc: &mut Scope) -> Option<(i64, i64)> {
        match self.eval_const(e, sc)? {
            Value::Range(lo, hi) => Some((lo, hi)),
            other => {
                self.error(
                    Error::new(codes::TYPE, "expected a range `lo..hi`", e.span)
                        .label(format!("found {}", other.describe())),
                );
                None
            }
        }
    }

    fn eval_index(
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
                let len = n.m.len();
                let (lo, hi) = index_range(&index, &sc.binders);
                if lo < 1 || hi > len as i64 {
                    let shown = index_str(&index, &sc.binders);
                    self.error(
                        Error::new(
                            codes::INDEX_RANGE,
                            format!("index `{shown}` takes values {lo}..{hi}, outside 1..{len}"),
                            sp,
                        )
                        .label("out of range")
                        .secondary(base.span, plural(len, "element"))
                        .note("indices start at 1"),
                    );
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
            Val::C(Value::Num(n))
                if ixs.len() == 2 && ixs.iter().any(|(v, _)| matches!(v, Val::I(_))) =>
            {
                // A constant matrix picked by loop indices (`cost[i, t]`) stays symbolic: one
                // element of its row-major data at an index affine in the binders.
                let shape = [n.m.rows, n.m.cols];
                let mut each = Vec::new();
                for (k, (v, sp)) in ixs.into_iter().enumerate() {
                    let index = match v {
                        Val::I(ix) => ix,
                        Val::C(Value::Num(x)) if int_of(&x).is_some() => IndexExpr {
                            constant: int_of(&x).unwrap_or(0),
                            terms: vec![],
                        },
                        other => {
                            let what = self.describe_val(&other);
                            self.error(
                                Error::new(
                                    codes::TYPE,
                                    "beside a loop index, an index into a constant must be a whole number or another loop index",
                                    sp,
                                )
                                .label(what)
                                .help("a range picks a block; index its elements one at a time, e.g. with `sum`"),
                            );
                            return None;
                        }
                    };
                    let len = shape[k];
                    let (lo, hi) = index_range(&index, &sc.binders);
                    if lo < 1 || hi > len as i64 {
                        let shown = index_str(&index, &sc.binders);
                        self.error(
                            Error::new(
                                codes::INDEX_RANGE,
                                format!(
                                    "index `{shown}` takes values {lo}..{hi}, outside 1..{len}"
                                ),
                                sp,
                            )
                            .label("out of range")
                            .secondary(base.span, format!("a {} x {} matrix", n.m.rows, n.m.cols))
                            .note("indices start at 1"),
                        );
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
            Val::C(Value::Num(n)) => {
                let (rows, cols) = n.m.shape();
                let pick = |this: &mut Self,
                            v: &Val,
                            sp: Span,
                            len: usize|
                 -> Option<(usize, usize)> {
                    match v {
                        Val::C(Value::Num(k)) if int_of(k).is_some() => {
                            let i = int_of(k).unwrap_or(0);
                            if i < 1 || i as usize > len {
                                this.error(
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
                                this.error(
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
                            let what = this.describe_val(other);
                            this.error(Error::new(codes::TYPE, "indices into a constant must be constant whole numbers or ranges", sp).label(what));
                            None
                        }
                    }
                };
                let (r0, r1, c0, c1) = match ixs.len() {
                    1 if cols == 1 || rows == 1 => {
                        let len = rows.max(cols);
                        let (a, z) = pick(self, &ixs[0].0, ixs[0].1, len)?;
                        if cols == 1 {
                            (a, z, 0, 1)
                        } else {
                            (0, 1, a, z)
                        }
                    }
                    2 => {
                        let (a, z) = pick(self, &ixs[0].0, ixs[0].1, rows)?;
                        let (c, d) = pick(self, &ixs[1].0, ixs[1].1, cols)?;
                        (a, z, c, d)
                    }
                    k => {
                        self.error(
                            Error::new(
                                codes::SHAPE,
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
            Val::S(Sym {
                e: ir::Expr::Var { var },
                ty,
            }) => {
                let local = sc.vars.iter().find(|v| v.id == var);
                let name = local.map_or(String::new(), |v| v.name.clone());
                let decl = local.map(|v| v.span);
                let shape = match local.map(|v| v.shape.clone()) {
                    Some(s) if !s.is_empty() => s,
                    _ if ty.cols == 1 || ty.rows == 1 => vec![ty.rows * ty.cols],
                    _ => vec![ty.rows, ty.cols],
                };
                if ixs.len() != shape.len() {
                    let mut err = Error::new(
                        codes::SHAPE,
                        if shape.len() == 1 {
                            format!("`{name}` is indexed with one index, found {}", ixs.len())
                        } else {
                            format!(
                                "`{name}` is indexed with {} indices, found {}",
                                shape.len(),
                                ixs.len()
                            )
                        },
                        span,
                    )
                    .label("wrong number of indices");
                    if let Some(d) = decl {
                        err = err.secondary(d, format!("`{name}` {}", shape_words(&shape)));
                    }
                    self.error(err);
                    return None;
                }
                let mut each = Vec::new();
                for (k, (v, sp)) in ixs.into_iter().enumerate() {
                    let index = match v {
                        Val::I(ix) => ix,
                        Val::C(Value::Num(n)) if int_of(&n).is_some() => IndexExpr {
                            constant: int_of(&n).unwrap_or(0),
                            terms: vec![],
                        },
                        other => {
                            let what = self.describe_val(&other);
                            self.error(
                                Error::new(
                                    codes::TYPE,
                                    "a variable index must be a whole number or a loop index",
                                    sp,
                                )
                                .label(what),
                            );
                            return None;
                        }
                    };
                    let len = shape[k];
                    let (lo, hi) = index_range(&index, &sc.binders);
                    if lo < 1 || hi > len as i64 {
                        let shown = index_str(&index, &sc.binders);
                        let of = if shape.len() == 1 {
                            format!("`{name}`")
                        } else {
                            format!("index {} of `{name}`", k + 1)
                        };
                        let mut err = Error::new(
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
                        if let Some(d) = decl {
                            err = err.secondary(d, format!("`{name}` {}", shape_words(&shape)));
                        }
                        self.error(err);
                        return None;
                    }
                    each.push(index);
                }
                let index = if each.len() == 1 {
                    each.pop()?
                } else {
                    ix_flatten(&each, &shape)
                };
                Some(Val::S(Sym {
                    e: ir::Expr::Elem { var, index },
                    ty: Ty::scalar(ty.dim, ty.absolute),
                }))
            }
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

    fn eval_field(&mut self, base: &Expr, name: &Ident, span: Span, sc: &mut Scope) -> Option<Val> {
        // `a.b.c`: a path of names, which the resolver may know.
        if let ExprKind::Field { .. } = &base.kind {
            let mut path = vec![name];
            let mut e = base;
            loop {
                match &e.kind {
                    ExprKind::Field { base, name } => {
                        path.push(name);
                        e = base;
                    }
                    ExprKind::Name(n) => {
                        path.push(n);
                        break;
                    }
                    _ => {
                        path.clear();
                        break;
                    }
                }
            }
            path.reverse();
            if path.len() >= 3 {
                if let Some(f) = sc.fields.as_deref_mut() {
                    if let Some(r) = f.path(&path) {
                        return match r {
                            Ok(s) => Some(Val::S(s)),
                            Err(e) => {
                                self.error(e);
                                None
                            }
                        };
                    }
                }
            }
        }
        if let ExprKind::Name(b) = &base.kind {
            if let Some(f) = sc.fields.as_deref_mut() {
                if let Some(r) = f.field(b, name) {
                    return match r {
                        Ok(s) => Some(Val::S(s)),
                        Err(e) => {
                            self.error(e);
                            None
                        }
                    };
                }
            }
        }
        match self.eval(base, sc)? {
            Val::C(Value::Record(fields)) => match fields.iter().find(|(k, _)| *k == name.name) {
                Some((_, v)) => Some(Val::C(v.clone())),
                None => {
                    let hint = crate::base::suggest::closest(
                        &name.name,
                        fields.iter().map(|(k, _)| k.as_str()),
                    )
                    .map(|s| format!("did you mean `{s}`?"));
                    self.error(
                        Error::new(
                            codes::UNKNOWN_FIELD,
                            format!("no field `{}` in this record", name.name),
                            name.span,
                        )
                        .label("unknown field")
                        .help_opt(hint),
                    );
                    None
                }
            },
            other => {
                let what = self.describe_val(&other);
                self.error(
                    Error::new(
                        codes::UNKNOWN_FIELD,
                        format!("{what} has no field `{}`", name.name),
                        span,
                    )
                    .label("no fields here"),
                );
                None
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
