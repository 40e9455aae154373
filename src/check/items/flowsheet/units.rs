//! Unit operations: a Rust implementation with a matching signature, or equations written in
//! aro.

use super::names::{flow_expr, FlowNames};
use super::{block_of, dim, W};
use crate::check::Checker;
use crate::error::{codes, Error};
use crate::flowsheet::units;
use crate::ir::{self, Implementation, StreamAttr, UnitOp, UnitParam};
use crate::syntax::ast::{CmpOp, Decl, Declarator, DeclareKind, Expr, ExprKind, Span, StmtKind};
use crate::units::Dim;
use std::collections::BTreeMap;

pub(in crate::check::items) fn check_unit(c: &mut Checker, d: &Decl) -> Option<UnitOp> {
    let stmts = block_of(c, d)?;
    let parts = unit_parts(c, stmts);
    let Some((impl_name, impl_span)) = parts.implementation.clone() else {
        return equations_unit(c, d, parts);
    };
    if let Some(u) = parts.unknowns.first() {
        c.error(
            Error::new(
                codes::IMPLEMENTED_UNIT,
                "a unit with a Rust implementation has no unknowns",
                u.name.span,
            )
            .label("an unknown")
            .secondary(impl_span, "the implementation computes the outlets"),
        );
        return None;
    }
    if let Some(t) = parts
        .equations
        .first()
        .map(|e| e.0)
        .or(parts.residuals.first().copied())
    {
        c.error(
            Error::new(
                codes::IMPLEMENTED_UNIT,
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
                codes::UNKNOWN_CONSTRUCTOR,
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
    let UnitParts {
        inlets,
        outlets,
        energy_inlets,
        energy_outlets,
        params,
        results,
        ..
    } = parts;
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

/// What a unit's statements declare: its implementation, ports, parameters and results, and
/// for a unit written in aro its equations, residuals and unknowns.
#[derive(Default)]
struct UnitParts<'a> {
    implementation: Option<(String, Span)>,
    inlets: Vec<String>,
    outlets: Vec<String>,
    energy_inlets: Vec<String>,
    energy_outlets: Vec<String>,
    params: Vec<UnitParam>,
    results: Vec<UnitParam>,
    /// Every name declared so far, with where it was first declared.
    seen: BTreeMap<String, Span>,
    equations: Vec<(&'a Expr, &'a Expr)>,
    residuals: Vec<&'a Expr>,
    unknowns: Vec<&'a Declarator>,
}

/// The statements of a unit, sorted into its parts.
fn unit_parts<'a>(c: &mut Checker, stmts: &'a [crate::syntax::ast::Stmt]) -> UnitParts<'a> {
    let mut parts = UnitParts::default();
    for s in stmts {
        match &s.kind {
            StmtKind::Assign { target, value } if matches!(&target.kind, ExprKind::Name(id) if id.name == "implementation") =>
            {
                parts.implementation = c
                    .string_of(value, "`implementation`")
                    .map(|n| (n, value.span));
            }
            StmtKind::Assign { target, value } => parts.equations.push((target, value)),
            StmtKind::Constraint {
                label: None,
                binders,
                expr,
            } if binders.is_empty() => parts.residuals.push(expr),
            StmtKind::Declare {
                kind,
                kind_span,
                items,
            } => {
                for it in items {
                    unit_declaration(c, *kind, *kind_span, it, &mut parts);
                }
            }
            _ => {
                c.error(Error::new(codes::STRUCTURE, "this statement cannot appear in a unit", s.span).label("not allowed in a unit").note("a unit declares `inlet` and `outlet` ports, `param`s, `output` results, and its `implementation` or the equations of its outlets and results"));
            }
        }
    }
    parts
}

/// One declared name of a unit: an unknown, a port of material or energy, a parameter or a
/// result.
fn unit_declaration<'a>(
    c: &mut Checker,
    kind: DeclareKind,
    kind_span: Span,
    it: &'a Declarator,
    parts: &mut UnitParts<'a>,
) {
    if let Some(prev) = parts.seen.get(&it.name.name) {
        c.error(
            Error::new(
                codes::DUPLICATE,
                format!("`{}` is declared twice", it.name.name),
                it.name.span,
            )
            .label("declared again")
            .secondary(*prev, "first declared here"),
        );
        return;
    }
    parts.seen.insert(it.name.name.clone(), it.name.span);
    match kind {
        DeclareKind::Var => parts.unknowns.push(it),
        DeclareKind::Inlet | DeclareKind::Outlet if it.unit.is_some() => {
            let Some(si) = c.resolve_unit(it.unit.as_ref().expect("a unit")) else {
                return;
            };
            if si.dim != dim(W) {
                c.error(
                    Error::new(
                        codes::ENERGY_UNIT,
                        format!(
                            "an energy port carries a power, so its unit is one of power; `{}` is not",
                            it.unit.as_ref().map_or(String::new(), |u| u.to_string())
                        ),
                        it.name.span,
                    )
                    .label("not a power")
                    .help(format!("write `{} {}: W`", kind.word(), it.name.name)),
                );
                return;
            }
            if kind == DeclareKind::Inlet {
                parts.energy_inlets.push(it.name.name.clone());
            } else {
                parts.energy_outlets.push(it.name.name.clone());
            }
        }
        DeclareKind::Inlet => parts.inlets.push(it.name.name.clone()),
        DeclareKind::Outlet => parts.outlets.push(it.name.name.clone()),
        DeclareKind::Param | DeclareKind::Output => {
            let Some(p) = unit_param(c, kind, it) else {
                return;
            };
            if kind == DeclareKind::Param {
                parts.params.push(p);
            } else {
                parts.results.push(p);
            }
        }
        _ => {
            c.error(Error::new(codes::STRUCTURE, format!("`{}` cannot appear in a unit", kind.word()), kind_span).label("not allowed in a unit").note("a unit declares `inlet` and `outlet` ports, `param`s, `output` results and its `implementation`"));
        }
    }
}

