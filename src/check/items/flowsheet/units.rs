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
