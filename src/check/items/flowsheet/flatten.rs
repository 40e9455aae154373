//! Flattening: a flowsheet used as a block copied into its parent under qualified names.

use super::names::output_dim;
use crate::check::Checker;
use crate::error::{codes, Error};
use crate::ir::{self, Block, Flowsheet, Quantity, Stream};
use crate::syntax::ast::Span;
use std::collections::BTreeMap;

/// A block of a flowsheet that is another flowsheet: its interface bound to this one's
/// streams and its parameters set.
pub(super) struct SubFlowsheet {
    pub(super) name: String,
    pub(super) child: ir::Id<Flowsheet>,
    pub(super) connections: BTreeMap<String, Vec<ir::Id<Stream>>>,
    pub(super) params: BTreeMap<String, ir::Matrix>,
    pub(super) span: Span,
}

/// Copies a flowsheet used as block `sub.name` into `fs`: its interface streams become the
/// streams they are bound to, its other streams, blocks, parameters and outputs are added
/// under qualified names (`F.s1`, `F.B1`), and its specs, calculators and preferred tears come
/// along with their quantities mapped.
pub(super) fn flatten(c: &mut Checker, fs: &mut Flowsheet, sub: SubFlowsheet) {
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
