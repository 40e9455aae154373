//! Flowsheets: their declarations, streams, blocks, specs, calculators, outputs and settings.

use super::blocks::{block, Bound, Ports};
use super::feeds::{feed, is_estimate};
use super::flatten::{flatten, SubFlowsheet};
use super::names::{flow_expr, output_dim, settable, FlowNames, SubNames, UNRESOLVED};
use super::settings::{solver_setting, table_unit, STREAM_COLUMNS};
use super::slots::resolve_flowsheet_slots;
use super::{block_of, dim, W};
use crate::check::Checker;
use crate::error::{codes, Error};
use crate::ir::{self, Calculator, DesignSpec, Flowsheet, Quantity, Stream};
use crate::syntax::ast::{CmpOp, Decl, Declarator, DeclareKind, Expr, ExprKind, Span, StmtKind};
use crate::units::Dim;
use std::collections::BTreeMap;

pub(in crate::check::items) fn check_flowsheet(c: &mut Checker, d: &Decl) -> Option<Flowsheet> {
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
    let mut declared = declarations(c, stmts, &mut names);
    let (streams, feeds) = check_streams(c, &declared, &mut names);
    // Blocks: each port bound to a stream; each stream made by at most one outlet and used by at
    // most one inlet.
    let mut ports = Ports::default();
    let mut blocks = Vec::new();
    let mut subs = Vec::new();
    let mut implicit = Vec::new();
    for it in &declared.blocks {
        match block(c, it, &mut names, &feeds, &mut ports, &mut implicit) {
            Some(Bound::Block(b)) => blocks.push(b),
            Some(Bound::Sub(s)) => {
                let sub = sub_names(c, &s);
                names.subs.push(sub);
                subs.push(s)
            }
            None => {}
        }
    }
    check_connected(c, &declared, &names, &streams, &feeds, &ports);
    let body = statements(
        c,
        d,
        stmts,
        &mut declared.seen,
        &mut names,
        &feeds,
        implicit,
    );
    c.stop_if_failed()?;
    let index_of = |n: &String| {
        let i = streams
            .iter()
            .position(|s: &Stream| &s.name == n)
            .expect("declared stream");
        ir::Id::new(i, n.clone())
    };
    let inlets = declared.inlets.iter().map(index_of).collect();
    let outlets = declared.outlets.iter().map(index_of).collect();
    for o in &declared.outlets {
        if !ports.producer.contains_key(o) {
            let sp = names
                .streams
                .iter()
                .find(|s| &s.0 == o)
                .map(|s| s.1)
                .unwrap_or(d.name.span);
            c.error(
                Error::new(
                    codes::STREAM_NO_SOURCE,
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
        specs: body.specs,
        calculators: body.calculators,
        outputs: body.outputs,
        params: declared.params,
        inlets,
        outlets,
        solver: body.solver,
        table: body.table,
        span: d.name.span,
    };
    for sub in subs {
        flatten(c, &mut fs, sub);
    }
    relink(&mut fs);
    resolve_flowsheet_slots(&c.model, &mut fs);
    c.stop_if_failed()?;
    Some(fs)
}

/// What a flowsheet's declarations name: streams (and which are its inlets and outlets),
/// blocks and parameters.
struct Declared<'a> {
    /// Every name declared so far, with where it was first declared.
    seen: BTreeMap<String, Span>,
    streams: Vec<&'a Declarator>,
    /// Interface streams (`inlet air`, `outlet gas`) by name.
    inlets: Vec<String>,
    outlets: Vec<String>,
    blocks: Vec<&'a Declarator>,
    params: Vec<ir::Constant>,
}

/// The flowsheet's `stream`, `inlet`, `outlet`, `block` and `param` declarations, each name once.
fn declarations<'a>(
    c: &mut Checker,
    stmts: &'a [crate::syntax::ast::Stmt],
    names: &mut FlowNames,
) -> Declared<'a> {
    let mut out = Declared {
        seen: BTreeMap::new(),
        streams: Vec::new(),
        inlets: Vec::new(),
        outlets: Vec::new(),
        blocks: Vec::new(),
        params: Vec::new(),
    };
    for s in stmts {
        if let StmtKind::Declare {
            kind,
            kind_span,
            items,
        } = &s.kind
        {
            for it in items {
                if let Some(prev) = out.seen.get(&it.name.name) {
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
                out.seen.insert(it.name.name.clone(), it.name.span);
                match kind {
                    DeclareKind::Stream | DeclareKind::Inlet | DeclareKind::Outlet => {
                        names.streams.push((it.name.name.clone(), it.name.span));
                        out.streams.push(it);
                        match kind {
                            DeclareKind::Inlet => out.inlets.push(it.name.name.clone()),
                            DeclareKind::Outlet => {
                                if let Some(v) = &it.value {
                                    c.error(Error::new(codes::FEED_CONDITIONS, "an outlet of a flowsheet is made by its blocks; it has no feed conditions", v.span).label("not allowed here"));
                                }
                                out.outlets.push(it.name.name.clone())
                            }
                            _ => {}
                        }
                    }
                    DeclareKind::Block => out.blocks.push(it),
                    DeclareKind::Param => {
                        if let Some(p) = local_param(c, it) {
                            names.params.push((p.name.clone(), p.dim, p.absolute));
                            out.params.push(p);
                        }
                    }
                    _ => {
                        c.error(Error::new(codes::STRUCTURE, format!("`{}` cannot appear in a flowsheet", kind.word()), *kind_span).label("not allowed in a flowsheet").note("a flowsheet declares `stream`s and `block`s, `spec`s, `calc`ulators and named outputs"));
                    }
                }
            }
        }
    }
    out
}

/// The declared streams, material or energy, with their feed conditions or estimates; and the
/// names of the streams that are feeds.
fn check_streams(
    c: &mut Checker,
    declared: &Declared,
    names: &mut FlowNames,
) -> (Vec<Stream>, Vec<String>) {
    let mut streams = Vec::new();
    let mut feeds = Vec::new();
    for it in &declared.streams {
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
                                codes::ENERGY_UNIT,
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
        if energy
            && (declared.inlets.contains(&it.name.name) || declared.outlets.contains(&it.name.name))
        {
            c.error(
                Error::new(
                    codes::ENERGY_INTERFACE,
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
                        codes::FEED_CONDITIONS,
                        "an energy stream is made by a block's energy outlet; it has no feed conditions",
                        v.span,
                    )
                    .label("not allowed here"),
                );
                None
            }
            Some(v) if is_estimate(v) => {
                estimate = feed(c, v, names);
                None
            }
            Some(v) => {
                let f = feed(c, v, names);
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
    (streams, feeds)
}

/// What a flowsheet used as a block shows its parent before it is flattened.
fn sub_names(c: &Checker, s: &SubFlowsheet) -> SubNames {
    let child = c.model[s.child].clone();
    let port_names: Vec<String> = child
        .inlets
        .iter()
        .chain(&child.outlets)
        .map(|p| p.name.to_string())
        .collect();
    SubNames {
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
                    .map(|id| id.name.to_string());
                (p.clone(), bound)
            })
            .collect(),
        blocks: child
            .blocks
            .iter()
            .map(|b| (b.name.clone(), c.model[b.unit].clone()))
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
                let u = &c.model[b.unit];
                b.params
                    .keys()
                    .cloned()
                    .chain(
                        u.energy_inlets
                            .iter()
                            .filter(|p| b.connections.contains_key(*p))
                            .cloned(),
                    )
                    .chain(
                        child
                            .calculators
                            .iter()
                            .filter_map(|calc| match &calc.target {
                                Quantity::Block { block, field, .. } if block.index == k => {
                                    Some(field.clone())
                                }
                                _ => None,
                            }),
                    )
                    .collect()
            })
            .collect(),
    }
}

