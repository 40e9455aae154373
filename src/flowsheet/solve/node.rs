//! The nodes of the flowsheet's graph and how one is run: a block's unit operation on its
//! inlets, with its connected energy ports and a memo of its last evaluation, or a calculator
//! setting its target.

use super::work::{describe, Work};
use crate::flowsheet::{equations, units, FlowError, Phase, StreamState};
use crate::ir::Flowsheet;

/// A node of the flowsheet's graph: a block (by index in `Flowsheet::blocks`) or a calculator
/// (by index in `Flowsheet::calculators`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(super) enum Node {
    Block(usize),
    Calc(usize),
}

impl Node {
    /// The node of graph vertex `v`: blocks are vertices `0..`, calculators follow.
    pub(super) fn of(v: usize, fs: &Flowsheet) -> Node {
        let nb = fs.blocks.len();
        if v < nb {
            Node::Block(v)
        } else {
            Node::Calc(v - nb)
        }
    }

    /// Its vertex in the flowsheet's graph.
    pub(super) fn vertex(self, fs: &Flowsheet) -> usize {
        match self {
            Node::Block(b) => b,
            Node::Calc(k) => fs.blocks.len() + k,
        }
    }

    /// Its name in messages and loop reports: the block's, or `calc` and what the calculator
    /// sets.
    pub(super) fn name(self, fs: &Flowsheet) -> String {
        match self {
            Node::Block(b) => fs.blocks[b].name.clone(),
            Node::Calc(k) => format!("calc {}", describe(fs, &fs.calculators[k].target)),
        }
    }
}

/// The names of graph vertices, quoted, for a message.
pub(super) fn node_names(fs: &Flowsheet, nodes: &[usize]) -> String {
    nodes
        .iter()
        .map(|&v| format!("`{}`", Node::of(v, fs).name(fs)))
        .collect::<Vec<_>>()
        .join(", ")
}

