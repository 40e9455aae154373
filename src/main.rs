//! The `aro` command: argument parsing, file IO and exit codes. Everything else is the library.

use aro::base::SourceMap;
use aro::driver::{self, Settings};
use aro::{diagnostics, ir};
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
    /// Treat warnings as errors: a model with a warning does not check.
    #[arg(long, global = true)]
    deny_warnings: bool,
    /// Memory, in GiB, a robust counterpart may be estimated to need; a larger one is refused
    /// before it is built.
    #[arg(long, global = true, value_name = "GIB", default_value_t = 4.0)]
    memory_limit: f64,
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
    /// Solve every aro-MPC controller and write its explicit laws as dependency-free C99
    /// (`<model>.h`, `<model>.c`): tables and one step function per controller.
    Export {
        file: PathBuf,
        /// Folder for the header and the source (default: `out/<model name>`).
        #[arg(long, value_name = "DIR")]
        out: Option<PathBuf>,
        /// Blocks of laws per controller, solved along its nominal closed loop.
        #[arg(long, default_value_t = 1, value_parser = clap::builder::RangedU64ValueParser::<usize>::new().range(1..=10_000))]
        blocks: usize,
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
        /// Run only these studies (default: every study).
        #[arg(long, value_name = "NAME", value_delimiter = ',')]
        study: Vec<String>,
        /// Run no study: only the simulations and flowsheets.
        #[arg(long)]
        no_studies: bool,
        /// Evaluate shard k of n of each sweep and Monte-Carlo study (every n-th chunk of
        /// samples), for `aro merge` to combine.
        #[arg(long, value_name = "K/N")]
        shard: Option<String>,
        /// Worker threads for studies (default: one per core).
        #[arg(long)]
        threads: Option<usize>,
    },
    /// Combine the records files of the shards of a study (`aro run --shard k/n`) into its
    /// result, as one unsharded run would have written it.
    Merge {
        file: PathBuf,
        /// The study.
        #[arg(long)]
        study: String,
        /// The shards' records files (`<study>.shard-k-of-n.records.jsonl`).
        #[arg(required = true)]
        records: Vec<PathBuf>,
        /// Folder for the result (default: `out/<model>`).
        #[arg(long, value_name = "DIR")]
        out: Option<PathBuf>,
    },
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

/// Where and how results and errors are printed.
struct Output {
    color: bool,
    json: bool,
    deny_warnings: bool,
    /// Bytes a robust counterpart may be estimated to need (`--memory-limit`).
    memory_limit: f64,
}

impl Output {
    /// Prints diagnostics: as one JSON document in the schema of `aro check --json`, or
    /// rendered on standard error with a count.
    fn errors(&self, file: &Path, sources: &SourceMap, errors: &[aro::error::Error]) {
        if self.json {
            let out = serde_json::json!({ "file": file.display().to_string(), "ok": false, "errors": diagnostics::to_json(sources, errors) });
            println!("{out:#}");
        } else {
            eprint!("{}", diagnostics::render(sources, errors, self.color));
            eprintln!(
                "error: {} error{} found",
                errors.len(),
                if errors.len() == 1 { "" } else { "s" }
            );
        }
    }

    /// Prints a JSON document; a value that cannot be serialised is reported, never printed as
    /// empty output.
    fn json_out<T: serde::Serialize>(&self, v: &T) -> Result<(), Box<aro::error::Error>> {
        println!("{}", driver::to_json(v)?);
        Ok(())
    }

    /// Reports an error that is not about a place in the sources (a file that cannot be
    /// written, nothing to run): in words, or as JSON in the schema of `aro check --json`.
    fn fail(&self, file: &Path, sources: &SourceMap, e: aro::error::Error, code: u8) -> ExitCode {
        if self.json {
            let out = serde_json::json!({ "file": file.display().to_string(), "ok": false, "errors": diagnostics::to_json(sources, &[e]) });
            println!("{out:#}");
        } else {
            eprintln!("error: {}", e.message);
        }
        ExitCode::from(code)
    }
}

/// Reads a model file; a file that cannot be read is a usage error (exit code 2), reported as
/// JSON when JSON is asked for.
fn read_root(f: &Path, o: &Output) -> Result<(PathBuf, String), ExitCode> {
    std::fs::read_to_string(f)
        .map(|t| (f.to_path_buf(), t))
        .map_err(|e| {
            let message = format!("cannot read {}: {e}", f.display());
            if o.json {
                let err = aro::error::Error::new(
                    aro::error::codes::IMPORT_NOT_FOUND,
                    message,
                    Default::default(),
                );
                o.errors(f, &SourceMap::default(), &[err]);
            } else {
                eprintln!("error: {message}");
            }
            ExitCode::from(2)
        })
}

