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
