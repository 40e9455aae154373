//! The invariants of ARCHITECTURE.md that a reading of `src/` can check: errors that code
//! branches on are data (no `Result<_, String>`, no matching on a message's words), and every
//! match over an enum in the backends names its variants (clippy's `wildcard_enum_match_arm`,
//! which CI runs with warnings denied, is switched on at each backend's root).

use std::path::{Path, PathBuf};

fn sources(dir: &Path, out: &mut Vec<PathBuf>) {
    let mut entries: Vec<PathBuf> = std::fs::read_dir(dir)
        .expect("src is readable")
        .map(|e| e.expect("entry").path())
        .collect();
    entries.sort();
    for p in entries {
        if p.is_dir() {
            sources(&p, out);
        } else if p.extension().is_some_and(|e| e == "rs") {
            out.push(p);
        }
    }
}

/// The code lines of a file (comments dropped), up to its unit-test module.
fn code_lines(path: &Path) -> Vec<(usize, String)> {
    let text = std::fs::read_to_string(path).expect("source is readable");
    let mut out = Vec::new();
    for (i, line) in text.lines().enumerate() {
        let t = line.trim_start();
        if t.starts_with("#[cfg(test)]") {
            break;
        }
        if t.starts_with("//") {
            continue;
        }
        let code = match line.find("//") {
            Some(k) if !line[..k].contains('"') => &line[..k],
            _ => line,
        };
        out.push((i + 1, code.to_string()));
    }
    out
}

fn all_code() -> Vec<(String, usize, String)> {
    let mut files = Vec::new();
    sources(Path::new("src"), &mut files);
    files
        .iter()
        .flat_map(|f| {
            code_lines(f)
                .into_iter()
                .map(move |(n, l)| (f.display().to_string(), n, l))
        })
        .collect()
}

/// Whether `line` has a `Result<...>` whose error type is `String`.
fn string_error(line: &str) -> bool {
    let mut rest = line;
    while let Some(k) = rest.find("Result<") {
        let after = &rest[k + "Result<".len()..];
        let mut depth = 1;
        let mut end = None;
        for (i, c) in after.char_indices() {
            match c {
                '<' | '(' | '[' => depth += 1,
                '>' | ')' | ']' => {
                    depth -= 1;
                    if depth == 0 {
                        end = Some(i);
                        break;
                    }
                }
                _ => {}
            }
        }
        let inner = &after[..end.unwrap_or(after.len())];
        // The last top-level argument.
        let mut d = 0;
        let mut last = 0;
        for (i, c) in inner.char_indices() {
            match c {
                '<' | '(' | '[' => d += 1,
                '>' | ')' | ']' => d -= 1,
                ',' if d == 0 => last = i + 1,
                _ => {}
            }
        }
        if last > 0 && inner[last..].trim() == "String" {
            return true;
        }
        rest = after;
    }
    false
}

#[test]
fn no_library_function_fails_with_a_string() {
    assert!(string_error("fn f() -> Result<(), String> {"));
    assert!(string_error("Vec<Result<(Row, Trace), String>>"));
    assert!(!string_error("fn f() -> Result<String, Error> {"));
    let found: Vec<String> = all_code()
        .into_iter()
        .filter(|(_, _, l)| string_error(l))
        .map(|(f, n, l)| format!("{f}:{n}: {}", l.trim()))
        .collect();
    assert!(
        found.is_empty(),
        "errors that code can branch on are enums, not strings:\n{}",
        found.join("\n")
    );
}

#[test]
fn no_code_reads_the_words_of_an_error_message() {
    let patterns = [
        ".message.starts_with(",
        ".message.contains(",
        ".message.ends_with(",
        "to_string().starts_with(",
        "to_string().contains(",
    ];
    let found: Vec<String> = all_code()
        .into_iter()
        .filter(|(_, _, l)| patterns.iter().any(|p| l.replace(' ', "").contains(p)))
        .map(|(f, n, l)| format!("{f}:{n}: {}", l.trim()))
        .collect();
    assert!(
        found.is_empty(),
        "branch on an error's variant, not on its message:\n{}",
        found.join("\n")
    );
}

/// Whether `line` matches a text against words: `starts_with`, `strip_prefix`, `ends_with`,
/// `strip_suffix`, `trim_start_matches`, `trim_end_matches` or `split_once` with a string
/// literal that holds a space (`.strip_prefix("at step ")`), the way code recovers data from
/// a message or a label it rendered.
fn reads_words(line: &str) -> bool {
    let calls = [
        ".starts_with(\"",
        ".strip_prefix(\"",
        ".ends_with(\"",
        ".strip_suffix(\"",
        ".trim_start_matches(\"",
        ".trim_end_matches(\"",
        ".split_once(\"",
    ];
    calls.iter().any(|c| {
        line.match_indices(c).any(|(i, _)| {
            let rest = &line[i + c.len()..];
            rest.find('"').is_some_and(|end| rest[..end].contains(' '))
        })
    })
}

#[test]
fn no_code_recovers_data_from_words() {
    assert!(reads_words(r#"o.detail.strip_prefix("at step ")"#));
    assert!(reads_words(
        r#"g.describe().trim_start_matches("the state bound ")"#
    ));
    assert!(!reads_words(r#"name.strip_prefix("kw_")"#));
    let dirs = [
        "src/driver",
        "src/control",
        "src/conic",
        "src/robust",
        "src/flowsheet",
        "src/study",
    ];
    let found: Vec<String> = all_code()
        .into_iter()
        .filter(|(f, _, l)| dirs.iter().any(|d| f.starts_with(d)) && reads_words(l))
        .map(|(f, n, l)| format!("{f}:{n}: {}", l.trim()))
        .collect();
    assert!(
        found.is_empty(),
        "carry the data as fields, not in the words of a text:\n{}",
        found.join("\n")
    );
}

#[test]
fn every_backend_names_the_variants_it_matches() {
    for root in [
        "src/flowsheet/mod.rs",
        "src/study/mod.rs",
        "src/robust/mod.rs",
        "src/control/mod.rs",
        "src/conic/mod.rs",
    ] {
        let text = std::fs::read_to_string(root).expect("backend root");
        assert!(
            text.contains("#![warn(clippy::wildcard_enum_match_arm)]"),
            "{root} must switch on clippy::wildcard_enum_match_arm"
        );
    }
}
