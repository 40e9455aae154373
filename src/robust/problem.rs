//! General robust problems (`problem` blocks) lowered to the robust IR: here-and-now variables
//! become solver variables; each element of an adjustable variable becomes an affine decision
//! rule in the uncertain parameters of its information set; each uncertain parameter is a
//! coordinate of its stage. Anything not affine in the uncertain parameters is an error at the
//! source constraint, never a silent nominal fallback.

use super::{RobustProgram, RobustRow, RowKind, Stage, StageSet};
use crate::base::ObjectiveKind;
use crate::base::Span;
use crate::conic::{Lin, Place, RowOrigin};
use crate::ir::{Expr, IndexExpr, Model, Problem, Relation, SetKind, VarRole};
use std::collections::BTreeMap;

/// An expression affine in the uncertain parameters, with coefficients affine in the solver
/// variables: `a0 + sum_s xi_s' a_s`.
#[derive(Clone, Debug, Default)]
struct Aff {
    a0: Lin,
    stages: BTreeMap<usize, Vec<Lin>>,
}

impl Aff {
    fn constant(c: f64) -> Aff {
        Aff {
            a0: Lin::constant(c),
            stages: BTreeMap::new(),
        }
    }
    fn is_constant(&self) -> bool {
        self.a0.is_constant() && self.stages.values().all(|v| v.iter().all(Lin::is_zero))
    }
    fn has_uncertain(&self) -> bool {
        self.stages.values().any(|v| v.iter().any(|l| !l.is_zero()))
    }
    fn add_scaled(&mut self, o: &Aff, k: f64) {
        self.a0.add_scaled(&o.a0, k);
        for (s, v) in &o.stages {
            let e = self
                .stages
                .entry(*s)
                .or_insert_with(|| vec![Lin::default(); v.len()]);
            for (a, b) in e.iter_mut().zip(v) {
                a.add_scaled(b, k);
            }
        }
    }
    fn scaled(&self, k: f64) -> Aff {
        let mut a = Aff::default();
        a.add_scaled(self, k);
        a
    }
}

/// A value: a matrix of affine expressions, row-major.
#[derive(Clone, Debug)]
struct Val {
    rows: usize,
    cols: usize,
    data: Vec<Aff>,
}

impl Val {
    fn scalar(a: Aff) -> Val {
        Val {
            rows: 1,
            cols: 1,
            data: vec![a],
        }
    }
    fn constant_scalar(&self) -> Option<f64> {
        (self.data.len() == 1 && self.data[0].is_constant()).then(|| self.data[0].a0.constant)
    }
    fn is_constant(&self) -> bool {
        self.data.iter().all(Aff::is_constant)
    }
}

/// A decision rule of one element of an adjustable variable.
#[derive(Clone, Debug, serde::Serialize)]
pub struct DecisionRule {
    pub variable: String,
    /// The element, 1-based in row-major order.
    pub element: usize,
    /// Its index, one entry per index of the variable (empty for a scalar).
    pub index: Vec<usize>,
    #[serde(skip)]
    pub intercept_col: usize,
    /// (parameter as written, e.g. `d[2]`, solver column)
    #[serde(skip)]
    pub slope_cols: Vec<(String, usize)>,
    /// The uncertain parameter of each slope, by index into the problem's variables.
    #[serde(skip)]
    pub slope_vars: Vec<usize>,
}

/// A general robust problem ready to lower, with the map back to the model's variables.
pub struct ProblemProgram {
    pub name: String,
    pub program: RobustProgram,
    pub here_and_now: Vec<(String, Vec<usize>)>,
    pub rules: Vec<DecisionRule>,
    pub kind: ObjectiveKind,
    pub minimize: bool,
    /// Each variable's declared unit and shape, by name.
    pub shown: BTreeMap<String, (crate::ir::Shown, Vec<usize>)>,
    /// The name of each variable, by index.
    pub names: Vec<String>,
    /// Each stage's parameters' declared unit scale, rounded to a power of two.
    pub stage_scale: Vec<f64>,
    /// The objective's SI unit (empty when it is dimensionless or there is none).
    pub objective_unit: String,
}

/// A program rescaled for the solver: SI column `v` is `col[v]` times the scaled one; a row
/// whose largest coefficient lies outside [1e-4, 1e4] is divided by a power of two near it,
/// and the objective likewise (it is multiplied by `objective`). Once a variable's unit has an
/// SI scale outside [1e-4, 1e4] (`uL/h`, `L/min`, `ug`, `Gg`), every variable and parameter is
/// taken in its declared unit (by the power of two nearest its scale, so that rule slopes
/// between them stay near one). A program in ordinary units is unchanged to the bit; a
/// rescaled row's violation is relative to its size.
pub struct Scaling {
    pub col: Vec<f64>,
    pub objective: f64,
}

/// The power of two nearest to `x` in the log (1 for zero, infinite or NaN).
fn exact_power_of_two(x: f64) -> f64 {
    let x = x.abs();
    if x == 0.0 || !x.is_finite() {
        return 1.0;
    }
    2f64.powi(x.log2().round().clamp(-1000.0, 1000.0) as i32)
}

/// The factor a scale of `x` is solved with: 1 inside [1e-4, 1e4], where SI values are solved
/// as they are, else the power of two nearest to `x` in the log (scaling by it is exact). The
/// solver's tolerances are absolute near 1e-10, so only scales far from one lose digits.
fn power_of_two(x: f64) -> f64 {
    let x = x.abs();
    if (1e-4..=1e4).contains(&x) {
        return 1.0;
    }
    exact_power_of_two(x)
}

/// The solution in the model's terms.
#[derive(Clone, Debug, serde::Serialize)]
pub struct ProblemSolution {
    pub problem: String,
    pub objective: f64,
    /// The objective's SI unit (empty when it is dimensionless).
    pub objective_unit: String,
    /// Here-and-now values in SI, row-major.
    pub here_and_now: BTreeMap<String, Vec<f64>>,
    /// The same in the units the variables were declared in, with their shapes.
    pub here_and_now_declared: BTreeMap<String, Declared>,
    /// Decision rules in SI.
    pub decision_rules: Vec<RuleValue>,
}

/// A variable's values in the unit it was declared in.
#[derive(Clone, Debug, serde::Serialize)]
pub struct Declared {
    /// Empty for a variable without a unit.
    pub unit: String,
    pub shape: Vec<usize>,
    pub values: Vec<f64>,
}

