//! The driver: the one place that loads a program, checks it and hands the checked model to a
//! backend. The command line, the tests and the benches call it; it does no IO of its own
//! (files arrive through [`FileSystem`], artefacts leave as text for the caller to write).
//!
//! Settings (the aro-MPC formulation, the dualisation, the certification tolerance) are values
//! passed in, never globals.

pub mod bench;
pub mod flowsheet;
pub mod report;
pub mod run;
pub mod solve;
pub mod study;

pub use crate::check::imports::FileSystem;

use crate::base::SourceMap;
use crate::control::aro_mpc::Formulation;
use crate::error::{codes, Error};
use crate::ir;
use crate::robust::Dualisation;
use std::path::{Path, PathBuf};

/// How robust programs are built, solved and certified.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Settings {
    /// How aro-MPC predicted states enter the program.
    pub formulation: Formulation,
    /// How uncertainty sets are dualised.
    pub dualisation: Dualisation,
    /// The largest violation of a robust constraint that `certify` accepts.
    pub certify_tolerance: f64,
    /// Bytes a robust counterpart may be estimated to need; a larger one is refused before it
    /// is built.
    pub memory_limit: f64,
}

/// The default of [`Settings::memory_limit`]: 4 GiB.
pub const DEFAULT_MEMORY_LIMIT: f64 = 4.0 * GIB;
const GIB: f64 = (1u64 << 30) as f64;

/// A size in memory, in GiB with two decimals, or in MiB below 1 GiB.
pub fn fmt_memory(bytes: f64) -> String {
    let round2 = |x: f64| crate::base::fmt::fmt_number((x * 100.0).round() / 100.0);
    if bytes >= GIB {
        format!("{} GiB", round2(bytes / GIB))
    } else {
        format!("{} MiB", round2(bytes / (1u64 << 20) as f64))
    }
}

impl Default for Settings {
    fn default() -> Settings {
        Settings {
            formulation: Formulation::Sparse,
            dualisation: Dualisation::Compact,
            certify_tolerance: 1e-7,
            memory_limit: DEFAULT_MEMORY_LIMIT,
        }
    }
}

/// A checked program: the model (complete only when `errors` is empty), its sources and every
/// diagnostic, sorted by position: the errors, and apart from them the warnings.
pub struct Checked {
    pub model: ir::Model,
    pub sources: SourceMap,
    pub errors: Vec<Error>,
    pub warnings: Vec<Error>,
}

impl Checked {
    pub fn ok(&self) -> bool {
        self.errors.is_empty()
    }
    /// Every diagnostic, errors and warnings, in file order.
    pub fn diagnostics(&self) -> Vec<Error> {
        let mut all: Vec<Error> = self.errors.iter().chain(&self.warnings).cloned().collect();
        all.sort_by_key(|e| (e.span.file, e.span.start));
        all
    }
    /// Turns the warnings into errors (`--deny-warnings`).
    pub fn deny_warnings(&mut self) {
        for mut w in std::mem::take(&mut self.warnings) {
            w.severity = crate::error::Severity::Error;
            w.notes
                .push("a warning, made an error by `--deny-warnings`".into());
            self.errors.push(w);
        }
        self.errors.sort_by_key(|e| (e.span.file, e.span.start));
    }
    /// Number of source files the program reached (the roots and everything they use).
    pub fn file_count(&self) -> usize {
        self.sources.files.len()
    }
}

/// Loads `roots` (path and text) and everything they use, resolving `use` against the importing
/// file and then `stdlib`, and checks the whole program.
pub fn check(roots: &[(PathBuf, String)], stdlib: &Path, fs: &dyn FileSystem) -> Checked {
    let loaded = crate::check::imports::load(roots, stdlib, fs);
    let mut errors = loaded.errors;
    let (model, more) = crate::check::check(&loaded.modules);
    errors.extend(more);
    if errors.iter().all(Error::is_warning) {
        errors.extend(validate(&model));
    }
    errors.sort_by_key(|e| (e.span.file, e.span.start));
    let (warnings, errors) = errors.into_iter().partition(Error::is_warning);
    Checked {
        model,
        sources: loaded.sources,
        errors,
        warnings,
    }
}

