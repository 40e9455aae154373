//! The design specs: the checks before a solve, their scales and tolerances, and how they are
//! solved around the converged flowsheet (Brent's method for one, Newton's method for several,
//! one at a time when Newton's fails).

use super::brent::{brent, brent_one};
use super::node::Node;
use super::topology::{graph_of, graph_ports, reads};
use super::with_tears::with_tears;
use super::work::{describe, Work};
use crate::flowsheet::FlowError;
use crate::ir::{self, Quantity};
use crate::numerics::{self, fixed_point};

/// Checks before anything is solved: a spec's target depends on what it varies, no quantity
/// is varied by two specs, and no spec varies what a calculator sets.
pub(super) fn check_specs(w: &Work) -> Result<(), FlowError> {
    let fs = w.fs;
    let all_ports = graph_ports(&w.ports, &w.energy);
    let g = graph_of(fs, &all_ports);
    for (i, s) in fs.specs.iter().enumerate() {
        for t in &fs.specs[..i] {
            if t.vary == s.vary {
                return Err(
                    FlowError::new(format!("two specs vary `{}`", describe(fs, &s.vary)))
                        .at(s.span, "second spec varying it")
                        .note("each spec needs its own quantity to vary"),
                );
            }
        }
        if let Some(c) = fs.calculators.iter().find(|c| c.target == s.vary) {
            return Err(FlowError::new(format!(
                "a spec varies `{}`, which a calculator sets",
                describe(fs, &s.vary)
            ))
            .at(s.span, "this spec")
            .note(format!(
                "the calculator at byte {} sets it on every pass",
                c.span.start
            )));
        }
        // Feeds written over the varied quantity (a `param`).
        let live_over = |st: usize| -> bool {
            fs.streams[st].feed.as_ref().is_some_and(|f| {
                let mut qs = Vec::new();
                for (_, e) in &f.live {
                    reads(fs, e, &mut qs, 0);
                }
                qs.contains(&s.vary)
            })
        };
        // Nodes the varied quantity reaches.
        let start: Vec<usize> = match &s.vary {
            Quantity::Stream { stream, .. } => w
                .ports
                .iter()
                .enumerate()
                .filter(|(_, (ins, _))| ins.contains(&stream.index))
                .map(|(b, _)| Node::Block(b).vertex(fs))
                .chain(
                    fs.calculators
                        .iter()
                        .enumerate()
                        .filter(|(_, c)| {
                            let mut qs = Vec::new();
                            reads(fs, &c.value, &mut qs, 0);
                            qs.iter().any(|q| matches!(q, Quantity::Stream { stream: st, .. } if st.index == stream.index))
                        })
                        .map(|(k, _)| Node::Calc(k).vertex(fs)),
                )
                .collect(),
            Quantity::Block { block, .. } => vec![Node::Block(block.index).vertex(fs)],
            Quantity::Param { .. } => fs
                .calculators
                .iter()
                .enumerate()
                .filter(|(_, c)| {
                    let mut qs = Vec::new();
                    reads(fs, &c.value, &mut qs, 0);
                    qs.contains(&s.vary)
                })
                .map(|(k, _)| Node::Calc(k).vertex(fs))
                .chain(
                    w.ports
                        .iter()
                        .enumerate()
                        .filter(|(_, (ins, _))| ins.iter().any(|&st| live_over(st)))
                        .map(|(b, _)| Node::Block(b).vertex(fs)),
                )
                .collect(),
            Quantity::Output { .. } => vec![],
        };
        let mut reach = vec![false; g.nodes];
        let mut stack = start;
        while let Some(v) = stack.pop() {
            if reach[v] {
                continue;
            }
            reach[v] = true;
            for e in g.edges.iter().filter(|e| e.from == v) {
                stack.push(e.to);
            }
        }
        let mut qs = Vec::new();
        reads(fs, &s.target, &mut qs, 0);
        reads(fs, &s.value, &mut qs, 0);
        let depends = qs.iter().any(|q| match q {
            Quantity::Stream { stream, .. } => {
                matches!(&s.vary, Quantity::Stream { stream: v, .. } if v.index == stream.index)
                    || live_over(stream.index)
                    || all_ports
                        .iter()
                        .enumerate()
                        .any(|(b, (_, outs))| {
                            reach[Node::Block(b).vertex(fs)] && outs.contains(&stream.index)
                        })
                    || fs.calculators.iter().enumerate().any(|(k, c)| {
                        reach[Node::Calc(k).vertex(fs)]
                            && matches!(&c.target, Quantity::Stream { stream: t, .. } if t.index == stream.index)
                    })
            }
            Quantity::Block { block, .. } => reach[Node::Block(block.index).vertex(fs)],
            Quantity::Param { .. } => *q == s.vary,
            Quantity::Output { .. } => false,
        });
        if !depends {
            return Err(FlowError::new(format!(
                "this spec's target does not depend on `{}`, which it varies",
                describe(fs, &s.vary)
            ))
            .at(
                s.span,
                "nothing it measures is downstream of what it varies",
            )
            .note("vary a feed or a block parameter upstream of the quantity the spec sets"));
        }
    }
    Ok(())
}

