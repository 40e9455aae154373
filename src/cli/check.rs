//! `aro check` and `aro lower`: models checked through the driver, the result printed in
//! words or as the driver's JSON document, the checked model printed in its lowered forms.

use super::output::{load, load_with, Output};
use aro::diagnostics;
use aro::driver::run::Exit;
use aro::driver::{self, report, Settings};
use aro::ir;
use clap::ValueEnum;
use std::path::{Path, PathBuf};

/// What `aro lower` prints.
#[derive(Clone, Copy, ValueEnum)]
pub enum Emit {
    /// The checked model in SI units, as JSON.
    Ir,
    /// The conic program of every robust controller and problem, as canonical text.
    Conic,
}

/// `aro check`: each file is its own program (with what it uses); one file's names do not
/// clash with another's.
pub fn check_cmd(files: &[PathBuf], stdlib: &Path, o: &Output) -> Exit {
    let mut worst = Exit::Success;
    let mut failed = 0;
    for f in files {
        match load_with(f, stdlib, o, true) {
            Ok(c) => {
                // The guards a run applies: an aro-MPC controller whose counterpart would not
                // fit in `--memory-limit` is refused here too, not first at `run`.
                if let Some(e) = c.model.controllers.iter().find_map(|ctl| {
                    driver::size_guard(
                        &c.model,
                        ctl,
                        aro::control::aro_mpc::Formulation::Sparse,
                        o.memory_limit,
                    )
                    .err()
                }) {
                    failed += 1;
                    o.errors(f, &c.sources, &[*e]);
                    worst = worst.worst(Exit::Failure);
                    continue;
                }
                let n = c.file_count();
                if o.json {
                    let out = report::CheckDocument::new(
                        f,
                        n,
                        diagnostics::to_json(&c.sources, &c.warnings),
                        driver::summary(&c.model),
                    );
                    if let Err(e) = o.json_out(&out) {
                        worst = o.fail(f, &c.sources, *e, Exit::Usage);
                    }
                } else {
                    let w = c.warnings.len();
                    println!(
                        "ok: {} ({n} file{} checked{})",
                        f.display(),
                        if n == 1 { "" } else { "s" },
                        match w {
                            0 => String::new(),
                            1 => ", 1 warning".into(),
                            _ => format!(", {w} warnings"),
                        }
                    );
                }
            }
            Err(code) => {
                failed += 1;
                worst = worst.worst(code);
            }
        }
    }
    if failed > 0 && files.len() > 1 && !o.json {
        eprintln!("error: {failed} of {} files have errors", files.len());
    }
    worst
}

/// `aro lower`: checks a model and prints its lowered form, the IR as JSON or the conic
/// programs as canonical text.
pub fn lower_cmd(
    file: &Path,
    emit: Emit,
    stdlib: &Path,
    settings: &Settings,
    text: &Output,
) -> Exit {
    let checked = match load(file, stdlib, text) {
        Ok(c) => c,
        Err(code) => return code,
    };
    match emit {
        Emit::Ir => match ir::dump(&checked.model) {
            Ok(dump) => println!("{dump}"),
            Err(e) => {
                let e = aro::error::Error::new(
                    aro::error::codes::OUTPUT,
                    format!("cannot write the model as JSON: {e}"),
                    Default::default(),
                );
                return text.fail(file, &checked.sources, e, Exit::Usage);
            }
        },
        Emit::Conic => match driver::conic_dump(&checked.model, settings.formulation) {
            Ok(dump) => print!("{dump}"),
            Err(e) => {
                eprint!(
                    "{}",
                    diagnostics::render(&checked.sources, &[*e], text.color)
                );
                return Exit::Failure;
            }
        },
    }
    Exit::Success
}