/// The checks of a checked model that need the solver: every uncertainty set has a point (a
/// robust counterpart over an empty set is vacuous, and would solve as if it held).
pub fn validate(model: &ir::Model) -> Vec<Error> {
    use crate::robust::certify::{emptiness, Emptiness};
    let mut out = Vec::new();
    for u in &model.uncertainty_sets {
        let parts: Vec<(String, crate::robust::StageSet)> = match &u.set {
            ir::SetKind::BoundedFactor(bf) => {
                let (s0, s1) = crate::control::aro_mpc::stage_sets(bf);
                vec![
                    (format!("the initial-state factor set of `{}`", u.name), s0),
                    (format!("the model-error factor set of `{}`", u.name), s1),
                ]
            }
            other => match crate::robust::problem::stage_set(other) {
                Ok(s) => vec![(format!("uncertainty set `{}`", u.name), s)],
                Err(m) => {
                    out.push(Error::new(codes::SET_KIND, m.to_string(), u.span).label("this set"));
                    continue;
                }
            },
        };
        for (what, set) in parts {
            match emptiness(&set) {
                Emptiness::HasPoint => {}
                Emptiness::Empty { conflicting } => {
                    let mut e = Error::new(codes::EMPTY_SET, format!("{what} is empty"), u.span)
                        .label("no value of the parameters satisfies every constraint of this set");
                    if !conflicting.is_empty() {
                        let mut rows: Vec<String> = conflicting.iter().take(6).cloned().collect();
                        if conflicting.len() > 6 {
                            rows.push(format!("and {} more", conflicting.len() - 6));
                        }
                        e = e.note(format!("these conflict: {}", rows.join("; ")));
                    }
                    out.push(e.help(
                        "a robust program over an empty set holds vacuously; widen the bounds that conflict",
                    ));
                }
                Emptiness::Undecided(m) => out.push(
                    Error::new(
                        codes::EMPTY_SET,
                        format!("cannot tell whether {what} has a point: {m}"),
                        u.span,
                    )
                    .label("this set"),
                ),
            }
        }
    }
    out
}

