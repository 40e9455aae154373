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
    assert_eq!(v["errors"][0]["code"], "E0304");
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
    // The process-gas section: blower, drying tower, quench split, furnace, E-101, four beds,
    // E-103, E-104, the quench mixer, E-105 and the two absorbers.
    assert_eq!(v["flowsheets"][0]["name"], "process_gas");
    assert_eq!(
        v["flowsheets"][0]["blocks"].as_array().map(|b| b.len()),
        Some(15)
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

/// Writes `text` into a fresh temporary model file.
fn temp_model(name: &str, text: &str) -> std::path::PathBuf {
    let dir = std::env::temp_dir().join(format!("aro-cli-{}-{name}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    let path = dir.join(format!("{name}.aro"));
    std::fs::write(&path, text).expect("write model");
    path
}

const SMALL_CS1: &str = "system tank2 {\n  state x[2]\n  input u[1]\n  A = [0.7326, -0.0861; 0.1722, 0.9909]\n  B = [0.0609; 0.0064]\n  D = eye(2)\n  x >= XMIN\n  -UMAX <= u <= UMAX\n}\n\
uncertainty s = bounded_factor(factors: 2, beta: 1, phi0: eye(2), phi1: eye(2), initial: [1; 1] +- 0.3, error: +- 0.3)\n\
controller c = aro_mpc(tank2, s, control_horizon: 5, q: [1, 1], w: [1], r: [0; 0])\n";

#[test]
fn solve_json_reports_each_controllers_numbers() {
    let path = temp_model(
        "feasible",
        &SMALL_CS1.replace("XMIN", "-0.5").replace("UMAX", "10"),
    );
    let (code, out, err) = aro(&["solve", "--json", path.to_str().expect("path")]);
    assert_eq!(code, 0, "{err}");
    let v: serde_json::Value = serde_json::from_str(&out).expect("valid JSON");
    assert_eq!(v["ok"], true);
    assert_eq!(v["errors"].as_array().map(Vec::len), Some(0));
    let c = &v["controllers"][0];
    assert_eq!(c["name"], "c");
    assert_eq!(c["status"], "optimal");
    assert!(c["objective"].as_f64().is_some_and(|o| o > 0.0), "{c}");
    assert!(
        c["size"]["variables"].as_u64().is_some_and(|n| n > 0),
        "{c}"
    );
    assert!(c["iterations"].as_u64().is_some_and(|n| n > 0), "{c}");
    assert!(c["seconds"].as_f64().is_some());
    assert!(
        c["tie_break"]["iterations"].as_u64().is_some(),
        "nominal objective: {c}"
    );
    assert_eq!(
        c["input_intercepts"].as_array().map(Vec::len),
        Some(5),
        "the laws"
    );
    let _ = std::fs::remove_dir_all(path.parent().expect("dir"));
}

/// A volume in m^3 driven by a flow in m^3/h over 0.5 h intervals: the laws written out hold
/// the SI laws and the same laws in the declared units.
const SMALL_TANK: &str = "system tank {\n  state v: m^3\n  input f: m^3/h\n  disturbance e: m^3/h\n  A = [0.77]\n  B = [0.5 h]\n  D = [0.5 h]\n  sample_time = 0.5 h\n  v >= -0.29 m^3\n  -0.5 m^3/h <= f <= 0.5 m^3/h\n}\n\
uncertainty s = bounded_factor(factors: 1, beta: 1, phi0: [1 m^3], phi1: [1 m^3/h], initial: [1 m^3] +- 0.4 m^3, error: +- 0.4 m^3/h)\n\
controller c = aro_mpc(tank, s, control_horizon: 6, q: [1 m^-6], w: [1 h^2/m^6], r: [0 m^3])\n";

#[test]
fn laws_files_hold_the_laws_in_declared_units_beside_si() {
    let path = temp_model("declared_laws", SMALL_TANK);
    let dir = path.parent().expect("dir").join("out");
    let (code, _, err) = aro(&[
        "solve",
        "--out",
        dir.to_str().expect("dir"),
        path.to_str().expect("path"),
    ]);
    assert_eq!(code, 0, "{err}");
    let text = std::fs::read_to_string(dir.join("c.laws.json")).expect("laws written");
    let v: serde_json::Value = serde_json::from_str(&text).expect("valid JSON");
    let d = &v["declared"];
    assert_eq!(d["state_unit"], "m^3");
    assert_eq!(d["input_unit"], "m^3/h");
    assert_eq!(d["error_unit"], "m^3/h");
    let numbers = |x: &serde_json::Value| -> Vec<f64> {
        fn walk(x: &serde_json::Value, out: &mut Vec<f64>) {
            match x {
                serde_json::Value::Array(a) => a.iter().for_each(|y| walk(y, out)),
                serde_json::Value::Number(n) => out.push(n.as_f64().expect("a number")),
                _ => panic!("not a number: {x}"),
            }
        }
        let mut out = Vec::new();
        walk(x, &mut out);
        out
    };
    // m^3/h is 1/3600 m^3/s; the states and the factors are in m^3 and dimensionless.
    let per_hour = 3600.0;
    for (field, scale) in [
        ("input_intercepts", per_hour),
        ("input_slopes", per_hour),
        ("state_intercepts", 1.0),
        ("state_slopes", 1.0),
        ("x_nominal", 1.0),
    ] {
        let (si, shown) = (numbers(&v[field]), numbers(&d[field]));
        assert_eq!(si.len(), shown.len(), "{field}");
        assert!(!si.is_empty(), "{field}");
        for (a, b) in si.iter().zip(&shown) {
            assert!(
                (a * scale - b).abs() <= 1e-12 * b.abs().max(1.0),
                "{field}: {a} {b}"
            );
        }
    }
    let e_upper = numbers(&d["e_upper"]);
    assert!((e_upper[0] - 0.4).abs() < 1e-12, "{e_upper:?}");
    assert!(
        (numbers(&v["uncertainty"]["e_upper"])[0] - 0.4 / per_hour).abs() < 1e-15,
        "SI stays"
    );
    // The first input is within its declared bounds of -+0.5 m^3/h.
    let u0 = numbers(&d["input_intercepts"])[0];
    assert!(u0.abs() <= 0.5 + 1e-9 && u0 < -0.1, "{u0}");
    let _ = std::fs::remove_dir_all(path.parent().expect("dir"));
}

#[test]
fn a_system_linearised_from_absolute_temperatures_shows_its_deviations_as_differences() {
    let (code, out, err) = aro(&["solve", "--json", "tests/models/linearised_heater.aro"]);
    assert_eq!(code, 0, "{err}");
    let v: serde_json::Value = serde_json::from_str(&out).expect("valid JSON");
    let c = &v["controllers"][0];
    let d = &c["declared"];
    // degC states and disturbances become deviations in delta_degC; kW is 1000 W.
    assert_eq!(d["state_unit"], "delta_degC");
    assert_eq!(d["error_unit"], "delta_degC");
    assert_eq!(d["input_unit"], "kW");
    assert_eq!(d["x_nominal"][0].as_f64(), Some(5.0));
    let (si, kw) = (
        c["input_intercepts"][0][0].as_f64().expect("SI"),
        d["input_intercepts"][0][0].as_f64().expect("declared"),
    );
    assert!((si / 1000.0 - kw).abs() <= 1e-12 * kw.abs(), "{si} {kw}");
}

#[test]
fn a_problems_objective_is_reported_with_its_unit() {
    let (code, out, err) = aro(&["solve", "models/production.aro"]);
    assert_eq!(code, 0, "{err}");
    let line = out.lines().next().unwrap_or_default();
    assert!(
        line.starts_with("problem production: objective 136.86") && line.ends_with(" USD"),
        "{line}"
    );
    let (code, out, err) = aro(&["solve", "--json", "models/production.aro"]);
    assert_eq!(code, 0, "{err}");
    let v: serde_json::Value = serde_json::from_str(&out).expect("valid JSON");
    assert_eq!(v["problems"][0]["objective_unit"], "USD");
    // A dimensionless objective has none.
    let (_, out, _) = aro(&["solve", "--json", "models/portfolio.aro"]);
    let v: serde_json::Value = serde_json::from_str(&out).expect("valid JSON");
    assert_eq!(v["problems"][0]["objective_unit"], "");
}

#[test]
fn every_json_mode_reports_failures_in_the_check_schema() {
    // An infeasible controller: errors of 0.3 per step against an input of at most 0.01.
    let path = temp_model(
        "infeasible",
        &SMALL_CS1.replace("XMIN", "0.9").replace("UMAX", "0.01"),
    );
    let p = path.to_str().expect("path");
    let (code, out, _) = aro(&["solve", "--json", p]);
    assert_eq!(code, 1);
    let v: serde_json::Value = serde_json::from_str(&out).expect("valid JSON");
    assert_eq!(v["ok"], false);
    assert_eq!(v["errors"][0]["code"], "E0701");
    assert_eq!(
        v["errors"][0]["span"]["line"], 11,
        "at the controller: {}",
        v["errors"][0]
    );
    assert_eq!(v["controllers"][0]["status"], "infeasible");
    assert!(v["controllers"][0]["culprits"]
        .as_array()
        .is_some_and(|c| !c.is_empty()));
    // A model that does not check: the same schema from `solve`, `simulate` and `run`.
    for cmd in ["solve", "simulate", "run"] {
        let (code, out, _) = aro(&[cmd, "--json", "tests/ui/shape_a_matrix.aro"]);
        assert_eq!(code, 1, "{cmd}");
        let v: serde_json::Value = serde_json::from_str(&out).expect("valid JSON");
        assert_eq!(v["ok"], false, "{cmd}");
        assert_eq!(v["errors"][0]["code"], "E0304", "{cmd}");
    }
    // An unreadable file.
    let (code, out, _) = aro(&["check", "--json", "no/such/file.aro"]);
    assert_eq!(code, 2);
    let v: serde_json::Value = serde_json::from_str(&out).expect("valid JSON");
    assert_eq!(v["ok"], false);
    assert!(v["errors"][0]["message"]
        .as_str()
        .is_some_and(|m| m.contains("cannot read")));
    let _ = std::fs::remove_dir_all(path.parent().expect("dir"));
}

#[test]
fn a_closed_loop_whose_controller_has_no_solution_fails() {
    let text = format!(
        "use stdlib::mpc\n{}plant p = linear(system: tank2, D: diag([0.1, 0.07]), disturbance: +- 0.11)\n\
         simulation loop = closed_loop(controllers: [c], plant: p, steps: 10, scenarios: [nominal_disturbance])\n",
        SMALL_CS1.replace("XMIN", "0.9").replace("UMAX", "0.01")
    );
    let path = temp_model("closed_loop_infeasible", &text);
    let p = path.to_str().expect("path");
    let (code, out, err) = aro(&["simulate", p]);
    assert_eq!(code, 1, "{out}{err}");
    assert!(out.contains("failed:"), "the table keeps the cell: {out}");
    // With its code, at the simulation.
    assert!(
        err.contains("error[E0704]: simulation loop: controller c on scenario nominal_disturbance"),
        "{err}"
    );
    assert!(err.contains("in this simulation"), "{err}");
    let (code, out, _) = aro(&["simulate", "--json", p]);
    assert_eq!(code, 1);
    let v: serde_json::Value = serde_json::from_str(&out).expect("valid JSON");
    assert_eq!(v["ok"], false);
    assert_eq!(v["file"], p);
    assert_eq!(v["errors"][0]["code"], "E0704");
    assert!(v["results"][0]["rows"][0]["failure"].is_string(), "{v}");
    let (code, out, _) = aro(&[
        "run",
        "--json",
        "--out",
        path.parent().and_then(|d| d.to_str()).expect("dir"),
        p,
    ]);
    assert_eq!(code, 1);
    let v: serde_json::Value = serde_json::from_str(&out).expect("valid JSON");
    assert_eq!(v["ok"], false);
    assert_eq!(v["file"], p);
    assert_eq!(v["errors"][0]["code"], "E0704");
    assert!(v["results"][0]["rows"][0]["failure"].is_string(), "{v}");
    let _ = std::fs::remove_dir_all(path.parent().expect("dir"));
}

#[test]
fn infeasible_horizons_of_a_sweep_are_noted_not_failures() {
    // With errors of 0.3 per step, no robust controller exists from M = 13 on (20 intervals).
    let text = format!(
        "use stdlib::mpc\n{}plant p = linear(system: tank2, D: diag([0.1, 0.07]), disturbance: +- 0.11)\n\
         simulation sweep = horizon_sweep(controllers: [c], plant: p, steps: 20, scenario: nominal_disturbance, horizons: 11..18)\n",
        SMALL_CS1.replace("XMIN", "-0.5").replace("UMAX", "10")
    );
    let path = temp_model("sweep", &text);
    let (code, out, err) = aro(&["simulate", path.to_str().expect("path")]);
    assert_eq!(code, 0, "{err}");
    let notes: Vec<&str> = err.lines().filter(|l| l.starts_with("note:")).collect();
    assert_eq!(notes.len(), 1, "one line for the controller: {err}");
    assert!(
        notes[0].contains("controller c on scenario nominal_disturbance at M = "),
        "{err}"
    );
    assert!(notes[0].contains(".."), "the horizons as a range: {err}");
    assert!(
        out.contains("failed: the robust problem is infeasible"),
        "{out}"
    );
    let _ = std::fs::remove_dir_all(path.parent().expect("dir"));
}

#[test]
fn run_converges_a_flowsheet_and_writes_identical_reports_each_time() {
    let dir = std::env::temp_dir().join(format!("aro-flowsheet-{}", std::process::id()));
    let mut texts = Vec::new();
    for _ in 0..2 {
        let (code, out, err) = aro(&[
            "run",
            "models/converter.aro",
            "--out",
            dir.to_str().unwrap(),
        ]);
        assert_eq!(code, 0, "{out}\n{err}");
        assert!(out.contains("# flowsheet converter: converged"), "{out}");
        assert!(out.contains("| conversion_4 | 0.987878 |"), "{out}");
        // The stream table in the units the model asks for (degC, bar).
        assert!(
            out.contains("T in degC, P in bar")
                && out.contains("| gas | vapour | 420 | 1.3 | 822 |"),
            "{out}"
        );
        let read =
            |ext: &str| std::fs::read_to_string(dir.join(format!("converter.{ext}"))).unwrap();
        texts.push((read("md"), read("json"), read("dot"), read("svg")));
    }
    assert_eq!(texts[0], texts[1]);
    let v: serde_json::Value = serde_json::from_str(&texts[0].1).unwrap();
    assert_eq!(v["converged"], true);
    assert!(texts[0].2.starts_with("digraph \"converter\""));
    assert!(texts[0].3.starts_with("<?xml") && texts[0].3.contains(">EquilibriumBed</tspan>"));
    let (code, out, _) = aro(&[
        "run",
        "models/converter.aro",
        "--json",
        "--out",
        dir.to_str().unwrap(),
    ]);
    assert_eq!(code, 0);
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert_eq!(v["ok"], true);
    assert_eq!(v["results"][0]["flowsheet"], "converter");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_flowsheet_that_does_not_converge_fails_and_names_the_loop_and_the_growing_stream() {
    let dir = std::env::temp_dir().join(format!("aro-trap-{}", std::process::id()));
    let (code, out, err) = aro(&[
        "run",
        "tests/models/inert_recycle.aro",
        "--out",
        dir.to_str().unwrap(),
    ]);
    assert_eq!(code, 1, "{out}\n{err}");
    assert!(out.contains("NOT CONVERGED"), "{out}");
    assert!(
        err.contains("E0706") && err.contains("did not converge"),
        "{err}"
    );
    assert!(err.contains("keeps growing"), "{err}");
    assert!(
        err.contains("`M`") && err.contains("`H`") && err.contains("`S`"),
        "{err}"
    );
    let (code, out, _) = aro(&[
        "run",
        "tests/models/inert_recycle.aro",
        "--json",
        "--out",
        dir.to_str().unwrap(),
    ]);
    assert_eq!(code, 1);
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert_eq!(v["ok"], false);
    assert_eq!(v["results"][0]["converged"], false);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_diagnostic_on_a_five_megabyte_line_is_not_echoed_whole() {
    // One line of about 5 MB with a mistake at its end.
    let mut text = String::from("const a = [");
    while text.len() < 5_000_000 {
        text.push_str("1, ");
    }
    text.push_str("nope]\n");
    let path = temp_model("long_line", &text);
    let (code, _, err) = aro(&["check", path.to_str().unwrap()]);
    assert_ne!(code, 0);
    assert!(err.len() < 4000, "{} bytes of diagnostics", err.len());
    assert!(
        err.contains("long_line.aro:1:") && err.contains("is not shown"),
        "{err}"
    );
    let _ = std::fs::remove_dir_all(path.parent().expect("dir"));
}

#[test]
fn warnings_are_shown_kept_in_json_and_denied_on_request() {
    let f = "tests/ui/warning_input_no_authority.aro";
    let (code, out, err) = aro(&["check", f]);
    assert_eq!(code, 0, "a warning does not fail the check");
    assert!(out.contains("1 warning"), "{out}");
    assert!(err.contains("warning[W0601]"), "{err}");
    let (code, out, _) = aro(&["check", "--json", f]);
    assert_eq!(code, 0);
    let v: serde_json::Value = serde_json::from_str(&out).expect("valid JSON");
    assert_eq!(v["ok"], true);
    assert_eq!(v["warnings"][0]["code"], "W0601");
    assert_eq!(v["warnings"][0]["severity"], "warning");
    assert_eq!(v["warnings"][0]["span"]["line"], 8);
    let (code, out, _) = aro(&["--deny-warnings", "check", "--json", f]);
    assert_eq!(code, 1, "`--deny-warnings` makes the warning an error");
    let v: serde_json::Value = serde_json::from_str(&out).expect("valid JSON");
    assert_eq!(v["ok"], false);
    assert_eq!(v["errors"][0]["code"], "W0601");
    assert_eq!(v["errors"][0]["severity"], "error");
    // A shipped model has no warning to deny.
    assert_eq!(aro(&["--deny-warnings", "check", "models/cs3.aro"]).0, 0);
}

#[test]
fn an_oversized_counterpart_is_refused_before_it_is_built() {
    // Case study 1 at M = P = 2000 would need about 84 GiB; it used to abort with "memory
    // allocation failed" (exit 134).
    let text = SMALL_CS1
        .replace("XMIN", "-0.5")
        .replace("UMAX", "10")
        .replace("control_horizon: 5", "control_horizon: 2000");
    let f = temp_model("oversized", &text);
    let (code, _, err) = aro(&["solve", f.to_str().expect("utf-8 path")]);
    assert_eq!(code, 1, "{err}");
    assert!(err.contains("error[E0707]"), "{err}");
    assert!(err.contains("GiB, above the limit of 4 GiB"), "{err}");
    assert!(err.contains("square of the horizon"), "{err}");
    assert!(err.contains("a control horizon of"), "{err}");
    // The limit is a setting: a tiny one refuses even case study 3's closed loop, which
    // `simulate` then reports at the controller, before any run.
    let (code, _, err) = aro(&["--memory-limit", "0.0001", "simulate", "models/cs3.aro"]);
    assert_eq!(code, 1, "{err}");
    assert!(err.contains("error[E0707]"), "{err}");
    assert!(err.contains("controller cs3"), "{err}");
    // `check` applies the same guard.
    let (code, out, err) = aro(&["--memory-limit", "0.0001", "check", "models/cs3.aro"]);
    assert_eq!(code, 1, "{out}{err}");
    assert!(
        err.contains("error[E0707]") && !out.contains("ok:"),
        "{out}{err}"
    );
}

#[test]
fn an_infeasible_controller_names_the_bounds_the_user_wrote() {
    // Case study 1's system with alpha = 0.5 and M = P = 30 has no robust controller.
    let text = SMALL_CS1
        .replace("XMIN", "-0.5")
        .replace("UMAX", "10")
        .replace("+- 0.3", "+- 0.5")
        .replace("control_horizon: 5", "control_horizon: 30");
    let f = temp_model("infeasible30", &text);
    let (code, _, err) = aro(&["solve", f.to_str().expect("utf-8 path")]);
    assert_eq!(code, 1, "{err}");
    assert!(err.contains("error[E0701]"), "{err}");
    // The state bound leads, at the statement that wrote it, with its steps.
    let bound_line = err
        .lines()
        .position(|l| l.contains("x >= -0.5"))
        .expect("the bound statement is shown");
    let label = err.lines().nth(bound_line + 1).unwrap_or_default();
    assert!(
        label.contains("binds: x[") && label.contains(">= -0.5 at steps"),
        "{err}"
    );
    // The model equations are context, after it; the levers are named.
    assert!(
        err.contains("carried through model eq. (3) for state"),
        "{err}"
    );
    assert!(err.contains("a shorter horizon (now M = P = 30)"), "{err}");
    assert!(
        !err.contains("model eq. (3) step 18 state 2 (weight"),
        "{err}"
    );
}

#[test]
fn warnings_are_shown_beside_errors() {
    let text = "system s {\n  state x[1]\n  input u[1]\n  A = [1]\n  B = [1]\n  0 <= u <= 0\n  x >= 2\n  x <= 1\n}\n";
    let f = temp_model("warning_and_error", text);
    let (code, _, err) = aro(&["check", f.to_str().expect("utf-8 path")]);
    assert_eq!(code, 1, "{err}");
    assert!(
        err.contains("warning[W0601]") && err.contains("error[E0509]"),
        "{err}"
    );
    assert!(err.contains("error: 1 error found"), "{err}");
    let (_, out, _) = aro(&["check", "--json", f.to_str().expect("utf-8 path")]);
    let v: serde_json::Value = serde_json::from_str(&out).expect("valid JSON");
    assert_eq!(v["errors"][0]["code"], "E0509");
    assert_eq!(v["warnings"][0]["code"], "W0601");
}

#[test]
fn a_command_with_nothing_to_run_says_so_with_its_code() {
    let (code, out, _) = aro(&["simulate", "--json", "models/converter.aro"]);
    assert_eq!(code, 1, "{out}");
    let v: serde_json::Value = serde_json::from_str(&out).expect("valid JSON");
    assert_eq!(v["ok"], false);
    assert_eq!(v["errors"][0]["code"], "E0626", "{out}");
}

#[test]
fn explain_prints_the_index_entry_of_a_code() {
    let (code, out, _) = aro(&["explain", "e0601"]);
    assert_eq!(code, 0);
    assert!(out.starts_with("E0601: "), "{out}");
    assert!(out.contains("Example:") && out.contains("Fix:"), "{out}");
    let (code, list, _) = aro(&["explain"]);
    assert_eq!(code, 0);
    assert_eq!(list.lines().count(), aro::error::explain::INDEX.len());
    let (code, _, err) = aro(&["explain", "E9999"]);
    assert_eq!(code, 2);
    assert!(err.contains("`E9999` is not an error code"), "{err}");
}

/// An empty file, or one of comments, runs nothing: that is a failure, said, not a silent 0.
#[test]
fn a_file_that_declares_nothing_does_not_run() {
    let dir = std::env::temp_dir().join(format!("aro-empty-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    for (name, text) in [("empty.aro", ""), ("comments.aro", "// nothing here\n")] {
        let f = dir.join(name);
        std::fs::write(&f, text).unwrap();
        let (code, _, err) = aro(&["run", &f.to_string_lossy()]);
        assert_eq!(code, 1, "{err}");
        assert!(err.contains("declares nothing to run"), "{err}");
    }
    let _ = std::fs::remove_dir_all(&dir);
}

/// `aro run --json` end to end: a finished search whose rejected candidates failed (W0708) is a
/// warning, listed under `warnings`, and the run is ok (exit 0); failed samples of a Monte-Carlo
/// study are errors (E0706): not ok, exit 1.
#[test]
fn run_json_keeps_warnings_apart_from_errors() {
    let text = "
use stdlib::components
use stdlib::units

flowsheet loop1 {
  stream feed = feed(T: 300 K, P: 2 bar, molar_flow: 100 mol/s, mole_frac: {N2: 0.79, O2: 0.21})
  stream mixed, hot, rec, product
  block M = Mixer(feeds: [feed, rec], product: mixed)
  block H = Heater(feed: mixed, product: hot, T_out: 400 K)
  block S = Splitter(feed: hot, a: rec, b: product, fraction_a: 0.5)
  J = mixed.molar_flow / (1 mol/s) + 400 / S.fraction_a + (hot.T - 420 K)^2 / (1 K^2)
}

study rejects on loop1 {
  minimize J
  vary S.fraction_a within [0.2, 3]
  mixed.molar_flow <= 250 mol/s
}

study fails on loop1 {
  sample S.fraction_a ~ uniform(lo: 0.5, hi: 1.2)
  report product.molar_flow
  runs = 40
}
";
    let model = temp_model("warnings", text);
    let dir = model.parent().expect("dir").to_path_buf();
    let out_dir = dir.join("out");
    let (path, out) = (
        model.to_str().expect("path"),
        out_dir.to_str().expect("path"),
    );
    let (code, json, err) = aro(&["run", "--json", "--out", out, "--study", "rejects", path]);
    assert_eq!(code, 0, "{err}");
    let v: serde_json::Value = serde_json::from_str(&json).expect("one valid JSON document");
    assert_eq!(v["ok"], true, "{v}");
    assert_eq!(v["errors"], serde_json::json!([]), "{v}");
    let warnings = v["warnings"].as_array().expect("warnings");
    assert!(warnings.iter().any(|w| w["code"] == "W0708"), "{v}");
    let (code, json, err) = aro(&["run", "--json", "--out", out, "--study", "fails", path]);
    assert_eq!(code, 1, "{err}");
    let v: serde_json::Value = serde_json::from_str(&json).expect("one valid JSON document");
    assert_eq!(v["ok"], false, "{v}");
    let errors = v["errors"].as_array().expect("errors");
    assert!(errors.iter().any(|e| e["code"] == "E0706"), "{v}");
    let _ = std::fs::remove_dir_all(&dir);
}
