//! The flowsheet backend against independent answers: thermodynamic data against a second
//! source, the SO2 oxidation equilibrium against its derived constants, the equilibrium
//! converter against the derived design table, recycles against closed forms, tear sets
//! against enumeration, and balances on every unit.

mod common;

use aro::flowsheet::{self, thermo::Thermo, Options, Solution};
use aro::ir::Model;
use std::path::Path;

fn load(path: &str) -> Model {
    let (m, sources, errors) = common::check_file(Path::new(path));
    assert!(
        errors.is_empty(),
        "{}",
        aro::diagnostics::render(&sources, &errors, false)
    );
    m
}

fn load_text(text: &str) -> Model {
    let (m, sources, errors) = common::check_text(Path::new("test.aro"), text);
    assert!(
        errors.is_empty(),
        "{}",
        aro::diagnostics::render(&sources, &errors, false)
    );
    m
}

fn run(m: &Model, name: &str, opt: &Options) -> Solution {
    let fs = m
        .flowsheets
        .iter()
        .find(|f| f.name == name)
        .expect("flowsheet");
    let th = Thermo::new(&m.components);
    flowsheet::solve(m, fs, &th, opt, None).expect("solves")
}

fn output(s: &Solution, name: &str) -> f64 {
    s.outputs
        .iter()
        .find(|(n, _)| n == name)
        .unwrap_or_else(|| panic!("output {name}"))
        .1
}

#[test]
fn equilibrium_converter_matches_the_derived_design_table() {
    let m = load("models/converter.aro");
    let s = run(&m, "converter", &Options::default());
    assert!(s.converged, "{:?}", s.error);
    let got: Vec<f64> = (1..=4)
        .map(|k| output(&s, &format!("conversion_{k}")))
        .collect();
    let t1 = s.results[0]["T_out"] - 273.15;
    eprintln!("conversions {got:?}, bed 1 outlet {t1} C");
    let want = [0.695, 0.933, 0.980, 0.9879];
    for (g, w) in got.iter().zip(want) {
        assert!((g - w).abs() <= 0.0005, "conversion {g} against {w}");
    }
    assert!(
        (t1 - 622.0).abs() <= 0.5,
        "bed 1 outlet {t1} C against 622 C"
    );
}

/// Mass and energy balances of every block: component masses in and out (reactions conserve
/// mass, not moles), and enthalpy in plus the duty equal to enthalpy out.
#[test]
fn converter_balances_close_on_every_bed_and_cooler() {
    let m = load("models/converter.aro");
    let s = run(&m, "converter", &Options::default());
    common::assert_balances(&m, "converter", &s);
}

/// NASA polynomials of McBride, Gordon and Reno (NASA TM-4513, 1993), low range, as a second
/// source for the NIST Shomate data in stdlib (the high ranges are in stdlib itself).
const NASA_LOW: [(&str, [f64; 7], f64); 3] = [
    (
        "SO2",
        [
            3.2665338,
            0.0053237902,
            6.8437552e-07,
            -5.2810047e-09,
            2.5590454e-12,
            -36908.148,
            9.66465108,
        ],
        1000.0,
    ),
    (
        "SO3",
        [
            2.5780385,
            0.014556335,
            -9.1764173e-06,
            -7.9203022e-10,
            1.9709473e-12,
            -48931.753,
            12.2651384,
        ],
        1000.0,
    ),
    (
        "H2O",
        [
            4.19864056,
            -0.0020364341,
            6.52040211e-06,
            -5.48797062e-09,
            1.77197817e-12,
            -30293.7267,
            -0.849032208,
        ],
        1000.0,
    ),
];

fn nasa(a: &[f64; 7], t: f64) -> (f64, f64) {
    let r = aro::flowsheet::thermo::R;
    let cp = r * (a[0] + a[1] * t + a[2] * t * t + a[3] * t.powi(3) + a[4] * t.powi(4));
    let h = r
        * t
        * (a[0]
            + a[1] * t / 2.0
            + a[2] * t * t / 3.0
            + a[3] * t.powi(3) / 4.0
            + a[4] * t.powi(4) / 5.0
            + a[5] / t);
    (cp, h)
}

#[test]
fn shipped_gas_data_agree_with_a_second_source_and_join_continuously() {
    let m = load("models/converter.aro");
    let th = Thermo::new(&m.components);
    let sp = |name: &str| th.species.iter().find(|s| s.name == name).expect("species");
    for (name, a, t_hi) in NASA_LOW {
        let s = sp(name);
        let (lo, _) = s.t_range().unwrap();
        let h298 = nasa(&a, 298.15).1;
        let mut t = lo.max(300.0);
        while t <= t_hi {
            let (cp, h) = nasa(&a, t);
            let cp_ours = s.cp(t).unwrap();
            let dh_ours = s.h(t).unwrap() - s.h(298.15).unwrap_or(s.h(lo).unwrap());
            assert!(
                (cp_ours - cp).abs() <= 0.005 * cp,
                "{name} Cp at {t} K: {cp_ours} against {cp}"
            );
            if lo <= 298.15 {
                assert!(
                    (dh_ours - (h - h298)).abs() <= 200.0,
                    "{name} H - H298 at {t} K: {dh_ours} against {}",
                    h - h298
                );
            }
            t += 50.0;
        }
    }
    // Every join is continuous in H and S: the value just below equals the value just above.
    for s in &th.species {
        let Some((lo, hi)) = s.t_range() else {
            continue;
        };
        for t in [500.0, 700.0, 1200.0] {
            if t > lo && t < hi {
                let (a, b) = (t - 1e-7, t + 1e-7);
                assert!(
                    (s.h(a).unwrap() - s.h(b).unwrap()).abs() < 1e-3,
                    "{} H jumps at {t} K",
                    s.name
                );
                assert!(
                    (s.s(a).unwrap() - s.s(b).unwrap()).abs() < 1e-5,
                    "{} S jumps at {t} K",
                    s.name
                );
            }
        }
    }
    // The enthalpy of formation is the value at 298.15 K.
    // (to the rounding of the published coefficients, about 1 J/mol)
    assert!((sp("SO2").h(298.15).unwrap() + 296_842.2).abs() < 2.0);
    assert!((sp("H2O").h(298.15).unwrap() + 241_826.4).abs() < 2.0);
    // Outside the data is an error, not an extrapolation.
    assert!(sp("SO2").h(250.0).is_err());
    assert!(sp("N2").h(2500.0).is_err());
}

#[test]
fn so2_oxidation_equilibrium_constant_matches_the_derived_values() {
    let m = load("models/converter.aro");
    let th = Thermo::new(&m.components);
    let sp = |name: &str| th.species.iter().find(|s| s.name == name).expect("species");
    let log10_k = |t: f64| {
        let dg = sp("SO3").g(t).unwrap() - sp("SO2").g(t).unwrap() - 0.5 * sp("O2").g(t).unwrap();
        // K on the 1 bar standard state, turned into Kp in atm^-0.5 as the notes give it.
        -dg / (aro::flowsheet::thermo::R * t) / std::f64::consts::LN_10 + 0.5 * 1.01325f64.log10()
    };
    // Derived from the same NIST data (engineering notes): 2.460 / 1.540 / 0.828; the fit
    // 5142.5 / T - 4.8865 holds to 0.002 over 650-950 K.
    for (t, want) in [(700.0, 2.460), (800.0, 1.540), (900.0, 0.828)] {
        assert!(
            (log10_k(t) - want).abs() < 0.003,
            "log10 K at {t} K: {} against {want}",
            log10_k(t)
        );
    }
    for t in [650.0, 750.0, 850.0, 950.0] {
        assert!((log10_k(t) - (5142.5 / t - 4.8865)).abs() < 0.003);
    }
    // The textbook form 4956 / T - 4.678 agrees to about 0.06 over a converter's range.
    for t in [700.0, 800.0, 900.0] {
        assert!((log10_k(t) - (4956.0 / t - 4.678)).abs() < 0.065);
    }
    // Heat of reaction at 298 K from the formation enthalpies.
    let dh = sp("SO3").h(298.15).unwrap()
        - sp("SO2").h(298.15).unwrap()
        - 0.5 * sp("O2").h(298.15).unwrap();
    assert!((dh + 98_923.2).abs() < 1.0, "{dh}");
}

const BED: &str = "
use stdlib::components
use stdlib::units
flowsheet bed {
  stream gas = feed(T: 700 K, P: 1.3 bar, molar_flow: 822 kmol/h, mole_frac: {SO2: 0.10, O2: 0.11, N2: 0.79})
  stream out, out_eq
  stream gas2 = feed(T: 700 K, P: 1.3 bar, molar_flow: 822 kmol/h, mole_frac: {SO2: 0.10, O2: 0.11, N2: 0.79})
  block R = ConverterBed(feed: gas, product: out, activity: ACTIVITY, catalyst: 4.8 m^3)
  block Q = EquilibriumBed(feed: gas2, product: out_eq)
}
";

/// The same rate law integrated independently: RK4 in the extent itself, with small fixed
/// steps along the volume.
fn bed_by_rk4(m: &Model, activity: f64, volume: f64) -> f64 {
    let th = Thermo::new(&m.components);
    let idx = |n: &str| m.components.iter().position(|c| c.name == n).unwrap();
    let (so2, o2, so3) = (idx("SO2"), idx("O2"), idx("SO3"));
    let total = 822.0 / 3.6;
    let mut n0 = vec![0.0; m.components.len()];
    n0[so2] = 0.10 * total;
    n0[o2] = 0.11 * total;
    n0[idx("N2")] = 0.79 * total;
    let h = th.enthalpy_flow(&n0, 700.0).unwrap();
    let p = 1.3e5 / 101_325.0;
    let sp = |name: &str| th.species.iter().find(|s| s.name == name).unwrap().clone();
    let (s2, s3, so) = (sp("SO2"), sp("SO3"), sp("O2"));
    let rate = |x: f64| -> f64 {
        let mut n = n0.clone();
        n[so2] -= x;
        n[o2] -= 0.5 * x;
        n[so3] += x;
        let t = th.temperature(&n, h, 750.0).unwrap();
        let tot: f64 = n.iter().sum();
        let (p2, po, p3) = (n[so2] / tot * p, n[o2] / tot * p, n[so3] / tot * p);
        let dg = s3.g(t).unwrap() - s2.g(t).unwrap() - 0.5 * so.g(t).unwrap();
        let kp = (-dg / (aro::flowsheet::thermo::R * t)).exp() * (101_325.0f64 / 1e5).sqrt();
        let k1 = (12.07 - 31000.0 / (1.987 * t)).exp();
        activity * 540.0 * 1000.0 * k1 * (p2 * po - p3 * po.sqrt() / kp) / p2.sqrt()
    };
    let steps = 20_000;
    let dv = volume / steps as f64;
    let mut x = 0.0;
    for _ in 0..steps {
        let k1 = rate(x);
        let k2 = rate(x + 0.5 * dv * k1);
        let k3 = rate(x + 0.5 * dv * k2);
        let k4 = rate(x + dv * k3);
        x += dv * (k1 + 2.0 * k2 + 2.0 * k3 + k4) / 6.0;
    }
    x / n0[so2]
}

