//! Syntax errors: what an error is about, and pest's errors turned into words.

use super::{Rule, MAX_CHAIN, MAX_NESTING};
use crate::syntax::ast::{FileId, Span};

/// A syntax error: where, what was expected (in words), and what was found.
#[derive(Clone, Debug, PartialEq)]
pub struct SyntaxError {
    pub span: Span,
    pub expected: Vec<String>,
    pub found: String,
    /// Set for errors found by the scans of the source around pest (nesting too deep, for
    /// one); `None` for pest's own errors.
    pub kind: Option<SyntaxErrorKind>,
    /// Everything expected could only continue a complete expression: the expression is done
    /// and something unexpected follows it.
    pub after_expression: bool,
    /// The innermost bracket still open at the error, if any.
    pub unclosed: Option<(Span, char)>,
    /// The error is at a `"` that is never closed on its line.
    pub unterminated_string: bool,
}

/// What an error found by the scans of the source is about. Its message is rendered in one place,
/// [`SyntaxErrorKind::message`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum SyntaxErrorKind {
    /// An operator chain of more than [`MAX_CHAIN`] operands.
    TooLong,
    /// Brackets and powers nested more than [`MAX_NESTING`] levels deep.
    TooDeep,
    /// `+/-` written for plus or minus.
    PlusMinus,
    /// A non-ASCII character outside strings and comments.
    NonAscii(char),
}

impl SyntaxErrorKind {
    /// The error message in words.
    pub fn message(self) -> String {
        match self {
            SyntaxErrorKind::TooLong => format!("expression too long: more than {MAX_CHAIN} operands joined by operators; split it with intermediate constants or `sum`"),
            SyntaxErrorKind::TooDeep => format!(
                "expressions nest too deeply (more than {MAX_NESTING} levels of brackets and powers)"
            ),
            SyntaxErrorKind::PlusMinus => {
                "`+/-` is not an operator: write `+-` (or `±`) for plus or minus".into()
            }
            SyntaxErrorKind::NonAscii(c) => non_ascii_message(c),
        }
    }
}

/// What to write instead of the non-ASCII character `c`.
fn non_ascii_message(c: char) -> String {
    if c == '°' {
        "`°` is not part of aro's units: write `degC` (or `degF`) for a temperature, `deg` for an angle".to_string()
    } else if c == 'µ' || c == 'μ' {
        format!("`{c}` is not part of aro's units: write `u` for micro (`um`, `us`)")
    } else if c.is_alphabetic() {
        format!("names may only contain ASCII letters, digits and `_`; found `{c}`")
    } else if c == '−' || c == '–' || c == '—' {
        format!("`{c}` is not a minus sign here: write `-`")
    } else {
        format!(
            "unexpected character `{c}` (U+{:04X}): outside strings and comments aro's source is ASCII",
            c as u32
        )
    }
}

/// A pest error as a [`SyntaxError`]: where, what was expected in words, what was found.
pub(super) fn to_syntax_error(
    file: FileId,
    source: &str,
    e: pest::error::Error<Rule>,
) -> SyntaxError {
    let pos = match e.location {
        pest::error::InputLocation::Pos(p) => p,
        pest::error::InputLocation::Span((s, _)) => s,
    };
    let pos = pos.min(source.len());
    let rest = &source[pos..];
    let found = describe_found(rest);
    // A line end or the end of the file is shown as a point, not as a span across lines.
    let end = if rest.starts_with(['\n', '\r']) {
        pos
    } else {
        pos + found_len(rest)
    };
    let positives: Vec<Rule> = match &e.variant {
        pest::error::ErrorVariant::ParsingError { positives, .. } => positives.clone(),
        pest::error::ErrorVariant::CustomError { .. } => vec![],
    };
    let after_expression = !positives.is_empty()
        && positives
            .iter()
            .all(|r| CONTINUATIONS.contains(r) || *r == Rule::EOI);
    let mut expected: Vec<String> = positives
        .iter()
        .filter(|r| !after_expression || !CONTINUATIONS.contains(r))
        .filter_map(|r| describe_rule(*r))
        .map(str::to_string)
        .collect();
    if let pest::error::ErrorVariant::CustomError { message } = &e.variant {
        expected.push(message.clone());
    }
    expected.sort();
    expected.dedup();
    let unterminated_string =
        rest.starts_with('"') && !rest[1..].lines().next().unwrap_or("").contains('"');
    SyntaxError {
        span: Span::new(file, pos, end.max(pos)),
        expected,
        found,
        kind: None,
        after_expression,
        unclosed: unclosed_bracket(file, &source[..pos]),
        unterminated_string,
    }
}

/// Rules that can only continue an expression that is already complete.
const CONTINUATIONS: &[Rule] = &[
    Rule::call_args,
    Rule::index_args,
    Rule::field,
    Rule::transpose,
    Rule::mul_op,
    Rule::add_op,
    Rule::cmp_op,
    Rule::pm_op,
    Rule::unit,
    Rule::unit_factor,
    Rule::unit_mul_op,
    Rule::unit_exponent,
];

