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
    Diagnostic::error()
        .with_code(e.code)
        .with_message(e.message.clone())
        .with_labels(labels)
        .with_notes(notes)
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
            if ok {
                let _ = term::emit(w, &config, &files, &to_diagnostic(e));
            } else {
                let _ = std::io::Write::write_all(
                    w,
                    format!("error[{}]: {}\n\n", e.code, e.message).as_bytes(),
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