#[test]
fn kinetic_bed_matches_an_independent_integration_and_tends_to_equilibrium() {
    for activity in [0.5, 2.0] {
        let m = load_text(&BED.replace("ACTIVITY", &activity.to_string()));
        let s = run(&m, "bed", &Options::default());
        assert!(s.converged, "{:?}", s.error);
        let conv = s.results[0]["conversion"];
        let rk4 = bed_by_rk4(&m, activity, 4.8);
        assert!(
            (conv - rk4).abs() < 1e-6,
            "activity {activity}: {conv} against RK4 {rk4}"
        );
        assert!(conv > 0.05 && conv <= s.results[1]["conversion"] + 1e-12);
        common::assert_balances(&m, "bed", &s);
    }
    let m = load_text(&BED.replace("ACTIVITY", "1000"));
    let s = run(&m, "bed", &Options::default());
    let (kin, eq) = (s.results[0]["conversion"], s.results[1]["conversion"]);
    assert!(
        (kin - eq).abs() < 1e-6,
        "a very active bed reaches equilibrium: {kin} against {eq}"
    );
    assert!((s.results[0]["approach"] - 1.0).abs() < 1e-5);
    // Fed straight from a furnace (1298 K), the bed is at its (small) equilibrium almost at
    // once; the integration ends there instead of shrinking its steps without end.
    let hot = BED
        .replace("ACTIVITY", "2")
        .replace("T: 700 K", "T: 1298 K");
    let m = load_text(&hot);
    let s = run(&m, "bed", &Options::default());
    assert!(s.converged, "{:?}", s.error);
    let (kin, eq) = (s.results[0]["conversion"], s.results[1]["conversion"]);
    assert!(
        eq < 0.1 && (kin - eq).abs() < 1e-5 * eq,
        "{kin} against {eq}"
    );
}

const RECYCLE: &str = "
use stdlib::components
use stdlib::units
flowsheet loop1 {
  stream feed = feed(T: 300 K, P: 2 bar, molar_flow: 100 mol/s, mole_frac: {N2: 0.79, O2: 0.21})
  stream mixed, hot, rec, product
  block M = Mixer(feeds: [feed, rec], product: mixed)
  block H = Heater(feed: mixed, product: hot, T_out: 400 K)
  block S = Splitter(feed: hot, a: rec, b: product, fraction_a: RATIO)
}
";

#[test]
fn a_recycle_converges_to_its_closed_form_with_every_accelerator() {
    let r = 0.9;
    let m = load_text(&RECYCLE.replace("RATIO", &r.to_string()));
    let th = Thermo::new(&m.components);
    let fs = &m.flowsheets[0];
    let idx = |n: &str| fs.streams.iter().position(|s| s.name == n).unwrap();
    // Steady state: the loop carries F / (1 - r), the product F at 400 K; the mixer's
    // temperature closes the energy balance of F at 300 K and rF / (1 - r) at 400 K.
    let f = 100.0;
    let total = f / (1.0 - r);
    let y = |k: usize, n: f64| {
        let mut v = vec![0.0; m.components.len()];
        let c = |name: &str| m.components.iter().position(|c| c.name == name).unwrap();
        v[c("N2")] = 0.79 * n;
        v[c("O2")] = 0.21 * n;
        let _ = k;
        v
    };
    let h_mix = th.enthalpy_flow(&y(0, f), 300.0).unwrap()
        + th.enthalpy_flow(&y(0, total - f), 400.0).unwrap();
    let t_mix = th.temperature(&y(0, total), h_mix, 350.0).unwrap();
    let mut iterations = Vec::new();
    for method in [
        flowsheet::Method::Direct,
        flowsheet::Method::Wegstein {
            q_min: -5.0,
            q_max: 0.0,
        },
        flowsheet::Method::Broyden,
    ] {
        let opt = Options {
            method,
            max_iter: 1000,
            ..Options::default()
        };
        let s = run(&m, "loop1", &opt);
        assert!(s.converged, "{method:?}: {:?}", s.error);
        assert_eq!(s.loops.len(), 1);
        assert_eq!(s.loops[0].tears.len(), 1);
        let mixed = &s.streams[idx("mixed")];
        assert!(
            (mixed.total() - total).abs() <= 1e-7 * total,
            "{method:?}: {} against {total}",
            mixed.total()
        );
        assert!(
            (mixed.t - t_mix).abs() <= 1e-6,
            "{method:?}: {} K against {t_mix} K",
            mixed.t
        );
        assert!((s.streams[idx("product")].total() - f).abs() <= 1e-7 * f);
        common::assert_balances(&m, "loop1", &s);
        iterations.push(s.loops[0].iterations);
    }
    // Direct substitution needs many passes at r = 0.9 (the error shrinks by 0.9 a pass);
    // Wegstein's q = s / (s - 1) = -9 is clamped to -5, which shrinks it by 0.4 a pass;
    // Broyden's secant model of this linear loop is exact after a few passes.
    assert!(iterations[0] > 150, "{iterations:?}");
    assert!(iterations[1] * 4 < iterations[0], "{iterations:?}");
    assert!(iterations[2] < 15, "{iterations:?}");
}

const NESTED: &str = "
use stdlib::components
use stdlib::units
flowsheet nested {
  stream feed = feed(T: 300 K, P: 2 bar, molar_flow: 100 mol/s, mole_frac: {N2: 0.79, O2: 0.21})
  stream m1, h1, m2, h2, r2, x, r1, product
  block M1 = Mixer(feeds: [feed, r1], product: m1)
  block H1 = Heater(feed: m1, product: h1, T_out: 350 K)
  block M2 = Mixer(feeds: [h1, r2], product: m2)
  block H2 = Heater(feed: m2, product: h2, T_out: 450 K)
  block S2 = Splitter(feed: h2, a: r2, b: x, fraction_a: 0.5)
  block S1 = Splitter(feed: x, a: r1, b: product, fraction_a: 0.3)
  // The outer loop is set so that M1 carries three times the feed.
  spec m1.molar_flow == 300 mol/s by varying S1.fraction_a within [0.1, 0.95]
}
";

#[test]
fn nested_recycles_with_a_spec_have_a_minimal_tear_set_and_one_answer() {
    let m = load_text(NESTED);
    let fs = &m.flowsheets[0];
    let name = |s: usize| fs.streams[s].name.clone();
    // The tear set against every subset of the loop's streams.
    let g = flowsheet::solve::graph(&m, fs);
    let comps = g.sccs();
    let big: Vec<usize> = comps.into_iter().find(|c| c.len() > 1).expect("a loop");
    let cycles = g.cycles(&big).unwrap().unwrap();
    assert_eq!(cycles.len(), 2, "two cycles: {cycles:?}");
    let (tears, exact) = flowsheet::graph::choose_tears(&cycles, &[]);
    assert!(exact);
    let streams: Vec<usize> = cycles
        .iter()
        .flatten()
        .copied()
        .collect::<std::collections::BTreeSet<_>>()
        .into_iter()
        .collect();
    let mut best = usize::MAX;
    let mut all_valid = Vec::new();
    for mask in 1u32..(1 << streams.len()) {
        let set: Vec<usize> = (0..streams.len())
            .filter(|i| mask >> i & 1 == 1)
            .map(|i| streams[i])
            .collect();
        if flowsheet::graph::is_tear_set(&cycles, &set) {
            let worst = cycles
                .iter()
                .map(|c| set.iter().filter(|s| c.contains(s)).count())
                .max()
                .unwrap();
            if worst == 1 {
                best = best.min(set.len());
                all_valid.push(set);
            }
        }
    }
    assert_eq!(
        tears.len(),
        best,
        "tears {:?}",
        tears.iter().map(|&s| name(s)).collect::<Vec<_>>()
    );
    assert!(all_valid.contains(&tears));
    // Converged with the default tears and with another minimal set preferred: one answer.
    let s = run(&m, "nested", &Options::default());
    assert!(s.converged, "{:?}", s.error);
    let spec = &s.specs[0];
    assert!(spec.error.abs() <= spec.tolerance, "{spec:?}");
    // Closed form: M1 carries F / (1 - f1) with f1 the fraction to r1, so f1 = 2/3.
    assert!(
        (spec.vary_value - 2.0 / 3.0).abs() < 1e-7,
        "{}",
        spec.vary_value
    );
    common::assert_balances(&m, "nested", &s);
    let other = all_valid
        .iter()
        .find(|t| t.len() == best && **t != tears)
        .expect("a second minimal tear set");
    let opt = Options {
        preferred_tears: other.iter().map(|&s| name(s)).collect(),
        ..Options::default()
    };
    let s2 = run(&m, "nested", &opt);
    assert!(s2.converged);
    assert_eq!(s2.loops[0].tears, opt.preferred_tears);
    for (a, b) in s.streams.iter().zip(&s2.streams) {
        for (x, y) in a.flows.iter().zip(&b.flows) {
            assert!(
                (x - y).abs() <= 1e-6 * a.total().max(1e-12),
                "{x} against {y}"
            );
        }
        assert!((a.t - b.t).abs() < 1e-6);
    }
}

#[test]
fn an_inert_without_a_purge_is_reported_as_a_growing_stream() {
    let m = load_text(&RECYCLE.replace("RATIO", "1"));
    let s = run(&m, "loop1", &Options::default());
    assert!(!s.converged);
    let e = s.error.expect("an error");
    assert!(
        e.message.contains("did not converge") && e.message.contains("`M`"),
        "{}",
        e.message
    );
    assert!(
        e.notes.iter().any(|n| n.contains("keeps growing")),
        "{:?}",
        e.notes
    );
    assert!(!s.loops[0].converged);
}

/// A spec whose target lies outside what its range can give is named as such in both modes,
/// with the range and the residuals at its ends in the units the spec was written in; solved
/// with the tears, the ends are found with the tears converged, as around them.
#[test]
fn an_unreachable_spec_is_named_in_its_own_units_with_or_around_the_tears() {
    for mode in ["around", "with_tears"] {
        let text = RECYCLE.replace("RATIO", "0.5").replace(
            "  block S = ",
            &format!("  spec product.T == 650 degC by varying H.T_out within [30 degC, 200 degC]\n  solver.specs = {mode}\n  block S = "),
        );
        let m = load_text(&text);
        let s = run(&m, "loop1", &Options::for_flowsheet(&m.flowsheets[0]));
        assert!(!s.converged, "{mode}");
        let e = s.error.expect("an error");
        // The product leaves at the heater's outlet temperature: 30 - 650 and 200 - 650.
        assert!(
            e.message.contains(
                "cannot reach its target by varying `H.T_out` within [30 degC, 200 degC]"
            ) && e
                .message
                .contains("-620 delta_degC at the low end and -450 delta_degC at the high end"),
            "{mode}: {}",
            e.message
        );
        assert!(e.span.is_some(), "{mode}: the spec is pointed at");
        assert_eq!(
            e.notes
                .iter()
                .any(|n| n.contains("with the tears converged at each end")),
            mode == "with_tears",
            "{mode}: {:?}",
            e.notes
        );
        // The probes at the ends converged the loop; the report is of the failed solve.
        if mode == "with_tears" {
            assert!(s.loops.iter().all(|l| !l.converged), "{:?}", s.loops);
        }
    }
}

