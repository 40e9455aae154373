//! Optimisation over a study's inputs, in variables scaled to [0, 1] by their bounds.
//!
//! - Generalized pattern search (Torczon 1997; Audet & Dennis 2003): a search step that repeats
//!   the last successful move, then a complete poll of the 2n coordinate directions on the
//!   current mesh, all poll points solved in parallel; when it fails, a second poll along a
//!   turned orthonormal basis (OrthoMADS directions), then a step on the quadratic model of the
//!   objective and the constraints the coordinate poll gives (`model_step`), and when that
//!   fails the mesh halves. Infeasible and unconverged points are rejected (extreme barrier)
//!   and counted. The initial mesh is an
//!   input's sweep step when it has one (`from a to b steps n`), else a quarter of its range.
//! - COBYLA (Powell 1994), through the `cobyla` crate, for smooth problems: constraints scaled
//!   by their magnitude at the start; an unconverged point is given a large objective and a
//!   broken constraint, and counted.
//!
//! With samples every candidate is evaluated on the same samples (common random numbers), so
//! that two candidates differ by the decision alone.

use super::{PointSummary, Record, Runner, Shard};
use crate::base::Sense;
use crate::ir::StudyMethod;
use serde::Serialize;
use std::cell::RefCell;
use std::collections::{BTreeMap, HashMap};

/// One step of the search path.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Step {
    pub iteration: usize,
    /// `start`, `search` (the last move repeated), `poll` (a move), `model` (a step on the
    /// poll's quadratic model) or `refine` (a failed poll and model step: the mesh halves).
    pub kind: String,
    pub x: Vec<f64>,
    pub objective: f64,
    /// The mesh size relative to each input's range.
    pub mesh: f64,
}

#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct SearchReport {
    pub method: String,
    /// A feasible point was found.
    pub found: bool,
    /// The search reached its tolerance (rather than its limit of points).
    pub finished: bool,
    /// Why the search stopped.
    pub status: String,
    /// The optimum's index among the study's points.
    pub optimum: Option<usize>,
    pub x: Vec<f64>,
    pub objective: f64,
    /// Distinct points evaluated (each over every sample when the study has samples).
    pub points: usize,
    pub flowsheet_solves: usize,
    pub infeasible: usize,
    pub unconverged: usize,
    /// Constraints at their limit at the optimum: broken at a neighbouring point of the final
    /// mesh (pattern search) or within 1e-6 of their scale (COBYLA).
    pub active: Vec<String>,
    pub history: Vec<Step>,
}

/// The study's points evaluated so far, their records, and a cache by position.
struct Evals<'r, 'a> {
    runner: &'r Runner<'a>,
    points: Vec<PointSummary>,
    records: Vec<Record>,
    cache: HashMap<Vec<i64>, usize>,
    /// The solution at the incumbent, to warm-start from.
    warm: crate::flowsheet::Solution,
    done: &'r (dyn Fn(&[Record]) + Sync),
    /// Records of an interrupted run of the same search: its path is the same up to where it
    /// stopped (a search is deterministic), so they stand for the solves they record.
    known: &'r BTreeMap<(usize, Option<usize>), Record>,
}

/// Feasible within a relative tolerance of each constraint's scale.
fn feasible(p: &PointSummary) -> bool {
    p.failed.is_empty()
        && p.converged > 0
        && p.objective.is_finite()
        && p.constraints
            .iter()
            .zip(&p.scales)
            .all(|(&c, &s)| c <= 1e-9 * s.max(1e-300))
}

impl Evals<'_, '_> {
    fn key(u: &[f64]) -> Vec<i64> {
        u.iter().map(|v| (v * 1e9).round() as i64).collect()
    }

    fn to_x(&self, u: &[f64]) -> Vec<f64> {
        self.runner
            .inputs
            .iter()
            .zip(u)
            .map(|(i, &v)| i.lo + v.clamp(0.0, 1.0) * (i.hi - i.lo))
            .collect()
    }

    /// The minimised value of a point: the objective (negated to maximise), +inf when the
    /// point is infeasible or failed.
    fn f(&self, k: usize) -> f64 {
        let p = &self.points[k];
        if !feasible(p) {
            return f64::INFINITY;
        }
        match self.runner.study.objective.as_ref().map(|o| o.0) {
            Some(Sense::Maximize) => -p.objective,
            _ => p.objective,
        }
    }