/// `param NAME: unit = default` or `output NAME: unit`: a parameter with its default in SI, or
/// a result (which has no value).
fn unit_param(c: &mut Checker, kind: DeclareKind, it: &Declarator) -> Option<UnitParam> {
    let (dm, absolute, unit) = match &it.unit {
        Some(u) => {
            let si = c.resolve_unit(u)?;
            (si.dim, si.absolute, si.dim.si())
        }
        None => (Dim::NONE, false, "1".to_string()),
    };
    let default = match &it.value {
        Some(v) if kind == DeclareKind::Param => {
            let n = c.num(v)?;
            if !c.check_dim(
                &format!("the default of `{}`", it.name.name),
                &dm,
                absolute,
                &n,
                v.span,
            ) {
                return None;
            }
            Some(n.m)
        }
        Some(v) => {
            c.error(
                Error::new(
                    codes::HAS_NO_VALUE,
                    "a unit's result has no value; the implementation computes it",
                    v.span,
                )
                .label("not allowed here"),
            );
            return None;
        }
        None => None,
    };
    Some(UnitParam {
        name: it.name.name.clone(),
        unit,
        dim: dm,
        absolute,
        default,
    })
}

/// A unit without an implementation: written in aro, by its equations, with no energy ports.
fn equations_unit(c: &mut Checker, d: &Decl, parts: UnitParts) -> Option<UnitOp> {
    if parts.equations.is_empty() && parts.residuals.is_empty() {
        if c.stop_if_failed().is_some() {
            c.error(
                Error::new(
                    codes::UNIT_BODY,
                    format!("unit `{}` has neither an implementation nor equations", d.name.name),
                    d.name.span,
                )
                .label("missing `implementation = \"...\"` or equations")
                .help("name a Rust implementation, or give its outlets and results by equations such as `product.T = feed.T + dT`"),
            );
        }
        return None;
    }
    if let Some(p) = parts.energy_inlets.first().or(parts.energy_outlets.first()) {
        c.error(
            Error::new(
                codes::UNIT_PORTS,
                "a unit written in aro has no energy ports",
                parts.seen.get(p).copied().unwrap_or(d.name.span),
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
            inlets: &parts.inlets,
            outlets: &parts.outlets,
            params: &parts.params,
            results: &parts.results,
        },
        &parts.equations,
        &parts.unknowns,
        &parts.residuals,
    )?;
    Some(UnitOp {
        name: d.name.name.clone(),
        implementation: Implementation::Equations,
        inlets: parts.inlets,
        outlets: parts.outlets,
        energy_inlets: parts.energy_inlets,
        energy_outlets: parts.energy_outlets,
        params: parts.params,
        results: parts.results,
        equations: Some(eqs),
        span: d.name.span,
    })
}

/// The declared parts of a unit written in aro.
struct UnitDecl<'a> {
    inlets: &'a [String],
    outlets: &'a [String],
    params: &'a [UnitParam],
    results: &'a [UnitParam],
}