#[derive(Clone, Debug, serde::Serialize)]
pub struct RuleValue {
    pub variable: String,
    /// The element, 1-based in row-major order.
    pub element: usize,
    /// Its index, one entry per index of the variable (empty for a scalar).
    pub index: Vec<usize>,
    pub intercept: f64,
    pub slopes: BTreeMap<String, f64>,
    /// The rule between the declared units of the variable and its parameters.
    pub declared: DeclaredRule,
}

/// `value = intercept + sum slope * parameter`, every value in its declared unit.
#[derive(Clone, Debug, serde::Serialize)]
pub struct DeclaredRule {
    pub unit: String,
    pub intercept: f64,
    pub slopes: BTreeMap<String, f64>,
}

impl RuleValue {
    /// The rule in its declared units as a line, `p[1,2] = 65.14 + 0.09836 d[1,1]`, with four
    /// significant digits; slopes below 1e-7 of the rule's largest coefficient in magnitude
    /// (intercept or slope: the solver's noise on a slope that is zero) are left out, and the
    /// rest follow their parameters' index order.
    pub fn declared_text(&self) -> String {
        let element = if self.index.is_empty() {
            self.variable.clone()
        } else {
            let ix: Vec<String> = self.index.iter().map(ToString::to_string).collect();
            format!("{}[{}]", self.variable, ix.join(","))
        };
        let d = &self.declared;
        let largest = d
            .slopes
            .values()
            .chain([&d.intercept])
            .filter(|v| v.is_finite())
            .fold(0.0f64, |m, s| m.max(s.abs()));
        let mut slopes: Vec<(&String, f64)> = d
            .slopes
            .iter()
            .filter(|(_, s)| !s.is_finite() || (**s != 0.0 && s.abs() >= 1e-7 * largest))
            .map(|(n, s)| (n, *s))
            .collect();
        slopes.sort_by_cached_key(|(n, _)| natural_key(n));
        let mut out = format!("{element} = {}", crate::base::fmt::fmt_four(d.intercept));
        for (n, s) in slopes {
            let sign = if s < 0.0 { '-' } else { '+' };
            out.push_str(&format!(
                " {sign} {} {n}",
                crate::base::fmt::fmt_four(s.abs())
            ));
        }
        out
    }
}

/// `d[1,10]` after `d[1,2]`: the name, then its indices as numbers.
fn natural_key(name: &str) -> (String, Vec<u64>) {
    let (base, rest) = name.split_once('[').unwrap_or((name, ""));
    let ix = rest
        .trim_end_matches(']')
        .split(',')
        .filter_map(|t| t.trim().parse().ok())
        .collect();
    (base.to_string(), ix)
}

/// Why a problem cannot be lowered; `span` is the source constraint or objective.
#[derive(Clone, Debug)]
pub struct LowerError {
    pub kind: LowerErrorKind,
    pub span: Span,
}

/// Why a problem that checks cannot be lowered.
#[derive(Clone, Debug, PartialEq)]
pub enum LowerErrorKind {
    /// An expression outside what the lowering accepts, and where it was met.
    Expression { site: Site, reason: NotAffine },
    /// An uncertain parameter without its set.
    MissingSet { var: String },
    /// A parameter of an information set that the problem does not declare.
    UnknownParameter { name: String },
    /// An element of an information block outside its parameter (`d[3]` of a `d[2]`).
    OutsideParameter { name: String, index: String },
    /// An information set names a parameter that is not uncertain.
    NotUncertain { name: String },
    /// The decision rules of a variable need more coefficients than a program may hold.
    TooManyCoefficients { var: String },
    /// A nominal objective over a set without a centre.
    NoCentre { stage: String },
    /// An expected objective over a set that is not a box.
    NotBoxForExpected { stage: String },
    /// A square maximised (not convex).
    MaximisedSquare,
}

/// Where an expression that cannot be lowered was met.
#[derive(Clone, Debug, PartialEq)]
pub enum Site {
    /// In the constraint with this label.
    Constraint(String),
    Objective,
    /// In a declaration (a set, an information set, the difference of a constraint's sides).
    Declaration,
}

/// Why an expression is not affine in the decisions and uncertain parameters, or cannot be
/// evaluated.
#[derive(Clone, Debug, PartialEq)]
pub enum NotAffine {
    /// A loop binder used outside its loop.
    BinderOutsideLoop { binder: usize },
    /// A 1-based index outside `1..=size` of a variable or of a constant list.
    IndexOutOfRange {
        index: i64,
        size: Option<usize>,
        of: Option<String>,
    },
    /// Division by a decision-dependent expression.
    DependentDivisor,
    /// A power other than 1 of a decision-dependent expression.
    Power { exp: f64 },
    /// A function of a decision-dependent expression.
    Function { func: String },
    /// A product of two uncertain expressions.
    QuadraticInUncertain,
    /// A product of two decision expressions.
    BilinearInDecisions,
    /// Operands whose element counts do not broadcast.
    Shapes { a: usize, b: usize },
    /// A bounded-factor set used by a general problem.
    BoundedFactor,
}

impl std::fmt::Display for NotAffine {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            NotAffine::BinderOutsideLoop { binder } => {
                write!(f, "loop index ${binder} is used outside its loop")
            }
            NotAffine::IndexOutOfRange {
                index,
                size: Some(n),
                of: Some(v),
            } => write!(f, "index {index} is out of range 1..{n} of `{v}`"),
            NotAffine::IndexOutOfRange {
                index,
                size: None,
                of: Some(v),
            } => write!(f, "index {index} is out of range of `{v}`"),
            NotAffine::IndexOutOfRange {
                index,
                size: Some(n),
                of: None,
            } => write!(f, "index {index} is out of range 1..{n}"),
            NotAffine::IndexOutOfRange {
                index,
                size: None,
                of: None,
            } => write!(f, "index {index} is out of range"),
            NotAffine::DependentDivisor => f.write_str("division by an expression that depends on decisions or uncertain parameters is not affine"),
            NotAffine::Power { exp } => {
                write!(f, "a power `^ {exp}` of a decision-dependent expression is not affine")
            }
            NotAffine::Function { func } => {
                write!(f, "`{func}` of a decision-dependent expression is not affine")
            }
            NotAffine::QuadraticInUncertain => f.write_str(QUADRATIC_IN_UNCERTAIN),
            NotAffine::BilinearInDecisions => f.write_str(BILINEAR_IN_DECISIONS),
            NotAffine::Shapes { a, b } => write!(f, "shapes {a} and {b} do not match"),
            NotAffine::BoundedFactor => {
                f.write_str("a bounded-factor set belongs to an aro_mpc controller")
            }
        }
    }
}