/// The innermost bracket opened and not closed before the error.
fn unclosed_bracket(file: FileId, before: &str) -> Option<(Span, char)> {
    let mut stack: Vec<(usize, char)> = Vec::new();
    let mut in_string = false;
    let mut chars = before.char_indices().peekable();
    while let Some((i, c)) = chars.next() {
        match c {
            '"' => in_string = !in_string,
            '\n' => in_string = false,
            _ if in_string => {}
            '/' if chars.peek().is_some_and(|(_, n)| *n == '/') => {
                while chars.peek().is_some_and(|(_, n)| *n != '\n') {
                    chars.next();
                }
            }
            '(' | '[' | '{' => stack.push((i, c)),
            ')' | ']' | '}' => {
                stack.pop();
            }
            _ => {}
        }
    }
    stack.pop().map(|(i, c)| (Span::new(file, i, i + 1), c))
}

fn found_len(rest: &str) -> usize {
    match rest.chars().next() {
        None => 0,
        Some(c) if c == '\n' || c == '\r' => c.len_utf8(),
        Some(c) if c.is_alphanumeric() || c == '_' => rest
            .char_indices()
            .find(|(_, c)| !(c.is_alphanumeric() || *c == '_'))
            .map_or(rest.len(), |(i, _)| i),
        Some(c) => c.len_utf8(),
    }
}

fn describe_found(rest: &str) -> String {
    match rest.chars().next() {
        None => "end of file".into(),
        Some('\n') | Some('\r') => "end of line".into(),
        Some(_) => format!("`{}`", &rest[..found_len(rest)]),
    }
}

/// Rule names in words, for "expected ..." messages. Rules that are never useful to mention
/// give `None`.
fn describe_rule(r: Rule) -> Option<&'static str> {
    Some(match r {
        Rule::EOI => "end of file",
        Rule::item | Rule::use_item | Rule::const_item | Rule::index_item | Rule::decl_item => {
            "a declaration such as `system`, `const` or `use`"
        }
        Rule::item_kind => "a declaration such as `system`, `const` or `use`",
        Rule::module_path => "a module path such as `stdlib::mpc`",
        Rule::block => "a block `{ ... }`",
        Rule::stmt
        | Rule::declare_stmt
        | Rule::objective_stmt
        | Rule::spec_stmt
        | Rule::calc_stmt
        | Rule::vary_stmt
        | Rule::sample_stmt
        | Rule::report_stmt
        | Rule::case_stmt
        | Rule::for_stmt
        | Rule::labelled_stmt
        | Rule::assign_stmt
        | Rule::constraint_stmt => "a statement",
        Rule::decl_kind => "a declaration such as `state x[2]`",
        Rule::declarator => "a name to declare",
        Rule::dims | Rule::index_args => "`[`",
        Rule::binder => "a binder such as `t in 1..T`",
        Rule::depends => "`depends on`",
        Rule::objective_kind => "`nominal`, `expected` or `worst_case`",
        Rule::interval => "an interval `[low, high]`",
        Rule::expr
        | Rule::comparison
        | Rule::plus_minus
        | Rule::range
        | Rule::additive
        | Rule::term
        | Rule::unary
        | Rule::power
        | Rule::postfix
        | Rule::paren
        | Rule::matrix
        | Rule::record
        | Rule::boolean
        | Rule::quantity
        | Rule::number
        | Rule::row
        | Rule::dim
        | Rule::arg => "an expression",
        Rule::cmp_op => "a comparison such as `<=`",
        Rule::pm_op => "`+-`",
        Rule::add_op => "`+` or `-`",
        Rule::mul_op => "`*` or `/`",
        Rule::neg_op => "`-`",
        Rule::call_args => "`(`",
        Rule::field => "`.`",
        Rule::transpose => "`'`",
        Rule::field_init => "a field `name: value`",
        Rule::string | Rule::string_inner => "a string",
        Rule::unit | Rule::unit_factor | Rule::unit_group | Rule::unit_symbol => {
            "a unit such as `kPa`"
        }
        Rule::unit_mul_op | Rule::unit_group_op => "`*` or `/` between units",
        Rule::unit_exponent | Rule::unit_ratio | Rule::unit_int => {
            "an exponent such as `^2` or `^(3/2)`"
        }
        Rule::ident | Rule::arg_name => "a name",
        Rule::kw_on => "`on`",
        Rule::kw_in => "`in`",
        Rule::kw_by => "`by`",
        Rule::kw_varying => "`varying`",
        Rule::kw_within => "`within`",
        Rule::kw_from => "`from`",
        Rule::kw_to => "`to`",
        Rule::kw_steps => "`steps`",
        Rule::kw_nothing => "`nothing`",
        Rule::kw_depends => "`depends`",
        Rule::keyword | Rule::unit_reserved => return None,
        _ => return None,
    })
}