#[test]
fn a_spec_that_cannot_see_what_it_varies_is_refused_before_solving() {
    let text = RECYCLE.replace("RATIO", "0.5").replace(
        "  block S = ",
        "  spec feed.T == 310 K by varying H.T_out within [300 K, 500 K]\n  block S = ",
    );
    let m = load_text(&text);
    let fs = &m.flowsheets[0];
    let th = Thermo::new(&m.components);
    let e = flowsheet::solve(&m, fs, &th, &Options::default(), None).unwrap_err();
    assert!(
        e.message.contains("does not depend on `H.T_out`"),
        "{}",
        e.message
    );
    assert!(e.span.is_some());
    let two = RECYCLE.replace("RATIO", "0.5").replace(
        "  block S = ",
        "  spec hot.T == 410 K by varying H.T_out within [300 K, 500 K]\n  spec product.T == 420 K by varying H.T_out within [300 K, 500 K]\n  block S = ",
    );
    let m = load_text(&two);
    let e = flowsheet::solve(&m, &m.flowsheets[0], &th, &Options::default(), None).unwrap_err();
    assert!(
        e.message.contains("two specs vary `H.T_out`"),
        "{}",
        e.message
    );
}

#[test]
fn a_warm_start_from_a_neighbouring_solution_needs_fewer_unit_evaluations() {
    let th_of = |m: &Model| Thermo::new(&m.components);
    let opt = Options::default();
    let m = load_text(NESTED);
    let base = flowsheet::solve(&m, &m.flowsheets[0], &th_of(&m), &opt, None).unwrap();
    let m2 = load_text(&NESTED.replace("fraction_a: 0.5)", "fraction_a: 0.52)"));
    let fs2 = &m2.flowsheets[0];
    let cold = flowsheet::solve(&m2, fs2, &th_of(&m2), &opt, None).unwrap();
    let warm = flowsheet::solve(&m2, fs2, &th_of(&m2), &opt, Some(&base)).unwrap();
    assert!(
        cold.converged && warm.converged,
        "{:?} {:?}",
        cold.error,
        warm.error
    );
    assert!(
        2 * warm.unit_evaluations < cold.unit_evaluations,
        "{} warm against {} cold",
        warm.unit_evaluations,
        cold.unit_evaluations
    );
    for (a, b) in cold.streams.iter().zip(&warm.streams) {
        assert!((a.total() - b.total()).abs() <= 1e-6 * a.total().max(1e-12));
    }
}

#[test]
fn the_generated_benchmark_train_converges_with_both_specs_and_minimal_tears() {
    let m = load_text(&aro::driver::bench::generated_flowsheet(822.0));
    let fs = &m.flowsheets[0];
    assert_eq!(fs.blocks.len(), 30);
    let s = run(&m, "train", &Options::default());
    assert!(s.converged, "{:?}", s.error);
    assert_eq!(
        s.loops.len(),
        1,
        "the three recycles interact: one component"
    );
    let l = &s.loops[0];
    assert!(l.minimal_tears && l.cycles >= 3, "{l:?}");
    // The tear set against enumerating all tear sets.
    let g = flowsheet::solve::graph(&m, fs);
    let big: Vec<usize> = g.sccs().into_iter().find(|c| c.len() > 1).unwrap();
    let cycles = g.cycles(&big).unwrap().unwrap();
    // Brute force over every subset of the loop's streams, as bit masks.
    let streams: Vec<usize> = cycles
        .iter()
        .flatten()
        .copied()
        .collect::<std::collections::BTreeSet<_>>()
        .into_iter()
        .collect();
    assert!(
        streams.len() > 20 && streams.len() <= 30,
        "{} streams",
        streams.len()
    );
    let masks: Vec<u32> = cycles
        .iter()
        .map(|c| {
            c.iter()
                .map(|s| 1u32 << streams.iter().position(|x| x == s).unwrap())
                .sum()
        })
        .collect();
    let mut best = (u32::MAX, u32::MAX);
    for set in 1u32..(1 << streams.len()) {
        let mut worst = 0;
        if masks.iter().all(|&c| {
            let hits = (c & set).count_ones();
            worst = worst.max(hits);
            hits > 0
        }) {
            best = best.min((worst, set.count_ones()));
        }
    }
    let tears: Vec<usize> = l
        .tears
        .iter()
        .map(|t| fs.streams.iter().position(|s| &s.name == t).unwrap())
        .collect();
    let worst = cycles
        .iter()
        .map(|c| tears.iter().filter(|s| c.contains(s)).count())
        .max()
        .unwrap();
    assert_eq!((worst as u32, tears.len() as u32), best, "{l:?}");
    for spec in &s.specs {
        assert!(
            spec.converged && spec.error.abs() <= spec.tolerance,
            "{spec:?}"
        );
    }
    common::assert_balances(&m, "train", &s);
}

#[test]
fn solver_settings_written_in_the_flowsheet_are_used() {
    let with = |settings: &str| {
        load_text(
            &RECYCLE
                .replace("RATIO", "0.9")
                .replace("  block S = ", &format!("{settings}\n  block S = ")),
        )
    };
    let m = with("  solver.accelerator = direct\n  solver.max_iterations = 5");
    let opt = Options::for_flowsheet(&m.flowsheets[0]);
    assert_eq!(opt.method, flowsheet::Method::Direct);
    let s = run(&m, "loop1", &opt);
    assert!(!s.converged);
    assert_eq!(s.loops[0].iterations, 5);
    assert!(s
        .error
        .unwrap()
        .message
        .contains("did not converge in 5 iterations"));
    let m = with("  solver.tear = [rec]\n  solver.tolerance = 1e-6\n  solver.accelerator = wegstein\n  solver.wegstein_bounds = [-10, 0]");
    let opt = Options::for_flowsheet(&m.flowsheets[0]);
    assert_eq!(
        opt.method,
        flowsheet::Method::Wegstein {
            q_min: -10.0,
            q_max: 0.0
        }
    );
    let s = run(&m, "loop1", &opt);
    assert!(s.converged);
    assert_eq!(s.loops[0].tears, vec!["rec".to_string()]);
    assert!(*s.loops[0].history.last().unwrap() <= 1e-6);
}

#[test]
fn parameters_stay_symbolic_in_flowsheets_and_fold_elsewhere() {
    let text = "
use stdlib::components
use stdlib::units
param loop_flow: mol/s = 300 mol/s
param price = 2 USD/mol
const limit = 450 K
flowsheet p {
  param boost: delta_K = 50 delta_K
  stream feed = feed(T: 300 K, P: 2 bar, molar_flow: 100 mol/s, mole_frac: {N2: 0.79, O2: 0.21})
  stream mixed, hot, rec, product
  block M = Mixer(feeds: [feed, rec], product: mixed)
  block H = Heater(feed: mixed, product: hot, T_out: limit)
  block S = Splitter(feed: hot, a: rec, b: product, fraction_a: 0.5)
  spec mixed.molar_flow == loop_flow by varying S.fraction_a within [0.1, 0.95]
  value = price * product.molar_flow
  warmer = hot.T + boost
}
system s {
  state x[1]; input u[1]
  A = [price / (1 USD/mol) * 0.25]
  B = [1]
}
";
    let m = load_text(text);
    let fs = &m.flowsheets[0];
    assert!(fs
        .quantities
        .iter()
        .any(|q| matches!(q, aro::ir::Quantity::Param { name, .. } if name == "loop_flow")));
    assert!(fs
        .quantities
        .iter()
        .any(|q| matches!(q, aro::ir::Quantity::Param { name, .. } if name == "boost")));
    // Every `param` is resolved to the constant of its name: the flowsheet's own, else the
    // model's.
    for q in fs
        .quantities
        .iter()
        .chain(fs.calculators.iter().map(|c| &c.target))
    {
        if let aro::ir::Quantity::Param { name, param } = q {
            let named = match *param {
                aro::ir::ParamRef::Flowsheet(i) => fs.params.get(i).map(|c| &c.name),
                aro::ir::ParamRef::Model(i) => m.constants.get(i).map(|c| &c.name),
            };
            assert_eq!(named, Some(name), "{param:?}");
        }
        if let aro::ir::Quantity::Output { name, output } = q {
            assert_eq!(fs.outputs.get(*output).map(|o| &o.0), Some(name));
        }
    }
    let s = run(&m, "p", &Options::default());
    assert!(s.converged, "{:?}", s.error);
    assert!((s.specs[0].vary_value - 2.0 / 3.0).abs() < 1e-7);
    assert!((output(&s, "value") - 200.0).abs() < 1e-6);
    assert!((output(&s, "warmer") - 500.0).abs() < 1e-9);
    // Outside flowsheets and studies a parameter is its value.
    assert_eq!(m.systems[0].a.data, vec![0.5]);
    assert!(m.constants.iter().any(|c| c.name == "price" && c.param));
    assert!(m.constants.iter().any(|c| c.name == "limit" && !c.param));
}

const UNITS: &str = "
use stdlib::components
use stdlib::units
flowsheet units {
  stream air = feed(T: 300 K, P: 1 bar, molar_flow: 10 mol/s, mole_frac: {N2: 0.79, O2: 0.21})
  stream gas = feed(T: 900 K, P: 1.3 bar, molar_flow: 8 mol/s, mole_frac: {SO2: 0.1, O2: 0.11, N2: 0.79})
  stream a1, a2, a3, a4, g1, a5, g2
  block H1 = Heater(feed: air, product: a1, T_out: 450 K, dp: 2 kPa)
  block H2 = Heater(feed: a1, product: a2, duty: -1 kW)
  block C1 = Compressor(feed: a2, product: a3, P_out: 2.5 bar, efficiency: 0.8)
  block C2 = Compressor(feed: a3, product: a4, ratio: 1.2)
  block X1 = HeatExchanger(hot_in: gas, cold_in: a4, hot_out: g1, cold_out: a5, duty: 20 kW)
  block X2 = HeatExchanger(hot_in: g1, cold_in: a5, hot_out: g2, cold_out: a6, UA: UAVALUE)
  stream a6
}
";

