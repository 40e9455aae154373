//! Studies on flowsheets: sweeps (one input at a time around a base point, or a full grid),
//! optimisation (generalized pattern search, COBYLA), Monte-Carlo over sampled inputs, and
//! optimisation of statistics over the samples with common random numbers.
//!
//! Every evaluation is one flowsheet solve with some inputs set. Evaluations are grouped in
//! chunks of consecutive samples (or points) whose composition depends on the study alone; a
//! chunk runs on one thread, each solve warm-started from the previous converged one (the first
//! from the base point, or from its point's nominal solution for the samples of a sweep's
//! point), so that results are the same whatever the number of threads, and a
//! shard (`--shard k/n`) is every n-th chunk. Semantics: ARCHITECTURE.md, "Studies".

#![warn(clippy::wildcard_enum_match_arm)]

mod labels;
pub mod report;
pub mod sample;
pub mod search;
pub mod stats;

use crate::flowsheet::solve::solve_with;
use crate::flowsheet::thermo::Thermo;
use crate::flowsheet::{FlowError, Options, Solution};
use crate::ir::{self, Flowsheet, Model, Quantity, StatKind, StudyMethod, VaryKind};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::sync::atomic::{AtomicBool, Ordering};

pub use labels::label;
use labels::{names, unit_of};

/// Samples (or sweep points) per chunk.
pub const CHUNK: usize = 16;

/// A study input that `vary` sets.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Input {
    pub name: String,
    #[serde(skip)]
    pub quantity: Quantity,
    /// The flowsheet's own value (or the starting case's).
    pub base: f64,
    pub lo: f64,
    pub hi: f64,
    /// The sweep's levels (`from a to b steps n`); empty for `within`.
    pub levels: Vec<f64>,
    /// The unit the study wrote its range in; values stay in SI.
    pub unit: Option<ir::DisplayUnit>,
}

/// One flowsheet solve of a study.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Record {
    pub point: usize,
    pub sample: Option<usize>,
    /// The values of the inputs (`vary`), then of the sampled quantities.
    #[serde(with = "nan_vec")]
    pub inputs: Vec<f64>,
    pub converged: bool,
    pub error: Option<String>,
    /// The objective, when it is not a statistic.
    #[serde(with = "nan_vec")]
    pub objective: Vec<f64>,
    /// `lhs - rhs` of each constraint that holds per sample (NaN for those on statistics).
    #[serde(with = "nan_vec")]
    pub constraints: Vec<f64>,
    /// The `rhs` of each such constraint, its limit.
    #[serde(with = "nan_vec")]
    pub limits: Vec<f64>,
    #[serde(with = "nan_vec")]
    pub report: Vec<f64>,
    /// The per-sample value under each statistic.
    #[serde(with = "nan_vec")]
    pub statistics: Vec<f64>,
    pub unit_evaluations: usize,
    /// The start a solve that failed from its warm start succeeded from (absent when the warm
    /// start, or the cold start of a solve that had no other, did).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub retried: Option<Retry>,
}

/// The starts a solve is retried from when it fails from its warm start, in this order: the
/// study's base point, then the flowsheet's own cold start. Part of each solve's fixed order,
/// so results stay deterministic.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Retry {
    Base,
    Cold,
}

impl Record {
    fn failed(job: &Job, inputs: Vec<f64>, why: String) -> Record {
        Record {
            point: job.point,
            sample: job.sample,
            inputs,
            converged: false,
            error: Some(why),
            objective: vec![],
            constraints: vec![],
            limits: vec![],
            report: vec![],
            statistics: vec![],
            unit_evaluations: 0,
            retried: None,
        }
    }
}

/// NaN and infinities as JSON `null`, and back as NaN.
mod nan_vec {
    use serde::{Deserialize, Deserializer, Serializer};
    pub fn serialize<S: Serializer>(v: &[f64], s: S) -> Result<S::Ok, S::Error> {
        s.collect_seq(v.iter().map(|x| x.is_finite().then_some(*x)))
    }
    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<Vec<f64>, D::Error> {
        let v: Vec<Option<f64>> = Vec::deserialize(d)?;
        Ok(v.into_iter().map(|x| x.unwrap_or(f64::NAN)).collect())
    }
}

/// One evaluation to make: a point (values of the inputs) and, with samples, a sample index.
#[derive(Clone, Debug)]
pub struct Job {
    pub point: usize,
    pub sample: Option<usize>,
    pub x: Vec<f64>,
    /// The case whose values the point also sets.
    pub case: Option<usize>,
}