impl std::fmt::Display for LowerError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match &self.kind {
            LowerErrorKind::Expression {
                site: Site::Constraint(label),
                reason,
            } => write!(f, "in `{label}`: {reason}"),
            LowerErrorKind::Expression {
                site: Site::Objective,
                reason,
            } => write!(f, "in the objective: {reason}"),
            LowerErrorKind::Expression {
                site: Site::Declaration,
                reason,
            } => write!(f, "{reason}"),
            LowerErrorKind::MissingSet { var } => write!(f, "the set of `{var}` is missing"),
            LowerErrorKind::UnknownParameter { name } => write!(f, "unknown parameter `{name}`"),
            LowerErrorKind::OutsideParameter { name, index } => {
                write!(f, "`{name}[{index}]` is outside the parameter")
            }
            LowerErrorKind::NotUncertain { name } => write!(f, "`{name}` is not uncertain"),
            LowerErrorKind::TooManyCoefficients { var } => write!(
                f,
                "the decision rules of `{var}` need more than {} coefficients; fewer elements or smaller information sets fit",
                crate::base::fmt::fmt_count(MAX_PROGRAM_VARIABLES as u64)
            ),
            LowerErrorKind::NoCentre { stage } => write!(
                f,
                "a nominal objective needs a centre of `{stage}`; use `worst_case`"
            ),
            LowerErrorKind::NotBoxForExpected { stage } => {
                write!(f, "an expected objective needs a box set for `{stage}`")
            }
            LowerErrorKind::MaximisedSquare => f.write_str("maximising a square is not convex"),
        }
    }
}

/// The stage set of a set that is not a bounded-factor set.
pub fn stage_set(set: &SetKind) -> Result<StageSet, NotAffine> {
    Ok(match set {
        SetKind::Box { lower, upper } => StageSet::Box {
            lower: lower.clone(),
            upper: upper.clone(),
        },
        SetKind::Budget { center, radius } => StageSet::L1Ball {
            center: center.clone(),
            radius: *radius,
        },
        SetKind::Ellipsoid {
            center,
            shape,
            radius,
        } => StageSet::Ellipsoid {
            center: center.clone(),
            shape: shape.clone(),
            radius: *radius,
        },
        SetKind::Polyhedron { g, h } => StageSet::Polyhedron {
            g: g.clone(),
            h: h.clone(),
        },
        SetKind::Intersection { parts } => {
            StageSet::Intersection(parts.iter().map(stage_set).collect::<Result<_, _>>()?)
        }
        SetKind::BoundedFactor(_) => return Err(NotAffine::BoundedFactor),
    })
}

/// A point of the set to evaluate a nominal objective at: its centre.
pub(crate) fn centre(set: &StageSet) -> Option<Vec<f64>> {
    match set {
        StageSet::Box { lower, upper } => Some(
            lower
                .iter()
                .zip(upper)
                .map(|(l, u)| (l + u) / 2.0)
                .collect(),
        ),
        StageSet::L1Ball { center, .. } | StageSet::Ellipsoid { center, .. } => {
            Some(center.clone())
        }
        StageSet::Polyhedron { .. } => None,
        StageSet::Intersection(p) => p.iter().find_map(centre),
    }
}

/// Per-parameter variance of a factor uniform on the set's box.
fn variance(set: &StageSet) -> Option<Vec<f64>> {
    match super::compact(set) {
        StageSet::Box { lower, upper } => Some(
            lower
                .iter()
                .zip(&upper)
                .map(|(l, u)| (u - l).powi(2) / 12.0)
                .collect(),
        ),
        StageSet::L1Ball { .. }
        | StageSet::Ellipsoid { .. }
        | StageSet::Polyhedron { .. }
        | StageSet::Intersection(_) => None,
    }
}

struct Lowerer<'a> {
    problem: &'a Problem,
    /// Per problem variable: for here-and-now, one column per element; for uncertain, the
    /// (stage, coordinate) of each element; for adjustable, the rule index of each element.
    hn: BTreeMap<usize, Vec<usize>>,
    unc: BTreeMap<usize, Vec<(usize, usize)>>,
    adj: BTreeMap<usize, Vec<usize>>,
    rules: Vec<RuleCols>,
}

/// A decision rule's intercept column and its slope columns by (stage, coordinate).
type RuleCols = (usize, Vec<((usize, usize), usize)>);

/// An index at the loop binders' values; a binder outside its loop is an error.
fn ix(index: &IndexExpr, env: &BTreeMap<usize, i64>) -> Result<i64, NotAffine> {
    let mut v = index.constant;
    for (b, c) in &index.terms {
        let x = env
            .get(b)
            .ok_or(NotAffine::BinderOutsideLoop { binder: *b })?;
        v += c * x;
    }
    Ok(v)
}