/// Refuses an aro-MPC controller whose full counterpart is estimated to need more than `limit`
/// bytes, before anything is built: the diagnostic gives the estimate, how it grows, and the
/// longest horizon that fits.
pub fn size_guard(
    model: &ir::Model,
    ctl: &ir::Controller,
    form: Formulation,
    limit: f64,
) -> Result<(), Box<Error>> {
    use crate::control::aro_mpc::estimate_size;
    let Some(ir::SetKind::BoundedFactor(bf)) = ctl.uncertainty.as_ref().map(|u| &model[*u].set)
    else {
        return Ok(());
    };
    let sys = &model[ctl.system];
    let est = estimate_size(sys, ctl, bf.factors, form);
    if est.bytes <= limit {
        return Ok(());
    }
    // The longest control horizon (the prediction horizon keeping its excess over it) whose
    // counterpart fits.
    let extra = ctl.prediction_horizon.saturating_sub(ctl.control_horizon);
    let at = |m: usize| {
        let mut c = ctl.clone();
        c.control_horizon = m;
        c.prediction_horizon = m + extra;
        estimate_size(sys, &c, bf.factors, form).bytes
    };
    let (mut lo, mut hi) = (0usize, ctl.control_horizon);
    while hi - lo > 1 {
        let mid = (lo + hi) / 2;
        if at(mid) <= limit {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    let horizons = if extra == 0 {
        format!("M = P = {}", ctl.control_horizon)
    } else {
        format!(
            "M = {}, P = {}",
            ctl.control_horizon, ctl.prediction_horizon
        )
    };
    let growth = match form {
        Formulation::Sparse => "with the square of the horizon",
        Formulation::Condensed => "with the cube of the horizon (the condensed formulation)",
    };
    let mut e = Error::new(
        codes::TOO_LARGE,
        format!(
            "the robust counterpart of `{}` would need about {}, above the limit of {}",
            ctl.name,
            fmt_memory(est.bytes),
            fmt_memory(limit)
        ),
        ctl.span,
    )
    .label(format!(
        "about {} nonzeros at {horizons}",
        crate::base::fmt::fmt_number(est.nonzeros.round())
    ))
    .note(format!(
        "its size grows {growth}, with the number of factors ({}) and with the states ({}) and inputs ({}) and their bounds",
        bf.factors, sys.states.size, sys.inputs.size
    ));
    e = if lo >= 1 {
        e.help(format!(
            "a control horizon of {lo} fits (about {}); or raise the limit with `--memory-limit <GiB>`",
            fmt_memory(at(lo))
        ))
    } else {
        e.help("raise the limit with `--memory-limit <GiB>`")
    };
    Err(Box::new(e))
}

/// The C99 header and source (`<stem>.h`, `<stem>.c`) of every aro-MPC controller of a model,
/// each with `blocks` blocks of laws solved along its nominal closed loop. `stem` is the
/// model's name, made a C identifier.
pub fn export_c(
    model: &ir::Model,
    stem: &str,
    source: &str,
    blocks: usize,
    settings: &Settings,
) -> Result<Vec<Artefact>, Box<Error>> {
    let stem: String = stem
        .chars()
        .map(|c| if c.is_ascii_alphanumeric() { c } else { '_' })
        .collect();
    let stem = if stem.starts_with(|c: char| c.is_ascii_digit()) || stem.is_empty() {
        format!("m_{stem}")
    } else {
        stem
    };
    let mut exported = Vec::new();
    for c in model
        .controllers
        .iter()
        .filter(|c| c.kind == ir::ControllerKind::AroMpc)
    {
        size_guard(model, c, Formulation::Sparse, settings.memory_limit)?;
        let Some(ir::SetKind::BoundedFactor(bf)) = c.uncertainty.as_ref().map(|u| &model[*u].set)
        else {
            continue;
        };
        let e = crate::control::export::solve_blocks(
            &model[c.system],
            c,
            bf,
            blocks,
            settings.dualisation,
        )
        .map_err(|m| {
            Box::new(
                Error::new(
                    codes::INFEASIBLE,
                    format!("controller {}: {m}", c.name),
                    c.span,
                )
                .label("this controller"),
            )
        })?;
        exported.push(e);
    }
    if exported.is_empty() {
        return Err(Box::new(Error::new(
            codes::NOTHING_TO_RUN,
            "the model declares no aro-MPC controller to export",
            Default::default(),
        )));
    }
    let (h, c) = crate::control::export::c_source(&stem, source, &exported)
        .map_err(|m| Box::new(Error::new(codes::OUTPUT, m.to_string(), Default::default())))?;
    Ok(vec![
        Artefact {
            name: format!("{stem}.h"),
            text: h,
        },
        Artefact {
            name: format!("{stem}.c"),
            text: c,
        },
    ])
}

/// A model file the file system could not read.
#[derive(Clone, Debug, PartialEq)]
pub struct Unreadable(pub std::path::PathBuf);

impl std::fmt::Display for Unreadable {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "cannot read {}", self.0.display())
    }
}

/// Reads and checks one model file through `fs`.
pub fn check_file(path: &Path, stdlib: &Path, fs: &dyn FileSystem) -> Result<Checked, Unreadable> {
    let text = fs
        .read(path)
        .ok_or_else(|| Unreadable(path.to_path_buf()))?;
    Ok(check(&[(path.to_path_buf(), text)], stdlib, fs))
}

/// The files of the real file system.
pub struct RealFs;

impl FileSystem for RealFs {
    fn read(&self, path: &Path) -> Option<String> {
        std::fs::read_to_string(path).ok()
    }
}

/// The canonical text of the conic program of every aro-MPC controller and robust problem.
pub fn conic_dump(model: &ir::Model, form: Formulation) -> Result<String, Box<Error>> {
    let mut out = String::new();
    let settings = Settings {
        formulation: form,
        ..Settings::default()
    };
    for (a, _) in solve::controllers(model, &settings)? {
        out.push_str(&format!("# controller {}\n", a.name));
        out.push_str(&a.program.lower(Dualisation::Compact).dump());
    }
    for p in &model.problems {
        let pp = crate::robust::problem::lower_problem(model, p).map_err(lower_error)?;
        out.push_str(&format!("# problem {}\n", p.name));
        // As the solver sees it: in declared units when they are far from SI.
        out.push_str(&pp.scaled().0.lower(Dualisation::Compact).dump());
    }
    Ok(out)
}