#[test]
fn heaters_compressors_and_exchangers_close_their_balances_and_agree_with_second_methods() {
    let m = load_text(&UNITS.replace("UAVALUE", "200 W/K"));
    let s = run(&m, "units", &Options::default());
    assert!(s.converged, "{:?}", s.error);
    common::assert_balances(&m, "units", &s);
    let fs = &m.flowsheets[0];
    let st = |n: &str| &s.streams[fs.streams.iter().position(|x| x.name == n).unwrap()];
    let r = |b: &str, k: &str| s.results[fs.blocks.iter().position(|x| x.name == b).unwrap()][k];
    let th = Thermo::new(&m.components);
    // The heater by duty lands where the heater by temperature says that duty goes.
    let a1 = st("a1");
    assert!((a1.p - 0.98e5).abs() < 1e-6);
    let h = th.enthalpy_flow(&a1.flows, a1.t).unwrap() - 1000.0;
    assert!((th.enthalpy_flow(&a1.flows, r("H2", "T_out")).unwrap() - h).abs() < 1e-6);
    // The isentropic outlet: integral of Cp/T from T1 to Ts equals n R ln(P2/P1) (Simpson).
    let a2 = st("a2");
    let ts = r("C1", "T_isentropic");
    let steps = 2000;
    let dt = (ts - a2.t) / steps as f64;
    let f = |t: f64| th.cp_flow(&a2.flows, t).unwrap() / t;
    let mut integral = f(a2.t) + f(ts);
    for k in 1..steps {
        integral += f(a2.t + k as f64 * dt) * if k % 2 == 1 { 4.0 } else { 2.0 };
    }
    integral *= dt / 3.0;
    let want = a2.total() * aro::flowsheet::thermo::R * (2.5e5 / a2.p).ln();
    assert!(
        (integral - want).abs() < 1e-8 * want,
        "{integral} against {want}"
    );
    // The work is the isentropic rise over the efficiency, and the outlet is hotter than Ts.
    let ideal =
        th.enthalpy_flow(&a2.flows, ts).unwrap() - th.enthalpy_flow(&a2.flows, a2.t).unwrap();
    assert!((r("C1", "work") - ideal / 0.8).abs() < 1e-6 * ideal);
    assert!(r("C1", "T_out") > ts && st("a4").p == 3e5);
    // The exchanger by UA: its duty over its LMTD is the UA asked for; and the exchanger by
    // that duty gives the same outlets.
    let (q, lmtd) = (r("X2", "duty"), r("X2", "LMTD"));
    assert!((q / lmtd - 200.0).abs() < 1e-6, "{q} / {lmtd}");
    let m2 = load_text(&UNITS.replace("UA: UAVALUE", &format!("duty: {q} W")));
    let s2 = run(&m2, "units", &Options::default());
    let i = fs.streams.iter().position(|x| x.name == "g2").unwrap();
    assert!((s2.streams[i].t - st("g2").t).abs() < 1e-6);
}

#[test]
fn an_exchanger_with_a_temperature_cross_is_an_error_with_both_temperatures() {
    let m = load_text(
        &UNITS
            .replace("duty: 20 kW", "hot_T_out: 350 K")
            .replace("UAVALUE", "200 W/K"),
    );
    let s = run(&m, "units", &Options::default());
    assert!(!s.converged);
    let e = s.error.unwrap();
    assert!(
        e.message.contains("temperature cross") && e.message.contains("900.00 K"),
        "{}",
        e.message
    );
    assert!(e.message.contains("X1"), "{}", e.message);
}

#[test]
fn a_mixer_takes_any_number_of_feeds() {
    let text = "
use stdlib::components
use stdlib::units
flowsheet mix {
  stream a = feed(T: 300 K, P: 2 bar, molar_flow: 1 mol/s, mole_frac: {N2: 1})
  stream b = feed(T: 400 K, P: 1.5 bar, molar_flow: 2 mol/s, mole_frac: {O2: 1})
  stream c = feed(T: 500 K, P: 3 bar, molar_flow: 3 mol/s, mole_frac: {N2: 0.5, O2: 0.5})
  stream m
  block M = Mixer(feeds: [a, b, c], product: m)
}
";
    let m = load_text(text);
    let s = run(&m, "mix", &Options::default());
    assert!(s.converged);
    common::assert_balances(&m, "mix", &s);
    let out = &s.streams[3];
    assert!((out.total() - 6.0).abs() < 1e-12);
    assert_eq!(out.p, 1.5e5);
    // Adiabatic: the outlet enthalpy is the sum of the three.
    let th = Thermo::new(&m.components);
    let h: f64 = s.streams[..3]
        .iter()
        .map(|x| th.enthalpy_flow(&x.flows, x.t).unwrap())
        .sum();
    assert!((th.enthalpy_flow(&out.flows, out.t).unwrap() - h).abs() < 1e-6);
    assert!(out.t > 400.0 && out.t < 500.0);
}

const BURNER: &str = "
use stdlib::components
use stdlib::units
flowsheet furnace {
  stream air = feed(T: 300 K, P: 125.49 kPa, mass_flow: 24160 kg/h, mole_frac: {N2: 0.79, O2: 0.21})
  stream sulfur = feed(T: 413 K, P: 125.49 kPa, mass_flow: SULFUR kg/h, mass_frac: {S: 1})
  stream burnt
  block H101 = SulfurBurner(air: air, sulfur: sulfur, gas: burnt)
  strength = burnt.x_SO2
}
";

#[test]
fn the_sulfur_burner_burns_all_the_sulfur_and_closes_its_energy_balance() {
    let m = load_text(&BURNER.replace("SULFUR", "3000"));
    let s = run(&m, "furnace", &Options::default());
    assert!(s.converged, "{:?}", s.error);
    common::assert_balances(&m, "furnace", &s);
    let idx = |n: &str| m.components.iter().position(|c| c.name == n).unwrap();
    let burnt = &s.streams[2];
    let n_s = 3000.0 / 3600.0 / 0.03206;
    assert_eq!(burnt.flows[idx("S")], 0.0);
    assert!((burnt.flows[idx("SO2")] - n_s).abs() < 1e-9 * n_s);
    // About 11 % SO2 leaves a furnace near 1,300 K (engineering notes); the heat released is
    // the enthalpy of formation of SO2 less that of liquid sulfur, heating the gas.
    let t = s.results[0]["T_out"];
    assert!(output(&s, "strength") > 0.10 && output(&s, "strength") < 0.13);
    assert!(t > 1200.0 && t < 1450.0, "{t} K");
    // Too much sulfur for the air is an error, not a result.
    let m = load_text(&BURNER.replace("SULFUR", "7000"));
    let s = run(&m, "furnace", &Options::default());
    assert!(!s.converged);
    assert!(s.error.unwrap().message.contains("not enough oxygen"));
}

#[test]
fn a_spec_sets_the_gas_strength_by_the_sulfur_feed() {
    let text = BURNER.replace("SULFUR", "3000").replace(
        "  strength = burnt.x_SO2",
        "  strength = burnt.x_SO2\n  spec burnt.x_SO2 == 11.5 % by varying sulfur.mass_flow within [2000 kg/h, 4000 kg/h]",
    );
    let m = load_text(&text);
    let s = run(&m, "furnace", &Options::default());
    assert!(s.converged, "{:?}", s.error);
    assert!((output(&s, "strength") - 0.115).abs() <= 1e-8 * 0.115);
    // Closed form: the sulfur that makes 11.5 % SO2 from air with 21 % O2 (moles are conserved
    // by S + O2 -> SO2): n_S = 0.115 n_air.
    let n_air = s.streams[0].total();
    let n_s = s.streams[1].total();
    assert!(
        (n_s - 0.115 * n_air).abs() < 1e-7 * n_s,
        "{n_s} against {}",
        0.115 * n_air
    );
}

/// Units written in aro beside the Rust units they restate.
const WRITTEN: &str = "
use stdlib::components
use stdlib::units
// A heater in equations: the outlet at T_out, its duty from the enthalpies.
unit AroHeater {
  inlet feed
  outlet product
  param T_out: K
  output duty: W
  product.T = T_out
  duty = product.enthalpy_flow - feed.enthalpy_flow
}
// A splitter in equations: each outlet a share of the feed.
unit AroSplitter {
  inlet feed
  outlet a, b
  param fraction_a = 0.5
  a.molar_flow = fraction_a * feed.molar_flow
  b.molar_flow = (1 - fraction_a) * feed.molar_flow
}
// A converter with a fixed conversion of SO2 (no energy balance: isothermal).
unit FixedConversion {
  inlet feed
  outlet product
  param X
  output converted: mol/s
  converted = X * feed.SO2
  product.SO2 = feed.SO2 - converted
  product.O2 = feed.O2 - 0.5 * converted
  product.SO3 = feed.SO3 + converted
}
flowsheet loopX {
  stream feed = feed(T: 300 K, P: 2 bar, molar_flow: 100 mol/s, mole_frac: {N2: 0.79, O2: 0.21})
  stream mixed, hot, rec, product
  block M = Mixer(feeds: [feed, rec], product: mixed)
  block H = HEATER(feed: mixed, product: hot, T_out: 400 K)
  block S = SPLITTER(feed: hot, a: rec, b: product, fraction_a: 0.7)
  heat = H.duty
}
flowsheet conv {
  stream gas = feed(T: 700 K, P: 1.3 bar, molar_flow: 10 mol/s, mole_frac: {SO2: 0.1, O2: 0.11, N2: 0.79})
  stream out
  block R = FixedConversion(feed: gas, product: out, X: 0.6)
  left = out.SO2
}
";

#[test]
fn units_written_in_aro_give_the_same_flowsheet_as_the_rust_units() {
    let rust = load_text(
        &WRITTEN
            .replace("HEATER", "Heater")
            .replace("SPLITTER", "Splitter"),
    );
    let aro_ = load_text(
        &WRITTEN
            .replace("HEATER", "AroHeater")
            .replace("SPLITTER", "AroSplitter"),
    );
    let a = run(&rust, "loopX", &Options::default());
    let b = run(&aro_, "loopX", &Options::default());
    assert!(a.converged && b.converged, "{:?} {:?}", a.error, b.error);
    assert_eq!(
        b.loops.len(),
        1,
        "the unit written in aro takes part in tearing"
    );
    for (x, y) in a.streams.iter().zip(&b.streams) {
        assert!((x.t - y.t).abs() < 1e-8, "{} against {}", x.t, y.t);
        for (p, q) in x.flows.iter().zip(&y.flows) {
            assert!(
                (p - q).abs() <= 1e-9 * x.total().max(1e-12),
                "{p} against {q}"
            );
        }
    }
    assert!((output(&a, "heat") - output(&b, "heat")).abs() < 1e-6 * output(&a, "heat").abs());
    common::assert_balances(&aro_, "loopX", &b);
    // The fixed-conversion reactor: 60 % of 1 mol/s SO2 converted, mass conserved.
    let c = run(&aro_, "conv", &Options::default());
    assert!(c.converged, "{:?}", c.error);
    assert!((output(&c, "left") - 0.4).abs() < 1e-12);
    assert!((c.results[0]["converted"] - 0.6).abs() < 1e-12);
    let (m_in, m_out) = (c.streams[0].mass_flow(&aro_), c.streams[1].mass_flow(&aro_));
    assert!((m_in - m_out).abs() < 1e-12 * m_in);
}

const RESIDUAL: &str = "
use stdlib::components
use stdlib::units
// A heater by duty, in residual form: the outlet temperature is the unknown.
unit DutyHeater {
  inlet feed
  outlet product
  param Q: W
  var T: K = 500 K
  product.T = T
  product.enthalpy_flow == feed.enthalpy_flow + Q
}
// An adiabatic reactor with a fixed conversion: the outlet temperature closes the energy
// balance.
unit AdiabaticConversion {
  inlet feed
  outlet product
  param X
  var T_ad: K = 800 K
  output converted: mol/s
  converted = X * feed.SO2
  product.SO2 = feed.SO2 - converted
  product.O2 = feed.O2 - 0.5 * converted
  product.SO3 = feed.SO3 + converted
  product.T = T_ad
  product.enthalpy_flow == feed.enthalpy_flow
}
flowsheet r {
  stream gas = feed(T: 700 K, P: 1.3 bar, molar_flow: 10 mol/s, mole_frac: {SO2: 0.1, O2: 0.11, N2: 0.79})
  stream a = feed(T: 300 K, P: 1 bar, molar_flow: 5 mol/s, mole_frac: {N2: 0.79, O2: 0.21})
  stream out, b1, b2
  block R = AdiabaticConversion(feed: gas, product: out, X: 0.6)
  block H1 = DutyHeater(feed: a, product: b1, Q: 20 kW)
  block H2 = Heater(feed: a2, product: b2, duty: 20 kW)
  stream a2 = feed(T: 300 K, P: 1 bar, molar_flow: 5 mol/s, mole_frac: {N2: 0.79, O2: 0.21})
}
";