impl Lowerer<'_> {
    fn element(&self, var: usize, e: usize, nstages: usize) -> Result<Aff, NotAffine> {
        let v = &self.problem.vars[var];
        if e >= v.size {
            return Err(NotAffine::IndexOutOfRange {
                index: e as i64 + 1,
                size: Some(v.size),
                of: Some(v.name.clone()),
            });
        }
        Ok(match v.role {
            VarRole::HereAndNow => Aff {
                a0: Lin::var(self.hn[&var][e]),
                stages: BTreeMap::new(),
            },
            VarRole::Uncertain => {
                let (s, k) = self.unc[&var][e];
                let mut a = Aff::default();
                let mut coefs = vec![Lin::default(); nstages];
                coefs[k] = Lin::constant(1.0);
                a.stages.insert(s, coefs);
                a
            }
            VarRole::Adjustable => {
                let (intercept, slopes) = &self.rules[self.adj[&var][e]];
                let mut a = Aff {
                    a0: Lin::var(*intercept),
                    stages: BTreeMap::new(),
                };
                for ((s, k), col) in slopes {
                    let _ = nstages;
                    let e = a
                        .stages
                        .entry(*s)
                        .or_insert_with(|| vec![Lin::default(); self.stage_dim(*s)]);
                    e[*k].add_scaled(&Lin::var(*col), 1.0);
                }
                a
            }
        })
    }

    fn stage_dim(&self, s: usize) -> usize {
        self.unc
            .values()
            .flatten()
            .filter(|(st, _)| *st == s)
            .count()
    }

    fn eval(&self, e: &Expr, env: &mut BTreeMap<usize, i64>) -> Result<Val, NotAffine> {
        use Expr as E;
        Ok(match e {
            E::Const { value } => Val {
                rows: value.rows,
                cols: value.cols,
                data: value.data.iter().map(|v| Aff::constant(*v)).collect(),
            },
            E::Var { var } => {
                let v = &self.problem.vars[*var];
                let n = v.size;
                let data = (0..n)
                    .map(|i| self.element(*var, i, self.stage_dim_of(*var)))
                    .collect::<Result<_, _>>()?;
                // A variable of two indices is a matrix, stored row-major as `Val` is.
                let (rows, cols) = match v.shape.as_slice() {
                    [r, c] => (*r, *c),
                    _ => (n, 1),
                };
                Val { rows, cols, data }
            }
            E::Elem { var, index } => {
                let i = ix(index, env)?;
                if i < 1 {
                    return Err(NotAffine::IndexOutOfRange {
                        index: i,
                        size: None,
                        of: Some(self.problem.vars[*var].name.clone()),
                    });
                }
                Val::scalar(self.element(*var, (i - 1) as usize, self.stage_dim_of(*var))?)
            }
            E::ConstElem { values, index } => {
                let i = ix(index, env)?;
                let v = usize::try_from(i - 1)
                    .ok()
                    .and_then(|k| values.get(k))
                    .ok_or(NotAffine::IndexOutOfRange {
                        index: i,
                        size: Some(values.len()),
                        of: None,
                    })?;
                Val::scalar(Aff::constant(*v))
            }
            E::Binder { binder } => {
                let x = env
                    .get(binder)
                    .ok_or(NotAffine::BinderOutsideLoop { binder: *binder })?;
                Val::scalar(Aff::constant(*x as f64))
            }
            E::Neg { arg } => {
                let v = self.eval(arg, env)?;
                Val {
                    data: v.data.iter().map(|a| a.scaled(-1.0)).collect(),
                    ..v
                }
            }
            E::Add { lhs, rhs } | E::Sub { lhs, rhs } => {
                let k = if matches!(e, E::Add { .. }) {
                    1.0
                } else {
                    -1.0
                };
                let (a, b) = (self.eval(lhs, env)?, self.eval(rhs, env)?);
                broadcast(&a, &b, |x, y| {
                    let mut r = x.clone();
                    r.add_scaled(y, k);
                    Ok(r)
                })?
            }
            E::Mul { lhs, rhs } | E::ElemMul { lhs, rhs } => {
                let (a, b) = (self.eval(lhs, env)?, self.eval(rhs, env)?);
                let matrix = matches!(e, E::Mul { .. }) && a.data.len() > 1 && b.data.len() > 1;
                if matrix {
                    let mut data = Vec::with_capacity(a.rows * b.cols);
                    for i in 0..a.rows {
                        for j in 0..b.cols {
                            let mut acc = Aff::default();
                            for k in 0..a.cols {
                                let t = product(&a.data[i * a.cols + k], &b.data[k * b.cols + j])?;
                                acc.add_scaled(&t, 1.0);
                            }
                            data.push(acc);
                        }
                    }
                    Val {
                        rows: a.rows,
                        cols: b.cols,
                        data,
                    }
                } else {
                    broadcast(&a, &b, product)?
                }
            }
            E::Div { lhs, rhs } | E::ElemDiv { lhs, rhs } => {
                let (a, b) = (self.eval(lhs, env)?, self.eval(rhs, env)?);
                broadcast(&a, &b, |x, y| {
                    if !y.is_constant() {
                        return Err(NotAffine::DependentDivisor);
                    }
                    Ok(x.scaled(1.0 / y.a0.constant))
                })?
            }
            E::Pow { base, exp } => {
                let b = self.eval(base, env)?;
                match b.constant_scalar() {
                    Some(c) => Val::scalar(Aff::constant(c.powf(*exp))),
                    None if *exp == 1.0 => b,
                    None => return Err(NotAffine::Power { exp: *exp }),
                }
            }
            E::Call { func, args } => {
                let vals: Vec<Val> = args
                    .iter()
                    .map(|a| self.eval(a, env))
                    .collect::<Result<_, _>>()?;
                use crate::ir::Func;
                match (*func, vals.as_slice()) {
                    (Func::Sum, [v]) => {
                        let mut acc = Aff::default();
                        for a in &v.data {
                            acc.add_scaled(a, 1.0);
                        }
                        Val::scalar(acc)
                    }
                    (Func::Transpose, [v]) => Val {
                        rows: v.cols,
                        cols: v.rows,
                        data: (0..v.data.len())
                            .map(|k| v.data[(k % v.rows) * v.cols + k / v.rows].clone())
                            .collect(),
                    },
                    (f, [v]) if v.is_constant() && f.unary().is_some() => {
                        let g = f.unary().unwrap_or(f64::abs);
                        Val {
                            data: v
                                .data
                                .iter()
                                .map(|a| Aff::constant(g(a.a0.constant)))
                                .collect(),
                            ..v.clone()
                        }
                    }
                    (f @ (Func::Min | Func::Max), [a, b]) if a.is_constant() && b.is_constant() => {
                        broadcast(a, b, |x, y| {
                            let (x, y) = (x.a0.constant, y.a0.constant);
                            Ok(Aff::constant(if f == Func::Min {
                                x.min(y)
                            } else {
                                x.max(y)
                            }))
                        })?
                    }
                    (f, _) => {
                        return Err(NotAffine::Function {
                            func: f.to_string(),
                        })
                    }
                }
            }
            E::Sum { binder, body } => {
                let mut acc: Option<Val> = None;
                for t in binder.lo..=binder.hi {
                    env.insert(binder.binder, t);
                    let v = self.eval(body, env)?;
                    acc = Some(match acc {
                        None => v,
                        Some(a) => broadcast(&a, &v, |x, y| {
                            let mut r = x.clone();
                            r.add_scaled(y, 1.0);
                            Ok(r)
                        })?,
                    });
                }
                env.remove(&binder.binder);
                acc.unwrap_or_else(|| Val::scalar(Aff::constant(0.0)))
            }
        })
    }

    fn stage_dim_of(&self, var: usize) -> usize {
        self.unc
            .get(&var)
            .and_then(|v| v.first())
            .map_or(0, |(s, _)| self.stage_dim(*s))
    }
}

use crate::base::messages::{BILINEAR_IN_DECISIONS, QUADRATIC_IN_UNCERTAIN};