/// A problem that checks but cannot be lowered (not affine in its uncertain parameters).
pub fn lower_error(e: crate::robust::problem::LowerError) -> Error {
    use crate::robust::problem::{LowerErrorKind as K, Site};
    let message = e.to_string();
    let label = match &e.kind {
        K::TooManyCoefficients { .. } => {
            return Error::new(codes::TOO_LARGE, message, e.span).label("this variable")
        }
        K::Expression {
            site: Site::Objective,
            ..
        } => "in this objective",
        K::Expression {
            site: Site::Constraint(_),
            ..
        } => "in this constraint",
        K::Expression {
            site: Site::Declaration,
            ..
        }
        | K::MissingSet { .. }
        | K::UnknownParameter { .. }
        | K::OutsideParameter { .. }
        | K::NotUncertain { .. }
        | K::NoCentre { .. }
        | K::NotBoxForExpected { .. }
        | K::MaximisedSquare => "here",
    };
    Error::new(codes::UNSUPPORTED, message, e.span).label(label)
}

/// Serialises a result for output; a failure is an error, never empty output.
pub fn to_json<T: serde::Serialize>(value: &T) -> Result<String, Box<Error>> {
    serde_json::to_string_pretty(value).map_err(|e| {
        Box::new(Error::new(
            codes::OUTPUT,
            format!("cannot write the result as JSON: {e}"),
            crate::base::Span::default(),
        ))
    })
}

/// One file a run produces: its name inside the output folder and its text.
pub struct Artefact {
    pub name: String,
    pub text: String,
}

/// One simulation's results: the rows of its table as JSON, the Markdown table, and the files
/// to write (tables, trajectories, figures).
pub struct SimulationResult {
    pub name: String,
    pub steps: usize,
    pub rows: serde_json::Value,
    pub markdown: String,
    pub artefacts: Vec<Artefact>,
    /// Rows whose runs stopped (no robust controller, an integration that failed). In a
    /// closed-loop simulation each is a failure of the run; in a horizon sweep it is a finding
    /// (the horizons at which no robust controller exists).
    pub failures: Vec<RunFailure>,
    pub sweep: bool,
}

/// One controller on one scenario (at one horizon of a sweep) whose runs stopped.
#[derive(Clone, Debug, serde::Serialize)]
pub struct RunFailure {
    pub controller: String,
    pub scenario: String,
    pub horizon: Option<usize>,
    pub message: String,
    /// No robust controller exists at this point (as opposed to a run that broke).
    #[serde(skip)]
    pub infeasible: bool,
}

impl RunFailure {
    /// No robust controller exists at this point (as opposed to a run that broke).
    pub fn infeasible(&self) -> bool {
        self.infeasible
    }

    /// One line: `controller c on scenario s (M = 20): message`.
    pub fn line(&self) -> String {
        let at = self
            .horizon
            .map_or(String::new(), |m| format!(" (M = {m})"));
        let first = self.message.lines().next().unwrap_or_default().trim();
        format!(
            "controller {} on scenario {}{at}: {first}",
            self.controller, self.scenario
        )
    }
}