#[test]
fn residual_equations_in_an_aro_unit_are_solved_by_newton() {
    let m = load_text(RESIDUAL);
    let s = run(&m, "r", &Options::default());
    assert!(s.converged, "{:?}", s.error);
    let fs = &m.flowsheets[0];
    let st = |n: &str| &s.streams[fs.streams.iter().position(|x| x.name == n).unwrap()];
    // The duty heater in equations lands where the Rust heater by duty does.
    assert!(
        (st("b1").t - st("b2").t).abs() < 1e-7,
        "{} against {}",
        st("b1").t,
        st("b2").t
    );
    // The adiabatic temperature: the outlet's enthalpy equals the feed's (a second solve).
    let th = Thermo::new(&m.components);
    let gas = st("gas");
    let out = st("out");
    let h = th.enthalpy_flow(&gas.flows, gas.t).unwrap();
    let t = th.temperature(&out.flows, h, 800.0).unwrap();
    assert!((out.t - t).abs() < 1e-6, "{} against {t}", out.t);
    assert!((s.results[0]["T_ad"] - out.t).abs() < 1e-12);
    assert!(
        out.t > gas.t + 100.0,
        "the reaction heats the gas: {} K",
        out.t
    );
}

const HIERARCHY: &str = "
use stdlib::components
use stdlib::units
// A recycle section with an inlet and an outlet; run alone, its inlet has feed conditions.
flowsheet section {
  inlet feed = feed(T: 300 K, P: 2 bar, molar_flow: 100 mol/s, mole_frac: {N2: 0.79, O2: 0.21})
  outlet product
  param ratio = 0.5
  param T_hot: K = 400 K
  stream mixed, hot, rec
  block M = Mixer(feeds: [feed, rec], product: mixed)
  block H = Heater(feed: mixed, product: hot, T_out: T_hot)
  block S = Splitter(feed: hot, a: rec, b: product, fraction_a: ratio)
  loop_flow = mixed.molar_flow
}
// Two sections in series.
flowsheet works {
  stream air = feed(T: 300 K, P: 2 bar, molar_flow: 100 mol/s, mole_frac: {N2: 0.79, O2: 0.21})
  stream middle, out
  block F1 = section(feed: air, product: middle, ratio: 0.8)
  block F2 = section(feed: middle, product: out, T_hot: 450 K)
}
// The same plant written flat.
flowsheet flat {
  stream air = feed(T: 300 K, P: 2 bar, molar_flow: 100 mol/s, mole_frac: {N2: 0.79, O2: 0.21})
  stream m1, h1, r1, middle, m2, h2, r2, out
  block M1 = Mixer(feeds: [air, r1], product: m1)
  block H1 = Heater(feed: m1, product: h1, T_out: 400 K)
  block S1 = Splitter(feed: h1, a: r1, b: middle, fraction_a: 0.8)
  block M2 = Mixer(feeds: [middle, r2], product: m2)
  block H2 = Heater(feed: m2, product: h2, T_out: 450 K)
  block S2 = Splitter(feed: h2, a: r2, b: out, fraction_a: 0.5)
}
";

#[test]
fn a_flowsheet_used_as_a_block_gives_the_flat_flowsheet_with_qualified_names() {
    let m = load_text(HIERARCHY);
    let plant = m.flowsheets.iter().find(|f| f.name == "works").unwrap();
    let names: Vec<&str> = plant.streams.iter().map(|s| s.name.as_str()).collect();
    assert!(
        names.contains(&"F1.mixed") && names.contains(&"F2.rec"),
        "{names:?}"
    );
    assert!(plant.blocks.iter().any(|b| b.name == "F2.H"));
    assert!(!plant.is_template() && !m.flowsheets[0].is_template());
    let a = run(&m, "works", &Options::default());
    let b = run(&m, "flat", &Options::default());
    assert!(a.converged && b.converged, "{:?} {:?}", a.error, b.error);
    assert_eq!(a.loops.len(), 2);
    let st = |s: &Solution, fs: &str, n: &str| {
        let f = m.flowsheets.iter().find(|f| f.name == fs).unwrap();
        s.streams[f.streams.iter().position(|x| x.name == n).unwrap()].clone()
    };
    for (p, f) in [
        ("middle", "middle"),
        ("out", "out"),
        ("F1.mixed", "m1"),
        ("F2.mixed", "m2"),
        ("F2.hot", "h2"),
    ] {
        let (x, y) = (st(&a, "works", p), st(&b, "flat", f));
        assert!(
            (x.total() - y.total()).abs() < 1e-7 * y.total(),
            "{p}: {} against {}",
            x.total(),
            y.total()
        );
        assert!((x.t - y.t).abs() < 1e-6, "{p}: {} K against {} K", x.t, y.t);
    }
    // The outputs of a section come with its name: F1 carries 100 / (1 - 0.8) mol/s.
    assert!((output(&a, "F1.loop_flow") - 500.0).abs() < 1e-6);
    assert!((output(&a, "F2.loop_flow") - 200.0).abs() < 1e-6);
    // Run alone, the section uses its inlet's feed conditions.
    let alone = run(&m, "section", &Options::default());
    assert!(alone.converged);
    assert!((output(&alone, "loop_flow") - 200.0).abs() < 1e-6);
    common::assert_balances(&m, "works", &a);
}

const REACTOR_LOOP: &str = "
use stdlib::components
use stdlib::units
// A reactor converting a fixed share of the SO2 it receives, isothermal: its duty is the heat
// the reaction gives off.
unit Reactor {
  inlet feed
  outlet product
  param X
  output duty: W
  product.SO2 = feed.SO2 * (1 - X)
  product.O2 = feed.O2 - 0.5 * X * feed.SO2
  product.SO3 = feed.SO3 + X * feed.SO2
  duty = product.enthalpy_flow - feed.enthalpy_flow
}
// A separator taking all the SO3 out; the rest goes on.
unit Separator {
  inlet feed
  outlet rest, product
  rest.SO3 = 0 mol/s
  product.SO2 = 0 mol/s
  product.O2 = 0 mol/s
  product.N2 = 0 mol/s
}
flowsheet mrs {
  stream fresh = feed(T: 700 K, P: 1.3 bar, molar_flow: 10 mol/s, mole_frac: {SO2: 0.1, O2: 0.11, N2: 0.79})
  stream mixed, reacted, rest, acid, recycle, purge
  block M = Mixer(feeds: [fresh, recycle], product: mixed)
  block R = Reactor(feed: mixed, product: reacted, X: 0.6)
  block S = Separator(feed: reacted, rest: rest, product: acid)
  block P = Splitter(feed: rest, a: recycle, b: purge, fraction_a: 0.9)
}
";

#[test]
fn a_mixer_reactor_separator_recycle_reaches_its_closed_form() {
    let m = load_text(REACTOR_LOOP);
    let s = run(&m, "mrs", &Options::default());
    assert!(s.converged, "{:?}", s.error);
    let fs = &m.flowsheets[0];
    let st = |n: &str| s.streams[fs.streams.iter().position(|x| x.name == n).unwrap()].clone();
    let c = |n: &str| m.components.iter().position(|x| x.name == n).unwrap();
    // SO2 into the reactor: S = F + r (1 - X) S, so S = F / (1 - r (1 - X)); the SO3 made is
    // X S, and N2 (inert) builds up to F_N2 / (1 - r).
    let (f, x, r) = (1.0, 0.6, 0.9);
    let so2_in = f / (1.0 - r * (1.0 - x));
    assert!((st("mixed").flows[c("SO2")] - so2_in).abs() < 1e-8 * so2_in);
    assert!((st("acid").flows[c("SO3")] - x * so2_in).abs() < 1e-8 * so2_in);
    let n2 = 7.9 / (1.0 - r);
    assert!((st("mixed").flows[c("N2")] - n2).abs() < 1e-8 * n2);
    // Sulfur is conserved overall: what comes in as SO2 leaves as SO3 or in the purge.
    let out =
        st("acid").flows[c("SO3")] + st("purge").flows[c("SO2")] + st("purge").flows[c("SO3")];
    assert!((out - f).abs() < 1e-9);
    common::assert_balances(&m, "mrs", &s);
}

/// Odd but checkable flowsheets: every one converges or fails with an error, never a panic or
/// a non-finite number in a converged result.
#[test]
fn odd_flowsheets_end_in_a_result_or_an_error() {
    let head = "use stdlib::components\nuse stdlib::units\nflowsheet odd {\n";
    let cases = [
        // No flow at all through each unit.
        "stream a = feed(T: 700 K, P: 1 bar, molar_flow: 0 mol/s, mole_frac: {SO2: 0.1, O2: 0.11, N2: 0.79})\n stream b, c, d, e, f, g\n block R = ConverterBed(feed: a, product: b, catalyst: 1 m^3)\n block Q = EquilibriumBed(feed: b, product: c)\n block H = Heater(feed: c, product: d, duty: 1 kW)\n block C = Compressor(feed: d, product: e, ratio: 2)\n block S = Splitter(feed: e, a: f, b: g, fraction_a: 0.5)",
        // A heater beyond every species' data.
        "stream a = feed(T: 300 K, P: 1 bar, molar_flow: 1 mol/s, mole_frac: {N2: 1})\n stream b\n block H = Heater(feed: a, product: b, T_out: 2500 K)",
        // A duty that would need a temperature below the data.
        "stream a = feed(T: 300 K, P: 1 bar, molar_flow: 1 mol/s, mole_frac: {N2: 1})\n stream b\n block H = Heater(feed: a, product: b, duty: -1 MW)",
        // A pressure drop larger than the pressure.
        "stream a = feed(T: 300 K, P: 1 bar, molar_flow: 1 mol/s, mole_frac: {N2: 1})\n stream b\n block H = Heater(feed: a, product: b, T_out: 400 K, dp: 2 bar)",
        // A splitter fraction outside [0, 1].
        "stream a = feed(T: 300 K, P: 1 bar, molar_flow: 1 mol/s, mole_frac: {N2: 1})\n stream b, c\n block S = Splitter(feed: a, a: b, b: c, fraction_a: 1.5)",
        // A compressor asked to lower the pressure, an exchanger with the cold side hotter.
        "stream a = feed(T: 300 K, P: 2 bar, molar_flow: 1 mol/s, mole_frac: {N2: 1})\n stream b\n block C = Compressor(feed: a, product: b, P_out: 1 bar)",
        "stream h = feed(T: 300 K, P: 1 bar, molar_flow: 1 mol/s, mole_frac: {N2: 1})\n stream c = feed(T: 400 K, P: 1 bar, molar_flow: 1 mol/s, mole_frac: {N2: 1})\n stream h2, c2\n block X = HeatExchanger(hot_in: h, cold_in: c, hot_out: h2, cold_out: c2, UA: 10 W/K)",
        // Sulfur with no air, a bed with no oxygen.
        "stream a = feed(T: 300 K, P: 1 bar, molar_flow: 1 mol/s, mole_frac: {N2: 1})\n stream s = feed(T: 413 K, P: 1 bar, molar_flow: 1 mol/s, mole_frac: {S: 1})\n stream g\n block B = SulfurBurner(air: a, sulfur: s, gas: g)",
        "stream a = feed(T: 700 K, P: 1 bar, molar_flow: 1 mol/s, mole_frac: {SO2: 0.5, N2: 0.5})\n stream b, c\n block R = ConverterBed(feed: a, product: b, catalyst: 1 m^3)\n block Q = EquilibriumBed(feed: b, product: c)",
        // Water vapour below its data.
        "stream a = feed(T: 150 K, P: 1 bar, molar_flow: 1 mol/s, mole_frac: {H2O: 1})\n stream b\n block H = Heater(feed: a, product: b, T_out: 300 K)",
        // A spec whose range cannot reach its target.
        "stream a = feed(T: 300 K, P: 1 bar, molar_flow: 1 mol/s, mole_frac: {N2: 1})\n stream b\n block H = Heater(feed: a, product: b, T_out: 400 K)\n spec b.T == 900 K by varying H.T_out within [350 K, 450 K]",
    ];
    for (k, body) in cases.iter().enumerate() {
        let text = format!("{head} {body}\n}}\n");
        let m = load_text(&text);
        let th = Thermo::new(&m.components);
        let r = std::panic::catch_unwind(|| {
            flowsheet::solve(&m, &m.flowsheets[0], &th, &Options::default(), None)
        });
        let r = r.unwrap_or_else(|_| panic!("case {k} panicked"));
        match r {
            Ok(s) if s.converged => {
                for st in &s.streams {
                    assert!(
                        st.t.is_finite()
                            && st.p.is_finite()
                            && st.flows.iter().all(|x| x.is_finite()),
                        "case {k}"
                    );
                }
                assert!(s.error.is_none());
            }
            Ok(s) => assert!(
                s.error.is_some(),
                "case {k}: not converged without an error"
            ),
            Err(e) => assert!(!e.message.is_empty(), "case {k}"),
        }
    }
}