fn product(x: &Aff, y: &Aff) -> Result<Aff, NotAffine> {
    // An expression in the uncertain parameters alone, with constant coefficients.
    let pure_uncertain =
        |a: &Aff| a.a0.is_constant() && a.stages.values().all(|v| v.iter().all(Lin::is_constant));
    if x.is_constant() {
        Ok(y.scaled(x.a0.constant))
    } else if y.is_constant() {
        Ok(x.scaled(y.a0.constant))
    } else if !x.has_uncertain() && pure_uncertain(y) {
        Ok(scale_by_decisions(&x.a0, y))
    } else if !y.has_uncertain() && pure_uncertain(x) {
        Ok(scale_by_decisions(&y.a0, x))
    } else if x.has_uncertain() && y.has_uncertain() {
        Err(NotAffine::QuadraticInUncertain)
    } else {
        Err(NotAffine::BilinearInDecisions)
    }
}

/// `l (c0 + sum xi' c)` for constant `c0`, `c`: the coefficient of each uncertain parameter
/// becomes `c l`, affine in the decisions (an uncertain coefficient of a here-and-now decision).
fn scale_by_decisions(l: &Lin, a: &Aff) -> Aff {
    Aff {
        a0: l.scaled(a.a0.constant),
        stages: a
            .stages
            .iter()
            .map(|(s, v)| (*s, v.iter().map(|c| l.scaled(c.constant)).collect()))
            .collect(),
    }
}

fn broadcast(
    a: &Val,
    b: &Val,
    f: impl Fn(&Aff, &Aff) -> Result<Aff, NotAffine>,
) -> Result<Val, NotAffine> {
    if a.data.len() == 1 {
        Ok(Val {
            rows: b.rows,
            cols: b.cols,
            data: b
                .data
                .iter()
                .map(|y| f(&a.data[0], y))
                .collect::<Result<_, _>>()?,
        })
    } else if b.data.len() == 1 || a.data.len() == b.data.len() {
        let pick = |i: usize| {
            if b.data.len() == 1 {
                &b.data[0]
            } else {
                &b.data[i]
            }
        };
        Ok(Val {
            rows: a.rows,
            cols: a.cols,
            data: a
                .data
                .iter()
                .enumerate()
                .map(|(i, x)| f(x, pick(i)))
                .collect::<Result<_, _>>()?,
        })
    } else {
        Err(NotAffine::Shapes {
            a: a.data.len(),
            b: b.data.len(),
        })
    }
}

/// The most solver variables a problem's decision rules may take (about 2 GB with their
/// names and rows).
const MAX_PROGRAM_VARIABLES: usize = 10_000_000;

fn loops_product(loops: &[crate::ir::Loop]) -> Vec<BTreeMap<usize, i64>> {
    let mut out = vec![BTreeMap::new()];
    for l in loops {
        let mut next = Vec::new();
        for env in &out {
            for t in l.lo..=l.hi {
                let mut e = env.clone();
                e.insert(l.binder, t);
                next.push(e);
            }
        }
        out = next;
    }
    out
}

