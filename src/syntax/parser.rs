//! The pest binding: the only code that sees pest. Turns source text into a [`Module`] or a
//! [`SyntaxError`] that says in words what was expected.

use super::ast::*;
use pest::iterators::Pair;
use pest::Parser as _;

#[derive(pest_derive::Parser)]
#[grammar = "../grammar/aro.pest"]
struct AroParser;

/// A syntax error: where, what was expected (in words), and what was found.
#[derive(Clone, Debug, PartialEq)]
pub struct SyntaxError {
    pub span: Span,
    pub expected: Vec<String>,
    pub found: String,
    /// Set for errors found before pest runs (nesting too deep, for one).
    pub message: Option<String>,
    /// Everything expected could only continue a complete expression: the expression is done
    /// and something unexpected follows it.
    pub after_expression: bool,
    /// The innermost bracket still open at the error, if any.
    pub unclosed: Option<(Span, char)>,
    /// The error is at a `"` that is never closed on its line.
    pub unterminated_string: bool,
}

/// Bracket nesting deeper than this is refused before parsing, so that no input can exhaust the
/// stack of the recursive-descent parser or of the checker that walks its tree.
pub const MAX_NESTING: usize = 96;

/// At most this many operands in one chain such as `a + b - c + ...`.
pub const MAX_CHAIN: usize = 512;

/// Parses one source file.
pub fn parse(file: FileId, source: &str) -> Result<Module, Box<SyntaxError>> {
    if let Some(err) = check_nesting(file, source) {
        return Err(Box::new(err));
    }
    if let Some(err) = check_ascii(file, source) {
        return Err(Box::new(err));
    }
    let mut pairs = AroParser::parse(Rule::file, source)
        .map_err(|e| Box::new(to_syntax_error(file, source, e)))?;
    let file_pair = pairs.next().expect("the file rule always yields one pair");
    // Long operator chains become deep left-leaning trees; bound them so that no input can
    // exhaust the stack of the passes that walk the tree. The walk over pairs is iterative.
    for p in file_pair.clone().into_inner().flatten() {
        if matches!(p.as_rule(), Rule::additive | Rule::term | Rule::comparison) {
            let operands = p.clone().into_inner().count().div_ceil(2);
            if operands > MAX_CHAIN {
                let sp = p.as_span();
                return Err(Box::new(SyntaxError {
                    span: Span::new(file, sp.start(), sp.start() + 1),
                    expected: vec![],
                    found: String::new(),
                    message: Some(format!("expression too long: more than {MAX_CHAIN} operands joined by operators; split it with intermediate constants or `sum`")),
                    after_expression: false,
                    unclosed: None,
                    unterminated_string: false,
                }));
            }
        }
    }
    let mut items = Vec::new();
    for pair in file_pair.into_inner() {
        if pair.as_rule() == Rule::EOI {
            continue;
        }
        items.push(item(file, pair));
    }
    Ok(Module { file, items })
}

/// Outside strings and comments aro's source is ASCII: a non-ASCII character is reported where
/// it stands, with what to write instead (a name's letter, `°C`, a typographic minus).
fn check_ascii(file: FileId, source: &str) -> Option<SyntaxError> {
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
                message: Some(
                    "`+/-` is not an operator: write `+-` (or `±`) for plus or minus".into(),
                ),
                after_expression: false,
                unclosed: None,
                unterminated_string: false,
            });
        }
        if c.is_ascii() || in_string || in_comment || (i == 0 && c == '\u{feff}') {
            continue;
        }
        let message = if c == '°' {
            "`°` is not part of aro's units: write `degC` (or `degF`) for a temperature, `deg` for an angle".to_string()
        } else if c == 'µ' || c == 'μ' {
            format!("`{c}` is not part of aro's units: write `u` for micro (`um`, `us`)")
        } else if c.is_alphabetic() {
            format!("names may only contain ASCII letters, digits and `_`; found `{c}`")
        } else if c == '−' || c == '–' || c == '—' {
            format!("`{c}` is not a minus sign here: write `-`")
        } else if c == '±' {
            continue;
        } else {
            format!(
                "unexpected character `{c}` (U+{:04X}): outside strings and comments aro's source is ASCII",
                c as u32
            )
        };
        return Some(SyntaxError {
            span: Span::new(file, i, i + c.len_utf8()),
            expected: vec![],
            found: String::new(),
            message: Some(message),
            after_expression: false,
            unclosed: None,
            unterminated_string: false,
        });
    }
    None
}

