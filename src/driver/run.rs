//! The policy of `aro run` and `aro simulate`, apart from printing: the order of a run's
//! stages, the studies it runs, which stopped closed-loop runs are failures and which are
//! findings (and the notes that say the findings), what a finished study counts as failed, and
//! the order in which a run's failures are reported.

use super::study::WriteError;
use super::{RunFailure, SimulationResult};
use crate::base::Span;
use crate::error::{codes, Error};
use crate::ir;
use crate::study::StudyResult;

/// One stage of `aro run`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Stage {
    /// Every simulation, its tables and figures written.
    Simulations,
    /// Every flowsheet converged and reported.
    Flowsheets,
    /// The studies asked for, then the comparison of those that finished.
    Studies,
}

/// The stages of `aro run`, in order: the simulations and the flowsheets when the model has
/// any, then the studies unless `--no-studies` (the comparison of no study writes nothing).
pub fn stages(m: &ir::Model, run_studies: bool) -> Vec<Stage> {
    let mut out = Vec::new();
    if !m.simulations.is_empty() {
        out.push(Stage::Simulations);
    }
    if !m.flowsheets.is_empty() {
        out.push(Stage::Flowsheets);
    }
    if run_studies {
        out.push(Stage::Studies);
    }
    out
}

/// Whether the model declares nothing `aro run` can run or show: no system, set,
/// controller, problem, plant, simulation, flowsheet or study (an empty file, one of comments,
/// one of components alone). Such a run did nothing and must not look like a success.
pub fn nothing_to_run(m: &ir::Model) -> bool {
    m.systems.is_empty()
        && m.uncertainty_sets.is_empty()
        && m.controllers.is_empty()
        && m.problems.is_empty()
        && m.plants.is_empty()
        && m.simulations.is_empty()
        && m.flowsheets.is_empty()
        && m.studies.is_empty()
}

/// A study named on the command line that the model does not declare.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct UnknownStudy(pub String);

/// The studies a run runs, in declaration order: those named (every one when none is), none
/// with `--no-studies`. A name the model lacks is refused even then.
pub fn studies_to_run<'m>(
    m: &'m ir::Model,
    names: &[String],
    no_studies: bool,
) -> Result<Vec<&'m ir::Study>, UnknownStudy> {
    if let Some(name) = names
        .iter()
        .find(|n| !m.studies.iter().any(|s| &s.name == *n))
    {
        return Err(UnknownStudy(name.clone()));
    }
    if no_studies {
        return Ok(vec![]);
    }
    Ok(m.studies
        .iter()
        .filter(|s| names.is_empty() || names.contains(&s.name))
        .collect())
}

/// The stopped runs of a simulation as (findings, failures). In a sweep, the horizons without
/// a robust controller are a finding; anything else that stopped a run is a failure, as in a
/// closed loop.
pub fn findings_and_failures(result: &SimulationResult) -> (Vec<RunFailure>, Vec<RunFailure>) {
    result
        .failures
        .iter()
        .cloned()
        .partition(|f| result.sweep && f.infeasible())
}

/// A run that stopped, as an error at its simulation (`span`); the cell of its table keeps
/// the reason.
pub fn run_failure_error(simulation: &str, f: &RunFailure, span: Span) -> Error {
    Error::new(
        codes::SIMULATION,
        format!("simulation {simulation}: {}", f.line()),
        span,
    )
    .label("in this simulation")
}

/// The stopped points of a sweep, a line per controller and scenario with the horizons as
/// ranges (`M = 10..21, 23`) and the first reason.
pub fn sweep_notes(failures: &[RunFailure]) -> Vec<String> {
    let first = |m: &str| m.lines().next().unwrap_or_default().trim().to_string();
    let mut groups: Vec<(&str, &str, Vec<usize>, &str)> = Vec::new();
    for f in failures {
        let m = f.horizon.unwrap_or(0);
        match groups
            .iter_mut()
            .find(|g| g.0 == f.controller && g.1 == f.scenario && first(g.3) == first(&f.message))
        {
            Some(g) => g.2.push(m),
            None => groups.push((&f.controller, &f.scenario, vec![m], &f.message)),
        }
    }
    groups
        .into_iter()
        .map(|(c, sc, mut ms, why)| {
            ms.sort_unstable();
            let mut ranges: Vec<String> = Vec::new();
            let mut i = 0;
            while i < ms.len() {
                let mut j = i;
                while j + 1 < ms.len() && ms[j + 1] == ms[j] + 1 {
                    j += 1;
                }
                ranges.push(if j > i {
                    format!("{}..{}", ms[i], ms[j])
                } else {
                    ms[i].to_string()
                });
                i = j + 1;
            }
            let why = why.lines().next().unwrap_or_default().trim();
            format!(
                "controller {c} on scenario {sc} at M = {}: {why}",
                ranges.join(", ")
            )
        })
        .collect()
}