    /// Evaluates the points not yet known, in parallel; returns their indices.
    fn eval(&mut self, us: &[Vec<f64>]) -> Vec<usize> {
        let mut new: Vec<Vec<f64>> = Vec::new();
        let mut new_keys: Vec<Vec<i64>> = Vec::new();
        for u in us {
            let k = Self::key(u);
            if !self.cache.contains_key(&k) && !new_keys.contains(&k) {
                new_keys.push(k);
                new.push(self.to_x(u));
            }
        }
        if !new.is_empty() {
            let first = self.points.len();
            let chunks = if self.runner.runs() == 0 {
                // One point per chunk: the poll points run in parallel.
                self.runner
                    .chunks(&new, first)
                    .into_iter()
                    .flat_map(|c| c.into_iter().map(|j| vec![j]))
                    .collect()
            } else {
                self.runner.chunks(&new, first)
            };
            let recs =
                self.runner
                    .run_chunks(&chunks, Shard::ALL, self.known, self.done, &self.warm);
            for (i, x) in new.iter().enumerate() {
                let p = first + i;
                let mine: Vec<&Record> = recs.iter().filter(|r| r.point == p).collect();
                let s = self.runner.summarise(p, x, &mine);
                self.points.push(s);
            }
            self.records.extend(recs);
            for (i, k) in new_keys.into_iter().enumerate() {
                self.cache.insert(k, first + i);
            }
        }
        us.iter().map(|u| self.cache[&Self::key(u)]).collect()
    }

    /// Moves the warm start to a point's solution (solved again, quickly, from the last one).
    fn recentre(&mut self, k: usize) {
        if self.runner.runs() > 0 || self.runner.stopped() {
            return;
        }
        let job = super::Job {
            point: k,
            sample: None,
            x: self.points[k].x.clone(),
            case: None,
        };
        if let (_, Some(sol)) = self.runner.evaluate(&job, Some(&self.warm)) {
            self.warm = sol;
        }
    }
}

/// The final mesh or step relative to each input's range.
fn tolerance(r: &Runner) -> f64 {
    r.study
        .tolerance
        .unwrap_or(if r.runs() > 0 { 1e-3 } else { 1e-4 })
}

/// Runs the study's optimiser.
pub fn optimise(
    runner: &Runner,
    done: &(dyn Fn(&[Record]) + Sync),
    known: &BTreeMap<(usize, Option<usize>), Record>,
) -> (SearchReport, Vec<PointSummary>, Vec<Record>) {
    let mut ev = Evals {
        runner,
        points: vec![],
        records: vec![],
        cache: HashMap::new(),
        warm: runner.base.clone(),
        done,
        known,
    };
    let n = runner.inputs.len();
    let u0: Vec<f64> = runner
        .inputs
        .iter()
        .map(|i| ((i.base - i.lo) / (i.hi - i.lo)).clamp(0.0, 1.0))
        .collect();
    let method = runner.method();
    let mut report = match method {
        StudyMethod::Cobyla => cobyla(&mut ev, &u0),
        StudyMethod::OneAtATime
        | StudyMethod::Grid
        | StudyMethod::PatternSearch
        | StudyMethod::MonteCarlo => pattern_search(&mut ev, &u0),
    };
    report.method = method.name().to_string();
    report.points = ev.points.len();
    report.flowsheet_solves = ev.records.len();
    report.infeasible = ev
        .points
        .iter()
        .filter(|p| p.failed.is_empty() && p.converged > 0 && !feasible(p))
        .count();
    report.unconverged = ev.points.iter().filter(|p| !p.failed.is_empty()).count();
    if let Some(k) = report.optimum {
        report.found = feasible(&ev.points[k]);
        report.x = ev.points[k].x.clone();
        report.objective = ev.points[k].objective;
    }
    if !report.found {
        report.status = format!("no feasible point found ({})", report.status);
    }
    let _ = n;
    if let Some(p) = ev.points.first_mut() {
        p.name = Some(match runner.study.start {
            Some(k) => format!("start, {}", runner.study.cases[k].name),
            None => "start".to_string(),
        });
    }
    // The cases, for comparison with the optimum (they are not candidates: a case may lie
    // outside the search's bounds).
    let base = runner.base_x();
    for (k, case) in runner.study.cases.iter().enumerate() {
        let x: Vec<f64> = runner
            .inputs
            .iter()
            .zip(&base)
            .map(|(inp, b)| {
                case.values
                    .iter()
                    .find(|(q, _)| *q == inp.quantity)
                    .map_or(*b, |v| v.1)
            })
            .collect();
        let first = ev.points.len();
        let mut chunks = runner.chunks(std::slice::from_ref(&x), first);
        for j in chunks.iter_mut().flatten() {
            j.case = Some(k);
        }
        let recs = runner.run_chunks(&chunks, Shard::ALL, ev.known, done, &runner.base);
        let mine: Vec<&Record> = recs.iter().collect();
        let mut sm = runner.summarise(first, &x, &mine);
        sm.name = Some(case.name.clone());
        ev.points.push(sm);
        ev.records.extend(recs);
    }
    (report, ev.points, ev.records)
}