/// Which chunks this process evaluates: `k` of `n` (0-based), every n-th chunk.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
pub struct Shard {
    pub k: usize,
    pub n: usize,
}

/// A `--shard` argument that is not `k/n` with 1 <= k <= n.
#[derive(Clone, Debug, PartialEq)]
pub enum ShardError {
    /// No `/`.
    NoSlash(String),
    /// `k` or `n` not a whole number.
    NotWhole(String),
    /// `k` outside 1..=n.
    OutOfRange(String),
}

impl std::fmt::Display for ShardError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            ShardError::NoSlash(s) => write!(f, "`--shard {s}`: write k/n, for example 2/8"),
            ShardError::NotWhole(s) => write!(f, "`--shard {s}`: k and n are whole numbers"),
            ShardError::OutOfRange(s) => write!(f, "`--shard {s}`: k runs from 1 to n"),
        }
    }
}

impl Shard {
    pub const ALL: Shard = Shard { k: 0, n: 1 };

    /// `k/n` with 1 <= k <= n, as `--shard` takes it (shard k of n, counted from 1).
    pub fn parse(s: &str) -> Result<Shard, ShardError> {
        let (k, n) = s
            .split_once('/')
            .ok_or_else(|| ShardError::NoSlash(s.to_string()))?;
        let (k, n): (usize, usize) = match (k.trim().parse(), n.trim().parse()) {
            (Ok(k), Ok(n)) => (k, n),
            _ => return Err(ShardError::NotWhole(s.to_string())),
        };
        if k == 0 || k > n {
            return Err(ShardError::OutOfRange(s.to_string()));
        }
        Ok(Shard { k: k - 1, n })
    }
    fn takes(self, chunk: usize) -> bool {
        chunk % self.n == self.k
    }
}

/// A study ready to run: its flowsheet converged at the base point.
pub struct Runner<'a> {
    pub m: &'a Model,
    pub fs: &'a Flowsheet,
    pub study: &'a ir::Study,
    pub th: Thermo,
    pub opt: Options,
    pub inputs: Vec<Input>,
    /// The sampled quantities' names.
    pub sampled: Vec<String>,
    pub base: Solution,
    /// The case values applied at every point (the starting case).
    pub case: Vec<(Quantity, f64)>,
    stat_slot: Vec<bool>,
    sampler: Option<sample::Sampler>,
    /// Start each solve from the previous converged one of its chunk (default); `false`
    /// solves every point from nothing, for benchmarks.
    pub warm_start: bool,
    /// Raised to stop the study: solves not yet started are not run, and a chunk cut short
    /// gives no records (its later solves depend on its earlier ones).
    pub stop: Option<&'a AtomicBool>,
    /// Set when `stop` cut a chunk short or kept one from starting.
    cut: AtomicBool,
}

pub fn describe(q: &Quantity) -> String {
    match q {
        Quantity::Stream { stream, attribute } => format!("{}.{attribute}", stream.name),
        Quantity::Block { block, field, .. } => format!("{}.{field}", block.name),
        Quantity::Output { name, .. } | Quantity::Param { name, .. } => name.clone(),
    }
}

/// Evenly spaced levels from `a` to `b`, both included.
pub fn levels(from: f64, to: f64, n: usize) -> Vec<f64> {
    if n < 2 {
        return vec![from];
    }
    (0..n)
        .map(|k| {
            if k + 1 == n {
                to
            } else {
                from + (to - from) * k as f64 / (n - 1) as f64
            }
        })
        .collect()
}

