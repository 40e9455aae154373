//! Studies on a small recycle flowsheet whose answers are known in closed form: the mixer's
//! flow is F / (1 - r) for a feed F and a recycle fraction r.

mod common;

use aro::driver::study::{self, RunOptions};
use aro::ir::Model;
use aro::study::{Shard, StudyResult};
use std::path::Path;

const MODEL: &str = "
use stdlib::components
use stdlib::units

param w = 1

flowsheet loop1 {
  stream feed = feed(T: 300 K, P: 2 bar, molar_flow: 100 mol/s, mole_frac: {N2: 0.79, O2: 0.21})
  stream mixed, hot, rec, product
  block M = Mixer(feeds: [feed, rec], product: mixed)
  block H = Heater(feed: mixed, product: hot, T_out: 400 K)
  block S = Splitter(feed: hot, a: rec, b: product, fraction_a: 0.5)
  J = w * mixed.molar_flow / (1 mol/s) + 400 / S.fraction_a + (hot.T - 420 K)^2 / (1 K^2)
}

study sweep on loop1 {
  vary S.fraction_a from 0.1 to 0.7 steps 7
  vary H.T_out from 380 K to 440 K steps 4
  report mixed.molar_flow, J
}

study flow_units on loop1 {
  vary feed.molar_flow from 300 kmol/h to 400 kmol/h steps 2
  report mixed.molar_flow
}

study grid on loop1 {
  vary S.fraction_a from 0.1 to 0.7 steps 3
  vary H.T_out from 380 K to 440 K steps 2
  report J
  method = grid
}

study best on loop1 {
  minimize J
  vary S.fraction_a within [0.2, 0.9]
  vary H.T_out within [350 K, 480 K]
  mixed.molar_flow <= 250 mol/s
}

study best_cases on loop1 {
  case far { S.fraction_a = 0.95; H.T_out = 500 K }
  minimize J
  vary S.fraction_a within [0.2, 0.9]
  vary H.T_out within [350 K, 480 K]
  mixed.molar_flow <= 250 mol/s
}

study best_cobyla on loop1 {
  minimize J
  vary S.fraction_a within [0.2, 0.9]
  vary H.T_out within [350 K, 480 K]
  mixed.molar_flow <= 250 mol/s
  method = cobyla
}

study dense on loop1 {
  vary S.fraction_a from 0.2 to 0.9 steps 37
  vary H.T_out from 350 K to 480 K steps 28
  report J, mixed.molar_flow
  method = grid
}

study mc on loop1 {
  sample feed.molar_flow ~ normal(mean: 100 mol/s, sd: 10 mol/s)
  report mixed.molar_flow, product.molar_flow
  runs = 5000
  seed = 7
}

study mc_seed on loop1 {
  sample feed.molar_flow ~ normal(mean: 100 mol/s, sd: 10 mol/s)
  report mixed.molar_flow, product.molar_flow
  runs = 5000
  seed = 8
}

study mc_lhs on loop1 {
  sample feed.molar_flow ~ uniform(lo: 80 mol/s, hi: 120 mol/s)
  sample w ~ triangular(lo: 0.5, mode: 1, hi: 2)
  report mixed.molar_flow, J
  runs = 400
  sampling = latin_hypercube
}

study fails on loop1 {
  sample S.fraction_a ~ uniform(lo: 0.5, hi: 1.2)
  report product.molar_flow
  runs = 40
}

study ouu on loop1 {
  minimize mean(J)
  vary S.fraction_a within [0.2, 0.9]
  sample w ~ normal(mean: 1, sd: 0.2)
  runs = 300
}

study cases on loop1 {
  case low { S.fraction_a = 0.2 }
  case hot {
    S.fraction_a = 0.3
    H.T_out = 450 K; w = 2
  }
  vary S.fraction_a from 0.4 to 0.6 steps 3
  report J
}

study far_samples on loop1 {
  case far { S.fraction_a = 0.95; H.T_out = 500 K }
  sample feed.molar_flow ~ normal(mean: 100 mol/s, rsd: 1 %)
  report product.molar_flow
  runs = 64
}

study from_case on loop1 {
  case hot { S.fraction_a = 0.3; H.T_out = 450 K }
  start = hot
  vary S.fraction_a from 0.4 to 0.6 steps 3
  report J
}

study mc_cases on loop1 {
  case low { S.fraction_a = 0.2 }
  sample feed.molar_flow ~ normal(mean: 100 mol/s, sd: 10 mol/s)
  report mixed.molar_flow
  runs = 200
}

study ouu_mean on loop1 {
  minimize mean(J)
  vary S.fraction_a within [0.2, 0.9]
  sample w ~ normal(mean: 1, sd: 0.2)
  report J
  runs = 300
}

study ouu_std on loop1 {
  minimize std(J)
  vary S.fraction_a within [0.2, 0.9]
  sample w ~ normal(mean: 1, sd: 0.2)
  report J
  runs = 300
}

study chance on loop1 {
  minimize mean(J)
  vary S.fraction_a within [0.2, 0.9]
  sample feed.molar_flow ~ normal(mean: 100 mol/s, sd: 10 mol/s)
  prob(mixed.molar_flow > 250 mol/s) <= 10 %
  runs = 1000
}
";

fn model() -> Model {
    let (m, sources, errors) = common::check_text(Path::new("studies.aro"), MODEL);
    assert!(
        errors.is_empty(),
        "{}",
        aro::diagnostics::render(&sources, &errors, false)
    );
    m
}

fn run(m: &Model, name: &str) -> StudyResult {
    run_shard(m, name, Shard::ALL, None)
}

