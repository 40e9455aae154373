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
fn assert_balances(m: &Model, name: &str, s: &Solution) {
    let fs = m
        .flowsheets
        .iter()
        .find(|f| f.name == name)
        .expect("flowsheet");
    let th = Thermo::new(&m.components);
    for (b, block) in fs.blocks.iter().enumerate() {
        let sig = m.get(&block.unit).implementation.signature();
        let side = |ports: &[&str]| -> (f64, f64, f64) {
            let mut mass = 0.0;
            let mut h = 0.0;
            let mut scale = 0.0;
            for p in ports {
                let st = &s.streams[block.connections[*p].index];
                mass += st.mass_flow(m);
                let hs = th.enthalpy_flow(&st.flows, st.t).expect("enthalpy");
                h += hs;
                scale += hs.abs() + th.cp_flow(&st.flows, st.t).unwrap() * st.t;
            }
            (mass, h, scale)
        };
        let (m_in, h_in, s_in) = side(sig.inlets);
        let (m_out, h_out, s_out) = side(sig.outlets);
        let duty = s.results[b].get("duty").copied().unwrap_or(0.0);
        assert!(
            (m_in - m_out).abs() <= 1e-9 * m_in.max(1e-300),
            "{name}.{}: mass {m_in} in, {m_out} out",
            block.name
        );
        assert!(
            (h_in + duty - h_out).abs() <= 1e-9 * (s_in + s_out).max(1e-300),
            "{name}.{}: enthalpy {h_in} + duty {duty} in, {h_out} out",
            block.name
        );
    }
}

#[test]
fn converter_balances_close_on_every_bed_and_cooler() {
    let m = load("models/converter.aro");
    let s = run(&m, "converter", &Options::default());
    assert_balances(&m, "converter", &s);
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
        assert!(conv > 0.05 && conv < s.results[1]["conversion"]);
        assert_balances(&m, "bed", &s);
    }
    let m = load_text(&BED.replace("ACTIVITY", "1000"));
    let s = run(&m, "bed", &Options::default());
    let (kin, eq) = (s.results[0]["conversion"], s.results[1]["conversion"]);
    assert!(
        (kin - eq).abs() < 1e-6,
        "a very active bed reaches equilibrium: {kin} against {eq}"
    );
    assert!((s.results[0]["approach"] - 1.0).abs() < 1e-5);
}