/// The equations of a unit written in aro: each sets an outlet attribute (`T`, `P`, a
/// component's molar flow, or `molar_flow` / `mass_flow`, which scale the outlet) or a declared
/// result, in the unit of what it sets, from inlet and outlet attributes, parameters and
/// results set before. Every result must be set.
fn unit_equations(
    c: &mut Checker,
    decl: &UnitDecl,
    equations: &[(&Expr, &Expr)],
    unknowns: &[&Declarator],
    residuals: &[&Expr],
) -> Option<ir::UnitEquations> {
    let (inlets, results) = (decl.inlets, decl.results);
    let span0 = equations
        .first()
        .map(|e| e.0.span)
        .or(residuals.first().map(|e| e.span))
        .unwrap_or_default();
    if inlets.is_empty() {
        c.error(
            Error::new(
                codes::UNIT_PORTS,
                "a unit written in equations needs an inlet",
                span0,
            )
            .label("its outlets start as copies of the first inlet"),
        );
        return None;
    }
    let mut names = unit_names(c, decl, span0);
    let guesses = unknown_guesses(c, unknowns, &mut names);
    if guesses.len() != residuals.len() {
        c.error(
            Error::new(
                codes::RESIDUAL_COUNT,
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
        let Some((target, td, tabs)) = equation_target(c, target, decl, &names, &set) else {
            continue;
        };
        let Some(v) = flow_expr(c, value, &mut names) else {
            continue;
        };
        if v.ty.dim != td || (td.is_temperature() && v.ty.absolute != tabs) {
            c.error(
                Error::new(
                    codes::EQUATION_UNITS,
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
    let res_exprs = residuals
        .iter()
        .filter_map(|r| residual(c, r, &mut names))
        .collect();
    for r in results {
        if !set.contains(&r.name) {
            c.error(
                Error::new(
                    codes::RESULT_UNSET,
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

/// The names a unit's equations can use: its ports as streams (at `span0`), its parameters,
/// and the model's components.
fn unit_names(c: &Checker, decl: &UnitDecl, span0: Span) -> FlowNames {
    let components: Vec<(String, f64)> = c
        .model
        .components
        .iter()
        .map(|k| (k.name.clone(), k.molar_mass))
        .collect();
    FlowNames {
        streams: decl
            .inlets
            .iter()
            .chain(decl.outlets)
            .map(|p| (p.clone(), span0))
            .collect(),
        blocks: vec![],
        components,
        outputs: vec![],
        params: decl
            .params
            .iter()
            .map(|p| (p.name.clone(), p.dim, p.absolute))
            .collect(),
        given: vec![],
        quantities: vec![],
        subs: vec![],
        energy: vec![],
        statistics: None,
    }
}

/// Unknowns: a name, a unit and an initial guess each; each is named in the equations after it.
fn unknown_guesses(
    c: &mut Checker,
    unknowns: &[&Declarator],
    names: &mut FlowNames,
) -> Vec<(String, f64)> {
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
                    codes::NO_GUESS,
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
    guesses
}

/// What an equation sets, with its dimension and whether it is an absolute temperature: an
/// outlet attribute `port.attr`, or a result not set before.
fn equation_target(
    c: &mut Checker,
    target: &Expr,
    decl: &UnitDecl,
    names: &FlowNames,
    set: &[String],
) -> Option<(ir::UnitTarget, Dim, bool)> {
    match &target.kind {
        ExprKind::Field { base, name } => {
            let ExprKind::Name(port) = &base.kind else {
                c.error(
                    Error::new(
                        codes::EQUATION_TARGET,
                        "an equation sets an outlet attribute or a result",
                        target.span,
                    )
                    .label("not an outlet attribute"),
                );
                return None;
            };
            let Some(k) = decl.outlets.iter().position(|o| *o == port.name) else {
                let what = if decl.inlets.contains(&port.name) {
                    "an inlet is given to the unit; an equation sets an outlet"
                } else {
                    "not a port of this unit"
                };
                c.error(
                    Error::new(
                        codes::EQUATION_TARGET,
                        format!("`{}` is not an outlet of this unit", port.name),
                        port.span,
                    )
                    .label(what),
                );
                return None;
            };
            let Some((attribute, dm, absolute)) = names.stream_attr(&name.name) else {
                c.error(
                    Error::new(
                        codes::STREAM_ATTRIBUTE,
                        format!("a stream has no attribute `{}`", name.name),
                        name.span,
                    )
                    .label("unknown stream attribute"),
                );
                return None;
            };
            if !matches!(
                attribute,
                StreamAttr::T
                    | StreamAttr::P
                    | StreamAttr::MolarFlow
                    | StreamAttr::MassFlow
                    | StreamAttr::ComponentFlow(_)
            ) {
                c.error(Error::new(codes::EQUATION_TARGET, format!("an equation cannot set `{}.{}`", port.name, name.name), name.span).label("not settable").note("an equation sets `T`, `P`, a component's molar flow, or `molar_flow` or `mass_flow` (which scale every component)"));
                return None;
            }
            Some((ir::UnitTarget::Outlet { port: k, attribute }, dm, absolute))
        }
        ExprKind::Name(id) => {
            let Some(r) = decl.results.iter().find(|r| r.name == id.name) else {
                c.error(
                    Error::new(
                        codes::NOT_MEMBER,
                        format!("`{}` is not a result of this unit", id.name),
                        id.span,
                    )
                    .label("not declared")
                    .help(format!("declare it with `output {}: unit`", id.name)),
                );
                return None;
            };
            if set.contains(&id.name) {
                c.error(
                    Error::new(
                        codes::SET_TWICE,
                        format!("result `{}` is set twice", id.name),
                        id.span,
                    )
                    .label("set again"),
                );
                return None;
            }
            Some((
                ir::UnitTarget::Output {
                    name: id.name.clone(),
                },
                r.dim,
                r.absolute,
            ))
        }
        _ => {
            c.error(
                Error::new(
                    codes::EQUATION_TARGET,
                    "an equation sets an outlet attribute or a result",
                    target.span,
                )
                .label("not an outlet attribute or a result"),
            );
            None
        }
    }
}

/// A residual equation `lhs == rhs` with both sides in one unit, as `lhs - rhs`.
fn residual(c: &mut Checker, r: &Expr, names: &mut FlowNames) -> Option<ir::Expr> {
    let ExprKind::Compare(parts, ops) = &r.kind else {
        c.error(
            Error::new(
                codes::NOT_EQUALITY,
                "a residual equation is `lhs == rhs`",
                r.span,
            )
            .label("not an equation"),
        );
        return None;
    };
    if ops.len() != 1 || ops[0].0 != CmpOp::Eq {
        c.error(
            Error::new(
                codes::NOT_EQUALITY,
                "a residual equation is one `lhs == rhs`",
                r.span,
            )
            .label("not an equation"),
        );
        return None;
    }
    let (Some(l), Some(rr)) = (
        flow_expr(c, &parts[0], names),
        flow_expr(c, &parts[1], names),
    ) else {
        return None;
    };
    if l.ty.dim != rr.ty.dim {
        c.error(
            Error::new(
                codes::EQUATION_UNITS,
                format!(
                    "this equation sets a quantity in {} equal to one in {}",
                    l.ty.dim, rr.ty.dim
                ),
                r.span,
            )
            .label("the two sides differ in unit"),
        );
        return None;
    }
    Some(ir::Expr::Sub {
        lhs: Box::new(l.e),
        rhs: Box::new(rr.e),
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
            codes::SIGNATURE_MISMATCH,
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