fn empty_report() -> SearchReport {
    SearchReport {
        method: String::new(),
        found: false,
        finished: true,
        status: String::new(),
        optimum: None,
        x: vec![],
        objective: f64::NAN,
        points: 0,
        flowsheet_solves: 0,
        infeasible: 0,
        unconverged: 0,
        active: vec![],
        history: vec![],
    }
}

/// The k-th point of the Halton sequence in base `b`, in (0, 1).
fn halton(mut k: usize, b: usize) -> f64 {
    let (mut f, mut r) = (1.0, 0.0);
    while k > 0 {
        f /= b as f64;
        r += f * (k % b) as f64;
        k /= b;
    }
    r
}

/// An orthonormal basis of R^n: the columns of `I - 2 v v' / v'v` for the k-th Halton vector
/// `v` (entries in (-1, 1)); over successive k its directions fill the sphere.
fn householder_basis(n: usize, k: usize) -> Vec<Vec<f64>> {
    const PRIMES: [usize; 12] = [2, 3, 5, 7, 11, 13, 17, 19, 23, 29, 31, 37];
    let v: Vec<f64> = (0..n)
        .map(|i| 2.0 * halton(k, PRIMES[i % PRIMES.len()] + 12 * (i / PRIMES.len())) - 1.0)
        .collect();
    let vv: f64 = v.iter().map(|x| x * x).sum();
    (0..n)
        .map(|j| {
            (0..n)
                .map(|i| {
                    let e = if i == j { 1.0 } else { 0.0 };
                    if vv > 0.0 {
                        e - 2.0 * v[i] * v[j] / vv
                    } else {
                        e
                    }
                })
                .collect()
        })
        .collect()
}

/// The initial mesh step per input, relative to its range.
fn mesh_steps(r: &Runner) -> Vec<f64> {
    r.inputs
        .iter()
        .map(|i| {
            if i.levels.len() >= 2 {
                1.0 / (i.levels.len() - 1) as f64
            } else {
                0.25
            }
        })
        .collect()
}

/// A step of the search path at point `k`.
fn path_step(ev: &Evals, iteration: usize, kind: &str, k: usize, mesh: f64) -> Step {
    Step {
        iteration,
        kind: kind.into(),
        x: ev.points[k].x.clone(),
        objective: ev.points[k].objective,
        mesh,
    }
}

/// The points of one poll, their indices among the evaluated points, and the best that
/// improves on the incumbent: (position in the poll, its value, its index).
struct Poll {
    points: Vec<Vec<f64>>,
    evaluated: Vec<usize>,
    best: Option<(usize, f64, usize)>,
}

impl Poll {
    /// Takes the points `us` evaluated at `idx` into the poll, keeping the best that is
    /// better than `fk`; ties go to the first in poll order.
    fn add(&mut self, ev: &Evals, us: Vec<Vec<f64>>, idx: Vec<usize>, fk: f64) {
        for (j, &c) in idx.iter().enumerate() {
            let fc = ev.f(c);
            if fc < fk && self.best.is_none_or(|b| fc < b.1) {
                self.best = Some((self.points.len() + j, fc, c));
            }
        }
        self.points.extend(us);
        self.evaluated.extend(idx);
    }
}

/// The mesh around the incumbent `u`: its value `fk`, the mesh size `delta` and the step of
/// each input.
struct Mesh<'s> {
    u: &'s [f64],
    fk: f64,
    delta: f64,
    step: &'s [f64],
}

