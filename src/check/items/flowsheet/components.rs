//! Components: their molar mass, formation enthalpies and the ranges of their heat-capacity
//! data.

use super::{block_of, dim, J_PER_MOL, KG_PER_MOL};
use crate::base::fmt::fmt_number;
use crate::check::{Checker, Signature};
use crate::error::{codes, Error};
use crate::ir::{Component, ThermoForm, ThermoRange};
use crate::syntax::ast::{Decl, Expr, ExprKind, StmtKind};
use crate::units::Dim;

const GAS_RANGE: Signature = &[("from", true), ("to", true), ("coeffs", true)];

/// One `shomate(from:, to:, coeffs: [A..H])` or `nasa7(from:, to:, coeffs: [a1..a7])` range.
fn gas_range(c: &mut Checker, call: &Expr) -> Option<ThermoRange> {
    const EXPECTED: &str = "expected `shomate(from: ..., to: ..., coeffs: [A, B, C, D, E, F, G, H])` or `nasa7(from: ..., to: ..., coeffs: [a1, ..., a7])`";
    let ExprKind::Call { callee, args } = &call.kind else {
        c.error(
            Error::new(codes::CONSTRUCTOR_EXPECTED, EXPECTED, call.span)
                .label("not an ideal-gas range"),
        );
        return None;
    };
    let ExprKind::Name(f) = &callee.kind else {
        c.error(
            Error::new(codes::CONSTRUCTOR_EXPECTED, EXPECTED, call.span)
                .label("not an ideal-gas range"),
        );
        return None;
    };
    let (form, n) = match f.name.as_str() {
        "shomate" => (ThermoForm::Shomate, 8),
        "nasa7" => (ThermoForm::Nasa7, 7),
        other => {
            c.error(
                Error::new(
                    codes::UNKNOWN_CONSTRUCTOR,
                    format!("expected `shomate(...)` or `nasa7(...)`, found `{other}`"),
                    f.span,
                )
                .label("not an ideal-gas range"),
            );
            return None;
        }
    };
    let b = c.bind(f, args, GAS_RANGE, call.span)?;
    let t0 = b
        .get("from")
        .and_then(|e| c.scalar_of(e, "`from`", &Dim::base(3), true));
    let t1 = b
        .get("to")
        .and_then(|e| c.scalar_of(e, "`to`", &Dim::base(3), true));
    let what = match form {
        ThermoForm::Shomate => "the Shomate coefficients",
        ThermoForm::Nasa7 => "the NASA coefficients",
    };
    let co = b
        .get("coeffs")
        .and_then(|e| c.vector_of(e, what, Some(n), &Dim::NONE, false, None));
    let (t_min, t_max, coeffs) = (t0?, t1?, co?);
    if t_min >= t_max {
        c.error(
            Error::new(
                codes::NOT_INCREASING,
                "an ideal-gas range must have `from` below `to`",
                call.span,
            )
            .label("empty temperature range"),
        );
        return None;
    }
    Some(ThermoRange {
        form,
        t_min,
        t_max,
        coeffs,
    })
}

/// Sorts a component's ranges and requires each to start where the one before ends, so that
/// the data cover one interval without a gap or an overlap.
fn contiguous_ranges(
    c: &mut Checker,
    mut ranges: Vec<ThermoRange>,
    d: &Decl,
) -> Option<Vec<ThermoRange>> {
    ranges.sort_by(|a, b| a.t_min.total_cmp(&b.t_min));
    for w in ranges.windows(2) {
        let (a, b) = (&w[0], &w[1]);
        if (a.t_max - b.t_min).abs() > 1e-9 {
            let what = if a.t_max < b.t_min {
                "a gap"
            } else {
                "an overlap"
            };
            c.error(
                Error::new(
                    codes::THERMO_COVERAGE,
                    format!(
                        "the ideal-gas data of `{}` have {what} between {} K and {} K",
                        d.name.name,
                        fmt_number(a.t_max.min(b.t_min)),
                        fmt_number(a.t_max.max(b.t_min))
                    ),
                    d.name.span,
                )
                .label("ranges must join end to start")
                .help("let each range start at the temperature where the one before it ends"),
            );
            return None;
        }
    }
    Some(ranges)
}