/// Loads and checks one model file through the driver; prints diagnostics and gives the exit
/// code when it does not check.
fn load(f: &Path, stdlib: &Path, out: &Output) -> Result<driver::Checked, ExitCode> {
    load_with(f, stdlib, out, false)
}

/// As [`load`]; `warnings_in_document` when the caller prints them in its JSON document
/// (`aro check --json`), so they are not also printed on standard error.
fn load_with(
    f: &Path,
    stdlib: &Path,
    out: &Output,
    warnings_in_document: bool,
) -> Result<driver::Checked, ExitCode> {
    let root = read_root(f, out)?;
    let mut checked = driver::check(&[root], stdlib, &driver::RealFs);
    if out.deny_warnings {
        checked.deny_warnings();
    }
    if !checked.ok() {
        // The warnings too: they may explain the errors.
        if out.json {
            let doc = serde_json::json!({
                "file": f.display().to_string(),
                "ok": false,
                "errors": diagnostics::to_json(&checked.sources, &checked.errors),
                "warnings": diagnostics::to_json(&checked.sources, &checked.warnings),
            });
            println!("{doc:#}");
        } else {
            eprint!(
                "{}",
                diagnostics::render(&checked.sources, &checked.diagnostics(), out.color)
            );
            let n = checked.errors.len();
            eprintln!("error: {n} error{} found", if n == 1 { "" } else { "s" });
        }
        return Err(ExitCode::from(1));
    }
    {
        // Warnings go to standard error, unless the caller's document holds them.
        let shown_elsewhere = out.json && warnings_in_document;
        if !checked.warnings.is_empty() && !shown_elsewhere {
            eprint!(
                "{}",
                diagnostics::render(&checked.sources, &checked.warnings, out.color)
            );
            let n = checked.warnings.len();
            eprintln!(
                "warning: {n} warning{} (`--deny-warnings` makes them errors)",
                if n == 1 { "" } else { "s" }
            );
        }
    }
    Ok(checked)
}

/// Writes a file into `dir`, creating it; reports a failure.
fn write_file(dir: &Path, name: &str, text: &str) -> Result<(), Box<aro::error::Error>> {
    let path = dir.join(name);
    std::fs::create_dir_all(dir)
        .and_then(|_| std::fs::write(&path, text))
        .map_err(|e| {
            Box::new(aro::error::Error::new(
                aro::error::codes::OUTPUT,
                format!("cannot write {}: {e}", path.display()),
                Default::default(),
            ))
        })
}

/// Stack for the thread that parses and checks: the passes recurse over the syntax tree, whose
/// depth the parser bounds (`MAX_NESTING`, `MAX_CHAIN`) but which can still be deep.
const STACK_BYTES: usize = 256 << 20;