/// Polls the 2n coordinate directions around the incumbent. A failed coordinate poll polls
/// once more along an orthonormal basis turned by a Householder reflection of a Halton vector
/// (OrthoMADS, Abramson et al. 2009) before the mesh halves: coordinate directions alone stall
/// on a constraint that runs across them, where every coordinate step leaves the feasible set.
fn poll(ev: &mut Evals, m: &Mesh, rotations: &mut usize) -> Poll {
    let n = m.u.len();
    let mut polls = Vec::new();
    for i in 0..n {
        for sgn in [1.0, -1.0] {
            let mut p = m.u.to_vec();
            p[i] = (p[i] + sgn * m.delta * m.step[i]).clamp(0.0, 1.0);
            if p != m.u {
                polls.push(p);
            }
        }
    }
    let idx = ev.eval(&polls);
    let mut out = Poll {
        points: vec![],
        evaluated: vec![],
        best: None,
    };
    out.add(ev, polls, idx, m.fk);
    if out.best.is_none() && n > 1 {
        *rotations += 1;
        let mut turned = Vec::new();
        for d in householder_basis(n, *rotations) {
            for sgn in [1.0, -1.0] {
                let p: Vec<f64> = (0..n)
                    .map(|i| (m.u[i] + sgn * m.delta * m.step[i] * d[i]).clamp(0.0, 1.0))
                    .collect();
                if p != m.u {
                    turned.push(p);
                }
            }
        }
        let more = ev.eval(&turned);
        out.add(ev, turned, more, m.fk);
    }
    out
}

/// Search: repeats the last successful move `d` from `u`; the new point and its index when
/// it improves on `fk`.
fn repeat_move(ev: &mut Evals, u: &[f64], d: &[f64], fk: f64) -> Option<(Vec<f64>, usize)> {
    let cand: Vec<f64> = u
        .iter()
        .zip(d)
        .map(|(a, b)| (a + b).clamp(0.0, 1.0))
        .collect();
    if cand == u {
        return None;
    }
    let c = ev.eval(std::slice::from_ref(&cand))[0];
    (ev.f(c) < fk).then_some((cand, c))
}

/// The objective (minimised) and the constraints (`lhs - rhs` over their scale at the
/// incumbent) of point `q`, when it converged everywhere.
fn model_values(ev: &Evals, q: usize, scales: &[f64]) -> Option<(f64, Vec<f64>)> {
    let p = &ev.points[q];
    if !p.failed.is_empty() || p.converged == 0 || !p.objective.is_finite() {
        return None;
    }
    let sense = match ev.runner.study.objective.as_ref().map(|o| o.0) {
        Some(Sense::Maximize) => -1.0,
        _ => 1.0,
    };
    let c: Vec<f64> = p
        .constraints
        .iter()
        .zip(scales)
        .map(|(&m, &s)| m / s)
        .collect();
    c.iter()
        .all(|v| v.is_finite())
        .then_some((sense * p.objective, c))
}

/// The slope and the curvature at 0 of the quadratic through `(0, f0)` and the points
/// `sides` (one or two `(h, f)`): a line when there is one.
fn quadratic(f0: f64, sides: &[(f64, f64)]) -> (f64, f64) {
    match sides {
        [(hp, fp), (hm, fm)] => {
            let (dp, dm) = ((fp - f0) / hp, (fm - f0) / hm);
            let half = (dp - dm) / (hp - hm);
            (dp - half * hp, 2.0 * half)
        }
        [(h, f)] => ((f - f0) / h, 0.0),
        _ => (0.0, 0.0),
    }
}

