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
    let child = c.model[sub.child].clone();
    let mut map = Mapping {
        prefix: sub.name.clone(),
        streams: Vec::new(),
        first_block: fs.blocks.len(),
        local: child.params.iter().map(|p| p.name.clone()).collect(),
        outputs: child.outputs.iter().map(|o| o.0.clone()).collect(),
        slots: Vec::new(),
    };
    copy_streams(fs, &child, &sub, &mut map);
    copy_blocks(fs, &child, &map);
    // Parameters, with the values the block gives.
    for p in &child.params {
        let mut p = p.clone();
        if let Some(v) = sub.params.get(&p.name) {
            p.value = v.clone();
        }
        p.name = map.q(&p.name);
        fs.params.push(p);
    }
    // Quantities: each of the child's, mapped, as a slot of the parent.
    for x in &child.quantities {
        let m = map.quantity(x);
        let i = match fs.quantities.iter().position(|y| *y == m) {
            Some(i) => i,
            None => {
                fs.quantities.push(m);
                fs.quantities.len() - 1
            }
        };
        map.slots.push(i);
    }
    // Feeds written over parameters: their expressions read the child's slots.
    for (k, st) in child.streams.iter().enumerate() {
        let Some(live) = st.feed.as_ref().map(|f| &f.live).filter(|l| !l.is_empty()) else {
            continue;
        };
        let to = map.streams[k].index;
        if let Some(f) = fs.streams.get_mut(to).and_then(|s| s.feed.as_mut()) {
            f.live = live.iter().map(|(a, e)| (a.clone(), map.expr(e))).collect();
        }
    }
    copy_specs(c, fs, &child, &sub, &map);
    copy_calculators(c, fs, &child, &sub, &map);
    copy_outputs(c, fs, &child, &map);
    for t in &child.solver.tears {
        let m = map.streams[t.index];
        if !fs.solver.tears.contains(&m) {
            fs.solver.tears.push(m);
        }
    }
}

/// How the names and slots of a flowsheet used as a block map into its parent.
struct Mapping {
    /// The block's name, which qualifies the child's names.
    prefix: String,
    /// Per stream of the child, the parent's stream.
    streams: Vec<ir::Id<Stream>>,
    /// Where the child's blocks start among the parent's.
    first_block: usize,
    /// The child's own parameters and outputs.
    local: Vec<String>,
    outputs: Vec<String>,
    /// Per quantity slot of the child, the parent's slot.
    slots: Vec<usize>,
}

impl Mapping {
    /// A name of the child, qualified by the block's name.
    fn q(&self, n: &str) -> String {
        format!("{}.{n}", self.prefix)
    }

    /// A quantity of the child as one of the parent.
    fn quantity(&self, x: &Quantity) -> Quantity {
        match x {
            Quantity::Stream { stream, attribute } => Quantity::Stream {
                stream: self.streams[stream.index],
                attribute: attribute.clone(),
            },
            Quantity::Block { block, field, slot } => Quantity::Block {
                block: ir::Id::new(self.first_block + block.index, self.q(&block.name)),
                field: field.clone(),
                slot: *slot,
            },
            Quantity::Output { name, .. } if self.outputs.contains(name) => {
                Quantity::output(self.q(name))
            }
            Quantity::Param { name, .. } if self.local.contains(name) => {
                Quantity::param(self.q(name))
            }
            other => other.clone(),
        }
    }

    /// An expression of the child over the parent's slots.
    fn expr(&self, e: &ir::Expr) -> ir::Expr {
        e.map_vars(&|v| self.slots[v])
    }
}

/// The child's streams: an interface stream bound in the parent is that stream; any other is
/// added under its qualified name.
fn copy_streams(fs: &mut Flowsheet, child: &Flowsheet, sub: &SubFlowsheet, map: &mut Mapping) {
    for (k, st) in child.streams.iter().enumerate() {
        let port = child
            .inlets
            .iter()
            .chain(&child.outlets)
            .find(|p| p.index == k);
        match port
            .and_then(|p| sub.connections.get(p.name.as_str()))
            .and_then(|v| v.first())
        {
            Some(bound) => map.streams.push(*bound),
            None => {
                fs.streams.push(Stream {
                    name: map.q(&st.name),
                    feed: st.feed.clone(),
                    estimate: st.estimate.clone(),
                    energy: st.energy,
                    unit: st.unit.clone(),
                    span: st.span,
                });
                map.streams
                    .push(ir::Id::new(fs.streams.len() - 1, map.q(&st.name)));
            }
        }
    }
}

/// The child's blocks under qualified names, connected to the parent's streams.
fn copy_blocks(fs: &mut Flowsheet, child: &Flowsheet, map: &Mapping) {
    for b in &child.blocks {
        fs.blocks.push(Block {
            name: map.q(&b.name),
            unit: b.unit,
            connections: b
                .connections
                .iter()
                .map(|(p, v)| (p.clone(), v.iter().map(|s| map.streams[s.index]).collect()))
                .collect(),
            params: b.params.clone(),
            span: b.span,
        });
    }
}

/// Whether a quantity is an attribute of one of the child's inlets that the parent binds.
fn is_bound_port(child: &Flowsheet, sub: &SubFlowsheet, x: &Quantity) -> bool {
    match x {
        Quantity::Stream { stream, .. } => child
            .inlets
            .iter()
            .any(|p| p.index == stream.index && sub.connections.contains_key(p.name.as_str())),
        _ => false,
    }
}

/// The child's design specs, none varying an inlet the parent supplies.
fn copy_specs(
    c: &mut Checker,
    fs: &mut Flowsheet,
    child: &Flowsheet,
    sub: &SubFlowsheet,
    map: &Mapping,
) {
    for s in &child.specs {
        if is_bound_port(child, sub, &s.vary) {
            c.error(
                Error::new(
                    codes::INLET_FROM_OUTSIDE,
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
            target: map.expr(&s.target),
            value: map.expr(&s.value),
            vary: map.quantity(&s.vary),
            lo: s.lo,
            hi: s.hi,
            vary_unit: s.vary_unit.clone(),
            target_unit: s.target_unit.clone(),
            span: s.span,
        });
    }
}

/// The child's calculators, none setting an inlet the parent supplies.
fn copy_calculators(
    c: &mut Checker,
    fs: &mut Flowsheet,
    child: &Flowsheet,
    sub: &SubFlowsheet,
    map: &Mapping,
) {
    for k in &child.calculators {
        if is_bound_port(child, sub, &k.target) {
            c.error(
                Error::new(
                    codes::INLET_FROM_OUTSIDE,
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
            target: map.quantity(&k.target),
            value: map.expr(&k.value),
            span: k.span,
        });
    }
}

/// The child's outputs under qualified names, with their dimensions and the units the child
/// shows them in.
fn copy_outputs(c: &mut Checker, fs: &mut Flowsheet, child: &Flowsheet, map: &Mapping) {
    for (n, e) in &child.outputs {
        let dm = output_dim(c, child, n);
        c.output_dims.insert((fs.name.clone(), map.q(n)), dm);
        fs.outputs.push((map.q(n), map.expr(e)));
        // The unit the child shows the output in, unless the parent says otherwise.
        if let Some(t) = child.table.iter().find(|t| t.output && &t.column == n) {
            if !fs.table.iter().any(|x| x.output && x.column == map.q(n)) {
                fs.table.push(ir::TableUnit {
                    column: map.q(n),
                    ..t.clone()
                });
            }
        }
    }
}