impl<'a> Runner<'a> {
    /// Converges the flowsheet at the base point (the starting case, if any).
    pub fn new(m: &'a Model, study: &'a ir::Study) -> Result<Runner<'a>, FlowError> {
        let fs = &m[study.flowsheet];
        let th = Thermo::new(&m.components);
        let opt = Options::for_flowsheet(fs);
        let case: Vec<(Quantity, f64)> = study
            .start
            .map(|c| study.cases[c].values.clone())
            .unwrap_or_default();
        let base = solve_with(m, fs, &th, &opt, None, &case)?;
        if !base.converged {
            let why = base
                .error
                .as_ref()
                .map_or("it did not converge".to_string(), |e| e.message.clone());
            return Err(
                FlowError::new(format!("the study's base point does not converge: {why}"))
                    .at(study.span, "this study"),
            );
        }
        let mut inputs = Vec::new();
        for v in &study.vary {
            let base_v = base.quantity(m, &th, &v.target)?;
            let (lo, hi, lv) = match v.range {
                VaryKind::Within { lo, hi } => (lo, hi, vec![]),
                VaryKind::Steps { from, to, steps } => {
                    (from.min(to), from.max(to), levels(from, to, steps))
                }
            };
            inputs.push(Input {
                name: describe(&v.target),
                quantity: v.target.clone(),
                base: base_v,
                lo,
                hi,
                levels: lv,
                unit: v.unit.clone(),
            });
        }
        let mut stat_slot = vec![false; study.quantities.len()];
        for s in &study.statistics {
            stat_slot[s.slot] = true;
        }
        let sampler = (!study.samples.is_empty()).then(|| {
            sample::Sampler::new(
                study.seed.unwrap_or(1),
                study.runs.unwrap_or(1000),
                study.samples.iter().map(|s| s.1.clone()).collect(),
                if study.latin_hypercube {
                    sample::Design::LatinHypercube
                } else {
                    sample::Design::Random
                },
            )
        });
        Ok(Runner {
            m,
            fs,
            study,
            th,
            opt,
            inputs,
            sampled: study.samples.iter().map(|s| describe(&s.0)).collect(),
            base,
            case,
            stat_slot,
            sampler,
            warm_start: true,
            stop: None,
            cut: AtomicBool::new(false),
        })
    }

    /// Whether the study was asked to stop.
    pub fn stopped(&self) -> bool {
        self.stop.is_some_and(|s| s.load(Ordering::Relaxed))
    }

    /// Whether a stop left solves of the study unmade.
    pub fn cut_short(&self) -> bool {
        self.cut.load(Ordering::Relaxed)
    }

    /// Records that a stop left the study unfinished (a search stopped between its steps).
    pub fn mark_cut(&self) {
        self.cut.store(true, Ordering::Relaxed);
    }

    pub fn method(&self) -> StudyMethod {
        self.study.method.unwrap_or(StudyMethod::OneAtATime)
    }

    pub fn runs(&self) -> usize {
        if self.study.samples.is_empty() {
            0
        } else {
            self.study.runs.unwrap_or(1000)
        }
    }

    /// The base point's input values.
    pub fn base_x(&self) -> Vec<f64> {
        self.inputs.iter().map(|i| i.base).collect()
    }

    /// One solve: the point's inputs, the sample's values, warm-started from `warm`; a solve
    /// that fails from a warm start is tried again from the base point and then cold (a warm
    /// start from an unlucky neighbour can lead a loop astray where the point itself is
    /// feasible), and the record says which start succeeded. A failure is reported with the
    /// cold start's reason, which does not depend on the points before it.
    pub fn evaluate(&self, job: &Job, warm: Option<&Solution>) -> (Record, Option<Solution>) {
        let (record, sol) = self.evaluate_from(job, warm);
        if record.converged || warm.is_none() {
            return (record, sol);
        }
        let mut last = record;
        for (retry, start) in [(Retry::Base, Some(&self.base)), (Retry::Cold, None)] {
            if start.is_some_and(|b| warm.is_some_and(|w| std::ptr::eq(b, w))) {
                continue; // the warm start was the base point
            }
            let (mut r, sol) = self.evaluate_from(job, start);
            if r.converged {
                r.retried = Some(retry);
                return (r, sol);
            }
            last = r;
        }
        (last, None)
    }

    fn evaluate_from(&self, job: &Job, warm: Option<&Solution>) -> (Record, Option<Solution>) {
        let mut set: Vec<(Quantity, f64)> = self.case.clone();
        let mut inputs = job.x.clone();
        for (inp, &v) in self.inputs.iter().zip(&job.x) {
            set.push((inp.quantity.clone(), v));
        }
        if let Some(k) = job.case {
            set.extend(self.study.cases[k].values.iter().cloned());
        }
        if let (Some(s), Some(k)) = (&self.sampler, job.sample) {
            let vals = s.sample(k);
            for ((q, _), &v) in self.study.samples.iter().zip(&vals) {
                set.push((q.clone(), v));
            }
            inputs.extend(vals);
        }
        let sol = match solve_with(self.m, self.fs, &self.th, &self.opt, warm, &set) {
            Ok(s) => s,
            Err(e) => return (Record::failed(job, inputs, e.message), None),
        };
        if !sol.converged {
            let why = sol
                .error
                .as_ref()
                .map_or("did not converge".to_string(), |e| e.message.clone());
            return (Record::failed(job, inputs, why), None);
        }
        match self.values(&sol) {
            Ok(mut r) => {
                r.point = job.point;
                r.sample = job.sample;
                r.inputs = inputs;
                r.unit_evaluations = sol.unit_evaluations;
                (r, Some(sol))
            }
            Err(e) => (Record::failed(job, inputs, e.message), None),
        }
    }

    /// Whether a record read back from a file has the shape of this study's records (a point
    /// among `n_points`, a sample among the runs, a value per input and expression).
    pub fn fits(&self, r: &Record, n_points: usize) -> bool {
        let st = self.study;
        let n_in = self.inputs.len() + st.samples.len();
        let sample_ok = match r.sample {
            Some(k) => k < self.runs(),
            None => self.runs() == 0,
        };
        r.point < n_points
            && sample_ok
            && r.inputs.len() == n_in
            && (!r.converged
                || (r.constraints.len() == st.constraints.len()
                    && r.limits.len() == st.constraints.len()
                    && r.report.len() == st.report.len()
                    && r.statistics.len() == st.statistics.len()
                    && r.objective.len() <= 1))
    }

    /// The study's expressions on a converged solution.
    fn values(&self, sol: &Solution) -> Result<Record, FlowError> {
        let st = self.study;
        let mut slots = vec![f64::NAN; st.quantities.len()];
        for (k, q) in st.quantities.iter().enumerate() {
            if !self.stat_slot[k] {
                slots[k] = sol.quantity(self.m, &self.th, q)?;
            }
        }
        // A value that is not a finite number (a division by zero in an output, say) fails the
        // solve: it would otherwise slip through every comparison as neither broken nor met.
        let ev = |e: &ir::Expr| -> Result<f64, FlowError> {
            let v = ir::eval::value(e, &slots).map_err(|err| FlowError::new(err.to_string()))?;
            if v.is_finite() {
                Ok(v)
            } else {
                Err(FlowError::new(format!(
                    "`{}` is {v}, not a finite number",
                    label(st, e)
                )))
            }
        };
        let per_sample = |e: &ir::Expr| e.vars().iter().all(|&v| !self.stat_slot[v]);
        let mut objective = vec![];
        if let Some((_, e)) = &st.objective {
            if per_sample(e) {
                objective.push(ev(e)?);
            }
        }
        let mut constraints = vec![];
        let mut limits = vec![];
        for (l, r) in &st.constraints {
            if per_sample(l) && per_sample(r) {
                let (a, b) = (ev(l)?, ev(r)?);
                constraints.push(a - b);
                limits.push(b);
            } else {
                constraints.push(f64::NAN);
                limits.push(f64::NAN);
            }
        }
        Ok(Record {
            point: 0,
            sample: None,
            inputs: vec![],
            converged: true,
            error: None,
            objective,
            constraints,
            limits,
            report: st.report.iter().map(ev).collect::<Result<_, _>>()?,
            statistics: st
                .statistics
                .iter()
                .map(|s| ev(&s.expr))
                .collect::<Result<_, _>>()?,
            unit_evaluations: 0,
            retried: None,
        })
    }

    /// Runs chunks of jobs in parallel, each chunk in order with warm starts; `done` receives
    /// each chunk's records as it finishes. Chunks whose every job is in `known` (with the
    /// same inputs) are not run again; chunks outside `shard` are skipped.
    pub fn run_chunks(
        &self,
        chunks: &[Vec<Job>],
        shard: Shard,
        known: &BTreeMap<(usize, Option<usize>), Record>,
        done: &(dyn Fn(&[Record]) + Sync),
        warm: &Solution,
    ) -> Vec<Record> {
        self.run_chunks_from(chunks, shard, known, done, &|_| warm)
    }

    /// The records of a chunk, if every one of its jobs is in `known` with the same inputs.
    fn known_chunk(
        jobs: &[Job],
        known: &BTreeMap<(usize, Option<usize>), Record>,
    ) -> Option<Vec<Record>> {
        jobs.iter()
            .map(|j| {
                known
                    .get(&(j.point, j.sample))
                    .filter(|r| r.inputs.starts_with(&j.x))
                    .cloned()
            })
            .collect()
    }

    /// For the chunks of samples that will run, each point's solution at its nominal values
    /// (no sample drawn), from `base`: the start of its chunks' first solves, nearer to them
    /// than the base point is to a case at the edge of a box. One solve per point, in parallel,
    /// not counted among the study's solves; a point whose nominal solve fails starts from
    /// `base` as before.
    fn nominal_starts(
        &self,
        chunks: &[Vec<Job>],
        shard: Shard,
        known: &BTreeMap<(usize, Option<usize>), Record>,
        base: &Solution,
    ) -> BTreeMap<usize, Solution> {
        if !self.warm_start {
            return BTreeMap::new();
        }
        let mut points: BTreeMap<usize, Job> = BTreeMap::new();
        for (c, jobs) in chunks.iter().enumerate() {
            let Some(j) = jobs.first() else { continue };
            if j.sample.is_none() || !shard.takes(c) || Self::known_chunk(jobs, known).is_some() {
                continue;
            }
            points.entry(j.point).or_insert_with(|| Job {
                point: j.point,
                sample: None,
                x: j.x.clone(),
                case: j.case,
            });
        }
        let jobs: Vec<Job> = points.into_values().collect();
        jobs.par_iter()
            .filter_map(|j| {
                let (_, sol) = self.evaluate(j, Some(base));
                sol.map(|s| (j.point, s))
            })
            .collect()
    }

    /// [`Runner::run_chunks`] with each chunk's first solve started from `warm(point)`.
    fn run_chunks_from<'w>(
        &self,
        chunks: &[Vec<Job>],
        shard: Shard,
        known: &BTreeMap<(usize, Option<usize>), Record>,
        done: &(dyn Fn(&[Record]) + Sync),
        warm: &(dyn Fn(usize) -> &'w Solution + Sync + 'w),
    ) -> Vec<Record> {
        let out: Vec<Vec<Record>> = chunks
            .par_iter()
            .enumerate()
            .filter(|(c, _)| shard.takes(*c))
            .map(|(_, jobs)| {
                if let Some(recs) = Self::known_chunk(jobs, known) {
                    return recs;
                }
                let warm = jobs.first().map_or_else(|| warm(0), |j| warm(j.point));
                let mut last: Option<Solution> = None;
                let mut recs = Vec::with_capacity(jobs.len());
                for j in jobs {
                    if self.stopped() {
                        self.cut.store(true, Ordering::Relaxed);
                        return Vec::new();
                    }
                    let from = self.warm_start.then(|| last.as_ref().unwrap_or(warm));
                    let (r, sol) = self.evaluate(j, from);
                    if sol.is_some() {
                        last = sol;
                    }
                    recs.push(r);
                }
                done(&recs);
                recs
            })
            .collect();
        out.into_iter().flatten().collect()
    }

    /// The points of a sweep: the base point first, then one input at a time over its levels
    /// (or every combination for `method = grid`), then the cases.
    pub fn sweep_points(&self) -> Vec<Vec<f64>> {
        let base = self.base_x();
        let mut pts = vec![base.clone()];
        match self.method() {
            StudyMethod::Grid => {
                let mut all: Vec<Vec<f64>> = vec![vec![]];
                for inp in &self.inputs {
                    all = all
                        .into_iter()
                        .flat_map(|p| {
                            inp.levels.iter().map(move |&l| {
                                let mut q = p.clone();
                                q.push(l);
                                q
                            })
                        })
                        .collect();
                }
                if !self.inputs.is_empty() {
                    pts.extend(all);
                }
            }
            StudyMethod::OneAtATime
            | StudyMethod::PatternSearch
            | StudyMethod::Cobyla
            | StudyMethod::MonteCarlo => {
                for (i, inp) in self.inputs.iter().enumerate() {
                    for &l in &inp.levels {
                        let mut p = base.clone();
                        p[i] = l;
                        pts.push(p);
                    }
                }
            }
        }
        // The cases: their values of the varied inputs, the base point's for the others.
        for case in &self.study.cases {
            let mut p = base.clone();
            for (inp, v) in self.inputs.iter().zip(p.iter_mut()) {
                if let Some((_, cv)) = case.values.iter().find(|(q, _)| *q == inp.quantity) {
                    *v = *cv;
                }
            }
            pts.push(p);
        }
        pts
    }

    /// The case of a sweep point, if it is one (the cases are the sweep's last points).
    pub fn case_of(&self, point: usize, n_points: usize) -> Option<usize> {
        let n = self.study.cases.len();
        (point + n >= n_points && point < n_points).then(|| point + n - n_points)
    }

    /// Jobs for these points, in chunks: with samples, `runs` samples per point in chunks of
    /// [`CHUNK`] consecutive samples; without, [`CHUNK`] consecutive points.
    pub fn chunks(&self, points: &[Vec<f64>], first_point: usize) -> Vec<Vec<Job>> {
        self.chunks_of(points, first_point, false)
    }

    /// The jobs of a sweep (whose last points are the cases) in chunks.
    pub fn sweep_chunks(&self, points: &[Vec<f64>]) -> Vec<Vec<Job>> {
        self.chunks_of(points, 0, true)
    }

    fn chunks_of(&self, points: &[Vec<f64>], first_point: usize, sweep: bool) -> Vec<Vec<Job>> {
        let n_points = points.len();
        let case = |p: usize| {
            if sweep {
                self.case_of(p, n_points)
            } else {
                None
            }
        };
        let runs = self.runs();
        if runs == 0 {
            points
                .chunks(CHUNK)
                .enumerate()
                .map(|(c, ps)| {
                    ps.iter()
                        .enumerate()
                        .map(|(k, x)| Job {
                            point: first_point + c * CHUNK + k,
                            sample: None,
                            x: x.clone(),
                            case: case(c * CHUNK + k),
                        })
                        .collect()
                })
                .collect()
        } else {
            let mut out = Vec::new();
            for (p, x) in points.iter().enumerate() {
                for start in (0..runs).step_by(CHUNK) {
                    out.push(
                        (start..(start + CHUNK).min(runs))
                            .map(|s| Job {
                                point: first_point + p,
                                sample: Some(s),
                                x: x.clone(),
                                case: case(p),
                            })
                            .collect(),
                    );
                }
            }
            out
        }
    }

    /// What the records of one point say: with samples, statistics over them.
    pub fn summarise(&self, point: usize, x: &[f64], recs: &[&Record]) -> PointSummary {
        let st = self.study;
        let ok: Vec<&&Record> = recs.iter().filter(|r| r.converged).collect();
        let failed: Vec<Failure> = recs
            .iter()
            .filter(|r| !r.converged)
            .map(|r| Failure {
                point: r.point,
                sample: r.sample,
                inputs: r.inputs.clone(),
                error: r.error.clone().unwrap_or_default(),
            })
            .collect();
        let column = |f: &dyn Fn(&Record) -> f64| -> Vec<f64> { ok.iter().map(|r| f(r)).collect() };
        let mut slots = vec![f64::NAN; st.quantities.len()];
        let mut stat_values = Vec::new();
        for (k, s) in st.statistics.iter().enumerate() {
            let v = stats::statistic(s.kind, &column(&|r: &Record| r.statistics[k]), s.p);
            slots[s.slot] = v;
            stat_values.push(v);
        }
        let ev = |e: &ir::Expr| ir::eval::value(e, &slots).unwrap_or(f64::NAN);
        let sampled = recs.iter().any(|r| r.sample.is_some());
        let objective = match &st.objective {
            None => f64::NAN,
            Some((_, e)) if e.vars().iter().any(|&v| self.stat_slot[v]) => ev(e),
            Some(_) => {
                let v = column(&|r: &Record| r.objective.first().copied().unwrap_or(f64::NAN));
                if sampled {
                    stats::mean(&v)
                } else {
                    v.first().copied().unwrap_or(f64::NAN)
                }
            }
        };
        // Per constraint: the margin on statistics, or the share of samples that break it.
        let mut constraints = Vec::new();
        let mut scales = Vec::new();
        let mut broken = Vec::new();
        for (k, (l, r)) in st.constraints.iter().enumerate() {
            let per_sample = !l.vars().iter().chain(&r.vars()).any(|&v| self.stat_slot[v]);
            if per_sample {
                let m = column(&|rec: &Record| rec.constraints[k]);
                let worst = m.iter().copied().fold(f64::NEG_INFINITY, f64::max);
                constraints.push(if m.is_empty() { f64::NAN } else { worst });
                scales.push(
                    ok.iter()
                        .map(|rec| {
                            let (m, b) = (rec.constraints[k], rec.limits[k]);
                            (m + b).abs().max(b.abs())
                        })
                        .fold(0.0, f64::max),
                );
                broken.push(if m.is_empty() {
                    f64::NAN
                } else {
                    m.iter().filter(|&&v| v > 0.0).count() as f64 / m.len() as f64
                });
            } else {
                let v = ev(l) - ev(r);
                constraints.push(v);
                scales.push(ev(l).abs().max(ev(r).abs()));
                broken.push(if v > 0.0 || !v.is_finite() { 1.0 } else { 0.0 });
            }
        }
        let feasible = failed.is_empty()
            && !ok.is_empty()
            && constraints
                .iter()
                .zip(&scales)
                .all(|(&c, &s)| c <= 1e-9 * s.max(1e-300))
            && (st.objective.is_none() || objective.is_finite());
        PointSummary {
            point,
            name: None,
            x: x.to_vec(),
            evaluated: recs.len(),
            converged: ok.len(),
            failed,
            objective,
            constraints,
            scales,
            broken,
            feasible,
            statistics: stat_values,
            report: (0..st.report.len())
                .map(|k| stats::summary(&column(&|r: &Record| r.report[k])))
                .collect(),
        }
    }
}

