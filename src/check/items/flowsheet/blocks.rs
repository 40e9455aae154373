//! Blocks of a flowsheet: a unit operation or a flowsheet used as a block, its ports bound to
//! streams and its parameters set.

use super::flatten::SubFlowsheet;
use super::names::{flow_expr, FlowNames, UNRESOLVED_SLOT};
use crate::check::{Bound as Args, Checker};
use crate::error::{codes, Error};
use crate::flowsheet::units::{self, Signature};
use crate::ir::{
    self, Block, Calculator, Flowsheet, Id, Implementation, Matrix, Quantity, Stream, UnitOp,
    UnitParam,
};
use crate::syntax::ast::{DeclKind, Declarator, Expr, ExprKind, Span};
use std::collections::BTreeMap;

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

/// What a block declaration binds: a unit operation, or a flowsheet used as a block.
pub(super) enum Bound {
    Block(Block),
    Sub(SubFlowsheet),
}

/// The ports each stream is connected to, by stream name.
#[derive(Default)]
pub(super) struct Ports {
    pub(super) producer: BTreeMap<String, Span>,
    pub(super) consumer: BTreeMap<String, Span>,
}

/// One block: its unit, each port bound to a stream of the flowsheet (each stream made by at
/// most one outlet and used by at most one inlet), and its parameters in SI.
pub(super) fn block(
    c: &mut Checker,
    it: &Declarator,
    names: &mut FlowNames,
    feeds: &[String],
    ports: &mut Ports,
    implicit: &mut Vec<Calculator>,
) -> Option<Bound> {
    let Some(Expr {
        kind: ExprKind::Call { callee, args },
        span,
    }) = &it.value
    else {
        c.error(
            Error::new(
                codes::BLOCK_UNIT,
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
    let Callee {
        unit,
        id: unit_id,
        child,
    } = unit_of(c, callee)?;
    let ExprKind::Name(f) = &callee.kind else {
        return None;
    };
    let modes = units::signature(unit.implementation);
    let sig = call_signature(&unit, modes);
    let b = c.bind(f, args, &sig, *span)?;
    let cx = BlockCx {
        it,
        unit: &unit,
        modes,
        args: &b,
        span: *span,
    };
    check_modes(c, &cx);
    let connections = connect_ports(c, &cx, names, feeds, ports);
    let (params, symbolic) = block_params(c, &cx, names, child.is_some(), implicit);
    if let Some(child) = child {
        return Some(Bound::Sub(SubFlowsheet {
            name: it.name.name.clone(),
            child,
            connections,
            params,
            span: it.name.span,
        }));
    }
    check_fractions(c, &cx, &params, &connections);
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

/// A block being checked: its declaration, its unit with the unit's signature, and the
/// arguments bound to the call's parameters.
struct BlockCx<'a, 'e> {
    it: &'a Declarator,
    unit: &'a UnitOp,
    modes: &'static Signature,
    args: &'a Args<'e>,
    /// The span of the call `Unit(...)`.
    span: Span,
}

/// The unit a block's callee names: a unit operation (with its id), or a flowsheet used as a
/// block (with the flowsheet's id) seen as a unit.
struct Callee {
    unit: UnitOp,
    id: Option<Id<UnitOp>>,
    child: Option<Id<Flowsheet>>,
}

/// What a block's callee names (see [`Callee`]).
fn unit_of(c: &mut Checker, callee: &Expr) -> Option<Callee> {
    let is_flowsheet = matches!(&callee.kind, ExprKind::Name(n) if c.global_kind(&n.name).as_deref() == Some("a flowsheet"));
    if is_flowsheet {
        let name = c.expect_ref(callee, DeclKind::Flowsheet)?;
        // A flowsheet that failed its own check is already reported.
        let child_id = c.model.find::<Flowsheet>(&name)?;
        let unit = flowsheet_unit(&c.model[child_id]);
        Some(Callee {
            unit,
            id: None,
            child: Some(child_id),
        })
    } else {
        let unit_name = c.expect_ref(callee, DeclKind::Unit)?;
        // A unit that failed its own check is already reported.
        let unit_id = c.model.find::<UnitOp>(&unit_name)?;
        Some(Callee {
            unit: c.model[unit_id].clone(),
            id: Some(unit_id),
            child: None,
        })
    }
}

/// A flowsheet's interface as a unit: inlets and outlets, and its own parameters with their
/// values as defaults.
fn flowsheet_unit(child: &Flowsheet) -> UnitOp {
    UnitOp {
        name: child.name.clone(),
        implementation: Implementation::Equations,
        inlets: child.inlets.iter().map(|s| s.name.to_string()).collect(),
        outlets: child.outlets.iter().map(|s| s.name.to_string()).collect(),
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
    }
}

/// The call's parameters, each with whether it is required: material ports, energy ports
/// (optional) and the unit's parameters (required unless defaulted, optional or of a mode group).
fn call_signature<'u>(unit: &'u UnitOp, modes: &Signature) -> Vec<(&'u str, bool)> {
    unit.inlets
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
        .collect()
}

/// Exactly one parameter of each mode group.
fn check_modes(c: &mut Checker, cx: &BlockCx) {
    let (b, span) = (cx.args, &cx.span);
    for group in cx.modes.one_of {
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
                codes::ONE_OF,
                if given.is_empty() {
                    format!("block `{}` needs one of {list}", cx.it.name.name)
                } else {
                    format!(
                        "block `{}` takes one of {list}, not several",
                        cx.it.name.name
                    )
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
                cx.unit.name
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
}

/// Each port given in the call bound to its stream or streams.
fn connect_ports(
    c: &mut Checker,
    cx: &BlockCx,
    names: &FlowNames,
    feeds: &[String],
    ports: &mut Ports,
) -> BTreeMap<String, Vec<Id<Stream>>> {
    let unit = cx.unit;
    let mut connections = BTreeMap::new();
    for port in unit
        .inlets
        .iter()
        .chain(unit.outlets.iter())
        .chain(unit.energy_inlets.iter())
        .chain(unit.energy_outlets.iter())
    {
        let Some(pe) = cx.args.get(port) else {
            continue;
        };
        // A port of several streams takes a list `[s1, s2, ...]` (or one stream); any other
        // port takes one stream.
        let p = Port {
            name: port,
            many: cx.modes.many.contains(&port.as_str()),
            energy: unit.energy_inlets.contains(port) || unit.energy_outlets.contains(port),
            out: unit.outlets.contains(port) || unit.energy_outlets.contains(port),
        };
        let items: Vec<&Expr> = match (&pe.kind, p.many) {
            (ExprKind::Matrix(rows), true) => rows.iter().flatten().collect(),
            _ => vec![pe],
        };
        if p.many && items.is_empty() {
            c.error(
                Error::new(
                    codes::STREAM_LIST,
                    format!("port `{port}` takes at least one stream"),
                    pe.span,
                )
                .label("an empty list"),
            );
            continue;
        }
        let bound = items
            .into_iter()
            .filter_map(|se| bind_stream(c, &p, se, names, feeds, ports))
            .collect();
        connections.insert(port.clone(), bound);
    }
    connections
}

/// A port of a block, as a stream bound to it is checked against.
struct Port<'p> {
    name: &'p str,
    /// It takes a list of streams.
    many: bool,
    /// It is an energy port.
    energy: bool,
    /// It is an outlet (of material or energy).
    out: bool,
}

/// One stream bound to a port: a stream of the flowsheet, of the port's kind (material or
/// energy), made by at most one outlet and used by at most one inlet, and no feed made by a
/// block.
fn bind_stream(
    c: &mut Checker,
    p: &Port,
    se: &Expr,
    names: &FlowNames,
    feeds: &[String],
    ports: &mut Ports,
) -> Option<Id<Stream>> {
    let port = p.name;
    let ExprKind::Name(sid) = &se.kind else {
        c.error(
            Error::new(
                codes::STREAM_LIST,
                if p.many {
                    format!("port `{port}` takes a list of stream names")
                } else {
                    format!("port `{port}` takes a stream name")
                },
                se.span,
            )
            .label("not a stream"),
        );
        return None;
    };
    let Some(stream_index) = names.streams.iter().position(|(s, _)| *s == sid.name) else {
        let hint =
            crate::base::suggest::closest(&sid.name, names.streams.iter().map(|(s, _)| s.as_str()))
                .map(|s| format!("did you mean `{s}`?"));
        c.error(
            Error::new(
                codes::UNKNOWN_STREAM,
                format!("cannot find stream `{}`", sid.name),
                sid.span,
            )
            .label("not a stream of this flowsheet")
            .help_opt(hint.or(Some(format!("declare it with `stream {}`", sid.name)))),
        );
        return None;
    };
    let energy_port = p.energy;
    if energy_port != names.energy.contains(&sid.name) {
        c.error(
            Error::new(
                codes::STREAM_KIND,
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
        return None;
    }
    let is_out = p.out;
    let table = if is_out {
        &mut ports.producer
    } else {
        &mut ports.consumer
    };
    if let Some(prev) = table.get(&sid.name) {
        c.error(
            Error::new(
                codes::STREAM_TWICE,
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
        return None;
    }
    if is_out && feeds.contains(&sid.name) {
        c.error(
            Error::new(
                codes::STREAM_TWICE,
                format!("feed stream `{}` cannot be produced by a block", sid.name),
                sid.span,
            )
            .label("a feed has its own conditions"),
        );
        return None;
    }
    table.insert(sid.name.clone(), sid.span);
    Some(Id::new(stream_index, sid.name.clone()))
}

/// The block's parameters in SI: constants given, defaults, and those that depend on
/// parameters or streams set by a calculator before the block runs (returned by name).
fn block_params(
    c: &mut Checker,
    cx: &BlockCx,
    names: &mut FlowNames,
    sub: bool,
    implicit: &mut Vec<Calculator>,
) -> (BTreeMap<String, Matrix>, Vec<String>) {
    let (it, unit) = (cx.it, cx.unit);
    let mut params = BTreeMap::new();
    let mut symbolic: Vec<String> = Vec::new();
    for p in &unit.params {
        match cx.args.get(&p.name) {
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
                    m: Matrix::scalar(0.0),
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
                        let target = if sub {
                            Quantity::param(format!("{}.{}", it.name.name, p.name))
                        } else {
                            Quantity::Block {
                                block: Id::new(names.blocks.len(), it.name.name.clone()),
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
                if let (Some(dv), None) = (&p.default, cx.modes.group(&p.name)) {
                    params.insert(p.name.clone(), dv.clone());
                }
            }
        }
    }
    (params, symbolic)
}

/// One fraction per product of a multi-splitter.
fn check_fractions(
    c: &mut Checker,
    cx: &BlockCx,
    params: &BTreeMap<String, Matrix>,
    connections: &BTreeMap<String, Vec<Id<Stream>>>,
) {
    if cx.unit.implementation != Implementation::MultiSplitter {
        return;
    }
    if let (Some(f), Some(products)) = (params.get("fractions"), connections.get("products")) {
        if f.data.len() != products.len() {
            c.error(
                Error::new(
                    codes::FRACTION_COUNT,
                    format!(
                        "block `{}` has {} products and {} fractions",
                        cx.it.name.name,
                        products.len(),
                        f.data.len()
                    ),
                    cx.args.get("fractions").map_or(cx.span, |e| e.span),
                )
                .label(format!("{} fractions", f.data.len()))
                .help("give one fraction per product stream"),
            );
        }
    }
}
