//! General robust problems (`problem` blocks) lowered to the robust IR: here-and-now variables
//! become solver variables; each element of an adjustable variable becomes an affine decision
//! rule in the uncertain parameters of its information set; each uncertain parameter is a
//! coordinate of its stage. Anything not affine in the uncertain parameters is an error at the
//! source constraint, never a silent nominal fallback.

use super::{RobustProgram, RobustRow, RowKind, Stage, StageSet};
use crate::base::ObjectiveKind;
use crate::base::Span;
use crate::conic::{Lin, Place, RowOrigin};
use crate::ir::{Expr, Model, Problem, Relation, SetKind, VarRole};
use std::collections::BTreeMap;

mod eval;
mod lower;

use crate::base::messages::{BILINEAR_IN_DECISIONS, QUADRATIC_IN_UNCERTAIN};
pub use lower::lower_problem;
use lower::MAX_PROGRAM_VARIABLES;

/// A decision rule of one element of an adjustable variable.
#[derive(Clone, Debug, serde::Serialize)]
pub struct DecisionRule {
    pub variable: String,
    /// The variable, by index into the problem's variables.
    #[serde(skip)]
    pub var: usize,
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
    /// Each here-and-now variable (by index into the problem's variables) and its columns.
    pub here_and_now: Vec<(usize, Vec<usize>)>,
    pub rules: Vec<DecisionRule>,
    pub kind: ObjectiveKind,
    pub minimize: bool,
    /// Each variable's declared unit and shape, by index.
    pub shown: Vec<(crate::ir::Shown, Vec<usize>)>,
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
        let far = self.shown.iter().any(|(s, _)| power_of_two(s.scale) != 1.0);
        let scale_of = |var: usize| {
            let s = self.shown.get(var).map_or(1.0, |s| s.0.scale);
            if far {
                exact_power_of_two(s)
            } else {
                1.0
            }
        };
        let mut col: Vec<Option<f64>> = vec![None; prog.vars.len()];
        for (var, cols) in &self.here_and_now {
            for &c in cols {
                col[c] = Some(scale_of(*var));
            }
        }
        for r in &self.rules {
            let own = scale_of(r.var);
            col[r.intercept_col] = Some(own);
            for ((_, c), v) in r.slope_cols.iter().zip(&r.slope_vars) {
                let d = scale_of(*v);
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
        let unit_of = |var: usize| -> (crate::ir::Shown, Vec<usize>) {
            self.shown.get(var).cloned().unwrap_or_default()
        };
        let name = |var: usize| self.names[var].clone();
        ProblemSolution {
            problem: self.name.clone(),
            objective: if self.minimize { objective } else { -objective },
            objective_unit: self.objective_unit.clone(),
            here_and_now: self
                .here_and_now
                .iter()
                .map(|(v, c)| (name(*v), c.iter().map(|&i| z[i]).collect()))
                .collect(),
            here_and_now_declared: self
                .here_and_now
                .iter()
                .map(|(v, c)| {
                    let (shown, shape) = unit_of(*v);
                    (
                        name(*v),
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
                    let (own, _) = unit_of(r.var);
                    // With p = s_p p' + o_p and d = s_d d' + o_d for each parameter d:
                    // p' = (a + sum b o_d - o_p) / s_p + sum (b s_d / s_p) d'.
                    let mut intercept = z[r.intercept_col] - own.offset;
                    let mut slopes = BTreeMap::new();
                    for ((n, c), v) in r.slope_cols.iter().zip(&r.slope_vars) {
                        let (d, _) = unit_of(*v);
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
