//! `aro run`: the stages the driver orders (simulations, flowsheets, studies) run in turn,
//! their reports printed and their files written, the run's failures reported in words or in
//! the driver's JSON document.

use super::output::{default_out, load, report_failures, write_file, Output};
use super::simulate::simulations;
use super::study::study_result;
use aro::base::SourceMap;
use aro::diagnostics;
use aro::driver::run::{self, Exit, RunFailures, Stage};
use aro::driver::{self, report};
use std::path::{Path, PathBuf};

/// The arguments of `aro run`.
pub struct RunArgs {
    pub file: PathBuf,
    /// Folder for the tables and figures (default: `out/<model name>`).
    pub out: Option<PathBuf>,
    /// Studies to run (default: every study).
    pub study: Vec<String>,
    pub no_studies: bool,
    /// `k/n`: the shard of each sweep and Monte-Carlo study to evaluate.
    pub shard: Option<String>,
    pub threads: Option<usize>,
}

/// What the stages of a run share: the model, where its files go and how it prints.
struct RunCtx<'a> {
    file: &'a Path,
    c: &'a driver::Checked,
    out: PathBuf,
    o: &'a Output,
}

/// `aro run`: checks a model, prints what it declares, then runs the stages the driver lists,
/// in its order, and reports every failure at the end.
pub fn run_cmd(args: &RunArgs, stdlib: &Path, o: &Output) -> Exit {
    let shard = match args
        .shard
        .as_deref()
        .map(aro::study::Shard::parse)
        .transpose()
    {
        Ok(s) => s.unwrap_or(aro::study::Shard::ALL),
        Err(e) => {
            eprintln!("error: {e}");
            return Exit::Usage;
        }
    };
    if let Some(t) = args.threads {
        // Solves are computation alone: threads beyond the cores only wait for them.
        let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
        if t > 4 * cores {
            eprintln!(
                "error: `--threads {t}`: this machine has {cores} cores; give at most {}",
                4 * cores
            );
            return Exit::Usage;
        }
        if t == 0
            || rayon::ThreadPoolBuilder::new()
                .num_threads(t)
                .build_global()
                .is_err()
        {
            eprintln!("error: `--threads {t}`: give one or more threads");
            return Exit::Usage;
        }
    }
    let c = match load(&args.file, stdlib, o) {
        Ok(c) => c,
        Err(code) => return code,
    };
    if run::nothing_to_run(&c.model) {
        let e = aro::error::Error::new(
            aro::error::codes::NOTHING_TO_RUN,
            "the model declares nothing to run (no system, problem, controller, simulation, flowsheet or study)",
            Default::default(),
        );
        return o.fail(&args.file, &c.sources, e, Exit::Failure);
    }
    if !o.json {
        print!("{}", driver::report(&c.model));
    }
    let studies = match run::studies_to_run(&c.model, &args.study, args.no_studies) {
        Ok(s) => s,
        Err(run::UnknownStudy(name)) => {
            eprintln!("error: {} has no study `{name}`", args.file.display());
            return Exit::Usage;
        }
    };
    let cx = RunCtx {
        file: &args.file,
        c: &c,
        out: args.out.clone().unwrap_or_else(|| default_out(&args.file)),
        o,
    };
    let mut results = Vec::new();
    let mut failures = RunFailures::default();
    for stage in run::stages(&c.model, !args.no_studies) {
        let done = match stage {
            Stage::Simulations => run_simulations(&cx, &mut results, &mut failures),
            Stage::Flowsheets => run_flowsheets(&cx, &mut results, &mut failures),
            Stage::Studies => run_studies(&cx, &studies, shard, &mut results, &mut failures),
        };
        if let Err(code) = done {
            return code;
        }
    }
    if o.json {
        let (warnings, errors): (Vec<_>, Vec<_>) =
            failures.all().into_iter().partition(|e| e.is_warning());
        let doc = report::RunDocument::new(
            &args.file,
            driver::summary(&c.model),
            results,
            diagnostics::to_json(&c.sources, &errors),
            diagnostics::to_json(&c.sources, &warnings),
        );
        if let Err(e) = o.json_out(&doc) {
            return o.fail(&args.file, &c.sources, *e, Exit::Usage);
        }
        return failures.exit();
    }
    report_run_failures(&c.sources, o.color, &failures)
}

/// The simulation stage: every simulation, its tables and figures written into the output
/// folder.
fn run_simulations(
    cx: &RunCtx<'_>,
    results: &mut Vec<report::RunResult>,
    failures: &mut RunFailures,
) -> Result<(), Exit> {
    if !cx.o.json {
        println!();
    }
    let sim = simulations(cx.file, cx.c, Some(&cx.out), cx.o)?;
    results.extend(sim.results.into_iter().map(report::RunResult::Simulation));
    failures.simulations = sim.failures;
    Ok(())
}

