//! Solving a model's robust controllers and problems, with optional certification, as results
//! the command line prints and serialises.

use super::Settings;
use crate::conic::SolveStatus;
use crate::control::aro_mpc::{AroError, AroMpc};
use crate::control::laws::ControlLaws;
use crate::error::{codes, Error};
use crate::ir;
use crate::robust::certify::Certificate;
use crate::robust::problem::ProblemSolution;
use crate::robust::SolveReport;
use serde::Serialize;

/// A certificate and whether it meets the tolerance.
#[derive(Clone, Debug, Serialize)]
pub struct Certification {
    #[serde(flatten)]
    pub certificate: Certificate,
    /// The largest violation of any robust constraint.
    pub violation: f64,
    /// The row of the largest violation.
    pub row: String,
    pub tolerance: f64,
    pub passed: bool,
}

/// One aro-MPC controller's solve: its numbers always, its laws when it solved.
#[derive(Clone, Debug, Serialize)]
pub struct ControllerSolve {
    pub name: String,
    /// Status, objective, program size, iterations and time of the first solve; the tie-break
    /// and row-generation counts inside.
    #[serde(flatten)]
    pub report: SolveReport,
    /// Wall-clock seconds of building and solving.
    pub total_seconds: f64,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub certification: Option<Certification>,
    /// The explicit laws; in JSON their fields sit beside the solve's numbers.
    #[serde(flatten, skip_serializing_if = "Option::is_none")]
    pub laws: Option<ControlLaws>,
    /// Why the controller has no laws, or why its certificate failed.
    #[serde(skip)]
    pub errors: Vec<Error>,
    /// The source constraints an infeasibility certificate weighs most, heaviest first.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub culprits: Vec<(crate::conic::RowOrigin, f64)>,
    /// The tie-break solve failed and the laws keep the first solve's slopes.
    #[serde(skip)]
    pub tie_break_failed: bool,
}

/// One general robust problem's solve. In JSON its solution's fields (`problem`, `objective`,
/// `here_and_now`, `decision_rules`) sit beside the solve's numbers.
#[derive(Clone, Debug)]
pub struct ProblemSolve {
    pub name: String,
    /// The solve's numbers; `objective` is in the problem's sense (a maximum, not its negative).
    pub report: SolveReport,
    pub total_seconds: f64,
    pub certification: Option<Certification>,
    /// The solution in the model's terms (here-and-now values, decision rules).
    pub solution: Option<ProblemSolution>,
    pub errors: Vec<Error>,
    pub culprits: Vec<(crate::conic::RowOrigin, f64)>,
}

impl Serialize for ProblemSolve {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        use serde::ser::Error as _;
        let value = |v: &dyn erased::ToValue| v.to_value().map_err(S::Error::custom);
        let mut map = serde_json::Map::new();
        map.insert("name".into(), self.name.clone().into());
        if let serde_json::Value::Object(r) = value(&self.report)? {
            map.extend(r);
        }
        map.insert("total_seconds".into(), value(&self.total_seconds)?);
        if let Some(c) = &self.certification {
            map.insert("certification".into(), value(c)?);
        }
        if !self.culprits.is_empty() {
            map.insert("culprits".into(), value(&self.culprits)?);
        }
        if let Some(sol) = &self.solution {
            if let serde_json::Value::Object(r) = value(sol)? {
                map.extend(r);
            }
        }
        serde_json::Value::Object(map).serialize(s)
    }
}

mod erased {
    /// Serialisation to a JSON value behind a trait object.
    pub trait ToValue {
        fn to_value(&self) -> serde_json::Result<serde_json::Value>;
    }
    impl<T: serde::Serialize> ToValue for T {
        fn to_value(&self) -> serde_json::Result<serde_json::Value> {
            serde_json::to_value(self)
        }
    }
}

fn solved(s: SolveStatus) -> bool {
    matches!(s, SolveStatus::Optimal | SolveStatus::AlmostOptimal)
}

/// Certifies `z` against `prog` directly over its sets (never through the dualisation).
fn certification(
    prog: &crate::robust::RobustProgram,
    z: &[f64],
    settings: &Settings,
    span: crate::base::Span,
    errors: &mut Vec<Error>,
) -> Option<Certification> {
    match crate::robust::certify::certify(prog, z) {
        Ok(c) => {
            let violation = c.violation();
            let row = if c.worst_inequality.max(0.0) >= c.worst_equality_residual {
                c.worst_inequality_row.clone()
            } else {
                c.worst_equality_row.clone()
            };
            let passed = violation <= settings.certify_tolerance;
            if !passed {
                errors.push(
                    Error::new(
                        codes::CERTIFICATE,
                        format!(
                            "a robust constraint is violated by {violation:.3e}, more than {:e} ({row})",
                            settings.certify_tolerance
                        ),
                        span,
                    )
                    .label("certified here"),
                );
            }
            Some(Certification {
                certificate: c,
                violation,
                row,
                tolerance: settings.certify_tolerance,
                passed,
            })
        }
        Err(e) => {
            errors.push(
                Error::new(
                    codes::CERTIFICATE,
                    format!("certification failed: {e}"),
                    span,
                )
                .label("certified here"),
            );
            None
        }
    }
}