/// Lowers a checked problem to the robust IR.
pub fn lower_problem(model: &Model, p: &Problem) -> Result<ProblemProgram, LowerError> {
    let err = |kind: LowerErrorKind, span: Span| LowerError { kind, span };
    let at = |site: Site, span: Span| {
        move |reason: NotAffine| LowerError {
            kind: LowerErrorKind::Expression {
                site: site.clone(),
                reason,
            },
            span,
        }
    };
    let mut prog = RobustProgram::default();
    let mut lw = Lowerer {
        problem: p,
        hn: BTreeMap::new(),
        unc: BTreeMap::new(),
        adj: BTreeMap::new(),
        rules: vec![],
    };
    let mut here_and_now = Vec::new();
    let mut stage_scale: Vec<f64> = Vec::new();
    // Stages: one per uncertain variable, or one per element when declared over an index.
    for (vi, v) in p
        .vars
        .iter()
        .enumerate()
        .filter(|(_, v)| v.role == VarRole::Uncertain)
    {
        let set = v.set.as_ref().map(|id| model.get(id)).ok_or_else(|| {
            err(
                LowerErrorKind::MissingSet {
                    var: v.name.clone(),
                },
                v.span,
            )
        })?;
        let ss = stage_set(&set.set).map_err(at(Site::Declaration, v.span))?;
        let mut coords = Vec::new();
        if v.over.iter().any(Option::is_some) {
            // A stage per value of the binder indices, over the indices declared by size.
            let mut stage_of: BTreeMap<Vec<usize>, (usize, usize)> = BTreeMap::new();
            for e in 0..v.size {
                let m = v.multi_index(e);
                let key: Vec<usize> = m
                    .iter()
                    .zip(&v.over)
                    .map(|(i, o)| if o.is_some() { *i } else { 0 })
                    .collect();
                let entry = stage_of.entry(key.clone()).or_insert_with(|| {
                    let shown: Vec<String> = key
                        .iter()
                        .map(|i| if *i == 0 { ":".into() } else { i.to_string() })
                        .collect();
                    prog.stages.push(Stage {
                        name: format!("{}[{}]", v.name, shown.join(",")),
                        set: ss.clone(),
                    });
                    stage_scale.push(exact_power_of_two(v.shown.scale));
                    (prog.stages.len() - 1, 0)
                });
                coords.push(*entry);
                entry.1 += 1;
            }
        } else {
            let s = prog.stages.len();
            prog.stages.push(Stage {
                name: v.name.clone(),
                set: ss,
            });
            stage_scale.push(exact_power_of_two(v.shown.scale));
            coords.extend((0..v.size).map(|k| (s, k)));
        }
        lw.unc.insert(vi, coords);
    }
    for (vi, v) in p.vars.iter().enumerate() {
        match v.role {
            VarRole::HereAndNow => {
                let cols: Vec<usize> = (0..v.size)
                    .map(|e| prog.add_var(v.element_name(e)))
                    .collect();
                here_and_now.push((v.name.clone(), cols.clone()));
                lw.hn.insert(vi, cols);
            }
            VarRole::Adjustable => {
                let mut ids = Vec::new();
                for e in 0..v.size {
                    let elem = v.element_name(e);
                    let intercept = prog.add_var(format!("{elem} intercept"));
                    let mut env = BTreeMap::new();
                    for (l, i) in v.over.iter().zip(v.multi_index(e)) {
                        if let Some(l) = l {
                            env.insert(l.binder, i as i64);
                        }
                    }
                    let mut slopes = Vec::new();
                    let mut taken = std::collections::BTreeSet::new();
                    for sl in &v.depends_on {
                        let dv = sl.var.index;
                        let dvar = p.vars.get(dv).ok_or_else(|| {
                            err(
                                LowerErrorKind::UnknownParameter {
                                    name: sl.var.to_string(),
                                },
                                v.span,
                            )
                        })?;
                        let mut ranges = Vec::new();
                        for (lo, hi) in &sl.ranges {
                            ranges.push((
                                ix(lo, &env).map_err(at(Site::Declaration, v.span))?,
                                ix(hi, &env).map_err(at(Site::Declaration, v.span))?,
                            ));
                        }
                        // Every element of the block, row-major.
                        let mut picks: Vec<Vec<i64>> = vec![vec![]];
                        for &(lo, hi) in &ranges {
                            picks = picks
                                .into_iter()
                                .flat_map(|p| {
                                    (lo..=hi).map(move |k| {
                                        let mut q = p.clone();
                                        q.push(k);
                                        q
                                    })
                                })
                                .collect();
                        }
                        for pick in picks {
                            let Some(at) = dvar.position(&pick) else {
                                let shown: Vec<String> =
                                    pick.iter().map(ToString::to_string).collect();
                                return Err(err(
                                    LowerErrorKind::OutsideParameter {
                                        name: dvar.name.clone(),
                                        index: shown.join(","),
                                    },
                                    v.span,
                                ));
                            };
                            let coord = lw
                                .unc
                                .get(&dv)
                                .and_then(|c| c.get(at).copied())
                                .ok_or_else(|| {
                                    err(
                                        LowerErrorKind::NotUncertain {
                                            name: dvar.name.clone(),
                                        },
                                        v.span,
                                    )
                                })?;
                            // Blocks may overlap (`d[1..2, 1..t-1], d[i, 1..t-1]`): one slope
                            // per parameter element.
                            if !taken.insert(coord) {
                                continue;
                            }
                            if prog.vars.len() >= MAX_PROGRAM_VARIABLES {
                                return Err(err(
                                    LowerErrorKind::TooManyCoefficients {
                                        var: v.name.clone(),
                                    },
                                    v.span,
                                ));
                            }
                            let col =
                                prog.add_var(format!("{elem} slope on {}", dvar.element_name(at)));
                            slopes.push((coord, col));
                        }
                    }
                    ids.push(lw.rules.len());
                    lw.rules.push((intercept, slopes));
                }
                lw.adj.insert(vi, ids);
            }
            VarRole::Uncertain => {}
        }
    }
    // The parameter of each (stage, coordinate).
    let coord_var: BTreeMap<(usize, usize), usize> = lw
        .unc
        .iter()
        .flat_map(|(vi, coords)| coords.iter().map(move |c| (*c, *vi)))
        .collect();
    let rules: Vec<DecisionRule> = p
        .vars
        .iter()
        .enumerate()
        .filter(|(_, v)| v.role == VarRole::Adjustable)
        .flat_map(|(vi, v)| {
            lw.adj[&vi]
                .iter()
                .enumerate()
                .map(|(e, r)| {
                    let (ic, sl) = &lw.rules[*r];
                    DecisionRule {
                        variable: v.name.clone(),
                        element: e + 1,
                        index: v.multi_index(e),
                        intercept_col: *ic,
                        slope_cols: sl
                            .iter()
                            .map(|(_, c)| {
                                (
                                    prog.vars[*c]
                                        .split(" slope on ")
                                        .nth(1)
                                        .unwrap_or("")
                                        .to_string(),
                                    *c,
                                )
                            })
                            .collect(),
                        slope_vars: sl
                            .iter()
                            .map(|(coord, _)| coord_var.get(coord).copied().unwrap_or(0))
                            .collect(),
                    }
                })
                .collect::<Vec<_>>()
        })
        .collect();
    let finish = |a: Aff| -> (Lin, Vec<(usize, Vec<Lin>)>) {
        (
            a.a0.compact(),
            a.stages
                .into_iter()
                .map(|(s, v)| (s, v.into_iter().map(Lin::compact).collect()))
                .collect(),
        )
    };
    for c in &p.constraints {
        for mut env in loops_product(&c.loops) {
            let l = lw
                .eval(&c.lhs, &mut env)
                .map_err(at(Site::Constraint(c.label.clone()), c.span))?;
            let r = lw
                .eval(&c.rhs, &mut env)
                .map_err(at(Site::Constraint(c.label.clone()), c.span))?;
            let diff = broadcast(&l, &r, |x, y| {
                let mut d = x.clone();
                d.add_scaled(y, -1.0);
                Ok(d)
            })
            .map_err(at(Site::Declaration, c.span))?;
            let at: Vec<(String, i64)> = c
                .loops
                .iter()
                .map(|lp| (lp.name.clone(), env[&lp.binder]))
                .collect();
            let elements = diff.rows * diff.cols > 1;
            for (k, d) in diff.data.into_iter().enumerate() {
                let (a0, stages) = finish(d);
                let element = elements.then_some(k + 1);
                let place = if at.is_empty() && element.is_none() {
                    Place::Whole
                } else {
                    Place::Instance {
                        at: at.clone(),
                        element,
                    }
                };
                let kind = if c.rel == Relation::Eq {
                    RowKind::Eq
                } else {
                    RowKind::Le
                };
                prog.rows.push(RobustRow {
                    a0,
                    stages,
                    kind,
                    origin: RowOrigin::new(format!("`{}`", c.label), place),
                });
            }
        }
    }
    let (kind, minimize) = p
        .objective
        .as_ref()
        .map_or((ObjectiveKind::Nominal, true), |o| {
            (o.kind, o.sense == crate::base::Sense::Minimize)
        });
    if let Some(o) = &p.objective {
        let sign = if o.sense == crate::base::Sense::Minimize {
            1.0
        } else {
            -1.0
        };
        match o.kind {
            ObjectiveKind::WorstCase => {
                let v = lw
                    .eval(&o.expr, &mut BTreeMap::new())
                    .map_err(at(Site::Objective, o.span))?;
                let tau = prog.add_var("worst-case objective");
                let (mut a0, stages) =
                    finish(v.data.into_iter().next().unwrap_or_default().scaled(sign));
                a0.add_scaled(&Lin::var(tau), -1.0);
                prog.rows.push(RobustRow {
                    a0,
                    stages,
                    kind: RowKind::Le,
                    origin: RowOrigin::new("the worst-case objective", Place::Whole),
                });
                // tau bounds sign * objective over the set; the program minimises it (the
                // solution negates it back for a maximisation).
                prog.linear = Lin::var(tau);
            }
            ObjectiveKind::Nominal | ObjectiveKind::Expected => {
                // Split into squared terms and an affine rest; evaluate at the set centres.
                let mut terms = Vec::new();
                split_terms(&o.expr, 1.0, &mut terms);
                for (k, t) in terms {
                    let (base, squared) = match t {
                        Expr::Pow { base, exp } if *exp == 2.0 => (&**base, true),
                        other @ Expr::Const { .. }
                        | other @ Expr::Var { .. }
                        | other @ Expr::Elem { .. }
                        | other @ Expr::ConstElem { .. }
                        | other @ Expr::Binder { .. }
                        | other @ Expr::Neg { .. }
                        | other @ Expr::Add { .. }
                        | other @ Expr::Sub { .. }
                        | other @ Expr::Mul { .. }
                        | other @ Expr::Div { .. }
                        | other @ Expr::ElemMul { .. }
                        | other @ Expr::ElemDiv { .. }
                        | other @ Expr::Pow { .. }
                        | other @ Expr::Call { .. }
                        | other @ Expr::Sum { .. } => (other, false),
                    };
                    let v = lw
                        .eval(base, &mut BTreeMap::new())
                        .map_err(at(Site::Objective, o.span))?;
                    let a = v.data.into_iter().next().unwrap_or_default();
                    let mut nominal = a.a0.clone();
                    for (s, coefs) in &a.stages {
                        let c = centre(&prog.stages[*s].set).ok_or_else(|| {
                            err(
                                LowerErrorKind::NoCentre {
                                    stage: prog.stages[*s].name.clone(),
                                },
                                o.span,
                            )
                        })?;
                        for (ck, l) in c.iter().zip(coefs) {
                            nominal.add_scaled(l, *ck);
                        }
                    }
                    if squared {
                        if sign * k < 0.0 {
                            return Err(err(LowerErrorKind::MaximisedSquare, o.span));
                        }
                        prog.squares.push((sign * k, nominal));
                        if o.kind == ObjectiveKind::Expected {
                            for (s, coefs) in &a.stages {
                                let var = variance(&prog.stages[*s].set).ok_or_else(|| {
                                    err(
                                        LowerErrorKind::NotBoxForExpected {
                                            stage: prog.stages[*s].name.clone(),
                                        },
                                        o.span,
                                    )
                                })?;
                                for (vk, l) in var.iter().zip(coefs) {
                                    prog.squares.push((sign * k * vk, l.clone()));
                                }
                            }
                        }
                    } else {
                        prog.linear.add_scaled(&nominal, sign * k);
                    }
                }
            }
        }
    }
    prog.linear = prog.linear.clone().compact();
    Ok(ProblemProgram {
        name: p.name.clone(),
        program: prog,
        here_and_now,
        rules,
        stage_scale,
        objective_unit: p
            .objective
            .as_ref()
            .map(|o| o.unit.clone())
            .filter(|u| u != "1")
            .unwrap_or_default(),
        kind,
        minimize,
        shown: p
            .vars
            .iter()
            .map(|v| (v.name.clone(), (v.shown.clone(), v.shape.clone())))
            .collect(),
        names: p.vars.iter().map(|v| v.name.clone()).collect(),
    })
}

