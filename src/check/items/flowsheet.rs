//! Components, unit operations, flowsheets and studies.

use crate::base::fmt::fmt_number;
use crate::check::eval::{FieldResolver, Scope, ScopeKind, Sym, Ty, Val};
use crate::check::value::Value;
use crate::check::{Checker, Signature};
use crate::error::{codes, Error};
use crate::flowsheet::units;
use crate::ir::{
    self, Basis, Block, Calculator, Component, DesignSpec, Distribution, FeedSpec, Flowsheet,
    Implementation, Quantity, Stream, StreamAttr, Study, StudyMethod, StudyVar, ThermoForm,
    ThermoRange, UnitOp, UnitParam, VaryKind,
};
use crate::syntax::ast::{
    CmpOp, Decl, DeclBody, DeclKind, Declarator, DeclareKind, Expr, ExprKind, Ident, Span,
    StmtKind, VaryRange,
};
use crate::units::Dim;
use std::collections::BTreeMap;

fn dim(e: [i64; 8]) -> Dim {
    Dim::from_ints(e)
}
const KG_PER_MOL: [i64; 8] = [0, 1, 0, 0, -1, 0, 0, 0];
const J_PER_MOL: [i64; 8] = [2, 1, -2, 0, -1, 0, 0, 0];
const PA: [i64; 8] = [-1, 1, -2, 0, 0, 0, 0, 0];
const KG_PER_S: [i64; 8] = [0, 1, -1, 0, 0, 0, 0, 0];
const MOL_PER_S: [i64; 8] = [0, 0, -1, 0, 1, 0, 0, 0];
const W: [i64; 8] = [2, 1, -3, 0, 0, 0, 0, 0];

fn block_of<'d>(c: &mut Checker, d: &'d Decl) -> Option<&'d [crate::syntax::ast::Stmt]> {
    match &d.body {
        DeclBody::Block(s) => Some(s),
        DeclBody::Expr(e) => {
            c.error(
                Error::new(
                    codes::STRUCTURE,
                    format!("a {} is declared with a block `{{ ... }}`", d.kind.word()),
                    e.span,
                )
                .label("expected a block"),
            );
            None
        }
    }
}

const GAS_RANGE: Signature = &[("from", true), ("to", true), ("coeffs", true)];

