//! Shared helpers for the integration tests: load and check a model through the library, with
//! the repository's standard library.

#![allow(dead_code)]

use aro::base::SourceMap;
use aro::error::Error;
use aro::ir::Model;
use std::path::{Path, PathBuf};

/// Loads and checks `path` (relative to the crate root, as tests run there).
pub fn check_file(path: &Path) -> (Model, SourceMap, Vec<Error>) {
    let text = std::fs::read_to_string(path).expect("test input readable");
    check_text(path, &text)
}

pub fn check_text(path: &Path, text: &str) -> (Model, SourceMap, Vec<Error>) {
    let c = aro::driver::check(
        &[(path.to_path_buf(), text.to_string())],
        Path::new("stdlib"),
        &aro::driver::RealFs,
    );
    (c.model, c.sources, c.errors)
}

/// Loads and checks `path`; every diagnostic, errors and warnings, in file order.
pub fn check_file_all(path: &Path) -> (SourceMap, Vec<Error>, usize) {
    let text = std::fs::read_to_string(path).expect("test input readable");
    let c = aro::driver::check(
        &[(path.to_path_buf(), text)],
        Path::new("stdlib"),
        &aro::driver::RealFs,
    );
    let warnings = c.warnings.len();
    let all = c.diagnostics();
    (c.sources, all, warnings)
}

/// The `.aro` files directly in `dir`, sorted.
pub fn aro_files(dir: &str) -> Vec<PathBuf> {
    let mut v: Vec<PathBuf> = std::fs::read_dir(dir)
        .expect("test folder exists")
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "aro"))
        .collect();
    v.sort();
    v
}

/// Checks a shipped model and runs its simulation `name`.
pub fn simulate_shipped(path: &str, name: &str) -> (Model, aro::control::simulate::Outcome) {
    let (m, sources, errors) = check_file(Path::new(path));
    assert!(
        errors.is_empty(),
        "{}",
        aro::diagnostics::render(&sources, &errors, false)
    );
    let sim = m
        .simulations
        .iter()
        .find(|s| s.name == name)
        .unwrap_or_else(|| panic!("simulation {name} in {path}"))
        .clone();
    let out = aro::control::simulate::simulate(&m, &sim, &|| {}).expect("simulates");
    (m, out)
}

/// Every block of flowsheet `name` closes its mass balance and its energy balance (with the
/// heat or work it takes from outside) to 1e-9 relative.
#[allow(dead_code)]
pub fn assert_balances(m: &Model, name: &str, s: &aro::flowsheet::Solution) {
    use aro::flowsheet::thermo::Thermo;
    let fs = m
        .flowsheets
        .iter()
        .find(|f| f.name == name)
        .expect("flowsheet");
    let th = Thermo::new(&m.components);
    for (b, block) in fs.blocks.iter().enumerate() {
        let (inlets, outlets) = aro::flowsheet::units::ports(&m[block.unit]);
        let side = |ports: &[&str]| -> (f64, f64, f64) {
            let mut mass = 0.0;
            let mut h = 0.0;
            let mut scale = 0.0;
            for st in ports.iter().flat_map(|p| &block.connections[*p]) {
                let st = &s.streams[st.index];
                mass += st.mass_flow(m);
                let hs = th.enthalpy(st).expect("enthalpy");
                h += hs;
                scale += hs.abs() + st.mass_flow(m) * 1e3 * st.t;
            }
            (mass, h, scale)
        };
        let (m_in, h_in, s_in) = side(&inlets);
        let (m_out, h_out, s_out) = side(&outlets);
        // Heat or work from outside the flowsheet: a heater's duty, a compressor's work; an
        // exchanger's duty stays inside the block.
        let duty = match m[block.unit].implementation {
            aro::ir::Implementation::Heater => s.results[b]["duty"],
            aro::ir::Implementation::Compressor | aro::ir::Implementation::Pump => {
                s.results[b]["work"]
            }
            aro::ir::Implementation::Deaerator => s.results[b]["duty"],
            aro::ir::Implementation::CoolingTower => -s.results[b]["duty"],
            // A unit written in aro that declares a duty takes it from outside.
            aro::ir::Implementation::Equations => s.results[b].get("duty").copied().unwrap_or(0.0),
            _ => 0.0,
        };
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