#[test]
fn a_sub_flowsheet_parameter_given_by_an_expression_reaches_its_blocks() {
    // `ratio: r` with a parameter: set by a calculator before the section's own calculators.
    let text = HIERARCHY
        .replace(
            "block F1 = section(feed: air, product: middle, ratio: 0.8)",
            "block F1 = section(feed: air, product: middle, ratio: r)",
        )
        .replace(
            "// Two sections in series.",
            "param r = 0.8\n// Two sections in series.",
        );
    let m = load_text(&text);
    let s = run(&m, "works", &Options::default());
    assert!(s.converged, "{:?}", s.error);
    assert!(
        (output(&s, "F1.loop_flow") - 500.0).abs() < 1e-6,
        "{}",
        output(&s, "F1.loop_flow")
    );
}

#[test]
fn a_spec_with_a_zero_target_converges_on_the_scale_of_its_terms() {
    // The heater outlet equal to the feed temperature: `b.T - a.T == 0 K`.
    let text = "
use stdlib::components
use stdlib::units
flowsheet z {
  stream a = feed(T: 350 K, P: 1 bar, molar_flow: 1 mol/s, mole_frac: {N2: 1})
  stream b
  block H = Heater(feed: a, product: b, T_out: 400 K)
  spec b.T - a.T == 0 K by varying H.T_out within [300 K, 450 K]
}
";
    let m = load_text(text);
    let s = run(&m, "z", &Options::default());
    assert!(s.converged, "{:?}", s.error);
    assert!((s.specs[0].vary_value - 350.0).abs() < 1e-5);
    assert!(s.specs[0].tolerance > 0.0 && s.specs[0].error.abs() <= s.specs[0].tolerance);
}

#[test]
fn an_exchanger_does_not_move_heat_from_cold_to_hot() {
    let m = load_text(
        &UNITS
            .replace("duty: 20 kW", "duty: -5 kW")
            .replace("UAVALUE", "200 W/K"),
    );
    let s = run(&m, "units", &Options::default());
    assert!(!s.converged);
    assert!(s.error.unwrap().message.contains("from the cold stream"));
}

#[test]
fn specs_solved_with_the_tears_give_the_answer_of_specs_around_the_loops() {
    for (text, name) in [
        (NESTED.to_string(), "nested"),
        (aro::driver::bench::generated_flowsheet(822.0), "train"),
    ] {
        let m = load_text(&text);
        let around = run(&m, name, &Options::default());
        let opt = Options {
            specs_with_tears: true,
            ..Options::default()
        };
        let with = run(&m, name, &opt);
        assert!(
            around.converged && with.converged,
            "{name}: {:?}",
            with.error
        );
        for (a, b) in around.specs.iter().zip(&with.specs) {
            assert!(b.converged && b.error.abs() <= b.tolerance, "{name}: {b:?}");
            assert!(
                (a.vary_value - b.vary_value).abs() <= 1e-6 * a.vary_value.abs(),
                "{name}: {} against {}",
                a.vary_value,
                b.vary_value
            );
        }
        for (a, b) in around.streams.iter().zip(&with.streams) {
            for (x, y) in a.flows.iter().zip(&b.flows) {
                assert!(
                    (x - y).abs() <= 1e-6 * a.total().max(1e-12),
                    "{name}: {x} against {y}"
                );
            }
            assert!((a.t - b.t).abs() < 1e-5, "{name}: {} against {}", a.t, b.t);
        }
        common::assert_balances(&m, name, &with);
        eprintln!(
            "{name}: {} unit evaluations around, {} with the tears",
            around.unit_evaluations, with.unit_evaluations
        );
    }
    // Written in the flowsheet.
    let m = load_text(&NESTED.replace("  block ", "  solver.specs = with_tears\n  block "));
    assert!(Options::for_flowsheet(&m.flowsheets[0]).specs_with_tears);
}

#[test]
fn a_parent_reaches_into_a_flowsheet_used_as_a_block() {
    let text = "
use stdlib::components
use stdlib::units
flowsheet section {
  inlet feed
  outlet product
  param T_hot: K = 400 K
  stream mid
  block H = Heater(feed: feed, product: mid, T_out: 400 K)
  block C = Heater(feed: mid, product: product, T_out: T_hot)
  heat = H.duty
}
flowsheet top {
  stream air = feed(T: 300 K, P: 1 bar, molar_flow: 10 mol/s, mole_frac: {N2: 0.79, O2: 0.21})
  stream out
  block F1 = section(feed: air, product: out, T_hot: 450 K)
  total = F1.H.duty + F1.C.duty
  mid_T = F1.mid.T
  sub_heat = F1.heat
  spec F1.mid.T == 480 K by varying F1.H.T_out within [400 K, 600 K]
}
";
    let m = load_text(text);
    let s = run(&m, "top", &Options::default());
    assert!(s.converged, "{:?}", s.error);
    let th = Thermo::new(&m.components);
    let air = &s.streams[0];
    // The net duty takes the air from 300 K to T_hot = 450 K; the spec moved the middle to 480 K.
    let want =
        th.enthalpy_flow(&air.flows, 450.0).unwrap() - th.enthalpy_flow(&air.flows, 300.0).unwrap();
    assert!(
        (output(&s, "total") - want).abs() < 1e-6 * want,
        "{} against {want}",
        output(&s, "total")
    );
    assert!((output(&s, "mid_T") - 480.0).abs() < 1e-6);
    assert_eq!(output(&s, "sub_heat"), output(&s, "F1.heat"));
    // Mistakes in paths into the block's flowsheet, and a calculator that sets what a block's
    // mode computes there, are ui goldens: tests/ui/flowsheet_path_*.aro and
    // tests/ui/flowsheet_calc_sets_computed.aro.
    // A spec may not vary what a calculator of the block's flowsheet sets (`T_hot` sets C).
    let t = text.replace("by varying F1.H.T_out", "by varying F1.C.T_out");
    let m = load_text(&t);
    let th = Thermo::new(&m.components);
    let fs = m.flowsheets.iter().find(|f| f.name == "top").unwrap();
    let e = flowsheet::solve(&m, fs, &th, &Options::default(), None).unwrap_err();
    assert!(
        e.message.contains("which a calculator sets"),
        "{}",
        e.message
    );
}

#[test]
fn energy_streams_carry_heat_from_a_cooler_to_a_heater_and_report_a_blowers_power() {
    // Feed-effluent heat integration through an energy stream: the cooler's heat preheats the
    // feed, a loop that closes through `q` alone.
    let text = "
use stdlib::components
use stdlib::units
flowsheet integrated {
  stream feed = feed(T: 300 K, P: 2 bar, molar_flow: 50 mol/s, mole_frac: {N2: 0.79, O2: 0.21})
  stream pre, hot, cooled, out
  stream q: W
  stream w: kW
  block H1 = Heater(feed: feed, product: pre, heat_in: q)
  block R = Heater(feed: pre, product: hot, T_out: 600 K)
  block C1 = Heater(feed: hot, product: cooled, T_out: 350 K, heat_out: q)
  block B = Compressor(feed: cooled, product: out, P_out: 3 bar, power: w)
  recovered = q.power
  blower = w.power
  trim = R.duty
}
";
    let m = load_text(text);
    let s = run(&m, "integrated", &Options::default());
    assert!(s.converged, "{:?}", s.error);
    common::assert_balances(&m, "integrated", &s);
    let th = Thermo::new(&m.components);
    let n = &s.streams[0].flows;
    // Closed form: the cooler takes the gas from 600 K to 350 K whatever the preheat.
    let q = th.enthalpy_flow(n, 600.0).unwrap() - th.enthalpy_flow(n, 350.0).unwrap();
    assert!(
        (output(&s, "recovered") - q).abs() < 1e-6 * q,
        "{} against {q}",
        output(&s, "recovered")
    );
    let fs = &m.flowsheets[0];
    let r = |b: &str, k: &str| s.results[fs.blocks.iter().position(|x| x.name == b).unwrap()][k];
    assert!((r("H1", "duty") - q).abs() < 1e-6 * q);
    // The trim heater supplies only what the preheat leaves.
    let trim = th.enthalpy_flow(n, 600.0).unwrap() - th.enthalpy_flow(n, 300.0).unwrap() - q;
    assert!((output(&s, "trim") - trim).abs() < 1e-6 * trim.abs());
    // An energy stream carries the power its producer delivers: a blower's is minus its work.
    assert_eq!(output(&s, "blower"), -r("B", "work"));
    assert!(s.loops.len() == 1 && s.loops[0].converged, "{:?}", s.loops);
    // The same answer with the energy stream as the tear.
    let opt = Options {
        preferred_tears: vec!["q".into()],
        ..Options::default()
    };
    let s2 = run(&m, "integrated", &opt);
    assert!(
        s2.converged && s2.loops[0].tears == vec!["q".to_string()],
        "{:?}",
        s2.loops
    );
    assert!((output(&s2, "recovered") - q).abs() < 1e-6 * q);
    // A spec on an energy stream's power: recover a tenth more heat by cooling further.
    let specced = load_text(&text.replace(
        "  recovered = q.power",
        "  recovered = q.power\n  spec q.power == 1.1 * QREF W by varying C1.T_out within [300 K, 500 K]"
            .replace("QREF", &format!("{q}"))
            .as_str(),
    ));
    let s3 = run(&specced, "integrated", &Options::default());
    assert!(s3.converged, "{:?}", s3.error);
    assert!((output(&s3, "recovered") - 1.1 * q).abs() < 1e-6 * q);
    // The report lists the energy streams apart.
    let md = aro::driver::flowsheet::markdown(&m, fs, &s);
    assert!(
        md.contains("## Energy streams") && md.contains("| q |"),
        "{md}"
    );
    // `stream w: kW` is reported in kW: minus the blower's work over 1000.
    let row = md
        .lines()
        .find(|l| l.starts_with("| w |"))
        .expect("a row for w");
    let cells: Vec<&str> = row.split('|').map(str::trim).collect();
    let kw: f64 = cells[2].parse().unwrap();
    assert!(
        cells[3] == "kW" && (kw + r("B", "work") / 1e3).abs() < 1e-3 * kw.abs(),
        "{row}"
    );
    // Mistakes: an energy port given a stream of material, a material port given an energy
    // stream, a unit that is no power, `power` of a stream of material, a feed on an energy
    // stream; ui goldens: tests/ui/flowsheet_energy_*.aro, flowsheet_material_port_given_energy
    // and flowsheet_power_of_material.
}