/// What a finished study counts as failed, each an error at the study: its files that could
/// not be written (`written`), flowsheet solves that failed (its report lists them, with their
/// inputs; a warning, W0708, when they are a finished search's rejected candidates), and a
/// search that found no feasible point or did not finish.
pub fn study_errors(res: &StudyResult, st: &ir::Study, written: Option<&WriteError>) -> Vec<Error> {
    let mut errors = Vec::new();
    if let Some(e) = written {
        errors.push(Error::new(codes::OUTPUT, e.to_string(), st.span));
    }
    if !res.failures.is_empty() {
        let message = format!(
            "study `{}`: {} of its flowsheet solves failed",
            res.study,
            res.failures.len()
        );
        // A search that finished rejected the candidates whose solves failed, and its optimum
        // converged in every sample: failures at candidates only (its cases, evaluated after
        // it, are not candidates) are a warning. Every other study's failed solves are missing
        // from what it reports: an error.
        let searched = res.search.as_ref().is_some_and(|s| {
            s.found && s.finished && res.failures.iter().all(|f| f.point < s.points)
        });
        let e = if searched {
            Error::warning(codes::REJECTED_CANDIDATES, message, st.span)
                .note("the search counted the candidates they belong to infeasible; its optimum converged")
        } else {
            Error::new(codes::FLOWSHEET, message, st.span)
        };
        errors.push(
            e.label("this study")
                .note("the failed points and samples are listed in its report, with their inputs"),
        );
    }
    if let Some(sr) = &res.search {
        if !sr.found || !sr.finished {
            errors.push(
                Error::new(
                    codes::FLOWSHEET,
                    format!("study `{}`: {}", res.study, sr.status),
                    st.span,
                )
                .label("this study"),
            );
        }
    }
    errors
}

/// The failures of a run, by stage.
#[derive(Clone, Debug, Default)]
pub struct RunFailures {
    /// Closed-loop runs that stopped.
    pub simulations: Vec<Error>,
    /// Flowsheets that did not converge.
    pub flowsheets: Vec<Error>,
    /// Studies that failed or met failures.
    pub studies: Vec<Error>,
    /// The signal that stopped the run's studies (SIGINT 2, SIGTERM 15), if one did.
    pub interrupted: Option<u8>,
}

impl RunFailures {
    /// Every failure in the order of a run (simulations, flowsheets, studies), as
    /// `aro run --json` lists them.
    pub fn all(&self) -> Vec<Error> {
        self.simulations
            .iter()
            .chain(&self.flowsheets)
            .chain(&self.studies)
            .cloned()
            .collect()
    }

    /// The run met no failure (a study's warnings are not failures).
    pub fn ok(&self) -> bool {
        self.simulations.is_empty()
            && self.flowsheets.is_empty()
            && self.studies.iter().all(Error::is_warning)
    }

    /// How the run ends: an interruption ends it with the signal, else a failure of any
    /// stage fails it.
    pub fn exit(&self) -> Exit {
        if let Some(sig) = self.interrupted {
            Exit::Interrupted(sig)
        } else if self.ok() {
            Exit::Success
        } else {
            Exit::Failure
        }
    }
}

/// How a command of `aro` ends, as its exit code.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
pub enum Exit {
    /// Everything asked for was done (0).
    Success,
    /// A model that does not check, a solve or run that failed, a finding that is an error (1).
    Failure,
    /// A usage error: an argument refused, a file that cannot be read or written (2).
    Usage,
    /// Stopped by this signal (SIGINT 2, SIGTERM 15) with what was finished kept: 128 + the
    /// signal, as a shell reports a program the signal ended.
    Interrupted(u8),
}

impl Exit {
    /// The process exit code.
    pub fn code(self) -> u8 {
        match self {
            Exit::Success => 0,
            Exit::Failure => 1,
            Exit::Usage => 2,
            Exit::Interrupted(sig) => 128u8.saturating_add(sig),
        }
    }

    /// Of two outcomes (of the files of `aro check a.aro b.aro`), the one the command ends
    /// with: an interruption over anything, a usage error over a failure, a failure over
    /// success.
    pub fn worst(self, other: Exit) -> Exit {
        self.max(other)
    }

    /// A command whose only outcome is its errors: success when there are none.
    pub fn of_errors(errors: &[Error]) -> Exit {
        if errors.is_empty() {
            Exit::Success
        } else {
            Exit::Failure
        }
    }