impl Work<'_> {
    /// Runs one node: a block (unit operation) or a calculator.
    pub(super) fn exec(&mut self, node: Node) -> Result<(), FlowError> {
        match node {
            Node::Block(b) => self.exec_block(b),
            Node::Calc(k) => self.exec_calc(k),
        }
    }

    /// Runs calculator `k`: its target set to the value of its expression.
    fn exec_calc(&mut self, k: usize) -> Result<(), FlowError> {
        let c = &self.fs.calculators[k];
        let v = self.expr(&c.value).map_err(|e| {
            FlowError::new(format!(
                "the calculator for `{}` failed: {}",
                describe(self.fs, &c.target),
                e.message
            ))
            .at(c.span, "this calculator")
        })?;
        let target = c.target.clone();
        self.set(&target, v)?;
        Ok(())
    }

    /// Runs block `node`: its unit evaluated on its inlets and parameters (or answered from
    /// the memo when they have not changed), and what it computed stored.
    fn exec_block(&mut self, node: usize) -> Result<(), FlowError> {
        let block = &self.fs.blocks[node];
        let unit = &self.m[block.unit];
        let imp = unit.implementation;
        let (ins, outs) = &self.ports[node];
        let inlets: Vec<&StreamState> = ins.iter().map(|&s| &self.streams[s]).collect();
        // A connected energy inlet's power is the parameter of its name.
        let with_energy;
        let params = if self.energy[node].0.is_empty() {
            &self.params[node]
        } else {
            let mut p = self.params[node].clone();
            for (_, s, slot) in &self.energy[node].0 {
                p.set(*slot, self.power[*s]);
            }
            with_energy = p;
            &with_energy
        };
        let same = self.memo[node].as_ref().is_some_and(|(i, p, _)| {
            i.len() == inlets.len() && i.iter().zip(&inlets).all(|(a, b)| a == *b) && p == params
        });
        if same {
            self.reused += 1;
            let memo = self.memo[node].take().expect("checked");
            let stored = self.store(node, &memo.2);
            self.memo[node] = Some(memo);
            return stored;
        }
        self.evaluations += 1;
        let clock = std::time::Instant::now();
        let r = match &unit.equations {
            Some(eq) => equations::equations(
                eq,
                &self.layouts[node],
                outs.len(),
                &inlets,
                params,
                self.th,
            ),
            None => units::model(imp).evaluate(&inlets, params, self.th),
        };
        self.unit_seconds += clock.elapsed().as_secs_f64();
        let ev = r.map_err(|e| {
            FlowError::new(format!(
                "block `{}` ({}) failed: {e}",
                block.name,
                imp.name()
            ))
            .at(block.span, "this block")
        })?;
        // Rewritten in place: the memo's allocations are reused.
        match &mut self.memo[node] {
            Some((key, p, e)) => {
                key.truncate(inlets.len());
                for (k, s) in key.iter_mut().zip(&inlets) {
                    k.clone_from(s);
                }
                let n = key.len();
                key.extend(inlets[n..].iter().map(|s| (*s).clone()));
                p.clone_from(params);
                e.clone_from(&ev);
            }
            none => {
                let key = inlets.iter().map(|s| (*s).clone()).collect();
                *none = Some((key, params.clone(), ev.clone()));
            }
        }
        self.store(node, &ev)
    }

    /// Stores what block `node` computed, checked: its outlet streams, its results and the power
    /// on its connected energy outlets.
    fn store(&mut self, node: usize, r: &units::Evaluated) -> Result<(), FlowError> {
        let block = &self.fs.blocks[node];
        let unit = &self.m[block.unit];
        let imp = unit.implementation;
        let outs = &self.ports[node].1;
        if r.outlets.len() != outs.len() {
            return Err(FlowError::new(format!(
                "block `{}` ({}) computed {} outlets for its {} outlet streams",
                block.name,
                imp.name(),
                r.outlets.len(),
                outs.len()
            ))
            .at(block.span, "this block")
            .note("a multi-splitter takes one fraction per product stream"));
        }
        let written_in_aro = unit.equations.is_some();
        for (s, st) in outs.iter().zip(&r.outlets) {
            // A unit written in aro sets T and flows of copies of its inlet: water takes the
            // vapour fraction its new temperature gives, and water with other species becomes
            // a liquid solution.
            let settled;
            let st = if written_in_aro && st.phase == Phase::Water {
                settled = if self.th.is_water(&st.flows) {
                    self.th.state_at(&st.flows, st.p, st.phase, st.t, st.vf)
                } else if st.total() > 0.0 {
                    StreamState {
                        phase: Phase::Liquid,
                        vf: 0.0,
                        ..st.clone()
                    }
                } else {
                    st.clone()
                };
                &settled
            } else {
                st
            };
            if st.flows.iter().any(|x| !x.is_finite()) || !st.t.is_finite() || !st.p.is_finite() {
                return Err(FlowError::new(format!(
                    "block `{}` produced a non-finite value in stream `{}`",
                    block.name, self.fs.streams[*s].name
                ))
                .at(block.span, "this block"));
            }
            self.streams[*s].clone_from(st);
        }
        if r.results.len() != self.layouts[node].results.len() {
            return Err(FlowError::new(format!(
                "block `{}` ({}) computed {} results for the {} of its unit",
                block.name,
                imp.name(),
                r.results.len(),
                self.layouts[node].results.len()
            ))
            .at(block.span, "this block"));
        }
        // A connected energy outlet carries the result of its name.
        for (port, s, slot) in &self.energy[node].1 {
            match r.results.get(*slot) {
                Some(&v) if v.is_finite() => self.power[*s] = v,
                Some(_) => {
                    return Err(FlowError::new(format!(
                        "block `{}` produced a non-finite power on `{port}`",
                        block.name
                    ))
                    .at(block.span, "this block"))
                }
                None => {
                    return Err(FlowError::new(format!(
                        "block `{}` ({}) gave no value for its energy outlet `{port}`",
                        block.name,
                        imp.name()
                    ))
                    .at(block.span, "this block"))
                }
            }
        }
        self.results[node].clone_from(&r.results);
        Ok(())
    }
}