fn run_shard(m: &Model, name: &str, shard: Shard, records: Option<&Path>) -> StudyResult {
    let st = m.studies.iter().find(|s| s.name == name).expect("study");
    study::run_study(
        m,
        st,
        &RunOptions {
            shard,
            records: records.map(Path::to_path_buf),
            progress: false,
            stop: None,
        },
    )
    .unwrap_or_else(|e| panic!("{}", e.message))
}

/// J of the model in closed form.
fn j(r: f64, t: f64, w: f64, f: f64) -> f64 {
    w * f / (1.0 - r) + 400.0 / r + (t - 420.0).powi(2)
}

#[test]
fn a_one_at_a_time_sweep_reproduces_the_closed_form_around_the_base_point() {
    let m = model();
    let r = run(&m, "sweep");
    // The base point, then 7 levels of r and 4 of T, each with the other at its base value.
    assert_eq!(r.points.len(), 1 + 7 + 4);
    assert_eq!(r.points[0].x, vec![0.5, 400.0]);
    for p in &r.points {
        assert!(p.failed.is_empty());
        let (rr, t) = (p.x[0], p.x[1]);
        assert!(rr == 0.5 || t == 400.0, "one input at a time: {:?}", p.x);
        let mixed = 100.0 / (1.0 - rr);
        assert!((p.report[0].mean - mixed).abs() <= 1e-8 * mixed);
        let want = j(rr, t, 1.0, 100.0);
        assert!(
            (p.report[1].mean - want).abs() <= 1e-7 * want,
            "{} {want}",
            p.report[1].mean
        );
    }
    // The levels include both ends, evenly spaced.
    let rs: Vec<f64> = r.points[1..8].iter().map(|p| p.x[0]).collect();
    for (k, v) in rs.iter().enumerate() {
        assert!((v - (0.1 + 0.1 * k as f64)).abs() < 1e-12);
    }
}

#[test]
fn a_grid_evaluates_every_combination_of_levels() {
    let m = model();
    let r = run(&m, "grid");
    assert_eq!(r.points.len(), 1 + 3 * 2);
    let mut combos: Vec<(f64, f64)> = r.points[1..].iter().map(|p| (p.x[0], p.x[1])).collect();
    combos.dedup();
    assert_eq!(combos.len(), 6);
    for p in &r.points {
        let want = j(p.x[0], p.x[1], 1.0, 100.0);
        assert!((p.report[0].mean - want).abs() <= 1e-7 * want);
    }
}

#[test]
fn both_optimisers_find_the_constrained_optimum_and_beat_a_dense_grid() {
    let m = model();
    // r = 0.6 puts the mixer at its limit of 250 mol/s; T = 420 K removes the last term.
    let want = j(0.6, 420.0, 1.0, 100.0);
    // A grid of 37 x 28 levels (the optimum falls between them).
    let dense = run(&m, "dense");
    let best_grid = dense
        .points
        .iter()
        .filter(|p| p.report[1].mean <= 250.0 * (1.0 + 1e-9))
        .map(|p| p.report[0].mean)
        .fold(f64::INFINITY, f64::min);
    for name in ["best", "best_cobyla"] {
        let r = run(&m, name);
        let s = r.search.as_ref().expect("a search");
        assert!(s.found, "{name}: {}", s.status);
        assert!((s.x[0] - 0.6).abs() < 2e-3, "{name}: r = {}", s.x[0]);
        assert!((s.x[1] - 420.0).abs() < 0.5, "{name}: T = {}", s.x[1]);
        assert!(
            (s.objective - want).abs() < 1e-3 * want,
            "{name}: {}",
            s.objective
        );
        assert!(
            s.objective <= best_grid * (1.0 + 1e-9),
            "{name}: {} against the grid's {best_grid}",
            s.objective
        );
        assert_eq!(
            s.active.len(),
            1,
            "{name}: the flow limit is active: {:?}",
            s.active
        );
        assert!(s.active[0].contains("mixed.molar_flow"));
        assert_eq!(s.unconverged, 0);
    }
}

#[test]
fn monte_carlo_moments_of_a_linear_response_match_their_analytic_values() {
    let m = model();
    let a = run(&m, "mc");
    let b = run(&m, "mc_seed");
    assert_eq!(a.points.len(), 1);
    let (ma, mb) = (&a.points[0].report, &b.points[0].report);
    // mixed = F / (1 - 0.5): mean 200, sd 20; product = F: mean 100, sd 10.
    for (k, (mean, sd)) in [(200.0, 20.0), (100.0, 10.0)].into_iter().enumerate() {
        let s = &ma[k];
        assert_eq!(s.n, 5000);
        assert!(
            (s.mean - mean).abs() < 4.0 * sd / 5000f64.sqrt(),
            "mean {}",
            s.mean
        );
        // The standard error of a standard deviation is about sd / sqrt(2 n), 1 %.
        assert!((s.std - sd).abs() < 0.04 * sd, "sd {}", s.std);
        assert!((s.mean - mb[k].mean).abs() < 0.01 * mean);
        assert!((s.std - mb[k].std).abs() < 0.05 * sd);
        // Quantiles of a normal.
        assert!((s.p95 - (mean + 1.644_854 * sd)).abs() < 0.1 * sd);
    }
    assert_ne!(ma[0].mean, mb[0].mean, "two seeds give two samples");
}

