//! The distributions a study samples from.

use crate::check::{Checker, Signature};
use crate::error::{codes, Error};
use crate::ir::Distribution;
use crate::syntax::ast::{Arg, Expr, ExprKind, Ident};
use crate::units::Dim;

const NORMAL: Signature = &[
    ("mean", true),
    ("sd", false),
    ("rsd", false),
    ("min", false),
    ("max", false),
];
const UNIFORM: Signature = &[("lo", true), ("hi", true)];
const TRIANGULAR: Signature = &[("lo", true), ("mode", true), ("hi", true)];
const DISTRIBUTIONS: [&str; 4] = ["normal", "lognormal", "uniform", "triangular"];

pub(super) fn distribution(
    c: &mut Checker,
    e: &Expr,
    want: &Dim,
    absolute: bool,
) -> Option<Distribution> {
    let ExprKind::Call { callee, args } = &e.kind else {
        c.error(
            Error::new(
                codes::CONSTRUCTOR_EXPECTED,
                "expected a distribution: `normal(...)`, `lognormal(...)`, `uniform(...)` or `triangular(...)`",
                e.span,
            )
            .label("not a distribution"),
        );
        return None;
    };
    let ExprKind::Name(f) = &callee.kind else {
        return None;
    };
    let q = |c: &mut Checker, x: Option<&Expr>, what: &str| {
        x.and_then(|x| c.scalar_of(x, what, want, absolute))
    };
    match f.name.as_str() {
        name @ ("normal" | "lognormal") => {
            normal(c, f, args, e, name == "lognormal", want, absolute)
        }
        "uniform" => {
            let b = c.bind(f, args, UNIFORM, e.span)?;
            let lo = q(c, b.get("lo"), "`lo`")?;
            let hi = q(c, b.get("hi"), "`hi`")?;
            if lo > hi {
                c.error(
                    Error::new(codes::NOT_INCREASING, "`lo` is above `hi`", e.span)
                        .label("empty range"),
                );
                return None;
            }
            Some(Distribution::Uniform { lo, hi })
        }
        "triangular" => {
            let b = c.bind(f, args, TRIANGULAR, e.span)?;
            let lo = q(c, b.get("lo"), "`lo`")?;
            let mode = q(c, b.get("mode"), "`mode`")?;
            let hi = q(c, b.get("hi"), "`hi`")?;
            if !(lo <= mode && mode <= hi) {
                c.error(
                    Error::new(
                        codes::NOT_INCREASING,
                        "a triangular distribution needs lo <= mode <= hi",
                        e.span,
                    )
                    .label("out of order"),
                );
                return None;
            }
            Some(Distribution::Triangular { lo, mode, hi })
        }
        other => {
            let hint = crate::base::suggest::closest(other, DISTRIBUTIONS)
                .map(|s| format!("did you mean `{s}`?"));
            c.error(
                Error::new(
                    codes::UNKNOWN_CONSTRUCTOR,
                    format!("`{other}` is not a distribution"),
                    f.span,
                )
                .label("unknown distribution")
                .help_opt(hint),
            );
            None
        }
    }
}

/// A `normal(...)` or `lognormal(...)`: its mean, its spread (`sd` or `rsd`) and its
/// truncation (`min`, `max`; at zero by default for a positive mean).
fn normal(
    c: &mut Checker,
    f: &Ident,
    args: &[Arg],
    e: &Expr,
    lognormal: bool,
    want: &Dim,
    absolute: bool,
) -> Option<Distribution> {
    let name = if lognormal { "lognormal" } else { "normal" };
    let q = |c: &mut Checker, x: Option<&Expr>, what: &str| {
        x.and_then(|x| c.scalar_of(x, what, want, absolute))
    };
    let b = c.bind(f, args, NORMAL, e.span)?;
    let mean = q(c, b.get("mean"), "the mean")?;
    let sd = match (b.get("sd"), b.get("rsd")) {
        (Some(s), None) => c.scalar_of(s, "the standard deviation", want, false)?,
        (None, Some(r)) => {
            c.scalar_of(r, "the relative standard deviation", &Dim::NONE, false)? * mean.abs()
        }
        _ => {
            c.error(
                Error::new(
                    codes::ONE_OF,
                    format!("`{name}` needs exactly one of `sd` and `rsd`"),
                    e.span,
                )
                .label("give the spread one way"),
            );
            return None;
        }
    };
    if sd < 0.0 {
        c.error(
            Error::new(
                codes::NEGATIVE,
                "a standard deviation must not be negative",
                e.span,
            )
            .label(format!("sd = {sd}")),
        );
        return None;
    }
    // A positive mean means a quantity that cannot change sign (a price, a flow, an
    // activity, an absolute temperature): its normal is truncated at zero unless the
    // model gives `min`.
    let lognormal = name == "lognormal";
    let default_min = if lognormal || mean > 0.0 {
        0.0
    } else {
        f64::NEG_INFINITY
    };
    let min = match b.get("min") {
        Some(x) => c.scalar_of(x, "`min`", want, absolute)?,
        None => default_min,
    };
    let max = match b.get("max") {
        Some(x) => c.scalar_of(x, "`max`", want, absolute)?,
        None => f64::INFINITY,
    };
    if lognormal && mean <= 0.0 {
        c.error(
            Error::new(
                codes::DISTRIBUTION_VALUE,
                "a lognormal needs a positive mean",
                e.span,
            )
            .label(format!("mean = {mean}"))
            .help("a quantity that can be zero or negative is `normal`"),
        );
        return None;
    }
    if min >= max || (sd > 0.0 && !(min < mean + 8.0 * sd && max > mean - 8.0 * sd)) {
        c.error(
            Error::new(
                codes::DISTRIBUTION_VALUE,
                "the truncation leaves no probability",
                e.span,
            )
            .label(format!(
                "[{min}, {max}] in SI units, against mean {mean} and sd {sd}"
            ))
            .note("`min` and `max` bound the samples; they must overlap the distribution"),
        );
        return None;
    }
    Some(if lognormal {
        Distribution::Lognormal { mean, sd, min, max }
    } else {
        Distribution::Normal { mean, sd, min, max }
    })
}
