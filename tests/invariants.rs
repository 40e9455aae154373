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