#[test]
fn latin_hypercube_moments_match_the_distributions() {
    let m = model();
    let r = run(&m, "mc_lhs");
    let p = &r.points[0];
    // mixed = F / 0.5 with F uniform on [80, 120]: mean 200, sd 40 / sqrt(12) * 2.
    let sd = 2.0 * 40.0 / 12f64.sqrt();
    assert!(
        (p.report[0].mean - 200.0).abs() < 0.05,
        "{}",
        p.report[0].mean
    );
    assert!(
        (p.report[0].std - sd).abs() < 0.01 * sd,
        "{}",
        p.report[0].std
    );
    // J = w F / 0.5 + 800 + 400 with w and F independent: mean 2 E[w] E[F] + 1200.
    let ew = (0.5 + 1.0 + 2.0) / 3.0;
    let want = 2.0 * ew * 100.0 + 1200.0;
    assert!(
        (p.report[1].mean - want).abs() < 0.002 * want,
        "{} {want}",
        p.report[1].mean
    );
}

#[test]
fn one_and_two_threads_give_byte_identical_results() {
    let m = model();
    let files = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .expect("pool");
        pool.install(|| {
            let mut out = Vec::new();
            for name in ["mc_lhs", "best", "fails"] {
                out.extend(study::files(&run(&m, name)));
            }
            out
        })
    };
    let one = files(1);
    let two = files(2);
    assert_eq!(one.len(), two.len());
    for (a, b) in one.iter().zip(&two) {
        assert_eq!(a.0, b.0);
        assert!(a.1 == b.1, "{} differs between one and two threads", a.0);
    }
}

