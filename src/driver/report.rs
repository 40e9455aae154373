//! The JSON documents the `aro` command prints, as types: the failure schema of
//! `aro check --json` that every command shares, and the documents of `check`, `solve`,
//! `simulate` and `run`. Diagnostics arrive already as JSON (the caller renders them); the
//! documents place them. Every object's keys come out sorted, as serde_json's map orders them:
//! [`document_json`] prints a document so, whatever the field order of the types inside.

use super::solve::SolveOutcome;
use crate::error::Error;
use serde::Serialize;
use serde_json::Value;
use std::path::Path;

/// A document as the command prints it: pretty JSON with the keys of every object sorted (the
/// document goes through `serde_json::Value`, whose map is ordered by key). A value that
/// cannot be serialised is an error, never empty output.
pub fn document_json<T: Serialize>(doc: &T) -> Result<String, Box<Error>> {
    let value = serde_json::to_value(doc).map_err(|e| {
        Box::new(Error::new(
            crate::error::codes::OUTPUT,
            format!("cannot write the result as JSON: {e}"),
            crate::base::Span::default(),
        ))
    })?;
    super::to_json(&value)
}

/// A command that failed, in the schema of `aro check --json`: the file, `ok: false` and the
/// errors; for a model that does not check, its warnings too (they may explain the errors).
#[derive(Clone, Debug, Serialize)]
pub struct Failed {
    pub errors: Value,
    pub file: String,
    pub ok: bool,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub warnings: Option<Value>,
}

impl Failed {
    /// The failure of the command on `file`, with its errors as JSON diagnostics.
    pub fn new(file: &Path, errors: Value) -> Self {
        Failed {
            errors,
            file: file.display().to_string(),
            ok: false,
            warnings: None,
        }
    }

    /// The same failure with the model's warnings beside the errors.
    pub fn with_warnings(mut self, warnings: Value) -> Self {
        self.warnings = Some(warnings);
        self
    }
}

/// A file that checks, as `aro check --json` prints it: no errors, its warnings, the number of
/// files its program read, and the summary of what it declares.
#[derive(Clone, Debug, Serialize)]
pub struct CheckDocument {
    pub errors: Vec<Value>,
    pub file: String,
    pub files: usize,
    pub ok: bool,
    pub summary: Value,
    pub warnings: Value,
}

impl CheckDocument {
    /// The document of a model that checks: `files` read, its warnings as JSON diagnostics,
    /// the summary of [`super::summary`].
    pub fn new(file: &Path, files: usize, warnings: Value, summary: Value) -> Self {
        CheckDocument {
            errors: vec![],
            file: file.display().to_string(),
            files,
            ok: true,
            summary,
            warnings,
        }
    }
}

/// What `aro solve --json` prints: every controller's and problem's result, and the errors of
/// every solve; `ok` when there are none.
#[derive(Clone, Debug, Serialize)]
pub struct SolveDocument<'a> {
    pub controllers: &'a [super::solve::ControllerSolve],
    pub errors: Value,
    pub file: String,
    pub ok: bool,
    pub problems: &'a [super::solve::ProblemSolve],
}

impl<'a> SolveDocument<'a> {
    /// The document of a finished solve; `errors` are the outcome's errors
    /// ([`SolveOutcome::errors`]) as JSON diagnostics.
    pub fn new(file: &Path, outcome: &'a SolveOutcome, errors: Value) -> Self {
        SolveDocument {
            controllers: &outcome.controllers,
            ok: outcome.errors().is_empty(),
            errors,
            file: file.display().to_string(),
            problems: &outcome.problems,
        }
    }
}

/// One simulation's result as `aro simulate --json` and `aro run --json` list it: its name and
/// the rows of its table.
#[derive(Clone, Debug, Serialize)]
pub struct SimulationRows {
    pub rows: Value,
    pub simulation: String,
}

impl From<&super::SimulationResult> for SimulationRows {
    fn from(r: &super::SimulationResult) -> Self {
        SimulationRows {
            rows: r.rows.clone(),
            simulation: r.name.clone(),
        }
    }
}

/// What `aro simulate --json` prints: the results as an array; with a run that stopped, the
/// schema of `aro check --json` with the results beside.
#[derive(Clone, Debug, Serialize)]
#[serde(untagged)]
pub enum SimulateDocument {
    /// Every run finished (or stopped only where a sweep finds no robust controller).
    Results(Vec<SimulationRows>),
    /// Some run stopped: the errors at their simulations, `ok: false`, and the results.
    Failed {
        errors: Value,
        file: String,
        ok: bool,
        results: Vec<SimulationRows>,
    },
}

impl SimulateDocument {
    /// The document of the simulations of `file`; `errors` are the stopped runs as JSON
    /// diagnostics (an empty array when none stopped).
    pub fn new(file: &Path, results: Vec<SimulationRows>, errors: Value) -> Self {
        if errors.as_array().is_some_and(|a| a.is_empty()) {
            SimulateDocument::Results(results)
        } else {
            SimulateDocument::Failed {
                errors,
                file: file.display().to_string(),
                ok: false,
                results,
            }
        }
    }
}

/// One result of `aro run`: a simulation's table, a flowsheet's report or a study's result,
/// each as its own JSON.
#[derive(Clone, Debug, Serialize)]
#[serde(untagged)]
pub enum RunResult {
    Simulation(SimulationRows),
    Flowsheet(Value),
    Study(Value),
}

/// What `aro run --json` prints: the summary of the model (its keys at the top level), the
/// results in the order they were run, and every failure of the run; `ok` when there is none.
#[derive(Clone, Debug, Serialize)]
pub struct RunDocument {
    #[serde(flatten)]
    pub summary: Value,
    pub errors: Value,
    pub file: String,
    pub ok: bool,
    pub results: Vec<RunResult>,
    pub warnings: Value,
}