/// A sample or point that did not converge, with what was set.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Failure {
    pub point: usize,
    pub sample: Option<usize>,
    pub inputs: Vec<f64>,
    pub error: String,
}

/// One point of a study, over its samples when it has them.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct PointSummary {
    pub point: usize,
    /// `base`, or the case the point is.
    pub name: Option<String>,
    pub x: Vec<f64>,
    pub evaluated: usize,
    pub converged: usize,
    pub failed: Vec<Failure>,
    /// The objective (its statistic, or its mean over the samples).
    pub objective: f64,
    /// Per constraint, `lhs - rhs` (for a per-sample constraint, its largest over the samples).
    pub constraints: Vec<f64>,
    /// Per constraint, its scale (the larger of `|lhs|` and `|rhs|`).
    pub scales: Vec<f64>,
    /// Per constraint, the share of samples that break it.
    pub broken: Vec<f64>,
    /// Converged everywhere and within every constraint.
    pub feasible: bool,
    pub statistics: Vec<f64>,
    /// Per report expression: its value, or its statistics over the samples.
    pub report: Vec<stats::Summary>,
}

/// Everything a study found.
#[derive(Clone, Debug, Serialize)]
pub struct StudyResult {
    pub study: String,
    pub flowsheet: String,
    pub method: String,
    pub inputs: Vec<Input>,
    pub sampled: Vec<String>,
    /// The unit each sampled quantity was written in.
    pub sample_units: Vec<Option<ir::DisplayUnit>>,
    pub runs: usize,
    pub seed: Option<u64>,
    pub report: Vec<String>,
    /// The unit each report expression is shown in: an output's (`table.profit = USD/day`),
    /// or a statistic's of one; none means SI.
    pub report_units: Vec<Option<ir::DisplayUnit>>,
    /// The unit of the objective, likewise.
    pub objective_unit: Option<ir::DisplayUnit>,
    pub constraints: Vec<String>,
    /// Per constraint, whether it holds in each sample (rather than on statistics).
    pub per_sample: Vec<bool>,
    /// What each statistic is taken of (for `prob(a > b)`, of the margin `a - b`).
    pub statistics: Vec<String>,
    /// Each statistic's kind, in the order of `statistics`.
    #[serde(skip)]
    pub statistic_kinds: Vec<ir::StatKind>,
    pub objective: Option<String>,
    /// Whether the objective is minimised or maximised.
    #[serde(skip)]
    pub objective_sense: Option<crate::base::Sense>,
    /// The evaluated points: for a sweep, the base point then the levels; for a search, every
    /// candidate in the order evaluated.
    pub points: Vec<PointSummary>,
    pub search: Option<search::SearchReport>,
    /// Every sample and point that failed, never dropped.
    pub failures: Vec<Failure>,
    /// The per-sample records (with samples).
    #[serde(skip)]
    pub records: Vec<Record>,
    /// False for one shard of a study: its statistics cover that shard only.
    pub complete: bool,
    /// What identifies its samples (the sampled quantities and distributions, runs, seed,
    /// design): studies with the same key see the same samples.
    #[serde(skip)]
    pub sampling: String,
}

