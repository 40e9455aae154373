//! The only place that renders errors (codespan-reporting).

use crate::base::SourceMap;
use crate::error::Error;
use codespan_reporting::diagnostic::{Diagnostic, Label};
use codespan_reporting::files::SimpleFiles;
use codespan_reporting::term::{self, termcolor};

fn to_diagnostic(e: &Error) -> Diagnostic<usize> {
    let mut labels =
        vec![Label::primary(e.span.file, e.span.start..e.span.end).with_message(e.label.clone())];
    for (s, l) in &e.secondary {
        labels.push(Label::secondary(s.file, s.start..s.end).with_message(l.clone()));
    }
    let mut notes = e
        .notes
        .iter()
        .map(|n| format!("note: {n}"))
        .collect::<Vec<_>>();
    if let Some(h) = &e.help {
        notes.push(format!("help: {h}"));
    }
    let d = if e.is_warning() {
        Diagnostic::warning()
    } else {
        Diagnostic::error()
    };
    d.with_code(e.code)
        .with_message(e.message.clone())
        .with_labels(labels)
        .with_notes(notes)
}

fn severity_word(e: &Error) -> &'static str {
    if e.is_warning() {
        "warning"
    } else {
        "error"
    }
}

/// Source lines longer than this are not echoed: the diagnostic gives the position and the
/// labels in words instead (a one-line file of megabytes would otherwise fill the terminal).
const MAX_SNIPPET_LINE: usize = 400;

/// Whether a span lies on a line too long to show.
fn on_long_line(text: &str, start: usize, end: usize) -> bool {
    let line_start = text[..start].rfind('\n').map_or(0, |i| i + 1);
    let line_end = text[end..].find('\n').map_or(text.len(), |i| end + i);
    line_end - line_start > MAX_SNIPPET_LINE
}

/// `file:line:column` (1-based, in characters) of a byte offset.
fn position(name: &str, text: &str, off: usize) -> String {
    let before = &text[..off];
    let line = before.matches('\n').count() + 1;
    let col = before[before.rfind('\n').map_or(0, |i| i + 1)..]
        .chars()
        .count()
        + 1;
    format!("{name}:{line}:{col}")
}

/// A diagnostic without its source snippet, for spans on very long lines.
fn render_compact(sources: &SourceMap, e: &Error) -> String {
    let at = |sp: &crate::base::Span| -> String {
        sources.files.get(sp.file).map_or(String::new(), |f| {
            position(&f.name, &f.text, sp.start.min(f.text.len()))
        })
    };
    let mut s = format!(
        "{}[{}]: {}\n  --> {}\n",
        severity_word(e),
        e.code,
        e.message,
        at(&e.span)
    );
    s += &format!(
        "  = {} (the line is longer than {MAX_SNIPPET_LINE} bytes and is not shown)\n",
        if e.label.is_empty() {
            "here"
        } else {
            e.label.as_str()
        }
    );
    for (sp, l) in &e.secondary {
        s += &format!("  = {}: {l}\n", at(sp));
    }
    for n in &e.notes {
        s += &format!("  = note: {n}\n");
    }
    if let Some(h) = &e.help {
        s += &format!("  = help: {h}\n");
    }
    s.push('\n');
    s
}

/// Renders errors in file order, as plain text or with colours.
pub fn render(sources: &SourceMap, errors: &[Error], color: bool) -> String {
    let mut files = SimpleFiles::new();
    for f in &sources.files {
        files.add(f.name.clone(), f.text.clone());
    }
    let config = term::Config::default();
    let mut out: Vec<u8> = Vec::new();
    {
        let mut buf = termcolor::Buffer::no_color();
        let mut cbuf = termcolor::Buffer::ansi();
        let w: &mut dyn termcolor::WriteColor = if color { &mut cbuf } else { &mut buf };
        for e in errors {
            // A span that does not fit its file is a bug elsewhere; render the message alone
            // rather than fail.
            let ok = sources.files.get(e.span.file).is_some_and(|f| {
                e.span.end <= f.text.len()
                    && f.text.is_char_boundary(e.span.start)
                    && f.text.is_char_boundary(e.span.end)
            });
            let long = ok
                && std::iter::once(&e.span)
                    .chain(e.secondary.iter().map(|(sp, _)| sp))
                    .any(|sp| {
                        sources.files.get(sp.file).is_some_and(|f| {
                            sp.end <= f.text.len()
                                && f.text.is_char_boundary(sp.start)
                                && f.text.is_char_boundary(sp.end)
                                && on_long_line(&f.text, sp.start, sp.end)
                        })
                    });
            if long {
                let _ = std::io::Write::write_all(w, render_compact(sources, e).as_bytes());
            } else if ok {
                let _ = term::emit(w, &config, &files, &to_diagnostic(e));
            } else {
                let _ = std::io::Write::write_all(
                    w,
                    format!("{}[{}]: {}\n\n", severity_word(e), e.code, e.message).as_bytes(),
                );
            }
        }
        out.extend_from_slice(if color {
            cbuf.as_slice()
        } else {
            buf.as_slice()
        });
    }
    String::from_utf8_lossy(&out).into_owned()
}

/// Errors as JSON objects for `--json`.
pub fn to_json(sources: &SourceMap, errors: &[Error]) -> serde_json::Value {
    let pos = |file: usize, off: usize| -> (usize, usize) {
        let text = sources.files.get(file).map_or("", |f| f.text.as_str());
        let before = &text[..off.min(text.len())];
        let line = before.matches('\n').count() + 1;
        let col = before.rsplit('\n').next().map_or(0, |l| l.chars().count()) + 1;
        (line, col)
    };
    let span = |s: &crate::base::Span| {
        let (l, c) = pos(s.file, s.start);
        serde_json::json!({
            "file": sources.files.get(s.file).map_or("", |f| f.name.as_str()),
            "start": s.start, "end": s.end, "line": l, "column": c,
        })
    };
    serde_json::Value::Array(
        errors
            .iter()
            .map(|e| {
                serde_json::json!({
                    "severity": if e.is_warning() { "warning" } else { "error" },
                    "code": e.code,
                    "message": e.message,
                    "span": span(&e.span),
                    "label": e.label,
                    "secondary": e.secondary.iter().map(|(s, l)| serde_json::json!({"span": span(s), "label": l})).collect::<Vec<_>>(),
                    "notes": e.notes,
                    "help": e.help,
                })
            })
            .collect(),
    )
}
