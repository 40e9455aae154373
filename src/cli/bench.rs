//! `aro bench`: the driver's benchmark points timed and printed as a table.

use super::output::{read_root, Output};
use aro::diagnostics;
use aro::driver::run::Exit;
use aro::driver::{self, Settings};
use std::path::Path;

/// Times each point of `aro bench` (a model's controller at each horizon, or generated
/// systems by number of states) and prints a row per point with its ratio to the first.
#[allow(clippy::too_many_arguments)]
pub fn bench_cmd(
    file: Option<&Path>,
    horizons: &[usize],
    states: &[usize],
    repeat: usize,
    controller: Option<&str>,
    stdlib: &Path,
    settings: &Settings,
    o: &Output,
) -> Exit {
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
        return Exit::Usage;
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
                return Exit::Failure;
            }
            Err(bench::BenchError::Other(e)) => {
                eprintln!("error: {}", e.message);
                return Exit::Failure;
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
    Exit::Success
}
