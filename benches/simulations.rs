//! Wall time of every simulation of `models/cs1.aro` (what `aro run models/cs1.aro` spends
//! its time on), measured twice in the same run: as a baseline, each (scenario, controller,
//! horizon) point after the other, every counterpart solved and every run given the
//! tie-break's laws; then as `aro run` does it, with the points in parallel, the counterparts
//! met again reused from one cache for the whole run, a sweep's longer horizons settled by the
//! infeasibility proof of a shorter one, and runs whose factors vanish given laws without the
//! tie-break. The results must be equal (the CPU-time columns and the culprits a proof names
//! aside), PM to 1e-5 relative: without the tie-break a run whose factors vanish differs by
//! the solver's tolerance. Run with `cargo bench --bench simulations` (about five minutes on
//! two cores); `ARO_BENCH_MODEL` names another model.

use aro::control::closed_loop::LawCache;
use aro::control::simulate::{simulate_with, Outcome, Row};
use aro::control::ControlError;
use std::path::Path;
use std::time::Instant;

fn rows_without_times(o: &Outcome) -> Vec<Row> {
    o.rows
        .iter()
        .map(|r| Row {
            offline_seconds: 0.0,
            online_seconds: 0.0,
            reused_counterparts: 0,
            runs_without_tie_break: 0,
            // Which proof shows an infeasibility may differ: an infeasible point is compared
            // by its kind alone.
            failure: r.failure.as_ref().map(|f| {
                if f.is_infeasible() {
                    ControlError::NotEvaluated
                } else {
                    f.clone()
                }
            }),
            ..r.clone()
        })
        .collect()
}

fn main() {
    let path = std::env::var("ARO_BENCH_MODEL").unwrap_or_else(|_| "models/cs1.aro".into());
    let checked =
        aro::driver::check_file(Path::new(&path), Path::new("stdlib"), &aro::driver::RealFs)
            .expect("model readable");
    assert!(checked.ok(), "{path} checks");
    let m = checked.model;
    let run = |cache: &LawCache, parallel: bool| -> (f64, Vec<Vec<Row>>) {
        let t0 = Instant::now();
        let rows = m
            .simulations
            .iter()
            .map(|sim| {
                let o = simulate_with(&m, sim, &|| {}, cache, parallel).expect("simulates");
                rows_without_times(&o)
            })
            .collect();
        (t0.elapsed().as_secs_f64(), rows)
    };
    let (base, base_rows) = run(&LawCache::baseline(), false);
    let cache = LawCache::default();
    let (fast, fast_rows) = run(&cache, true);
    let count = |rows: &[Vec<Row>]| rows.iter().map(Vec::len).sum::<usize>();
    assert_eq!(count(&base_rows), count(&fast_rows), "row counts differ");
    let mut differ = 0;
    let mut pm_change: f64 = 0.0;
    for (a, b) in base_rows.iter().flatten().zip(fast_rows.iter().flatten()) {
        let same_pm = (a.pm.is_nan() && b.pm.is_nan()) || (a.pm - b.pm).abs() <= 1e-5 * a.pm.abs();
        if a.pm.is_finite() && b.pm.is_finite() {
            pm_change = pm_change.max((a.pm - b.pm).abs() / a.pm.abs());
        }
        let (a0, b0) = (
            Row {
                pm: 0.0,
                ..a.clone()
            },
            Row {
                pm: 0.0,
                ..b.clone()
            },
        );
        // Debug text: equal rows, infeasible ones included.
        if !same_pm || format!("{a0:?}") != format!("{b0:?}") {
            differ += 1;
            eprintln!("differs:\n  baseline {a:?}\n  reusing  {b:?}");
        }
    }
    assert!(differ == 0, "reusing counterparts changed {differ} rows");
    println!(
        "simulations of {path} ({} simulations; largest relative PM change {pm_change:.1e})",
        m.simulations.len()
    );
    println!("{:<48} {:>10} {:>8}", "", "wall (s)", "ratio");
    println!(
        "{:<48} {:>10.1} {:>8.2}",
        "baseline: points in turn, every solve, tie-breaks", base, 1.0
    );
    println!(
        "{:<48} {:>10.1} {:>8.2}",
        format!(
            "parallel, {} reused, {} settled by proofs",
            cache.reused(),
            cache.proven()
        ),
        fast,
        fast / base
    );
}
