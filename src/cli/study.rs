//! A study's result printed and written (by `aro run`), and `aro merge`: the records files of
//! a study's shards combined into its result.

use super::output::{default_out, load, write_file, Output};
use aro::driver;
use aro::driver::run::{self, Exit};
use aro::ir;
use std::path::{Path, PathBuf};

/// Prints and writes a study's result; returns its JSON and the errors the driver counts the
/// study as failed by.
pub fn study_result(
    res: &aro::study::StudyResult,
    out: &Path,
    records: &Path,
    st: &ir::Study,
    o: &Output,
) -> (serde_json::Value, Vec<aro::error::Error>) {
    if !o.json {
        print!("{}", aro::study::report::markdown(res));
    }
    let written = driver::study::write(out, res);
    if let (Ok(paths), false) = (&written, o.json) {
        println!(
            "wrote {} and {}",
            paths
                .first()
                .map_or(String::new(), |p| p.display().to_string()),
            records.display()
        );
    }
    let errors = run::study_errors(res, st, written.as_ref().err());
    (aro::study::report::json(res), errors)
}

/// The arguments of `aro merge`.
pub struct MergeArgs {
    pub file: PathBuf,
    /// The study.
    pub study: String,
    /// The shards' records files.
    pub records: Vec<PathBuf>,
    /// Folder for the result (default: `out/<model>`).
    pub out: Option<PathBuf>,
}

/// `aro merge`: reads the records files of a study's shards, merges them through the driver,
/// and writes the combined records file and the study's result as one unsharded run would.
pub fn merge_cmd(args: &MergeArgs, stdlib: &Path, text: &Output) -> Exit {
    let file = &args.file;
    let c = match load(file, stdlib, text) {
        Ok(c) => c,
        Err(code) => return code,
    };
    let Some(st) = c.model.studies.iter().find(|s| s.name == args.study) else {
        eprintln!("error: {} has no study `{}`", file.display(), args.study);
        return Exit::Usage;
    };
    let mut texts = Vec::new();
    for r in &args.records {
        match driver::study::read_records(r) {
            Ok(Some(t)) => texts.push((r.clone(), t)),
            Ok(None) => {
                eprintln!("error: cannot read {}: no such file", r.display());
                return Exit::Usage;
            }
            Err(e) => {
                eprintln!("error: cannot read {}: {e}", r.display());
                return Exit::Usage;
            }
        }
    }
    let out = args.out.clone().unwrap_or_else(|| default_out(file));
    let res = match driver::study::merge(&c.model, st, &texts) {
        Ok(res) => res,
        Err(e) => return text.fail(file, &c.sources, *e, Exit::Failure),
    };
    let all = aro::study::Shard::ALL;
    let name = driver::study::records_name(st, all);
    let recs = driver::study::records_text(&c.model, st, all, &res.records);
    if let Err(e) = write_file(&out, &name, &recs) {
        return text.fail(file, &c.sources, *e, Exit::Usage);
    }
    merged_study_done(&res, &out, &out.join(&name))
}

/// Prints and writes a merged study's result; a failed solve among its points fails it.
fn merged_study_done(res: &aro::study::StudyResult, out: &Path, records: &Path) -> Exit {
    print!("{}", aro::study::report::markdown(res));
    match driver::study::write(out, res) {
        Ok(paths) => {
            println!(
                "wrote {} and {}",
                paths
                    .first()
                    .map_or(String::new(), |p| p.display().to_string()),
                records.display()
            );
        }
        Err(e) => {
            eprintln!("error: {e}");
            return Exit::Usage;
        }
    }
    let exit = Exit::of_merged_study(res);
    if exit != Exit::Success {
        eprintln!(
            "error: study `{}`: {} of its flowsheet solves failed; the report lists them",
            res.study,
            res.failures.len()
        );
    }
    exit
}