/// Lowers, solves and (if asked) certifies one general robust problem. A problem that cannot be
/// lowered is an error of the whole model (its span is the offending constraint).
pub fn solve_problem(
    model: &ir::Model,
    p: &ir::Problem,
    settings: &Settings,
    certify: bool,
) -> Result<ProblemSolve, Box<Error>> {
    let pp = crate::robust::problem::lower_problem(model, p).map_err(super::lower_error)?;
    let bytes = pp.program.estimated_nonzeros() * crate::control::aro_mpc::BYTES_PER_NONZERO;
    if bytes > settings.memory_limit {
        return Err(Box::new(
            Error::new(
                codes::TOO_LARGE,
                format!(
                    "the robust counterpart of problem `{}` would need about {}, above the limit of {}",
                    p.name,
                    super::fmt_memory(bytes),
                    super::fmt_memory(settings.memory_limit)
                ),
                p.span,
            )
            .label(format!(
                "{} robust rows over {} uncertain parameters",
                pp.program.rows.len(),
                pp.program.stages.iter().map(|s| s.dim()).sum::<usize>()
            ))
            .note("its size grows with the rows times the uncertain parameters each row depends on")
            .help("raise the limit with `--memory-limit <GiB>`"),
        ));
    }
    let t0 = std::time::Instant::now();
    let (cp, sol) = pp.solve(settings.dualisation);
    let report = SolveReport {
        size: cp.size(),
        status: sol.status,
        objective: sol.objective,
        iterations: sol.iterations,
        seconds: sol.solve_seconds,
        tie_break: None,
        solves: 1,
        rounds: 1,
        regrown: 0,
    };
    let mut out = ProblemSolve {
        name: p.name.clone(),
        report,
        total_seconds: 0.0,
        certification: None,
        solution: None,
        errors: vec![],
        culprits: vec![],
    };
    if solved(sol.status) {
        let z = &sol.x[..pp.program.vars.len()];
        out.solution = Some(pp.solution(z, sol.objective));
        out.report.objective = out.solution.as_ref().map_or(sol.objective, |s| s.objective);
        if certify {
            // On the program the solver saw, in declared units: a violation of 1e-7 in
            // m^3/s would pass a problem in uL/h that is violated everywhere.
            let (scaled, scaling) = pp.scaled();
            let zs: Vec<f64> = z.iter().zip(&scaling.col).map(|(v, c)| v / c).collect();
            out.certification = certification(&scaled, &zs, settings, p.span, &mut out.errors);
        }
    } else if sol.status == SolveStatus::Infeasible {
        out.culprits = crate::conic::culprits(&cp, &sol.z);
        out.errors.push(
            Error::new(
                codes::INFEASIBLE,
                format!("problem {} is infeasible: no decision rules meet every constraint for every parameter in the sets", p.name),
                p.span,
            )
            .label("this problem"),
        );
    } else {
        out.errors.push(
            Error::new(
                codes::SOLVER,
                format!(
                    "problem {}: the solver stopped with status {:?}",
                    p.name, sol.status
                ),
                p.span,
            )
            .label("this problem"),
        );
    }
    out.total_seconds = t0.elapsed().as_secs_f64();
    Ok(out)
}

/// Solves and (if asked) certifies one aro-MPC controller.
pub fn solve_controller(
    a: &AroMpc,
    span: crate::base::Span,
    settings: &Settings,
    certify: bool,
) -> ControllerSolve {
    let t0 = std::time::Instant::now();
    let mut out = ControllerSolve {
        name: a.name.clone(),
        report: SolveReport::empty(),
        total_seconds: 0.0,
        certification: None,
        laws: None,
        errors: vec![],
        culprits: vec![],
        tie_break_failed: false,
    };
    match a.solve(settings.dualisation) {
        Ok((laws, z, report)) => {
            out.tie_break_failed = report.tie_break.as_ref().is_some_and(|t| !solved(t.status));
            out.report = report;
            if certify {
                out.certification = certification(&a.program, &z, settings, span, &mut out.errors);
            }
            out.laws = Some(laws);
        }
        Err(e) => {
            let (code, report) = match &e {
                AroError::Infeasible {
                    culprits, report, ..
                } => {
                    out.culprits = culprits.clone();
                    (codes::INFEASIBLE, report)
                }
                AroError::Failed { report } => (codes::SOLVER, report),
            };
            out.report = (**report).clone();
            let text = e.to_string();
            let first = text.lines().next().unwrap_or_default();
            let mut err = Error::new(code, format!("controller {}: {first}", a.name), span)
                .label("this controller");
            if code == codes::INFEASIBLE {
                err = infeasibility_labels(err, a, &out.culprits);
            }
            out.errors.push(err);
        }
    }
    out.total_seconds = t0.elapsed().as_secs_f64();
    out
}

