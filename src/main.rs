//! The `aro` command: argument parsing, file IO and exit codes. Everything else is the library.

use aro::check::imports::{self, FileSystem};
use aro::{check, diagnostics, ir};
use clap::{Parser, Subcommand, ValueEnum};
use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

#[derive(Parser)]
#[command(
    name = "aro",
    version,
    about = "Check and run aro models: robust explicit MPC and process flowsheets"
)]
struct Cli {
    /// Directory of the standard library (default: $ARO_STDLIB, else the `stdlib` folder of this
    /// installation).
    #[arg(long, global = true, value_name = "DIR")]
    stdlib: Option<PathBuf>,
    /// When to colour diagnostics.
    #[arg(long, global = true, value_enum, default_value_t = Color::Auto)]
    color: Color,
    /// How aro-MPC predicted states enter the program: `sparse` (state variables tied by the
    /// model equalities, as the thesis does) or `condensed` (states substituted out).
    #[arg(long, global = true, value_enum, default_value_t = FormulationArg::Sparse)]
    formulation: FormulationArg,
    #[command(subcommand)]
    command: Command,
}

#[derive(Clone, Copy, ValueEnum)]
enum Color {
    Auto,
    Always,
    Never,
}

#[derive(Clone, Copy, ValueEnum)]
enum Emit {
    /// The checked model in SI units, as JSON.
    Ir,
    /// The conic program of every robust controller and problem, as canonical text.
    Conic,
}

#[derive(Clone, Copy, ValueEnum)]
enum FormulationArg {
    Sparse,
    Condensed,
}

static FORMULATION: std::sync::OnceLock<aro::control::aro_mpc::Formulation> =
    std::sync::OnceLock::new();

#[derive(Clone, Copy, ValueEnum)]
enum DualisationArg {
    /// Simplified sets: intersected boxes merged, implied rows dropped, l1 epigraphs for boxes.
    Compact,
    /// Every polyhedral set as `G xi <= h`, dualised by LP duality (thesis eq. 12).
    Polyhedral,
}

impl From<DualisationArg> for aro::robust::Dualisation {
    fn from(d: DualisationArg) -> Self {
        match d {
            DualisationArg::Compact => aro::robust::Dualisation::Compact,
            DualisationArg::Polyhedral => aro::robust::Dualisation::Polyhedral,
        }
    }
}

#[derive(Subcommand)]
enum Command {
    /// Parse and check model files: names, shapes, dimensions and units.
    Check {
        /// Model files (`.aro`).
        #[arg(required = true)]
        files: Vec<PathBuf>,
        /// Print the result as JSON.
        #[arg(long)]
        json: bool,
    },
    /// Check a model and print its lowered form.
    Lower {
        file: PathBuf,
        /// What to print.
        #[arg(long, value_enum, default_value_t = Emit::Ir)]
        emit: Emit,
    },
    /// Solve every robust controller of a model and write its explicit control laws.
    Solve {
        file: PathBuf,
        /// How uncertainty sets are dualised.
        #[arg(long, value_enum, default_value_t = DualisationArg::Compact)]
        dualisation: DualisationArg,
        /// Folder for the laws (`<controller>.laws.json`); default: print a summary only.
        #[arg(long, value_name = "DIR")]
        out: Option<PathBuf>,
        /// Print the laws as JSON on standard output.
        #[arg(long)]
        json: bool,
    },
    /// Solve every robust controller, then check each robust constraint over its sets directly.
    Certify {
        file: PathBuf,
        #[arg(long, value_enum, default_value_t = DualisationArg::Compact)]
        dualisation: DualisationArg,
    },
    /// Time parsing, lowering and solving of a model's aro-MPC controllers against the control
    /// horizon (M = P), or of generated systems against their number of states.
    Bench {
        /// A model with an aro-MPC controller; omit with `--states`.
        file: Option<PathBuf>,
        /// Control horizons to time (M = P).
        #[arg(long, value_delimiter = ',', default_value = "10,20,30,40,50")]
        horizons: Vec<usize>,
        /// Instead of a file: generated systems with these numbers of states (and as many
        /// inputs and factors), at the first horizon given.
        #[arg(long, value_delimiter = ',')]
        states: Vec<usize>,
        /// Runs per point; the median is reported.
        #[arg(long, default_value_t = 3)]
        repeat: usize,
        /// The aro-MPC controller to time (default: the first one the file declares).
        #[arg(long, value_name = "NAME")]
        controller: Option<String>,
    },
    /// Run every `closed_loop` and `horizon_sweep` simulation of a model (linear and ODE
    /// plants) and report the thesis's Table 2 metrics for each controller and scenario.
    Simulate {
        file: PathBuf,
        /// Folder for `<simulation>.json`, `.md`, `.trajectories.json` and the SVG figures.
        #[arg(long, value_name = "DIR")]
        out: Option<PathBuf>,
        /// Print the results as JSON.
        #[arg(long)]
        json: bool,
    },
    /// Check a model, report everything it declares, and run its simulations, writing their
    /// tables and figures (into `out/<model name>` unless `--out` says otherwise).
    Run {
        file: PathBuf,
        /// Folder for the tables and figures.
        #[arg(long, value_name = "DIR")]
        out: Option<PathBuf>,
        /// Print the report as JSON.
        #[arg(long)]
        json: bool,
    },
}