/// Splits a sum into (coefficient, term), pulling out constant factors of squares.
fn split_terms<'e>(e: &'e Expr, k: f64, out: &mut Vec<(f64, &'e Expr)>) {
    match e {
        Expr::Add { lhs, rhs } => {
            split_terms(lhs, k, out);
            split_terms(rhs, k, out);
        }
        Expr::Sub { lhs, rhs } => {
            split_terms(lhs, k, out);
            split_terms(rhs, -k, out);
        }
        Expr::Neg { arg } => split_terms(arg, -k, out),
        Expr::Mul { lhs, rhs }
            if matches!(&**lhs, Expr::Const { value } if value.is_scalar())
                && matches!(&**rhs, Expr::Pow { .. }) =>
        {
            if let Expr::Const { value } = &**lhs {
                split_terms(rhs, k * value.data[0], out);
            }
        }
        other @ Expr::Const { .. }
        | other @ Expr::Var { .. }
        | other @ Expr::Elem { .. }
        | other @ Expr::ConstElem { .. }
        | other @ Expr::Binder { .. }
        | other @ Expr::Mul { .. }
        | other @ Expr::Div { .. }
        | other @ Expr::ElemMul { .. }
        | other @ Expr::ElemDiv { .. }
        | other @ Expr::Pow { .. }
        | other @ Expr::Call { .. }
        | other @ Expr::Sum { .. } => out.push((k, other)),
    }
}

impl ProblemProgram {
    /// Lowers with `mode` and solves. General problems are small, and their worst-case
    /// epigraph rows carry objective-sized values, so they are solved to a tolerance of 1e-10:
    /// at 1e-8 the planning model's largest certified violation was 9.9e-8, next to the 1e-7
    /// that `aro certify` allows; at 1e-10 it is 6e-10.
    ///
    /// The solver sees the program in the units the variables were declared in
    /// ([`ProblemProgram::scaled`]): its tolerances are absolute, so a problem in `uL/h`
    /// (1e-13 m^3/s) would otherwise be solved, and certified, at the level of its noise. The
    /// returned solution's first columns and objective are in SI; the conic program is the
    /// scaled one.
    pub fn solve(
        &self,
        mode: super::Dualisation,
    ) -> (crate::conic::ConicProgram, crate::conic::Solution) {
        let (prog, scaling) = self.scaled();
        let cp = prog.lower(mode);
        let opts = crate::conic::SolverOptions {
            tolerance: 1e-10,
            ..crate::conic::SolverOptions::default()
        };
        let mut sol = crate::conic::solve(&cp, &opts);
        for (x, c) in sol.x.iter_mut().zip(&scaling.col) {
            *x *= c;
        }
        sol.objective /= scaling.objective;
        (cp, sol)
    }

