//! The flowsheet as a graph: each block's material and energy ports, and the edges between
//! blocks and calculators that the streams, the calculators' targets and what they read make.

use super::node::Node;
use crate::flowsheet::graph::{Edge, Graph};
use crate::flowsheet::units;
use crate::ir::{self, BlockField, Flowsheet, Model, Quantity};
use std::collections::BTreeMap;

/// Each block's inlet and outlet streams, in its implementation's port order.
pub(super) fn ports_of(m: &Model, fs: &Flowsheet) -> Vec<(Vec<usize>, Vec<usize>)> {
    fs.blocks
        .iter()
        .map(|b| {
            let (ins, outs) = units::ports(&m[b.unit]);
            let pick = |names: &[&str]| -> Vec<usize> {
                names
                    .iter()
                    .filter_map(|p| b.connections.get(*p))
                    .flatten()
                    .map(|s| s.index)
                    .collect()
            };
            (pick(&ins), pick(&outs))
        })
        .collect()
}

/// Each block's energy inlets and outlets that are connected: (port, stream).
/// A block's connected energy inlets and outlets: port, stream, and the parameter (inlet) or
/// result (outlet) slot of the port's name.
pub(super) type EnergyPorts = (Vec<(String, usize, usize)>, Vec<(String, usize, usize)>);

pub(super) fn energy_ports_of(m: &Model, fs: &Flowsheet) -> Vec<EnergyPorts> {
    fs.blocks
        .iter()
        .map(|b| {
            let u = &m[b.unit];
            let l = units::layout(u);
            let pick = |names: &[String], slots: &[String]| -> Vec<(String, usize, usize)> {
                names
                    .iter()
                    .filter_map(|p| {
                        let stream = b.connections.get(p)?.first()?.index;
                        // A port without a slot of its name fails where it is used.
                        let slot = slots.iter().position(|x| x == p).unwrap_or(usize::MAX);
                        Some((p.clone(), stream, slot))
                    })
                    .collect()
            };
            (
                pick(&u.energy_inlets, &l.params),
                pick(&u.energy_outlets, &l.results),
            )
        })
        .collect()
}

/// The ports the graph sees: material and energy streams alike.
pub(super) fn graph_ports(
    ports: &[(Vec<usize>, Vec<usize>)],
    energy: &[EnergyPorts],
) -> Vec<(Vec<usize>, Vec<usize>)> {
    ports
        .iter()
        .zip(energy)
        .map(|((i, o), (ei, eo))| {
            (
                i.iter().copied().chain(ei.iter().map(|x| x.1)).collect(),
                o.iter().copied().chain(eo.iter().map(|x| x.1)).collect(),
            )
        })
        .collect()
}

/// The stream graph of a flowsheet: blocks are nodes `0..`, calculators follow.
pub fn graph(m: &Model, fs: &Flowsheet) -> Graph {
    graph_of(fs, &graph_ports(&ports_of(m, fs), &energy_ports_of(m, fs)))
}

/// The quantities an expression reads, with outputs expanded to what they read.
pub(super) fn reads(fs: &Flowsheet, e: &ir::Expr, out: &mut Vec<Quantity>, depth: usize) {
    for v in e.vars() {
        let q = &fs.quantities[v];
        if let (Quantity::Output { output, .. }, true) = (q, depth < 64) {
            if let Some((_, oe)) = fs.outputs.get(*output) {
                reads(fs, oe, out, depth + 1);
            }
        } else if !out.contains(q) {
            out.push(q.clone());
        }
    }
}

/// The graph of a flowsheet given each block's ports (inlets, outlets).
pub(super) fn graph_of(fs: &Flowsheet, ports: &[(Vec<usize>, Vec<usize>)]) -> Graph {
    let nb = fs.blocks.len();
    let mut producer: BTreeMap<usize, usize> = BTreeMap::new();
    let mut consumer: BTreeMap<usize, usize> = BTreeMap::new();
    for (b, (ins, outs)) in ports.iter().enumerate() {
        for &s in outs {
            producer.insert(s, b);
        }
        for &s in ins {
            consumer.insert(s, b);
        }
    }
    // Feeds and parameters set by calculators.
    let mut writer: BTreeMap<usize, usize> = BTreeMap::new();
    let mut param_writer: BTreeMap<(usize, BlockField), usize> = BTreeMap::new();
    // `param`s set by calculators (a sub-flowsheet's parameter given by an expression).
    let mut named_writer: BTreeMap<ir::ParamRef, usize> = BTreeMap::new();
    for (k, c) in fs.calculators.iter().enumerate() {
        let calc = Node::Calc(k).vertex(fs);
        match &c.target {
            Quantity::Stream { stream, .. } => {
                writer.insert(stream.index, calc);
            }
            Quantity::Block { block, slot, .. } => {
                param_writer.insert((block.index, *slot), calc);
            }
            Quantity::Param { param, .. } => {
                named_writer.insert(*param, calc);
            }
            Quantity::Output { .. } => {}
        }
    }
    let mut edges = Vec::new();
    for (b, (ins, _)) in ports.iter().enumerate() {
        for &s in ins {
            if let Some(&p) = producer.get(&s) {
                edges.push(Edge {
                    from: p,
                    to: b,
                    stream: Some(s),
                });
            }
            if let Some(&w) = writer.get(&s) {
                edges.push(Edge {
                    from: w,
                    to: b,
                    stream: None,
                });
            }
        }
    }
    // A feed written over a `param` that a calculator sets: the calculator runs before the
    // feed's consumer.
    for (s, st) in fs.streams.iter().enumerate() {
        let (Some(feed), Some(&b)) = (&st.feed, consumer.get(&s)) else {
            continue;
        };
        let mut qs = Vec::new();
        for (_, e) in &feed.live {
            reads(fs, e, &mut qs, 0);
        }
        for q in qs {
            if let Quantity::Param { param, .. } = q {
                if let Some(&w) = named_writer.get(&param) {
                    edges.push(Edge {
                        from: w,
                        to: b,
                        stream: None,
                    });
                }
            }
        }
    }
    for ((b, _), &k) in &param_writer {
        edges.push(Edge {
            from: k,
            to: *b,
            stream: None,
        });
    }
    for (k, c) in fs.calculators.iter().enumerate() {
        let calc = Node::Calc(k).vertex(fs);
        let mut qs = Vec::new();
        reads(fs, &c.value, &mut qs, 0);
        for q in qs {
            match q {
                Quantity::Stream { stream, .. } => {
                    if let Some(&p) = producer.get(&stream.index) {
                        edges.push(Edge {
                            from: p,
                            to: calc,
                            stream: Some(stream.index),
                        });
                    }
                    if let Some(&w) = writer.get(&stream.index) {
                        if w != calc {
                            edges.push(Edge {
                                from: w,
                                to: calc,
                                stream: None,
                            });
                        }
                    }
                }
                Quantity::Block { block, slot, .. } => {
                    if let Some(&w) = param_writer.get(&(block.index, slot)) {
                        edges.push(Edge {
                            from: w,
                            to: calc,
                            stream: None,
                        });
                    } else {
                        edges.push(Edge {
                            from: block.index,
                            to: calc,
                            stream: None,
                        });
                    }
                }
                Quantity::Param { param, .. } => {
                    if let Some(&w) = named_writer.get(&param) {
                        if w != calc {
                            edges.push(Edge {
                                from: w,
                                to: calc,
                                stream: None,
                            });
                        }
                    }
                }
                Quantity::Output { .. } => {}
            }
        }
    }
    edges.sort();
    edges.dedup();
    Graph {
        nodes: nb + fs.calculators.len(),
        edges,
    }
}
