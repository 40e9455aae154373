//! Scans of the source before and after pest runs: nesting depth, non-ASCII characters and
//! the length of operator chains, each bounded or reported in words.

use super::{Rule, SyntaxError, SyntaxErrorKind, MAX_CHAIN, MAX_NESTING};
use crate::syntax::ast::{FileId, Span};
use pest::iterators::Pair;

/// Outside strings and comments aro's source is ASCII: a non-ASCII character is reported where
/// it stands, with what to write instead (a name's letter, `°C`, a typographic minus).
pub(super) fn check_ascii(file: FileId, source: &str) -> Option<SyntaxError> {
    let mut in_string = false;
    let mut in_comment = false;
    let mut in_block = false;
    let mut prev = '\0';
    for (i, c) in source.char_indices() {
        if in_block {
            // A block comment runs to `*/`, across lines.
            if prev == '*' && c == '/' {
                in_block = false;
                prev = '\0';
            } else {
                prev = c;
            }
            continue;
        }
        match c {
            '\n' => {
                in_comment = false;
                in_string = false;
            }
            '"' if !in_comment => in_string = !in_string,
            '/' if !in_string && !in_comment && prev == '/' => in_comment = true,
            '*' if !in_string && !in_comment && prev == '/' => {
                in_block = true;
                prev = '\0';
                continue;
            }
            _ => {}
        }
        let before = prev;
        prev = c;
        if c == '/'
            && before == '+'
            && !in_string
            && !in_comment
            && source[i + 1..].starts_with('-')
        {
            return Some(SyntaxError {
                span: Span::new(file, i - 1, i + 2),
                expected: vec![],
                found: String::new(),
                kind: Some(SyntaxErrorKind::PlusMinus),
                after_expression: false,
                unclosed: None,
                unterminated_string: false,
            });
        }
        // `±` is aro's plus-or-minus; the grammar takes it.
        if c.is_ascii() || c == '±' || in_string || in_comment || (i == 0 && c == '\u{feff}') {
            continue;
        }
        return Some(SyntaxError {
            span: Span::new(file, i, i + c.len_utf8()),
            expected: vec![],
            found: String::new(),
            kind: Some(SyntaxErrorKind::NonAscii(c)),
            after_expression: false,
            unclosed: None,
            unterminated_string: false,
        });
    }
    None
}

/// Brackets and powers nested more than [`MAX_NESTING`] levels deep are refused at the
/// first character past the limit.
pub(super) fn check_nesting(file: FileId, source: &str) -> Option<SyntaxError> {
    let mut depth = 0usize;
    let mut powers = 0usize;
    let mut in_string = false;
    for (i, c) in source.char_indices() {
        match c {
            '"' => in_string = !in_string,
            '\n' => {
                in_string = false;
                powers = 0;
            }
            _ if in_string => {}
            '(' | '[' | '{' => depth += 1,
            ')' | ']' | '}' => depth = depth.saturating_sub(1),
            '^' => powers += 1,
            _ => {}
        }
        if depth + powers > MAX_NESTING {
            return Some(SyntaxError {
                span: Span::new(file, i, i + c.len_utf8()),
                expected: vec![],
                found: c.to_string(),
                kind: Some(SyntaxErrorKind::TooDeep),
                after_expression: false,
                unclosed: None,
                unterminated_string: false,
            });
        }
    }
    None
}

/// Long operator chains become deep left-leaning trees; bound them so that no input can
/// exhaust the stack of the passes that walk the tree. The walk over pairs is iterative.
pub(super) fn check_chains(file: FileId, file_pair: &Pair<Rule>) -> Option<SyntaxError> {
    for p in file_pair.clone().into_inner().flatten() {
        if matches!(p.as_rule(), Rule::additive | Rule::term | Rule::comparison) {
            let operands = p.clone().into_inner().count().div_ceil(2);
            if operands > MAX_CHAIN {
                let sp = p.as_span();
                return Some(SyntaxError {
                    span: Span::new(file, sp.start(), sp.start() + 1),
                    expected: vec![],
                    found: String::new(),
                    kind: Some(SyntaxErrorKind::TooLong),
                    after_expression: false,
                    unclosed: None,
                    unterminated_string: false,
                });
            }
        }
    }
    None
}