/// An infeasible controller's error in the model's terms: the bounds the certificate weighs
/// most, at the statements that set them, the model equations that carry them as a note, and
/// the levers that can make it feasible.
fn infeasibility_labels(
    mut err: Error,
    a: &AroMpc,
    culprits: &[(crate::conic::RowOrigin, f64)],
) -> Error {
    use crate::control::aro_mpc::group_culprits;
    let groups = group_culprits(culprits);
    let bounds: Vec<_> = groups
        .iter()
        .filter(|g| g.is_bound() && g.weight >= 0.01)
        .take(4)
        .collect();
    // Bounds set by one statement (`x >= -0.5` for both states) share its label.
    let mut at: Vec<(crate::base::Span, Vec<String>)> = Vec::new();
    let mut unplaced = Vec::new();
    for g in &bounds {
        match g.bound.and_then(|b| a.bound_sites.get(&b)) {
            Some(site) => {
                let text = format!(
                    "{} ({:.0} % of the certificate)",
                    g.describe_as(&site.text),
                    100.0 * g.weight
                );
                match at.iter_mut().find(|(s, _)| *s == site.span) {
                    Some((_, v)) => v.push(text),
                    None => at.push((site.span, vec![text])),
                }
            }
            None => unplaced.push(format!("{} ({:.0} %)", g.describe(), 100.0 * g.weight)),
        }
    }
    for (sp, texts) in at {
        err = err.secondary(sp, format!("binds: {}", texts.join("; ")));
    }
    if !unplaced.is_empty() {
        err = err.note(format!(
            "the certificate of infeasibility weighs most: {}",
            unplaced.join("; ")
        ));
    }
    let model: Vec<String> = groups
        .iter()
        .filter(|g| !g.is_bound())
        .take(2)
        .map(|g| format!("{} ({:.0} %)", g.describe(), 100.0 * g.weight))
        .collect();
    if !model.is_empty() {
        err = err.note(format!("carried through {}", model.join("; ")));
    }
    let horizons = if a.layout.m == a.layout.p {
        format!("M = P = {}", a.layout.m)
    } else {
        format!("M = {}, P = {}", a.layout.m, a.layout.p)
    };
    err.help(format!(
        "it may become feasible with a smaller uncertainty set (narrower initial-state or model-error bounds), a shorter horizon (now {horizons}), or wider bounds"
    ))
}

/// Every robust problem and aro-MPC controller of a model, solved in declaration order
/// (problems first).
#[derive(Clone, Debug, Serialize)]
pub struct SolveOutcome {
    pub controllers: Vec<ControllerSolve>,
    pub problems: Vec<ProblemSolve>,
}

impl SolveOutcome {
    /// Every error of every solve, in order.
    pub fn errors(&self) -> Vec<Error> {
        self.problems
            .iter()
            .flat_map(|p| p.errors.iter())
            .chain(self.controllers.iter().flat_map(|c| c.errors.iter()))
            .cloned()
            .collect()
    }
}

/// The aro-MPC controllers of a model with the span of each declaration.
pub fn controllers(
    model: &ir::Model,
    settings: &Settings,
) -> Result<Vec<(AroMpc, crate::base::Span)>, Box<Error>> {
    model
        .controllers
        .iter()
        .filter(|c| c.kind == ir::ControllerKind::AroMpc)
        .map(|c| {
            super::size_guard(model, c, settings.formulation, settings.memory_limit)?;
            crate::control::aro_controller(model, c, settings.formulation)
                .map(|a| (a, c.span))
                .map_err(|e| Box::new(Error::new(codes::CONTROLLER_FORM, e.to_string(), c.span)))
        })
        .collect()
}

/// One finished solve, as [`solve`] reports it.
pub enum Solved<'a> {
    Problem(&'a ProblemSolve),
    Controller(&'a ControllerSolve),
}

/// Solves every general robust problem, then every aro-MPC controller, in declaration order,
/// calling `each` as each one finishes. `Err` when the model has nothing robust to solve, when a
/// problem cannot be lowered, or when a controller lacks its set; a solve without a solution is
/// a result with its errors, not an `Err`.
pub fn solve(
    model: &ir::Model,
    settings: &Settings,
    certify: bool,
    each: &mut dyn FnMut(Solved<'_>),
) -> Result<SolveOutcome, Box<Error>> {
    let ctls = controllers(model, settings)?;
    if ctls.is_empty() && model.problems.is_empty() {
        return Err(Box::new(Error::new(
            codes::NOTHING_TO_RUN,
            "the model declares no aro-MPC controller or robust problem to solve",
            Default::default(),
        )));
    }
    let mut problems = Vec::new();
    for p in &model.problems {
        let ps = solve_problem(model, p, settings, certify)?;
        each(Solved::Problem(&ps));
        problems.push(ps);
    }
    let mut controllers = Vec::new();
    for (a, span) in &ctls {
        let mut cs = solve_controller(a, *span, settings, certify);
        let system = model
            .controllers
            .iter()
            .find(|c| c.name == a.name)
            .map(|c| &model[c.system]);
        if let (Some(laws), Some(sys)) = (cs.laws.as_mut(), system) {
            laws.declared = Some(laws.in_units(sys));
        }
        each(Solved::Controller(&cs));
        controllers.push(cs);
    }
    Ok(SolveOutcome {
        controllers,
        problems,
    })
}