/// The trajectories of a simulation as JSON: the units of the plant's states and inputs, and
/// every run with its states and inputs in SI (`x`, `u`) and in their declared units
/// (`x_declared`, `u_declared`).
fn trajectories_json(outcome: &crate::control::simulate::Outcome) -> serde_json::Value {
    let unit_list = |names: &[String], units: &[ir::Shown]| -> Vec<serde_json::Value> {
        names
            .iter()
            .zip(units)
            .map(|(n, u)| serde_json::json!({ "name": n, "unit": u.unit, "scale_to_si": u.scale, "offset_to_si": u.offset }))
            .collect()
    };
    let convert = |v: &[Vec<f64>], units: &[ir::Shown]| -> Vec<Vec<f64>> {
        v.iter()
            .map(|x| {
                x.iter()
                    .enumerate()
                    .map(|(i, s)| units.get(i).map_or(*s, |u| u.of(*s)))
                    .collect()
            })
            .collect()
    };
    let traces: Vec<serde_json::Value> = outcome
        .traces
        .iter()
        .map(|t| {
            let mut v = serde_json::to_value(t).unwrap_or(serde_json::Value::Null);
            if let Some(runs) = v.get_mut("runs").and_then(|r| r.as_array_mut()) {
                for (run, tr) in runs.iter_mut().zip(&t.runs) {
                    if let Some(o) = run.as_object_mut() {
                        o.insert(
                            "x_declared".into(),
                            serde_json::json!(convert(&tr.x, &outcome.state_units)),
                        );
                        o.insert(
                            "u_declared".into(),
                            serde_json::json!(convert(&tr.u, &outcome.input_units)),
                        );
                    }
                }
            }
            v
        })
        .collect();
    serde_json::json!({
        "states": unit_list(&outcome.state_names, &outcome.state_units),
        "inputs": unit_list(&outcome.input_names, &outcome.input_units),
        "traces": traces,
    })
}

/// Runs one simulation and gives its table; with `render`, also the files of its tables,
/// trajectories and figures. `progress` is called after each run.
pub fn simulate(
    model: &ir::Model,
    sim: &ir::Simulation,
    progress: &(dyn Fn() + Sync),
    render: bool,
    memory_limit: f64,
    cache: &crate::control::closed_loop::LawCache,
) -> Result<SimulationResult, Box<Error>> {
    use crate::control::{figures, simulate};
    // Every counterpart the runs will build, at every horizon of a sweep, fits.
    let horizons: Vec<Option<usize>> = match &sim.kind {
        ir::SimulationKind::ClosedLoop => vec![None],
        ir::SimulationKind::HorizonSweep { horizons } => horizons
            .iter()
            .max()
            .map(|h| Some(*h))
            .into_iter()
            .collect(),
    };
    for id in &sim.controllers {
        let ctl = &model[*id];
        if ctl.kind != ir::ControllerKind::AroMpc {
            continue;
        }
        for h in &horizons {
            let mut c = ctl.clone();
            if let Some(m) = h {
                c.control_horizon = *m;
                c.prediction_horizon = *m;
            }
            size_guard(model, &c, Formulation::Sparse, memory_limit)?;
        }
    }
    let fail = |e: String| {
        Error::new(
            codes::SIMULATION,
            format!("simulation {}: {e}", sim.name),
            sim.span,
        )
        .label("this simulation")
    };
    let outcome =
        simulate::simulate_cached(model, sim, progress, cache).map_err(|e| fail(e.to_string()))?;
    let markdown = simulate::markdown(&outcome.rows);
    let failures: Vec<RunFailure> = outcome
        .rows
        .iter()
        .filter_map(|r| {
            r.failure.as_ref().map(|f| RunFailure {
                controller: r.controller.clone(),
                scenario: r.scenario.clone(),
                horizon: r.horizon,
                message: f.to_string(),
                infeasible: f.is_infeasible(),
            })
        })
        .collect();
    let sweep = matches!(sim.kind, ir::SimulationKind::HorizonSweep { .. });
    let rows = serde_json::to_value(&outcome.rows).map_err(|e| fail(e.to_string()))?;
    if !render {
        return Ok(SimulationResult {
            name: sim.name.clone(),
            steps: sim.steps,
            rows,
            markdown,
            artefacts: vec![],
            failures,
            sweep,
        });
    }
    let mut artefacts = vec![
        Artefact {
            name: format!("{}.json", sim.name),
            text: to_json(&outcome.rows)?,
        },
        Artefact {
            name: format!("{}.md", sim.name),
            text: markdown.clone(),
        },
        Artefact {
            name: format!("{}.trajectories.json", sim.name),
            text: serde_json::to_string(&trajectories_json(&outcome))
                .map_err(|e| fail(e.to_string()))?,
        },
    ];
    let svgs = match sim.kind {
        ir::SimulationKind::ClosedLoop => figures::trajectories(&sim.name, &outcome),
        ir::SimulationKind::HorizonSweep { .. } => {
            figures::sweep(&sim.name, &outcome.rows).map(|s| vec![(sim.name.clone(), s)])
        }
    }
    .map_err(|e| fail(e.to_string()))?;
    for (stem, svg) in svgs {
        artefacts.push(Artefact {
            name: format!("{stem}.svg"),
            text: svg,
        });
    }
    Ok(SimulationResult {
        name: sim.name.clone(),
        steps: sim.steps,
        rows,
        markdown,
        artefacts,
        failures,
        sweep,
    })
}