    /// The program in declared units with small rows and objective scaled up near one (see
    /// [`Scaling`]); every factor is a power of two, so a program in units near SI is unchanged
    /// to the bit.
    pub fn scaled(&self) -> (RobustProgram, Scaling) {
        let prog = &self.program;
        // Every variable in its declared unit once one of them is far from SI: scaling some
        // and not others would leave rule slopes between them far from one.
        let far = self
            .shown
            .values()
            .any(|(s, _)| power_of_two(s.scale) != 1.0);
        let scale_of = |name: &str| {
            let s = self.shown.get(name).map_or(1.0, |s| s.0.scale);
            if far {
                exact_power_of_two(s)
            } else {
                1.0
            }
        };
        let mut col: Vec<Option<f64>> = vec![None; prog.vars.len()];
        for (name, cols) in &self.here_and_now {
            for &c in cols {
                col[c] = Some(scale_of(name));
            }
        }
        for r in &self.rules {
            let own = scale_of(&r.variable);
            col[r.intercept_col] = Some(own);
            for ((_, c), v) in r.slope_cols.iter().zip(&r.slope_vars) {
                let d = self.names.get(*v).map_or(1.0, |n| scale_of(n));
                col[*c] = Some(own / d);
            }
        }
        let stage = |s: usize| {
            if far {
                self.stage_scale.get(s).copied().unwrap_or(1.0)
            } else {
                1.0
            }
        };
        // A column of its own (the worst-case objective's epigraph) takes the size of the
        // other terms of its first row.
        for v in 0..col.len() {
            if col[v].is_some() {
                continue;
            }
            let known = |l: &Lin, g: f64| -> f64 {
                l.terms
                    .iter()
                    .filter(|(t, _)| *t != v)
                    .map(|(t, a)| (a * col[*t].unwrap_or(1.0) * g).abs())
                    .fold(0.0, f64::max)
            };
            let found = prog.rows.iter().find_map(|r| {
                let own = r.a0.terms.iter().find(|(t, _)| *t == v)?.1;
                let others = r.stages.iter().fold(known(&r.a0, 1.0), |m, (s, ys)| {
                    ys.iter().fold(m, |m, y| {
                        m.max(known(y, stage(*s)))
                            .max((y.constant * stage(*s)).abs())
                    })
                });
                (others > 0.0 && own != 0.0).then(|| power_of_two(others / own))
            });
            col[v] = Some(found.unwrap_or(1.0));
        }
        let col: Vec<f64> = col.into_iter().map(|c| c.unwrap_or(1.0)).collect();
        let columns = |l: &Lin| -> Lin {
            Lin {
                terms: l.terms.iter().map(|(t, a)| (*t, a * col[*t])).collect(),
                constant: l.constant,
            }
        };
        let mut out = RobustProgram {
            vars: prog.vars.clone(),
            stages: prog
                .stages
                .iter()
                .enumerate()
                .map(|(i, st)| Stage {
                    name: st.name.clone(),
                    set: st.set.divided(stage(i)),
                })
                .collect(),
            rows: Vec::with_capacity(prog.rows.len()),
            squares: Vec::new(),
            linear: Lin::default(),
        };
        for r in &prog.rows {
            let a0 = columns(&r.a0);
            let stages: Vec<(usize, Vec<Lin>)> = r
                .stages
                .iter()
                .map(|(s, ys)| {
                    (
                        *s,
                        ys.iter().map(|y| columns(y).scaled(stage(*s))).collect(),
                    )
                })
                .collect();
            let largest = stages
                .iter()
                .flat_map(|(_, ys)| ys)
                .flat_map(|y| y.terms.iter().map(|t| t.1).chain([y.constant]))
                .chain(a0.terms.iter().map(|t| t.1))
                .fold(0.0f64, |m, a| m.max(a.abs()));
            let rho = 1.0 / power_of_two(largest);
            out.rows.push(RobustRow {
                a0: a0.scaled(rho),
                stages: stages
                    .into_iter()
                    .map(|(s, ys)| (s, ys.into_iter().map(|y| y.scaled(rho)).collect()))
                    .collect(),
                kind: r.kind,
                origin: r.origin.clone(),
            });
        }
        let squares: Vec<(f64, Lin)> = prog.squares.iter().map(|(w, l)| (*w, columns(l))).collect();
        let linear = columns(&prog.linear);
        let largest = squares
            .iter()
            .map(|(w, l)| {
                let a = l.terms.iter().fold(0.0f64, |m, t| m.max(t.1.abs()));
                w.abs() * a * a
            })
            .chain(linear.terms.iter().map(|t| t.1.abs()))
            .fold(0.0f64, f64::max);
        let sigma = 1.0 / power_of_two(largest);
        out.squares = squares.into_iter().map(|(w, l)| (w * sigma, l)).collect();
        out.linear = linear.scaled(sigma);
        (
            out,
            Scaling {
                col,
                objective: sigma,
            },
        )
    }

    pub fn solution(&self, z: &[f64], objective: f64) -> ProblemSolution {
        let unit_of = |name: &str| -> (crate::ir::Shown, Vec<usize>) {
            self.shown.get(name).cloned().unwrap_or_default()
        };
        ProblemSolution {
            problem: self.name.clone(),
            objective: if self.minimize { objective } else { -objective },
            objective_unit: self.objective_unit.clone(),
            here_and_now: self
                .here_and_now
                .iter()
                .map(|(n, c)| (n.clone(), c.iter().map(|&i| z[i]).collect()))
                .collect(),
            here_and_now_declared: self
                .here_and_now
                .iter()
                .map(|(n, c)| {
                    let (shown, shape) = unit_of(n);
                    (
                        n.clone(),
                        Declared {
                            unit: shown.unit.clone(),
                            shape,
                            values: c.iter().map(|&i| shown.of(z[i])).collect(),
                        },
                    )
                })
                .collect(),
            decision_rules: self
                .rules
                .iter()
                .map(|r| {
                    let (own, _) = unit_of(&r.variable);
                    // With p = s_p p' + o_p and d = s_d d' + o_d for each parameter d:
                    // p' = (a + sum b o_d - o_p) / s_p + sum (b s_d / s_p) d'.
                    let mut intercept = z[r.intercept_col] - own.offset;
                    let mut slopes = BTreeMap::new();
                    for ((n, c), v) in r.slope_cols.iter().zip(&r.slope_vars) {
                        let (d, _) = unit_of(self.names.get(*v).map_or("", String::as_str));
                        intercept += z[*c] * d.offset;
                        slopes.insert(n.clone(), z[*c] * d.scale / own.scale);
                    }
                    RuleValue {
                        variable: r.variable.clone(),
                        element: r.element,
                        index: r.index.clone(),
                        intercept: z[r.intercept_col],
                        slopes: r
                            .slope_cols
                            .iter()
                            .map(|(n, c)| (n.clone(), z[*c]))
                            .collect(),
                        declared: DeclaredRule {
                            unit: own.unit.clone(),
                            intercept: intercept / own.scale,
                            slopes,
                        },
                    }
                })
                .collect(),
        }
    }
}