struct RealFs;

impl FileSystem for RealFs {
    fn read(&self, path: &Path) -> Option<String> {
        std::fs::read_to_string(path).ok()
    }
}

fn stdlib_dir(opt: Option<PathBuf>) -> PathBuf {
    if let Some(p) = opt.or_else(|| std::env::var_os("ARO_STDLIB").map(PathBuf::from)) {
        return p;
    }
    // An installed binary looks beside itself; a build in the source tree finds the tree's.
    if let Ok(exe) = std::env::current_exe() {
        for anc in exe.ancestors().skip(1).take(4) {
            let cand = anc.join("stdlib");
            if cand.join("mpc.aro").is_file() {
                return cand;
            }
        }
    }
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("stdlib")
}

/// Loads and checks; prints diagnostics. `Err(code)` when the run must stop.
fn load_and_check(
    files: &[PathBuf],
    stdlib: &Path,
    color: bool,
    json: bool,
) -> Result<(ir::Model, imports::SourceMap, usize), ExitCode> {
    let mut roots = Vec::new();
    for f in files {
        match std::fs::read_to_string(f) {
            Ok(t) => roots.push((f.clone(), t)),
            Err(e) => {
                eprintln!("error: cannot read {}: {e}", f.display());
                return Err(ExitCode::from(2));
            }
        }
    }
    let loaded = imports::load(&roots, stdlib, &RealFs);
    let json_file = files
        .first()
        .map(|f| f.display().to_string())
        .unwrap_or_default();
    let mut errors = loaded.errors;
    let (model, check_errors) = check::check(&loaded.modules);
    errors.extend(check_errors);
    errors.sort_by_key(|e| (e.span.file, e.span.start));
    if !errors.is_empty() {
        if json {
            let out = serde_json::json!({ "file": json_file, "ok": false, "errors": diagnostics::to_json(&loaded.sources, &errors) });
            println!("{}", serde_json::to_string_pretty(&out).unwrap_or_default());
        } else {
            eprint!("{}", diagnostics::render(&loaded.sources, &errors, color));
            eprintln!(
                "error: {} error{} found",
                errors.len(),
                if errors.len() == 1 { "" } else { "s" }
            );
        }
        return Err(ExitCode::from(1));
    }
    let n = loaded.sources.files.len();
    Ok((model, loaded.sources, n))
}

