//! A study's records survive being killed at any moment: the records file is always the
//! header and whole records (at most the last line cut short), and a study resumed after any
//! number of kills writes the same files, byte for byte, as one that ran through; no kill
//! loses a record that was written. Kills land
//! at pseudo-random times through the run (also while the file is rewritten at the start and
//! the end), and three times as many while a finished study is resumed (which reads and
//! rewrites its records); `ARO_KILLS=100` runs a hundred and three hundred (ten and thirty by
//! default).

use std::path::Path;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

const MODEL: &str = "use stdlib::components
use stdlib::units
flowsheet recycle {
  stream feed = feed(T: 300 K, P: 2 bar, molar_flow: 100 mol/s, mole_frac: {N2: 0.79, O2: 0.21})
  stream mixed, hot, rec, product
  block M = Mixer(feeds: [feed, rec], product: mixed)
  block H = Heater(feed: mixed, product: hot, T_out: 400 K)
  block S = Splitter(feed: hot, a: rec, b: product, fraction_a: 0.5)
  duty = H.duty
}
study mc on recycle {
  sample S.fraction_a ~ normal(mean: 0.5, rsd: 10 %)
  sample H.T_out ~ normal(mean: 400 K, rsd: 5 %)
  report mixed.molar_flow, duty
  runs = 20000
  seed = 3
}
";

fn run(model: &Path, out: &Path) -> std::process::Child {
    Command::new(env!("CARGO_BIN_EXE_aro"))
        .args(["run", &model.to_string_lossy(), "--threads", "2", "--out"])
        .arg(out)
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .expect("aro runs")
}

/// The records file is the header and whole records; only the last line may be cut short.
fn check_prefix(path: &Path) {
    let Ok(text) = std::fs::read_to_string(path) else {
        return; // not written yet
    };
    let lines: Vec<&str> = text.split_inclusive('\n').collect();
    for (i, line) in lines.iter().enumerate() {
        let whole = line.ends_with('\n');
        if !whole {
            assert_eq!(
                i + 1,
                lines.len(),
                "a cut line before the end of {}",
                path.display()
            );
            continue;
        }
        let v: serde_json::Value = serde_json::from_str(line)
            .unwrap_or_else(|e| panic!("line {} of {}: {e}: {line}", i + 1, path.display()));
        if i == 0 {
            assert_eq!(v["aro_study"], "mc", "the header first");
        } else {
            assert!(v["sample"].is_number(), "a record: {line}");
        }
    }
}

/// A test's folder with the model, and the study run once through into `whole`.
struct Setup {
    /// `ARO_KILLS`, ten by default.
    kills: usize,
    dir: std::path::PathBuf,
    model: std::path::PathBuf,
    whole: std::path::PathBuf,
    /// How long the uninterrupted run took: the interruptions spread over this time.
    span: f64,
}