/// A summary of everything a model declares, as `aro check --json` and `aro run --json` print it.
pub fn summary(m: &ir::Model) -> serde_json::Value {
    use serde_json::json;
    json!({
        "constants": m.constants.len(),
        "systems": m.systems.iter().map(|s| json!({"name": s.name, "states": s.states.size, "inputs": s.inputs.size, "disturbances": s.disturbances.size})).collect::<Vec<_>>(),
        "uncertainty_sets": m.uncertainty_sets.iter().map(|u| json!({"name": u.name, "dimension": u.dim})).collect::<Vec<_>>(),
        "controllers": m.controllers.iter().map(|c| json!({"name": c.name, "system": c.system, "control_horizon": c.control_horizon, "prediction_horizon": c.prediction_horizon})).collect::<Vec<_>>(),
        "problems": m.problems.iter().map(|p| json!({"name": p.name, "variables": p.vars.len(), "constraints": p.constraints.len()})).collect::<Vec<_>>(),
        "plants": m.plants.iter().map(|p| p.name.clone()).collect::<Vec<_>>(),
        "scenarios": m.scenarios.iter().map(|s| s.name.clone()).collect::<Vec<_>>(),
        "simulations": m.simulations.iter().map(|s| s.name.clone()).collect::<Vec<_>>(),
        "components": m.components.iter().map(|c| c.name.clone()).collect::<Vec<_>>(),
        "units": m.units.iter().map(|u| u.name.clone()).collect::<Vec<_>>(),
        "flowsheets": m.flowsheets.iter().map(|f| json!({"name": f.name, "streams": f.streams.len(), "blocks": f.blocks.len(), "specs": f.specs.len()})).collect::<Vec<_>>(),
        "studies": m.studies.iter().map(|s| s.name.clone()).collect::<Vec<_>>(),
    })
}

fn names<T>(ids: &[ir::Id<T>]) -> String {
    ids.iter()
        .map(|i| i.name.as_str())
        .collect::<Vec<_>>()
        .join(", ")
}

/// A line per declaration, as `aro run` prints before running anything.
pub fn report(m: &ir::Model) -> String {
    use crate::base::fmt::plural;
    let mut out = String::new();
    let mut line = |s: String| {
        out.push_str(&s);
        out.push('\n');
    };
    for s in &m.systems {
        line(format!(
            "system {}: {}, {}, {}",
            s.name,
            plural(s.states.size, "state"),
            plural(s.inputs.size, "input"),
            plural(s.disturbances.size, "disturbance")
        ));
    }
    for u in &m.uncertainty_sets {
        line(format!(
            "uncertainty {}: over {}",
            u.name,
            plural(u.dim, "parameter")
        ));
    }
    for c in &m.controllers {
        line(format!(
            "controller {}: {:?} on {}, M = {}, P = {}",
            c.name, c.kind, c.system, c.control_horizon, c.prediction_horizon
        ));
    }
    for p in &m.problems {
        line(format!(
            "problem {}: {}, {}",
            p.name,
            plural(p.vars.len(), "variable"),
            plural(p.constraints.len(), "constraint block")
        ));
    }
    for p in &m.plants {
        line(format!("plant {}", p.name));
    }
    for s in &m.simulations {
        line(format!(
            "simulation {}: {} steps, controllers {}, scenarios {}",
            s.name,
            s.steps,
            names(&s.controllers),
            names(&s.scenarios)
        ));
    }
    for f in &m.flowsheets {
        line(format!(
            "flowsheet {}: {}, {}, {}, {}",
            f.name,
            plural(f.streams.len(), "stream"),
            plural(f.blocks.len(), "block"),
            plural(f.specs.len(), "spec"),
            plural(f.calculators.len(), "calculator")
        ));
    }
    for s in &m.studies {
        line(format!("study {} on {}", s.name, s.flowsheet));
    }
    out
}
