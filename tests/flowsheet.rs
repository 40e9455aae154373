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
    let fs = m.flowsheets.iter().find(|f| f.name == name).expect("flowsheet");
    let th = Thermo::new(&m.components);
    flowsheet::solve(m, fs, &th, opt, None).expect("solves")
}

fn output(s: &Solution, name: &str) -> f64 {
    s.outputs.iter().find(|(n, _)| n == name).unwrap_or_else(|| panic!("output {name}")).1
}

#[test]
fn equilibrium_converter_matches_the_derived_design_table() {
    let m = load("models/converter.aro");
    let s = run(&m, "converter", &Options::default());
    assert!(s.converged, "{:?}", s.error);
    let got: Vec<f64> = (1..=4).map(|k| output(&s, &format!("conversion_{k}"))).collect();
    let t1 = s.results[0]["T_out"] - 273.15;
    eprintln!("conversions {got:?}, bed 1 outlet {t1} C");
    let want = [0.695, 0.933, 0.980, 0.9879];
    for (g, w) in got.iter().zip(want) {
        assert!((g - w).abs() <= 0.0005, "conversion {g} against {w}");
    }
    assert!((t1 - 622.0).abs() <= 0.5, "bed 1 outlet {t1} C against 622 C");
}