/// One `shomate(from:, to:, coeffs: [A..H])` or `nasa7(from:, to:, coeffs: [a1..a7])` range.
fn gas_range(c: &mut Checker, call: &Expr) -> Option<ThermoRange> {
    const EXPECTED: &str = "expected `shomate(from: ..., to: ..., coeffs: [A, B, C, D, E, F, G, H])` or `nasa7(from: ..., to: ..., coeffs: [a1, ..., a7])`";
    let ExprKind::Call { callee, args } = &call.kind else {
        c.error(Error::new(codes::TYPE, EXPECTED, call.span).label("not an ideal-gas range"));
        return None;
    };
    let ExprKind::Name(f) = &callee.kind else {
        c.error(Error::new(codes::TYPE, EXPECTED, call.span).label("not an ideal-gas range"));
        return None;
    };
    let (form, n) = match f.name.as_str() {
        "shomate" => (ThermoForm::Shomate, 8),
        "nasa7" => (ThermoForm::Nasa7, 7),
        other => {
            c.error(
                Error::new(
                    codes::UNDEFINED,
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
                codes::VALUE,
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
                    codes::VALUE,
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

pub(super) fn check_component(c: &mut Checker, d: &Decl) -> Option<Component> {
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
                    codes::MISSING_ARG,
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
                codes::MISSING_ARG,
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
                codes::MISSING_ARG,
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

pub(super) fn check_unit(c: &mut Checker, d: &Decl) -> Option<UnitOp> {
    let stmts = block_of(c, d)?;
    let mut implementation = None;
    let mut inlets = Vec::new();
    let mut outlets = Vec::new();
    let mut energy_inlets: Vec<String> = Vec::new();
    let mut energy_outlets: Vec<String> = Vec::new();
    let mut params: Vec<UnitParam> = Vec::new();
    let mut results: Vec<UnitParam> = Vec::new();
    let mut seen: BTreeMap<String, Span> = BTreeMap::new();
    let mut equations: Vec<(&Expr, &Expr)> = Vec::new();
    let mut residuals: Vec<&Expr> = Vec::new();
    let mut unknowns: Vec<&Declarator> = Vec::new();
    for s in stmts {
        match &s.kind {
            StmtKind::Assign { target, value } if matches!(&target.kind, ExprKind::Name(id) if id.name == "implementation") =>
            {
                implementation = c
                    .string_of(value, "`implementation`")
                    .map(|n| (n, value.span));
            }
            StmtKind::Assign { target, value } => equations.push((target, value)),
            StmtKind::Constraint {
                label: None,
                binders,
                expr,
            } if binders.is_empty() => residuals.push(expr),
            StmtKind::Declare {
                kind,
                kind_span,
                items,
            } => {
                for it in items {
                    if let Some(prev) = seen.get(&it.name.name) {
                        c.error(
                            Error::new(
                                codes::DUPLICATE,
                                format!("`{}` is declared twice", it.name.name),
                                it.name.span,
                            )
                            .label("declared again")
                            .secondary(*prev, "first declared here"),
                        );
                        continue;
                    }
                    seen.insert(it.name.name.clone(), it.name.span);
                    match kind {
                        DeclareKind::Var => unknowns.push(it),
                        DeclareKind::Inlet | DeclareKind::Outlet if it.unit.is_some() => {
                            let Some(si) = c.resolve_unit(it.unit.as_ref().expect("a unit")) else {
                                continue;
                            };
                            if si.dim != dim(W) {
                                c.error(
                                    Error::new(
                                        codes::DIMENSION,
                                        format!(
                                            "an energy port carries a power, so its unit is one of power; `{}` is not",
                                            it.unit.as_ref().map_or(String::new(), |u| u.to_string())
                                        ),
                                        it.name.span,
                                    )
                                    .label("not a power")
                                    .help(format!("write `{} {}: W`", kind.word(), it.name.name)),
                                );
                                continue;
                            }
                            if *kind == DeclareKind::Inlet {
                                energy_inlets.push(it.name.name.clone());
                            } else {
                                energy_outlets.push(it.name.name.clone());
                            }
                        }
                        DeclareKind::Inlet => inlets.push(it.name.name.clone()),
                        DeclareKind::Outlet => outlets.push(it.name.name.clone()),
                        DeclareKind::Param | DeclareKind::Output => {
                            let (dm, absolute, unit) = match &it.unit {
                                Some(u) => match c.resolve_unit(u) {
                                    Some(si) => (si.dim, si.absolute, si.dim.si()),
                                    None => {
                                        continue;
                                    }
                                },
                                None => (Dim::NONE, false, "1".to_string()),
                            };
                            let default = match &it.value {
                                Some(v) if *kind == DeclareKind::Param => {
                                    let Some(n) = c.num(v) else {
                                        continue;
                                    };
                                    if !c.check_dim(
                                        &format!("the default of `{}`", it.name.name),
                                        &dm,
                                        absolute,
                                        &n,
                                        v.span,
                                    ) {
                                        continue;
                                    }
                                    Some(n.m)
                                }
                                Some(v) => {
                                    c.error(Error::new(codes::STRUCTURE, "a unit's result has no value; the implementation computes it", v.span).label("not allowed here"));
                                    continue;
                                }
                                None => None,
                            };
                            let p = UnitParam {
                                name: it.name.name.clone(),
                                unit,
                                dim: dm,
                                absolute,
                                default,
                            };
                            if *kind == DeclareKind::Param {
                                params.push(p);
                            } else {
                                results.push(p);
                            }
                        }
                        _ => {
                            c.error(Error::new(codes::STRUCTURE, format!("`{}` cannot appear in a unit", kind.word()), *kind_span).label("not allowed in a unit").note("a unit declares `inlet` and `outlet` ports, `param`s, `output` results and its `implementation`"));
                        }
                    }
                }
            }
            _ => {
                c.error(Error::new(codes::STRUCTURE, "this statement cannot appear in a unit", s.span).label("not allowed in a unit").note("a unit declares `inlet` and `outlet` ports, `param`s, `output` results, and its `implementation` or the equations of its outlets and results"));
            }
        }
    }
    let Some((impl_name, impl_span)) = implementation else {
        if equations.is_empty() && residuals.is_empty() {
            if c.stop_if_failed().is_some() {
                c.error(
                    Error::new(
                        codes::MISSING_ARG,
                        format!("unit `{}` has neither an implementation nor equations", d.name.name),
                        d.name.span,
                    )
                    .label("missing `implementation = \"...\"` or equations")
                    .help("name a Rust implementation, or give its outlets and results by equations such as `product.T = feed.T + dT`"),
                );
            }
            return None;
        }
        if let Some(p) = energy_inlets.first().or(energy_outlets.first()) {
            c.error(
                Error::new(
                    codes::STRUCTURE,
                    "a unit written in aro has no energy ports",
                    seen.get(p).copied().unwrap_or(d.name.span),
                )
                .label("an energy port")
                .help("declare the power as an `output` (`output duty: W`) and read it as `B.duty`; energy ports belong to units with a Rust implementation"),
            );
            return None;
        }
        c.stop_if_failed()?;
        let eqs = unit_equations(
            c,
            &UnitDecl {
                inlets: &inlets,
                outlets: &outlets,
                params: &params,
                results: &results,
            },
            &equations,
            &unknowns,
            &residuals,
        )?;
        return Some(UnitOp {
            name: d.name.name.clone(),
            implementation: Implementation::Equations,
            inlets,
            outlets,
            energy_inlets,
            energy_outlets,
            params,
            results,
            equations: Some(eqs),
            span: d.name.span,
        });
    };
    if let Some(u) = unknowns.first() {
        c.error(
            Error::new(
                codes::STRUCTURE,
                "a unit with a Rust implementation has no unknowns",
                u.name.span,
            )
            .label("an unknown")
            .secondary(impl_span, "the implementation computes the outlets"),
        );
        return None;
    }
    if let Some(t) = equations
        .first()
        .map(|e| e.0)
        .or(residuals.first().copied())
    {
        c.error(
            Error::new(
                codes::STRUCTURE,
                "a unit with a Rust implementation has no equations",
                t.span,
            )
            .label("an equation")
            .secondary(impl_span, "the implementation computes the outlets")
            .help("remove the implementation to write the unit in equations"),
        );
        return None;
    }
    let Some(implementation) = Implementation::from_name(&impl_name) else {
        let names = Implementation::ALL.map(Implementation::name);
        let hint = crate::base::suggest::closest(&impl_name, names.iter().copied())
            .map(|s| format!("did you mean `{s}`?"));
        c.error(
            Error::new(
                codes::UNDEFINED,
                format!("there is no unit-operation implementation `{impl_name}`"),
                impl_span,
            )
            .label("not an implementation")
            .note(format!(
                "the implementations are {}",
                names.map(|n| format!("`{n}`")).join(", ")
            ))
            .help_opt(hint),
        );
        return None;
    };
    c.stop_if_failed()?;
    signature_matches(
        c,
        d,
        implementation,
        impl_span,
        [&inlets, &outlets, &energy_inlets, &energy_outlets],
        &params,
        &results,
    );
    c.stop_if_failed()?;
    Some(UnitOp {
        name: d.name.name.clone(),
        implementation,
        inlets,
        outlets,
        energy_inlets,
        energy_outlets,
        params,
        results,
        equations: None,
        span: d.name.span,
    })
}

/// The equations of a unit written in aro: each sets an outlet attribute (`T`, `P`, a
/// component's molar flow, or `molar_flow` / `mass_flow`, which scale the outlet) or a declared
/// result, in the unit of what it sets, from inlet and outlet attributes, parameters and
/// results set before. Every result must be set.
/// The declared parts of a unit written in aro.
struct UnitDecl<'a> {
    inlets: &'a [String],
    outlets: &'a [String],
    params: &'a [UnitParam],
    results: &'a [UnitParam],
}

fn unit_equations(
    c: &mut Checker,
    decl: &UnitDecl,
    equations: &[(&Expr, &Expr)],
    unknowns: &[&Declarator],
    residuals: &[&Expr],
) -> Option<ir::UnitEquations> {
    let (inlets, outlets, params, results) = (decl.inlets, decl.outlets, decl.params, decl.results);
    let components: Vec<(String, f64)> = c
        .model
        .components
        .iter()
        .map(|k| (k.name.clone(), k.molar_mass))
        .collect();
    let span0 = equations
        .first()
        .map(|e| e.0.span)
        .or(residuals.first().map(|e| e.span))
        .unwrap_or_default();
    if inlets.is_empty() {
        c.error(
            Error::new(
                codes::STRUCTURE,
                "a unit written in equations needs an inlet",
                span0,
            )
            .label("its outlets start as copies of the first inlet"),
        );
        return None;
    }
    let mut names = FlowNames {
        streams: inlets
            .iter()
            .chain(outlets)
            .map(|p| (p.clone(), span0))
            .collect(),
        blocks: vec![],
        components,
        outputs: vec![],
        params: params
            .iter()
            .map(|p| (p.name.clone(), p.dim, p.absolute))
            .collect(),
        given: vec![],
        quantities: vec![],
        subs: vec![],
        energy: vec![],
        statistics: None,
    };
    // Unknowns: a name, a unit and an initial guess each.
    let mut guesses = Vec::new();
    for u in unknowns {
        let (dm, absolute) = match &u.unit {
            Some(un) => match c.resolve_unit(un) {
                Some(si) => (si.dim, si.absolute),
                None => continue,
            },
            None => (Dim::NONE, false),
        };
        let Some(v) = &u.value else {
            c.error(
                Error::new(
                    codes::MISSING_ARG,
                    format!("unknown `{}` has no initial guess", u.name.name),
                    u.name.span,
                )
                .label("missing `= guess`")
                .help(format!("write `var {}: unit = guess`", u.name.name)),
            );
            continue;
        };
        let Some(n) = c.num(v) else { continue };
        if !n.m.is_scalar()
            || !c.check_dim(
                &format!("the guess of `{}`", u.name.name),
                &dm,
                absolute,
                &n,
                v.span,
            )
        {
            continue;
        }
        names.params.push((u.name.name.clone(), dm, absolute));
        guesses.push((u.name.name.clone(), n.m.data[0]));
    }
    if guesses.len() != residuals.len() {
        c.error(
            Error::new(
                codes::STRUCTURE,
                format!(
                    "{} residual equation{} for {} unknown{}",
                    residuals.len(),
                    if residuals.len() == 1 { "" } else { "s" },
                    guesses.len(),
                    if guesses.len() == 1 { "" } else { "s" }
                ),
                residuals.first().map_or(span0, |r| r.span),
            )
            .label("here")
            .note("a unit solves as many residual equations `lhs == rhs` as it declares unknowns `var x: unit = guess`"),
        );
    }
    let mut steps = Vec::new();
    let mut set: Vec<String> = Vec::new();
    for (target, value) in equations {
        let t = match &target.kind {
            ExprKind::Field { base, name } => {
                let ExprKind::Name(port) = &base.kind else {
                    c.error(
                        Error::new(
                            codes::STRUCTURE,
                            "an equation sets an outlet attribute or a result",
                            target.span,
                        )
                        .label("not an outlet attribute"),
                    );
                    continue;
                };
                let Some(k) = outlets.iter().position(|o| *o == port.name) else {
                    let what = if inlets.contains(&port.name) {
                        "an inlet is given to the unit; an equation sets an outlet"
                    } else {
                        "not a port of this unit"
                    };
                    c.error(
                        Error::new(
                            codes::STRUCTURE,
                            format!("`{}` is not an outlet of this unit", port.name),
                            port.span,
                        )
                        .label(what),
                    );
                    continue;
                };
                let Some((attribute, dm, absolute)) = names.stream_attr(&name.name) else {
                    c.error(
                        Error::new(
                            codes::UNKNOWN_FIELD,
                            format!("a stream has no attribute `{}`", name.name),
                            name.span,
                        )
                        .label("unknown stream attribute"),
                    );
                    continue;
                };
                if !matches!(
                    attribute,
                    StreamAttr::T
                        | StreamAttr::P
                        | StreamAttr::MolarFlow
                        | StreamAttr::MassFlow
                        | StreamAttr::ComponentFlow(_)
                ) {
                    c.error(Error::new(codes::STRUCTURE, format!("an equation cannot set `{}.{}`", port.name, name.name), name.span).label("not settable").note("an equation sets `T`, `P`, a component's molar flow, or `molar_flow` or `mass_flow` (which scale every component)"));
                    continue;
                }
                (ir::UnitTarget::Outlet { port: k, attribute }, dm, absolute)
            }
            ExprKind::Name(id) => {
                let Some(r) = results.iter().find(|r| r.name == id.name) else {
                    c.error(
                        Error::new(
                            codes::UNDEFINED,
                            format!("`{}` is not a result of this unit", id.name),
                            id.span,
                        )
                        .label("not declared")
                        .help(format!("declare it with `output {}: unit`", id.name)),
                    );
                    continue;
                };
                if set.contains(&id.name) {
                    c.error(
                        Error::new(
                            codes::DUPLICATE,
                            format!("result `{}` is set twice", id.name),
                            id.span,
                        )
                        .label("set again"),
                    );
                    continue;
                }
                (
                    ir::UnitTarget::Output {
                        name: id.name.clone(),
                    },
                    r.dim,
                    r.absolute,
                )
            }
            _ => {
                c.error(
                    Error::new(
                        codes::STRUCTURE,
                        "an equation sets an outlet attribute or a result",
                        target.span,
                    )
                    .label("not an outlet attribute or a result"),
                );
                continue;
            }
        };
        let (target, td, tabs) = t;
        let Some(v) = flow_expr(c, value, &mut names) else {
            continue;
        };
        if v.ty.dim != td || (td.is_temperature() && v.ty.absolute != tabs) {
            c.error(
                Error::new(
                    codes::DIMENSION,
                    format!(
                        "this equation sets a quantity in {td} to a value in {}",
                        v.ty.dim
                    ),
                    value.span,
                )
                .label(format!("in {}", v.ty.dim)),
            );
            continue;
        }
        if let ir::UnitTarget::Output { name } = &target {
            set.push(name.clone());
            let r = results
                .iter()
                .find(|r| r.name == *name)
                .expect("checked above");
            names.params.push((name.clone(), r.dim, r.absolute));
        }
        steps.push((target, v.e));
    }
    let mut res_exprs = Vec::new();
    for r in residuals {
        let ExprKind::Compare(parts, ops) = &r.kind else {
            c.error(
                Error::new(
                    codes::STRUCTURE,
                    "a residual equation is `lhs == rhs`",
                    r.span,
                )
                .label("not an equation"),
            );
            continue;
        };
        if ops.len() != 1 || ops[0].0 != CmpOp::Eq {
            c.error(
                Error::new(
                    codes::STRUCTURE,
                    "a residual equation is one `lhs == rhs`",
                    r.span,
                )
                .label("not an equation"),
            );
            continue;
        }
        let (Some(l), Some(rr)) = (
            flow_expr(c, &parts[0], &mut names),
            flow_expr(c, &parts[1], &mut names),
        ) else {
            continue;
        };
        if l.ty.dim != rr.ty.dim {
            c.error(
                Error::new(
                    codes::DIMENSION,
                    format!(
                        "this equation sets a quantity in {} equal to one in {}",
                        l.ty.dim, rr.ty.dim
                    ),
                    r.span,
                )
                .label("the two sides differ in unit"),
            );
            continue;
        }
        res_exprs.push(ir::Expr::Sub {
            lhs: Box::new(l.e),
            rhs: Box::new(rr.e),
        });
    }
    for r in results {
        if !set.contains(&r.name) {
            c.error(
                Error::new(
                    codes::MISSING_ARG,
                    format!("result `{}` is declared but no equation sets it", r.name),
                    span0,
                )
                .label("in these equations")
                .help(format!("add `{} = ...`", r.name)),
            );
        }
    }
    c.stop_if_failed()?;
    Some(ir::UnitEquations {
        quantities: names.quantities,
        steps,
        unknowns: guesses,
        residuals: res_exprs,
    })
}

/// A unit declares exactly the ports and parameters of its implementation, and only results
/// the implementation computes (in any order).
#[allow(clippy::too_many_arguments)]
fn signature_matches(
    c: &mut Checker,
    d: &Decl,
    imp: Implementation,
    impl_span: Span,
    ports: [&[String]; 4],
    params: &[UnitParam],
    results: &[UnitParam],
) {
    let [inlets, outlets, energy_inlets, energy_outlets] = ports;
    let sig = units::signature(imp);
    let param_names: Vec<String> = params.iter().map(|p| p.name.clone()).collect();
    let result_names: Vec<String> = results.iter().map(|p| p.name.clone()).collect();
    let groups: [(&str, &[String], &[&str], bool); 6] = [
        ("inlet", inlets, sig.inlets, true),
        ("outlet", outlets, sig.outlets, true),
        ("energy inlet", energy_inlets, sig.energy_inlets, false),
        ("energy outlet", energy_outlets, sig.energy_outlets, false),
        ("param", &param_names, sig.params, true),
        ("output", &result_names, sig.results, false),
    ];
    for (word, declared, wanted, all) in groups {
        let missing: Vec<String> = wanted
            .iter()
            .filter(|w| all && !declared.iter().any(|x| x == *w))
            .map(|w| format!("`{w}`"))
            .collect();
        let extra: Vec<String> = declared
            .iter()
            .filter(|x| !wanted.contains(&x.as_str()))
            .map(|x| format!("`{x}`"))
            .collect();
        if missing.is_empty() && extra.is_empty() {
            continue;
        }
        let mut e = Error::new(
            codes::STRUCTURE,
            format!(
                "unit `{}` does not match implementation `{}`: {}",
                d.name.name,
                imp.name(),
                [
                    (!missing.is_empty()).then(|| format!("no {word} {}", missing.join(", "))),
                    (!extra.is_empty()).then(|| format!("unknown {word} {}", extra.join(", "))),
                ]
                .into_iter()
                .flatten()
                .collect::<Vec<_>>()
                .join("; ")
            ),
            d.name.span,
        )
        .secondary(impl_span, "the implementation named here");
        e = e.label("declared here").note(format!(
            "`{}` has {word}{} {}",
            imp.name(),
            if wanted.len() == 1 { "" } else { "s" },
            if wanted.is_empty() {
                "none".to_string()
            } else {
                wanted
                    .iter()
                    .map(|w| format!("`{w}`"))
                    .collect::<Vec<_>>()
                    .join(", ")
            }
        ));
        c.error(e);
    }
}

/// The streams and blocks of a flowsheet, for `s.T` and `B1.duty` in its expressions.
struct FlowNames {
    streams: Vec<(String, Span)>,
    blocks: Vec<(String, UnitOp)>,
    components: Vec<(String, f64)>,
    outputs: Vec<String>,
    /// The flowsheet's own parameters: name, dimension, absolute temperature.
    params: Vec<(String, Dim, bool)>,
    /// Per block, the parameters it has (given or by default): which of a mode group it uses.
    given: Vec<Vec<String>>,
    quantities: Vec<Quantity>,
    /// Flowsheets used as blocks, for `F1.H.duty` and `F1.mid.T` before they are flattened.
    subs: Vec<SubNames>,
    /// The energy streams (`stream q: W`), by name.
    energy: Vec<String>,
    /// A study's statistics over its samples; `None` where statistics cannot appear.
    statistics: Option<Vec<ir::Statistic>>,
}

/// What a flowsheet used as a block shows its parent: its own streams and blocks (under their
/// names in the child) and its interface streams with the parent's streams they are bound to.
struct SubNames {
    name: String,
    streams: Vec<String>,
    ports: Vec<(String, Option<String>)>,
    blocks: Vec<(String, UnitOp)>,
    outputs: Vec<(String, Dim)>,
    /// Its own streams with feed conditions.
    feeds: Vec<String>,
    /// Per block, what it is given (as `FlowNames::given`).
    given: Vec<Vec<String>>,
    /// Its energy streams.
    energy: Vec<String>,
}

/// The index of a quantity whose stream or block a flowsheet used as a block adds when it is
/// flattened; the name is resolved then.
const UNRESOLVED: usize = usize::MAX;

/// The slot of a block quantity before [`resolve_slots`] gives it its own.
const UNRESOLVED_SLOT: ir::BlockField = ir::BlockField::Param(usize::MAX);

/// Gives every block quantity of a flowsheet (its expressions' quantities, its calculators'
/// targets, its specs' varied quantities) and of the studies on it the slot the unit catalogue
/// numbers its name with: the parameter's when the block has it (given, by default, or set by
/// a calculator), else the result's. Run once the flowsheet is flattened, when every block is
/// known.
pub(super) fn resolve_slots(m: &ir::Model, fs: &Flowsheet, qs: &mut [&mut Quantity]) {
    for q in qs.iter_mut() {
        let Quantity::Block { block, field, slot } = &mut **q else {
            continue;
        };
        let Some(b) = fs.blocks.get(block.index) else {
            continue;
        };
        let unit = m.get(&b.unit);
        let mut given: Vec<String> = b.params.keys().cloned().collect();
        given.extend(
            b.connections
                .keys()
                .filter(|p| unit.energy_inlets.contains(p))
                .cloned(),
        );
        for c in &fs.calculators {
            if let Quantity::Block {
                block: cb,
                field: cf,
                ..
            } = &c.target
            {
                if cb.index == block.index {
                    given.push(cf.clone());
                }
            }
        }
        if let Some(f) = units::field(unit, &given, field) {
            *slot = f;
        }
    }
}

/// [`resolve_slots`] over every quantity a flowsheet holds.
pub(super) fn resolve_flowsheet_slots(m: &ir::Model, fs: &mut Flowsheet) {
    let shape = fs.clone();
    let mut qs: Vec<&mut Quantity> = fs.quantities.iter_mut().collect();
    qs.extend(fs.calculators.iter_mut().map(|c| &mut c.target));
    qs.extend(fs.specs.iter_mut().map(|s| &mut s.vary));
    resolve_slots(m, &shape, &mut qs);
}

/// [`resolve_slots`] over every quantity a study holds.
pub(super) fn resolve_study_slots(m: &ir::Model, fs: &Flowsheet, st: &mut Study) {
    let mut qs: Vec<&mut Quantity> = st.quantities.iter_mut().collect();
    qs.extend(st.vary.iter_mut().map(|v| &mut v.target));
    qs.extend(st.samples.iter_mut().map(|s| &mut s.0));
    for c in st.cases.iter_mut() {
        qs.extend(c.values.iter_mut().map(|v| &mut v.0));
    }
    resolve_slots(m, fs, &mut qs);
}

impl FlowNames {
    fn slot(&mut self, q: Quantity) -> usize {
        match self.quantities.iter().position(|x| *x == q) {
            Some(i) => i,
            None => {
                self.quantities.push(q);
                self.quantities.len() - 1
            }
        }
    }

    /// The component of this name, by its index among the model's components.
    fn component(&self, name: &str) -> Option<ir::Id<ir::Component>> {
        self.components
            .iter()
            .position(|(n, _)| n == name)
            .map(|i| ir::Id::new(i, name))
    }

    /// A stream attribute as written (`T`, `x_SO2`), with its dimension and whether it is an
    /// absolute temperature.
    fn stream_attr(&self, attr: &str) -> Option<(StreamAttr, Dim, bool)> {
        Some(match attr {
            "T" => (StreamAttr::T, Dim::base(3), true),
            "P" => (StreamAttr::P, dim(PA), false),
            "mass_flow" => (StreamAttr::MassFlow, dim(KG_PER_S), false),
            "molar_flow" => (StreamAttr::MolarFlow, dim(MOL_PER_S), false),
            "vapor_fraction" => (StreamAttr::VaporFraction, Dim::NONE, false),
            "enthalpy_flow" => (StreamAttr::EnthalpyFlow, dim(W), false),
            a => {
                if let Some(c) = self.component(a) {
                    (StreamAttr::ComponentFlow(c), dim(MOL_PER_S), false)
                } else if let Some(c) = a.strip_prefix("x_").and_then(|n| self.component(n)) {
                    (StreamAttr::MoleFraction(c), Dim::NONE, false)
                } else if let Some(c) = a.strip_prefix("w_").and_then(|n| self.component(n)) {
                    (StreamAttr::MassFraction(c), Dim::NONE, false)
                } else {
                    return None;
                }
            }
        })
    }

    fn attr_names(&self) -> Vec<String> {
        let mut v: Vec<String> = [
            "T",
            "P",
            "mass_flow",
            "molar_flow",
            "vapor_fraction",
            "enthalpy_flow",
        ]
        .map(String::from)
        .to_vec();
        for (c, _) in &self.components {
            v.push(c.clone());
            v.push(format!("x_{c}"));
            v.push(format!("w_{c}"));
        }
        v
    }
}

impl FieldResolver for FlowNames {
    fn statistic(
        &mut self,
        kind: ir::StatKind,
        expr: ir::Expr,
        p: f64,
    ) -> Option<Result<usize, &'static str>> {
        let stats = self.statistics.as_ref()?;
        if stats.iter().any(|st| expr.vars().contains(&st.slot)) {
            return Some(Err("another statistic"));
        }
        let k = stats.len();
        let slot = self.slot(Quantity::Output {
            name: format!("#statistic{k}"),
        });
        self.statistics.as_mut()?.push(ir::Statistic {
            slot,
            kind,
            expr,
            p,
        });
        Some(Ok(slot))
    }
    fn path(&mut self, path: &[&Ident]) -> Option<Result<Sym, Error>> {
        let (field, bases) = path.split_last()?;
        let joined = bases
            .iter()
            .map(|i| i.name.as_str())
            .collect::<Vec<_>>()
            .join(".");
        let span = bases[0].span.to(bases[bases.len() - 1].span);
        // A qualified name of this flowsheet (a flattened one's `F1.H`).
        let qualified = Ident {
            name: joined.clone(),
            span,
        };
        if let Some(r) = self.field(&qualified, field) {
            return Some(r);
        }
        let sub = self.subs.iter().position(|x| x.name == bases[0].name)?;
        let rest = bases[1..]
            .iter()
            .map(|i| i.name.as_str())
            .collect::<Vec<_>>()
            .join(".");
        let sn = &self.subs[sub];
        if let Some((port, bound)) = sn.ports.iter().find(|(p, _)| *p == rest) {
            return Some(Err(Error::new(
                codes::UNDEFINED,
                format!("`{joined}` is an interface stream of `{}`", sn.name),
                span,
            )
            .label("bound to a stream of this flowsheet")
            .help(match bound {
                Some(b) => format!(
                    "write `{b}.{}`: `{port}` is this flowsheet's `{b}`",
                    field.name
                ),
                None => format!("`{port}` is not bound here"),
            })));
        }
        if sn.energy.contains(&rest) {
            return Some(if field.name == "power" {
                let var = self.slot(Quantity::Stream {
                    stream: ir::Id::new(UNRESOLVED, joined),
                    attribute: StreamAttr::Power,
                });
                Ok(Sym {
                    e: ir::Expr::Var { var },
                    ty: Ty::scalar(dim(W), false),
                })
            } else {
                Err(Error::new(
                    codes::UNKNOWN_FIELD,
                    format!("energy stream `{joined}` has only `power`"),
                    field.span,
                )
                .label("not an attribute of an energy stream"))
            });
        }
        if sn.streams.contains(&rest) && field.name == "power" {
            return Some(Err(Error::new(
                codes::UNKNOWN_FIELD,
                format!("`{joined}` is a stream of material; `power` belongs to energy streams"),
                field.span,
            )
            .label("not an attribute of a material stream")));
        }
        if sn.streams.contains(&rest) {
            return Some(match self.stream_attr(&field.name) {
                Some((attribute, dm, absolute)) => {
                    let var = self.slot(Quantity::Stream {
                        stream: ir::Id::new(UNRESOLVED, joined),
                        attribute,
                    });
                    Ok(Sym {
                        e: ir::Expr::Var { var },
                        ty: Ty::scalar(dm, absolute),
                    })
                }
                None => Err(Error::new(
                    codes::UNKNOWN_FIELD,
                    format!("a stream has no attribute `{}`", field.name),
                    field.span,
                )
                .label("unknown stream attribute")),
            });
        }
        if let Some((_, unit)) = sn.blocks.iter().find(|(b, _)| *b == rest) {
            let unit = unit.clone();
            return Some(
                match unit
                    .params
                    .iter()
                    .chain(unit.results.iter())
                    .find(|p| p.name == field.name)
                {
                    Some(p) => {
                        let var = self.slot(Quantity::Block {
                            block: ir::Id::new(UNRESOLVED, joined),
                            field: field.name.clone(),
                            slot: UNRESOLVED_SLOT,
                        });
                        Ok(Sym {
                            e: ir::Expr::Var { var },
                            ty: Ty::scalar(p.dim, p.absolute),
                        })
                    }
                    None => Err(Error::new(
                        codes::UNKNOWN_FIELD,
                        format!(
                            "block `{joined}` (a `{}`) has no parameter or result `{}`",
                            unit.name, field.name
                        ),
                        field.span,
                    )
                    .label("unknown field")),
                },
            );
        }
        let known: Vec<&str> = sn
            .streams
            .iter()
            .map(String::as_str)
            .chain(sn.blocks.iter().map(|b| b.0.as_str()))
            .collect();
        let hint = crate::base::suggest::closest(&rest, known.iter().copied())
            .map(|s| format!("did you mean `{}.{s}`?", sn.name));
        Some(Err(Error::new(
            codes::UNDEFINED,
            format!(
                "flowsheet block `{}` has no stream or block `{rest}`",
                sn.name
            ),
            span,
        )
        .label("not in the flowsheet used as this block")
        .help_opt(hint)))
    }

    fn field(&mut self, base: &Ident, field: &Ident) -> Option<Result<Sym, Error>> {
        // A named output of a flowsheet used as a block, `F1.heat`.
        if let Some(sn) = self.subs.iter().find(|x| x.name == base.name) {
            let name = format!("{}.{}", base.name, field.name);
            if let Some((_, dm)) = sn.outputs.iter().find(|(o, _)| *o == field.name) {
                let dm = *dm;
                let var = self.slot(Quantity::Output { name });
                return Some(Ok(Sym {
                    e: ir::Expr::Var { var },
                    ty: Ty::scalar(dm, false),
                }));
            }
            if !sn.streams.contains(&field.name) && !sn.blocks.iter().any(|b| b.0 == field.name) {
                return Some(Err(Error::new(
                    codes::UNDEFINED,
                    format!(
                        "flowsheet block `{}` has no output `{}`",
                        base.name, field.name
                    ),
                    field.span,
                )
                .label("not an output of the flowsheet used as this block")
                .help(
                    "reach its streams and blocks with `F.stream.T` and `F.block.duty`",
                )));
            }
            return Some(Err(Error::new(
                codes::UNKNOWN_FIELD,
                format!(
                    "`{name}` is a stream or block of `{}`: name one of its attributes",
                    base.name
                ),
                field.span,
            )
            .label("needs an attribute")
            .help(format!("for example `{name}.T` or `{name}.duty`"))));
        }
        if let Some(index) = self.streams.iter().position(|(s, _)| *s == base.name) {
            let energy = self.energy.contains(&base.name);
            if energy || field.name == "power" {
                return Some(if energy && field.name == "power" {
                    let var = self.slot(Quantity::Stream {
                        stream: ir::Id::new(index, base.name.clone()),
                        attribute: StreamAttr::Power,
                    });
                    Ok(Sym {
                        e: ir::Expr::Var { var },
                        ty: Ty::scalar(dim(W), false),
                    })
                } else if energy {
                    Err(Error::new(
                        codes::UNKNOWN_FIELD,
                        format!("energy stream `{}` has only `power`", base.name),
                        field.span,
                    )
                    .label("not an attribute of an energy stream")
                    .help(format!("write `{}.power`", base.name)))
                } else {
                    Err(Error::new(
                        codes::UNKNOWN_FIELD,
                        format!("`{}` is a stream of material; `power` belongs to energy streams (`stream q: W`)", base.name),
                        field.span,
                    )
                    .label("not an attribute of a material stream"))
                });
            }
            return Some(match self.stream_attr(&field.name) {
                Some((attribute, dm, absolute)) => {
                    let var = self.slot(Quantity::Stream {
                        stream: ir::Id::new(index, base.name.clone()),
                        attribute,
                    });
                    Ok(Sym {
                        e: ir::Expr::Var { var },
                        ty: Ty::scalar(dm, absolute),
                    })
                }
                None => {
                    let names = self.attr_names();
                    let hint = crate::base::suggest::closest(
                        &field.name,
                        names.iter().map(String::as_str),
                    )
                    .map(|s| format!("did you mean `{s}`?"));
                    Err(Error::new(codes::UNKNOWN_FIELD, format!("a stream has no attribute `{}`", field.name), field.span)
                        .label("unknown stream attribute")
                        .note("streams have `T`, `P`, `mass_flow`, `molar_flow`, `vapor_fraction`, `enthalpy_flow`, and per component `C` (molar flow), `x_C` and `w_C` (mole and mass fractions)")
                        .help_opt(hint))
                }
            });
        }
        let index = self.blocks.iter().position(|(b, _)| *b == base.name)?;
        let (_, unit) = self.blocks[index].clone();
        Some(
            match unit
                .params
                .iter()
                .chain(unit.results.iter())
                .find(|p| p.name == field.name)
            {
                Some(p) => {
                    let var = self.slot(Quantity::Block {
                        block: ir::Id::new(index, base.name.clone()),
                        field: field.name.clone(),
                        slot: UNRESOLVED_SLOT,
                    });
                    Ok(Sym {
                        e: ir::Expr::Var { var },
                        ty: Ty::scalar(p.dim, p.absolute),
                    })
                }
                None => {
                    let hint = crate::base::suggest::closest(
                        &field.name,
                        unit.params
                            .iter()
                            .chain(unit.results.iter())
                            .map(|p| p.name.as_str()),
                    )
                    .map(|s| format!("did you mean `{s}`?"));
                    Err(Error::new(
                        codes::UNKNOWN_FIELD,
                        format!(
                            "block `{}` (a `{}`) has no parameter or result `{}`",
                            base.name, unit.name, field.name
                        ),
                        field.span,
                    )
                    .label("unknown field")
                    .secondary(unit.span, format!("`{}` declared here", unit.name))
                    .help_opt(hint))
                }
            },
        )
    }

    fn names(&self) -> Vec<String> {
        self.streams
            .iter()
            .map(|s| s.0.clone())
            .chain(self.blocks.iter().map(|b| b.0.clone()))
            .chain(self.outputs.iter().cloned())
            .chain(self.params.iter().map(|p| p.0.clone()))
            .collect()
    }

    fn local(&mut self, id: &Ident) -> Option<Sym> {
        let (_, dm, absolute) = self.params.iter().find(|p| p.0 == id.name)?.clone();
        let var = self.slot(Quantity::Param {
            name: id.name.clone(),
        });
        Some(Sym {
            e: ir::Expr::Var { var },
            ty: Ty::scalar(dm, absolute),
        })
    }

    fn param_slot(&mut self, name: &str) -> Option<usize> {
        Some(self.slot(Quantity::Param {
            name: name.to_string(),
        }))
    }
}

const FEED: Signature = &[
    ("T", true),
    ("P", true),
    ("mass_flow", false),
    ("molar_flow", false),
    ("mass_frac", false),
    ("mole_frac", false),
    ("phase", false),
];

/// `estimate(...)`: the first value of a stream a block computes, in the arguments of a feed.
fn is_estimate(e: &Expr) -> bool {
    matches!(&e.kind, ExprKind::Call { callee, .. }
        if matches!(&callee.kind, ExprKind::Name(f) if f.name == "estimate"))
}

fn feed(c: &mut Checker, e: &Expr, names: &FlowNames) -> Option<FeedSpec> {
    let ExprKind::Call { callee, args } = &e.kind else {
        c.error(Error::new(codes::TYPE, "a stream's value is a feed: `feed(T: ..., P: ..., mass_flow: ..., mole_frac: {...})`", e.span).label("not a feed"));
        return None;
    };
    let ExprKind::Name(f) = &callee.kind else {
        c.error(
            Error::new(codes::TYPE, "expected `feed(...)`", callee.span)
                .label("not the name `feed`"),
        );
        return None;
    };
    if f.name != "feed" && f.name != "estimate" {
        c.error(
            Error::new(
                codes::UNDEFINED,
                format!(
                    "expected `feed(...)` or `estimate(...)`, found `{}`",
                    f.name
                ),
                f.span,
            )
            .label("not a feed"),
        );
        return None;
    }
    let b = c.bind(f, args, FEED, e.span)?;
    let t = b
        .get("T")
        .and_then(|x| c.scalar_of(x, "the feed temperature", &Dim::base(3), true));
    let p = b
        .get("P")
        .and_then(|x| c.scalar_of(x, "the feed pressure", &dim(PA), false));
    let (flow, basis) = match (b.get("mass_flow"), b.get("molar_flow")) {
        (Some(m), None) => (
            c.scalar_of(m, "`mass_flow`", &dim(KG_PER_S), false),
            Basis::Mass,
        ),
        (None, Some(n)) => (
            c.scalar_of(n, "`molar_flow`", &dim(MOL_PER_S), false),
            Basis::Mole,
        ),
        _ => {
            c.error(
                Error::new(
                    codes::MISSING_ARG,
                    "a feed needs exactly one of `mass_flow` and `molar_flow`",
                    e.span,
                )
                .label("give one flow"),
            );
            return None;
        }
    };
    let (frac_e, fraction_basis) = match (b.get("mass_frac"), b.get("mole_frac")) {
        (Some(x), None) => (x, Basis::Mass),
        (None, Some(x)) => (x, Basis::Mole),
        _ => {
            c.error(
                Error::new(
                    codes::MISSING_ARG,
                    "a feed needs exactly one of `mass_frac` and `mole_frac`",
                    e.span,
                )
                .label("give the composition one way"),
            );
            return None;
        }
    };
    let fracs = match c.eval_const(frac_e, &mut Scope::default())? {
        Value::Record(fields) => fields,
        other => {
            c.error(
                Error::new(
                    codes::TYPE,
                    "a composition is a record such as `{N2: 0.79, O2: 0.21}`",
                    frac_e.span,
                )
                .label(format!("found {}", other.describe())),
            );
            return None;
        }
    };
    let mut fractions: Vec<(ir::Id<Component>, f64)> = Vec::new();
    let ExprKind::Record(written) = &frac_e.kind else {
        c.error(
            Error::new(
                codes::TYPE,
                "write the composition out as a record, such as `{N2: 0.79, O2: 0.21}`",
                frac_e.span,
            )
            .label("not a record written here"),
        );
        return None;
    };
    let mut problems: Vec<Error> = Vec::new();
    for (k, v) in fracs {
        let sp = written
            .iter()
            .find(|(n, _)| n.name == k)
            .map_or(frac_e.span, |(n, _)| n.span);
        let Some(component) = names.component(&k) else {
            let hint =
                crate::base::suggest::closest(&k, names.components.iter().map(|(n, _)| n.as_str()))
                    .map(|s| format!("did you mean `{s}`?"));
            problems.push(
                Error::new(codes::UNDEFINED, format!("cannot find component `{k}`"), sp)
                    .label("not a declared component")
                    .help_opt(
                        hint.or(Some("components come from `use stdlib::components`".into())),
                    ),
            );
            continue;
        };
        match v {
            Value::Num(n) if n.m.is_scalar() && n.dim.is_none() && n.m.data[0] >= 0.0 => {
                fractions.push((component, n.m.data[0]));
            }
            other => {
                problems.push(
                    Error::new(
                        codes::VALUE,
                        "a fraction must be a dimensionless number in [0, 1]",
                        sp,
                    )
                    .label(format!("found {}", other.describe())),
                );
            }
        }
    }
    let total: f64 = fractions.iter().map(|(_, x)| x).sum();
    if problems.is_empty() && (total - 1.0).abs() > 1e-6 {
        let t = crate::check::value::fmt_num(total);
        problems.push(
            Error::new(
                codes::VALUE,
                format!("the fractions sum to {t}, not 1"),
                frac_e.span,
            )
            .label(format!("sum = {t}")),
        );
    }
    let phase = match b.get("phase") {
        None => ir::FeedPhase::Computed,
        Some(e) => match &e.kind {
            ExprKind::Name(n) if n.name == "vapour" || n.name == "vapor" => ir::FeedPhase::Vapour,
            ExprKind::Name(n) if n.name == "liquid" => ir::FeedPhase::Liquid,
            ExprKind::Name(n) if n.name == "computed" => ir::FeedPhase::Computed,
            _ => {
                problems.push(
                    Error::new(
                        codes::VALUE,
                        "a feed's phase is `vapour`, `liquid` or `computed`",
                        e.span,
                    )
                    .label("not a phase"),
                );
                ir::FeedPhase::Computed
            }
        },
    };
    let (t, p, flow) = (t?, p?, flow?);
    c.report_all(problems).map(|()| FeedSpec {
        phase,
        temperature: t,
        pressure: p,
        flow,
        basis,
        fractions,
        fraction_basis,
    })
}

/// A quantity that a spec, calculator or study can set: a block parameter or a feed attribute.
fn settable(
    c: &mut Checker,
    e: &Expr,
    names: &mut FlowNames,
    feeds: &[String],
) -> Option<(Quantity, Dim, bool)> {
    let mut sc = Scope {
        fields: Some(names),
        context: ScopeKind::Flowsheet,
        ..Default::default()
    };
    let v = c.eval(e, &mut sc)?;
    let Val::S(Sym {
        e: ir::Expr::Var { var },
        ty,
    }) = v
    else {
        c.error(Error::new(codes::TYPE, "expected a block parameter or a feed attribute, such as `B1.T_out` or `air.mass_flow`", e.span).label("not a settable quantity"));
        return None;
    };
    let q = names.quantities[var].clone();
    match &q {
        // Inside a flowsheet used as a block: a parameter of one of its blocks, or one of its
        // own feeds.
        Quantity::Block { block, field, .. } if block.index == UNRESOLVED => {
            let found = names.subs.iter().find_map(|sn| {
                let k = sn
                    .blocks
                    .iter()
                    .position(|(b, _)| format!("{}.{b}", sn.name) == block.name)?;
                Some((sn.blocks[k].1.clone(), sn.given[k].clone()))
            });
            let Some((unit, given)) = found else {
                return Some((q, ty.dim, ty.absolute));
            };
            if unit.results.iter().any(|r| r.name == *field) {
                c.error(Error::new(codes::STRUCTURE, format!("`{block}.{field}` is a result the unit computes; it cannot be varied or set"), e.span).label("a computed result").help("vary one of the unit's parameters instead"));
                return None;
            }
            if let Some(group) = units::signature(unit.implementation).group(field) {
                if !given.contains(field) {
                    let mode = group
                        .iter()
                        .find(|g| given.iter().any(|x| x == *g))
                        .copied()
                        .unwrap_or("another parameter");
                    c.error(Error::new(codes::STRUCTURE, format!("`{block}.{field}` is computed: block `{block}` is set by `{mode}`"), e.span).label("computed in this block's mode").help(format!("a block's mode is the parameter it is given: give `{block}` `{field}` instead of `{mode}` to vary it")));
                    return None;
                }
            }
        }
        Quantity::Stream { stream, attribute } if stream.index == UNRESOLVED => {
            let feed = names.subs.iter().any(|sn| {
                sn.feeds
                    .iter()
                    .any(|f| format!("{}.{f}", sn.name) == stream.name)
            });
            if !feed
                || !matches!(
                    attribute,
                    StreamAttr::T | StreamAttr::P | StreamAttr::MassFlow | StreamAttr::MolarFlow
                )
            {
                c.error(Error::new(codes::STRUCTURE, format!("`{stream}.{attribute}` is computed by the flowsheet; only feed conditions and block parameters can be varied or set"), e.span).label("a computed stream value").help("vary the parameter of the block that makes this stream"));
                return None;
            }
        }
        Quantity::Block { block, field, .. } => {
            let unit = &names.blocks.get(block.index)?.1;
            if unit.results.iter().any(|r| r.name == *field) {
                c.error(Error::new(codes::STRUCTURE, format!("`{block}.{field}` is a result the unit computes; it cannot be varied or set"), e.span).label("a computed result").help("vary one of the unit's parameters instead"));
                return None;
            }
            let given = names.given.get(block.index)?;
            if let Some(group) = units::signature(unit.implementation).group(field) {
                if !given.contains(field) {
                    let mode = group
                        .iter()
                        .find(|g| given.iter().any(|x| x == *g))
                        .copied()
                        .unwrap_or("another parameter");
                    c.error(Error::new(codes::STRUCTURE, format!("`{block}.{field}` is computed: block `{block}` is set by `{mode}`"), e.span).label("computed in this block's mode").help(format!("a block's mode is the parameter it is given: give `{block}` `{field}` instead of `{mode}` to vary it")));
                    return None;
                }
            }
        }
        Quantity::Stream { stream, attribute }
            if !feeds.contains(&stream.name)
                || !matches!(
                    attribute,
                    StreamAttr::T | StreamAttr::P | StreamAttr::MassFlow | StreamAttr::MolarFlow
                ) =>
        {
            c.error(Error::new(codes::STRUCTURE, format!("`{stream}.{attribute}` is computed by the flowsheet; only feed conditions and block parameters can be varied or set"), e.span).label("a computed stream value").help("vary the parameter of the block that makes this stream"));
            return None;
        }
        _ => {}
    }
    Some((q, ty.dim, ty.absolute))
}

fn flow_expr(c: &mut Checker, e: &Expr, names: &mut FlowNames) -> Option<Sym> {
    let mut sc = Scope {
        fields: Some(names),
        context: ScopeKind::Flowsheet,
        ..Default::default()
    };
    let v = c.eval(e, &mut sc)?;
    c.lift(v, e.span)
}

pub(super) fn check_flowsheet(c: &mut Checker, d: &Decl) -> Option<Flowsheet> {
    let stmts = block_of(c, d)?;
    let components: Vec<(String, f64)> = c
        .model
        .components
        .iter()
        .map(|k| (k.name.clone(), k.molar_mass))
        .collect();
    let mut names = FlowNames {
        streams: vec![],
        blocks: vec![],
        components,
        outputs: vec![],
        params: vec![],
        given: vec![],
        quantities: vec![],
        subs: vec![],
        energy: vec![],
        statistics: None,
    };
    let mut params: Vec<ir::Constant> = Vec::new();
    let mut seen: BTreeMap<String, Span> = BTreeMap::new();
    let mut stream_decls = Vec::new();
    // Interface streams (`inlet air`, `outlet gas`) by name.
    let mut inlet_names: Vec<String> = Vec::new();
    let mut outlet_names: Vec<String> = Vec::new();
    let mut block_decls = Vec::new();
    for s in stmts {
        if let StmtKind::Declare {
            kind,
            kind_span,
            items,
        } = &s.kind
        {
            for it in items {
                if let Some(prev) = seen.get(&it.name.name) {
                    c.error(
                        Error::new(
                            codes::DUPLICATE,
                            format!("`{}` is declared twice", it.name.name),
                            it.name.span,
                        )
                        .label("declared again")
                        .secondary(*prev, "first declared here"),
                    );
                    continue;
                }
                seen.insert(it.name.name.clone(), it.name.span);
                match kind {
                    DeclareKind::Stream | DeclareKind::Inlet | DeclareKind::Outlet => {
                        names.streams.push((it.name.name.clone(), it.name.span));
                        stream_decls.push(it);
                        match kind {
                            DeclareKind::Inlet => inlet_names.push(it.name.name.clone()),
                            DeclareKind::Outlet => {
                                if let Some(v) = &it.value {
                                    c.error(Error::new(codes::STRUCTURE, "an outlet of a flowsheet is made by its blocks; it has no feed conditions", v.span).label("not allowed here"));
                                }
                                outlet_names.push(it.name.name.clone())
                            }
                            _ => {}
                        }
                    }
                    DeclareKind::Block => block_decls.push(it),
                    DeclareKind::Param => {
                        if let Some(p) = local_param(c, it) {
                            names.params.push((p.name.clone(), p.dim, p.absolute));
                            params.push(p);
                        }
                    }
                    _ => {
                        c.error(Error::new(codes::STRUCTURE, format!("`{}` cannot appear in a flowsheet", kind.word()), *kind_span).label("not allowed in a flowsheet").note("a flowsheet declares `stream`s and `block`s, `spec`s, `calc`ulators and named outputs"));
                    }
                }
            }
        }
    }
    let mut streams = Vec::new();
    let mut feeds = Vec::new();
    for it in &stream_decls {
        // `stream q: W`: an energy stream.
        let mut unit = None;
        let mut estimate = None;
        let energy = match &it.unit {
            None => false,
            Some(u) => {
                if let Some(si) = c.resolve_unit(u) {
                    unit = Some((u.to_string(), si.scale));
                    if si.dim != dim(W) {
                        c.error(
                            Error::new(
                                codes::DIMENSION,
                                format!("an energy stream carries a power, so its unit is one of power; `{u}` is not"),
                                it.name.span,
                            )
                            .label("not a power")
                            .help(format!("write `stream {}: W` for an energy stream, or leave the unit out for a stream of material", it.name.name)),
                        );
                    }
                }
                true
            }
        };
        if energy && (inlet_names.contains(&it.name.name) || outlet_names.contains(&it.name.name)) {
            c.error(
                Error::new(
                    codes::STRUCTURE,
                    "a flowsheet's inlets and outlets are streams of material",
                    it.name.span,
                )
                .label("an energy port here")
                .help(
                    "read the power inside the flowsheet used as a block by its path, `F.q.power`",
                ),
            );
        }
        let f = match &it.value {
            Some(v) if energy => {
                c.error(
                    Error::new(
                        codes::STRUCTURE,
                        "an energy stream is made by a block's energy outlet; it has no feed conditions",
                        v.span,
                    )
                    .label("not allowed here"),
                );
                None
            }
            Some(v) if is_estimate(v) => {
                estimate = feed(c, v, &names);
                None
            }
            Some(v) => {
                let f = feed(c, v, &names);
                feeds.push(it.name.name.clone());
                f
            }
            None => None,
        };
        if energy {
            names.energy.push(it.name.name.clone());
        }
        streams.push(Stream {
            name: it.name.name.clone(),
            feed: f,
            estimate,
            energy,
            unit,
            span: it.name.span,
        });
    }
    // Blocks: each port bound to a stream; each stream made by at most one outlet and used by at
    // most one inlet.
    let mut ports = Ports::default();
    let mut blocks = Vec::new();
    let mut subs = Vec::new();
    let mut implicit = Vec::new();
    for it in &block_decls {
        match block(c, it, &mut names, &feeds, &mut ports, &mut implicit) {
            Some(Bound::Block(b)) => blocks.push(b),
            Some(Bound::Sub(s)) => {
                let child = c.model.get(&s.child).clone();
                let port_names: Vec<String> = child
                    .inlets
                    .iter()
                    .chain(&child.outlets)
                    .map(|p| p.name.clone())
                    .collect();
                names.subs.push(SubNames {
                    name: s.name.clone(),
                    streams: child
                        .streams
                        .iter()
                        .map(|x| x.name.clone())
                        .filter(|n| !port_names.contains(n))
                        .collect(),
                    ports: port_names
                        .iter()
                        .map(|p| {
                            let bound = s
                                .connections
                                .get(p)
                                .and_then(|v| v.first())
                                .map(|id| id.name.clone());
                            (p.clone(), bound)
                        })
                        .collect(),
                    blocks: child
                        .blocks
                        .iter()
                        .map(|b| (b.name.clone(), c.model.get(&b.unit).clone()))
                        .collect(),
                    outputs: child
                        .outputs
                        .iter()
                        .map(|(o, _)| (o.clone(), output_dim(c, &child, o)))
                        .collect(),
                    feeds: child
                        .streams
                        .iter()
                        .filter(|x| x.feed.is_some() && !port_names.contains(&x.name))
                        .map(|x| x.name.clone())
                        .collect(),
                    energy: child
                        .streams
                        .iter()
                        .filter(|x| x.energy)
                        .map(|x| x.name.clone())
                        .collect(),
                    given: child
                        .blocks
                        .iter()
                        .enumerate()
                        .map(|(k, b)| {
                            let u = c.model.get(&b.unit);
                            b.params
                                .keys()
                                .cloned()
                                .chain(
                                    u.energy_inlets
                                        .iter()
                                        .filter(|p| b.connections.contains_key(*p))
                                        .cloned(),
                                )
                                .chain(child.calculators.iter().filter_map(
                                    |calc| match &calc.target {
                                        Quantity::Block { block, field, .. }
                                            if block.index == k =>
                                        {
                                            Some(field.clone())
                                        }
                                        _ => None,
                                    },
                                ))
                                .collect()
                        })
                        .collect(),
                });
                subs.push(s)
            }
            None => {}
        }
    }
    for (s, sp) in &names.streams {
        // An inlet without feed conditions is supplied by the flowsheet that uses this one.
        if inlet_names.contains(s) && !feeds.contains(s) {
            continue;
        }
        if !ports.producer.contains_key(s) && !ports.consumer.contains_key(s) && !feeds.contains(s)
        {
            c.error(
                Error::new(
                    codes::STRUCTURE,
                    format!("stream `{s}` is not connected to any block"),
                    *sp,
                )
                .label("unused stream"),
            );
        } else if !ports.producer.contains_key(s) && !feeds.contains(s) {
            c.error(
                Error::new(
                    codes::STRUCTURE,
                    format!("stream `{s}` is neither a feed nor produced by a block"),
                    *sp,
                )
                .label("nothing makes this stream")
                .help(if names.energy.contains(s) {
                    format!("connect it to a block's energy outlet (`heat_out: {s}`, `power: {s}`)")
                } else if streams.iter().any(|x| &x.name == s && x.estimate.is_some()) {
                    format!("an estimate is a first value for a stream a block computes; a stream that enters the flowsheet is a feed: `stream {s} = feed(...)`")
                } else {
                    format!("give it feed conditions: `stream {s} = feed(...)`")
                }),
            );
        }
    }
    let mut specs = Vec::new();
    let mut calculators = implicit;
    let mut outputs = Vec::new();
    let mut solver = ir::SolverSettings::default();
    let mut table: Vec<ir::TableUnit> = Vec::new();
    let mut pending_units = Vec::new();
    let mut output_types: BTreeMap<String, (Dim, bool)> = BTreeMap::new();
    for s in stmts {
        match &s.kind {
            StmtKind::Declare { .. } => {}
            StmtKind::Spec {
                target,
                vary,
                lo,
                hi,
            } => {
                specs.extend(design_spec(c, s, target, vary, lo, hi, &mut names, &feeds));
            }
            StmtKind::Calc { target, value } => {
                calculators.extend(calculator(c, s, target, value, &mut names, &feeds));
            }
            StmtKind::Assign { target, value } => {
                if let ExprKind::Field { base, name } = &target.kind {
                    if matches!(&base.kind, ExprKind::Name(b) if b.name == "solver") {
                        solver_setting(c, name, value, &names, &mut solver);
                        continue;
                    }
                    if matches!(&base.kind, ExprKind::Name(b) if b.name == "table") {
                        // An output's unit waits until every output is known.
                        if !STREAM_COLUMNS.contains(&name.name.as_str()) {
                            pending_units.push((name, value));
                            continue;
                        }
                        table.extend(table_unit(c, name, value, None));
                        continue;
                    }
                }
                let ExprKind::Name(id) = &target.kind else {
                    c.error(
                        Error::new(
                            codes::STRUCTURE,
                            "a flowsheet output is named: `profit = ...`",
                            target.span,
                        )
                        .label("expected a name")
                        .help("set block parameters in the block's arguments, or with `calc`"),
                    );
                    continue;
                };
                if let Some(prev) = seen.get(&id.name) {
                    c.error(
                        Error::new(
                            codes::DUPLICATE,
                            format!("`{}` is declared twice", id.name),
                            id.span,
                        )
                        .label("declared again")
                        .secondary(*prev, "first declared here"),
                    );
                    continue;
                }
                seen.insert(id.name.clone(), id.span);
                if let Some(v) = flow_expr(c, value, &mut names) {
                    output_types.insert(id.name.clone(), (v.ty.dim, v.ty.absolute));
                    c.output_dims
                        .insert((d.name.name.clone(), id.name.clone()), v.ty.dim);
                    names.outputs.push(id.name.clone());
                    outputs.push((id.name.clone(), v.e));
                }
            }
            _ => {
                let hint = super::continuation_hint(s);
                c.error(Error::new(codes::STRUCTURE, "this statement cannot appear in a flowsheet", s.span).label("not allowed in a flowsheet").note("a flowsheet declares `stream`s and `block`s, `spec`s, `calc`ulators and named outputs").help_opt(hint));
            }
        }
    }
    for (name, value) in pending_units {
        table.extend(table_unit(c, name, value, Some(&output_types)));
    }
    c.stop_if_failed()?;
    let index_of = |n: &String| {
        let i = streams
            .iter()
            .position(|s: &Stream| &s.name == n)
            .expect("declared stream");
        ir::Id::new(i, n.clone())
    };
    let inlets = inlet_names.iter().map(index_of).collect();
    let outlets = outlet_names.iter().map(index_of).collect();
    for o in &outlet_names {
        if !ports.producer.contains_key(o) {
            let sp = names
                .streams
                .iter()
                .find(|s| &s.0 == o)
                .map(|s| s.1)
                .unwrap_or(d.name.span);
            c.error(
                Error::new(
                    codes::STRUCTURE,
                    format!("outlet `{o}` is not made by any block"),
                    sp,
                )
                .label("nothing makes this outlet"),
            );
        }
    }
    c.stop_if_failed()?;
    let mut fs = Flowsheet {
        name: d.name.name.clone(),
        quantities: names.quantities,
        streams,
        blocks,
        specs,
        calculators,
        outputs,
        params,
        inlets,
        outlets,
        solver,
        table,
        span: d.name.span,
    };
    for sub in subs {
        flatten(c, &mut fs, sub);
    }
    // Names that reach into a flowsheet used as a block, now that it is flattened.
    let streams: Vec<String> = fs.streams.iter().map(|x| x.name.clone()).collect();
    let blocks: Vec<String> = fs.blocks.iter().map(|x| x.name.clone()).collect();
    let relink = |q: &mut Quantity| match q {
        Quantity::Stream { stream, .. } if stream.index == UNRESOLVED => {
            if let Some(i) = streams.iter().position(|x| *x == stream.name) {
                stream.index = i;
            }
        }
        Quantity::Block { block, .. } if block.index == UNRESOLVED => {
            if let Some(i) = blocks.iter().position(|x| *x == block.name) {
                block.index = i;
            }
        }
        _ => {}
    };
    fs.quantities.iter_mut().for_each(relink);
    fs.specs.iter_mut().for_each(|s| relink(&mut s.vary));
    fs.calculators
        .iter_mut()
        .for_each(|k| relink(&mut k.target));
    resolve_flowsheet_slots(&c.model, &mut fs);
    c.stop_if_failed()?;
    Some(fs)
}

/// Whether an expression names a parameter, a stream or a block (so that its value can change
/// while the flowsheet is solved or studied), rather than only constants.
fn mentions_flowsheet_names(c: &Checker, e: &Expr, names: &FlowNames) -> bool {
    match &e.kind {
        ExprKind::Name(id) => {
            c.is_param(&id.name)
                || names.params.iter().any(|p| p.0 == id.name)
                || names.streams.iter().any(|s| s.0 == id.name)
        }
        ExprKind::Field { .. } => true,
        ExprKind::Number { .. } | ExprKind::Str(_) => false,
        ExprKind::Unary(_, a) | ExprKind::Transpose(a) => mentions_flowsheet_names(c, a, names),
        ExprKind::Binary(_, a, b) => {
            mentions_flowsheet_names(c, a, names) || mentions_flowsheet_names(c, b, names)
        }
        ExprKind::Call { args, .. } => args.iter().any(|a| match &a.value {
            crate::syntax::ast::ArgValue::Expr(x) => mentions_flowsheet_names(c, x, names),
            crate::syntax::ast::ArgValue::Binder(_) => true,
        }),
        ExprKind::Matrix(rows) => rows
            .iter()
            .flatten()
            .any(|x| mentions_flowsheet_names(c, x, names)),
        _ => true,
    }
}

/// A block of a flowsheet that is another flowsheet: its interface bound to this one's
/// streams and its parameters set.
struct SubFlowsheet {
    name: String,
    child: ir::Id<Flowsheet>,
    connections: BTreeMap<String, Vec<ir::Id<Stream>>>,
    params: BTreeMap<String, ir::Matrix>,
    span: Span,
}

/// What a block declaration binds: a unit operation, or a flowsheet used as a block.
enum Bound {
    Block(Block),
    Sub(SubFlowsheet),
}

/// Copies a flowsheet used as block `sub.name` into `fs`: its interface streams become the
/// streams they are bound to, its other streams, blocks, parameters and outputs are added
/// under qualified names (`F.s1`, `F.B1`), and its specs, calculators and preferred tears come
/// along with their quantities mapped.
fn flatten(c: &mut Checker, fs: &mut Flowsheet, sub: SubFlowsheet) {
    let child = c.model.get(&sub.child).clone();
    let q = |n: &str| format!("{}.{n}", sub.name);
    // Streams.
    let mut stream_map = Vec::new();
    for (k, st) in child.streams.iter().enumerate() {
        let port = child
            .inlets
            .iter()
            .chain(&child.outlets)
            .find(|p| p.index == k);
        match port
            .and_then(|p| sub.connections.get(&p.name))
            .and_then(|v| v.first())
        {
            Some(bound) => stream_map.push(bound.clone()),
            None => {
                fs.streams.push(Stream {
                    name: q(&st.name),
                    feed: st.feed.clone(),
                    estimate: st.estimate.clone(),
                    energy: st.energy,
                    unit: st.unit.clone(),
                    span: st.span,
                });
                stream_map.push(ir::Id::new(fs.streams.len() - 1, q(&st.name)));
            }
        }
    }
    // Blocks.
    let first_block = fs.blocks.len();
    for b in &child.blocks {
        fs.blocks.push(Block {
            name: q(&b.name),
            unit: b.unit.clone(),
            connections: b
                .connections
                .iter()
                .map(|(p, v)| {
                    (
                        p.clone(),
                        v.iter().map(|s| stream_map[s.index].clone()).collect(),
                    )
                })
                .collect(),
            params: b.params.clone(),
            span: b.span,
        });
    }
    // Parameters, with the values the block gives.
    for p in &child.params {
        let mut p = p.clone();
        if let Some(v) = sub.params.get(&p.name) {
            p.value = v.clone();
        }
        p.name = q(&p.name);
        fs.params.push(p);
    }
    let local: Vec<&str> = child.params.iter().map(|p| p.name.as_str()).collect();
    let outputs: Vec<&str> = child.outputs.iter().map(|o| o.0.as_str()).collect();
    let map_q = |x: &Quantity| -> Quantity {
        match x {
            Quantity::Stream { stream, attribute } => Quantity::Stream {
                stream: stream_map[stream.index].clone(),
                attribute: attribute.clone(),
            },
            Quantity::Block { block, field, slot } => Quantity::Block {
                block: ir::Id::new(first_block + block.index, q(&block.name)),
                field: field.clone(),
                slot: *slot,
            },
            Quantity::Output { name } if outputs.contains(&name.as_str()) => {
                Quantity::Output { name: q(name) }
            }
            Quantity::Param { name } if local.contains(&name.as_str()) => {
                Quantity::Param { name: q(name) }
            }
            other => other.clone(),
        }
    };
    // Quantities: each of the child's, mapped, as a slot of the parent.
    let mut slot_map = Vec::new();
    for x in &child.quantities {
        let m = map_q(x);
        let i = match fs.quantities.iter().position(|y| *y == m) {
            Some(i) => i,
            None => {
                fs.quantities.push(m);
                fs.quantities.len() - 1
            }
        };
        slot_map.push(i);
    }
    let re = |e: &ir::Expr| e.map_vars(&|v| slot_map[v]);
    let is_bound_port = |x: &Quantity| match x {
        Quantity::Stream { stream, .. } => child
            .inlets
            .iter()
            .any(|p| p.index == stream.index && sub.connections.contains_key(&p.name)),
        _ => false,
    };
    for s in &child.specs {
        if is_bound_port(&s.vary) {
            c.error(
                Error::new(
                    codes::STRUCTURE,
                    format!(
                        "a spec of `{}` varies one of its inlets, which `{}` supplies",
                        child.name, fs.name
                    ),
                    s.span,
                )
                .label("varies an inlet")
                .secondary(sub.span, "the flowsheet is used as a block here")
                .help("vary the feed or block in the flowsheet that makes this stream"),
            );
            continue;
        }
        fs.specs.push(ir::DesignSpec {
            target: re(&s.target),
            value: re(&s.value),
            vary: map_q(&s.vary),
            lo: s.lo,
            hi: s.hi,
            span: s.span,
        });
    }
    for k in &child.calculators {
        if is_bound_port(&k.target) {
            c.error(
                Error::new(
                    codes::STRUCTURE,
                    format!(
                        "a calculator of `{}` sets one of its inlets, which `{}` supplies",
                        child.name, fs.name
                    ),
                    k.span,
                )
                .label("sets an inlet")
                .secondary(sub.span, "the flowsheet is used as a block here"),
            );
            continue;
        }
        fs.calculators.push(ir::Calculator {
            target: map_q(&k.target),
            value: re(&k.value),
            span: k.span,
        });
    }
    for (n, e) in &child.outputs {
        let dm = output_dim(c, &child, n);
        c.output_dims.insert((fs.name.clone(), q(n)), dm);
        fs.outputs.push((q(n), re(e)));
        // The unit the child shows the output in, unless the parent says otherwise.
        if let Some(t) = child.table.iter().find(|t| t.output && &t.column == n) {
            if !fs.table.iter().any(|x| x.output && x.column == q(n)) {
                fs.table.push(ir::TableUnit {
                    column: q(n),
                    ..t.clone()
                });
            }
        }
    }
    for t in &child.solver.tears {
        let m = stream_map[t.index].clone();
        if !fs.solver.tears.contains(&m) {
            fs.solver.tears.push(m);
        }
    }
}

/// `param NAME: unit = value` in a flowsheet: a number in the declared unit, kept symbolic.
fn local_param(c: &mut Checker, it: &Declarator) -> Option<ir::Constant> {
    let Some(v) = &it.value else {
        c.error(
            Error::new(
                codes::MISSING_ARG,
                format!("parameter `{}` has no value", it.name.name),
                it.name.span,
            )
            .label("missing `= value`"),
        );
        return None;
    };
    let (dm, absolute) = match &it.unit {
        Some(u) => {
            let si = c.resolve_unit(u)?;
            (si.dim, si.absolute)
        }
        None => (Dim::NONE, false),
    };
    let n = c.num(v)?;
    if !n.m.is_scalar() {
        c.error(
            Error::new(
                codes::SHAPE,
                format!("parameter `{}` must be a number", it.name.name),
                v.span,
            )
            .label(n.shape_str()),
        );
        return None;
    }
    if !c.check_dim(&format!("`{}`", it.name.name), &dm, absolute, &n, v.span) {
        return None;
    }
    Some(ir::Constant {
        name: it.name.name.clone(),
        value: n.m,
        unit: dm.si(),
        absolute,
        param: true,
        dim: dm,
    })
}

/// `table.COLUMN = unit`: the unit a stream-table column is shown in, written as a unit
/// (`degC`, `bar`, `t/h`, `kmol/h`).
const STREAM_COLUMNS: [&str; 4] = ["T", "P", "molar_flow", "mass_flow"];

/// `table.T = degC` (a column of the stream table) or `table.profit = USD/day` (an output):
/// the unit reports show it in. `outputs` holds each output's dimension and whether it is an
/// absolute temperature.
fn table_unit(
    c: &mut Checker,
    column: &Ident,
    value: &Expr,
    outputs: Option<&BTreeMap<String, (Dim, bool)>>,
) -> Option<ir::TableUnit> {
    let (want, absolute) = match column.name.as_str() {
        "T" => (Dim::base(3), true),
        "P" => (dim(PA), false),
        "molar_flow" => (dim(MOL_PER_S), false),
        "mass_flow" => (dim(KG_PER_S), false),
        other => match outputs.and_then(|o| o.get(other)) {
            Some((d, a)) => (*d, *a),
            None => {
                let known: Vec<&str> = STREAM_COLUMNS
                    .iter()
                    .copied()
                    .chain(
                        outputs
                            .into_iter()
                            .flat_map(|o| o.keys().map(String::as_str)),
                    )
                    .collect();
                let hint = crate::base::suggest::closest(other, known)
                    .map(|s| format!("did you mean `{s}`?"));
                c.error(
                    Error::new(
                        codes::UNKNOWN_FIELD,
                        format!("the stream table has no column `{other}`, and the flowsheet no output `{other}`"),
                        column.span,
                    )
                    .label("unknown column")
                    .note("the stream table's columns with units are `T`, `P`, `molar_flow`, `mass_flow`; an output is shown in a unit by `table.name = unit`")
                    .help_opt(hint),
                );
                return None;
            }
        },
    };
    // The value is a unit written as an expression of unit symbols.
    fn factors(e: &Expr, sign: i32, out: &mut Vec<crate::syntax::ast::UnitFactor>) -> bool {
        use crate::syntax::ast::BinOp;
        match &e.kind {
            ExprKind::Name(id) => {
                out.push(crate::syntax::ast::UnitFactor {
                    symbol: id.name.clone(),
                    num: sign,
                    den: 1,
                    span: id.span,
                });
                true
            }
            ExprKind::Binary(BinOp::Mul, a, b) => factors(a, sign, out) && factors(b, sign, out),
            ExprKind::Binary(BinOp::Div, a, b) => factors(a, sign, out) && factors(b, -sign, out),
            ExprKind::Binary(BinOp::Pow, a, b) => match (&a.kind, &b.kind) {
                (ExprKind::Name(id), ExprKind::Number { value, unit: None })
                    if value.fract() == 0.0 =>
                {
                    out.push(crate::syntax::ast::UnitFactor {
                        symbol: id.name.clone(),
                        num: sign * (*value as i32),
                        den: 1,
                        span: id.span,
                    });
                    true
                }
                _ => false,
            },
            _ => false,
        }
    }
    let mut fs = Vec::new();
    if !factors(value, 1, &mut fs) {
        c.error(
            Error::new(
                codes::TYPE,
                "expected a unit, such as `degC`, `bar` or `t/h`",
                value.span,
            )
            .label("not a unit"),
        );
        return None;
    }
    let u = crate::syntax::ast::UnitExpr {
        factors: fs,
        span: value.span,
    };
    let si = c.resolve_unit(&u)?;
    if si.dim != want || (want.is_temperature() && si.absolute != absolute) {
        c.error(
            Error::new(
                codes::DIMENSION,
                format!(
                    "{} `{}` is in {}, but `{u}` is in {}",
                    if STREAM_COLUMNS.contains(&column.name.as_str()) {
                        "column"
                    } else {
                        "output"
                    },
                    column.name,
                    want,
                    si.dim
                ),
                value.span,
            )
            .label("a unit of another quantity"),
        );
        return None;
    }
    Some(ir::TableUnit {
        column: column.name.clone(),
        unit: u.to_string(),
        scale: si.scale,
        // Shown values v give SI = v scale + offset (the unit's own offset is added before
        // its scale).
        offset: si.offset * si.scale,
        output: !STREAM_COLUMNS.contains(&column.name.as_str()),
        dim: Some(want),
    })
}

const SOLVER_SETTINGS: [&str; 8] = [
    "tolerance",
    "max_iterations",
    "accelerator",
    "wegstein_bounds",
    "tear",
    "spec_tolerance",
    "spec_max_iterations",
    "specs",
];

/// `solver.NAME = value` in a flowsheet.
fn solver_setting(
    c: &mut Checker,
    name: &Ident,
    value: &Expr,
    names: &FlowNames,
    out: &mut ir::SolverSettings,
) {
    let tolerance = |c: &mut Checker, what: &str| -> Option<f64> {
        let v = c.scalar_of(value, what, &Dim::NONE, false)?;
        if !(v > 0.0 && v < 1.0) {
            c.error(
                Error::new(
                    codes::VALUE,
                    format!("{what} must be between 0 and 1, found {v}"),
                    value.span,
                )
                .label("not a relative tolerance"),
            );
            return None;
        }
        Some(v)
    };
    match name.name.as_str() {
        "tolerance" => out.tolerance = tolerance(c, "`solver.tolerance`"),
        "spec_tolerance" => out.spec_tolerance = tolerance(c, "`solver.spec_tolerance`"),
        "max_iterations" => out.max_iterations = c.count_of(value, "`solver.max_iterations`", 1),
        "spec_max_iterations" => {
            out.spec_max_iterations = c.count_of(value, "`solver.spec_max_iterations`", 1)
        }
        "specs" => match &value.kind {
            ExprKind::Name(m) if m.name == "around" => out.specs_with_tears = Some(false),
            ExprKind::Name(m) if m.name == "with_tears" => out.specs_with_tears = Some(true),
            _ => {
                c.error(
                    Error::new(
                        codes::VALUE,
                        "`solver.specs` is `around` (each spec around the converged flowsheet) or `with_tears` (the specs and the tears in one iteration)",
                        value.span,
                    )
                    .label("not `around` or `with_tears`"),
                );
            }
        },
        "accelerator" => {
            let a = match &value.kind {
                ExprKind::Name(m) => Some(m.name.clone()),
                _ => c.string_of(value, "`solver.accelerator`"),
            };
            if let Some(a) = a {
                match ir::Accelerator::from_name(&a) {
                    Some(acc) => out.accelerator = Some(acc),
                    None => {
                        c.error(
                            Error::new(
                                codes::VALUE,
                                format!("unknown accelerator `{a}`"),
                                value.span,
                            )
                            .label("expected `broyden`, `wegstein` or `direct`"),
                        );
                    }
                }
            }
        }
        "wegstein_bounds" => {
            let Some(v) = c.vector_of(
                value,
                "`solver.wegstein_bounds`",
                Some(2),
                &Dim::NONE,
                false,
                None,
            ) else {
                return;
            };
            if !(v[0] < v[1] && v[1] < 1.0) {
                c.error(
                    Error::new(
                        codes::VALUE,
                        format!(
                            "Wegstein's bounds must satisfy q_min < q_max < 1, found [{}, {}]",
                            fmt_number(v[0]),
                            fmt_number(v[1])
                        ),
                        value.span,
                    )
                    .label("not a bound on q")
                    .note("q < 0 accelerates, 0 < q < 1 damps; the default is [-5, 0]"),
                );
                return;
            }
            out.wegstein_bounds = Some((v[0], v[1]));
        }
        "tear" => {
            let items: Vec<&Expr> = match &value.kind {
                ExprKind::Matrix(rows) => rows.iter().flatten().collect(),
                _ => vec![value],
            };
            for it in items {
                let ExprKind::Name(sid) = &it.kind else {
                    c.error(
                        Error::new(codes::TYPE, "`solver.tear` lists stream names", it.span)
                            .label("not a stream"),
                    );
                    continue;
                };
                match names.streams.iter().position(|(s, _)| *s == sid.name) {
                    Some(i) => out.tears.push(ir::Id::new(i, sid.name.clone())),
                    None => {
                        let hint = crate::base::suggest::closest(
                            &sid.name,
                            names.streams.iter().map(|(s, _)| s.as_str()),
                        )
                        .map(|s| format!("did you mean `{s}`?"));
                        c.error(
                            Error::new(
                                codes::UNDEFINED,
                                format!("cannot find stream `{}`", sid.name),
                                sid.span,
                            )
                            .label("not a stream of this flowsheet")
                            .help_opt(hint),
                        );
                    }
                }
            }
        }
        other => {
            let hint = crate::base::suggest::closest(other, SOLVER_SETTINGS)
                .map(|s| format!("did you mean `{s}`?"));
            c.error(
                Error::new(
                    codes::UNKNOWN_FIELD,
                    format!("the flowsheet solver has no setting `{other}`"),
                    name.span,
                )
                .label("unknown setting")
                .note(format!(
                    "the settings are {}",
                    SOLVER_SETTINGS.map(|s| format!("`{s}`")).join(", ")
                ))
                .help_opt(hint),
            );
        }
    }
}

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

fn distribution(c: &mut Checker, e: &Expr, want: &Dim, absolute: bool) -> Option<Distribution> {
    let ExprKind::Call { callee, args } = &e.kind else {
        c.error(
            Error::new(
                codes::TYPE,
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
            let b = c.bind(f, args, NORMAL, e.span)?;
            let mean = q(c, b.get("mean"), "the mean")?;
            let sd = match (b.get("sd"), b.get("rsd")) {
                (Some(s), None) => c.scalar_of(s, "the standard deviation", want, false)?,
                (None, Some(r)) => {
                    c.scalar_of(r, "the relative standard deviation", &Dim::NONE, false)?
                        * mean.abs()
                }
                _ => {
                    c.error(
                        Error::new(
                            codes::MISSING_ARG,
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
                        codes::VALUE,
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
                    Error::new(codes::VALUE, "a lognormal needs a positive mean", e.span)
                        .label(format!("mean = {mean}"))
                        .help("a quantity that can be zero or negative is `normal`"),
                );
                return None;
            }
            if min >= max || (sd > 0.0 && !(min < mean + 8.0 * sd && max > mean - 8.0 * sd)) {
                c.error(
                    Error::new(codes::VALUE, "the truncation leaves no probability", e.span)
                        .label(format!(
                            "[{min}, {max}] in SI units, against mean {mean} and sd {sd}"
                        ))
                        .note(
                            "`min` and `max` bound the samples; they must overlap the distribution",
                        ),
                );
                return None;
            }
            Some(if lognormal {
                Distribution::Lognormal { mean, sd, min, max }
            } else {
                Distribution::Normal { mean, sd, min, max }
            })
        }
        "uniform" => {
            let b = c.bind(f, args, UNIFORM, e.span)?;
            let lo = q(c, b.get("lo"), "`lo`")?;
            let hi = q(c, b.get("hi"), "`hi`")?;
            if lo > hi {
                c.error(
                    Error::new(codes::VALUE, "`lo` is above `hi`", e.span).label("empty range"),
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
                        codes::VALUE,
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
                    codes::UNDEFINED,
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

pub(super) fn check_study(c: &mut Checker, d: &Decl) -> Option<Study> {
    let stmts = block_of(c, d)?;
    let Some(on) = &d.on else {
        c.error(
            Error::new(
                codes::MISSING_ARG,
                format!(
                    "study `{}` does not say which flowsheet it studies",
                    d.name.name
                ),
                d.name.span,
            )
            .label(format!(
                "write `study {} on flowsheet_name {{ ... }}`",
                d.name.name
            )),
        );
        return None;
    };
    let on_expr = Expr {
        kind: ExprKind::Name(on.clone()),
        span: on.span,
    };
    let fs_name = c.expect_ref(&on_expr, DeclKind::Flowsheet)?;
    let fs_id = c.model.find::<Flowsheet>(&fs_name)?;
    let fs = c.model.get(&fs_id).clone();
    let components: Vec<(String, f64)> = c
        .model
        .components
        .iter()
        .map(|k| (k.name.clone(), k.molar_mass))
        .collect();
    let blocks = fs
        .blocks
        .iter()
        .map(|b| (b.name.clone(), c.model.get(&b.unit).clone()))
        .collect();
    let mut names = FlowNames {
        streams: fs
            .streams
            .iter()
            .map(|s| (s.name.clone(), s.span))
            .collect(),
        blocks,
        components,
        outputs: fs.outputs.iter().map(|o| o.0.clone()).collect(),
        params: fs
            .params
            .iter()
            .map(|p| (p.name.clone(), p.dim, p.absolute))
            .collect(),
        given: fs
            .blocks
            .iter()
            .map(|b| b.params.keys().cloned().collect())
            .collect(),
        quantities: vec![],
        subs: vec![],
        energy: fs
            .streams
            .iter()
            .filter(|x| x.energy)
            .map(|x| x.name.clone())
            .collect(),
        statistics: Some(vec![]),
    };
    let feeds: Vec<String> = fs
        .streams
        .iter()
        .filter(|s| s.feed.is_some())
        .map(|s| s.name.clone())
        .collect();
    let mut study = Study {
        name: d.name.name.clone(),
        flowsheet: fs_id,
        quantities: vec![],
        vary: vec![],
        samples: vec![],
        sample_units: vec![],
        objective: None,
        constraints: vec![],
        report: vec![],
        objective_dim: None,
        report_dims: vec![],
        runs: None,
        seed: None,
        method: None,
        tolerance: None,
        statistics: vec![],
        latin_hypercube: false,
        cases: vec![],
        start: None,
        span: d.name.span,
    };
    let mut spans = ShapeSpans::default();
    for s in stmts {
        match &s.kind {
            StmtKind::Vary { target, range } => {
                if let Some(v) = study_vary(c, target, range, &mut names, &feeds) {
                    study.vary.push(v);
                    spans.vary.push(s.span);
                }
            }
            StmtKind::Sample { target, dist } => {
                let Some((q, vd, vabs)) = study_target(c, target, &mut names, &feeds) else {
                    continue;
                };
                if let Some(dd) = distribution(c, dist, &vd, vabs) {
                    study.samples.push((q, dd));
                    spans.samples.push(s.span);
                    // The unit of the first argument (the mean or the lower limit).
                    let first = match &dist.kind {
                        ExprKind::Call { args, .. } => args.first().and_then(|a| match &a.value {
                            crate::syntax::ast::ArgValue::Expr(e) => Some(e.clone()),
                            _ => None,
                        }),
                        _ => None,
                    };
                    let u = first.and_then(|e| display_unit(c, &e));
                    study.sample_units.push(u);
                }
            }
            StmtKind::Case { name, values } => {
                if study.cases.iter().any(|k| k.name == name.name) {
                    c.error(
                        Error::new(
                            codes::DUPLICATE,
                            format!("case `{}` is defined twice", name.name),
                            name.span,
                        )
                        .label("second definition"),
                    );
                    continue;
                }
                let mut vals: Vec<(Quantity, f64)> = Vec::new();
                for (target, value) in values {
                    let Some((q, vd, vabs)) = study_target(c, target, &mut names, &feeds) else {
                        continue;
                    };
                    if vals.iter().any(|v| v.0 == q) {
                        c.error(
                            Error::new(
                                codes::DUPLICATE,
                                "this case sets the quantity twice",
                                target.span,
                            )
                            .label("set again"),
                        );
                        continue;
                    }
                    if let Some(v) = c.scalar_of(value, "the value", &vd, vabs) {
                        vals.push((q, v));
                    }
                }
                study.cases.push(ir::Case {
                    name: name.name.clone(),
                    values: vals,
                    span: name.span,
                });
            }
            StmtKind::Objective { sense, kind, expr } => {
                if let Some((_, ksp)) = kind {
                    c.error(
                        Error::new(
                            codes::STRUCTURE,
                            "a flowsheet study's objective has no robust kind",
                            *ksp,
                        )
                        .label("not allowed here"),
                    );
                    continue;
                }
                if study.objective.is_some() {
                    c.error(
                        Error::new(codes::DUPLICATE, "a study has one objective", s.span)
                            .label("second objective"),
                    );
                    continue;
                }
                if let Some(v) = study_expr(c, expr, &mut names, &fs) {
                    study.objective_dim = Some(v.ty.dim);
                    study.objective = Some((*sense, v.e));
                    spans.objective = Some(s.span);
                }
            }
            StmtKind::Constraint {
                label: _,
                binders,
                expr,
            } if binders.is_empty() => {
                let ExprKind::Compare(ops, cmp) = &expr.kind else {
                    c.error(
                        Error::new(
                            codes::STRUCTURE,
                            "expected a constraint such as `vent.x_SO2 <= 100 ppm`",
                            expr.span,
                        )
                        .label("not a constraint"),
                    );
                    continue;
                };
                let vals: Vec<Option<Sym>> = ops
                    .iter()
                    .map(|o| study_expr(c, o, &mut names, &fs))
                    .collect();
                for (k, (op, opsp)) in cmp.iter().enumerate() {
                    let (Some(l), Some(r)) = (vals[k].clone(), vals[k + 1].clone()) else {
                        continue;
                    };
                    if !super::check_comparable(c, &l, &r, *opsp, ops[k].span, ops[k + 1].span) {
                        continue;
                    }
                    match op {
                        CmpOp::Le | CmpOp::Lt => {
                            study.constraints.push((l.e, r.e));
                            spans.constraints.push(s.span);
                        }
                        CmpOp::Ge | CmpOp::Gt => {
                            study.constraints.push((r.e, l.e));
                            spans.constraints.push(s.span);
                        }
                        _ => {
                            c.error(
                                Error::new(
                                    codes::UNSUPPORTED,
                                    "a study constraint is an inequality",
                                    *opsp,
                                )
                                .label("use `<=` or `>=`"),
                            );
                        }
                    }
                }
            }
            StmtKind::Report(es) => {
                for e in es {
                    if let Some(v) = study_expr(c, e, &mut names, &fs) {
                        study.report_dims.push(v.ty.dim);
                        study.report.push(v.e);
                        spans.report.push(e.span);
                    }
                }
            }
            StmtKind::Assign { target, value } => {
                study_setting(c, target, value, &mut study);
            }
            _ => {
                c.error(Error::new(codes::STRUCTURE, "this statement cannot appear in a study", s.span).label("not allowed in a study").note("a study has `vary`, `sample`, `case`, an objective, constraints, `report`, and the settings `runs`, `seed`, `method`, `sampling`, `start`, `tolerance`"));
            }
        }
    }
    c.stop_if_failed()?;
    study.statistics = names.statistics.take().unwrap_or_default();
    study.quantities = names.quantities;
    check_study_shape(c, &mut study, &fs, &spans);
    resolve_study_slots(&c.model, &fs, &mut study);
    c.stop_if_failed()?;
    Some(study)
}

/// Where a study's statements are, for the errors of [`check_study_shape`].
#[derive(Default)]
struct ShapeSpans {
    objective: Option<Span>,
    vary: Vec<Span>,
    samples: Vec<Span>,
    constraints: Vec<Span>,
    report: Vec<Span>,
}

/// The rules that tie a study's parts together (ARCHITECTURE.md, "Studies"): what its method
/// needs, and where statistics over the samples belong.
fn check_study_shape(c: &mut Checker, study: &mut Study, fs: &Flowsheet, spans: &ShapeSpans) {
    let sp = study.span;
    let stat_slots: Vec<usize> = study.statistics.iter().map(|s| s.slot).collect();
    let kinds = |e: &ir::Expr| -> (bool, bool) {
        let vars = e.vars();
        (
            vars.iter().any(|v| stat_slots.contains(v)),
            vars.iter().any(|v| !stat_slots.contains(v)),
        )
    };
    let sampled = !study.samples.is_empty();
    let method = study.method.unwrap_or(if study.objective.is_some() {
        StudyMethod::PatternSearch
    } else if sampled {
        StudyMethod::MonteCarlo
    } else {
        StudyMethod::OneAtATime
    });
    study.method = Some(method);
    let fail_at = |c: &mut Checker, at: Option<Span>, msg: String, help: &str| {
        let (span, label) = match at {
            Some(s) => (s, "here"),
            None => (sp, "in this study"),
        };
        c.error(
            Error::new(codes::STRUCTURE, msg, span)
                .label(label)
                .help(help.to_string()),
        );
    };
    let fail = |c: &mut Checker, msg: String, help: &str| fail_at(c, None, msg, help);
    let obj_at = spans.objective;
    if let Some((_, obj)) = &study.objective {
        if !method.optimises() {
            fail_at(
                c,
                obj_at,
                format!("a study with an objective searches, but its method is `{}`", method.name()),
                "write `method = pattern_search` or `method = cobyla`, or drop the objective to sweep",
            );
        }
        let (stats, plain) = kinds(obj);
        if sampled && plain {
            fail_at(
                c,
                obj_at,
                "with samples, the objective is a statistic over them".into(),
                "write `maximize mean(profit)`, `minimize std(profit)`, `maximize mean(profit) - 2 * std(profit)` or `maximize quantile(profit, 5 %)`",
            );
        }
        if !sampled && stats {
            fail_at(
                c,
                obj_at,
                "the objective takes a statistic, but the study samples nothing".into(),
                "add `sample` lines, or optimise the quantity itself",
            );
        }
        if study.vary.is_empty() {
            fail(
                c,
                "an optimisation needs decision variables".into(),
                "add `vary x within [lo, hi]`",
            );
        }
    } else {
        if method.optimises() {
            fail(
                c,
                format!(
                    "method `{}` optimises, but the study has no objective",
                    method.name()
                ),
                "add `maximize ...` or `minimize ...`",
            );
        }
        if method == StudyMethod::MonteCarlo && !sampled {
            fail(
                c,
                "a Monte-Carlo study samples something".into(),
                "add `sample x ~ normal(mean: ..., rsd: ...)`",
            );
        }
        if !sampled && study.vary.is_empty() && study.cases.is_empty() {
            fail(
                c,
                "this study varies and samples nothing".into(),
                "add `vary x from a to b steps n`, `sample x ~ ...` or a `case`",
            );
        }
        for (k, v) in study.vary.iter().enumerate() {
            if matches!(v.range, ir::VaryKind::Within { .. }) {
                fail_at(
                    c,
                    spans.vary.get(k).copied(),
                    "a sweep evaluates levels: `vary ... within [lo, hi]` gives none".into(),
                    "write `vary x from lo to hi steps n` (n levels, both ends included)",
                );
                break;
            }
        }
    }
    for (k, (lhs, rhs)) in study.constraints.iter().enumerate() {
        let (s1, p1) = kinds(lhs);
        let (s2, p2) = kinds(rhs);
        if (s1 || s2) && (p1 || p2) {
            fail_at(
                c,
                spans.constraints.get(k).copied(),
                "a constraint mixes a statistic with a per-sample quantity".into(),
                "a constraint holds in every sample (`vent.x_SO2 <= 100 ppm`) or on statistics (`prob(vent.x_SO2 > 100 ppm) <= 5 %`)",
            );
        }
    }
    for (k, r) in study.report.iter().enumerate() {
        if kinds(r).0 {
            fail_at(
                c,
                spans.report.get(k).copied(),
                "a report lists per-sample quantities; their statistics are reported for each"
                    .into(),
                "report `profit`: the study gives its mean, standard deviation, quantiles and CVaR",
            );
        }
    }
    if !sampled && (study.runs.is_some() || study.seed.is_some() || study.latin_hypercube) {
        fail(
            c,
            "`runs`, `seed` and `sampling` are about samples, but the study samples nothing".into(),
            "add `sample x ~ ...`, or drop the setting",
        );
    }
    let objective_stats = study.objective.as_ref().is_some_and(|(_, e)| kinds(e).0);
    if !sampled && !study.statistics.is_empty() && !objective_stats {
        fail(c, "a statistic needs samples".into(), "add `sample` lines");
    }
    // Each quantity is set one way.
    let name_of = |q: &Quantity| match q {
        Quantity::Stream { stream, attribute } => format!("{}.{attribute}", stream.name),
        Quantity::Block { block, field, .. } => format!("{}.{field}", block.name),
        Quantity::Output { name } | Quantity::Param { name } => name.clone(),
    };
    let mut set: Vec<(&Quantity, Option<Span>)> = Vec::new();
    for (k, v) in study.vary.iter().enumerate() {
        set.push((&v.target, spans.vary.get(k).copied()));
    }
    for (k, (q, _)) in study.samples.iter().enumerate() {
        set.push((q, spans.samples.get(k).copied()));
    }
    for (i, (q, at)) in set.iter().enumerate() {
        if set[..i].iter().any(|(p, _)| p == q) {
            fail_at(
                c,
                *at,
                format!("the study varies or samples `{}` twice", name_of(q)),
                "vary a quantity or sample it, once",
            );
        }
    }
    // A study may not set what a design spec adjusts.
    let case_values = study
        .cases
        .iter()
        .flat_map(|k| k.values.iter().map(|v| &v.0));
    for v in study
        .vary
        .iter()
        .map(|v| &v.target)
        .chain(study.samples.iter().map(|s| &s.0))
        .chain(case_values)
    {
        if let Some(spec) = fs.specs.iter().find(|s| s.vary == *v) {
            c.error(
                Error::new(
                    codes::STRUCTURE,
                    "the study sets a quantity that a design spec adjusts",
                    sp,
                )
                .label("in this study")
                .secondary(spec.span, "this spec varies it")
                .help("vary the spec's target instead, or drop the spec"),
            );
        }
    }
}

/// What a study's `sample` or `case` line sets: a parameter (the flowsheet's or the model's), a
/// feed attribute or a block parameter, with its dimension and whether it is an absolute
/// temperature.
fn study_target(
    c: &mut Checker,
    target: &Expr,
    names: &mut FlowNames,
    feeds: &[String],
) -> Option<(Quantity, Dim, bool)> {
    match &target.kind {
        ExprKind::Name(id) if names.params.iter().any(|p| p.0 == id.name) => {
            let (_, dm, absolute) = names.params.iter().find(|p| p.0 == id.name).cloned()?;
            Some((
                Quantity::Param {
                    name: id.name.clone(),
                },
                dm,
                absolute,
            ))
        }
        ExprKind::Name(id) if c.is_param(&id.name) => {
            let mut sc = Scope::default();
            let n = c.eval_num(target, &mut sc)?;
            Some((
                Quantity::Param {
                    name: id.name.clone(),
                },
                n.dim,
                n.absolute,
            ))
        }
        ExprKind::Name(id) if c.global_kind(&id.name).as_deref() == Some("a constant") => {
            c.error(
                Error::new(
                    codes::STRUCTURE,
                    format!(
                        "`{}` is a constant, which is folded where it is used; a study cannot change it",
                        id.name
                    ),
                    id.span,
                )
                .label("a constant")
                .help(format!("declare it `param {} = ...` to sample it", id.name)),
            );
            None
        }
        _ => settable(c, target, names, feeds),
    }
}

/// An expression of a study: flowsheet quantities, the flowsheet's named outputs, constants.
fn study_expr(c: &mut Checker, e: &Expr, names: &mut FlowNames, fs: &Flowsheet) -> Option<Sym> {
    // Named outputs of the flowsheet are plain names here.
    let outputs: Vec<String> = fs.outputs.iter().map(|o| o.0.clone()).collect();
    let mut vars = Vec::new();
    for o in &outputs {
        let id = names.slot(Quantity::Output { name: o.clone() });
        vars.push(crate::check::eval::LocalVar {
            name: o.clone(),
            ty: Ty::scalar(output_dim(c, fs, o), false),
            span: fs.span,
            id,
            shape: vec![],
        });
    }
    let mut sc = Scope {
        vars,
        fields: Some(names),
        context: ScopeKind::Study,
        ..Default::default()
    };
    let v = c.eval(e, &mut sc)?;
    c.lift(v, e.span)
}

/// The dimension of a named flowsheet output, recorded when the flowsheet was checked.
fn output_dim(c: &Checker, fs: &Flowsheet, name: &str) -> Dim {
    c.output_dims
        .get(&(fs.name.clone(), name.to_string()))
        .copied()
        .unwrap_or(Dim::NONE)
}

/// The ports each stream is connected to, by stream name.
#[derive(Default)]
struct Ports {
    producer: BTreeMap<String, Span>,
    consumer: BTreeMap<String, Span>,
}

/// One block: its unit, each port bound to a stream of the flowsheet (each stream made by at
/// most one outlet and used by at most one inlet), and its parameters in SI.
fn block(
    c: &mut Checker,
    it: &Declarator,
    names: &mut FlowNames,
    feeds: &[String],
    ports: &mut Ports,
    implicit: &mut Vec<Calculator>,
) -> Option<Bound> {
    let mut symbolic: Vec<String> = Vec::new();
    let Some(Expr {
        kind: ExprKind::Call { callee, args },
        span,
    }) = &it.value
    else {
        c.error(
            Error::new(
                codes::MISSING_ARG,
                format!(
                    "block `{}` needs a unit: `block {} = Unit(port: stream, param: value)`",
                    it.name.name, it.name.name
                ),
                it.name.span,
            )
            .label("no unit given"),
        );
        return None;
    };
    let is_flowsheet = matches!(&callee.kind, ExprKind::Name(n) if c.global_kind(&n.name).as_deref() == Some("a flowsheet"));
    let (unit, unit_id, child) = if is_flowsheet {
        let name = c.expect_ref(callee, DeclKind::Flowsheet)?;
        // A flowsheet that failed its own check is already reported.
        let child_id = c.model.find::<Flowsheet>(&name)?;
        let child = c.model.get(&child_id);
        // Its interface as a unit: inlets and outlets, and its own parameters with their values
        // as defaults.
        let unit = UnitOp {
            name: child.name.clone(),
            implementation: Implementation::Equations,
            inlets: child.inlets.iter().map(|s| s.name.clone()).collect(),
            outlets: child.outlets.iter().map(|s| s.name.clone()).collect(),
            energy_inlets: vec![],
            energy_outlets: vec![],
            params: child
                .params
                .iter()
                .map(|p| UnitParam {
                    name: p.name.clone(),
                    unit: p.unit.clone(),
                    dim: p.dim,
                    absolute: p.absolute,
                    default: Some(p.value.clone()),
                })
                .collect(),
            results: vec![],
            equations: None,
            span: child.span,
        };
        (unit, None, Some(child_id))
    } else {
        let unit_name = c.expect_ref(callee, DeclKind::Unit)?;
        // A unit that failed its own check is already reported.
        let unit_id = c.model.find::<UnitOp>(&unit_name)?;
        (c.model.get(&unit_id).clone(), Some(unit_id), None)
    };
    let ExprKind::Name(f) = &callee.kind else {
        return None;
    };
    let modes = units::signature(unit.implementation);
    let sig: Vec<(&str, bool)> = unit
        .inlets
        .iter()
        .chain(unit.outlets.iter())
        .map(|p| (p.as_str(), true))
        .chain(
            unit.energy_inlets
                .iter()
                .chain(unit.energy_outlets.iter())
                .map(|p| (p.as_str(), false)),
        )
        .chain(unit.params.iter().map(|p| {
            (
                p.name.as_str(),
                p.default.is_none()
                    && modes.group(&p.name).is_none()
                    && !modes.optional.contains(&p.name.as_str()),
            )
        }))
        .collect();
    let b = c.bind(f, args, &sig, *span)?;
    // Exactly one parameter of each mode group.
    for group in modes.one_of {
        let given: Vec<&str> = group
            .iter()
            .copied()
            .filter(|p| b.get(p).is_some())
            .collect();
        let list = group
            .iter()
            .map(|p| format!("`{p}`"))
            .collect::<Vec<_>>()
            .join(", ");
        if given.len() != 1 {
            let mut e = Error::new(
                codes::MISSING_ARG,
                if given.is_empty() {
                    format!("block `{}` needs one of {list}", it.name.name)
                } else {
                    format!("block `{}` takes one of {list}, not several", it.name.name)
                },
                if given.is_empty() {
                    *span
                } else {
                    b.get(given[1]).map_or(*span, |e| e.span)
                },
            )
            .label(if given.is_empty() {
                "no mode given"
            } else {
                "a second mode"
            })
            .note(format!(
                "`{}` computes from exactly one of {list}",
                unit.name
            ));
            if given.len() > 1 {
                e = e.secondary(
                    b.get(given[0]).map_or(*span, |e| e.span),
                    "first given here",
                );
            }
            c.error(e);
        }
    }
    let mut connections = BTreeMap::new();
    let mut params = BTreeMap::new();
    for port in unit
        .inlets
        .iter()
        .chain(unit.outlets.iter())
        .chain(unit.energy_inlets.iter())
        .chain(unit.energy_outlets.iter())
    {
        let Some(pe) = b.get(port) else { continue };
        let energy_port = unit.energy_inlets.contains(port) || unit.energy_outlets.contains(port);
        // A port of several streams takes a list `[s1, s2, ...]` (or one stream); any other
        // port takes one stream.
        let many = modes.many.contains(&port.as_str());
        let items: Vec<&Expr> = match (&pe.kind, many) {
            (ExprKind::Matrix(rows), true) => rows.iter().flatten().collect(),
            _ => vec![pe],
        };
        if many && items.is_empty() {
            c.error(
                Error::new(
                    codes::VALUE,
                    format!("port `{port}` takes at least one stream"),
                    pe.span,
                )
                .label("an empty list"),
            );
            continue;
        }
        let mut bound = Vec::new();
        for se in items {
            let ExprKind::Name(sid) = &se.kind else {
                c.error(
                    Error::new(
                        codes::TYPE,
                        if many {
                            format!("port `{port}` takes a list of stream names")
                        } else {
                            format!("port `{port}` takes a stream name")
                        },
                        se.span,
                    )
                    .label("not a stream"),
                );
                continue;
            };
            let Some(stream_index) = names.streams.iter().position(|(s, _)| *s == sid.name) else {
                let hint = crate::base::suggest::closest(
                    &sid.name,
                    names.streams.iter().map(|(s, _)| s.as_str()),
                )
                .map(|s| format!("did you mean `{s}`?"));
                c.error(
                    Error::new(
                        codes::UNDEFINED,
                        format!("cannot find stream `{}`", sid.name),
                        sid.span,
                    )
                    .label("not a stream of this flowsheet")
                    .help_opt(hint.or(Some(format!("declare it with `stream {}`", sid.name)))),
                );
                continue;
            };
            if energy_port != names.energy.contains(&sid.name) {
                c.error(
                    Error::new(
                        codes::TYPE,
                        if energy_port {
                            format!("port `{port}` is an energy port: it takes an energy stream, and `{}` is a stream of material", sid.name)
                        } else {
                            format!("port `{port}` takes a stream of material, and `{}` is an energy stream", sid.name)
                        },
                        sid.span,
                    )
                    .label(if energy_port { "not an energy stream" } else { "an energy stream" })
                    .help_opt(energy_port.then(|| format!("declare it `stream {}: W`", sid.name))),
                );
                continue;
            }
            let is_out = unit.outlets.contains(port) || unit.energy_outlets.contains(port);
            let table = if is_out {
                &mut ports.producer
            } else {
                &mut ports.consumer
            };
            if let Some(prev) = table.get(&sid.name) {
                c.error(
                    Error::new(
                        codes::STRUCTURE,
                        format!(
                            "stream `{}` is {} by two ports",
                            sid.name,
                            if is_out { "produced" } else { "consumed" }
                        ),
                        sid.span,
                    )
                    .label(if is_out {
                        "second producer"
                    } else {
                        "second consumer"
                    })
                    .secondary(*prev, "first connected here")
                    .help(if is_out {
                        "each stream comes from one outlet; mix streams with a mixer block"
                    } else {
                        "each stream goes to one inlet; split it with a splitter block"
                    }),
                );
                continue;
            }
            if is_out && feeds.contains(&sid.name) {
                c.error(
                    Error::new(
                        codes::STRUCTURE,
                        format!("feed stream `{}` cannot be produced by a block", sid.name),
                        sid.span,
                    )
                    .label("a feed has its own conditions"),
                );
                continue;
            }
            table.insert(sid.name.clone(), sid.span);
            bound.push(ir::Id::new(stream_index, sid.name.clone()));
        }
        connections.insert(port.clone(), bound);
    }
    for p in &unit.params {
        match b.get(&p.name) {
            Some(v) if !mentions_flowsheet_names(c, v, names) => {
                let Some(n) = c.num(v) else {
                    continue;
                };
                if c.check_dim(
                    &format!("`{}` of `{}`", p.name, unit.name),
                    &p.dim,
                    p.absolute,
                    &n,
                    v.span,
                ) {
                    params.insert(p.name.clone(), n.m);
                }
            }
            Some(v) => {
                let Some(sym) = flow_expr(c, v, names) else {
                    continue;
                };
                let as_num = crate::check::value::Num {
                    m: ir::Matrix::scalar(0.0),
                    dim: sym.ty.dim,
                    absolute: sym.ty.absolute,
                };
                if !c.check_dim(
                    &format!("`{}` of `{}`", p.name, unit.name),
                    &p.dim,
                    p.absolute,
                    &as_num,
                    v.span,
                ) {
                    continue;
                }
                match sym.e {
                    ir::Expr::Const { value } => {
                        params.insert(p.name.clone(), value);
                    }
                    // A value that depends on parameters (or streams) is set before the block
                    // runs, on every pass, by a calculator.
                    e => {
                        let target = if child.is_some() {
                            Quantity::Param {
                                name: format!("{}.{}", it.name.name, p.name),
                            }
                        } else {
                            Quantity::Block {
                                block: ir::Id::new(names.blocks.len(), it.name.name.clone()),
                                field: p.name.clone(),
                                slot: UNRESOLVED_SLOT,
                            }
                        };
                        implicit.push(Calculator {
                            target,
                            value: e,
                            span: v.span,
                        });
                        symbolic.push(p.name.clone());
                    }
                }
            }
            None => {
                if let (Some(dv), None) = (&p.default, modes.group(&p.name)) {
                    params.insert(p.name.clone(), dv.clone());
                }
            }
        }
    }
    if let Some(child) = child {
        return Some(Bound::Sub(SubFlowsheet {
            name: it.name.name.clone(),
            child,
            connections,
            params,
            span: it.name.span,
        }));
    }
    // One fraction per product of a multi-splitter.
    if unit.implementation == Implementation::MultiSplitter {
        if let (Some(f), Some(products)) = (params.get("fractions"), connections.get("products")) {
            let products: &Vec<ir::Id<Stream>> = products;
            if f.data.len() != products.len() {
                c.error(
                    Error::new(
                        codes::SHAPE,
                        format!(
                            "block `{}` has {} products and {} fractions",
                            it.name.name,
                            products.len(),
                            f.data.len()
                        ),
                        b.get("fractions").map_or(*span, |e| e.span),
                    )
                    .label(format!("{} fractions", f.data.len()))
                    .help("give one fraction per product stream"),
                );
            }
        }
    }
    names.blocks.push((it.name.name.clone(), unit.clone()));
    // What the block is given: parameters, those a calculator sets, connected energy inlets.
    let energy_given: Vec<String> = unit
        .energy_inlets
        .iter()
        .filter(|p| connections.contains_key(*p))
        .cloned()
        .collect();
    names.given.push(
        params
            .keys()
            .cloned()
            .chain(symbolic)
            .chain(energy_given)
            .collect(),
    );
    Some(Bound::Block(Block {
        name: it.name.name.clone(),
        unit: unit_id?,
        connections,
        params,
        span: it.name.span,
    }))
}

/// `calc target = value`: a settable quantity set to an expression of the same unit.
fn calculator(
    c: &mut Checker,
    s: &crate::syntax::ast::Stmt,
    target: &Expr,
    value: &Expr,
    names: &mut FlowNames,
    feeds: &[String],
) -> Option<Calculator> {
    let t = settable(c, target, names, feeds);
    let v = flow_expr(c, value, names);
    let (Some((q, td, tabs)), Some(v)) = (t, v) else {
        return None;
    };
    if v.ty.dim != td || (td.is_temperature() && v.ty.absolute != tabs) {
        c.error(
            Error::new(
                codes::DIMENSION,
                format!(
                    "the calculator sets a quantity in {td} to a value in {}",
                    v.ty.dim
                ),
                value.span,
            )
            .label(format!("in {}", v.ty.dim))
            .secondary(target.span, format!("in {td}")),
        );
        return None;
    }
    Some(Calculator {
        target: q,
        value: v.e,
        span: s.span,
    })
}

/// `spec a == b by varying q within [lo, hi]`: one equality of quantities in the same unit,
/// and a settable quantity with increasing limits.
#[allow(clippy::too_many_arguments)]
fn design_spec(
    c: &mut Checker,
    s: &crate::syntax::ast::Stmt,
    target: &Expr,
    vary: &Expr,
    lo: &Expr,
    hi: &Expr,
    names: &mut FlowNames,
    feeds: &[String],
) -> Option<DesignSpec> {
    let ExprKind::Compare(ops, cmp) = &target.kind else {
        c.error(
            Error::new(
                codes::STRUCTURE,
                "a design spec is an equality `a == b`",
                target.span,
            )
            .label("expected `==`"),
        );
        return None;
    };
    if cmp.len() != 1 || cmp[0].0 != CmpOp::Eq {
        c.error(
            Error::new(
                codes::STRUCTURE,
                "a design spec is one equality `a == b`",
                target.span,
            )
            .label("expected a single `==`"),
        );
        return None;
    }
    let l = flow_expr(c, &ops[0], names);
    let r = flow_expr(c, &ops[1], names);
    let v = settable(c, vary, names, feeds);
    let (Some(l), Some(r), Some((q, vd, vabs))) = (l, r, v) else {
        return None;
    };
    if l.ty.dim != r.ty.dim {
        c.error(
            Error::new(
                codes::DIMENSION,
                format!(
                    "the two sides of the spec are in {} and {}",
                    l.ty.dim, r.ty.dim
                ),
                cmp[0].1,
            )
            .label("dimensions differ")
            .secondary(ops[0].span, format!("in {}", l.ty.dim))
            .secondary(ops[1].span, format!("in {}", r.ty.dim)),
        );
        return None;
    }
    let lo_v = c.scalar_of(lo, "the lower limit", &vd, vabs);
    let hi_v = c.scalar_of(hi, "the upper limit", &vd, vabs);
    let (Some(lo_v), Some(hi_v)) = (lo_v, hi_v) else {
        return None;
    };
    if lo_v >= hi_v {
        c.error(
            Error::new(
                codes::VALUE,
                "the limits of a spec variable must be increasing",
                lo.span.to(hi.span),
            )
            .label("empty interval"),
        );
        return None;
    }
    Some(DesignSpec {
        target: l.e,
        value: r.e,
        vary: q,
        lo: lo_v,
        hi: hi_v,
        span: s.span,
    })
}

/// `vary q within [lo, hi]` or `vary q from a to b steps n`: a settable quantity and its range
/// in the quantity's unit.
fn study_vary(
    c: &mut Checker,
    target: &Expr,
    range: &VaryRange,
    names: &mut FlowNames,
    feeds: &[String],
) -> Option<StudyVar> {
    let (q, vd, vabs) = settable(c, target, names, feeds)?;
    let r = match range {
        VaryRange::Within(lo, hi) => {
            let (l, h) = (
                c.scalar_of(lo, "the lower limit", &vd, vabs),
                c.scalar_of(hi, "the upper limit", &vd, vabs),
            );
            match (l, h) {
                (Some(l), Some(h)) if l < h => Some(VaryKind::Within { lo: l, hi: h }),
                (Some(_), Some(_)) => {
                    c.error(
                        Error::new(
                            codes::VALUE,
                            "the limits must be increasing",
                            lo.span.to(hi.span),
                        )
                        .label("empty interval"),
                    );
                    None
                }
                _ => None,
            }
        }
        VaryRange::FromTo { from, to, steps } => {
            let f = c.scalar_of(from, "the start", &vd, vabs);
            let t = c.scalar_of(to, "the end", &vd, vabs);
            let n = match steps {
                Some(e) => c.count_of(e, "the number of steps", 2),
                None => Some(7),
            };
            match (f, t, n) {
                (Some(f), Some(t), Some(_)) if f == t => {
                    c.error(
                        Error::new(
                            codes::VALUE,
                            "the start and the end are the same",
                            from.span.to(to.span),
                        )
                        .label("no range"),
                    );
                    None
                }
                (Some(f), Some(t), Some(n)) => Some(VaryKind::Steps {
                    from: f,
                    to: t,
                    steps: n,
                }),
                _ => None,
            }
        }
    };
    let first = match range {
        VaryRange::Within(lo, _) => lo,
        VaryRange::FromTo { from, .. } => from,
    };
    let unit = display_unit(c, first);
    r.map(|range| StudyVar {
        target: q,
        range,
        unit,
    })
}

/// The unit a number is written in (`20536 kg/h`), to show results in.
fn display_unit(c: &mut Checker, e: &Expr) -> Option<ir::DisplayUnit> {
    let ExprKind::Number { unit: Some(u), .. } = &e.kind else {
        return None;
    };
    let si = c.resolve_unit(u)?;
    Some(ir::DisplayUnit {
        unit: u.to_string(),
        scale: si.scale,
        // Shown values v give SI = v scale + offset (the unit's own offset is added before
        // its scale).
        offset: si.offset * si.scale,
    })
}

/// A study's settings: `runs`, `seed` and `method`.
fn study_setting(c: &mut Checker, target: &Expr, value: &Expr, study: &mut Study) {
    let ExprKind::Name(id) = &target.kind else {
        c.error(
            Error::new(
                codes::STRUCTURE,
                "expected `runs`, `seed` or `method`",
                target.span,
            )
            .label("cannot assign to this"),
        );
        return;
    };
    match id.name.as_str() {
        "runs" => study.runs = c.count_of(value, "`runs`", 1),
        "tolerance" => {
            if let Some(t) = c.scalar_of(value, "`tolerance`", &Dim::NONE, false) {
                if t > 0.0 && t < 1.0 {
                    study.tolerance = Some(t);
                } else {
                    c.error(
                        Error::new(
                            codes::VALUE,
                            "`tolerance` is a fraction of each input's range, between 0 and 1",
                            value.span,
                        )
                        .label(format!("{t}")),
                    );
                }
            }
        }
        "start" => {
            let found = match &value.kind {
                ExprKind::Name(n) => study.cases.iter().position(|k| k.name == n.name),
                _ => None,
            };
            match found {
                Some(k) => study.start = Some(k),
                None => {
                    let names: Vec<&str> = study.cases.iter().map(|k| k.name.as_str()).collect();
                    c.error(
                        Error::new(
                            codes::UNDEFINED,
                            "`start` names a case declared above it",
                            value.span,
                        )
                        .label("no such case")
                        .help(if names.is_empty() {
                            "declare `case NAME { input = value }` first".to_string()
                        } else {
                            format!("the cases are {}", names.join(", "))
                        }),
                    );
                }
            }
        }
        "sampling" => {
            let m = match &value.kind {
                ExprKind::Name(m) => Some(m.name.clone()),
                _ => c.string_of(value, "`sampling`"),
            };
            match m.as_deref() {
                Some("random") => study.latin_hypercube = false,
                Some("latin_hypercube") => study.latin_hypercube = true,
                Some(other) => {
                    c.error(
                        Error::new(
                            codes::VALUE,
                            format!("unknown sampling `{other}`"),
                            value.span,
                        )
                        .label("expected `random` or `latin_hypercube`"),
                    );
                }
                None => {}
            }
        }
        "seed" => study.seed = c.count_of(value, "`seed`", 0).map(|s| s as u64),
        "method" => {
            let m = match &value.kind {
                ExprKind::Name(m) => Some(m.name.clone()),
                _ => c.string_of(value, "`method`"),
            };
            match m.as_deref() {
                Some(name) if StudyMethod::from_name(name).is_some() => {
                    study.method = StudyMethod::from_name(name)
                }
                Some(other) => {
                    c.error(
                        Error::new(
                            codes::VALUE,
                            format!("unknown study method `{other}`"),
                            value.span,
                        )
                        .label(format!(
                            "expected one of {}",
                            StudyMethod::ALL
                                .map(|m| format!("`{}`", m.name()))
                                .join(", ")
                        ))
                        .help_opt(
                            crate::base::suggest::closest(
                                other,
                                StudyMethod::ALL.map(|m| m.name()),
                            )
                            .map(|s| format!("did you mean `{s}`?")),
                        ),
                    );
                }
                None => {}
            }
        }
        other => {
            let hint = crate::base::suggest::closest(
                other,
                ["runs", "seed", "method", "sampling", "start"],
            )
            .map(|s| format!("did you mean `{s}`?"));
            c.error(
                Error::new(
                    codes::UNKNOWN_FIELD,
                    format!("a study has no setting `{other}`"),
                    id.span,
                )
                .label("unknown setting")
                .help_opt(hint),
            );
        }
    }
}
