//! `aro solve`, `aro certify` and `aro export`: robust controllers and problems solved through
//! the driver, printed in words or as the driver's JSON document, their laws and solutions
//! written.

use super::output::{default_out, load, write_file, Output};
use aro::base::SourceMap;
use aro::diagnostics;
use aro::driver::run::Exit;
use aro::driver::{self, report, Settings};
use std::path::Path;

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

/// Prints the size of a solved conic program and how its solve went, on one line.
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

/// `aro solve` (and, with `certify`, `aro certify`): solves every robust problem and aro-MPC
/// controller of a checked model, printing each as it finishes (or the JSON document at the
/// end) and writing its laws or solution into `out`.
pub fn solve_cmd(
    file: &Path,
    c: &driver::Checked,
    settings: &Settings,
    out: Option<&Path>,
    o: &Output,
    certify: bool,
) -> Exit {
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
        Err(e) if e.span == Default::default() => {
            return o.fail(file, &c.sources, *e, Exit::Failure)
        }
        Err(e) => {
            o.errors(file, &c.sources, &[*e]);
            return Exit::Failure;
        }
    };
    if let Some(e) = write_error {
        return o.fail(file, &c.sources, *e, Exit::Usage);
    }
    let errors = outcome.errors();
    if o.json {
        let v =
            report::SolveDocument::new(file, &outcome, diagnostics::to_json(&c.sources, &errors));
        if let Err(e) = o.json_out(&v) {
            return o.fail(file, &c.sources, *e, Exit::Usage);
        }
    }
    Exit::of_errors(&errors)
}

/// `aro export`: solves every aro-MPC controller and writes its explicit laws as C99 into
/// `out` (default: `out/<model name>`).
pub fn export_cmd(
    file: &Path,
    out: Option<&Path>,
    blocks: usize,
    stdlib: &Path,
    settings: &Settings,
    text: &Output,
) -> Exit {
    let c = match load(file, stdlib, text) {
        Ok(c) => c,
        Err(code) => return code,
    };
    let stem = file
        .file_stem()
        .map_or_else(|| "model".to_string(), |s| s.to_string_lossy().into_owned());
    let out = out.map_or_else(|| default_out(file), Path::to_path_buf);
    match driver::export_c(
        &c.model,
        &stem,
        &file.display().to_string(),
        blocks,
        settings,
    ) {
        Ok(files) => {
            for a in &files {
                if let Err(e) = write_file(&out, &a.name, &a.text) {
                    return text.fail(file, &c.sources, *e, Exit::Usage);
                }
                println!("wrote {}", out.join(&a.name).display());
            }
            Exit::Success
        }
        Err(e) if e.span == Default::default() => text.fail(file, &c.sources, *e, Exit::Failure),
        Err(e) => {
            text.errors(file, &c.sources, &[*e]);
            Exit::Failure
        }
    }
}