/// Every stream is a feed or made by a block; an inlet without feed conditions is supplied by
/// the flowsheet that uses this one.
fn check_connected(
    c: &mut Checker,
    declared: &Declared,
    names: &FlowNames,
    streams: &[Stream],
    feeds: &[String],
    ports: &Ports,
) {
    for (s, sp) in &names.streams {
        if declared.inlets.contains(s) && !feeds.contains(s) {
            continue;
        }
        if !ports.producer.contains_key(s) && !ports.consumer.contains_key(s) && !feeds.contains(s)
        {
            c.error(
                Error::new(
                    codes::STREAM_UNCONNECTED,
                    format!("stream `{s}` is not connected to any block"),
                    *sp,
                )
                .label("unused stream"),
            );
        } else if !ports.producer.contains_key(s) && !feeds.contains(s) {
            c.error(
                Error::new(
                    codes::STREAM_NO_SOURCE,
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
}

/// What a flowsheet's statements other than declarations make.
struct Body {
    specs: Vec<DesignSpec>,
    calculators: Vec<Calculator>,
    outputs: Vec<(String, ir::Expr)>,
    solver: ir::SolverSettings,
    table: Vec<ir::TableUnit>,
}

/// The specs, calculators, named outputs and `solver.`/`table.` settings, in order; the
/// calculators follow those the blocks made.
#[allow(clippy::too_many_arguments)]
fn statements(
    c: &mut Checker,
    d: &Decl,
    stmts: &[crate::syntax::ast::Stmt],
    seen: &mut BTreeMap<String, Span>,
    names: &mut FlowNames,
    feeds: &[String],
    implicit: Vec<Calculator>,
) -> Body {
    let mut body = Body {
        specs: Vec::new(),
        calculators: implicit,
        outputs: Vec::new(),
        solver: ir::SolverSettings::default(),
        table: Vec::new(),
    };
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
                body.specs
                    .extend(design_spec(c, s, target, vary, lo, hi, names, feeds));
            }
            StmtKind::Calc { target, value } => {
                body.calculators
                    .extend(calculator(c, s, target, value, names, feeds));
            }
            StmtKind::Assign { target, value } => {
                if let ExprKind::Field { base, name } = &target.kind {
                    if matches!(&base.kind, ExprKind::Name(b) if b.name == "solver") {
                        solver_setting(c, name, value, names, &mut body.solver);
                        continue;
                    }
                    if matches!(&base.kind, ExprKind::Name(b) if b.name == "table") {
                        // An output's unit waits until every output is known.
                        if !STREAM_COLUMNS.contains(&name.name.as_str()) {
                            pending_units.push((name, value));
                            continue;
                        }
                        body.table.extend(table_unit(c, name, value, None));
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
                if let Some(v) = flow_expr(c, value, names) {
                    output_types.insert(id.name.clone(), (v.ty.dim, v.ty.absolute));
                    c.output_dims
                        .insert((d.name.name.clone(), id.name.clone()), v.ty.dim);
                    names.outputs.push(id.name.clone());
                    body.outputs.push((id.name.clone(), v.e));
                }
            }
            _ => {
                let hint = crate::check::items::continuation_hint(s);
                c.error(Error::new(codes::STRUCTURE, "this statement cannot appear in a flowsheet", s.span).label("not allowed in a flowsheet").note("a flowsheet declares `stream`s and `block`s, `spec`s, `calc`ulators and named outputs").help_opt(hint));
            }
        }
    }
    for (name, value) in pending_units {
        body.table
            .extend(table_unit(c, name, value, Some(&output_types)));
    }
    body
}

/// Names that reach into a flowsheet used as a block, resolved now that it is flattened.
fn relink(fs: &mut Flowsheet) {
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
}

/// `param NAME: unit = value` in a flowsheet: a number in the declared unit, kept symbolic.
fn local_param(c: &mut Checker, it: &Declarator) -> Option<ir::Constant> {
    let Some(v) = &it.value else {
        c.error(
            Error::new(
                codes::NO_VALUE,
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
                codes::WRONG_RANK,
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

/// `calc target = value`: a settable quantity set to an expression of the same unit.
pub(super) fn calculator(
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
                codes::EQUATION_UNITS,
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
                codes::NOT_EQUALITY,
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
                codes::NOT_EQUALITY,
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
                codes::EQUATION_UNITS,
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
                codes::NOT_INCREASING,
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
        vary_unit: super::studies::display_unit(c, lo)
            .or_else(|| super::studies::display_unit(c, hi)),
        target_unit: super::studies::display_unit(c, &ops[1])
            .or_else(|| super::studies::display_unit(c, &ops[0])),
        span: s.span,
    })
}