#[test]
fn shards_merged_equal_the_unsharded_run_byte_for_byte() {
    let m = model();
    let st = m.studies.iter().find(|s| s.name == "mc_lhs").unwrap();
    let dir = std::env::temp_dir().join(format!("aro-shards-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let whole_path = dir.join(study::records_name(st, Shard::ALL));
    let whole = run_shard(&m, "mc_lhs", Shard::ALL, Some(&whole_path));
    let mut texts = Vec::new();
    for k in [2, 0, 1] {
        let sh = Shard { k, n: 3 };
        let path = dir.join(study::records_name(st, sh));
        let part = run_shard(&m, "mc_lhs", sh, Some(&path));
        assert!(!part.complete);
        texts.push((path.clone(), std::fs::read_to_string(&path).unwrap()));
    }
    let merged = study::merge(&m, st, &texts).unwrap_or_else(|e| panic!("{}", e.message));
    assert_eq!(study::files(&merged), study::files(&whole));
    assert_eq!(
        study::records_text(&m, st, Shard::ALL, &merged.records),
        std::fs::read_to_string(&whole_path).unwrap()
    );
    // A missing shard is an error, not a smaller study.
    let err = study::merge(&m, st, &texts[..2]).unwrap_err();
    assert!(err.message.contains("missing"), "{}", err.message);
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn an_interrupted_study_resumes_from_its_records() {
    let m = model();
    let st = m.studies.iter().find(|s| s.name == "mc_lhs").unwrap();
    let dir = std::env::temp_dir().join(format!("aro-resume-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let path = dir.join(study::records_name(st, Shard::ALL));
    let whole = run_shard(&m, "mc_lhs", Shard::ALL, Some(&path));
    // Keep the header and the first 100 records, and cut the next line in half.
    let text = std::fs::read_to_string(&path).unwrap();
    let lines: Vec<&str> = text.lines().collect();
    let mut cut = lines[..101].join("\n");
    cut.push('\n');
    cut.push_str(&lines[101][..lines[101].len() / 2]);
    std::fs::write(&path, cut).unwrap();
    let resumed = run_shard(&m, "mc_lhs", Shard::ALL, Some(&path));
    assert_eq!(study::files(&resumed), study::files(&whole));
    assert_eq!(std::fs::read_to_string(&path).unwrap(), text);
    std::fs::remove_dir_all(&dir).ok();
}

/// A search resumes too: it is deterministic, so an interrupted run's records stand for the
/// solves of the same points, and the resumed search takes the same path to the same files.
#[test]
fn an_interrupted_search_resumes_from_its_records() {
    let m = model();
    for name in ["best", "best_cobyla", "best_cases"] {
        let st = m.studies.iter().find(|s| s.name == name).unwrap();
        let dir = std::env::temp_dir().join(format!("aro-resume-{name}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        let path = dir.join(study::records_name(st, Shard::ALL));
        let whole = run_shard(&m, name, Shard::ALL, Some(&path));
        let text = std::fs::read_to_string(&path).unwrap();
        let lines: Vec<&str> = text.lines().collect();
        assert!(lines.len() > 10, "{name}: {} records", lines.len() - 1);
        let keep = lines.len() / 2;
        std::fs::write(&path, lines[..keep].join("\n") + "\n").unwrap();
        let resumed = run_shard(&m, name, Shard::ALL, Some(&path));
        assert_eq!(study::files(&resumed), study::files(&whole), "{name}");
        assert_eq!(std::fs::read_to_string(&path).unwrap(), text, "{name}");
        // The kept records are used, not solved again: a mark put in one survives.
        let marked = text.replacen("\"unit_evaluations\":", "\"unit_evaluations\":7777777", 1);
        let first = marked.lines().nth(1).unwrap().to_string();
        std::fs::write(&path, &marked).unwrap();
        run_shard(&m, name, Shard::ALL, Some(&path));
        let after = std::fs::read_to_string(&path).unwrap();
        assert!(
            after.lines().any(|l| l == first),
            "{name}: the kept record was solved again"
        );
        std::fs::remove_dir_all(&dir).ok();
    }
}

#[test]
fn failed_samples_are_counted_and_listed_and_the_study_completes() {
    let m = model();
    let r = run(&m, "fails");
    let p = &r.points[0];
    assert_eq!(p.evaluated, 40);
    // Fractions above 1 fail; the others converge to product = F.
    let bad: Vec<f64> = r
        .records
        .iter()
        .filter(|x| x.inputs[0] > 1.0)
        .map(|x| x.inputs[0])
        .collect();
    assert!(!bad.is_empty());
    assert_eq!(r.failures.len(), bad.len());
    assert_eq!(p.converged, 40 - bad.len());
    for f in &r.failures {
        assert!(f.inputs[0] > 1.0);
        assert!(f.error.contains("fraction_a"), "{}", f.error);
    }
    assert!((p.report[0].mean - 100.0).abs() < 1e-6);
    assert!(!r.ok());
    let md = aro::study::report::markdown(&r);
    assert!(md.contains(&format!("## failed ({})", bad.len())));
}

#[test]
fn a_mean_objective_with_common_random_numbers_has_the_sample_means_optimum() {
    let m = model();
    let r = run(&m, "ouu");
    let s = r.search.as_ref().unwrap();
    assert!(s.found);
    // J = w 100 / (1 - r) + 400 / r + 400: the mean is minimal where r / (1 - r) = 2 / sqrt(w̄),
    // with w̄ the mean of the samples every candidate shares.
    let ws: Vec<f64> = r
        .records
        .iter()
        .filter(|x| x.point == 0)
        .map(|x| x.inputs[1])
        .collect();
    assert_eq!(ws.len(), 300);
    let wbar = ws.iter().sum::<f64>() / 300.0;
    let q = 2.0 / wbar.sqrt();
    let want = q / (1.0 + q);
    assert!((s.x[0] - want).abs() < 1e-3, "{} against {want}", s.x[0]);
    // Every candidate saw the same samples.
    for x in r.records.iter().filter(|x| x.point == 1) {
        let same = r
            .records
            .iter()
            .find(|y| y.point == 0 && y.sample == x.sample)
            .unwrap();
        assert_eq!(x.inputs[1], same.inputs[1]);
    }
}

#[test]
fn a_chance_constraint_holds_at_the_optimum_and_binds_at_the_sample_quantile() {
    let m = model();
    let r = run(&m, "chance");
    let s = r.search.as_ref().unwrap();
    assert!(s.found, "{}", s.status);
    let mut f: Vec<f64> = r
        .records
        .iter()
        .filter(|x| x.point == 0)
        .map(|x| x.inputs[1])
        .collect();
    f.sort_by(f64::total_cmp);
    // At most 100 of the 1000 samples may exceed 250 (1 - r): r <= 1 - F(900) / 250, with F(900)
    // the 900th smallest sample.
    let r_max = 1.0 - f[899] / 250.0;
    assert!(s.x[0] <= r_max + 1e-9, "{} above {r_max}", s.x[0]);
    assert!(s.x[0] > r_max - 2e-3, "{} well below {r_max}", s.x[0]);
    // Against the distribution: 1 - (100 + 1.2816 * 10) / 250.
    assert!((s.x[0] - 0.548_74).abs() < 0.01);
    assert_eq!(s.active.len(), 1);
    let opt = &r.points[s.optimum.unwrap()];
    assert!(opt.statistics[1] <= 0.1);
}

#[test]
fn cases_are_evaluated_after_the_sweep_and_can_be_its_base_point() {
    let m = model();
    let r = run(&m, "cases");
    let xs: Vec<(Option<&str>, f64)> = r
        .points
        .iter()
        .map(|p| (p.name.as_deref(), p.x[0]))
        .collect();
    assert_eq!(
        xs,
        vec![
            (Some("base"), 0.5),
            (None, 0.4),
            (None, 0.5),
            (None, 0.6),
            (Some("low"), 0.2),
            (Some("hot"), 0.3)
        ]
    );
    let jv = |k: usize| r.points[k].report[0].mean;
    assert!((jv(4) - j(0.2, 400.0, 1.0, 100.0)).abs() < 1e-7 * jv(4));
    // A case sets quantities the study does not vary too: the heater and the parameter w.
    assert!((jv(5) - j(0.3, 450.0, 2.0, 100.0)).abs() < 1e-7 * jv(5));

    let r = run(&m, "from_case");
    assert_eq!(r.points[0].name.as_deref(), Some("hot"));
    assert_eq!(r.points[0].x, vec![0.3]);
    for p in &r.points {
        let want = j(p.x[0], 450.0, 1.0, 100.0);
        assert!((p.report[0].mean - want).abs() < 1e-7 * want);
    }
}

#[test]
fn every_case_sees_the_same_samples() {
    let m = model();
    let r = run(&m, "mc_cases");
    assert_eq!(r.points.len(), 2);
    // mixed = F / (1 - r) on common samples: the means stand exactly as 1 / 0.5 to 1 / 0.8.
    let (a, b) = (r.points[0].report[0].mean, r.points[1].report[0].mean);
    assert!((b / a - 0.5 / 0.8).abs() < 1e-9, "{a} {b}");
}

#[test]
fn the_command_line_runs_shards_merges_them_and_fails_on_failed_samples() {
    let exe = env!("CARGO_BIN_EXE_aro");
    let dir = std::env::temp_dir().join(format!("aro-cli-studies-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let model = dir.join("m.aro");
    std::fs::write(&model, MODEL).unwrap();
    let run = |args: &[&str]| {
        let out = std::process::Command::new(exe)
            .args(args)
            .env("ARO_STDLIB", std::fs::canonicalize("stdlib").unwrap())
            .output()
            .unwrap();
        (
            out.status.code(),
            String::from_utf8_lossy(&out.stdout).into_owned(),
            String::from_utf8_lossy(&out.stderr).into_owned(),
        )
    };
    let m = model.to_str().unwrap();
    let d = |s: &str| dir.join(s).to_str().unwrap().to_string();
    let (code, _, err) = run(&["run", m, "--study", "mc_lhs", "--out", &d("whole")]);
    assert_eq!(code, Some(0), "{err}");
    for k in 1..=2 {
        let (code, _, err) = run(&[
            "run",
            m,
            "--study",
            "mc_lhs",
            "--shard",
            &format!("{k}/2"),
            "--out",
            &d("parts"),
        ]);
        assert_eq!(code, Some(0), "{err}");
    }
    let (code, out, err) = run(&[
        "merge",
        m,
        "--study",
        "mc_lhs",
        "--out",
        &d("merged"),
        &d("parts/mc_lhs.shard-1-of-2.records.jsonl"),
        &d("parts/mc_lhs.shard-2-of-2.records.jsonl"),
    ]);
    assert_eq!(code, Some(0), "{out}{err}");
    for f in [
        "mc_lhs.md",
        "mc_lhs.json",
        "mc_lhs.records.jsonl",
        "mc_lhs.distribution-1.svg",
    ] {
        let a = std::fs::read(dir.join("whole").join(f)).unwrap();
        let b = std::fs::read(dir.join("merged").join(f)).unwrap();
        assert!(
            a == b,
            "{f} differs between the merged shards and the whole run"
        );
    }
    // A study with failed samples writes its report and exits 1.
    let (code, out, err) = run(&["run", m, "--study", "fails", "--out", &d("fails")]);
    assert_eq!(code, Some(1));
    assert!(out.contains("## failed ("), "{out}");
    assert!(err.contains("study `fails`"), "{err}");
    assert!(dir.join("fails/fails.md").is_file());
    // A search cannot be sharded.
    let (code, _, err) = run(&[
        "run",
        m,
        "--study",
        "best",
        "--shard",
        "1/2",
        "--out",
        &d("x"),
    ]);
    assert_eq!(code, Some(1));
    assert!(
        err.contains("only sweeps and Monte-Carlo studies are sharded"),
        "{err}"
    );
    let (code, _, err) = run(&["run", m, "--shard", "3/2"]);
    assert_eq!(code, Some(2));
    assert!(err.contains("k runs from 1 to n"), "{err}");
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn the_price_of_robustness_compares_searches_on_the_same_samples() {
    let m = model();
    let a = run(&m, "ouu_mean");
    let b = run(&m, "ouu_std");
    // std(J) = 100 std(w) / (1 - r) is smallest at the lower bound of r.
    let sb = b.search.as_ref().unwrap();
    assert!((sb.x[0] - 0.2).abs() < 1e-9, "{}", sb.x[0]);
    let files = aro::study::report::compare(&[&a, &b]);
    assert_eq!(files.len(), 1);
    assert_eq!(files[0].0, "ouu_mean.robustness.md");
    let opt =
        |r: &StudyResult| r.points[r.search.as_ref().unwrap().optimum.unwrap()].report[0].clone();
    let (ma, mb) = (opt(&a), opt(&b));
    assert!(mb.std < ma.std && mb.mean > ma.mean);
    let line = format!(
        "- `ouu_std`: mean(J) {} -> {} ({})",
        aro::base::fmt::fmt_number(ma.mean),
        aro::base::fmt::fmt_number(mb.mean),
        aro::base::fmt::fmt_number(mb.mean - ma.mean)
    );
    assert!(files[0].1.contains(&line), "{}\n{line}", files[0].1);
    // Studies on other samples are not compared.
    let c = run(&m, "chance");
    assert!(aro::study::report::compare(&[&a, &c]).is_empty());
}

#[test]
fn a_search_evaluates_its_cases_beside_the_optimum() {
    let m = model();
    let r = run(&m, "best_cases");
    let s = r.search.as_ref().unwrap();
    assert!(s.found && s.finished);
    assert!((s.x[0] - 0.6).abs() < 2e-3);
    let far = r.points.last().unwrap();
    assert_eq!(far.name.as_deref(), Some("far"));
    assert_eq!(far.x, vec![0.95, 500.0]);
    let want = j(0.95, 500.0, 1.0, 100.0);
    assert!((far.objective - want).abs() < 1e-7 * want);
    // Outside the bounds and over the flow limit: shown, never the optimum.
    assert!(!far.feasible);
    assert_ne!(s.optimum, Some(far.point));
    assert_eq!(r.points[0].name.as_deref(), Some("start"));
}

#[test]
fn a_value_that_is_not_a_number_fails_its_point() {
    let text = "
use stdlib::components
use stdlib::units
flowsheet f {
  stream a = feed(T: 300 K, P: 1 bar, molar_flow: 1 mol/s, mole_frac: {N2: 1})
  stream b
  block H = Heater(feed: a, product: b, T_out: 300 K)
  K = 1 K / (b.T - 400 K)
}
study sweep on f {
  vary H.T_out from 350 K to 450 K steps 3
  report K
}
study best on f {
  maximize b.T
  vary H.T_out within [350 K, 450 K]
  K <= 0
}
";
    let (m, sources, errors) = common::check_text(Path::new("nan.aro"), text);
    assert!(
        errors.is_empty(),
        "{}",
        aro::diagnostics::render(&sources, &errors, false)
    );
    let r = run(&m, "sweep");
    // At 400 K the output divides by zero: that point fails, the others stand.
    assert_eq!(r.failures.len(), 1, "{:?}", r.failures);
    assert_eq!(r.failures[0].inputs, vec![400.0]);
    assert!(
        r.failures[0].error.contains("not a finite number"),
        "{}",
        r.failures[0].error
    );
    assert!(!r.ok());
    // K <= 0 holds below 400 K only: the search climbs towards 400 K from below; 400 K itself,
    // where K is infinite, is a failed point, counted, and never the optimum.
    let r = run(&m, "best");
    let s = r.search.as_ref().unwrap();
    assert!(s.found);
    assert!(s.x[0] < 400.0 && s.x[0] > 399.9, "{}", s.x[0]);
    assert_eq!(s.unconverged, 1);
    assert_eq!(r.points.iter().filter(|p| !p.failed.is_empty()).count(), 1);
}

#[test]
fn inputs_are_reported_in_the_units_the_study_wrote() {
    let m = model();
    let r = run(&m, "flow_units");
    // SI inside: 300 kmol/h is 83.33 mol/s, and the mixer carries twice the feed.
    assert!((r.points[1].x[0] - 300.0 / 3.6).abs() < 1e-9);
    assert!((r.points[1].report[0].mean - 2.0 * 300.0 / 3.6).abs() < 1e-7);
    let md = aro::study::report::markdown(&r);
    assert!(
        md.contains("| point | feed.molar_flow (kmol/h) | mixed.molar_flow | status |"),
        "{md}"
    );
    assert!(md.contains("| 1 | 300 | 166.667 | ok |"), "{md}");
    assert!(md.contains("| 2 | 400 | 222.222 | ok |"), "{md}");
}

#[test]
fn outputs_are_reported_in_the_units_the_flowsheet_shows_them_in() {
    // The heater takes 10 mol/s of nitrogen from 300 K to T; its duty is shown in kW and the
    // outlet in degC, in the flowsheet's report and in the study's tables, means and spreads.
    let text = "use stdlib::components
use stdlib::units
flowsheet h {
  param T_hot: K = 400 K
  stream feed = feed(T: 300 K, P: 2 bar, molar_flow: 10 mol/s, mole_frac: {N2: 1})
  stream hot
  block H = Heater(feed: feed, product: hot, T_out: T_hot)
  duty = H.duty
  hot_T = hot.T
  table.duty = kW
  table.hot_T = degC
}
study spread on h {
  sample T_hot ~ normal(mean: 400 K, sd: 10 delta_K)
  report duty, hot_T, 2 * duty, 60 s * duty
  runs = 200
}
";
    let (m, sources, errors) = common::check_text(Path::new("h.aro"), text);
    assert!(
        errors.is_empty(),
        "{}",
        aro::diagnostics::render(&sources, &errors, false)
    );
    let r = run(&m, "spread");
    let md = aro::study::report::markdown(&r);
    let p = &r.points[0];
    let (t_mean, t_std) = (p.report[1].mean, p.report[1].std);
    let (q_mean, q_std) = (p.report[0].mean, p.report[0].std);
    // Means move by the unit's offset and scale; spreads by its scale only.
    let row = format!(
        "| 0 (base) | {} | {} | {} | {} | ",
        aro::base::fmt::fmt_number(q_mean / 1e3),
        aro::base::fmt::fmt_number(q_std / 1e3),
        aro::base::fmt::fmt_number(t_mean - 273.15),
        aro::base::fmt::fmt_number(t_std)
    );
    assert!(
        md.contains("duty mean (kW) | duty std (kW) | hot_T mean (degC) | hot_T std (degC)"),
        "{md}"
    );
    assert!(md.contains(&row), "{row}\n{md}");
    assert!((t_mean - 400.0).abs() < 3.0 && (t_std - 10.0).abs() < 2.0);
    // A multiple of an output keeps its unit; a product with a dimensioned constant (an
    // energy, not a power) is shown in SI.
    assert!(md.contains("| 0 | 2 * duty (kW) |"), "{md}");
    assert!(md.contains("| 0 | 60 * duty |"), "{md}");
}

#[test]
fn a_grid_over_two_inputs_draws_each_quantity_with_a_line_per_level_of_the_second() {
    let m = model();
    let r = run(&m, "grid");
    let figs = aro::study::report::figures(&r);
    let (_, svg) = figs
        .iter()
        .find(|(n, _)| n == "grid.grid-1.svg")
        .expect("a grid figure");
    // One legend entry per level of the second input.
    let levels: std::collections::BTreeSet<String> = r.points[1..]
        .iter()
        .map(|p| aro::base::fmt::fmt_number(p.x[1]))
        .collect();
    assert_eq!(levels.len(), 2);
    for l in &levels {
        assert!(svg.contains(&format!("= {l}")), "{l}");
    }
}

/// A solve that fails from its warm start (here a neighbour whose recycle is far outside the
/// data: 100,000 K) is tried again from the base point, and the record says so; a solve whose
/// every start fails is a failure with the cold start's reason.
#[test]
fn a_solve_that_fails_warm_is_retried_from_the_base_point() {
    let (m, sources, errors) = common::check_text(Path::new("retry.aro"), MODEL);
    assert!(
        errors.is_empty(),
        "{}",
        aro::diagnostics::render(&sources, &errors, false)
    );
    let st = m.studies.iter().find(|s| s.name == "sweep").expect("study");
    let runner = aro::study::Runner::new(&m, st).expect("base point");
    let fs = &m.flowsheets[0];
    let mut bad = runner.base.clone();
    for (s, stream) in fs.streams.iter().enumerate() {
        if stream.feed.is_none() {
            bad.streams[s].t = 1e5;
        }
    }
    let job = aro::study::Job {
        point: 1,
        sample: None,
        x: vec![0.3, 400.0],
        case: None,
    };
    let (warm_only, _) = runner.evaluate(&job, Some(&runner.base));
    assert!(warm_only.converged && warm_only.retried.is_none());
    let (r, sol) = runner.evaluate(&job, Some(&bad));
    assert!(r.converged, "{:?}", r.error);
    assert_eq!(r.retried, Some(aro::study::Retry::Base));
    assert!(sol.is_some());
    assert_eq!(
        r.report, warm_only.report,
        "the same point, whatever the start"
    );
    // A heater asked for 100,000 K fails from every start.
    let hopeless = aro::study::Job {
        x: vec![0.3, 1e5],
        ..job
    };
    let (r, sol) = runner.evaluate(&hopeless, Some(&bad));
    assert!(!r.converged && r.retried.is_none() && sol.is_none());
    let (cold, _) = runner.evaluate(&hopeless, None);
    assert_eq!(r.error, cold.error, "the cold start's reason");
}

/// Feed conditions written over parameters (a model `param` in the flow and in the
/// composition, a flowsheet `param` in the temperature and the pressure) reach the feed at
/// every point of a study, as does varying a feed's mole fraction directly (the other
/// components keep their proportions). Each point is checked against the same flowsheet with
/// the point's numbers written into the feed.
#[test]
fn feed_conditions_written_over_params_reach_every_point() {
    let text = "
use stdlib::components
use stdlib::units
param F: mol/s = 10 mol/s
param y = 0.21
flowsheet f {
  param Tin: K = 300 K
  param Pin: bar = 2 bar
  stream fresh = feed(T: Tin, P: Pin, molar_flow: F, mole_frac: {O2: y, N2: 1 - y})
  stream hot
  block H = Heater(feed: fresh, product: hot, T_out: 500 K)
  duty = H.duty
  o2 = hot.O2
  n2 = hot.N2
  p_out = hot.P
}
study by_params on f {
  vary F from 5 mol/s to 20 mol/s steps 2
  vary y from 0.1 to 0.5 steps 2
  vary Tin from 280 K to 320 K steps 2
  vary Pin from 1 bar to 5 bar steps 2
  report duty, o2, n2, p_out
}
study by_fraction on f {
  vary fresh.x_O2 from 0.1 to 0.5 steps 2
  report duty, o2, n2
}
study fraction_and_flow on f {
  vary fresh.x_O2 from 0.1 to 0.5 steps 2
  vary F from 5 mol/s to 20 mol/s steps 2
  report o2
}
";
    let (m, sources, errors) = common::check_text(Path::new("feeds.aro"), text);
    assert!(
        errors.is_empty(),
        "{}",
        aro::diagnostics::render(&sources, &errors, false)
    );
    // The same flowsheet with numbers in the feed: duty, O2 and N2 out.
    let literal = |f: f64, y: f64, t: f64, p: f64| -> [f64; 3] {
        let lit = text.split("study by_params").next().unwrap().replace(
            "feed(T: Tin, P: Pin, molar_flow: F, mole_frac: {O2: y, N2: 1 - y})",
            &format!(
                "feed(T: {t} K, P: {p} Pa, molar_flow: {f} mol/s, mole_frac: {{O2: {y}, N2: {}}})",
                1.0 - y
            ),
        );
        let (lm, _, errs) = common::check_text(Path::new("literal.aro"), &lit);
        assert!(errs.is_empty(), "{lit}");
        let fs = &lm.flowsheets[0];
        let th = aro::flowsheet::thermo::Thermo::new(&lm.components);
        let s = aro::flowsheet::solve(
            &lm,
            fs,
            &th,
            &aro::flowsheet::Options::for_flowsheet(fs),
            None,
        )
        .unwrap();
        assert!(s.converged);
        let out = |n: &str| s.outputs.iter().find(|o| o.0 == n).unwrap().1;
        [out("duty"), out("o2"), out("n2")]
    };
    let r = run(&m, "by_params");
    // Base, then two levels of each input with the others at their base values.
    let base = [10.0, 0.21, 300.0, 2e5];
    assert_eq!(r.points.len(), 9);
    let mut duties = Vec::new();
    for p in &r.points {
        assert!(p.failed.is_empty(), "{:?}", p.failed);
        let mut x = base;
        x.copy_from_slice(&p.x);
        let want = literal(x[0], x[1], x[2], x[3]);
        for (k, w) in want.iter().enumerate() {
            let got = p.report[k].mean;
            assert!(
                (got - w).abs() <= 1e-9 * w.abs().max(1.0),
                "point {:?}: {got} against {w}",
                p.x
            );
        }
        // O2 out is the feed's, in closed form, and the heater keeps the feed's pressure.
        assert!((p.report[1].mean - x[0] * x[1]).abs() < 1e-9);
        assert!((p.report[3].mean - x[3]).abs() < 1e-6, "{:?}", p.x);
        duties.push(p.report[0].mean);
    }
    // Flow, composition and temperature move the duty (an ideal gas's does not depend on
    // the pressure, which moves the outlet pressure above).
    for d in &duties[1..7] {
        assert!((d - duties[0]).abs() > 1e-6 * duties[0], "{duties:?}");
    }
    // A fraction set directly stays set when a param the composition is written over is set
    // after it: O2 out is F x_O2 at every point.
    let r = run(&m, "fraction_and_flow");
    for p in &r.points {
        assert!(p.failed.is_empty());
        assert!(
            (p.report[0].mean - p.x[0] * p.x[1]).abs() < 1e-9,
            "{:?}: {}",
            p.x,
            p.report[0].mean
        );
    }
    let r = run(&m, "by_fraction");
    for p in &r.points {
        let want = literal(10.0, p.x[0], 300.0, 2e5);
        assert!((p.report[0].mean - want[0]).abs() <= 1e-9 * want[0]);
        assert!((p.report[1].mean - 10.0 * p.x[0]).abs() < 1e-9);
        assert!((p.report[2].mean - 10.0 * (1.0 - p.x[0])).abs() < 1e-9);
    }
}

/// Maximise x + 2 y on the disc x^2 + y^2 <= 1: the optimum (1, 2) / sqrt(5), J = sqrt(5), on
/// a constraint that runs across both coordinate directions, where every coordinate poll
/// point near the optimum leaves the disc.
const DISC: &str = "
use stdlib::components
use stdlib::units

flowsheet disc {
  stream a = feed(T: 300 K, P: 2 bar, molar_flow: 0.2 mol/s, mole_frac: {N2: 1})
  stream b = feed(T: 300 K, P: 2 bar, molar_flow: 0.1 mol/s, mole_frac: {N2: 1})
  stream m
  block M = Mixer(feeds: [a, b], product: m)
  J = a.molar_flow / (1 mol/s) + 2 * b.molar_flow / (1 mol/s)
  r2 = (a.molar_flow / (1 mol/s))^2 + (b.molar_flow / (1 mol/s))^2
}

study disc_ps on disc {
  maximize J
  vary a.molar_flow within [0.01 mol/s, 1.5 mol/s]
  vary b.molar_flow within [0.01 mol/s, 1.5 mol/s]
  r2 <= 1
  tolerance = 1e-4
}

study disc_cobyla on disc {
  maximize J
  vary a.molar_flow within [0.01 mol/s, 1.5 mol/s]
  vary b.molar_flow within [0.01 mol/s, 1.5 mol/s]
  r2 <= 1
  method = cobyla
  tolerance = 1e-4
}
";

#[test]
fn pattern_search_follows_a_curved_constraint_to_the_optimum_as_cobyla_does() {
    let (m, sources, errors) = common::check_text(Path::new("disc.aro"), DISC);
    assert!(
        errors.is_empty(),
        "{}",
        aro::diagnostics::render(&sources, &errors, false)
    );
    let want = 5f64.sqrt();
    for name in ["disc_ps", "disc_cobyla"] {
        let r = run(&m, name);
        let s = r.search.as_ref().expect("a search");
        assert!(s.found && s.finished, "{name}: {}", s.status);
        assert!(
            s.objective <= want * (1.0 + 1e-9) && s.objective >= want * (1.0 - 1e-4),
            "{name}: J = {} against {want} ({} points)",
            s.objective,
            s.points
        );
        let (x, y) = (s.x[0], s.x[1]);
        assert!(x * x + y * y <= 1.0 + 1e-9, "{name}: outside the disc");
        assert!(
            (x - 1.0 / want).abs() < 1e-2 && (y - 2.0 / want).abs() < 1e-2,
            "{name}: ({x}, {y})"
        );
        if name == "disc_ps" {
            assert!(
                s.history.iter().any(|h| h.kind == "model"),
                "the model step moved along the disc"
            );
        }
    }
}

/// A search that meets candidates its flowsheet cannot solve (a recycle fraction above 1: its
/// first poll from 0.5 is 0.5 + 0.7) rejects them and finishes at the optimum: a warning (W0708) with the failures listed, not
/// an error; the same failures in a sweep are an error.
#[test]
fn a_finished_search_warns_of_the_candidates_it_rejected() {
    let text = format!(
        "{MODEL}
study rejects on loop1 {{
  minimize J
  vary S.fraction_a within [0.2, 3]
  mixed.molar_flow <= 250 mol/s
}}
"
    );
    let (m, sources, errors) = common::check_text(Path::new("studies.aro"), &text);
    assert!(
        errors.is_empty(),
        "{}",
        aro::diagnostics::render(&sources, &errors, false)
    );
    let r = run(&m, "rejects");
    let s = r.search.as_ref().unwrap();
    assert!(s.found && s.finished, "{}", s.status);
    assert!((s.x[0] - 0.6).abs() < 2e-3, "r = {}", s.x[0]);
    assert!(!r.failures.is_empty(), "a candidate above 1 failed");
    assert!(r.failures.iter().all(|f| f.point < s.points));
    let st = m.studies.iter().find(|x| x.name == "rejects").unwrap();
    let found = aro::driver::run::study_errors(&r, st, None);
    assert_eq!(found.len(), 1, "{found:?}");
    assert!(found[0].is_warning());
    assert_eq!(found[0].code, "W0708");
    let fails = run(&m, "fails");
    let st = m.studies.iter().find(|x| x.name == "fails").unwrap();
    let found = aro::driver::run::study_errors(&fails, st, None);
    assert!(found.iter().any(|e| e.code == "E0706" && !e.is_warning()));
}

/// Each chunk of samples starts from its point's solution at the nominal values, not from the
/// base point: at a case far from the base, the first sample of a chunk costs about what the
/// others do. The results do not depend on it beyond the solver's tolerance.
#[test]
fn the_chunks_of_a_far_case_start_from_its_nominal_solution() {
    let m = model();
    let r = run(&m, "far_samples");
    assert!(r.failures.is_empty(), "{:?}", r.failures);
    let far: Vec<&aro::study::Record> = r.records.iter().filter(|x| x.point == 1).collect();
    assert_eq!(far.len(), 64);
    let mut rest: Vec<usize> = far
        .iter()
        .filter(|x| x.sample.is_some_and(|s| s % 16 != 0))
        .map(|x| x.unit_evaluations)
        .collect();
    rest.sort_unstable();
    let worst = *rest.last().unwrap();
    for x in far.iter().filter(|x| x.sample.is_some_and(|s| s % 16 == 0)) {
        assert!(
            x.unit_evaluations <= worst,
            "sample {:?}: {} unit evaluations, the rest of the chunks at most {worst}",
            x.sample,
            x.unit_evaluations
        );
    }
}