/// Search: a step on the model of the objective and the constraints that the coordinate poll
/// around the incumbent `k` gives, within the poll's frame. Along each coordinate the poll's
/// two points and the incumbent fit a quadratic (a line where one side failed), so the model
/// is `f + g'd + d'Hd / 2` with `H` diagonal (the objective's curvature taken at least 0), and
/// the same for each constraint, `c_j + a_j'd + d'C_j d / 2 <= 0`, over `|d_i| <= delta
/// step_i`; COBYLA minimises it (no flowsheet solve), and the step is rounded to an eighth of
/// the frame, so that steps cannot shrink without the mesh. After a failed poll on a curved
/// constraint that runs across the coordinate directions this moves along the constraint,
/// where every poll point leaves the feasible set (as the quadratic-model search of Conn & Le
/// Digabel 2013 does for MADS). Its candidates are the step and its half, solved in
/// parallel; the best that improves on the incumbent and its index.
fn model_step(ev: &mut Evals, m: &Mesh, k: usize) -> Option<(Vec<f64>, usize)> {
    let n = m.u.len();
    let scales: Vec<f64> = ev.points[k].scales.iter().map(|s| s.max(1e-300)).collect();
    let (f0, c0) = model_values(ev, k, &scales)?;
    let nc = c0.len();
    // In z = d / r: slopes and curvatures per coordinate, of the objective and of each
    // constraint.
    let r: Vec<f64> = (0..n).map(|i| m.delta * m.step[i]).collect();
    let (mut g, mut h) = (vec![0.0; n], vec![0.0; n]);
    let (mut a, mut cc) = (vec![vec![0.0; n]; nc], vec![vec![0.0; n]; nc]);
    for i in 0..n {
        let mut sides = Vec::new();
        for sgn in [1.0, -1.0] {
            let mut p = m.u.to_vec();
            p[i] = (p[i] + sgn * r[i]).clamp(0.0, 1.0);
            let dz = (p[i] - m.u[i]) / r[i];
            if dz == 0.0 {
                continue;
            }
            if let Some(v) = ev
                .cache
                .get(&Evals::key(&p))
                .and_then(|&q| model_values(ev, q, &scales))
            {
                sides.push((dz, v));
            }
        }
        if sides.is_empty() {
            return None;
        }
        let fs: Vec<(f64, f64)> = sides.iter().map(|(dz, v)| (*dz, v.0)).collect();
        let (gi, hi) = quadratic(f0, &fs);
        (g[i], h[i]) = (gi, hi.max(0.0));
        for j in 0..nc {
            let cs: Vec<(f64, f64)> = sides.iter().map(|(dz, v)| (*dz, v.1[j])).collect();
            (a[j][i], cc[j][i]) = quadratic(c0[j], &cs);
        }
    }
    let bounds: Vec<(f64, f64)> = (0..n)
        .map(|i| {
            (
                (-1.0f64).max(-m.u[i] / r[i]),
                1.0f64.min((1.0 - m.u[i]) / r[i]),
            )
        })
        .collect();
    let f_scale = g.iter().chain(&h).map(|v| v.abs()).fold(0.0, f64::max);
    if f_scale == 0.0 || !f_scale.is_finite() {
        return None;
    }
    let quad = |z: &[f64], g: &[f64], h: &[f64]| -> f64 {
        (0..z.len())
            .map(|i| z[i] * (g[i] + 0.5 * h[i] * z[i]))
            .sum::<f64>()
    };
    let obj = |z: &[f64], _: &mut ()| -> f64 { quad(z, &g, &h) / f_scale };
    let cons: Vec<Constraint> = (0..nc)
        .map(|j| {
            let (aj, cj, c) = (&a[j], &cc[j], c0[j]);
            Box::new(move |z: &[f64], _: &mut ()| -> f64 { -(c + quad(z, aj, cj)) }) as Constraint
        })
        .collect();
    let cons_ref: Vec<&dyn cobyla::Func<()>> =
        cons.iter().map(|c| c as &dyn cobyla::Func<()>).collect();
    let tol = cobyla::StopTols {
        xtol_abs: vec![1e-6; n],
        ..Default::default()
    };
    let z0: Vec<f64> = bounds
        .iter()
        .map(|&(lo, hi)| 0.0f64.clamp(lo, hi))
        .collect();
    let z = match cobyla::minimize(
        obj,
        &z0,
        &bounds,
        &cons_ref,
        (),
        500 * n,
        cobyla::RhoBeg::All(0.5),
        Some(tol),
    ) {
        Ok((_, z, _)) | Err((_, z, _)) => z,
    };
    drop(cons);
    // On the mesh of an eighth of the frame, within the bounds.
    let z: Vec<f64> = z
        .iter()
        .zip(&bounds)
        .map(|(v, &(lo, hi))| ((8.0 * v).round() / 8.0).clamp(lo, hi))
        .collect();
    if z.iter().all(|v| v.abs() < 1.0 / 16.0) || quad(&z, &g, &h) >= 0.0 {
        return None;
    }
    let cands: Vec<Vec<f64>> = [1.0, 0.5]
        .iter()
        .map(|t| {
            (0..n)
                .map(|i| (m.u[i] + t * z[i] * r[i]).clamp(0.0, 1.0))
                .collect::<Vec<f64>>()
        })
        .filter(|p| p.as_slice() != m.u)
        .collect();
    if cands.is_empty() {
        return None;
    }
    let idx = ev.eval(&cands);
    let best = (0..cands.len())
        .filter(|&j| ev.f(idx[j]) < m.fk)
        .min_by(|&x, &y| ev.f(idx[x]).total_cmp(&ev.f(idx[y])).then(x.cmp(&y)))?;
    Some((cands[best].clone(), idx[best]))
}

