//! Syntax errors in words: what was found, what was expected, which bracket is open.

use super::{SyntaxError, SyntaxErrorKind};
use crate::error::{codes, Error};

impl SyntaxError {
    /// Turns a syntax error into an [`Error`] that says in words what was expected.
    pub fn to_error(&self) -> Error {
        let e = self;
        if let Some(kind) = e.kind {
            let label = match kind {
                SyntaxErrorKind::TooLong => "this expression",
                SyntaxErrorKind::PlusMinus => "here",
                SyntaxErrorKind::TooDeep | SyntaxErrorKind::NonAscii(_) => "this character",
            };
            return Error::new(codes::SYNTAX, kind.message(), e.span).label(label);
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
        // A keyword where a name was expected.
        let word = e.found.trim_matches('`');
        if e.expected.iter().any(|x| x == "a name")
            && e.found.starts_with('`')
            && !word.is_empty()
            && word.chars().all(|c| c.is_ascii_alphabetic() || c == '_')
        {
            err = err.help(format!(
                "`{word}` is a keyword and cannot be a name; choose another, such as `{word}_1`"
            ));
        }
        if let Some((sp, c)) = e.unclosed {
            if e.found == "end of line" || e.found == "end of file" {
                err = err.secondary(sp, format!("`{c}` opened here is not closed"));
            }
        }
        err
    }
}
