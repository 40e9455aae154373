//! Rules on operands beyond shape and dimension: absolute temperatures in products and, in a
//! robust problem, what stays affine in decisions and uncertain parameters.

use super::{Sym, Val};
use crate::check::value::{self, Value};
use crate::check::Checker;
use crate::error::{codes, Error};
use crate::ir;
use crate::syntax::ast::{BinOp, Expr, ExprKind, Span, UnOp};

impl Checker<'_> {
    /// The rule for absolute temperatures in products (ARCHITECTURE.md, "Absolute temperature
    /// in products"): one written on an offset scale (`degC`, `degF`) cannot be a factor, a
    /// dividend, a divisor or a base, as its value counts from absolute zero (`10 degC` is
    /// 283.15 K); any other absolute temperature multiplied by a quantity per kelvin, where the
    /// temperature cancels (`m * cp * T`), is a warning. `None` after an error.
    pub(super) fn temperature_in_product(
        &mut self,
        op: BinOp,
        (a, va): (&Expr, &Val),
        (b, vb): (&Expr, &Val),
        locals: &[String],
    ) -> Option<()> {
        let product = matches!(op, BinOp::Mul | BinOp::ElemMul);
        if !product && !matches!(op, BinOp::Div | BinOp::ElemDiv | BinOp::Pow) {
            return Some(());
        }
        let absolute = |v: &Val| match v {
            Val::C(Value::Num(n)) => n.absolute,
            Val::S(s) => s.ty.absolute,
            _ => false,
        };
        let dim = |v: &Val| match v {
            Val::C(Value::Num(n)) => Some(n.dim),
            Val::S(s) => Some(s.ty.dim),
            _ => None,
        };
        let operands = [(a, va, vb), (b, vb, va)];
        for (k, (x, vx, _)) in operands.iter().enumerate() {
            if op == BinOp::Pow && k == 1 || !absolute(vx) {
                continue;
            }
            if let Some((at, unit)) = self.offset_scale(x, 0, locals) {
                let role = match (op, k) {
                    (BinOp::Pow, _) => "raised to a power",
                    (BinOp::Div | BinOp::ElemDiv, 0) => "divided",
                    (BinOp::Div | BinOp::ElemDiv, _) => "a divisor",
                    _ => "multiplied",
                };
                let mut err = Error::new(
                    codes::TEMPERATURE,
                    format!(
                        "an absolute temperature on the `{unit}` scale cannot be {role}"
                    ),
                    x.span,
                )
                .label(match vx {
                    Val::C(Value::Num(n)) if n.m.data.len() == 1 => format!(
                        "this is {} K, counted from absolute zero",
                        value::fmt_num(n.m.data[0])
                    ),
                    _ => "counted from absolute zero".into(),
                })
                .help(format!(
                    "for a difference write `10 delta_{unit}`; where the formula needs the absolute temperature, write it in `K`"
                ));
                if at.start < x.span.start || at.end > x.span.end {
                    err = err.secondary(at, format!("written in `{unit}` here"));
                }
                self.error(err);
                return None;
            }
        }
        if product {
            for (x, vx, vy) in operands {
                let per_kelvin = dim(vy).is_some_and(|d| d.0[3].num < 0);
                if absolute(vx) && per_kelvin && !absolute(vy) && self.in_divisor == 0 {
                    self.warn(
                        Error::warning(
                            codes::TEMPERATURE_PRODUCT,
                            "an absolute temperature multiplied by a quantity per kelvin",
                            x.span,
                        )
                        .label("an absolute temperature: its value counts from 0 K")
                        .note("a sensible heat needs a difference, `m * cp * (T - T_ref)`")
                        .help("for a difference write `(T - T_ref)` or `10 delta_K`; where the absolute temperature is meant (`p V = n R T`), write its difference from absolute zero, `(T - 0 K)`"),
                    );
                    break;
                }
            }
        }
        Some(())
    }

    /// In a problem, a product, quotient or power that the robust counterpart cannot take:
    /// two factors that both depend on uncertain parameters (an uncertain parameter or a
    /// decision rule: quadratic in them), two that both depend on decisions (bilinear), a
    /// divisor or a power base that depends on either. An uncertain parameter times a
    /// here-and-now decision is affine in the parameters and is accepted. `None` after an
    /// error.
    pub(super) fn affine_in_problem(
        &mut self,
        op: BinOp,
        (a, va): (&Expr, &Val),
        (b, vb): (&Expr, &Val),
        span: Span,
    ) -> Option<()> {
        let Some(kinds) = &self.problem_kinds else {
            return Some(());
        };
        // (decision names, uncertain names, rule names) an operand depends on.
        let deps = |v: &Val| -> (Vec<String>, Vec<String>, Vec<String>) {
            let mut out = (vec![], vec![], vec![]);
            if let Val::S(s) = v {
                let mut ids = s.e.vars();
                ids.sort_unstable();
                ids.dedup();
                for id in ids {
                    let Some((name, dec, unc)) = kinds.get(id) else {
                        continue;
                    };
                    let name = format!("`{name}`");
                    match (dec, unc) {
                        (true, true) => out.2.push(name),
                        (true, false) => out.0.push(name),
                        (false, true) => out.1.push(name),
                        (false, false) => {}
                    }
                }
            }
            out
        };
        let describe = |d: &(Vec<String>, Vec<String>, Vec<String>)| -> String {
            let mut parts = Vec::new();
            if !d.2.is_empty() {
                parts.push(format!("the decision rule {}", d.2.join(", ")));
            }
            if !d.1.is_empty() {
                parts.push(format!("the uncertain {}", d.1.join(", ")));
            }
            if !d.0.is_empty() {
                parts.push(format!("the decision {}", d.0.join(", ")));
            }
            format!("depends on {}", parts.join(" and "))
        };
        let (da, db) = (deps(va), deps(vb));
        let varies = |d: &(Vec<String>, Vec<String>, Vec<String>)| {
            !(d.0.is_empty() && d.1.is_empty() && d.2.is_empty())
        };
        let uncertain =
            |d: &(Vec<String>, Vec<String>, Vec<String>)| !(d.1.is_empty() && d.2.is_empty());
        let decision =
            |d: &(Vec<String>, Vec<String>, Vec<String>)| !(d.0.is_empty() && d.2.is_empty());
        let err = match op {
            BinOp::Mul | BinOp::ElemMul if varies(&da) && varies(&db) => {
                if uncertain(&da) && uncertain(&db) {
                    Some(
                        Error::new(
                            codes::NOT_AFFINE,
                            crate::base::messages::QUADRATIC_IN_UNCERTAIN,
                            span,
                        )
                        .label("not affine in the uncertain parameters")
                        .secondary(a.span, describe(&da))
                        .secondary(b.span, describe(&db))
                        .help("an uncertain parameter may multiply a here-and-now decision (`var`) or a constant, not a decision rule or another uncertain parameter; declare the variable with `var`, or let the rule depend on fewer parameters"),
                    )
                } else if decision(&da) && decision(&db) {
                    Some(
                        Error::new(
                            codes::NOT_AFFINE,
                            crate::base::messages::BILINEAR_IN_DECISIONS,
                            span,
                        )
                        .label("a product of decisions")
                        .secondary(a.span, describe(&da))
                        .secondary(b.span, describe(&db)),
                    )
                } else {
                    None
                }
            }
            BinOp::Div | BinOp::ElemDiv if varies(&db) => Some(
                Error::new(
                    codes::NOT_AFFINE,
                    "division by an expression that depends on decisions or uncertain parameters is not affine",
                    span,
                )
                .label("not affine")
                .secondary(b.span, describe(&db)),
            ),
            // Powers are left to the lowering: a nominal objective may square its terms.
            _ => None,
        };
        match err {
            Some(e) => {
                self.error(e);
                None
            }
            None => Some(()),
        }
    }

    /// In a problem, a function other than `sum` and `transpose` of an expression that depends
    /// on decisions or uncertain parameters is not affine. `None` after an error.
    pub(super) fn affine_call(&mut self, v: &Val, span: Span) -> Option<()> {
        let (
            Some(_),
            Val::S(Sym {
                e: ir::Expr::Call { func, args },
                ..
            }),
        ) = (&self.problem_kinds, v)
        else {
            return Some(());
        };
        if matches!(func, ir::Func::Sum | ir::Func::Transpose)
            || args.iter().all(|a| a.vars().is_empty())
        {
            return Some(());
        }
        self.error(
            Error::new(
                codes::NOT_AFFINE,
                format!(
                    "`{}` of an expression that depends on decisions or uncertain parameters is not affine",
                    func.name()
                ),
                span,
            )
            .label("not affine")
            .help("a robust problem takes affine expressions; write a bound with an extra variable (`t >= x` and `t >= -x` for `abs(x)`)"),
        );
        None
    }

    /// Where an operand's value was written on an offset temperature scale: a number in
    /// `degC` or `degF`, its negation, an element of such a matrix, or a constant declared so.
    fn offset_scale(
        &self,
        e: &Expr,
        depth: usize,
        locals: &[String],
    ) -> Option<(Span, &'static str)> {
        let scale = |u: &crate::syntax::ast::UnitExpr| -> Option<(Span, &'static str)> {
            match u.factors.as_slice() {
                [f] if f.num == 1 && f.den == 1 && (f.symbol == "degC" || f.symbol == "degF") => {
                    Some((f.span, if f.symbol == "degC" { "degC" } else { "degF" }))
                }
                _ => None,
            }
        };
        if depth > 16 {
            return None;
        }
        match &e.kind {
            ExprKind::Number { unit: Some(u), .. } => scale(u),
            ExprKind::Unary(UnOp::Neg, x) => self.offset_scale(x, depth + 1, locals),
            ExprKind::Index { base, .. } => self.offset_scale(base, depth + 1, locals),
            ExprKind::Matrix(rows) => rows
                .iter()
                .flatten()
                .find_map(|x| self.offset_scale(x, depth + 1, locals)),
            // A local of the block (a variable, a loop index) is not the global constant of
            // its name; a constant's or parameter's own value is read without them.
            ExprKind::Name(id) if locals.contains(&id.name) => None,
            ExprKind::Name(id) => match self.globals.get(&id.name) {
                Some(crate::check::Global::Const { unit, value, .. }) => unit
                    .and_then(scale)
                    .or_else(|| self.offset_scale(value, depth + 1, &[])),
                _ => None,
            },
            _ => None,
        }
    }
}
