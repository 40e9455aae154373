//! The tear loop: a component of the calculation order converged by passes over its nodes,
//! the tears updated by the chosen accelerator, and the report of a loop that does not
//! converge.

use super::node::Node;
use super::work::Work;
use super::Method;
use crate::base::fmt::fmt_number;
use crate::flowsheet::StreamState;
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
        // The last two passes (tears in, tears out), for the loop's gain; the restarts of the
        // accelerator from direct substitution.
        let mut passes: Vec<(Vec<f64>, Vec<f64>)> = Vec::with_capacity(3);
        let mut restarts = 0;
        // The passes since the last restart: the residual is compared with their best.
        let mut since = 0;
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
            // Safeguards of an accelerated point: one whose residual is a thousand times the
            // best so far is left by direct substitution, with the accelerator's history
            // dropped (its model of the loop was wrong; Broyden is not monotone, and smaller
            // rises are its normal course); so is a step that would empty a tear the units
            // fill (the model's fixed point has negative flows: a loop that amplifies).
            let best = history[since.min(history.len() - 1)..history.len() - 1]
                .iter()
                .copied()
                .fold(f64::INFINITY, f64::min);
            let grew =
                !matches!(self.opt.method, Method::Direct) && prev_g.is_some() && r > 1e3 * best;
            let mut next = if grew {
                restarts += 1;
                since = history.len();
                accel.reset();
                g.clone()
            } else {
                accel.step(&x, &g)
            };
            if !grew && self.limit_step(&comp.tears, &mut next, &x, &g) {
                restarts += 1;
                since = history.len();
                accel.reset();
                next.clone_from(&g);
            }
            self.clamp(&comp.tears, &mut next, &g);
            passes.push((x.clone(), g.clone()));
            if passes.len() > 2 {
                passes.remove(0);
            }
            prev_g = Some(g);
            x = next;
        }
        let lr = &mut self.loops[li];
        lr.converged = false;
        lr.history = history;
        let last = prev_g.unwrap_or_else(|| x.clone());
        let mut e = self.divergence(&comp, li, &first, &last, &passes);
        if restarts > 0 {
            e = e.note(format!(
                "the accelerator was restarted {restarts} time{} from direct substitution (a step that grew the residual or left the flows it was given)",
                if restarts == 1 { "" } else { "s" }
            ));
        }
        Err(e)
    }

    /// Limits an accelerated point `next` (from tears `x` that the units turned into `g`): it
    /// moves the flows at most ten times as far from `g` as the larger of the direct step and
    /// the flowsheet's feeds, so that a loop the accelerator misjudges (one that keeps what
    /// it is given) cannot jump its flows by orders of magnitude in one step. True when the
    /// point would empty a tear stream that the units fill: the accelerator's fixed point has
    /// negative flows, and the caller falls back to direct substitution.
    fn limit_step(&self, tears: &[usize], next: &mut [f64], x: &[f64], g: &[f64]) -> bool {
        let n = self.m.components.len();
        let w = n + 3;
        let fed: f64 = (0..self.streams.len())
            .filter(|&s| self.feeds[s].is_some())
            .map(|s| self.streams[s].flows.iter().sum::<f64>())
            .sum();
        let (mut direct, mut dev) = (0.0f64, 0.0f64);
        for (k, &t) in tears.iter().enumerate() {
            if self.fs.streams[t].energy {
                continue;
            }
            let total = |v: &[f64]| v[k * w..k * w + n].iter().sum::<f64>();
            if total(g) > 0.0 && total(next) <= 0.0 {
                return true;
            }
            for i in k * w..k * w + n {
                direct = direct.max((g[i] - x[i]).abs());
                dev = dev.max((next[i] - g[i]).abs());
            }
        }
        let cap = 10.0 * direct.max(fed);
        if dev > cap && dev.is_finite() {
            let s = cap / dev;
            for (v, gv) in next.iter_mut().zip(g) {
                *v = gv + s * (*v - gv);
            }
        }
        false
    }

    /// The error of a loop that did not converge: its tears, the last residual and the stream
    /// that changed most.
    fn divergence(
        &self,
        comp: &graph::Component,
        li: usize,
        first: &[f64],
        last: &[f64],
        passes: &[(Vec<f64>, Vec<f64>)],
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
            let growth = if b > a {
                format!(
                    "keeps growing ({} mol/s at the start, {} mol/s after the last pass)",
                    fmt_number(a),
                    fmt_number(b)
                )
            } else {
                format!("carries {} mol/s after the last pass", fmt_number(b))
            };
            e = e.note(format!(
                "material enters the loop at {} kg/s and leaves it at {} kg/s, most of the difference {} ({} mol/s in, {} mol/s out): stream `{}` {growth}; a species that enters the loop and cannot leave it accumulates (add a purge or a reaction that consumes it), and a loop that recycles nearly everything needs more passes (`solver.max_iterations`)",
                fmt_number(m_in),
                fmt_number(m_out),
                self.m.components[i].name,
                fmt_number(enters[i]),
                fmt_number(leaves[i]),
                self.fs.streams[comp.tears[k]].name,
            ));
        }
        if let Some(note) = self.gain_note(comp, passes) {
            e = e.note(note);
        }
        // A block of the loop that makes or destroys matter in its last evaluation (the
        // streams themselves mix passes: a tear holds what its producer made from the last
        // point, its consumer took the point).
        for &b in &blocks {
            let Some((ins, _, ev)) = &self.memo[b] else {
                continue;
            };
            let side =
                |ss: &[StreamState]| -> f64 { ss.iter().map(|s| s.mass_flow_of(self.th)).sum() };
            let (a, z) = (side(ins), side(&ev.outlets));
            if (z - a).abs() > 1e-6 * a.abs().max(z.abs()) && (a > 0.0 || z > 0.0) {
                e = e.note(format!(
                    "block `{}` gives {} kg/s for the {} kg/s it takes in its last evaluation: it {} matter, which no steady state of a loop can absorb",
                    self.fs.blocks[b].name,
                    fmt_number(z),
                    fmt_number(a),
                    if z > a { "makes" } else { "destroys" }
                ));
                break;
            }
        }
        e
    }

    /// The loop's gain from its last two passes: how much the tear carrying most flow changes
    /// on a pass for a change in what it was given. Above one the loop amplifies what goes
    /// round it and has no steady state with positive flows.
    fn gain_note(
        &self,
        comp: &graph::Component,
        passes: &[(Vec<f64>, Vec<f64>)],
    ) -> Option<String> {
        let [(x0, g0), (x1, g1)] = passes else {
            return None;
        };
        let n = self.m.components.len();
        let total = |v: &[f64], k: usize| v[k * (n + 3)..k * (n + 3) + n].iter().sum::<f64>();
        let k = (0..comp.tears.len())
            .filter(|&k| !self.fs.streams[comp.tears[k]].energy)
            .max_by(|&p, &q| total(g1, p).total_cmp(&total(g1, q)))?;
        let (dx, dg) = (total(x1, k) - total(x0, k), total(g1, k) - total(g0, k));
        let gain = dg / dx;
        (dx.abs() > 0.0 && gain.is_finite() && gain > 1.0 + 1e-3).then(|| {
            format!(
                "a pass returns {} times the change it is given in `{}` ({} mol/s more in, {} mol/s more out): the loop amplifies what goes round it, so it has no steady state with positive flows (a block that makes matter, or a split that returns more than the loop gives it)",
                fmt_number(gain),
                self.fs.streams[comp.tears[k]].name,
                fmt_number(dx),
                fmt_number(dg)
            )
        })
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
