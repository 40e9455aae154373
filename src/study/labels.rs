//! A study's expressions as text (its quantities by name) and the units they are shown in.

use super::{describe, Runner};
use crate::ir::{self, StatKind};

/// An expression of the study as text, its quantities by name (constants in SI units).
pub fn label(study: &ir::Study, e: &ir::Expr) -> String {
    let out = fmt_expr(study, e);
    // An outer pair of brackets says nothing.
    if out.starts_with('(') && out.ends_with(')') && balanced(&out[1..out.len() - 1]) {
        out[1..out.len() - 1].to_string()
    } else {
        out
    }
}

fn fmt_expr(study: &ir::Study, e: &ir::Expr) -> String {
    use ir::Expr as E;
    let f = |x: &E| fmt_expr(study, x);
    match e {
        E::Const { value } if value.is_scalar() => crate::base::fmt::fmt_number(value.data[0]),
        E::Var { var } => match study.statistics.iter().find(|s| s.slot == *var) {
            Some(s) => match (s.kind, &s.expr) {
                (StatKind::Quantile | StatKind::Cvar, x) => {
                    format!("{}({}, {})", s.kind.name(), label(study, x), s.p)
                }
                (StatKind::Prob, E::Sub { lhs, rhs }) => {
                    format!("prob({} > {})", label(study, lhs), label(study, rhs))
                }
                (StatKind::Prob, x) => format!("prob({} > 0)", label(study, x)),
                (k, x) => format!("{}({})", k.name(), label(study, x)),
            },
            None => study
                .quantities
                .get(*var)
                .map_or_else(|| format!("#{var}"), describe),
        },
        E::Neg { arg } => format!("-{}", f(arg)),
        E::Add { lhs, rhs } => format!("({} + {})", f(lhs), f(rhs)),
        E::Sub { lhs, rhs } => format!("({} - {})", f(lhs), f(rhs)),
        E::Mul { lhs, rhs } => format!("({} * {})", f(lhs), f(rhs)),
        E::Div { lhs, rhs } => format!("({} / {})", f(lhs), f(rhs)),
        E::Pow { base, exp } => format!("({} ^ {})", f(base), crate::base::fmt::fmt_number(*exp)),
        E::Call { func, args } => {
            let a: Vec<String> = args.iter().map(f).collect();
            format!("{func}({})", a.join(", "))
        }
        other @ E::Const { .. }
        | other @ E::Elem { .. }
        | other @ E::ConstElem { .. }
        | other @ E::Binder { .. }
        | other @ E::ElemMul { .. }
        | other @ E::ElemDiv { .. }
        | other @ E::Sum { .. } => other.to_string(),
    }
}

fn balanced(s: &str) -> bool {
    let mut depth = 0i32;
    for ch in s.chars() {
        match ch {
            '(' => depth += 1,
            ')' => depth -= 1,
            _ => {}
        }
        if depth < 0 {
            return false;
        }
    }
    depth == 0
}

/// The unit an expression is shown in: that of an output the flowsheet shows in a unit
/// (`table.profit = USD/day`), of a statistic of one (a standard deviation without the unit's
/// offset), or of sums, differences and multiples of those (`mean(profit) - 2 * std(profit)`);
/// none for anything else, which is shown in SI. `dim` is the expression's dimension: a unit
/// is used only for a quantity of its dimension (`365 day * mean(profit)` is not one of
/// USD/day).
pub(super) fn unit_of(
    runner: &Runner,
    e: &ir::Expr,
    dim: Option<ir::Dimension>,
) -> Option<ir::DisplayUnit> {
    let (u, d) = unit_and_dim(runner, e)?;
    (Some(d) == dim).then_some(u)
}

