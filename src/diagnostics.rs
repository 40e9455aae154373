//! The only place that renders errors (codespan-reporting).

use crate::check::imports::SourceMap;
use crate::error::{codes, Error};
use crate::syntax::SyntaxError;
use codespan_reporting::diagnostic::{Diagnostic, Label};
use codespan_reporting::files::SimpleFiles;
use codespan_reporting::term::{self, termcolor};

/// Turns a syntax error into an [`Error`] that says in words what was expected.
pub fn syntax_error(e: &SyntaxError) -> Error {
    if let Some(m) = &e.message {
        let label = if m.starts_with("expression too long") {
            "this expression"
        } else {
            "nested too deeply"
        };
        return Error::new(codes::SYNTAX, m.clone(), e.span).label(label);
    }
    if e.unterminated_string {
        return Error::new(codes::SYNTAX, "unterminated string", e.span)
            .label("this string is not closed on its line");
    }
    let closer = |c: char| match c {
        '(' => ')',
        '[' => ']',
        _ => '}',
    };
    if e.found == "end of file" {
        if let Some((sp, c)) = e.unclosed {
            return Error::new(
                codes::SYNTAX,
                format!("unexpected end of file: `{c}` is never closed"),
                e.span,
            )
            .label(format!(
                "expected `{}` before the end of the file",
                closer(c)
            ))
            .secondary(sp, "opened here");
        }
    }
    let list = |v: &[String]| match v.len() {
        0 => String::new(),
        1 => v[0].clone(),
        n => format!("{} or {}", v[..n - 1].join(", "), v[n - 1]),
    };
    if e.after_expression {
        let mut err = Error::new(
            codes::SYNTAX,
            format!("unexpected {} after an expression", e.found),
            e.span,
        );
        err = match e.unclosed.filter(|(_, c)| *c != '{') {
            Some((sp, c)) => {
                let inside = if c == '[' {
                    "; separate matrix elements with `,` and rows with `;`"
                } else {
                    ""
                };
                err.label(format!(
                    "expected an operator, `,` or `{}`{inside}",
                    closer(c)
                ))
                .secondary(sp, format!("`{c}` opened here"))
            }
            None => err.label("expected an operator or the end of the statement"),
        };
        if e.found == "`=`" {
            err = err.help(
                "use `==` for an equality constraint; `=` assigns only at the start of a statement",
            );
        }
        return err;
    }
    let expected = list(&e.expected);
    let message = if expected.is_empty() {
        format!("unexpected {}", e.found)
    } else {
        format!("expected {expected}, found {}", e.found)
    };
    let label = if expected.is_empty() {
        "unexpected here".to_string()
    } else {
        format!("expected {expected}")
    };
    let mut err = Error::new(codes::SYNTAX, message, e.span).label(label);
    if let Some((sp, c)) = e.unclosed {
        if e.found == "end of line" || e.found == "end of file" {
            err = err.secondary(sp, format!("`{c}` opened here is not closed"));
        }
    }
    err
}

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
    let span = |s: &crate::syntax::ast::Span| {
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
