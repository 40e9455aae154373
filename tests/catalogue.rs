//! The unit catalogue: the unit added through it (a fixed-conversion reactor) against a
//! second method (the equilibrium bed at the same conversion) and its own balances, and the
//! slots `B.name` resolves to.

mod common;

use aro::flowsheet::{self, thermo::Thermo, Options, Solution};
use aro::ir::{BlockField, Model, Quantity};
use std::path::Path;

fn load_text(text: &str) -> Model {
    let (m, sources, errors) = common::check_text(Path::new("test.aro"), text);
    assert!(
        errors.is_empty(),
        "{}",
        aro::diagnostics::render(&sources, &errors, false)
    );
    m
}

fn solve(m: &Model) -> Solution {
    let th = Thermo::new(&m.components);
    flowsheet::solve(m, &m.flowsheets[0], &th, &Options::default(), None).expect("solves")
}

fn model(block: &str) -> String {
    format!(
        "use stdlib::components\nuse stdlib::units\nflowsheet f {{\n  stream gas = feed(T: 700 K, P: 1.3 bar, molar_flow: 822 kmol/h, mole_frac: {{SO2: 0.10, O2: 0.11, N2: 0.79}})\n  stream out\n  {block}\n  T_product = out.T\n}}\n"
    )
}

#[test]
fn a_reactor_at_the_equilibrium_conversion_is_the_equilibrium_bed() {
    let eq = load_text(&model("block Q = EquilibriumBed(feed: gas, product: out)"));
    let s_eq = solve(&eq);
    assert!(s_eq.converged, "{:?}", s_eq.error);
    let x = s_eq.results[0]["conversion"];
    assert!(x > 0.5 && x < 1.0, "{x}");
    let r = load_text(&model(&format!(
        "block R = ConversionReactor(feed: gas, product: out, conversion: {x:.17})"
    )));
    let s = solve(&r);
    assert!(s.converged, "{:?}", s.error);
    // The same outlet by two routes: a root of the equilibrium gap, and a fixed extent with
    // the adiabatic temperature solved from it.
    let (t_eq, t) = (s_eq.results[0]["T_out"], s.results[0]["T_out"]);
    assert!((t - t_eq).abs() < 1e-6, "{t} K vs {t_eq} K");
    assert!((s.results[0]["equilibrium_conversion"] - x).abs() < 1e-9);
    // Its balances: every element closes, and the extent is the SO2 converted.
    let so2_in = 822.0 / 3.6 * 0.10;
    assert!((s.results[0]["extent"] - x * so2_in).abs() < 1e-9 * so2_in);
    let th = Thermo::new(&r.components);
    let (feed, out) = (&s.streams[0], &s.streams[1]);
    let h_in = th.enthalpy(feed).unwrap();
    let h_out = th.enthalpy(out).unwrap();
    assert!(
        (h_in - h_out).abs() < 1e-6 * h_in.abs(),
        "{h_in} vs {h_out}"
    );
}

#[test]
fn a_reactor_takes_its_heat_loss_out_of_the_gas() {
    let a = solve(&load_text(&model(
        "block R = ConversionReactor(feed: gas, product: out, conversion: 0.5)",
    )));
    let b = solve(&load_text(&model(
        "block R = ConversionReactor(feed: gas, product: out, conversion: 0.5, heat_loss: 100 kW)",
    )));
    let th = Thermo::new(
        &load_text(&model(
            "block R = ConversionReactor(feed: gas, product: out, conversion: 0.5)",
        ))
        .components,
    );
    let (ha, hb) = (
        th.enthalpy(&a.streams[1]).unwrap(),
        th.enthalpy(&b.streams[1]).unwrap(),
    );
    assert!((ha - hb - 1e5).abs() < 1e-3, "{ha} - {hb}");
    assert!(b.results[0]["T_out"] < a.results[0]["T_out"]);
}

#[test]
fn a_conversion_beyond_equilibrium_is_refused() {
    let m = load_text(&model(
        "block R = ConversionReactor(feed: gas, product: out, conversion: 0.999)",
    ));
    let th = Thermo::new(&m.components);
    let e = match flowsheet::solve(&m, &m.flowsheets[0], &th, &Options::default(), None) {
        Err(e) => e,
        Ok(s) => s.error.expect("a conversion beyond equilibrium fails"),
    };
    assert!(
        e.message
            .contains("beyond the adiabatic equilibrium conversion"),
        "{}",
        e.message
    );
}

#[test]
fn block_names_resolve_to_the_catalogue_slots() {
    // A heater given its outlet temperature: `T_out` is its parameter, `duty` its result; one
    // given its duty the other way round.
    let m = load_text(
        "use stdlib::components\nuse stdlib::units\nflowsheet f {\n  stream a = feed(T: 400 K, P: 1 bar, molar_flow: 1 mol/s, mole_frac: {N2: 1})\n  stream b, c\n  block H1 = Heater(feed: a, product: b, T_out: 500 K)\n  block H2 = Heater(feed: b, product: c, duty: 1 kW)\n  q1 = H1.duty\n  t1 = H1.T_out\n  q2 = H2.duty\n  t2 = H2.T_out\n}\n",
    );
    let fs = &m.flowsheets[0];
    let slot = |block: &str, field: &str| {
        fs.quantities
            .iter()
            .find_map(|q| match q {
                Quantity::Block {
                    block: b,
                    field: f,
                    slot,
                } if b.name == block && f == field => Some(*slot),
                _ => None,
            })
            .expect("quantity")
    };
    // The heater's parameters are T_out, duty, dp (then heat_in); its results duty, T_out.
    assert_eq!(slot("H1", "T_out"), BlockField::Param(0));
    assert_eq!(slot("H1", "duty"), BlockField::Result(0));
    assert_eq!(slot("H2", "duty"), BlockField::Param(1));
    assert_eq!(slot("H2", "T_out"), BlockField::Result(1));
    let s = solve(&m);
    assert!(s.converged, "{:?}", s.error);
    let out = |n: &str| s.outputs.iter().find(|(k, _)| k == n).expect("output").1;
    assert_eq!(out("t1"), 500.0);
    assert_eq!(out("q2"), 1000.0);
    assert!(out("q1") > 0.0 && out("t2") > 500.0);
}