fn summary(m: &ir::Model) -> serde_json::Value {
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

fn print_report(m: &ir::Model) {
    use aro::check::eval::plural;
    for s in &m.systems {
        println!(
            "system {}: {}, {}, {}",
            s.name,
            plural(s.states.size, "state"),
            plural(s.inputs.size, "input"),
            plural(s.disturbances.size, "disturbance")
        );
    }
    for u in &m.uncertainty_sets {
        println!(
            "uncertainty {}: over {}",
            u.name,
            plural(u.dim, "parameter")
        );
    }
    for c in &m.controllers {
        println!(
            "controller {}: {:?} on {}, M = {}, P = {}",
            c.name, c.kind, c.system, c.control_horizon, c.prediction_horizon
        );
    }
    for p in &m.problems {
        println!(
            "problem {}: {}, {}",
            p.name,
            plural(p.vars.len(), "variable"),
            plural(p.constraints.len(), "constraint block")
        );
    }
    for p in &m.plants {
        println!("plant {}", p.name);
    }
    for s in &m.simulations {
        println!(
            "simulation {}: {} steps, controllers {}, scenarios {}",
            s.name,
            s.steps,
            s.controllers.join(", "),
            s.scenarios.join(", ")
        );
    }
    for f in &m.flowsheets {
        println!(
            "flowsheet {}: {}, {}, {}, {}",
            f.name,
            plural(f.streams.len(), "stream"),
            plural(f.blocks.len(), "block"),
            plural(f.specs.len(), "spec"),
            plural(f.calculators.len(), "calculator")
        );
    }
    for s in &m.studies {
        println!("study {} on {}", s.name, s.flowsheet);
    }
}

/// Stack for the thread that parses and checks: the passes recurse over the syntax tree, whose
/// depth the parser bounds (`MAX_NESTING`, `MAX_CHAIN`) but which can still be deep.
const STACK_BYTES: usize = 256 << 20;

fn main() -> ExitCode {
    let cli = Cli::parse();
    match std::thread::Builder::new()
        .stack_size(STACK_BYTES)
        .spawn(move || run(cli))
    {
        Ok(h) => h.join().unwrap_or(ExitCode::from(101)),
        Err(e) => {
            eprintln!("error: cannot start the checker thread: {e}");
            ExitCode::from(101)
        }
    }
}

fn run(cli: Cli) -> ExitCode {
    let _ = FORMULATION.set(match cli.formulation {
        FormulationArg::Sparse => aro::control::aro_mpc::Formulation::Sparse,
        FormulationArg::Condensed => aro::control::aro_mpc::Formulation::Condensed,
    });
    let stdlib = stdlib_dir(cli.stdlib);
    let color = match cli.color {
        Color::Always => true,
        Color::Never => false,
        Color::Auto => std::io::stderr().is_terminal(),
    };
    match cli.command {
        Command::Check { files, json } => {
            // Each file is its own model (with what it uses); one file's names do not clash
            // with another's.
            let mut worst = ExitCode::SUCCESS;
            let mut failed = 0;
            for f in &files {
                match load_and_check(std::slice::from_ref(f), &stdlib, color, json) {
                    Ok((m, _, n)) => {
                        if json {
                            let out = serde_json::json!({ "file": f.display().to_string(), "ok": true, "files": n, "errors": [], "summary": summary(&m) });
                            println!("{}", serde_json::to_string_pretty(&out).unwrap_or_default());
                        } else {
                            println!(
                                "ok: {} ({n} file{} checked)",
                                f.display(),
                                if n == 1 { "" } else { "s" }
                            );
                        }
                    }
                    Err(code) => {
                        failed += 1;
                        if code == ExitCode::from(2) || worst == ExitCode::SUCCESS {
                            worst = code;
                        }
                    }
                }
            }
            if failed > 0 && files.len() > 1 && !json {
                eprintln!("error: {failed} of {} files have errors", files.len());
            }
            worst
        }
        Command::Lower { file, emit } => match load_and_check(&[file], &stdlib, color, false) {
            Ok((m, src, _)) => {
                match emit {
                    Emit::Ir => println!("{}", ir_dump(&m)),
                    Emit::Conic => match aro::robust::conic_dump(&m, formulation()) {
                        Ok(text) => print!("{text}"),
                        Err(e) => return lower_error(&e, &src),
                    },
                }
                ExitCode::SUCCESS
            }
            Err(code) => code,
        },
        Command::Solve {
            file,
            dualisation,
            out,
            json,
        } => match load_and_check(&[file], &stdlib, color, false) {
            Ok((m, src, _)) => solve_cmd(&m, &src, dualisation.into(), out.as_deref(), json, false),
            Err(code) => code,
        },
        Command::Certify { file, dualisation } => {
            match load_and_check(&[file], &stdlib, color, false) {
                Ok((m, src, _)) => solve_cmd(&m, &src, dualisation.into(), None, false, true),
                Err(code) => code,
            }
        }
        Command::Bench {
            file,
            horizons,
            states,
            repeat,
            controller,
        } => bench_cmd(
            file.as_deref(),
            &horizons,
            &states,
            repeat.max(1),
            controller.as_deref(),
            &stdlib,
            color,
        ),
        Command::Simulate { file, out, json } => {
            match load_and_check(&[file], &stdlib, color, json) {
                Ok((m, _, _)) => simulate_cmd(&m, out.as_deref(), json),
                Err(code) => code,
            }
        }
        Command::Run { file, out, json } => {
            match load_and_check(std::slice::from_ref(&file), &stdlib, color, json) {
                Ok((m, _, _)) => {
                    if !json {
                        print_report(&m);
                    }
                    let mut results = Vec::new();
                    if !m.simulations.is_empty() {
                        let out = out.unwrap_or_else(|| {
                            let stem = file.file_stem().map_or_else(
                                || "model".to_string(),
                                |s| s.to_string_lossy().into_owned(),
                            );
                            PathBuf::from("out").join(stem)
                        });
                        if !json {
                            println!();
                        }
                        results = match simulations(&m, Some(&out), json) {
                            Ok(r) => r,
                            Err(code) => return code,
                        };
                    }
                    if json {
                        let mut v = summary(&m);
                        v["results"] = serde_json::Value::Array(results);
                        println!("{}", serde_json::to_string_pretty(&v).unwrap_or_default());
                    }
                    ExitCode::SUCCESS
                }
                Err(code) => code,
            }
        }
    }
}

/// The formulation chosen on the command line.
fn formulation() -> aro::control::aro_mpc::Formulation {
    FORMULATION
        .get()
        .copied()
        .unwrap_or(aro::control::aro_mpc::Formulation::Sparse)
}

fn print_size(label: &str, r: &aro::control::aro_mpc::SolveReport) {
    let s = &r.size;
    let rounds = if r.rounds > 1 {
        format!(" over {} row-generation rounds", r.rounds)
    } else {
        String::new()
    };
    println!(
        "  {label}: {} variables, {} constraints ({} equalities, {} inequalities, {} second-order cones), {} nonzeros; {:?} in {} iterations{rounds}, {:.3} s",
        s.variables, s.constraints, s.equality_rows, s.inequality_rows, s.soc_cones, s.nonzeros, r.status, r.iterations, r.seconds
    );
}

fn solve_cmd(
    m: &ir::Model,
    sources: &imports::SourceMap,
    mode: aro::robust::Dualisation,
    out: Option<&Path>,
    json: bool,
    certify: bool,
) -> ExitCode {
    let ctls = aro::control::aro_controllers(m, formulation());
    if ctls.is_empty() && m.problems.is_empty() {
        eprintln!("error: the model declares no aro-MPC controller or robust problem to solve");
        return ExitCode::from(1);
    }
    let mut failed = false;
    let mut solutions = Vec::new();
    for p in &m.problems {
        let pp = match aro::robust::problem::lower_problem(m, p) {
            Ok(pp) => pp,
            Err(e) => return lower_error(&e, sources),
        };
        let t0 = std::time::Instant::now();
        let (cp, sol) = pp.solve(mode);
        let report = aro::control::aro_mpc::SolveReport {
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
        match sol.status {
            aro::conic::SolveStatus::Optimal | aro::conic::SolveStatus::AlmostOptimal => {
                let z = &sol.x[..pp.program.vars.len()];
                let ps = pp.solution(z, sol.objective);
                if !json {
                    println!("problem {}: objective {}", p.name, ps.objective);
                    print_size("solve", &report);
                    println!("  total {:.3} s", t0.elapsed().as_secs_f64());
                    for (n, v) in &ps.here_and_now {
                        println!("  {n} = {v:?}");
                    }
                }
                if certify && !certify_report(&pp.program, z) {
                    failed = true;
                }
                if let Some(dir) = out {
                    let path = dir.join(format!("{}.solution.json", p.name));
                    let text = serde_json::to_string_pretty(&ps).unwrap_or_default();
                    if let Err(e) =
                        std::fs::create_dir_all(dir).and_then(|_| std::fs::write(&path, text))
                    {
                        eprintln!("error: cannot write {}: {e}", path.display());
                        return ExitCode::from(2);
                    }
                }
                solutions.push(serde_json::to_value(&ps).unwrap_or_default());
            }
            aro::conic::SolveStatus::Infeasible => {
                eprintln!("error: problem {} is infeasible: no decision rules meet every constraint for every parameter in the sets", p.name);
                for (c, w) in aro::control::aro_mpc::culprits(&cp, &sol.z).iter().take(5) {
                    eprintln!("  {c} (weight {w:.3})");
                }
                failed = true;
            }
            s => {
                eprintln!(
                    "error: problem {}: the solver stopped with status {s:?}",
                    p.name
                );
                failed = true;
            }
        }
    }
    let mut all = Vec::new();
    for a in &ctls {
        let t0 = std::time::Instant::now();
        match a.solve(mode) {
            Ok((laws, z, report)) => {
                if !json {
                    println!(
                        "controller {}: M = {}, P = {}, objective {}",
                        a.name, laws.control_horizon, laws.prediction_horizon, report.objective
                    );
                    print_size("solve", &report);
                    if let Some(t) = &report.tie_break {
                        print_size("tie-break", t);
                        if !matches!(
                            t.status,
                            aro::conic::SolveStatus::Optimal
                                | aro::conic::SolveStatus::AlmostOptimal
                        ) {
                            eprintln!("warning: controller {}: the tie-break solve failed; the laws keep the first solve's slopes", a.name);
                        }
                    }
                    println!("  total {:.3} s", t0.elapsed().as_secs_f64());
                }
                if certify && !certify_report(&a.program, &z) {
                    failed = true;
                }
                if let Some(dir) = out {
                    let path = dir.join(format!("{}.laws.json", a.name));
                    let text = serde_json::to_string_pretty(&laws).unwrap_or_default();
                    if let Err(e) =
                        std::fs::create_dir_all(dir).and_then(|_| std::fs::write(&path, text))
                    {
                        eprintln!("error: cannot write {}: {e}", path.display());
                        return ExitCode::from(2);
                    }
                    if !json {
                        println!("  laws written to {}", path.display());
                    }
                }
                all.push(laws);
            }
            Err(e) => {
                eprintln!("error: controller {}: {e}", a.name);
                failed = true;
            }
        }
    }
    if json {
        let out = serde_json::json!({ "controllers": all, "problems": solutions });
        println!("{}", serde_json::to_string_pretty(&out).unwrap_or_default());
    }
    if failed {
        ExitCode::from(1)
    } else {
        ExitCode::SUCCESS
    }
}

/// Prints the certificate of a solution; `false` when a robust constraint is violated.
fn certify_report(prog: &aro::robust::RobustProgram, z: &[f64]) -> bool {
    match aro::robust::certify::certify(prog, z) {
        Ok(c) => {
            let v = c.violation();
            let row = if c.worst_inequality.max(0.0) >= c.worst_equality_residual {
                &c.worst_inequality_row
            } else {
                &c.worst_equality_row
            };
            println!("  certificate: {} robust rows checked over their sets, largest violation {v:.3e} ({row})", c.rows_checked);
            if v > 1e-7 {
                println!("  FAILED: a robust constraint is violated by more than 1e-7");
                return false;
            }
            true
        }
        Err(e) => {
            eprintln!("error: certification failed: {e}");
            false
        }
    }
}

/// A problem that checks but cannot be lowered (not affine in its uncertain parameters).
fn lower_error(e: &aro::robust::problem::LowerError, sources: &imports::SourceMap) -> ExitCode {
    let err = aro::error::Error::new(aro::error::codes::UNSUPPORTED, e.message.clone(), e.span)
        .label("in this constraint");
    eprint!(
        "{}",
        diagnostics::render(sources, &[err], std::io::stderr().is_terminal())
    );
    ExitCode::from(1)
}

fn simulate_cmd(m: &ir::Model, out: Option<&Path>, json: bool) -> ExitCode {
    if m.simulations.is_empty() {
        eprintln!("error: the model declares no simulation");
        return ExitCode::from(1);
    }
    match simulations(m, out, json) {
        Ok(all) => {
            if json {
                println!("{}", serde_json::to_string_pretty(&all).unwrap_or_default());
            }
            ExitCode::SUCCESS
        }
        Err(code) => code,
    }
}

/// Runs every simulation of `m`, printing its table unless `json`, and writing tables and
/// figures into `out`; the results as JSON values.
fn simulations(
    m: &ir::Model,
    out: Option<&Path>,
    json: bool,
) -> Result<Vec<serde_json::Value>, ExitCode> {
    use aro::control::{figures, simulate};
    let write = |dir: &Path, name: &str, text: &str| -> bool {
        match std::fs::create_dir_all(dir).and_then(|_| std::fs::write(dir.join(name), text)) {
            Ok(()) => true,
            Err(e) => {
                eprintln!("error: cannot write {}: {e}", dir.join(name).display());
                false
            }
        }
    };
    let mut all = Vec::new();
    for sim in &m.simulations {
        let bar = indicatif::ProgressBar::new(simulate::run_count(m, sim) as u64);
        bar.set_style(
            indicatif::ProgressStyle::with_template(
                "{prefix} [{bar:30}] {pos}/{len} runs, {elapsed} (about {eta} left)",
            )
            .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar())
            .progress_chars("=> "),
        );
        bar.set_prefix(sim.name.clone());
        let progress = || bar.inc(1);
        let outcome = simulate::simulate(m, sim, &progress);
        bar.finish_and_clear();
        let outcome = match outcome {
            Ok(o) => o,
            Err(e) => {
                eprintln!("error: simulation {}: {e}", sim.name);
                return Err(ExitCode::from(1));
            }
        };
        let md = simulate::markdown(&outcome.rows);
        if !json {
            println!("simulation {} ({} intervals)\n\n{md}", sim.name, sim.steps);
        }
        if let Some(dir) = out {
            let text = serde_json::to_string_pretty(&outcome.rows).unwrap_or_default();
            let traces = serde_json::to_string(&outcome.traces).unwrap_or_default();
            let mut ok = write(dir, &format!("{}.json", sim.name), &text)
                && write(dir, &format!("{}.md", sim.name), &md)
                && write(dir, &format!("{}.trajectories.json", sim.name), &traces);
            let svgs = match sim.kind {
                ir::SimulationKind::ClosedLoop => figures::trajectories(&sim.name, &outcome),
                ir::SimulationKind::HorizonSweep { .. } => {
                    figures::sweep(&sim.name, &outcome.rows).map(|s| vec![(sim.name.clone(), s)])
                }
            };
            match svgs {
                Ok(svgs) => {
                    for (stem, svg) in svgs {
                        ok = ok && write(dir, &format!("{stem}.svg"), &svg);
                        if ok && !json {
                            println!("wrote {}", dir.join(format!("{stem}.svg")).display());
                        }
                    }
                }
                Err(e) => {
                    eprintln!("error: simulation {}: {e}", sim.name);
                    ok = false;
                }
            }
            if !ok {
                return Err(ExitCode::from(2));
            }
            if !json {
                println!();
            }
        }
        all.push(serde_json::json!({ "simulation": sim.name, "rows": outcome.rows }));
    }
    Ok(all)
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    let n = v.len();
    if n % 2 == 1 {
        v[n / 2]
    } else {
        (v[n / 2 - 1] + v[n / 2]) / 2.0
    }
}

/// A stable n-state system with n inputs and a factor per state, as model text.
fn generated_model(n: usize, m: usize) -> String {
    let mat = |f: &dyn Fn(usize, usize) -> f64| {
        (0..n)
            .map(|i| {
                (0..n)
                    .map(|j| format!("{}", f(i, j)))
                    .collect::<Vec<_>>()
                    .join(", ")
            })
            .collect::<Vec<_>>()
            .join("; ")
    };
    let a = mat(&|i, j| {
        if i == j {
            0.8
        } else if j == i + 1 {
            0.1
        } else if i == j + 1 {
            -0.05
        } else {
            0.0
        }
    });
    let b = mat(&|i, j| {
        if i == j {
            0.5
        } else if j == i + 1 {
            0.05
        } else {
            0.0
        }
    });
    format!(
        "system g {{\n  state x[{n}]\n  input u[{n}]\n  A = [{a}]\n  B = [{b}]\n  D = eye({n})\n  -0.5 <= x <= 10\n  -1.5 <= u <= 1.5\n}}\n\
         uncertainty s = bounded_factor(factors: {n}, beta: 1, phi0: eye({n}), phi1: eye({n}), initial: ones({n}) +- 0.05, error: +- 0.05)\n\
         controller c = aro_mpc(g, s, control_horizon: {m}, q: ones({n}), w: 0.1 * ones({n}), r: zeros({n}))\n"
    )
}

fn bench_cmd(
    file: Option<&Path>,
    horizons: &[usize],
    states: &[usize],
    repeat: usize,
    controller: Option<&str>,
    stdlib: &Path,
    color: bool,
) -> ExitCode {
    // Each point: (label, model text, horizon override).
    let mut points: Vec<(String, PathBuf, String, Option<usize>)> = Vec::new();
    if !states.is_empty() {
        let m = horizons.first().copied().unwrap_or(10);
        for &n in states {
            points.push((
                format!("{n} states, M = {m}"),
                PathBuf::from("generated.aro"),
                generated_model(n, m),
                None,
            ));
        }
    } else if let Some(f) = file {
        let text = match std::fs::read_to_string(f) {
            Ok(t) => t,
            Err(e) => {
                eprintln!("error: cannot read {}: {e}", f.display());
                return ExitCode::from(2);
            }
        };
        for &m in horizons {
            points.push((format!("M = {m}"), f.to_path_buf(), text.clone(), Some(m)));
        }
    } else {
        eprintln!("error: give a model file or `--states`");
        return ExitCode::from(2);
    }
    println!(
        "{:<22} {:>10} {:>12} {:>10} {:>10} {:>11} {:>12} {:>12} {:>9}",
        "point",
        "variables",
        "constraints",
        "nonzeros",
        "nnz(L)",
        "factor (s)",
        "iterations",
        "median (s)",
        "ratio"
    );
    let mut base: Option<f64> = None;
    for (label, path, text, horizon) in points {
        let mut times = Vec::new();
        let mut size = None;
        let mut last = None;
        // Interior-point iterations of the first solve and of the tie-break (deterministic).
        let mut iterations = (0, 0);
        for _ in 0..repeat {
            let t0 = std::time::Instant::now();
            let loaded = imports::load(&[(path.clone(), text.clone())], stdlib, &RealFs);
            let (mut model, errors) = check::check(&loaded.modules);
            if !loaded.errors.is_empty() || !errors.is_empty() {
                let mut all = loaded.errors.clone();
                all.extend(errors);
                eprint!("{}", diagnostics::render(&loaded.sources, &all, color));
                return ExitCode::from(1);
            }
            // One controller: the one named, or the first aro-MPC controller.
            let Some(name) = controller.map(str::to_string).or_else(|| {
                model
                    .controllers
                    .iter()
                    .find(|c| c.kind == ir::ControllerKind::AroMpc)
                    .map(|c| c.name.clone())
            }) else {
                eprintln!("error: {} declares no aro-MPC controller", path.display());
                return ExitCode::from(1);
            };
            model
                .controllers
                .retain(|c| c.name == name && c.kind == ir::ControllerKind::AroMpc);
            if model.controllers.is_empty() {
                eprintln!(
                    "error: no aro-MPC controller `{name}` in {}",
                    path.display()
                );
                return ExitCode::from(1);
            }
            if let Some(m) = horizon {
                for c in &mut model.controllers {
                    c.control_horizon = m;
                    c.prediction_horizon = m;
                }
            }
            for a in aro::control::aro_controllers(&model, formulation()) {
                match a.solve(aro::robust::Dualisation::Compact) {
                    Ok((_, _, r)) => {
                        size = Some(r.size.clone());
                        iterations = (
                            r.iterations,
                            r.tie_break.as_ref().map_or(0, |t| t.iterations),
                        );
                        last = Some(a);
                    }
                    Err(e) => {
                        eprintln!("error: {e}");
                        return ExitCode::from(1);
                    }
                }
            }
            times.push(t0.elapsed().as_secs_f64());
        }
        let med = median(times);
        let ratio = med / *base.get_or_insert(med);
        let s = size.unwrap_or(aro::conic::ProgramSize {
            variables: 0,
            constraints: 0,
            equality_rows: 0,
            inequality_rows: 0,
            soc_cones: 0,
            soc_rows: 0,
            nonzeros: 0,
        });
        // The KKT system of the whole counterpart: the factor's size and one factorisation.
        let (nnz_l, factor) = last.map_or((0, 0.0), |a: aro::control::aro_mpc::AroMpc| {
            let cp = a.program.lower(aro::robust::Dualisation::Compact);
            let (_, _, l, t) = aro::conic::kkt_fill(&cp);
            (l, t)
        });
        let iters = format!("{} + {}", iterations.0, iterations.1);
        println!(
            "{label:<22} {:>10} {:>12} {:>10} {:>10} {:>11.4} {:>12} {:>12.3} {:>9.2}",
            s.variables, s.constraints, s.nonzeros, nnz_l, factor, iters, med, ratio
        );
    }
    ExitCode::SUCCESS
}

fn ir_dump(m: &ir::Model) -> String {
    aro::ir::dump(m)
}