impl RunDocument {
    /// The document of a finished run of `file`: the model's summary ([`super::summary`]), its
    /// results, its failures as JSON diagnostics (`ok` when there are none) and its warnings
    /// (a finished search's rejected candidates), which are not failures.
    pub fn new(
        file: &Path,
        summary: Value,
        results: Vec<RunResult>,
        errors: Value,
        warnings: Value,
    ) -> Self {
        RunDocument {
            summary,
            ok: errors.as_array().is_some_and(|a| a.is_empty()),
            errors,
            file: file.display().to_string(),
            results,
            warnings,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::json;

    /// The document as the command prints it, parsed back.
    fn printed<T: Serialize>(doc: &T) -> Value {
        let text = document_json(doc).expect("serialisable");
        serde_json::from_str(&text).expect("valid JSON")
    }

    #[test]
    fn a_failure_is_the_check_schema_with_warnings_only_when_given() {
        let f = Failed::new(Path::new("m.aro"), json!([{"code": "E0101"}]));
        let text = document_json(&f).expect("serialisable");
        assert_eq!(
            text,
            "{\n  \"errors\": [\n    {\n      \"code\": \"E0101\"\n    }\n  ],\n  \"file\": \"m.aro\",\n  \"ok\": false\n}"
        );
        let w = printed(&f.with_warnings(json!([])));
        assert_eq!(w["warnings"], json!([]));
        assert_eq!(w["ok"], json!(false));
    }

    #[test]
    fn a_checked_file_has_no_errors_and_its_summary() {
        let d = CheckDocument::new(Path::new("a/b.aro"), 3, json!([]), json!({"constants": 2}));
        let v = printed(&d);
        assert_eq!(v["file"], json!("a/b.aro"));
        assert_eq!(v["files"], json!(3));
        assert_eq!(v["ok"], json!(true));
        assert_eq!(v["errors"], json!([]));
        assert_eq!(v["summary"]["constants"], json!(2));
        // The keys in the order `aro check --json` has always printed them.
        let text = document_json(&d).expect("serialisable");
        let at: Vec<usize> = ["errors", "file", "files", "ok", "summary", "warnings"]
            .iter()
            .filter_map(|k| text.find(&format!("\n  \"{k}\"")))
            .collect();
        assert_eq!(at.len(), 6, "{text}");
        assert!(at.windows(2).all(|w| w[0] < w[1]), "{text}");
    }

    #[test]
    fn simulations_are_an_array_unless_a_run_stopped() {
        let rows = || {
            vec![SimulationRows {
                rows: json!([{"controller": "c"}]),
                simulation: "s".into(),
            }]
        };
        let ok = printed(&SimulateDocument::new(
            Path::new("m.aro"),
            rows(),
            json!([]),
        ));
        assert_eq!(
            ok,
            json!([{"rows": [{"controller": "c"}], "simulation": "s"}])
        );
        let stopped = printed(&SimulateDocument::new(
            Path::new("m.aro"),
            rows(),
            json!([{"code": "E0704"}]),
        ));
        assert_eq!(stopped["ok"], json!(false));
        assert_eq!(stopped["file"], json!("m.aro"));
        assert_eq!(stopped["errors"][0]["code"], json!("E0704"));
        assert_eq!(stopped["results"][0]["simulation"], json!("s"));
    }

    #[test]
    fn a_run_is_ok_only_without_failures() {
        let doc = |errors: Value, warnings: Value| {
            RunDocument::new(Path::new("m.aro"), json!({}), vec![], errors, warnings)
        };
        let ok = printed(&doc(json!([]), json!([])));
        assert_eq!(ok["ok"], json!(true));
        assert_eq!(ok["file"], json!("m.aro"));
        assert_eq!(ok["results"], json!([]));
        let failed = printed(&doc(json!([{"code": "E0704"}]), json!([])));
        assert_eq!(failed["ok"], json!(false));
        assert_eq!(failed["errors"][0]["code"], json!("E0704"));
        // A warning (a finished search's rejected candidates) leaves the run ok.
        let warned = printed(&doc(json!([]), json!([{"code": "E0706"}])));
        assert_eq!(warned["ok"], json!(true));
        assert_eq!(warned["warnings"][0]["code"], json!("E0706"));
    }

    #[test]
    fn a_run_puts_the_summary_beside_its_results_with_sorted_keys() {
        let d = RunDocument {
            summary: json!({"systems": [], "constants": 1}),
            errors: json!([]),
            file: "m.aro".into(),
            ok: true,
            warnings: json!([]),
            results: vec![
                RunResult::Study(json!({"study": "st"})),
                RunResult::Simulation(SimulationRows {
                    rows: json!([]),
                    simulation: "s".into(),
                }),
            ],
        };
        let text = document_json(&d).expect("serialisable");
        let v: Value = serde_json::from_str(&text).expect("valid JSON");
        assert_eq!(v["constants"], json!(1));
        assert_eq!(v["results"][0]["study"], json!("st"));
        assert_eq!(v["results"][1]["simulation"], json!("s"));
        let keys: Vec<&String> = v
            .as_object()
            .map(|o| o.keys().collect())
            .unwrap_or_default();
        assert_eq!(
            keys,
            [
                "constants",
                "errors",
                "file",
                "ok",
                "results",
                "systems",
                "warnings"
            ]
        );
        // Sorted in the text too, not only in the parsed value.
        assert!(text.find("\"constants\"") < text.find("\"errors\""));
        assert!(text.find("\"results\"") < text.find("\"systems\""));
    }
}
