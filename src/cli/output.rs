//! Where and how results and errors are printed, and the file IO every command shares:
//! reading a model, loading it through the driver, writing a file.

use aro::base::SourceMap;
use aro::diagnostics;
use aro::driver::run::Exit;
use aro::driver::{self, report};
use std::path::{Path, PathBuf};

/// Where and how results and errors are printed.
pub struct Output {
    pub color: bool,
    pub json: bool,
    pub deny_warnings: bool,
    /// Bytes a robust counterpart may be estimated to need (`--memory-limit`).
    pub memory_limit: f64,
}

impl Output {
    /// Prints diagnostics: as one JSON document in the schema of `aro check --json`, or
    /// rendered on standard error with a count.
    pub fn errors(&self, file: &Path, sources: &SourceMap, errors: &[aro::error::Error]) {
        if self.json {
            self.failed(&report::Failed::new(
                file,
                diagnostics::to_json(sources, errors),
            ));
        } else {
            eprint!("{}", diagnostics::render(sources, errors, self.color));
            eprintln!(
                "error: {} error{} found",
                errors.len(),
                if errors.len() == 1 { "" } else { "s" }
            );
        }
    }

    /// Prints a failure document; one that cannot be serialised is said in words.
    fn failed(&self, doc: &report::Failed) {
        match report::document_json(doc) {
            Ok(text) => println!("{text}"),
            Err(e) => eprintln!("error: {}", e.message),
        }
    }

    /// Prints a JSON document; a value that cannot be serialised is reported, never printed as
    /// empty output.
    pub fn json_out<T: serde::Serialize>(&self, v: &T) -> Result<(), Box<aro::error::Error>> {
        println!("{}", report::document_json(v)?);
        Ok(())
    }

    /// Reports an error that is not about a place in the sources (a file that cannot be
    /// written, nothing to run): in words, or as JSON in the schema of `aro check --json`.
    pub fn fail(&self, file: &Path, sources: &SourceMap, e: aro::error::Error, code: Exit) -> Exit {
        if self.json {
            self.failed(&report::Failed::new(
                file,
                diagnostics::to_json(sources, &[e]),
            ));
        } else {
            eprintln!("error: {}", e.message);
        }
        code
    }
}

/// Reads a model file; a file that cannot be read is a usage error (exit code 2), reported as
/// JSON when JSON is asked for.
pub fn read_root(f: &Path, o: &Output) -> Result<(PathBuf, String), Exit> {
    std::fs::read_to_string(f)
        .map(|t| (f.to_path_buf(), t))
        .map_err(|e| {
            let message = format!("cannot read {}: {e}", f.display());
            if o.json {
                let err = aro::error::Error::new(
                    aro::error::codes::IMPORT_NOT_FOUND,
                    message,
                    Default::default(),
                );
                o.errors(f, &SourceMap::default(), &[err]);
            } else {
                eprintln!("error: {message}");
            }
            Exit::Usage
        })
}

/// Loads and checks one model file through the driver; prints diagnostics and gives the exit
/// code when it does not check.
pub fn load(f: &Path, stdlib: &Path, out: &Output) -> Result<driver::Checked, Exit> {
    load_with(f, stdlib, out, false)
}

/// As [`load`]; `warnings_in_document` when the caller prints them in its JSON document
/// (`aro check --json`), so they are not also printed on standard error.
pub fn load_with(
    f: &Path,
    stdlib: &Path,
    out: &Output,
    warnings_in_document: bool,
) -> Result<driver::Checked, Exit> {
    let root = read_root(f, out)?;
    let mut checked = driver::check(&[root], stdlib, &driver::RealFs);
    if out.deny_warnings {
        checked.deny_warnings();
    }
    if !checked.ok() {
        // The warnings too: they may explain the errors.
        if out.json {
            out.failed(
                &report::Failed::new(f, diagnostics::to_json(&checked.sources, &checked.errors))
                    .with_warnings(diagnostics::to_json(&checked.sources, &checked.warnings)),
            );
        } else {
            eprint!(
                "{}",
                diagnostics::render(&checked.sources, &checked.diagnostics(), out.color)
            );
            let n = checked.errors.len();
            eprintln!("error: {n} error{} found", if n == 1 { "" } else { "s" });
        }
        return Err(Exit::Failure);
    }
    {
        // Warnings go to standard error, unless the caller's document holds them.
        let shown_elsewhere = out.json && warnings_in_document;
        if !checked.warnings.is_empty() && !shown_elsewhere {
            eprint!(
                "{}",
                diagnostics::render(&checked.sources, &checked.warnings, out.color)
            );
            let n = checked.warnings.len();
            eprintln!(
                "warning: {n} warning{} (`--deny-warnings` makes them errors)",
                if n == 1 { "" } else { "s" }
            );
        }
    }
    Ok(checked)
}

/// Writes a file into `dir`, creating it, replaced whole (an interruption leaves the old file
/// or the new one); reports a failure.
pub fn write_file(dir: &Path, name: &str, text: &str) -> Result<(), Box<aro::error::Error>> {
    let path = dir.join(name);
    std::fs::create_dir_all(dir)
        .and_then(|_| aro::driver::study::replace_file(&path, text))
        .map_err(|e| {
            Box::new(aro::error::Error::new(
                aro::error::codes::OUTPUT,
                format!("cannot write {}: {e}", path.display()),
                Default::default(),
            ))
        })
}

/// The folder a model's results go to unless `--out` says otherwise: `out/<model name>`.
pub fn default_out(file: &Path) -> PathBuf {
    let stem = file
        .file_stem()
        .map_or_else(|| "model".to_string(), |s| s.to_string_lossy().into_owned());
    PathBuf::from("out").join(stem)
}

/// Reports the closed-loop runs that stopped (after the results were printed and written).
pub fn report_failures(sources: &SourceMap, color: bool, failures: &[aro::error::Error]) -> Exit {
    if failures.is_empty() {
        return Exit::Success;
    }
    // Each at its simulation, with its code.
    eprint!("{}", diagnostics::render(sources, failures, color));
    eprintln!(
        "error: {} closed-loop run{} stopped; the tables say why",
        failures.len(),
        if failures.len() == 1 { "" } else { "s" }
    );
    Exit::Failure
}