/// The constraints active at the optimum `k`: broken at a point of the final poll while the
/// optimum meets them.
fn active_constraints(ev: &Evals, k: usize, final_poll: &[usize]) -> Vec<String> {
    let opt = &ev.points[k];
    let mut active = Vec::new();
    for (c, name) in ev.runner_constraint_names().iter().enumerate() {
        let at_limit = final_poll.iter().any(|&q| {
            let p = &ev.points[q];
            p.constraints
                .get(c)
                .is_some_and(|&m| m > 1e-9 * p.scales[c].max(1e-300))
        });
        if at_limit
            && opt
                .constraints
                .get(c)
                .is_some_and(|&m| m <= 1e-9 * opt.scales[c].max(1e-300))
        {
            active.push(name.clone());
        }
    }
    active
}

/// The pattern search, from `u0` in scaled variables.
fn pattern_search(ev: &mut Evals, u0: &[f64]) -> SearchReport {
    let n = u0.len();
    let step = mesh_steps(ev.runner);
    let min_mesh = tolerance(ev.runner);
    let max_points = 100 + 100 * n;
    let mut rep = empty_report();
    let mut u = u0.to_vec();
    let mut k = ev.eval(std::slice::from_ref(&u))[0];
    let mut fk = ev.f(k);
    let mut delta = 1.0;
    let mut last_move: Option<Vec<f64>> = None;
    let mut it = 0;
    rep.history.push(path_step(ev, 0, "start", k, delta));
    let mut final_poll: Vec<usize> = vec![];
    let mut rotations = 0;
    rep.status = loop {
        it += 1;
        if ev.runner.stopped() {
            ev.runner.mark_cut();
            rep.finished = false;
            break "interrupted".to_string();
        }
        if ev.points.len() >= max_points {
            rep.finished = false;
            break format!(
                "stopped after {} points, before the mesh reached its tolerance",
                ev.points.len()
            );
        }
        if let Some((cand, c)) = last_move.as_ref().and_then(|d| repeat_move(ev, &u, d, fk)) {
            u = cand;
            k = c;
            fk = ev.f(c);
            ev.recentre(k);
            final_poll.clear();
            rep.history.push(path_step(ev, it, "search", k, delta));
            continue;
        }
        let mesh = Mesh {
            u: &u,
            fk,
            delta,
            step: &step,
        };
        let polled = poll(ev, &mesh, &mut rotations);
        final_poll = polled.evaluated;
        match polled.best {
            Some((j, fc, c)) => {
                last_move = Some(
                    polled.points[j]
                        .iter()
                        .zip(&u)
                        .map(|(a, b)| a - b)
                        .collect(),
                );
                u = polled.points[j].clone();
                k = c;
                fk = fc;
                ev.recentre(k);
                rep.history.push(path_step(ev, it, "poll", k, delta));
            }
            None => {
                last_move = None;
                let mesh = Mesh {
                    u: &u,
                    fk,
                    delta,
                    step: &step,
                };
                if let Some((cand, c)) = model_step(ev, &mesh, k) {
                    last_move = Some(cand.iter().zip(&u).map(|(a, b)| a - b).collect());
                    u = cand;
                    k = c;
                    fk = ev.f(c);
                    ev.recentre(k);
                    final_poll.clear();
                    rep.history.push(path_step(ev, it, "model", k, delta));
                    continue;
                }
                delta /= 2.0;
                rep.history.push(path_step(ev, it, "refine", k, delta));
                if step.iter().all(|s| delta * s < min_mesh) {
                    break format!("the mesh is below {min_mesh} of every input's range");
                }
            }
        }
    };
    rep.optimum = Some(k);
    rep.active = active_constraints(ev, k, &final_poll);
    rep
}

impl Evals<'_, '_> {
    fn runner_constraint_names(&self) -> Vec<String> {
        super::names(self.runner).1
    }
}