fn main() -> ExitCode {
    // A closed pipe (`aro solve model.aro | head -1`) ends the program as it ends any Unix
    // tool, rather than as a panic in `println!`.
    #[cfg(unix)]
    // SAFETY: restores the default action of SIGPIPE before any other thread exists; no
    // handler of the program's own is replaced.
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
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
    let stdlib = stdlib_dir(cli.stdlib);
    let color = match cli.color {
        Color::Always => true,
        Color::Never => false,
        Color::Auto => std::io::stderr().is_terminal(),
    };
    let mut settings = Settings {
        formulation: match cli.formulation {
            FormulationArg::Sparse => aro::control::aro_mpc::Formulation::Sparse,
            FormulationArg::Condensed => aro::control::aro_mpc::Formulation::Condensed,
        },
        memory_limit: cli.memory_limit * (1u64 << 30) as f64,
        ..Settings::default()
    };
    let text = Output {
        color,
        json: false,
        deny_warnings: cli.deny_warnings,
        memory_limit: settings.memory_limit,
    };
    let json = Output {
        color,
        json: true,
        deny_warnings: cli.deny_warnings,
        memory_limit: settings.memory_limit,
    };
    let out_for = |j: bool| if j { &json } else { &text };
    match cli.command {
        Command::Check { files, json } => check_cmd(&files, &stdlib, out_for(json)),
        Command::Lower { file, emit } => {
            let checked = match load(&file, &stdlib, &text) {
                Ok(c) => c,
                Err(code) => return code,
            };
            match emit {
                Emit::Ir => match ir::dump(&checked.model) {
                    Ok(dump) => println!("{dump}"),
                    Err(e) => {
                        let e = aro::error::Error::new(
                            aro::error::codes::OUTPUT,
                            format!("cannot write the model as JSON: {e}"),
                            Default::default(),
                        );
                        return text.fail(&file, &checked.sources, e, 2);
                    }
                },
                Emit::Conic => match driver::conic_dump(&checked.model, settings.formulation) {
                    Ok(dump) => print!("{dump}"),
                    Err(e) => {
                        eprint!("{}", diagnostics::render(&checked.sources, &[*e], color));
                        return ExitCode::from(1);
                    }
                },
            }
            ExitCode::SUCCESS
        }
        Command::Solve {
            file,
            dualisation,
            out,
            json,
        } => {
            settings.dualisation = dualisation.into();
            let o = out_for(json);
            match load(&file, &stdlib, o) {
                Ok(c) => solve_cmd(&file, &c, &settings, out.as_deref(), o, false),
                Err(code) => code,
            }
        }
        Command::Export { file, out, blocks } => {
            let c = match load(&file, &stdlib, &text) {
                Ok(c) => c,
                Err(code) => return code,
            };
            let stem = file
                .file_stem()
                .map_or_else(|| "model".to_string(), |s| s.to_string_lossy().into_owned());
            let out = out.unwrap_or_else(|| default_out(&file));
            match driver::export_c(
                &c.model,
                &stem,
                &file.display().to_string(),
                blocks,
                &settings,
            ) {
                Ok(files) => {
                    for a in &files {
                        if let Err(e) = write_file(&out, &a.name, &a.text) {
                            return text.fail(&file, &c.sources, *e, 2);
                        }
                        println!("wrote {}", out.join(&a.name).display());
                    }
                    ExitCode::SUCCESS
                }
                Err(e) if e.span == Default::default() => text.fail(&file, &c.sources, *e, 1),
                Err(e) => {
                    text.errors(&file, &c.sources, &[*e]);
                    ExitCode::from(1)
                }
            }
        }
        Command::Certify { file, dualisation } => {
            settings.dualisation = dualisation.into();
            match load(&file, &stdlib, &text) {
                Ok(c) => solve_cmd(&file, &c, &settings, None, &text, true),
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
            &settings,
            &text,
        ),
        Command::Simulate { file, out, json } => {
            let o = out_for(json);
            match load(&file, &stdlib, o) {
                Ok(c) => {
                    if c.model.simulations.is_empty() {
                        let e = aro::error::Error::new(
                            aro::error::codes::STRUCTURE,
                            "the model declares no simulation",
                            Default::default(),
                        );
                        return o.fail(&file, &c.sources, e, 1);
                    }
                    match simulations(&file, &c, out.as_deref(), o) {
                        Ok(sim) => {
                            // The results as an array; with a run that stopped, the schema
                            // of `aro check --json` with the results beside.
                            let doc = if sim.failures.is_empty() {
                                serde_json::Value::Array(sim.results)
                            } else {
                                serde_json::json!({
                                    "file": file.display().to_string(),
                                    "ok": false,
                                    "errors": diagnostics::to_json(&c.sources, &sim.failures),
                                    "results": sim.results,
                                })
                            };
                            if json {
                                if let Err(e) = o.json_out(&doc) {
                                    return o.fail(&file, &c.sources, *e, 2);
                                }
                            }
                            report_failures(&c.sources, o.color, &sim.failures)
                        }
                        Err(code) => code,
                    }
                }
                Err(code) => code,
            }
        }
        Command::Merge {
            file,
            study,
            records,
            out,
        } => {
            let c = match load(&file, &stdlib, &text) {
                Ok(c) => c,
                Err(code) => return code,
            };
            let Some(st) = c.model.studies.iter().find(|s| s.name == study) else {
                eprintln!("error: {} has no study `{study}`", file.display());
                return ExitCode::from(2);
            };
            let mut texts = Vec::new();
            for r in &records {
                match std::fs::read_to_string(r) {
                    Ok(t) => texts.push((r.clone(), t)),
                    Err(e) => {
                        eprintln!("error: cannot read {}: {e}", r.display());
                        return ExitCode::from(2);
                    }
                }
            }
            let out = out.unwrap_or_else(|| default_out(&file));
            match driver::study::merge(&c.model, st, &texts) {
                Ok(res) => {
                    let path = out.join(driver::study::records_name(st, aro::study::Shard::ALL));
                    let recs = driver::study::records_text(
                        &c.model,
                        st,
                        aro::study::Shard::ALL,
                        &res.records,
                    );
                    if let Err(e) = write_file(
                        &out,
                        &driver::study::records_name(st, aro::study::Shard::ALL),
                        &recs,
                    ) {
                        return text.fail(&file, &c.sources, *e, 2);
                    }
                    study_done(&res, &out, &path, &text)
                }
                Err(e) => text.fail(&file, &c.sources, *e, 1),
            }
        }
        Command::Run {
            file,
            out,
            json,
            study,
            no_studies,
            shard,
            threads,
        } => {
            let o = out_for(json);
            let shard = match shard.as_deref().map(aro::study::Shard::parse).transpose() {
                Ok(s) => s.unwrap_or(aro::study::Shard::ALL),
                Err(e) => {
                    eprintln!("error: {e}");
                    return ExitCode::from(2);
                }
            };
            if let Some(t) = threads {
                if t == 0
                    || rayon::ThreadPoolBuilder::new()
                        .num_threads(t)
                        .build_global()
                        .is_err()
                {
                    eprintln!("error: `--threads {t}`: give one or more threads");
                    return ExitCode::from(2);
                }
            }
            let c = match load(&file, &stdlib, o) {
                Ok(c) => c,
                Err(code) => return code,
            };
            if !json {
                print!("{}", driver::report(&c.model));
            }
            let mut results = Vec::new();
            let mut failures = Vec::new();
            let out = out.unwrap_or_else(|| default_out(&file));
            for name in &study {
                if !c.model.studies.iter().any(|s| &s.name == name) {
                    eprintln!("error: {} has no study `{name}`", file.display());
                    return ExitCode::from(2);
                }
            }
            if !c.model.simulations.is_empty() {
                if !json {
                    println!();
                }
                match simulations(&file, &c, Some(&out), o) {
                    Ok(sim) => {
                        results = sim.results;
                        failures = sim.failures;
                    }
                    Err(code) => return code,
                };
            }
            let mut flow_failures = Vec::new();
            if !c.model.flowsheets.is_empty() {
                match flowsheets(&file, &c, &out, o) {
                    Ok((res, errs)) => {
                        results.extend(res);
                        flow_failures = errs;
                    }
                    Err(code) => return code,
                }
            }
            let mut study_failures = Vec::new();
            let mut done_studies = Vec::new();
            if !no_studies {
                for st in c
                    .model
                    .studies
                    .iter()
                    .filter(|s| study.is_empty() || study.contains(&s.name))
                {
                    let records = out.join(driver::study::records_name(st, shard));
                    let ro = driver::study::RunOptions {
                        shard,
                        records: Some(records.clone()),
                        progress: !json,
                    };
                    match driver::study::run_study(&c.model, st, &ro) {
                        Ok(res) => {
                            if !json {
                                println!();
                            }
                            let (v, errs) = study_result(&res, &out, &records, st, o);
                            results.push(v);
                            study_failures.extend(errs);
                            done_studies.push(res);
                        }
                        Err(e) => study_failures.push(*e),
                    }
                }
                let refs: Vec<&aro::study::StudyResult> = done_studies.iter().collect();
                for (name, md) in aro::study::report::compare(&refs) {
                    if !json {
                        print!("\n{md}");
                    }
                    if let Err(e) = write_file(&out, &name, &md) {
                        return o.fail(&file, &c.sources, *e, 2);
                    }
                }
            }
            if json {
                let mut all = failures.clone();
                all.extend(flow_failures.iter().cloned());
                all.extend(study_failures.iter().cloned());
                let mut v = driver::summary(&c.model);
                v["results"] = serde_json::Value::Array(results);
                v["file"] = serde_json::Value::String(file.display().to_string());
                v["ok"] = serde_json::Value::Bool(all.is_empty());
                v["errors"] = diagnostics::to_json(&c.sources, &all);
                if let Err(e) = o.json_out(&v) {
                    return o.fail(&file, &c.sources, *e, 2);
                }
                return if all.is_empty() {
                    ExitCode::SUCCESS
                } else {
                    ExitCode::from(1)
                };
            }
            if !flow_failures.is_empty() {
                eprint!(
                    "{}",
                    diagnostics::render(&c.sources, &flow_failures, o.color)
                );
                eprintln!(
                    "error: {} flowsheet{} did not converge; the report above gives the last iterate",
                    flow_failures.len(),
                    if flow_failures.len() == 1 { "" } else { "s" }
                );
                report_failures(&c.sources, o.color, &failures);
                return ExitCode::from(1);
            }
            if !study_failures.is_empty() {
                eprint!(
                    "{}",
                    diagnostics::render(&c.sources, &study_failures, o.color)
                );
                eprintln!(
                    "error: {} stud{} failed or met failures; the reports above say which points",
                    study_failures.len(),
                    if study_failures.len() == 1 {
                        "y"
                    } else {
                        "ies"
                    }
                );
                report_failures(&c.sources, o.color, &failures);
                return ExitCode::from(1);
            }
            report_failures(&c.sources, o.color, &failures)
        }
    }
}

fn default_out(file: &Path) -> PathBuf {
    let stem = file
        .file_stem()
        .map_or_else(|| "model".to_string(), |s| s.to_string_lossy().into_owned());
    PathBuf::from("out").join(stem)
}

/// Prints and writes a study's result; returns its JSON and an error when it met failures or
/// found no feasible point.
fn study_result(
    res: &aro::study::StudyResult,
    out: &Path,
    records: &Path,
    st: &ir::Study,
    o: &Output,
) -> (serde_json::Value, Vec<aro::error::Error>) {
    let mut errors = Vec::new();
    if !o.json {
        print!("{}", aro::study::report::markdown(res));
    }
    match driver::study::write(out, res) {
        Ok(paths) => {
            if !o.json {
                println!(
                    "wrote {} and {}",
                    paths
                        .first()
                        .map_or(String::new(), |p| p.display().to_string()),
                    records.display()
                );
            }
        }
        Err(e) => errors.push(aro::error::Error::new(
            aro::error::codes::OUTPUT,
            e.to_string(),
            st.span,
        )),
    }
    if !res.failures.is_empty() {
        errors.push(
            aro::error::Error::new(
                aro::error::codes::FLOWSHEET,
                format!(
                    "study `{}`: {} of its flowsheet solves failed",
                    res.study,
                    res.failures.len()
                ),
                st.span,
            )
            .label("this study")
            .note("the failed points and samples are listed in its report, with their inputs"),
        );
    }
    if let Some(sr) = &res.search {
        if !sr.found || !sr.finished {
            errors.push(
                aro::error::Error::new(
                    aro::error::codes::FLOWSHEET,
                    format!("study `{}`: {}", res.study, sr.status),
                    st.span,
                )
                .label("this study"),
            );
        }
    }
    (aro::study::report::json(res), errors)
}

fn study_done(res: &aro::study::StudyResult, out: &Path, records: &Path, o: &Output) -> ExitCode {
    print!("{}", aro::study::report::markdown(res));
    match driver::study::write(out, res) {
        Ok(paths) => {
            println!(
                "wrote {} and {}",
                paths
                    .first()
                    .map_or(String::new(), |p| p.display().to_string()),
                records.display()
            );
        }
        Err(e) => {
            eprintln!("error: {e}");
            return ExitCode::from(2);
        }
    }
    let _ = o;
    if res.failures.is_empty() {
        ExitCode::SUCCESS
    } else {
        eprintln!(
            "error: study `{}`: {} of its flowsheet solves failed; the report lists them",
            res.study,
            res.failures.len()
        );
        ExitCode::from(1)
    }
}

/// `aro check`: each file is its own program (with what it uses); one file's names do not
/// clash with another's.
fn check_cmd(files: &[PathBuf], stdlib: &Path, o: &Output) -> ExitCode {
    let mut worst = ExitCode::SUCCESS;
    let mut failed = 0;
    for f in files {
        match load_with(f, stdlib, o, true) {
            Ok(c) => {
                let n = c.file_count();
                if o.json {
                    let out = serde_json::json!({ "file": f.display().to_string(), "ok": true, "files": n, "errors": [], "warnings": diagnostics::to_json(&c.sources, &c.warnings), "summary": driver::summary(&c.model) });
                    if let Err(e) = o.json_out(&out) {
                        worst = o.fail(f, &c.sources, *e, 2);
                    }
                } else {
                    let w = c.warnings.len();
                    println!(
                        "ok: {} ({n} file{} checked{})",
                        f.display(),
                        if n == 1 { "" } else { "s" },
                        match w {
                            0 => String::new(),
                            1 => ", 1 warning".into(),
                            _ => format!(", {w} warnings"),
                        }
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
    if failed > 0 && files.len() > 1 && !o.json {
        eprintln!("error: {failed} of {} files have errors", files.len());
    }
    worst
}

/// Rules printed before the rest are left to the JSON.
const PRINTED_RULES: usize = 24;

/// A problem's decision rules in declared units, grouped by unit.
fn print_rules(rules: &[aro::robust::problem::RuleValue]) {
    if rules.is_empty() {
        return;
    }
    let mut unit: Option<&str> = None;
    for r in rules.iter().take(PRINTED_RULES) {
        if unit != Some(r.declared.unit.as_str()) {
            unit = Some(r.declared.unit.as_str());
            match r.declared.unit.as_str() {
                "" => println!("  decision rules:"),
                u => println!("  decision rules (in {u}, parameters in their declared units):"),
            }
        }
        println!("    {}", r.declared_text());
    }
    if rules.len() > PRINTED_RULES {
        println!(
            "    ... and {} more rules (all of them in the JSON: --json or --out)",
            rules.len() - PRINTED_RULES
        );
    }
}

fn print_size(label: &str, r: &aro::robust::SolveReport) {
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

/// Prints a certificate's line, and `FAILED` when it does not meet the tolerance.
fn print_certification(c: &Option<driver::solve::Certification>) {
    if let Some(c) = c {
        println!(
            "  certificate: {} robust rows checked over their sets, largest violation {:.3e} ({})",
            c.certificate.rows_checked, c.violation, c.row
        );
        if !c.passed {
            println!(
                "  FAILED: a robust constraint is violated by more than {:e}",
                c.tolerance
            );
        }
    }
}

/// Prints the errors of a solve in words (culprits under an infeasibility). A violated
/// certificate is already said by its `FAILED` line.
fn print_solve_errors(
    errors: &[aro::error::Error],
    culprits: &[(aro::conic::RowOrigin, f64)],
    certification: &Option<driver::solve::Certification>,
    sources: &SourceMap,
    color: bool,
) {
    for e in errors {
        if e.code == aro::error::codes::CERTIFICATE && certification.is_some() {
            continue;
        }
        // With its code and source span; an infeasibility whose diagnostic does not place
        // its culprits (a problem's, or a controller's bounds alone) lists the heaviest as notes.
        let mut e = e.clone();
        if e.code == aro::error::codes::INFEASIBLE && e.notes.is_empty() {
            for (c, w) in culprits.iter().take(5) {
                e = e.note(format!("{c} (weight {w:.3})"));
            }
        }
        eprint!(
            "{}",
            diagnostics::render(sources, std::slice::from_ref(&e), color)
        );
    }
}

/// Prints one finished solve in words.
fn print_solved(s: &driver::solve::Solved<'_>, sources: &SourceMap, color: bool) {
    use driver::solve::Solved;
    match s {
        Solved::Problem(ps) => {
            if let Some(sol) = &ps.solution {
                match sol.objective_unit.as_str() {
                    "" => println!("problem {}: objective {}", ps.name, sol.objective),
                    u => println!("problem {}: objective {} {u}", ps.name, sol.objective),
                }
                print_size("solve", &ps.report);
                println!("  total {:.3} s", ps.total_seconds);
                // In the units the variables were declared in.
                for (n, d) in &sol.here_and_now_declared {
                    let unit = if d.unit.is_empty() {
                        String::new()
                    } else {
                        format!(" {}", d.unit)
                    };
                    match d.shape.as_slice() {
                        [] => println!(
                            "  {n} = {}{unit}",
                            d.values.first().copied().unwrap_or(f64::NAN)
                        ),
                        [_] => println!("  {n} = {:?}{unit}", d.values),
                        dims => {
                            let dims: Vec<String> = dims.iter().map(ToString::to_string).collect();
                            println!(
                                "  {n} ({}, row-major) = {:?}{unit}",
                                dims.join(" x "),
                                d.values
                            );
                        }
                    }
                }
                print_rules(&sol.decision_rules);
            }
            print_certification(&ps.certification);
            print_solve_errors(&ps.errors, &ps.culprits, &ps.certification, sources, color);
        }
        Solved::Controller(cs) => {
            if let Some(laws) = &cs.laws {
                println!(
                    "controller {}: M = {}, P = {}, objective {}",
                    cs.name, laws.control_horizon, laws.prediction_horizon, cs.report.objective
                );
                print_size("solve", &cs.report);
                if let Some(t) = &cs.report.tie_break {
                    print_size("tie-break", t);
                    if cs.tie_break_failed {
                        eprintln!("warning: controller {}: the tie-break solve failed; the laws keep the first solve's slopes", cs.name);
                    }
                }
                println!("  total {:.3} s", cs.total_seconds);
            }
            print_certification(&cs.certification);
            print_solve_errors(&cs.errors, &cs.culprits, &cs.certification, sources, color);
        }
    }
}

/// The file a finished solve writes into `--out`: laws of a controller, the solution of a
/// problem.
fn solved_artefact(
    s: &driver::solve::Solved<'_>,
) -> Option<Result<(String, String), Box<aro::error::Error>>> {
    use driver::solve::Solved;
    match s {
        Solved::Problem(ps) => ps
            .solution
            .as_ref()
            .map(|sol| driver::to_json(sol).map(|t| (format!("{}.solution.json", ps.name), t))),
        Solved::Controller(cs) => cs
            .laws
            .as_ref()
            .map(|laws| driver::to_json(laws).map(|t| (format!("{}.laws.json", cs.name), t))),
    }
}

fn solve_cmd(
    file: &Path,
    c: &driver::Checked,
    settings: &Settings,
    out: Option<&Path>,
    o: &Output,
    certify: bool,
) -> ExitCode {
    // The first failure to write a file; nothing more is written after it.
    let mut write_error: Option<Box<aro::error::Error>> = None;
    let mut each = |s: driver::solve::Solved<'_>| {
        if !o.json {
            print_solved(&s, &c.sources, o.color);
        }
        let (Some(dir), None) = (out, &write_error) else {
            return;
        };
        match solved_artefact(&s) {
            Some(Ok((name, text))) => match write_file(dir, &name, &text) {
                Ok(()) if !o.json => {
                    if let driver::solve::Solved::Controller(_) = s {
                        println!("  laws written to {}", dir.join(&name).display());
                    }
                }
                Ok(()) => {}
                Err(e) => write_error = Some(e),
            },
            Some(Err(e)) => write_error = Some(e),
            None => {}
        }
    };
    let outcome = match driver::solve::solve(&c.model, settings, certify, &mut each) {
        Ok(outcome) => outcome,
        Err(e) if e.span == Default::default() => return o.fail(file, &c.sources, *e, 1),
        Err(e) => {
            o.errors(file, &c.sources, &[*e]);
            return ExitCode::from(1);
        }
    };
    if let Some(e) = write_error {
        return o.fail(file, &c.sources, *e, 2);
    }
    let errors = outcome.errors();
    if o.json {
        let v = serde_json::json!({
            "file": file.display().to_string(),
            "ok": errors.is_empty(),
            "errors": diagnostics::to_json(&c.sources, &errors),
            "controllers": outcome.controllers,
            "problems": outcome.problems,
        });
        if let Err(e) = o.json_out(&v) {
            return o.fail(file, &c.sources, *e, 2);
        }
    }
    if errors.is_empty() {
        ExitCode::SUCCESS
    } else {
        ExitCode::from(1)
    }
}

/// What the simulations of a model gave: their results as JSON values, and the closed-loop
/// runs that stopped, as errors at their simulation.
struct Simulated {
    results: Vec<serde_json::Value>,
    failures: Vec<aro::error::Error>,
}

/// Runs every simulation of the model, printing its table unless JSON is asked for, and
/// writing tables and figures into `out`. A closed-loop run that stopped is a failure (the
/// cell of its table keeps the reason); the horizons of a sweep at which no robust controller
/// exists are part of its result, and are noted.
fn simulations(
    file: &Path,
    c: &driver::Checked,
    out: Option<&Path>,
    o: &Output,
) -> Result<Simulated, ExitCode> {
    let m = &c.model;
    let mut all = Vec::new();
    let mut failures = Vec::new();
    // Counterparts met again (in another run, simulation or sweep point) are solved once.
    let cache = aro::control::closed_loop::LawCache::default();
    for sim in &m.simulations {
        let bar = indicatif::ProgressBar::new(aro::control::simulate::run_count(m, sim) as u64);
        bar.set_style(
            indicatif::ProgressStyle::with_template(
                "{prefix} [{bar:30}] {pos}/{len} runs, {elapsed} (about {eta} left)",
            )
            .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar())
            .progress_chars("=> "),
        );
        bar.set_prefix(sim.name.clone());
        let progress = || bar.inc(1);
        let result = driver::simulate(m, sim, &progress, out.is_some(), o.memory_limit, &cache);
        bar.finish_and_clear();
        let result = match result {
            Ok(r) => r,
            Err(e) if e.code == aro::error::codes::TOO_LARGE => {
                o.errors(file, &c.sources, &[*e]);
                return Err(ExitCode::from(1));
            }
            Err(e) => return Err(o.fail(file, &c.sources, *e, 1)),
        };
        if !o.json {
            println!(
                "simulation {} ({} intervals)\n\n{}",
                result.name, result.steps, result.markdown
            );
        }
        if let Some(dir) = out {
            for a in &result.artefacts {
                if let Err(e) = write_file(dir, &a.name, &a.text) {
                    return Err(o.fail(file, &c.sources, *e, 2));
                }
                if a.name.ends_with(".svg") && !o.json {
                    println!("wrote {}", dir.join(&a.name).display());
                }
            }
            if !o.json {
                println!();
            }
        }
        // In a sweep, the horizons without a robust controller are a finding; anything else
        // that stopped a run is a failure, as in a closed loop.
        let (found, failed): (Vec<_>, Vec<_>) = result
            .failures
            .iter()
            .cloned()
            .partition(|f| result.sweep && f.infeasible());
        if !o.json {
            for line in sweep_notes(&found) {
                eprintln!("note: simulation {}: {line}", result.name);
            }
        }
        for f in &failed {
            failures.push(
                aro::error::Error::new(
                    aro::error::codes::SIMULATION,
                    format!("simulation {}: {}", result.name, f.line()),
                    sim.span,
                )
                .label("in this simulation"),
            );
        }
        all.push(serde_json::json!({ "simulation": result.name, "rows": result.rows }));
    }
    Ok(Simulated {
        results: all,
        failures,
    })
}

/// The stopped points of a sweep, a line per controller and scenario with the horizons as
/// ranges (`M = 10..21, 23`) and the first reason.
fn sweep_notes(failures: &[driver::RunFailure]) -> Vec<String> {
    let first = |m: &str| m.lines().next().unwrap_or_default().trim().to_string();
    let mut groups: Vec<(&str, &str, Vec<usize>, &str)> = Vec::new();
    for f in failures {
        let m = f.horizon.unwrap_or(0);
        match groups
            .iter_mut()
            .find(|g| g.0 == f.controller && g.1 == f.scenario && first(g.3) == first(&f.message))
        {
            Some(g) => g.2.push(m),
            None => groups.push((&f.controller, &f.scenario, vec![m], &f.message)),
        }
    }
    groups
        .into_iter()
        .map(|(c, sc, mut ms, why)| {
            ms.sort_unstable();
            let mut ranges: Vec<String> = Vec::new();
            let mut i = 0;
            while i < ms.len() {
                let mut j = i;
                while j + 1 < ms.len() && ms[j + 1] == ms[j] + 1 {
                    j += 1;
                }
                ranges.push(if j > i {
                    format!("{}..{}", ms[i], ms[j])
                } else {
                    ms[i].to_string()
                });
                i = j + 1;
            }
            let why = why.lines().next().unwrap_or_default().trim();
            format!(
                "controller {c} on scenario {sc} at M = {}: {why}",
                ranges.join(", ")
            )
        })
        .collect()
}

/// Reports the closed-loop runs that stopped (after the results were printed and written).
/// Converges the model's flowsheets, prints their reports and writes `<flowsheet>.md`, `.json`
/// and `.dot` into `out`. Returns the JSON results and the errors of flowsheets that failed.
fn flowsheets(
    file: &Path,
    c: &driver::Checked,
    out: &Path,
    o: &Output,
) -> Result<(Vec<serde_json::Value>, Vec<aro::error::Error>), ExitCode> {
    if !o.json {
        for fs in c.model.flowsheets.iter().filter(|f| f.is_template()) {
            println!(
                "\nflowsheet {} has an inlet without feed conditions: it runs inside the flowsheets that use it as a block",
                fs.name
            );
        }
    }
    let runs = driver::flowsheet::run_flowsheets(&c.model);
    let mut results = Vec::new();
    let mut errors = Vec::new();
    for r in runs {
        if !o.json {
            println!("\n{}", r.markdown);
        }
        let json_text = match serde_json::to_string_pretty(&r.json) {
            Ok(t) => t + "\n",
            Err(e) => {
                let e = aro::error::Error::new(
                    aro::error::codes::OUTPUT,
                    format!("cannot write the flowsheet result as JSON: {e}"),
                    Default::default(),
                );
                return Err(o.fail(file, &c.sources, e, 2));
            }
        };
        let svg = r.svg.clone().unwrap_or_default();
        for (ext, text) in [
            ("md", &r.markdown),
            ("json", &json_text),
            ("dot", &r.dot),
            ("svg", &svg),
        ] {
            if ext == "svg" && r.svg.is_none() {
                continue;
            }
            if let Err(e) = write_file(out, &format!("{}.{ext}", r.name), text) {
                return Err(o.fail(file, &c.sources, *e, 2));
            }
        }
        if !o.json {
            println!("wrote {}", out.join(format!("{}.md", r.name)).display());
        }
        results.push(r.json);
        errors.extend(r.errors);
    }
    Ok((results, errors))
}

fn report_failures(sources: &SourceMap, color: bool, failures: &[aro::error::Error]) -> ExitCode {
    if failures.is_empty() {
        return ExitCode::SUCCESS;
    }
    // Each at its simulation, with its code.
    eprint!("{}", diagnostics::render(sources, failures, color));
    eprintln!(
        "error: {} closed-loop run{} stopped; the tables say why",
        failures.len(),
        if failures.len() == 1 { "" } else { "s" }
    );
    ExitCode::from(1)
}

#[allow(clippy::too_many_arguments)]
fn bench_cmd(
    file: Option<&Path>,
    horizons: &[usize],
    states: &[usize],
    repeat: usize,
    controller: Option<&str>,
    stdlib: &Path,
    settings: &Settings,
    o: &Output,
) -> ExitCode {
    use driver::bench;
    let root = match file {
        Some(f) if states.is_empty() => match read_root(f, o) {
            Ok(r) => Some(r),
            Err(code) => return code,
        },
        _ => None,
    };
    if states.is_empty() && root.is_none() {
        eprintln!("error: give a model file or `--states`");
        return ExitCode::from(2);
    }
    let points = bench::points(
        root.as_ref().map(|(p, t)| (p.as_path(), t.as_str())),
        horizons,
        states,
    );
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
    for p in &points {
        let row = match bench::time_point(p, controller, repeat, stdlib, &driver::RealFs, settings)
        {
            Ok(r) => r,
            Err(bench::BenchError::Check(c)) => {
                eprint!("{}", diagnostics::render(&c.sources, &c.errors, o.color));
                return ExitCode::from(1);
            }
            Err(bench::BenchError::Other(e)) => {
                eprintln!("error: {}", e.message);
                return ExitCode::from(1);
            }
        };
        let med = row.median_seconds;
        let ratio = med / *base.get_or_insert(med);
        let s = &row.size;
        let iters = format!("{} + {}", row.iterations.0, row.iterations.1);
        println!(
            "{:<22} {:>10} {:>12} {:>10} {:>10} {:>11.4} {:>12} {:>12.3} {:>9.2}",
            row.label,
            s.variables,
            s.constraints,
            s.nonzeros,
            row.nnz_l,
            row.factor_seconds,
            iters,
            med,
            ratio
        );
    }
    ExitCode::SUCCESS
}