fn setup(tag: &str) -> Setup {
    let kills: usize = std::env::var("ARO_KILLS")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(10);
    let dir = std::env::temp_dir().join(format!("aro-records-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let model = dir.join("mc.aro");
    std::fs::write(&model, MODEL).unwrap();
    let whole = dir.join("whole");
    let started = Instant::now();
    assert!(run(&model, &whole).wait().unwrap().success());
    Setup {
        kills,
        dir,
        model,
        whole,
        span: started.elapsed().as_secs_f64(),
    }
}

#[test]
fn a_study_killed_at_any_moment_resumes_to_the_same_files() {
    let Setup {
        kills,
        dir,
        model,
        whole,
        span,
    } = setup("kill");
    let killed = dir.join("killed");
    let records = killed.join("mc.records.jsonl");
    let mut state: u64 = 0x9e37_79b9_7f4a_7c15;
    let mut lines_seen = Vec::new();
    for _ in 0..kills {
        state = state
            .wrapping_mul(6_364_136_223_846_793_005)
            .wrapping_add(1_442_695_040_888_963_407);
        let at = span * 1.1 * ((state >> 11) as f64 / (1u64 << 53) as f64);
        let mut child = run(&model, &killed);
        std::thread::sleep(Duration::from_secs_f64(at));
        let _ = child.kill();
        let _ = child.wait();
        check_prefix(&records);
        // Whole records, the header aside: a kill never loses a finished one.
        let whole_records = std::fs::read_to_string(&records)
            .map(|t| t.matches('\n').count().saturating_sub(1))
            .unwrap_or(0);
        assert!(
            whole_records >= lines_seen.last().copied().unwrap_or(0),
            "records lost: {lines_seen:?} then {whole_records}"
        );
        lines_seen.push(whole_records);
    }
    assert!(run(&model, &killed).wait().unwrap().success());
    // Kills of runs that resume a finished study: such a run does little but read the records
    // and write them again, so these kills land in the rewrites; none may lose a record.
    let started = Instant::now();
    assert!(run(&model, &killed).wait().unwrap().success());
    let resume = started.elapsed().as_secs_f64();
    let total = lines_seen.iter().copied().max().unwrap_or(0).max(20_000);
    for _ in 0..3 * kills {
        state = state
            .wrapping_mul(6_364_136_223_846_793_005)
            .wrapping_add(1_442_695_040_888_963_407);
        let at = resume * 1.2 * ((state >> 11) as f64 / (1u64 << 53) as f64);
        let mut child = run(&model, &killed);
        std::thread::sleep(Duration::from_secs_f64(at));
        let _ = child.kill();
        let _ = child.wait();
        check_prefix(&records);
        let whole_records = std::fs::read_to_string(&records)
            .map(|t| t.matches('\n').count().saturating_sub(1))
            .unwrap_or(0);
        assert_eq!(
            whole_records, total,
            "records lost by a kill {at:.4} s into a resumed run"
        );
    }
    for f in ["mc.records.jsonl", "mc.md", "mc.json"] {
        let a = std::fs::read(whole.join(f)).unwrap();
        let b = std::fs::read(killed.join(f)).unwrap();
        assert!(
            a == b,
            "{f} differs after {kills} kills (records seen: {lines_seen:?})"
        );
    }
    let _ = std::fs::remove_dir_all(&dir);
}

/// A records path that is not a regular file (here a link to a device without end) is refused
/// with the reason, not read; too many threads are refused before anything runs.
#[test]
fn records_must_be_regular_files_and_threads_are_capped() {
    let dir = std::env::temp_dir().join(format!("aro-records-dev-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(dir.join("out")).unwrap();
    let model = dir.join("mc.aro");
    std::fs::write(&model, MODEL.replace("runs = 20000", "runs = 10")).unwrap();
    #[cfg(unix)]
    {
        std::os::unix::fs::symlink("/dev/zero", dir.join("out/mc.records.jsonl")).unwrap();
        let out = Command::new(env!("CARGO_BIN_EXE_aro"))
            .args(["run", &model.to_string_lossy(), "--out"])
            .arg(dir.join("out"))
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(!out.status.success());
        assert!(err.contains("not a regular file"), "{err}");
    }
    let out = Command::new(env!("CARGO_BIN_EXE_aro"))
        .args(["run", &model.to_string_lossy(), "--threads", "100000"])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(err.contains("give at most"), "{err}");
    let _ = std::fs::remove_dir_all(&dir);
}

/// SIGINT and SIGTERM while a study runs stop it cleanly: exit 130 or 143 with how to resume,
/// the records file whole (every line a record), no finished record lost; a signal that
/// arrives before the study starts, or a second one, ends the program as the signal does. The
/// resumed study writes the same files as one that ran through.
#[cfg(unix)]
#[test]
fn sigint_and_sigterm_stop_a_study_with_its_records_whole() {
    use std::os::unix::process::ExitStatusExt;
    let Setup {
        kills,
        dir,
        model,
        whole,
        span,
    } = setup("sig");
    let stopped = dir.join("stopped");
    let mut state: u64 = 0x2545_f491_4f6c_dd1d;
    let (mut caught, mut finished, mut ended, mut seen) = (0, 0, 0, 0);
    for k in 0..kills {
        state = state
            .wrapping_mul(6_364_136_223_846_793_005)
            .wrapping_add(1_442_695_040_888_963_407);
        let at = span * ((state >> 11) as f64 / (1u64 << 53) as f64);
        let sig = if k % 2 == 0 {
            libc::SIGINT
        } else {
            libc::SIGTERM
        };
        // Every other run starts afresh, so that signals also land early in a long study.
        let fresh = k % 4 >= 2;
        let out_dir = if fresh {
            dir.join("fresh")
        } else {
            stopped.clone()
        };
        let records = out_dir.join("mc.records.jsonl");
        if fresh {
            let _ = std::fs::remove_dir_all(&out_dir);
        }
        let child = Command::new(env!("CARGO_BIN_EXE_aro"))
            .args(["run", &model.to_string_lossy(), "--threads", "2", "--out"])
            .arg(&out_dir)
            .stdout(Stdio::null())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap();
        std::thread::sleep(Duration::from_secs_f64(at));
        // SAFETY: a signal sent to the child this test started and has not yet waited for.
        unsafe { libc::kill(child.id() as i32, sig) };
        let out = child.wait_with_output().unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        match (out.status.code(), out.status.signal()) {
            (Some(c), _) if c == 128 + sig => {
                caught += 1;
                assert!(
                    err.contains("error[E0802]")
                        && (err.contains("the same command resumes from them")
                            || err.contains("after the last study had finished")
                            || err.contains("between studies")),
                    "{err}"
                );
                if let Ok(text) = std::fs::read_to_string(&records) {
                    assert!(
                        text.ends_with('\n'),
                        "a record cut short after a caught signal"
                    );
                }
            }
            (Some(0), _) => finished += 1, // the run had finished
            (None, Some(s)) => {
                assert_eq!(s, sig, "ended by another signal");
                ended += 1;
            }
            other => panic!("signal {sig} {at:.3} s in: {other:?}: {err}"),
        }
        check_prefix(&records);
        if !fresh {
            let n = std::fs::read_to_string(&records)
                .map(|t| t.matches('\n').count().saturating_sub(1))
                .unwrap_or(0);
            assert!(n >= seen, "records lost: {seen} then {n}");
            seen = n;
        }
    }
    eprintln!(
        "{kills} signals: {caught} caught, {ended} before the study, {finished} after the run"
    );
    assert!(
        caught > 0,
        "no signal of {kills} was caught while the study ran"
    );
    assert!(run(&model, &stopped).wait().unwrap().success());
    for f in ["mc.records.jsonl", "mc.md", "mc.json"] {
        let a = std::fs::read(whole.join(f)).unwrap();
        let b = std::fs::read(stopped.join(f)).unwrap();
        assert!(a == b, "{f} differs after {kills} signals");
    }
    let _ = std::fs::remove_dir_all(&dir);
}

/// With `--json`, an interrupted run still prints its document: the results it has and the
/// interruption (E0802) among its diagnostics, with exit 130.
#[cfg(unix)]
#[test]
fn an_interrupted_run_prints_its_json_document() {
    let Setup {
        dir, model, span, ..
    } = setup("json");
    let mut caught = false;
    for k in 1..=8 {
        let out_dir = dir.join(format!("json-{k}"));
        let child = Command::new(env!("CARGO_BIN_EXE_aro"))
            .args([
                "run",
                &model.to_string_lossy(),
                "--json",
                "--threads",
                "2",
                "--out",
            ])
            .arg(&out_dir)
            .stdout(Stdio::piped())
            .stderr(Stdio::null())
            .spawn()
            .unwrap();
        std::thread::sleep(Duration::from_secs_f64(span * 0.6));
        // SAFETY: a signal sent to the child this test started and has not yet waited for.
        unsafe { libc::kill(child.id() as i32, libc::SIGINT) };
        let out = child.wait_with_output().unwrap();
        if out.status.code() != Some(130) {
            continue; // the signal came before the study or after the run
        }
        let doc: serde_json::Value = serde_json::from_slice(&out.stdout).expect("a JSON document");
        let text = doc.to_string();
        assert!(doc["errors"].to_string().contains("E0802"), "{text}");
        // The flowsheet the run converged before its study is reported.
        assert_eq!(doc["ok"], false, "{text}");
        assert!(
            doc["results"].as_array().is_some_and(|r| !r.is_empty()),
            "{text}"
        );
        caught = true;
        break;
    }
    assert!(caught, "no signal landed in the study in eight tries");
    let _ = std::fs::remove_dir_all(&dir);
}
