//! The tear loop: a component of the calculation order converged by passes over its nodes,
//! the tears updated by the chosen accelerator, and the report of a loop that does not
//! converge.

use super::node::Node;
use super::work::Work;
use super::Method;
use crate::base::fmt::fmt_number;
use crate::flowsheet::{graph, FlowError};
use crate::numerics::fixed_point::{self, Accelerator};

impl Work<'_> {
    /// Converges one component; its loop report is updated.
    pub(super) fn converge(&mut self, ci: usize, li: Option<usize>) -> Result<(), FlowError> {
        let comp = self.plan[ci].clone();
        if comp.tears.is_empty() {
            for &v in &comp.order {
                self.exec(Node::of(v, self.fs))?;
            }
            return Ok(());
        }
        let li = li.expect("a component with tears has a loop report");
        let mut x = self.pack(&comp.tears);
        let first = x.clone();
        let mut history = Vec::new();
        let mut accel: Box<dyn Accelerator> = match self.opt.method {
            Method::Direct => Box::new(fixed_point::Direct),
            Method::Wegstein { q_min, q_max } => Box::new(fixed_point::Wegstein::new(q_min, q_max)),
            Method::Broyden => Box::new(fixed_point::Broyden::new()),
        };
        // The last tears computed from an accelerated point (the accelerator has history).
        let mut prev_g: Option<Vec<f64>> = None;
        // The last tears the units computed themselves (a direct-substitution point).
        let mut last_g: Option<Vec<f64>> = None;
        for it in 1..=self.opt.max_iter {
            self.unpack(&comp.tears, &x);
            let mut failed = None;
            for &v in &comp.order {
                if let Err(e) = self.exec(Node::of(v, self.fs)) {
                    failed = Some(e);
                    break;
                }
            }
            if let Some(e) = failed {
                // An accelerated step can leave what the units accept (a temperature outside
                // the data): go back to the last computed tears and restart the accelerator.
                // A unit that fails on values the units computed is an error.
                match last_g.take() {
                    Some(g) if prev_g.is_some() => {
                        // The failed pass is a pass: it counts.
                        let lr = &mut self.loops[li];
                        lr.iterations = it;
                        lr.total_iterations += 1;
                        x = g;
                        prev_g = None;
                        accel.reset();
                        continue;
                    }
                    _ => return Err(e),
                }
            }
            let g = self.pack(&comp.tears);
            last_g = Some(g.clone());
            let r = self.residual(&x, &g);
            history.push(r);
            let lr = &mut self.loops[li];
            lr.iterations = it;
            lr.total_iterations += 1;
            if r <= self.opt.rtol {
                lr.converged = true;
                lr.history = history;
                // One more pass from the converged tears, so that every unit downstream of a
                // tear sees the values its producer computed.
                self.unpack(&comp.tears, &g);
                for &v in &comp.order {
                    self.exec(Node::of(v, self.fs))?;
                }
                return Ok(());
            }
            if g.iter().any(|v| !v.is_finite()) {
                break;
            }
            let mut next = accel.step(&x, &g);
            self.clamp(&comp.tears, &mut next, &g);
            prev_g = Some(g);
            x = next;
        }
        let lr = &mut self.loops[li];
        lr.converged = false;
        lr.history = history;
        let last = prev_g.unwrap_or_else(|| x.clone());
        Err(self.divergence(&comp, li, &first, &last))
    }

    /// The error of a loop that did not converge: its tears, the last residual and the stream
    /// that changed most.
    fn divergence(
        &self,
        comp: &graph::Component,
        li: usize,
        first: &[f64],
        last: &[f64],
    ) -> FlowError {
        let n = self.m.components.len();
        let lr = &self.loops[li];
        let mut e = FlowError::new(format!(
            "the loop through {} did not converge in {} iterations (tears {}; last residual {:.3e}, tolerance {:.0e})",
            lr.blocks.iter().map(|b| format!("`{b}`")).collect::<Vec<_>>().join(", "),
            lr.iterations,
            lr.tears.iter().map(|b| format!("`{b}`")).collect::<Vec<_>>().join(", "),
            lr.history.last().copied().unwrap_or(f64::NAN),
            self.opt.rtol
        ));
        // A species that enters the loop and does not leave it accumulates, whatever the
        // accelerator makes of it: compare what enters the loop's blocks from outside with
        // what leaves them, species by species, on the last pass.
        let blocks: Vec<usize> = comp
            .order
            .iter()
            .filter_map(|&v| match Node::of(v, self.fs) {
                Node::Block(b) => Some(b),
                Node::Calc(_) => None,
            })
            .collect();
        let made: Vec<usize> = blocks
            .iter()
            .flat_map(|&b| self.ports[b].1.clone())
            .collect();
        let used: Vec<usize> = blocks
            .iter()
            .flat_map(|&b| self.ports[b].0.clone())
            .collect();
        let (mut enters, mut leaves) = (vec![0.0; n], vec![0.0; n]);
        for &st in used.iter().filter(|s| !made.contains(s)) {
            for (a, f) in enters.iter_mut().zip(&self.streams[st].flows) {
                *a += f;
            }
        }
        for &st in made.iter().filter(|s| !used.contains(s)) {
            for (a, f) in leaves.iter_mut().zip(&self.streams[st].flows) {
                *a += f;
            }
        }
        // By mass, which reactions conserve: a loop that lets out less than half of what it
        // takes in is still filling up.
        let mass = |v: &[f64]| -> f64 {
            v.iter()
                .zip(&self.m.components)
                .map(|(x, c)| x * c.molar_mass)
                .sum()
        };
        let (m_in, m_out) = (mass(&enters), mass(&leaves));
        if m_in > 0.0 && m_out < 0.5 * m_in {
            let i = (0..n)
                .max_by(|&i, &j| {
                    let d = |k: usize| (enters[k] - leaves[k]) * self.m.components[k].molar_mass;
                    d(i).total_cmp(&d(j))
                })
                .unwrap_or(0);
            // The tear that carries most of it, at the start and after the last pass.
            let k = (0..comp.tears.len())
                .max_by(|&p, &q| last[p * (n + 3) + i].total_cmp(&last[q * (n + 3) + i]))
                .unwrap_or(0);
            let a: f64 = first[k * (n + 3)..k * (n + 3) + n].iter().sum();
            let b: f64 = last[k * (n + 3)..k * (n + 3) + n].iter().sum();
            e = e.note(format!(
                "material enters the loop at {} kg/s and leaves it at {} kg/s, most of the difference {} ({} mol/s in, {} mol/s out): stream `{}` keeps growing ({} mol/s at the start, {} mol/s after the last pass); a species that enters the loop and cannot leave it accumulates (add a purge or a reaction that consumes it), and a loop that recycles nearly everything needs more passes (`solver.max_iterations`)",
                fmt_number(m_in),
                fmt_number(m_out),
                self.m.components[i].name,
                fmt_number(enters[i]),
                fmt_number(leaves[i]),
                self.fs.streams[comp.tears[k]].name,
                fmt_number(a),
                fmt_number(b)
            ));
        }
        e
    }

    /// Converges every component in calculation order.
    pub(super) fn converge_all(&mut self) -> Result<(), FlowError> {
        let mut li = 0;
        for ci in 0..self.plan.len() {
            let has_loop = !self.plan[ci].tears.is_empty();
            self.converge(ci, has_loop.then_some(li))?;
            if has_loop {
                li += 1;
            }
        }
        Ok(())
    }
}