/// The flowsheet stage: converges the model's flowsheets, prints their reports and writes
/// `<flowsheet>.md`, `.json`, `.dot` (and `.svg` when laid out) into the output folder.
fn run_flowsheets(
    cx: &RunCtx<'_>,
    results: &mut Vec<report::RunResult>,
    failures: &mut RunFailures,
) -> Result<(), Exit> {
    let (file, c, o) = (cx.file, cx.c, cx.o);
    if !o.json {
        for fs in c.model.flowsheets.iter().filter(|f| f.is_template()) {
            println!(
                "\nflowsheet {} has an inlet without feed conditions: it runs inside the flowsheets that use it as a block",
                fs.name
            );
        }
    }
    for r in driver::flowsheet::run_flowsheets(&c.model) {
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
                return Err(o.fail(file, &c.sources, e, Exit::Usage));
            }
        };
        let mut texts = vec![("md", &r.markdown), ("json", &json_text), ("dot", &r.dot)];
        if let Some(svg) = &r.svg {
            texts.push(("svg", svg));
        }
        for (ext, text) in texts {
            if let Err(e) = write_file(&cx.out, &format!("{}.{ext}", r.name), text) {
                return Err(o.fail(file, &c.sources, *e, Exit::Usage));
            }
        }
        if !o.json {
            println!("wrote {}", cx.out.join(format!("{}.md", r.name)).display());
        }
        results.push(report::RunResult::Flowsheet(r.json));
        failures.flowsheets.extend(r.errors);
    }
    Ok(())
}

/// The study stage: each study the driver chose, run with its records file, printed and
/// written; then the comparison of those that finished.
fn run_studies(
    cx: &RunCtx<'_>,
    studies: &[&aro::ir::Study],
    shard: aro::study::Shard,
    results: &mut Vec<report::RunResult>,
    failures: &mut RunFailures,
) -> Result<(), Exit> {
    let mut done_studies = Vec::new();
    // The first SIGINT or SIGTERM stops the study after the solves under way; the run then
    // reports what it has, with the interruption (E0802) among its failures.
    let watch = super::interrupt::watch();
    let interrupted = |message: String, at: &aro::ir::Study, label: &str, note: String| {
        aro::error::Error::new(aro::error::codes::INTERRUPTED, message, at.span)
            .label(label)
            .note(note)
    };
    for (k, st) in studies.iter().enumerate() {
        if let Some(sig) = super::interrupt::signalled() {
            // The study the signal arrived in finished anyway; the rest are not begun.
            let rest: Vec<String> = studies[k..]
                .iter()
                .map(|s| format!("`{}`", s.name))
                .collect();
            failures.studies.push(interrupted(
                format!("stopped by {} between studies", super::interrupt::name(sig)),
                st,
                "not run",
                format!("not run: {}; the same command runs them", rest.join(", ")),
            ));
            failures.interrupted = Some(u8::try_from(sig).unwrap_or(2));
            break;
        }
        let records = cx.out.join(driver::study::records_name(st, shard));
        let ro = driver::study::RunOptions {
            shard,
            records: Some(records.clone()),
            progress: !cx.o.json,
            stop: Some(watch.flag()),
        };
        match driver::study::run_study(&cx.c.model, st, &ro) {
            Ok(res) => {
                if !cx.o.json {
                    println!();
                }
                let (v, errs) = study_result(&res, &cx.out, &records, st, cx.o);
                results.push(report::RunResult::Study(v));
                failures.studies.extend(errs);
                done_studies.push(res);
            }
            Err(e) if driver::study::interrupted(&e) => {
                let sig = super::interrupt::signalled().unwrap_or(2);
                failures.studies.push(*e);
                failures.interrupted = Some(u8::try_from(sig).unwrap_or(2));
                break;
            }
            Err(e) => failures.studies.push(*e),
        }
    }
    drop(watch);
    let refs: Vec<&aro::study::StudyResult> = done_studies.iter().collect();
    for (name, md) in aro::study::report::compare(&refs) {
        if !cx.o.json {
            print!("\n{md}");
        }
        if let Err(e) = write_file(&cx.out, &name, &md) {
            return Err(cx.o.fail(cx.file, &cx.c.sources, *e, Exit::Usage));
        }
    }
    if let (Some(sig), None, Some(last)) = (
        super::interrupt::signalled(),
        failures.interrupted,
        studies.last(),
    ) {
        failures.studies.push(interrupted(
            format!(
                "stopped by {} after the last study had finished",
                super::interrupt::name(sig)
            ),
            last,
            "finished before the signal",
            "every file is written".into(),
        ));
        failures.interrupted = Some(u8::try_from(sig).unwrap_or(2));
    }
    Ok(())
}

/// Reports a run's failures in words after its reports: the flowsheets that did not converge,
/// else the studies that failed, then the closed-loop runs that stopped.
fn report_run_failures(sources: &SourceMap, color: bool, failures: &RunFailures) -> Exit {
    let (flows, studies) = (&failures.flowsheets, &failures.studies);
    if !flows.is_empty() {
        eprint!("{}", diagnostics::render(sources, flows, color));
        eprintln!(
            "error: {} flowsheet{} did not converge; the report above gives the last iterate",
            flows.len(),
            if flows.len() == 1 { "" } else { "s" }
        );
    } else if let Some(sig) = failures.interrupted {
        eprint!("{}", diagnostics::render(sources, studies, color));
        eprintln!(
            "error: stopped by {}; the studies that finished before it are written",
            super::interrupt::name(i32::from(sig))
        );
    } else if !studies.is_empty() {
        eprint!("{}", diagnostics::render(sources, studies, color));
        // The studies with an error (one study may have several).
        let mut failing: Vec<(usize, usize)> = studies
            .iter()
            .filter(|e| !e.is_warning())
            .map(|e| (e.span.start, e.span.end))
            .collect();
        failing.dedup();
        let failed = failing.len();
        if failed > 0 {
            eprintln!(
                "error: {failed} stud{} failed or met failures; the reports above say which points",
                if failed == 1 { "y" } else { "ies" }
            );
        }
    }
    report_failures(sources, color, &failures.simulations);
    failures.exit()
}
