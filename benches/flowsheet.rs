//! Flowsheet convergence on the generated 30-unit train (three interacting recycles, two
//! design specs solved together) and on the sulfuric acid plant of `models/acid.aro` (46
//! units, three recycle components, two specs, fifteen calculators): cold from nothing, and
//! warm from the solution of a neighbouring case (the feed 1 % higher), as studies run it. The
//! baseline, timed in the same run, is the seven-unit equilibrium converter of
//! `models/converter.aro` (no recycle, no spec). Medians over the repeats;
//! `cargo bench --bench flowsheet`.

use aro::flowsheet::{self, thermo::Thermo, Method, Options, Solution};
use aro::ir::Model;
use std::path::Path;
use std::time::Instant;

fn model(text: &str, path: &str) -> Model {
    let c = aro::driver::check(
        &[(Path::new(path).to_path_buf(), text.to_string())],
        Path::new("stdlib"),
        &aro::driver::RealFs,
    );
    assert!(
        c.errors.is_empty(),
        "{}",
        aro::diagnostics::render(&c.sources, &c.errors, false)
    );
    c.model
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

/// Median seconds of `f` over `n` runs, the median share of each run spent inside unit
/// operations, and the last result.
fn time(n: usize, f: &mut dyn FnMut() -> Solution) -> (f64, f64, Solution) {
    let mut t = Vec::new();
    let mut share = Vec::new();
    let mut last = None;
    for _ in 0..n {
        let c = Instant::now();
        let s = f();
        let dt = c.elapsed().as_secs_f64();
        t.push(dt);
        share.push(s.unit_seconds / dt);
        last = Some(s);
    }
    (median(t), median(share), last.expect("at least one run"))
}

fn main() {
    let n = 41;
    let conv = model(
        &std::fs::read_to_string("models/converter.aro").expect("shipped model"),
        "models/converter.aro",
    );
    let th_c = Thermo::new(&conv.components);
    let base = model(&aro::driver::bench::generated_flowsheet(822.0), "train.aro");
    let next = model(
        &aro::driver::bench::generated_flowsheet(830.22),
        "train.aro",
    );
    let th = Thermo::new(&base.components);
    let (t_base, _, _) = time(n, &mut || {
        flowsheet::solve(&conv, &conv.flowsheets[0], &th_c, &Options::default(), None).unwrap()
    });
    println!(
        "baseline: converter, 7 units, no loop: median {:.3} ms",
        t_base * 1e3
    );
    // The acid plant, cold and warm from OP1 to an air flow 1 % higher.
    let text = std::fs::read_to_string("models/acid.aro").expect("shipped model");
    let plant = model(&text, "models/acid.aro");
    let moved = model(
        &text.replace("mass_flow: 23730 kg/h,", "mass_flow: 23967.3 kg/h,"),
        "models/acid.aro",
    );
    let find = |m: &Model| m.flowsheets.iter().position(|f| f.name == "acid").unwrap();
    let th_p = Thermo::new(&plant.components);
    let fs = &plant.flowsheets[find(&plant)];
    let opt = Options::for_flowsheet(fs);
    let (t_cold, u_cold, cold) = time(11, &mut || {
        flowsheet::solve(&plant, fs, &th_p, &opt, None).unwrap()
    });
    assert!(cold.converged, "{:?}", cold.error);
    let fs2 = &moved.flowsheets[find(&moved)];
    let (t_warm, u_warm, warm) = time(n, &mut || {
        flowsheet::solve(&moved, fs2, &th_p, &opt, Some(&cold)).unwrap()
    });
    assert!(warm.converged, "{:?}", warm.error);
    println!(
        "acid plant: cold median {:.3} ms ({:.1} x baseline, {} unit evaluations, {:.0} % in units), warm median {:.3} ms ({:.1} x baseline, {} unit evaluations, {:.0} % in units)",
        t_cold * 1e3,
        t_cold / t_base,
        cold.unit_evaluations,
        100.0 * u_cold,
        t_warm * 1e3,
        t_warm / t_base,
        warm.unit_evaluations,
        100.0 * u_warm
    );
    for (label, method, with_tears) in [
        (
            "wegstein",
            Method::Wegstein {
                q_min: -5.0,
                q_max: 0.0,
            },
            false,
        ),
        ("broyden", Method::Broyden, false),
        ("direct", Method::Direct, false),
        ("broyden, specs with the tears", Method::Broyden, true),
    ] {
        let opt = Options {
            method,
            specs_with_tears: with_tears,
            ..Options::default()
        };
        let (t_cold, u_cold, cold) = time(n, &mut || {
            flowsheet::solve(&base, &base.flowsheets[0], &th, &opt, None).unwrap()
        });
        assert!(cold.converged, "{label}: {:?}", cold.error);
        let (t_warm, u_warm, warm) = time(n, &mut || {
            flowsheet::solve(&next, &next.flowsheets[0], &th, &opt, Some(&cold)).unwrap()
        });
        assert!(warm.converged, "{label}: {:?}", warm.error);
        println!(
            "{label:>8}: cold median {:.3} ms ({:.1} x baseline, {} unit evaluations, {:.0} % in units), warm median {:.3} ms ({:.1} x baseline, {} unit evaluations, {:.0} % in units); warm / cold {:.2}",
            t_cold * 1e3,
            t_cold / t_base,
            cold.unit_evaluations,
            100.0 * u_cold,
            t_warm * 1e3,
            t_warm / t_base,
            warm.unit_evaluations,
            100.0 * u_warm,
            t_warm / t_cold
        );
    }
}
