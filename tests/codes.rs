//! The error index: every code the library defines has an explanation (`aro explain CODE`),
//! and every code is produced by at least one test: a ui golden (`tests/ui/*.stderr`), a
//! golden report, or a test that asserts the code.

use std::collections::BTreeSet;
use std::path::Path;

/// The codes `src/error.rs` defines: `pub const NAME: &str = "E0601";`.
fn defined() -> Vec<(String, String)> {
    let src = std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("src/error.rs"))
        .expect("src/error.rs");
    let mut out = Vec::new();
    for line in src.lines() {
        let line = line.trim();
        let Some(rest) = line.strip_prefix("pub const ") else {
            continue;
        };
        let Some((name, value)) = rest.split_once(": &str = \"") else {
            continue;
        };
        let code = value.trim_end_matches("\";");
        out.push((name.to_string(), code.to_string()));
    }
    out
}

/// Every `E0000`/`W0000` that occurs in a file under `dir` (recursively) with one of `exts`.
fn mentioned(dir: &Path, exts: &[&str], into: &mut BTreeSet<String>) {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return;
    };
    for e in entries.flatten() {
        let p = e.path();
        if p.is_dir() {
            mentioned(&p, exts, into);
            continue;
        }
        if !p.extension().is_some_and(|x| exts.iter().any(|e| x == *e))
            || p.file_name().is_some_and(|n| n == "codes.rs")
        {
            continue;
        }
        let Ok(text) = std::fs::read_to_string(&p) else {
            continue;
        };
        let b = text.as_bytes();
        for i in 0..b.len().saturating_sub(4) {
            if (b[i] == b'E' || b[i] == b'W')
                && b[i + 1..i + 5].iter().all(u8::is_ascii_digit)
                && b.get(i + 5).is_none_or(|c| !c.is_ascii_digit())
                && (i == 0 || !b[i - 1].is_ascii_alphanumeric())
            {
                into.insert(text[i..i + 5].to_string());
            }
        }
    }
}

#[test]
fn codes_are_distinct_and_well_formed() {
    let codes = defined();
    assert!(codes.len() > 30, "found only {} codes", codes.len());
    let mut seen = BTreeSet::new();
    for (name, code) in &codes {
        assert!(
            code.len() == 5
                && (code.starts_with('E') || code.starts_with('W'))
                && code[1..].bytes().all(|c| c.is_ascii_digit()),
            "{name} = {code:?} is not of the form E0000 or W0000"
        );
        assert!(
            seen.insert(code.clone()),
            "{code} is defined twice ({name})"
        );
    }
}

#[test]
fn every_code_has_an_explanation() {
    for (name, code) in defined() {
        let e = aro::error::explain::explain(&code)
            .unwrap_or_else(|| panic!("{name} ({code}) has no entry in the error index"));
        assert_eq!(e.code, code);
        assert!(
            !e.title.is_empty() && e.text.len() > 40,
            "{code}: explanation too short"
        );
    }
    // And the index explains nothing that is not a code.
    let codes: BTreeSet<String> = defined().into_iter().map(|(_, c)| c).collect();
    for e in aro::error::explain::INDEX {
        assert!(
            codes.contains(e.code),
            "the index explains {}, which is not a code",
            e.code
        );
    }
}

#[test]
fn every_code_is_produced_by_a_test() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests");
    let mut produced = BTreeSet::new();
    mentioned(&root.join("ui"), &["stderr"], &mut produced);
    mentioned(&root.join("reports"), &["md", "json"], &mut produced);
    mentioned(&root, &["rs"], &mut produced);
    // This file is skipped: it names codes without producing them.
    let known: BTreeSet<&str> = NOT_PRODUCED.iter().map(|(c, _)| *c).collect();
    let missing: Vec<String> = defined()
        .into_iter()
        .filter(|(_, c)| !produced.contains(c) && !known.contains(c.as_str()))
        .map(|(n, c)| format!("{n} ({c})"))
        .collect();
    assert!(
        missing.is_empty(),
        "no ui golden or test produces: {}",
        missing.join(", ")
    );
    let now: Vec<&str> = known
        .into_iter()
        .filter(|c| produced.contains(*c))
        .collect();
    assert!(
        now.is_empty(),
        "take {now:?} off NOT_PRODUCED: a test produces them"
    );
}

/// The example of an explanation: the indented lines after `Example:`, dedented.
fn example(text: &str) -> Option<String> {
    let mut lines = text.lines().skip_while(|l| l.trim() != "Example:").skip(1);
    let mut out = String::new();
    for l in lines.by_ref() {
        if l.is_empty() {
            out.push('\n');
            continue;
        }
        let Some(body) = l.strip_prefix("    ") else {
            break;
        };
        out.push_str(body);
        out.push('\n');
    }
    let out = out.trim_end().to_string();
    (!out.is_empty()).then_some(out + "\n")
}

/// Codes outside E07xx that only a command meets, once the model has checked: nothing to run
/// (`aro simulate` on a model without simulations), a controller the counterpart cannot be
/// formulated for, a search's rejected candidates.
const RUN_ONLY: &[&str] = &["E0626", "E0627", "W0708"];

/// Codes no test produces yet, each with why: failures that need a solver to stop, a
/// certificate to fail or a write to fail, which no shipped or test model provokes on demand.
/// The test below fails when one of them is produced (take it off this list) and when a code
/// outside it is not.
const NOT_PRODUCED: &[(&str, &str)] = &[
    (
        "E0627",
        "an aro-MPC controller that cannot be formulated from a checked system and set",
    ),
    (
        "E0702",
        "the conic solver stopping without an answer (iteration limits, numerical trouble)",
    ),
    (
        "E0703",
        "a solution violating a robust constraint when certified over the sets",
    ),
    ("E0705", "a benchmark point that cannot be timed"),
    ("E0801", "a result that cannot be serialised or written"),
];

/// Each explanation's example, checked as a file of its own (next to `tests/ui`, so that a
/// `use "aux/..."` finds the ui tests' auxiliary files), reports the code it explains. Codes
/// met only when a model runs (E07xx, E0801, and a command that finds nothing to run) are
/// produced by the CLI tests instead; their examples are not checked here.
#[test]
fn every_example_produces_its_code() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let mut wrong = Vec::new();
    for e in aro::error::explain::INDEX {
        let Some(text) = example(e.text) else {
            continue;
        };
        if e.code.starts_with("E07") || e.code.starts_with("E08") || RUN_ONLY.contains(&e.code) {
            continue;
        }
        let path = root.join("tests/ui/example.aro");
        let c = aro::driver::check(
            &[(path, text.clone())],
            &root.join("stdlib"),
            &aro::driver::RealFs,
        );
        let codes: Vec<&str> = c.errors.iter().chain(&c.warnings).map(|d| d.code).collect();
        if !codes.contains(&e.code) {
            wrong.push(format!("{}: the example reports {codes:?}\n{text}", e.code));
        }
    }
    assert!(
        wrong.is_empty(),
        "{} example(s) do not produce their code:\n{}",
        wrong.len(),
        wrong.join("\n")
    );
}