/// The unit of an output, or of a statistic of an output, read directly (a constraint's left
/// side, whose dimension the study does not keep).
pub(super) fn plain_unit(runner: &Runner, e: &ir::Expr) -> Option<ir::DisplayUnit> {
    let ir::Expr::Var { var } = e else {
        return None;
    };
    let inner = match runner.study.statistics.iter().find(|s| s.slot == *var) {
        Some(s) => &s.expr,
        None => e,
    };
    match inner {
        ir::Expr::Var { .. } => unit_and_dim(runner, e).map(|(u, _)| u),
        ir::Expr::Const { .. }
        | ir::Expr::Elem { .. }
        | ir::Expr::ConstElem { .. }
        | ir::Expr::Binder { .. }
        | ir::Expr::Neg { .. }
        | ir::Expr::Add { .. }
        | ir::Expr::Sub { .. }
        | ir::Expr::Mul { .. }
        | ir::Expr::Div { .. }
        | ir::Expr::ElemMul { .. }
        | ir::Expr::ElemDiv { .. }
        | ir::Expr::Pow { .. }
        | ir::Expr::Call { .. }
        | ir::Expr::Sum { .. } => None,
    }
}

fn unit_and_dim(runner: &Runner, e: &ir::Expr) -> Option<(ir::DisplayUnit, ir::Dimension)> {
    let no_offset = |(u, d): (ir::DisplayUnit, ir::Dimension)| (u.offset == 0.0).then_some((u, d));
    match e {
        ir::Expr::Add { lhs, rhs } | ir::Expr::Sub { lhs, rhs } => {
            let (a, b) = (unit_and_dim(runner, lhs)?, unit_and_dim(runner, rhs)?);
            return (a == b).then_some(a).and_then(no_offset);
        }
        ir::Expr::Mul { lhs, rhs } => {
            return match (&**lhs, &**rhs) {
                (ir::Expr::Const { value }, x) | (x, ir::Expr::Const { value })
                    if value.is_scalar() =>
                {
                    unit_and_dim(runner, x).and_then(no_offset)
                }
                _ => None,
            };
        }
        ir::Expr::Neg { arg } => return unit_and_dim(runner, arg).and_then(no_offset),
        ir::Expr::Const { .. }
        | ir::Expr::Var { .. }
        | ir::Expr::Elem { .. }
        | ir::Expr::ConstElem { .. }
        | ir::Expr::Binder { .. }
        | ir::Expr::Div { .. }
        | ir::Expr::ElemMul { .. }
        | ir::Expr::ElemDiv { .. }
        | ir::Expr::Pow { .. }
        | ir::Expr::Call { .. }
        | ir::Expr::Sum { .. } => {}
    }
    let ir::Expr::Var { var } = e else {
        return None;
    };
    let st = runner.study;
    if let Some(s) = st.statistics.iter().find(|s| s.slot == *var) {
        let (u, d) = unit_and_dim(runner, &s.expr)?;
        return match s.kind {
            StatKind::Mean | StatKind::Quantile | StatKind::Cvar => Some((u, d)),
            StatKind::Std => Some((ir::DisplayUnit { offset: 0.0, ..u }, d)),
            StatKind::Prob => None,
        };
    }
    let ir::Quantity::Output { name, .. } = st.quantities.get(*var)? else {
        return None;
    };
    let t = runner
        .fs
        .table
        .iter()
        .find(|t| t.output && &t.column == name)?;
    Some((
        ir::DisplayUnit {
            unit: t.unit.clone(),
            scale: t.scale,
            offset: t.offset,
        },
        t.dim?,
    ))
}

pub(super) fn names(runner: &Runner) -> (Vec<String>, Vec<String>, Option<String>) {
    let study = runner.study;
    let rep = study.report.iter().map(|e| label(study, e)).collect();
    // A limit on a quantity shown in a unit is written in that unit.
    let con = study
        .constraints
        .iter()
        .map(|(l, r)| match (plain_unit(runner, l), r) {
            (Some(u), ir::Expr::Const { value }) if value.is_scalar() => format!(
                "{} <= {} {}",
                label(study, l),
                crate::base::fmt::fmt_number((value.data[0] - u.offset) / u.scale),
                u.unit
            ),
            _ => format!("{} <= {}", label(study, l), label(study, r)),
        })
        .collect();
    let obj = study.objective.as_ref().map(|(s, e)| {
        let sense = if *s == crate::base::Sense::Maximize {
            "maximize"
        } else {
            "minimize"
        };
        format!("{sense} {}", label(study, e))
    });
    (rep, con, obj)
}