#[test]
fn a_splitter_by_flow_sends_that_flow_to_its_first_outlet() {
    let m = load_text(
        "use stdlib::components
use stdlib::units
flowsheet s {
  stream feed = feed(T: 300 K, P: 2 bar, molar_flow: 50 mol/s, mole_frac: {N2: 0.79, O2: 0.21})
  stream a, b
  block S = Splitter(feed: feed, a: a, b: b, flow_a: 12 mol/s)
}
",
    );
    let s = run(&m, "s", &Options::default());
    assert!(s.converged, "{:?}", s.error);
    assert!((s.streams[1].total() - 12.0).abs() < 1e-12);
    assert!((s.streams[2].total() - 38.0).abs() < 1e-12);
    assert!((s.results[0]["fraction_a"] - 0.24).abs() < 1e-15);
    common::assert_balances(&m, "s", &s);
    let too_much = load_text(
        "use stdlib::components
use stdlib::units
flowsheet s {
  stream feed = feed(T: 300 K, P: 2 bar, molar_flow: 50 mol/s, mole_frac: {N2: 0.79, O2: 0.21})
  stream a, b
  block S = Splitter(feed: feed, a: a, b: b, flow_a: 60 mol/s)
}
",
    );
    let s = run(&too_much, "s", &Options::default());
    assert!(!s.converged);
    let e = s.error.unwrap();
    assert!(
        e.message.contains("more than its feed holds"),
        "{}",
        e.message
    );
}

#[test]
fn a_splitter_by_flow_inside_a_recycle_converges_from_an_empty_start() {
    // The loop starts empty, so the first passes see less feed than the blowdown asks for.
    let m = load_text(
        "use stdlib::components
use stdlib::units
flowsheet r {
  stream feed = feed(T: 300 K, P: 2 bar, molar_flow: 10 mol/s, mole_frac: {N2: 0.79, O2: 0.21})
  stream mixed, hot, back, purge
  block M = Mixer(feeds: [feed, back], product: mixed)
  block H = Heater(feed: mixed, product: hot, T_out: 400 K)
  block S = Splitter(feed: hot, a: purge, b: back, flow_a: 10 mol/s)
}
",
    );
    let s = run(&m, "r", &Options::default());
    assert!(s.converged, "{:?}", s.error);
    assert!((s.streams[4].total() - 10.0).abs() < 1e-8);
}

#[test]
fn every_shipped_flowsheet_closes_its_balances() {
    for (path, name) in [
        ("models/converter.aro", "converter"),
        ("models/acid.aro", "acid"),
    ] {
        let m = load(path);
        let s = run(&m, name, &Options::for_flowsheet(&m.flowsheets[0]));
        assert!(s.converged, "{path}: {:?}", s.error);
        common::assert_balances(&m, name, &s);
    }
}

#[test]
fn a_multi_splitter_sends_each_fraction_to_its_outlet() {
    let text = "use stdlib::components
use stdlib::units
flowsheet s {
  stream feed = feed(T: 300 K, P: 2 bar, molar_flow: 50 mol/s, mole_frac: {N2: 0.79, O2: 0.21})
  stream a, b, c
  block S = MultiSplitter(feed: feed, products: [a, b, c], fractions: [0.2, 0.3, 0.5])
}
";
    let m = load_text(text);
    let s = run(&m, "s", &Options::default());
    assert!(s.converged, "{:?}", s.error);
    for (k, f) in [(1, 0.2), (2, 0.3), (3, 0.5)] {
        assert!((s.streams[k].total() - 50.0 * f).abs() < 1e-12, "{k}");
    }
    common::assert_balances(&m, "s", &s);
    let m = load_text(&text.replace("[0.2, 0.3, 0.5]", "[0.2, 0.3, 0.6]"));
    let e = run(&m, "s", &Options::default()).error.expect("an error");
    assert!(e.message.contains("sum to"), "{}", e.message);
    // A fraction too few is a ui golden: tests/ui/flowsheet_multisplitter_fraction_count.aro.
}

const CIRCUIT: &str = "use stdlib::components
use stdlib::units
// An acid circuit: a tower's acid returns to its tank, the tank's level holds the circulation,
// and the overflow leaves. From an empty start the tower would see no acid.
flowsheet circuit {
  stream gas = feed(T: 460 K, P: 1.1 bar, molar_flow: 50 mol/s, mole_frac: {SO3: 0.1, O2: 0.1, N2: 0.8})
  stream water = feed(T: 300 K, P: 3 bar, molar_flow: 5 mol/s, mass_frac: {H2O: 1}, phase: liquid)
  stream acid, vent, out, circ, product
  stream tank = estimate(T: 330 K, P: 3 bar, molar_flow: 120 mol/s,
                         mass_frac: {H2SO4: 0.985, H2O: 0.015}, phase: liquid)
  block C = Absorber(gas: gas, acid: acid, vent: vent, product: out, so3_efficiency: 1)
  block T = Tank(feeds: [out, water], product: tank)
  block S = Splitter(feed: tank, a: circ, b: product, flow_a: 100 mol/s)
  block E = Heater(feed: circ, product: acid, T_out: 330 K)
  // The water that keeps the acid at 98.5 %: the SO3 absorbed and the product's water.
  calc water.molar_flow = C.absorbed_SO3 * (1 + 98.072 * 0.015 / (0.985 * 18.015))
}
";

#[test]
fn an_estimate_starts_a_loop_and_is_its_tear() {
    let m = load_text(CIRCUIT);
    let s = run(&m, "circuit", &Options::default());
    assert!(s.converged, "{:?}", s.error);
    assert_eq!(s.loops.len(), 1);
    assert_eq!(s.loops[0].tears, vec!["tank".to_string()]);
    common::assert_balances(&m, "circuit", &s);
    // The product carries the 5 mol/s of SO3 as 98.5 % acid: the calculator closes the balance.
    let fs = &m.flowsheets[0];
    let st = |n: &str| s.streams[fs.streams.iter().position(|x| x.name == n).unwrap()].clone();
    let th = Thermo::new(&m.components);
    let c = |f: &str| m.components.iter().position(|x| x.name == f).unwrap();
    let p = st("product");
    let (a, w) = (p.flows[c("H2SO4")], p.flows[c("H2O")]);
    assert!((a - 5.0).abs() < 1e-8, "{a}");
    let strength = a * th.species[c("H2SO4")].molar_mass
        / (a * th.species[c("H2SO4")].molar_mass + w * th.species[c("H2O")].molar_mass);
    assert!((strength - 0.985).abs() < 1e-6, "{strength}");
    // Without the estimate the loop starts empty and the tower has no acid to absorb into.
    let bare = CIRCUIT.replace(
        "stream tank = estimate(T: 330 K, P: 3 bar, molar_flow: 120 mol/s,
                         mass_frac: {H2SO4: 0.985, H2O: 0.015}, phase: liquid)",
        "stream tank",
    );
    let m2 = load_text(&bare);
    let s2 = run(&m2, "circuit", &Options::default());
    assert!(!s2.converged);
    // An estimate is for a stream a block makes: a ui golden,
    // tests/ui/flowsheet_estimate_not_computed.aro.
}

#[test]
fn specs_newton_cannot_start_are_met_one_at_a_time() {
    // At the start the boiler's outlet is all vapour, where its vapour fraction does not
    // respond to the water: Newton's Jacobian is singular there. One spec at a time, each
    // by a bracketing method, meets both.
    let text = "use stdlib::components
use stdlib::units
flowsheet boiler {
  stream gas = feed(T: 1100 K, P: 1.3 bar, molar_flow: 200 mol/s, mole_frac: {O2: 0.1, N2: 0.9})
  stream water = feed(T: 300 K, P: 20 bar, mass_flow: 1.1 kg/s, mass_frac: {H2O: 1})
  stream cooled, wet
  block B = HeatExchanger(hot_in: gas, cold_in: water, hot_out: cooled, cold_out: wet,
                          hot_T_out: 600 K)
  spec wet.vapor_fraction == 0.9 by varying water.mass_flow within [0.2 kg/s, 10 kg/s]
  spec cooled.T == 550 K by varying B.hot_T_out within [400 K, 800 K]
}
";
    let m = load_text(text);
    let s = run(&m, "boiler", &Options::default());
    assert!(s.converged, "{:?}", s.error);
    let fs = &m.flowsheets[0];
    let st = |n: &str| s.streams[fs.streams.iter().position(|x| x.name == n).unwrap()].clone();
    assert!((st("wet").vf - 0.9).abs() < 1e-6, "{}", st("wet").vf);
    assert!((st("cooled").t - 550.0).abs() < 1e-5);
    // The duty equals what the water took up: saturated liquid to vapour fraction 0.9 at 20
    // bar plus its heating from 300 K, by IAPWS-IF97 directly.
    let th = Thermo::new(&m.components);
    let q = th.enthalpy(&st("gas")).unwrap() - th.enthalpy(&st("cooled")).unwrap();
    let h_in = aro::flowsheet::steam::h_pt(20e5, 300.0).unwrap();
    let h_out = aro::flowsheet::steam::h_px(20e5, 0.9).unwrap();
    let c = m.components.iter().position(|x| x.name == "H2O").unwrap();
    let mass = st("water").flows[c] * th.species[c].molar_mass;
    assert!(
        (q - mass * (h_out - h_in)).abs() < 1e-6 * q,
        "{q} against {}",
        mass * (h_out - h_in)
    );
}