impl Work<'_> {
    /// The scale of a spec: the largest of its value, its target and every quantity they read
    /// (so that a target of zero, `a.T - b.T == 0 K`, has the scale of the temperatures).
    pub(super) fn spec_scale(&self, s: &ir::DesignSpec) -> f64 {
        let mut qs = Vec::new();
        reads(self.fs, &s.target, &mut qs, 0);
        reads(self.fs, &s.value, &mut qs, 0);
        let mut scale = self
            .expr(&s.target)
            .unwrap_or(0.0)
            .abs()
            .max(self.expr(&s.value).unwrap_or(0.0).abs());
        for q in &qs {
            if let Ok(v) = self.quantity(q) {
                if v.is_finite() {
                    scale = scale.max(v.abs());
                }
            }
        }
        scale.max(1e-300)
    }

    /// A spec is met when its value is within `spec_rtol` of its scale of its target.
    pub(super) fn spec_tolerance(&self, s: &ir::DesignSpec) -> f64 {
        self.opt.spec_rtol * self.spec_scale(s)
    }
}

/// Every spec's residual `(value - target)` scaled by its tolerance unit.
pub(super) fn spec_residuals(w: &mut Work, x: &[f64]) -> Result<Vec<f64>, FlowError> {
    for (s, &v) in w.fs.specs.iter().zip(x) {
        w.set(&s.vary, v)?;
    }
    w.spec_evaluations += 1;
    w.converge_all()?;
    w.fs.specs
        .iter()
        .map(|s| Ok(w.expr(&s.target)? - w.expr(&s.value)?))
        .collect()
}

/// Solves the design specs (if any) around the whole flowsheet.
pub(super) fn solve_specs(w: &mut Work) -> Result<(), FlowError> {
    let specs = w.fs.specs.clone();
    if specs.is_empty() {
        return w.converge_all();
    }
    let x0: Vec<f64> = specs
        .iter()
        .map(|s| w.get(&s.vary).map(|v| v.clamp(s.lo, s.hi)))
        .collect::<Result<_, _>>()?;
    if w.opt.specs_with_tears && w.plan.iter().any(|c| !c.tears.is_empty()) {
        return with_tears(w, x0);
    }
    if specs.len() == 1 {
        return brent(w, x0[0]);
    }
    match newton(w, x0.clone()) {
        Ok(()) => Ok(()),
        // Newton's error is kept for the report when the specs one at a time fail too.
        Err(e) => one_by_one(w, x0).map_err(|g| {
            let mut g = g;
            g.notes.push(format!(
                "Newton's method on the specs together failed first: {}",
                e.message
            ));
            g
        }),
    }
}

/// Several specs one at a time (Brent on each in turn, the others held), sweeping until every
/// spec is met: slower than Newton's method when the specs interact, but safe where a spec's
/// value stops responding to its variable (a boiler outlet that is all vapour) and Newton's
/// Jacobian is singular. Specs that do not feed back on earlier ones (the usual chain of a
/// plant: the furnace's feed, then the boiler's water) are met in one sweep.
pub(super) fn one_by_one(w: &mut Work, mut x: Vec<f64>) -> Result<(), FlowError> {
    let specs = w.fs.specs.clone();
    let met = |w: &Work, r: &[f64]| {
        specs
            .iter()
            .zip(r)
            .all(|(s, ri)| ri.abs() <= w.spec_tolerance(s))
    };
    let mut last_gap = None;
    let mut probed = false;
    for _ in 0..w.opt.spec_max_iter {
        let r = spec_residuals(w, &x)?;
        if met(w, &r) {
            if probed {
                return Ok(());
            }
            // The Jacobian at the answer by differences, for solves warm-started from it (a
            // probe that fails leaves none), then the flowsheet back at the answer, checked.
            probed = true;
            let f0: Vec<f64> = specs
                .iter()
                .zip(&r)
                .map(|(s, ri)| ri / w.spec_scale(s))
                .collect();
            let n = specs.len();
            let mut jac = Some(vec![vec![0.0; n]; n]);
            for j in 0..n {
                let h = 1e-7 * (specs[j].hi - specs[j].lo).max(x[j].abs() * 1e-3);
                let mut xj = x.clone();
                xj[j] = if x[j] + h <= specs[j].hi {
                    x[j] + h
                } else {
                    x[j] - h
                };
                let step = xj[j] - x[j];
                match spec_residuals(w, &xj) {
                    Ok(rj) => {
                        if let Some(m) = jac.as_mut() {
                            for i in 0..n {
                                m[i][j] = (rj[i] / w.spec_scale(&specs[i]) - f0[i]) / step;
                            }
                        }
                    }
                    Err(_) => jac = None,
                }
            }
            w.spec_jacobian = jac;
            // The next pass restores x and checks it again.
            continue;
        }
        // A spec that cannot be met while the others are still far from theirs (a production
        // target before the furnace's feed is right, a bed's inlet before the bed above it
        // gives the right outlet) is held at the end of its range nearer its target, and tried
        // again on the next sweep, for as long as the sweeps bring the unmet specs closer.
        let mut failed = None;
        let mut gap = 0.0;
        for k in 0..specs.len() {
            match brent_one(w, k, &x) {
                Ok(()) => x[k] = w.get(&specs[k].vary)?,
                Err(u) => {
                    if let Some((end, r)) = u.nearest {
                        x[k] = end;
                        gap += (r / w.spec_scale(&specs[k])).abs();
                    } else {
                        gap = f64::INFINITY;
                    }
                    failed = failed.or(Some(u.error));
                }
            }
        }
        match failed {
            Some(e) if last_gap.is_some_and(|g: f64| gap >= 0.99 * g) => return Err(e),
            Some(_) => last_gap = Some(gap),
            None => last_gap = None,
        }
    }
    // The last sweep may have met every spec.
    let r = spec_residuals(w, &x)?;
    if met(w, &r) {
        return Ok(());
    }
    Err(FlowError::new(format!(
        "the design specs did not converge in {} sweeps, one spec at a time",
        w.opt.spec_max_iter
    ))
    .at(specs[0].span, "first of the specs"))
}