/// A COBYLA constraint, non-negative when met.
type Constraint<'a> = Box<dyn Fn(&[f64], &mut ()) -> f64 + 'a>;

/// COBYLA from `u0`.
fn cobyla(ev: &mut Evals, u0: &[f64]) -> SearchReport {
    let n = u0.len();
    let mut rep = empty_report();
    let k0 = ev.eval(&[u0.to_vec()])[0];
    let sense = match ev.runner.study.objective.as_ref().map(|o| o.0) {
        Some(Sense::Maximize) => -1.0,
        _ => 1.0,
    };
    let f0 = ev.points[k0].objective.abs();
    let f_scale = if f0.is_finite() && f0 > 0.0 { f0 } else { 1.0 };
    let nc = ev.runner.study.constraints.len();
    let c_scale: Vec<f64> = (0..nc)
        .map(|c| {
            let s = ev.points[k0].scales[c];
            if s.is_finite() && s > 0.0 {
                s
            } else {
                1.0
            }
        })
        .collect();
    let xtol = tolerance(ev.runner);
    let cell = RefCell::new((ev, Vec::<(Vec<f64>, f64)>::new()));
    let point = |u: &[f64]| -> usize {
        let mut b = cell.borrow_mut();
        b.0.eval(&[u.to_vec()])[0]
    };
    let obj = |u: &[f64], _: &mut ()| -> f64 {
        let k = point(u);
        let b = cell.borrow();
        let p = &b.0.points[k];
        if p.failed.is_empty() && p.objective.is_finite() {
            sense * p.objective / f_scale
        } else {
            1e6
        }
    };
    let cons: Vec<Constraint> = (0..nc)
        .map(|c| {
            let point = &point;
            let cell = &cell;
            let scale = c_scale[c];
            Box::new(move |u: &[f64], _: &mut ()| -> f64 {
                let k = point(u);
                let b = cell.borrow();
                let p = &b.0.points[k];
                let m = p.constraints[c];
                if p.failed.is_empty() && m.is_finite() {
                    -m / scale
                } else {
                    -1.0
                }
            }) as Constraint
        })
        .collect();
    let cons_ref: Vec<&dyn cobyla::Func<()>> =
        cons.iter().map(|c| c as &dyn cobyla::Func<()>).collect();
    let bounds = vec![(0.0, 1.0); n];
    let tol = cobyla::StopTols {
        xtol_abs: vec![xtol; n],
        ..Default::default()
    };
    let out = cobyla::minimize(
        obj,
        u0,
        &bounds,
        &cons_ref,
        (),
        150 + 60 * n,
        cobyla::RhoBeg::All(0.25),
        Some(tol),
    );
    let (status, u, finished) = match out {
        Ok((cobyla::SuccessStatus::MaxEvalReached, u, _)) => (
            format!(
                "stopped after {} points, before the step reached its tolerance",
                150 + 60 * n
            ),
            u,
            false,
        ),
        Ok((cobyla::SuccessStatus::MaxTimeReached, u, _)) => {
            ("stopped by time".to_string(), u, false)
        }
        Ok((s, u, _)) => (format!("{s:?}"), u, true),
        Err((s, u, _)) => (format!("stopped: {s:?}"), u, false),
    };
    drop(cons);
    let (ev, _) = cell.into_inner();
    let k = ev.eval(&[u])[0];
    // COBYLA's last point may be slightly outside a constraint: the best feasible point seen.
    let best = (0..ev.points.len())
        .filter(|&q| ev.f(q).is_finite())
        .min_by(|&a, &b| ev.f(a).total_cmp(&ev.f(b)).then(a.cmp(&b)));
    let chosen = if ev.f(k).is_finite() {
        k
    } else {
        best.unwrap_or(k)
    };
    rep.optimum = Some(chosen);
    rep.status = status;
    rep.finished = finished;
    for q in 0..ev.points.len() {
        rep.history.push(Step {
            iteration: q,
            kind: if q == 0 {
                "start".into()
            } else {
                "iterate".into()
            },
            x: ev.points[q].x.clone(),
            objective: ev.points[q].objective,
            mesh: f64::NAN,
        });
    }
    let names = ev.runner_constraint_names();
    let p = &ev.points[chosen];
    for (c, name) in names.iter().enumerate() {
        if p.constraints[c].abs() <= 1e-4 * p.scales[c].max(1e-300) {
            rep.active.push(name.clone());
        }
    }
    rep
}