impl StudyResult {
    pub fn ok(&self) -> bool {
        self.failures.is_empty() && self.search.as_ref().is_none_or(|s| s.found && s.finished)
    }
}

/// Runs a study. `known` records (from an interrupted run of the same study) are reused;
/// `done` receives records as chunks finish.
pub fn run(
    runner: &Runner,
    shard: Shard,
    known: &BTreeMap<(usize, Option<usize>), Record>,
    done: &(dyn Fn(&[Record]) + Sync),
) -> StudyResult {
    let mut result = run_nothing(runner);
    result.complete = shard.n == 1;
    if runner.method().optimises() {
        let (rep, points, records) = search::optimise(runner, done, known);
        result.search = Some(rep);
        result.points = points;
        result.records = records;
    } else {
        let pts = runner.sweep_points();
        let chunks = runner.sweep_chunks(&pts);
        let starts = runner.nominal_starts(&chunks, shard, known, &runner.base);
        let warm = |p: usize| starts.get(&p).unwrap_or(&runner.base);
        let records = runner.run_chunks_from(&chunks, shard, known, done, &warm);
        result.points = summarise_all(runner, &pts, &records);
        result.records = records;
    }
    result.failures = result
        .points
        .iter()
        .flat_map(|p| p.failed.iter().cloned())
        .collect();
    result
}