pub(in crate::check::items) fn check_component(c: &mut Checker, d: &Decl) -> Option<Component> {
    let stmts = block_of(c, d)?;
    let mut formula = None;
    let mut molar_mass = None;
    let mut hf = None;
    let mut hf_liquid = None;
    let mut ranges = Vec::new();
    let mut liquid_ranges = Vec::new();
    const FIELDS: [&str; 7] = [
        "formula",
        "molar_mass",
        "formation_enthalpy",
        "liquid_formation_enthalpy",
        "ideal_gas",
        "shomate",
        "liquid",
    ];
    for s in stmts {
        let StmtKind::Assign { target, value } = &s.kind else {
            c.error(
                Error::new(
                    codes::STRUCTURE,
                    "a component only sets its data, `field = value`",
                    s.span,
                )
                .label("not allowed in a component")
                .note(format!("a component sets {}", FIELDS.join(", "))),
            );
            continue;
        };
        let ExprKind::Name(id) = &target.kind else {
            c.error(
                Error::new(codes::STRUCTURE, "expected a component field", target.span)
                    .label("cannot assign to this"),
            );
            continue;
        };
        match id.name.as_str() {
            "formula" => formula = c.string_of(value, "`formula`"),
            "molar_mass" => {
                molar_mass = c.scalar_of(value, "`molar_mass`", &dim(KG_PER_MOL), false)
            }
            "formation_enthalpy" => {
                hf = c.scalar_of(value, "`formation_enthalpy`", &dim(J_PER_MOL), false)
            }
            "liquid_formation_enthalpy" => {
                hf_liquid =
                    c.scalar_of(value, "`liquid_formation_enthalpy`", &dim(J_PER_MOL), false)
            }
            "ideal_gas" | "shomate" | "liquid" => {
                let calls: Vec<&Expr> = match &value.kind {
                    ExprKind::Matrix(rows) => rows.iter().flatten().collect(),
                    _ => vec![value],
                };
                let into = if id.name == "liquid" {
                    &mut liquid_ranges
                } else {
                    &mut ranges
                };
                for call in calls {
                    into.extend(gas_range(c, call));
                }
            }
            other => {
                let hint = crate::base::suggest::closest(other, FIELDS)
                    .map(|s| format!("did you mean `{s}`?"));
                c.error(
                    Error::new(
                        codes::UNKNOWN_FIELD,
                        format!("a component has no field `{other}`"),
                        id.span,
                    )
                    .label("unknown field")
                    .note(format!("a component sets {}", FIELDS.join(", ")))
                    .help_opt(hint),
                );
            }
        }
    }
    let Some(molar_mass) = molar_mass else {
        if c.stop_if_failed().is_some() {
            c.error(
                Error::new(
                    codes::COMPONENT_DATA,
                    format!("component `{}` has no `molar_mass`", d.name.name),
                    d.name.span,
                )
                .label("missing `molar_mass = ...`"),
            );
        }
        return None;
    };
    c.stop_if_failed()?;
    let ideal_gas = contiguous_ranges(c, ranges, d)?;
    let liquid = contiguous_ranges(c, liquid_ranges, d)?;
    if !(ideal_gas.is_empty() && liquid.is_empty()) && hf.is_none() {
        c.error(
            Error::new(
                codes::COMPONENT_DATA,
                format!(
                    "component `{}` has heat-capacity data but no `formation_enthalpy`",
                    d.name.name
                ),
                d.name.span,
            )
            .label("missing `formation_enthalpy = ...`")
            .note("every energy balance uses enthalpies of formation at 298.15 K as its reference"),
        );
        return None;
    }
    if !ideal_gas.is_empty() && !liquid.is_empty() && hf_liquid.is_none() {
        c.error(
            Error::new(
                codes::COMPONENT_DATA,
                format!(
                    "component `{}` has ideal-gas and liquid data but no `liquid_formation_enthalpy`",
                    d.name.name
                ),
                d.name.span,
            )
            .label("missing `liquid_formation_enthalpy = ...`")
            .note("`formation_enthalpy` is the gas's; the liquid's differs by the heat of vaporisation at 298.15 K"),
        );
        return None;
    }
    Some(Component {
        name: d.name.name.clone(),
        formula: formula.unwrap_or_else(|| d.name.name.clone()),
        molar_mass,
        formation_enthalpy: hf,
        liquid_formation_enthalpy: hf_liquid,
        ideal_gas,
        liquid,
        span: d.name.span,
    })
}
