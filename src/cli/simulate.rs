//! `aro simulate` and the simulation stage of `aro run`: the driver's simulations run with a
//! progress bar, their tables printed and their files written, the stopped runs sorted by the
//! driver into findings (noted) and failures (reported).

use super::output::{load, report_failures, write_file, Output};
use aro::diagnostics;
use aro::driver::run::{self, Exit};
use aro::driver::{self, report};
use std::path::Path;

/// What the simulations of a model gave: their results, and the closed-loop runs that
/// stopped, as errors at their simulation.
pub struct Simulated {
    pub results: Vec<report::SimulationRows>,
    pub failures: Vec<aro::error::Error>,
}

/// `aro simulate`: runs every simulation of a model, printing its tables (or the JSON document
/// at the end) and writing them with their figures into `out`.
pub fn simulate_cmd(file: &Path, out: Option<&Path>, stdlib: &Path, o: &Output) -> Exit {
    let c = match load(file, stdlib, o) {
        Ok(c) => c,
        Err(code) => return code,
    };
    if c.model.simulations.is_empty() {
        let e = aro::error::Error::new(
            aro::error::codes::NOTHING_TO_RUN,
            "the model declares no simulation",
            Default::default(),
        );
        return o.fail(file, &c.sources, e, Exit::Failure);
    }
    let sim = match simulations(file, &c, out, o) {
        Ok(sim) => sim,
        Err(code) => return code,
    };
    if o.json {
        let doc = report::SimulateDocument::new(
            file,
            sim.results,
            diagnostics::to_json(&c.sources, &sim.failures),
        );
        if let Err(e) = o.json_out(&doc) {
            return o.fail(file, &c.sources, *e, Exit::Usage);
        }
    }
    report_failures(&c.sources, o.color, &sim.failures)
}

/// The progress bar of one simulation: a tick per closed-loop run.
fn progress_bar(m: &aro::ir::Model, sim: &aro::ir::Simulation) -> indicatif::ProgressBar {
    let bar = indicatif::ProgressBar::new(aro::control::simulate::run_count(m, sim) as u64);
    bar.set_style(
        indicatif::ProgressStyle::with_template(
            "{prefix} [{bar:30}] {pos}/{len} runs, {elapsed} (about {eta} left)",
        )
        .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar())
        .progress_chars("=> "),
    );
    bar.set_prefix(sim.name.clone());
    bar
}

/// Runs every simulation of the model, printing its table unless JSON is asked for, and
/// writing tables and figures into `out`. Of the runs that stopped, the driver says which are
/// failures (returned) and which are a sweep's findings (noted on standard error).
pub fn simulations(
    file: &Path,
    c: &driver::Checked,
    out: Option<&Path>,
    o: &Output,
) -> Result<Simulated, Exit> {
    let m = &c.model;
    let mut all = Vec::new();
    let mut failures = Vec::new();
    // Counterparts met again (in another run, simulation or sweep point) are solved once.
    let cache = aro::control::closed_loop::LawCache::default();
    for sim in &m.simulations {
        let bar = progress_bar(m, sim);
        let progress = || bar.inc(1);
        let result = driver::simulate(m, sim, &progress, out.is_some(), o.memory_limit, &cache);
        bar.finish_and_clear();
        let result = match result {
            Ok(r) => r,
            Err(e) if e.code == aro::error::codes::TOO_LARGE => {
                o.errors(file, &c.sources, &[*e]);
                return Err(Exit::Failure);
            }
            Err(e) => return Err(o.fail(file, &c.sources, *e, Exit::Failure)),
        };
        if !o.json {
            println!(
                "simulation {} ({} intervals)\n\n{}",
                result.name, result.steps, result.markdown
            );
        }
        if let Some(dir) = out {
            write_artefacts(file, c, dir, &result, o)?;
        }
        let (found, failed) = run::findings_and_failures(&result);
        if !o.json {
            for line in run::sweep_notes(&found) {
                eprintln!("note: simulation {}: {line}", result.name);
            }
        }
        failures.extend(
            failed
                .iter()
                .map(|f| run::run_failure_error(&result.name, f, sim.span)),
        );
        all.push(report::SimulationRows::from(&result));
    }
    Ok(Simulated {
        results: all,
        failures,
    })
}

/// Writes a simulation's tables, trajectories and figures into `dir`, naming each figure.
fn write_artefacts(
    file: &Path,
    c: &driver::Checked,
    dir: &Path,
    result: &driver::SimulationResult,
    o: &Output,
) -> Result<(), Exit> {
    for a in &result.artefacts {
        if let Err(e) = write_file(dir, &a.name, &a.text) {
            return Err(o.fail(file, &c.sources, *e, Exit::Usage));
        }
        if a.name.ends_with(".svg") && !o.json {
            println!("wrote {}", dir.join(&a.name).display());
        }
    }
    if !o.json {
        println!();
    }
    Ok(())
}
