//! The pest binding: the only code that sees pest. Turns source text into a [`Module`] or a
//! [`SyntaxError`] that says in words what was expected.

mod error;
mod expr;
mod scan;

use super::ast::*;
use expr::{expr, postfix, unit};
use pest::iterators::Pair;
use pest::Parser as _;

pub use error::{SyntaxError, SyntaxErrorKind};

#[derive(pest_derive::Parser)]
#[grammar = "../grammar/aro.pest"]
struct AroParser;

/// Bracket nesting deeper than this is refused before parsing, so that no input can exhaust the
/// stack of the recursive-descent parser or of the checker that walks its tree.
pub const MAX_NESTING: usize = 96;

/// At most this many operands in one chain such as `a + b - c + ...`.
pub const MAX_CHAIN: usize = 512;

/// Parses one source file.
pub fn parse(file: FileId, source: &str) -> Result<Module, Box<SyntaxError>> {
    if let Some(err) = scan::check_nesting(file, source) {
        return Err(Box::new(err));
    }
    if let Some(err) = scan::check_ascii(file, source) {
        return Err(Box::new(err));
    }
    let mut pairs = AroParser::parse(Rule::file, source)
        .map_err(|e| Box::new(error::to_syntax_error(file, source, e)))?;
    let file_pair = pairs.next().expect("the file rule always yields one pair");
    if let Some(err) = scan::check_chains(file, &file_pair) {
        return Err(Box::new(err));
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

/// One statement, by its rule.
fn stmt(file: FileId, p: Pair<Rule>) -> Stmt {
    let sp = span(file, &p);
    let rule = p.as_rule();
    let mut inner: Vec<Pair<Rule>> = p.into_inner().collect();
    let kind = match rule {
        Rule::declare_stmt => declare_stmt(file, inner),
        Rule::objective_stmt => objective_stmt(file, inner),
        Rule::spec_stmt => spec_stmt(file, inner),
        Rule::calc_stmt => {
            let mut it = inner.into_iter().filter(|q| q.as_rule() == Rule::expr);
            let target = expr(file, it.next().expect("calc target"));
            let value = expr(file, it.next().expect("calc value"));
            StmtKind::Calc { target, value }
        }
        Rule::vary_stmt => vary_stmt(file, inner),
        Rule::sample_stmt => {
            let mut it = inner.into_iter().filter(|q| q.as_rule() == Rule::expr);
            let target = expr(file, it.next().expect("sample target"));
            let dist = expr(file, it.next().expect("sample distribution"));
            StmtKind::Sample { target, dist }
        }
        Rule::case_stmt => case_stmt(file, inner),
        Rule::report_stmt => StmtKind::Report(
            inner
                .into_iter()
                .filter(|q| q.as_rule() == Rule::expr)
                .map(|q| expr(file, q))
                .collect(),
        ),
        Rule::for_stmt => for_stmt(file, inner),
        Rule::labelled_stmt => labelled_stmt(file, inner),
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

/// A declaration statement such as `state x[2]` or `param k = 1`.
fn declare_stmt(file: FileId, mut inner: Vec<Pair<Rule>>) -> StmtKind {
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

/// An objective: its sense, its kind if written, and its expression.
fn objective_stmt(file: FileId, inner: Vec<Pair<Rule>>) -> StmtKind {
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

/// A design specification: a target met by varying a variable within an interval.
fn spec_stmt(file: FileId, inner: Vec<Pair<Rule>>) -> StmtKind {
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

/// A study input varied within an interval or from one value to another.
fn vary_stmt(file: FileId, inner: Vec<Pair<Rule>>) -> StmtKind {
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

/// A named case: assignments of values to inputs.
fn case_stmt(file: FileId, inner: Vec<Pair<Rule>>) -> StmtKind {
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

/// A constraint under binders (`for t in 1..T: ...`).
fn for_stmt(file: FileId, inner: Vec<Pair<Rule>>) -> StmtKind {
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

/// A labelled constraint, perhaps under binders in its label (`c[t in 1..T]: ...`).
fn labelled_stmt(file: FileId, inner: Vec<Pair<Rule>>) -> StmtKind {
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
        let grammar = include_str!("../../../grammar/aro.pest");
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