/// An equilibrium bed's extent is the root that plain bisection on ln K - ln Q along the
/// adiabat finds (halving the allowed extents until they meet, far past the resolution of the
/// flows), for feeds far from equilibrium on either side, with and without SO3, lean in O2,
/// hot, and one already at equilibrium (the product of another bed).
#[test]
fn equilibrium_bed_extent_matches_bisection() {
    let feeds = [
        ("700 K", 0.08, 0.13, 0.0),
        ("690 K", 0.11, 0.10, 0.0),
        ("700 K", 0.01, 0.15, 0.07),
        ("1100 K", 0.002, 0.15, 0.08),
        ("750 K", 0.10, 0.01, 0.0),
        ("1300 K", 0.08, 0.13, 0.0),
    ];
    let mut text = String::from("use stdlib::components\nuse stdlib::units\nflowsheet beds {\n");
    for (k, (t, so2, o2, so3)) in feeds.iter().enumerate() {
        let n2 = 1.0 - so2 - o2 - so3;
        text += &format!(
            "  stream f{k} = feed(T: {t}, P: 1.3 bar, molar_flow: 100 mol/s, mole_frac: {{SO2: {so2}, O2: {o2}, SO3: {so3}, N2: {n2}}})\n  stream p{k}\n  block B{k} = EquilibriumBed(feed: f{k}, product: p{k})\n"
        );
    }
    text += "  stream again\n  block B6 = EquilibriumBed(feed: p0, product: again)\n}\n";
    let m = load_text(&text);
    let s = run(&m, "beds", &Options::default());
    assert!(s.converged, "{:?}", s.error);
    let fs = &m.flowsheets[0];
    let th = Thermo::new(&m.components);
    let stream = |name: &str| &s.streams[fs.streams.iter().position(|x| x.name == name).unwrap()];
    let idx = |f: &str| th.species.iter().position(|x| x.formula == f).unwrap();
    let (so2, o2, so3) = (idx("SO2"), idx("O2"), idx("SO3"));
    let g = |t: f64, i: usize| th.species[i].g(t).unwrap();
    let mut pairs: Vec<(String, String)> =
        (0..6).map(|k| (format!("f{k}"), format!("p{k}"))).collect();
    pairs.push(("p0".into(), "again".into()));
    for (inlet, outlet) in pairs {
        let (a, b) = (stream(&inlet), stream(&outlet));
        let h = th.enthalpy_flow(&a.flows, a.t).unwrap();
        let gap = |x: f64| {
            let mut n = a.flows.clone();
            n[so2] -= x;
            n[o2] -= 0.5 * x;
            n[so3] += x;
            let t = th.temperature(&n, h, 800.0).unwrap();
            let total: f64 = n.iter().sum();
            let ln_k = -(g(t, so3) - g(t, so2) - 0.5 * g(t, o2)) / (aro::flowsheet::thermo::R * t);
            let ln_q = (n[so3] / total).ln()
                - (n[so2] / total).ln()
                - 0.5 * (n[o2] / total).ln()
                - 0.5 * (a.p / 1e5).ln();
            ln_k - ln_q
        };
        let (mut lo, mut hi) = (-a.flows[so3], a.flows[so2].min(2.0 * a.flows[o2]));
        loop {
            let mid = 0.5 * (lo + hi);
            if mid <= lo || mid >= hi {
                break;
            }
            if gap(mid) > 0.0 {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        let x = b.flows[so3] - a.flows[so3];
        let scale = a.flows[so2].max(a.flows[so3]);
        assert!(
            (x - 0.5 * (lo + hi)).abs() <= 1e-10 * scale,
            "{inlet} -> {outlet}: the bed's extent {x}, bisection's {}",
            0.5 * (lo + hi)
        );
    }
}

/// A wet scrubber whose pump-around has no cooler: with its vent saturated with water (Raoult's
/// law on the liquor's water, IAPWS-IF97's saturation pressure), the loop settles near the
/// gas's adiabatic saturation temperature (about 303 K for this gas); with no water crossing,
/// where the gas's heat and the caustic's balance (about 330 K). The caustic brings more water
/// than the vent takes, so that the pump-around has a steady state.
#[test]
fn a_saturated_scrubber_vent_holds_raoults_water_and_cools_its_liquor() {
    let text = |saturation: &str| {
        format!(
            "
use stdlib::components
use stdlib::units

flowsheet wet {{
  stream gas = feed(T: 345 K, P: 104.81 kPa, molar_flow: 100 mol/s,
                    mole_frac: {{N2: 0.80, O2: 0.19, SO2: 0.0005, H2O: 0.0095}})
  stream caustic = feed(T: 300 K, P: 104.81 kPa, molar_flow: 20 mol/s,
                        mass_frac: {{NaOH: 0.1, H2O: 0.9}}, phase: liquid)
  stream pa = estimate(T: 312 K, P: 104.81 kPa, molar_flow: 500 mol/s, mass_frac: {{H2O: 1}},
                       phase: liquid)
  stream m, vent, liquor, bleed
  block M = Mixer(feeds: [caustic, pa], product: m)
  block E = Scrubber(gas: gas, caustic: m, vent: vent, liquor: liquor, efficiency: 0.9,
                     water_saturation: {saturation})
  block S = Splitter(feed: liquor, a: pa, b: bleed, flow_a: 500 mol/s)
  y_w = vent.x_H2O
  x_w = liquor.x_H2O
}}
"
        )
    };
    let mut temperatures = Vec::new();
    for saturation in ["1", "0"] {
        let m = load_text(&text(saturation));
        let s = run(&m, "wet", &Options::default());
        assert!(s.converged, "{saturation}: {:?}", s.error);
        common::assert_balances(&m, "wet", &s);
        let fs = m.flowsheets.iter().find(|f| f.name == "wet").unwrap();
        let stream = |name: &str| {
            let k = fs.streams.iter().position(|x| x.name == name).unwrap();
            &s.streams[k]
        };
        let vent = stream("vent");
        if saturation == "1" {
            let p_sat = aro::flowsheet::steam::p_sat(vent.t).unwrap();
            let want = output(&s, "x_w") * p_sat / 104_810.0;
            let y = output(&s, "y_w");
            assert!(
                (y - want).abs() < 1e-6 * want,
                "vent water {y} against Raoult's {want}"
            );
        } else {
            assert!((output(&s, "y_w") - 0.0095).abs() < 1e-4);
        }
        if saturation == "1" {
            // An adiabatic saturator: vent and liquor leave at one temperature.
            assert!(
                (vent.t - stream("liquor").t).abs() < 1e-6,
                "{} {}",
                vent.t,
                stream("liquor").t
            );
        }
        temperatures.push(stream("liquor").t);
    }
    assert!(
        temperatures[0] > 300.0 && temperatures[0] < 308.0,
        "{temperatures:?}"
    );
    assert!(
        temperatures[1] > 325.0 && temperatures[1] < 335.0,
        "{temperatures:?}"
    );
}

/// A scrubber against its liquor's equilibrium, checked with closed forms. A caustic short of
/// the SO2 leaves a sulfite-bisulfite buffer (Na/S between 1 and 2), over which the SO2 partial
/// pressure is Johnstone's form `p = M (2S - Na)^2 / (Na - S)`, `M = K2 / (K1 H)` (the
/// speciation when HSO3- and SO3-- dominate), and the pH Henderson-Hasselbalch's
/// `pK2 + log10((Na - S) / (2S - Na))`; the vent then carries `1 - efficiency` of the gas's SO2
/// and `efficiency` of what it would carry at `y*`. A caustic in excess holds no SO2 back: the
/// vent carries `1 - efficiency` of the gas's SO2. Both with water evaporating into the vent
/// (the liquor at the vent's temperature) and without (the liquor at its energy balance's).
/// The constants are typed here from their sources (Sander 2023; Seinfeld and Pandis, Table 7.4).
#[test]
fn a_scrubber_against_its_liquor_holds_the_back_pressure_of_johnstones_form() {
    let text = |naoh_mol_s: f64, saturation: u8| {
        format!(
            "
use stdlib::components
use stdlib::units

flowsheet wet {{
  stream gas = feed(T: 320 K, P: 104.81 kPa, molar_flow: 100 mol/s,
                    mole_frac: {{N2: 0.79, O2: 0.15, SO2: 0.01, H2O: 0.05}})
  stream caustic = feed(T: 300 K, P: 104.81 kPa, molar_flow: {total} mol/s,
                        mole_frac: {{NaOH: {x_naoh}, H2O: {x_w}}}, phase: liquid)
  stream pa = estimate(T: 310 K, P: 104.81 kPa, molar_flow: 500 mol/s, mass_frac: {{H2O: 1}},
                       phase: liquid)
  stream m, vent, liquor, bleed
  block M = Mixer(feeds: [caustic, pa], product: m)
  block E = Scrubber(gas: gas, caustic: m, vent: vent, liquor: liquor, efficiency: 0.9,
                     water_saturation: {saturation}, equilibrium: 1)
  block S = Splitter(feed: liquor, a: pa, b: bleed, flow_a: 500 mol/s)
  solver.max_iterations = 1000
  y = vent.x_SO2
  ph = E.pH
}}
",
            total = naoh_mol_s + 40.0,
            x_naoh = naoh_mol_s / (naoh_mol_s + 40.0),
            x_w = 40.0 / (naoh_mol_s + 40.0),
        )
    };
    for (naoh, saturation) in [(0.97, 1), (0.97, 0), (3.0, 1)] {
        let m = load_text(&text(naoh, saturation));
        let s = run(&m, "wet", &Options::default());
        assert!(s.converged, "{naoh} {saturation}: {:?}", s.error);
        common::assert_balances(&m, "wet", &s);
        let fs = m.flowsheets.iter().find(|f| f.name == "wet").unwrap();
        let stream = |name: &str| {
            let k = fs.streams.iter().position(|x| x.name == name).unwrap();
            &s.streams[k]
        };
        let c = |name: &str| m.components.iter().position(|x| x.name == name).unwrap();
        let liquor = stream("liquor");
        let kg = liquor.flows[c("H2O")] * 0.018015;
        let na = (liquor.flows[c("NaOH")] + liquor.flows[c("NaHSO3")]) / kg;
        let sulfur = liquor.flows[c("NaHSO3")] / kg;
        let t = liquor.t;
        let at = |k: f64, slope: f64| k * (slope * (1.0 / t - 1.0 / 298.15)).exp();
        let (henry, k1, k2) = (at(1.3e-5, 2900.0), at(1.3e-2, 1960.0), at(6.6e-8, 1500.0));
        let y = output(&s, "y");
        let v_out = stream("vent").total();
        if naoh < 2.0 {
            // 0.97 mol/s of NaOH for up to 1 mol/s of SO2: a buffer, mostly bisulfite.
            assert!(sulfur > 0.5 * na && sulfur < na, "{na} {sulfur}");
            let p = k2 / (k1 * henry) * (2.0 * sulfur - na).powi(2) / (na - sulfur);
            let y_star = p / 104_810.0;
            let want = 0.9 * y_star + 0.1 * 1.0 / v_out;
            assert!(
                (y - want).abs() < 2e-3 * want,
                "vent SO2 {y} against {want} (y* {y_star})"
            );
            assert!(
                0.9 * y_star > 0.05 * y,
                "the liquor holds SO2 back: {y_star} of {y}"
            );
            let ph = -k2.log10() + ((na - sulfur) / (2.0 * sulfur - na)).log10();
            assert!(
                (output(&s, "ph") - ph).abs() < 0.01,
                "{} {ph}",
                output(&s, "ph")
            );
        } else {
            // Free hydroxide: no back-pressure; the vent's flow differs from the gas's by the
            // SO2 taken up and the water that evaporates.
            assert!(na > 2.0 * sulfur, "{na} {sulfur}");
            let want = 0.1 * 1.0 / v_out;
            assert!(
                (y - want).abs() < 1e-9 * want,
                "vent SO2 {y} against {want}"
            );
            assert!(output(&s, "ph") > 12.0, "{}", output(&s, "ph"));
        }
    }
}