/// Several specs at once: Newton's method with a forward-difference Jacobian, steps kept inside
/// the bounds and halved until the scaled residual falls.
pub(super) fn newton(w: &mut Work, mut x: Vec<f64>) -> Result<(), FlowError> {
    let specs = w.fs.specs.clone();
    let n = specs.len();
    let scaled = |w: &Work, r: &[f64]| -> Vec<f64> {
        specs
            .iter()
            .zip(r)
            .map(|(s, ri)| ri / w.spec_scale(s))
            .collect()
    };
    let norm = |v: &[f64]| v.iter().map(|a| a * a).sum::<f64>().sqrt();
    let mut r = spec_residuals(w, &x)?;
    // A warm start brings the Jacobian of the solution it starts from; it is updated by
    // Broyden's rule after each step and computed afresh by differences when a step it gives
    // does not lower the residual.
    let mut jac: Option<Vec<Vec<f64>>> = w
        .spec_jacobian
        .take()
        .filter(|j| j.len() == n && j.iter().all(|row| row.len() == n));
    for _ in 0..w.opt.spec_max_iter {
        let done = specs
            .iter()
            .zip(&r)
            .all(|(s, ri)| ri.abs() <= w.spec_tolerance(s));
        if done {
            w.spec_jacobian = jac;
            return Ok(());
        }
        let f0 = scaled(w, &r);
        let fresh = jac.is_none();
        let j_now = match jac.take() {
            Some(j) => j,
            None => {
                let mut j_fd = vec![vec![0.0; n]; n];
                for j in 0..n {
                    let h = 1e-7 * (specs[j].hi - specs[j].lo).max(x[j].abs() * 1e-3);
                    let mut xj = x.clone();
                    xj[j] = if x[j] + h <= specs[j].hi {
                        x[j] + h
                    } else {
                        x[j] - h
                    };
                    let step = xj[j] - x[j];
                    let rj = spec_residuals(w, &xj)?;
                    let fj = scaled(w, &rj);
                    for i in 0..n {
                        j_fd[i][j] = (fj[i] - f0[i]) / step;
                    }
                }
                j_fd
            }
        };
        let minus_f0: Vec<f64> = f0.iter().map(|v| -v).collect();
        let Ok(dx) = numerics::solve(&j_now, &minus_f0) else {
            if fresh {
                return Err(FlowError::new(
                    "the design specs are not independent: their Jacobian is singular",
                )
                .at(specs[0].span, "first of the specs"));
            }
            // The carried Jacobian is stale: differences next time.
            continue;
        };
        let mut t = 1.0;
        let base = norm(&f0);
        let mut improved = false;
        let (xt, rt) = loop {
            let xt: Vec<f64> = (0..n)
                .map(|i| (x[i] + t * dx[i]).clamp(specs[i].lo, specs[i].hi))
                .collect();
            let rt = spec_residuals(w, &xt)?;
            if norm(&scaled(w, &rt)) < base {
                improved = true;
                break (xt, rt);
            }
            if !fresh || t < 1e-4 {
                break (xt, rt);
            }
            t *= 0.5;
        };
        if !improved && !fresh {
            // A step of the carried Jacobian that does not help: the flowsheet back at x (the
            // scales and the next differences read it), differences from there.
            r = spec_residuals(w, &x)?;
            continue;
        }
        // Broyden's update of the Jacobian along the step taken.
        let ft = scaled(w, &rt);
        let s: Vec<f64> = (0..n).map(|i| xt[i] - x[i]).collect();
        let y: Vec<f64> = (0..n).map(|i| ft[i] - f0[i]).collect();
        let mut j_next = j_now;
        fixed_point::update_jacobian(&mut j_next, &s, &y);
        jac = Some(j_next);
        x = xt;
        r = rt;
    }
    Err(FlowError::new(format!(
        "the design specs did not converge in {} iterations",
        w.opt.spec_max_iter
    ))
    .at(specs[0].span, "first of the specs"))
}
