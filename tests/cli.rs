//! The `aro` command: help for every command, exit codes (0 ok, 1 model errors, 2 usage), JSON.

use std::process::Command;

fn aro(args: &[&str]) -> (i32, String, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_aro"))
        .args(args)
        .env("ARO_STDLIB", "stdlib")
        .output()
        .expect("aro runs");
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

#[test]
fn every_command_has_help() {
    let (code, out, _) = aro(&["--help"]);
    assert_eq!(code, 0);
    for cmd in ["check", "lower", "run"] {
        assert!(out.contains(cmd), "top-level help lists `{cmd}`");
        let (code, out, _) = aro(&[cmd, "--help"]);
        assert_eq!(code, 0, "`aro {cmd} --help`");
        assert!(out.contains("Usage"), "`aro {cmd} --help` prints usage");
    }
}

#[test]
fn exit_codes_follow_convention() {
    assert_eq!(aro(&["check", "models/cs1.aro"]).0, 0);
    let (code, _, err) = aro(&["check", "tests/ui/unit_add_mismatch.aro"]);
    assert_eq!(code, 1);
    assert!(err.contains("error[E0402]"), "{err}");
    assert_eq!(aro(&["check", "no/such/file.aro"]).0, 2);
    assert_eq!(aro(&["frobnicate"]).0, 2);
    assert_eq!(aro(&["check"]).0, 2);
    // One bad file among good ones fails the whole check.
    assert_eq!(
        aro(&["check", "models/cs1.aro", "tests/ui/unit_add_mismatch.aro"]).0,
        1
    );
}

#[test]
fn json_output_is_machine_readable() {
    let (code, out, _) = aro(&["check", "--json", "tests/ui/shape_a_matrix.aro"]);
    assert_eq!(code, 1);
    let v: serde_json::Value = serde_json::from_str(&out).expect("valid JSON");
    assert_eq!(v["ok"], false);
    assert_eq!(v["errors"][0]["code"], "E0301");
    assert_eq!(v["errors"][0]["span"]["line"], 4);
    let (code, out, _) = aro(&["check", "--json", "models/cs2.aro"]);
    assert_eq!(code, 0);
    let v: serde_json::Value = serde_json::from_str(&out).expect("valid JSON");
    assert_eq!(v["summary"]["systems"][0]["states"], 5);
}

#[test]
fn run_writes_tables_and_figures_of_every_simulation() {
    let dir = std::env::temp_dir().join(format!("aro-run-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let d = dir.to_string_lossy().into_owned();
    let (code, out, err) = aro(&["run", "--json", "--out", &d, "models/cs3.aro"]);
    assert_eq!(code, 0, "{err}");
    let v: serde_json::Value = serde_json::from_str(&out).expect("one valid JSON document");
    assert_eq!(v["controllers"][0]["control_horizon"], 25);
    assert_eq!(v["results"][0]["simulation"], "figure7");
    assert_eq!(v["results"][0]["rows"][0]["runs"], 20);
    for f in [
        "figure7.json",
        "figure7.md",
        "figure7_random_20.svg",
        "figure8.json",
        "figure8_setpoint_changes.svg",
    ] {
        let text = std::fs::read_to_string(dir.join(f)).unwrap_or_else(|_| panic!("{f} written"));
        if f.ends_with(".svg") {
            assert!(text.starts_with("<svg") && text.contains("polyline"), "{f}");
        }
    }
    let fig7 = std::fs::read_to_string(dir.join("figure7_random_20.svg")).expect("figure");
    assert!(
        fig7.contains("closest approach to a bound"),
        "multi-run figures enlarge the closest approach"
    );
    let table = std::fs::read_to_string(dir.join("figure7.md")).expect("table");
    assert!(table.contains("| random_20 | cs3 | 20 |"), "{table}");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn lower_is_deterministic_json() {
    let (c1, a, _) = aro(&["lower", "models/acid.aro"]);
    let (c2, b, _) = aro(&["lower", "models/acid.aro"]);
    assert_eq!((c1, c2), (0, 0));
    assert_eq!(a, b);
    let v: serde_json::Value = serde_json::from_str(&a).expect("valid JSON");
    assert_eq!(
        v["flowsheets"][0]["blocks"].as_array().map(|b| b.len()),
        Some(11)
    );
}

#[test]
fn run_reports_what_a_model_declares() {
    let (code, out, _) = aro(&["run", "models/planning.aro"]);
    assert_eq!(code, 0);
    assert!(
        out.contains("problem planning: 4 variables, 6 constraint blocks"),
        "{out}"
    );
}

#[test]
fn solve_and_certify_robust_problems() {
    let (code, out, _) = aro(&["certify", "models/planning.aro"]);
    assert_eq!(code, 0, "{out}");
    assert!(out.contains("largest violation"), "{out}");
    let (code, out, _) = aro(&["solve", "--json", "models/planning.aro"]);
    assert_eq!(code, 0);
    let v: serde_json::Value = serde_json::from_str(&out).expect("valid JSON");
    assert!(v["problems"][0]["here_and_now"]["cap"][0]
        .as_f64()
        .is_some());
    let (code, _, err) = aro(&["solve", "models/acid.aro"]);
    assert_eq!(code, 1, "nothing robust to solve: {err}");
}

#[test]
fn simulate_reports_table_metrics() {
    // Table 2 only: the studies after it sweep many horizons.
    let full = std::fs::read_to_string("models/cs1.aro").expect("model");
    let end = full
        .find("// The objective kinds")
        .expect("the studies follow Table 2");
    let text = full[..end]
        .to_string()
        .replace(
            "control_horizon: 50, prediction_horizon: 50",
            "control_horizon: 5, prediction_horizon: 5",
        )
        .replace(
            "mpc(tank2, control_horizon: 50",
            "mpc(tank2, control_horizon: 5",
        )
        .replace("steps: 100", "steps: 20");
    let dir = std::env::temp_dir().join(format!("aro-sim-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    let model = dir.join("cs1_small.aro");
    std::fs::write(&model, text).expect("write model");
    let (code, out, err) = aro(&["simulate", "--json", model.to_str().expect("path")]);
    assert_eq!(code, 0, "{err}");
    let v: serde_json::Value = serde_json::from_str(&out).expect("valid JSON");
    let rows = v[0]["rows"].as_array().expect("rows");
    assert_eq!(rows.len(), 10, "five scenarios by two controllers");
    for r in rows {
        assert!(r["pm"].as_f64().is_some_and(|pm| pm > 0.0));
        if r["controller"] == "cs1" {
            assert_eq!(r["runs_with_violation"], 0, "aro-MPC violated a bound: {r}");
        }
    }
    let _ = std::fs::remove_dir_all(&dir);
}