    /// A finished study merged from its shards (`aro merge`): failed flowsheet solves fail it.
    pub fn of_merged_study(res: &StudyResult) -> Exit {
        if res.failures.is_empty() {
            Exit::Success
        } else {
            Exit::Failure
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::driver::{check, RealFs};
    use std::path::{Path, PathBuf};

    fn failure(horizon: Option<usize>, message: &str, infeasible: bool) -> RunFailure {
        RunFailure {
            controller: "c".into(),
            scenario: "s".into(),
            horizon,
            message: message.into(),
            infeasible,
        }
    }

    fn result(sweep: bool, failures: Vec<RunFailure>) -> SimulationResult {
        SimulationResult {
            name: "sim".into(),
            steps: 10,
            rows: serde_json::json!([]),
            markdown: String::new(),
            artefacts: vec![],
            failures,
            sweep,
        }
    }

    #[test]
    fn a_file_of_comments_or_components_has_nothing_to_run() {
        assert!(nothing_to_run(&model("")));
        assert!(nothing_to_run(&model("// a comment\n")));
        assert!(nothing_to_run(&model("use stdlib::components\n")));
        assert!(!nothing_to_run(&model(
            "use stdlib::components\nuse stdlib::units\nflowsheet f {\n  stream a = feed(T: 300 K, P: 1 bar, molar_flow: 1 mol/s, mole_frac: {N2: 1})\n  stream b\n  block H = Heater(feed: a, product: b, T_out: 310 K)\n}\n"
        )));
    }

    /// A model checked against the standard library of this source tree.
    fn model(text: &str) -> ir::Model {
        let stdlib = Path::new(env!("CARGO_MANIFEST_DIR")).join("stdlib");
        let c = check(&[(PathBuf::from("t.aro"), text.into())], &stdlib, &RealFs);
        assert!(c.ok(), "{:?}", c.errors);
        c.model
    }

    const FLOWSHEET: &str = "
use stdlib::components
use stdlib::units

flowsheet f {
  stream feed = feed(T: 300 K, P: 2 bar, molar_flow: 100 mol/s, mole_frac: {N2: 0.79, O2: 0.21})
  stream hot
  block H = Heater(feed: feed, product: hot, T_out: 400 K)
}

study a on f {
  vary H.T_out from 380 K to 440 K steps 3
  report hot.T
}

study b on f {
  vary H.T_out from 390 K to 410 K steps 2
  report hot.T
}
";

    #[test]
    fn infeasible_horizons_of_a_sweep_are_findings_and_everything_else_fails() {
        let fs = vec![
            failure(Some(10), "no robust controller", true),
            failure(Some(11), "the integration failed", false),
        ];
        let (found, failed) = findings_and_failures(&result(true, fs.clone()));
        assert_eq!(found.len(), 1);
        assert_eq!(found[0].horizon, Some(10));
        assert_eq!(failed.len(), 1);
        assert_eq!(failed[0].horizon, Some(11));
        // In a closed loop, no controller is a failure too.
        let (found, failed) = findings_and_failures(&result(false, fs));
        assert!(found.is_empty());
        assert_eq!(failed.len(), 2);
        let e = run_failure_error("sim", &failed[0], Span::default());
        assert_eq!(e.code, codes::SIMULATION);
        assert_eq!(
            e.message,
            "simulation sim: controller c on scenario s (M = 10): no robust controller"
        );
    }

    #[test]
    fn sweep_notes_join_consecutive_horizons_per_reason() {
        let fs = [
            failure(Some(12), "infeasible\ndetails", true),
            failure(Some(10), "infeasible", true),
            failure(Some(11), "infeasible", true),
            failure(Some(15), "infeasible", true),
            failure(Some(20), "too large", true),
        ];
        assert_eq!(
            sweep_notes(&fs),
            [
                "controller c on scenario s at M = 10..12, 15: infeasible",
                "controller c on scenario s at M = 20: too large"
            ]
        );
        assert!(sweep_notes(&[]).is_empty());
    }

    #[test]
    fn a_run_goes_simulations_flowsheets_studies_and_names_only_declared_studies() {
        let m = model(FLOWSHEET);
        assert_eq!(stages(&m, true), [Stage::Flowsheets, Stage::Studies]);
        assert_eq!(stages(&m, false), [Stage::Flowsheets]);
        let names = |v: Vec<&ir::Study>| v.iter().map(|s| s.name.clone()).collect::<Vec<_>>();
        assert_eq!(
            names(studies_to_run(&m, &[], false).expect("ok")),
            ["a", "b"]
        );
        assert_eq!(
            names(studies_to_run(&m, &["b".into()], false).expect("ok")),
            ["b"]
        );
        assert!(studies_to_run(&m, &[], true).expect("ok").is_empty());
        assert_eq!(
            studies_to_run(&m, &["a".into(), "z".into()], true).map(|v| v.len()),
            Err(UnknownStudy("z".into()))
        );
    }

    #[test]
    fn a_study_fails_on_failed_solves_and_on_a_search_without_an_answer() {
        let m = model(FLOWSHEET);
        let st = &m.studies[0];
        let o = crate::driver::study::RunOptions {
            shard: crate::study::Shard::ALL,
            records: None,
            progress: false,
            stop: None,
        };
        let res = crate::driver::study::run_study(&m, st, &o).expect("the study runs");
        assert!(study_errors(&res, st, None).is_empty());
        let mut failed = res.clone();
        failed.failures.push(crate::study::Failure {
            point: 1,
            sample: None,
            inputs: vec![390.0],
            error: "did not converge".into(),
        });
        let errors = study_errors(&failed, st, None);
        assert_eq!(errors.len(), 1);
        assert_eq!(errors[0].code, codes::FLOWSHEET);
        assert_eq!(
            errors[0].message,
            "study `a`: 1 of its flowsheet solves failed"
        );
        let mut searched = res.clone();
        searched.search = Some(crate::study::search::SearchReport {
            method: "pattern_search".into(),
            found: true,
            finished: false,
            status: "stopped at its limit of points".into(),
            optimum: None,
            x: vec![],
            objective: 0.0,
            points: 2,
            flowsheet_solves: 0,
            infeasible: 0,
            unconverged: 0,
            active: vec![],
            history: vec![],
        });
        let errors = study_errors(&searched, st, None);
        assert_eq!(errors.len(), 1);
        assert_eq!(
            errors[0].message,
            "study `a`: stopped at its limit of points"
        );
        if let Some(s) = searched.search.as_mut() {
            s.finished = true;
        }
        assert!(study_errors(&searched, st, None).is_empty());
        // A finished search rejected the candidates whose solves failed: a warning, which does
        // not fail the run; an unfinished one's are errors.
        searched.failures = failed.failures.clone();
        let warned = study_errors(&searched, st, None);
        assert_eq!(warned.len(), 1);
        assert!(warned[0].is_warning(), "{:?}", warned[0]);
        assert_eq!(warned[0].code, codes::REJECTED_CANDIDATES);
        // A failed case (evaluated after the search, point 2 on) is no candidate: an error.
        let mut case_failed = searched.clone();
        case_failed.failures[0].point = 2;
        let errors = study_errors(&case_failed, st, None);
        assert!(errors.len() == 1 && !errors[0].is_warning());
        let run = RunFailures {
            studies: warned,
            ..RunFailures::default()
        };
        assert!(run.ok());
        assert_eq!(run.exit(), Exit::Success);
        if let Some(s) = searched.search.as_mut() {
            s.finished = false;
        }
        let errors = study_errors(&searched, st, None);
        assert_eq!(errors.len(), 2);
        assert!(errors.iter().all(|e| !e.is_warning()));
    }

    #[test]
    fn a_runs_failures_are_listed_stage_by_stage() {
        let e = |m: &str| Error::new(codes::FLOWSHEET, m, Span::default());
        let mut f = RunFailures::default();
        assert!(f.ok());
        f.studies.push(e("study"));
        f.simulations.push(e("simulation"));
        f.flowsheets.push(e("flowsheet"));
        assert!(!f.ok());
        let order: Vec<String> = f.all().into_iter().map(|e| e.message).collect();
        assert_eq!(order, ["simulation", "flowsheet", "study"]);
    }

    #[test]
    fn a_run_with_any_failure_exits_with_one() {
        let e = |m: &str| Error::new(codes::SIMULATION, m, Span::default());
        let mut f = RunFailures::default();
        assert_eq!(f.exit(), Exit::Success);
        assert_eq!(f.exit().code(), 0);
        f.flowsheets.push(e("flowsheet"));
        assert_eq!(f.exit(), Exit::Failure);
        assert_eq!(f.exit().code(), 1);
        // A sweep's finding is not a failure: only the failures reach the run's errors.
        let fs = vec![failure(Some(10), "no robust controller", true)];
        let (_, failed) = findings_and_failures(&result(true, fs));
        let failures = RunFailures {
            simulations: failed
                .iter()
                .map(|f| run_failure_error("sim", f, Span::default()))
                .collect(),
            ..RunFailures::default()
        };
        assert_eq!(failures.exit(), Exit::Success);
    }

    #[test]
    fn exit_codes_prefer_usage_errors_over_failures_over_success() {
        assert_eq!(Exit::Usage.code(), 2);
        assert_eq!(Exit::Success.worst(Exit::Failure), Exit::Failure);
        assert_eq!(Exit::Failure.worst(Exit::Success), Exit::Failure);
        assert_eq!(Exit::Failure.worst(Exit::Usage), Exit::Usage);
        assert_eq!(Exit::Usage.worst(Exit::Failure), Exit::Usage);
        assert_eq!(Exit::of_errors(&[]), Exit::Success);
        let e = Error::new(codes::INFEASIBLE, "infeasible", Span::default());
        assert_eq!(Exit::of_errors(&[e]), Exit::Failure);
    }
}