/// The result of a sweep or Monte-Carlo from its records (those of every shard, merged).
pub fn assemble(runner: &Runner, mut records: Vec<Record>) -> StudyResult {
    records.sort_by_key(|r| (r.point, r.sample));
    records.dedup_by_key(|r| (r.point, r.sample));
    let mut r = run_nothing(runner);
    let pts = runner.sweep_points();
    r.points = summarise_all(runner, &pts, &records);
    r.failures = r
        .points
        .iter()
        .flat_map(|p| p.failed.iter().cloned())
        .collect();
    r.records = records;
    r
}

/// A result with nothing evaluated yet.
fn run_nothing(runner: &Runner) -> StudyResult {
    let st = runner.study;
    let (report, constraints, objective) = names(runner);
    StudyResult {
        study: st.name.clone(),
        flowsheet: runner.fs.name.clone(),
        method: runner.method().name().to_string(),
        inputs: runner.inputs.clone(),
        sampled: runner.sampled.clone(),
        sample_units: st.sample_units.clone(),
        runs: runner.runs(),
        seed: (!st.samples.is_empty()).then(|| st.seed.unwrap_or(1)),
        report,
        report_units: st
            .report
            .iter()
            .enumerate()
            .map(|(k, e)| unit_of(runner, e, st.report_dims.get(k).copied()))
            .collect(),
        objective_unit: st
            .objective
            .as_ref()
            .and_then(|(_, e)| unit_of(runner, e, st.objective_dim)),
        constraints,
        per_sample: st
            .constraints
            .iter()
            .map(|(l, r)| {
                !l.vars()
                    .iter()
                    .chain(&r.vars())
                    .any(|&v| runner.stat_slot[v])
            })
            .collect(),
        objective,
        objective_sense: st.objective.as_ref().map(|(sense, _)| *sense),
        statistic_kinds: st.statistics.iter().map(|s| s.kind).collect(),
        statistics: st
            .statistics
            .iter()
            .map(|s| match s.kind {
                StatKind::Prob => format!("{} (the margin of prob)", label(st, &s.expr)),
                StatKind::Mean | StatKind::Std | StatKind::Quantile | StatKind::Cvar => {
                    label(st, &s.expr)
                }
            })
            .collect(),
        points: vec![],
        search: None,
        failures: vec![],
        records: vec![],
        complete: true,
        sampling: if st.samples.is_empty() {
            String::new()
        } else {
            format!(
                "{}|{}|{}|{}|{}",
                serde_json::to_string(&st.samples).unwrap_or_default(),
                runner.runs(),
                st.seed.unwrap_or(1),
                st.latin_hypercube,
                st.flowsheet.name
            )
        },
    }
}

/// The summaries of points from their records (points without records are left out: another
/// shard has them).
pub fn summarise_all(runner: &Runner, pts: &[Vec<f64>], records: &[Record]) -> Vec<PointSummary> {
    let mut by_point: BTreeMap<usize, Vec<&Record>> = BTreeMap::new();
    for r in records {
        by_point.entry(r.point).or_default().push(r);
    }
    by_point
        .into_iter()
        .map(|(p, mut recs)| {
            recs.sort_by_key(|r| r.sample);
            let mut s = runner.summarise(p, &pts[p], &recs);
            s.name = match runner.case_of(p, pts.len()) {
                Some(k) => Some(runner.study.cases[k].name.clone()),
                None if p == 0 => Some(match runner.study.start {
                    Some(k) => runner.study.cases[k].name.clone(),
                    None => "base".to_string(),
                }),
                None => None,
            };
            s
        })
        .collect()
}