fn check_nesting(file: FileId, source: &str) -> Option<SyntaxError> {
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
                message: Some(format!(
                    "expressions nest too deeply (more than {MAX_NESTING} levels of brackets and powers)"
                )),
                after_expression: false,
                unclosed: None,
                unterminated_string: false,
            });
        }
    }
    None
}

fn to_syntax_error(file: FileId, source: &str, e: pest::error::Error<Rule>) -> SyntaxError {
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
        message: None,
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

fn span(file: FileId, p: &Pair<Rule>) -> Span {
    let s = p.as_span();
    Span::new(file, s.start(), s.end())
}

fn ident(file: FileId, p: Pair<Rule>) -> Ident {
    Ident {
        name: p.as_str().to_string(),
        span: span(file, &p),
    }
}

fn item(file: FileId, p: Pair<Rule>) -> Item {
    let sp = span(file, &p);
    let kind = match p.as_rule() {
        Rule::use_item => {
            let target = p
                .into_inner()
                .find(|q| q.as_rule() != Rule::kw_use)
                .expect("use target");
            let tsp = span(file, &target);
            let t = match target.as_rule() {
                Rule::string => UseTarget::Path(
                    target
                        .into_inner()
                        .next()
                        .map_or(String::new(), |s| s.as_str().into()),
                ),
                _ => UseTarget::Module(target.into_inner().map(|i| ident(file, i)).collect()),
            };
            ItemKind::Use {
                target: t,
                span: tsp,
            }
        }
        Rule::const_item => {
            let mut name = None;
            let mut unit_e = None;
            let mut value = None;
            let mut param = false;
            for q in p.into_inner() {
                match q.as_rule() {
                    Rule::kw_param => param = true,
                    Rule::ident => name = Some(ident(file, q)),
                    Rule::unit => unit_e = Some(unit(file, q)),
                    Rule::expr => value = Some(expr(file, q)),
                    _ => {}
                }
            }
            ItemKind::Const {
                name: name.expect("const name"),
                unit: unit_e,
                value: value.expect("const value"),
                param,
            }
        }
        Rule::index_item => {
            let mut it = p.into_inner().filter(|q| q.as_rule() != Rule::kw_index);
            let name = ident(file, it.next().expect("index name"));
            let value = expr(file, it.next().expect("index value"));
            ItemKind::Index { name, value }
        }
        Rule::decl_item => {
            let mut kind = None;
            let mut name = None;
            let mut on = None;
            let mut body = None;
            for q in p.into_inner() {
                match q.as_rule() {
                    Rule::item_kind => {
                        let ksp = span(file, &q);
                        let Some(k) = DeclKind::from_word(q.as_str()) else {
                            unreachable!("the grammar's item kind `{}` has no DeclKind", q.as_str())
                        };
                        kind = Some((k, ksp));
                    }
                    Rule::ident if name.is_none() => name = Some(ident(file, q)),
                    Rule::ident => on = Some(ident(file, q)),
                    Rule::block => body = Some(DeclBody::Block(block(file, q))),
                    Rule::expr => body = Some(DeclBody::Expr(expr(file, q))),
                    _ => {}
                }
            }
            let (kind, kind_span) = kind.expect("declaration kind");
            ItemKind::Decl(Decl {
                kind,
                kind_span,
                name: name.expect("name"),
                on,
                body: body.expect("body"),
            })
        }
        r => unreachable!("unexpected item rule {r:?}"),
    };
    Item { kind, span: sp }
}

fn block(file: FileId, p: Pair<Rule>) -> Vec<Stmt> {
    p.into_inner().map(|q| stmt(file, q)).collect()
}

fn binder(file: FileId, p: Pair<Rule>) -> Binder {
    let mut it = p.into_inner().filter(|q| q.as_rule() != Rule::kw_in);
    let name = ident(file, it.next().expect("binder name"));
    let domain = expr(file, it.next().expect("binder domain"));
    Binder { name, domain }
}

fn dims(file: FileId, p: Pair<Rule>) -> Vec<Dim> {
    p.into_inner()
        .map(|d| {
            let inner = d.into_inner().next().expect("dim");
            match inner.as_rule() {
                Rule::binder => Dim::Binder(binder(file, inner)),
                _ => Dim::Size(expr(file, inner)),
            }
        })
        .collect()
}

fn stmt(file: FileId, p: Pair<Rule>) -> Stmt {
    let sp = span(file, &p);
    let rule = p.as_rule();
    let mut inner: Vec<Pair<Rule>> = p.into_inner().collect();
    let kind = match rule {
        Rule::declare_stmt => {
            let k = inner.remove(0);
            let kind_span = span(file, &k);
            let kind = match k.as_str() {
                "state" => DeclareKind::State,
                "input" => DeclareKind::Input,
                "disturbance" => DeclareKind::Disturbance,
                "output" => DeclareKind::Output,
                "var" => DeclareKind::Var,
                "adjustable" => DeclareKind::Adjustable,
                "uncertain" => DeclareKind::Uncertain,
                "param" => DeclareKind::Param,
                "inlet" => DeclareKind::Inlet,
                "outlet" => DeclareKind::Outlet,
                "stream" => DeclareKind::Stream,
                _ => DeclareKind::Block,
            };
            let items = inner.into_iter().map(|d| declarator(file, d)).collect();
            StmtKind::Declare {
                kind,
                kind_span,
                items,
            }
        }
        Rule::objective_stmt => {
            let sense = if inner[0].as_str() == "minimize" {
                Sense::Minimize
            } else {
                Sense::Maximize
            };
            let mut kind = None;
            let mut e = None;
            for q in inner.into_iter().skip(1) {
                match q.as_rule() {
                    Rule::objective_kind => {
                        let k = match q.as_str() {
                            "nominal" => ObjectiveKind::Nominal,
                            "expected" => ObjectiveKind::Expected,
                            _ => ObjectiveKind::WorstCase,
                        };
                        kind = Some((k, span(file, &q)));
                    }
                    _ => e = Some(expr(file, q)),
                }
            }
            StmtKind::Objective {
                sense,
                kind,
                expr: e.expect("objective expression"),
            }
        }
        Rule::spec_stmt => {
            let es: Vec<_> = inner
                .into_iter()
                .filter(|q| matches!(q.as_rule(), Rule::expr | Rule::interval))
                .collect();
            let mut it = es.into_iter();
            let target = expr(file, it.next().expect("spec target"));
            let vary = expr(file, it.next().expect("spec variable"));
            let (lo, hi) = interval(file, it.next().expect("spec interval"));
            StmtKind::Spec {
                target,
                vary,
                lo,
                hi,
            }
        }
        Rule::calc_stmt => {
            let mut it = inner.into_iter().filter(|q| q.as_rule() == Rule::expr);
            let target = expr(file, it.next().expect("calc target"));
            let value = expr(file, it.next().expect("calc value"));
            StmtKind::Calc { target, value }
        }
        Rule::vary_stmt => {
            let mut target = None;
            let mut within = None;
            let mut exprs = Vec::new();
            for q in inner {
                match q.as_rule() {
                    Rule::expr if target.is_none() => target = Some(expr(file, q)),
                    Rule::expr => exprs.push(expr(file, q)),
                    Rule::interval => within = Some(interval(file, q)),
                    _ => {}
                }
            }
            let range = match within {
                Some((lo, hi)) => VaryRange::Within(lo, hi),
                None => {
                    let mut it = exprs.into_iter();
                    let from = it.next().expect("vary from");
                    let to = it.next().expect("vary to");
                    VaryRange::FromTo {
                        from,
                        to,
                        steps: it.next(),
                    }
                }
            };
            StmtKind::Vary {
                target: target.expect("vary target"),
                range,
            }
        }
        Rule::sample_stmt => {
            let mut it = inner.into_iter().filter(|q| q.as_rule() == Rule::expr);
            let target = expr(file, it.next().expect("sample target"));
            let dist = expr(file, it.next().expect("sample distribution"));
            StmtKind::Sample { target, dist }
        }
        Rule::case_stmt => {
            let mut name = None;
            let mut values = Vec::new();
            for q in inner {
                match q.as_rule() {
                    Rule::ident => name = Some(ident(file, q)),
                    Rule::assign_stmt => {
                        let mut it = q.into_inner();
                        let target = it.next().map(|t| postfix(file, t));
                        let value = it
                            .find(|x| x.as_rule() == Rule::expr)
                            .map(|v| expr(file, v));
                        if let (Some(t), Some(v)) = (target, value) {
                            values.push((t, v));
                        }
                    }
                    _ => {}
                }
            }
            StmtKind::Case {
                name: name.expect("case name"),
                values,
            }
        }
        Rule::report_stmt => StmtKind::Report(
            inner
                .into_iter()
                .filter(|q| q.as_rule() == Rule::expr)
                .map(|q| expr(file, q))
                .collect(),
        ),
        Rule::for_stmt => {
            let mut binders = Vec::new();
            let mut e = None;
            for q in inner {
                match q.as_rule() {
                    Rule::binder => binders.push(binder(file, q)),
                    Rule::expr => e = Some(expr(file, q)),
                    _ => {}
                }
            }
            StmtKind::Constraint {
                label: None,
                binders,
                expr: e.expect("for body"),
            }
        }
        Rule::labelled_stmt => {
            let mut label = None;
            let mut binders = Vec::new();
            let mut e = None;
            for q in inner {
                match q.as_rule() {
                    Rule::ident => label = Some(ident(file, q)),
                    Rule::dims => {
                        for d in dims(file, q) {
                            match d {
                                Dim::Binder(b) => binders.push(b),
                                // A size in a label (`c[3]: ...`) binds nothing; keep it as an
                                // anonymous binder over its range so the checker can reject it.
                                Dim::Size(ex) => binders.push(Binder {
                                    name: Ident {
                                        name: String::new(),
                                        span: ex.span,
                                    },
                                    domain: ex,
                                }),
                            }
                        }
                    }
                    Rule::expr => e = Some(expr(file, q)),
                    _ => {}
                }
            }
            StmtKind::Constraint {
                label,
                binders,
                expr: e.expect("labelled body"),
            }
        }
        Rule::assign_stmt => {
            let mut it = inner.into_iter();
            let target = postfix(file, it.next().expect("assign target"));
            let value = expr(file, it.next().expect("assign value"));
            StmtKind::Assign { target, value }
        }
        Rule::constraint_stmt => StmtKind::Constraint {
            label: None,
            binders: vec![],
            expr: expr(file, inner.remove(0)),
        },
        r => unreachable!("unexpected statement rule {r:?}"),
    };
    Stmt { kind, span: sp }
}

fn interval(file: FileId, p: Pair<Rule>) -> (Expr, Expr) {
    let mut it = p.into_inner();
    let lo = expr(file, it.next().expect("interval low"));
    let hi = expr(file, it.next().expect("interval high"));
    (lo, hi)
}

fn declarator(file: FileId, p: Pair<Rule>) -> Declarator {
    let sp = span(file, &p);
    let mut d = Declarator {
        name: Ident {
            name: String::new(),
            span: sp,
        },
        dims: vec![],
        unit: None,
        domain: None,
        value: None,
        depends: None,
        span: sp,
    };
    let mut after_in = false;
    for q in p.into_inner() {
        match q.as_rule() {
            Rule::ident => d.name = ident(file, q),
            Rule::dims => d.dims = dims(file, q),
            Rule::unit => d.unit = Some(unit(file, q)),
            Rule::kw_in => after_in = true,
            Rule::expr if after_in && d.domain.is_none() => d.domain = Some(expr(file, q)),
            Rule::expr => d.value = Some(expr(file, q)),
            Rule::depends => {
                let qs = span(file, &q);
                let mut es = Vec::new();
                let mut nothing = false;
                for r in q.into_inner() {
                    match r.as_rule() {
                        Rule::kw_nothing => nothing = true,
                        Rule::expr => es.push(expr(file, r)),
                        _ => {}
                    }
                }
                d.depends = Some(if nothing {
                    Depends::Nothing(qs)
                } else {
                    Depends::On(es)
                });
            }
            _ => {}
        }
    }
    d
}

fn mk(kind: ExprKind, span: Span) -> Expr {
    Expr { kind, span }
}

fn expr(file: FileId, p: Pair<Rule>) -> Expr {
    match p.as_rule() {
        Rule::expr => expr(file, p.into_inner().next().expect("expr")),
        Rule::comparison => {
            let sp = span(file, &p);
            let mut operands = Vec::new();
            let mut ops = Vec::new();
            for q in p.into_inner() {
                if q.as_rule() == Rule::cmp_op {
                    let op = match q.as_str() {
                        "<=" => CmpOp::Le,
                        ">=" => CmpOp::Ge,
                        "<" => CmpOp::Lt,
                        ">" => CmpOp::Gt,
                        "==" => CmpOp::Eq,
                        _ => CmpOp::Ne,
                    };
                    ops.push((op, span(file, &q)));
                } else {
                    operands.push(expr(file, q));
                }
            }
            if ops.is_empty() {
                operands.pop().expect("operand")
            } else {
                mk(ExprKind::Compare(operands, ops), sp)
            }
        }
        Rule::plus_minus => {
            let sp = span(file, &p);
            let parts: Vec<_> = p.into_inner().collect();
            match parts.len() {
                1 => expr(file, parts.into_iter().next().expect("range")),
                2 => mk(
                    ExprKind::PlusMinus(
                        None,
                        Box::new(expr(file, parts.into_iter().nth(1).expect("half"))),
                    ),
                    sp,
                ),
                _ => {
                    let mut it = parts.into_iter();
                    let c = expr(file, it.next().expect("centre"));
                    let h = expr(file, it.nth(1).expect("half"));
                    mk(ExprKind::PlusMinus(Some(Box::new(c)), Box::new(h)), sp)
                }
            }
        }
        Rule::range => {
            let sp = span(file, &p);
            let mut it = p.into_inner();
            let lo = expr(file, it.next().expect("range low"));
            match it.next() {
                None => lo,
                Some(hi) => mk(ExprKind::Range(Box::new(lo), Box::new(expr(file, hi))), sp),
            }
        }
        Rule::additive | Rule::term => {
            let mut it = p.into_inner();
            let mut acc = expr(file, it.next().expect("operand"));
            while let Some(op) = it.next() {
                let rhs = expr(file, it.next().expect("operand"));
                let op = match op.as_str() {
                    "+" => BinOp::Add,
                    "-" => BinOp::Sub,
                    "*" => BinOp::Mul,
                    "/" => BinOp::Div,
                    ".*" => BinOp::ElemMul,
                    _ => BinOp::ElemDiv,
                };
                let sp = acc.span.to(rhs.span);
                acc = mk(ExprKind::Binary(op, Box::new(acc), Box::new(rhs)), sp);
            }
            acc
        }
        Rule::unary => {
            let mut ops = Vec::new();
            let mut operand = None;
            for q in p.into_inner() {
                if q.as_rule() == Rule::neg_op {
                    ops.push((
                        if q.as_str() == "-" {
                            UnOp::Neg
                        } else {
                            UnOp::Not
                        },
                        span(file, &q),
                    ));
                } else {
                    operand = Some(expr(file, q));
                }
            }
            let mut e = operand.expect("unary operand");
            for (op, sp) in ops.into_iter().rev() {
                let s = sp.to(e.span);
                e = mk(ExprKind::Unary(op, Box::new(e)), s);
            }
            e
        }
        Rule::power => {
            let sp = span(file, &p);
            let mut it = p.into_inner();
            let base = expr(file, it.next().expect("base"));
            match it.next() {
                None => base,
                Some(ex) => mk(
                    ExprKind::Binary(BinOp::Pow, Box::new(base), Box::new(expr(file, ex))),
                    sp,
                ),
            }
        }
        Rule::postfix => postfix(file, p),
        Rule::paren => {
            let sp = span(file, &p);
            let mut e = expr(file, p.into_inner().next().expect("paren"));
            e.span = sp;
            e
        }
        Rule::quantity => {
            let sp = span(file, &p);
            let mut it = p.into_inner();
            let n = it.next().expect("number");
            // Too large a literal is infinite; one too small, which would silently be 0, is NaN.
            // The checker reports both.
            let text = n.as_str();
            let mut value: f64 = text.parse().unwrap_or(f64::INFINITY);
            let mantissa = text.split(['e', 'E']).next().unwrap_or(text);
            if value == 0.0 && mantissa.chars().any(|c| ('1'..='9').contains(&c)) {
                value = f64::NAN;
            }
            let u = it.next().map(|q| unit(file, q));
            mk(ExprKind::Number { value, unit: u }, sp)
        }
        Rule::matrix => {
            let sp = span(file, &p);
            let rows = p
                .into_inner()
                .map(|r| r.into_inner().map(|e| expr(file, e)).collect())
                .collect();
            mk(ExprKind::Matrix(rows), sp)
        }
        Rule::record => {
            let sp = span(file, &p);
            let fields = p
                .into_inner()
                .map(|f| {
                    let mut it = f.into_inner();
                    let name = ident(file, it.next().expect("field name"));
                    (name, expr(file, it.next().expect("field value")))
                })
                .collect();
            mk(ExprKind::Record(fields), sp)
        }
        Rule::boolean => {
            let sp = span(file, &p);
            mk(ExprKind::Bool(p.as_str() == "true"), sp)
        }
        Rule::string => {
            let sp = span(file, &p);
            let s = p
                .into_inner()
                .next()
                .map_or(String::new(), |s| s.as_str().to_string());
            mk(ExprKind::Str(s), sp)
        }
        Rule::ident => {
            let id = ident(file, p);
            let sp = id.span;
            mk(ExprKind::Name(id), sp)
        }
        r => unreachable!("unexpected expression rule {r:?}"),
    }
}

fn postfix(file: FileId, p: Pair<Rule>) -> Expr {
    let mut it = p.into_inner();
    let mut e = expr(file, it.next().expect("primary"));
    for q in it {
        let qs = span(file, &q);
        let sp = e.span.to(qs);
        e = match q.as_rule() {
            Rule::call_args => {
                let args = q
                    .into_inner()
                    .map(|a| {
                        let asp = span(file, &a);
                        let mut name = None;
                        let mut value = None;
                        for r in a.into_inner() {
                            match r.as_rule() {
                                Rule::arg_name => name = Some(ident(file, r)),
                                Rule::binder => value = Some(ArgValue::Binder(binder(file, r))),
                                _ => value = Some(ArgValue::Expr(expr(file, r))),
                            }
                        }
                        Arg {
                            name,
                            value: value.expect("argument value"),
                            span: asp,
                        }
                    })
                    .collect();
                mk(
                    ExprKind::Call {
                        callee: Box::new(e),
                        args,
                    },
                    sp,
                )
            }
            Rule::index_args => {
                let indices = q.into_inner().map(|r| expr(file, r)).collect();
                mk(
                    ExprKind::Index {
                        base: Box::new(e),
                        indices,
                    },
                    sp,
                )
            }
            Rule::field => {
                let name = ident(file, q.into_inner().next().expect("field"));
                mk(
                    ExprKind::Field {
                        base: Box::new(e),
                        name,
                    },
                    sp,
                )
            }
            _ => mk(ExprKind::Transpose(Box::new(e)), sp),
        };
    }
    e
}

fn unit(file: FileId, p: Pair<Rule>) -> UnitExpr {
    let sp = span(file, &p);
    let mut factors = Vec::new();
    unit_seq(file, p, 1, 1, &mut factors);
    UnitExpr { factors, span: sp }
}

/// Flattens a unit or unit group, multiplying every exponent by `sign * num/den`.
fn unit_seq(file: FileId, p: Pair<Rule>, num: i32, den: i32, out: &mut Vec<UnitFactor>) {
    let mut sign = 1;
    for q in p.into_inner() {
        match q.as_rule() {
            Rule::unit_mul_op | Rule::unit_group_op => {
                sign = if q.as_str().trim() == "/" { -1 } else { 1 }
            }
            Rule::unit_factor => unit_factor(file, q, sign * num, den, out),
            _ => {}
        }
    }
}

fn unit_factor(file: FileId, p: Pair<Rule>, num: i32, den: i32, out: &mut Vec<UnitFactor>) {
    let sp = span(file, &p);
    let mut it = p.into_inner();
    let base = it.next().expect("unit base");
    let (en, ed) = match it.next() {
        None => (1, 1),
        Some(ex) => {
            let x = ex.into_inner().next().expect("exponent");
            match x.as_rule() {
                Rule::unit_ratio => {
                    let mut r = x.into_inner();
                    let a = r
                        .next()
                        .map_or(1, |v| v.as_str().parse().unwrap_or(i32::MAX));
                    let b = r
                        .next()
                        .map_or(1, |v| v.as_str().parse().unwrap_or(i32::MAX));
                    (a, b)
                }
                _ => (x.as_str().parse().unwrap_or(i32::MAX), 1),
            }
        }
    };
    let (n, d) = (num.saturating_mul(en), den.saturating_mul(ed));
    match base.as_rule() {
        Rule::unit_group => unit_seq(file, base, n, d, out),
        _ => out.push(UnitFactor {
            symbol: base.as_str().to_string(),
            num: n,
            den: d,
            span: sp,
        }),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_declaration_keyword_parses_as_its_kind() {
        for k in DeclKind::ALL {
            let text = format!("{} x {{\n}}\n", k.word());
            let m = parse(0, &text).unwrap_or_else(|e| panic!("`{}`: {e:?}", k.word()));
            match &m.items[0].kind {
                ItemKind::Decl(d) => assert_eq!(d.kind, k),
                other => panic!("`{}` parsed as {other:?}", k.word()),
            }
            assert_eq!(DeclKind::from_word(k.word()), Some(k));
        }
        assert_eq!(DeclKind::from_word("studies"), None);
    }

    #[test]
    fn every_item_keyword_of_the_grammar_has_a_declaration_kind() {
        let grammar = include_str!("../../grammar/aro.pest");
        let start = grammar.find("\nitem_kind").expect("an item_kind rule");
        let rule = grammar[start..].split('}').next().unwrap_or_default();
        let words: Vec<&str> = rule
            .split(|c: char| !(c.is_alphanumeric() || c == '_'))
            .filter_map(|w| w.strip_prefix("kw_"))
            .collect();
        assert_eq!(
            words.len(),
            DeclKind::ALL.len(),
            "item kinds in the grammar: {words:?}"
        );
        for w in words {
            assert!(DeclKind::from_word(w).is_some(), "`{w}` has no DeclKind");
        }
    }
}
