//! Expressions and units: pest pairs into [`Expr`] and [`UnitExpr`] trees.

use super::{binder, ident, span, Rule};
use crate::syntax::ast::*;
use pest::iterators::Pair;

fn mk(kind: ExprKind, span: Span) -> Expr {
    Expr { kind, span }
}

/// An expression, by its rule.
pub(super) fn expr(file: FileId, p: Pair<Rule>) -> Expr {
    match p.as_rule() {
        Rule::expr => expr(file, p.into_inner().next().expect("expr")),
        Rule::comparison => comparison(file, p),
        Rule::plus_minus => plus_minus(file, p),
        Rule::range => {
            let sp = span(file, &p);
            let mut it = p.into_inner();
            let lo = expr(file, it.next().expect("range low"));
            match it.next() {
                None => lo,
                Some(hi) => mk(ExprKind::Range(Box::new(lo), Box::new(expr(file, hi))), sp),
            }
        }
        Rule::additive | Rule::term => binary_chain(file, p),
        Rule::unary => unary(file, p),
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
        Rule::quantity => quantity(file, p),
        Rule::matrix => {
            let sp = span(file, &p);
            let rows = p
                .into_inner()
                .map(|r| r.into_inner().map(|e| expr(file, e)).collect())
                .collect();
            mk(ExprKind::Matrix(rows), sp)
        }
        Rule::record => record(file, p),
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

/// A comparison chain such as `a <= b < c`; a single operand is itself.
fn comparison(file: FileId, p: Pair<Rule>) -> Expr {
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

/// `c +- h` or `+- h`; a single operand is itself.
fn plus_minus(file: FileId, p: Pair<Rule>) -> Expr {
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

/// A left-associative chain of `+ -` or `* / .* ./` operators.
fn binary_chain(file: FileId, p: Pair<Rule>) -> Expr {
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

/// An operand under prefix `-` or `!` operators.
fn unary(file: FileId, p: Pair<Rule>) -> Expr {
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

/// A number with an optional unit.
fn quantity(file: FileId, p: Pair<Rule>) -> Expr {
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

/// A record `{ name: value, ... }`.
fn record(file: FileId, p: Pair<Rule>) -> Expr {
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

pub(super) fn postfix(file: FileId, p: Pair<Rule>) -> Expr {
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

pub(super) fn unit(file: FileId, p: Pair<Rule>) -> UnitExpr {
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
