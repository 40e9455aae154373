//! Online implementation of explicit aro-MPC laws (thesis Table 1 and section 3.2.3) against a
//! linear plant: at the first interval of a block the factor xi_0 comes from the measured state
//! and eq. (4); at each later interval xi_i comes from the measured state minus the prediction,
//! eq. (5) with D Phi1; the law gives the input; after M intervals the counterpart is solved
//! again around the last prediction.

use super::aro_mpc::{AroError, AroMpc, Slopes};
use super::key::CounterpartKey;
use super::laws::ControlLaws;
use super::online_mpc::OnlineMpc;
use super::ControlError;
use crate::ir::{BoundedFactor, Controller, Matrix, OdePlant, OperatingPoint, System};
use crate::robust::{contains, lstsq, Dualisation};

/// A plant as the controller sees it: the next state from the state and input, in the
/// controller's coordinates, and the plant's own disturbance over the interval.
pub trait Plant {
    fn step(&mut self, x: &[f64], u: &[f64], d: &[f64]) -> Result<Vec<f64>, ControlError>;

    /// Whether the plant's next state is `sys`'s model prediction A x + B u whenever its own
    /// disturbance is zero.
    fn follows_model(&self, _sys: &System) -> bool {
        false
    }
}

/// x+ = A x + B u + D d
#[derive(Clone, Debug)]
pub struct LinearPlant {
    pub a: Matrix,
    pub b: Matrix,
    pub d: Matrix,
}

impl Plant for LinearPlant {
    fn step(&mut self, x: &[f64], u: &[f64], d: &[f64]) -> Result<Vec<f64>, ControlError> {
        let d = if d.is_empty() {
            vec![0.0; self.d.cols]
        } else {
            d.to_vec()
        };
        let (ax, bu, dd) = (apply(&self.a, x), apply(&self.b, u), apply(&self.d, &d));
        Ok((0..x.len()).map(|n| ax[n] + bu[n] + dd[n]).collect())
    }

    fn follows_model(&self, sys: &System) -> bool {
        self.a == sys.a && self.b == sys.b
    }
}

/// Whether every factor a run of explicit laws realises is zero in exact arithmetic: the plant
/// follows the controller's model, the run starts at the set's nominal state and every
/// disturbance of its first `steps` intervals is zero. Then the first factor (eq. 4) is zero,
/// each state is the law's prediction so every later factor (eq. 5) is zero, and each block
/// starts at the prediction the next counterpart is solved around: the laws act through their
/// intercepts alone, and which robust slopes they carry does not change the run. In floating
/// point the factors are the model residual of the solver's intercepts mapped through the
/// least-squares inverse of D Phi1, and the difference is those factors times the difference
/// of the slopes (in case study 1, PM changes by 4e-6 relative at most).
/// The laws a run of `ctl` needs: any robust slopes when its factors vanish and the nominal
/// objective's optimal intercepts are unique (so that every optimum applies the same inputs),
/// the tie-break's otherwise.
#[allow(clippy::too_many_arguments)]
pub fn slopes_needed(
    plant: &dyn Plant,
    sys: &System,
    ctl: &Controller,
    bf: &BoundedFactor,
    x0: &[f64],
    dist: &[Vec<f64>],
    steps: usize,
) -> Slopes {
    if intercepts_unique(sys, ctl) && factors_vanish(plant, sys, bf, x0, dist, steps) {
        Slopes::AnyRobust
    } else {
        Slopes::TieBreak
    }
}

/// Whether the nominal cost has one optimal intercept sequence: with every state weight
/// positive the predicted states are unique, and with B of full column rank so is each input
/// that moves them (x_{i+1} - A x_i = B u_i).
pub fn intercepts_unique(sys: &System, ctl: &Controller) -> bool {
    ctl.q.len() == sys.a.rows && ctl.q.iter().all(|q| *q > 0.0) && full_column_rank(&sys.b)
}

/// Rank by the SVD, singular values below 1e-12 of the largest taken as zero.
fn full_column_rank(m: &Matrix) -> bool {
    m.cols <= m.rows && crate::numerics::rank(m.rows, m.cols, &m.data, 1e-12) == m.cols
}

pub fn factors_vanish(
    plant: &dyn Plant,
    sys: &System,
    bf: &BoundedFactor,
    x0: &[f64],
    dist: &[Vec<f64>],
    steps: usize,
) -> bool {
    plant.follows_model(sys)
        && x0 == bf.x_nominal.as_slice()
        && dist.iter().take(steps).flatten().all(|d| *d == 0.0)
}

/// An ODE plant run by controllers in deviation variables from an operating point: the plant
/// state is `x + op.state`, the plant input `u + op.input`; the disturbance is the plant's own.
pub struct OdeAt<'a> {
    pub plant: &'a OdePlant,
    pub op: OperatingPoint,
    /// Sampling time in seconds.
    pub dt: f64,
    /// Intervals integrated so far, for messages.
    pub interval: usize,
}

impl Plant for OdeAt<'_> {
    fn step(&mut self, x: &[f64], u: &[f64], d: &[f64]) -> Result<Vec<f64>, ControlError> {
        let xs: Vec<f64> = x.iter().zip(&self.op.state).map(|(a, b)| a + b).collect();
        let us: Vec<f64> = u.iter().zip(&self.op.input).map(|(a, b)| a + b).collect();
        let d = if d.is_empty() {
            self.op.disturbance.clone()
        } else {
            d.to_vec()
        };
        self.interval += 1;
        let interval = self.interval;
        let next = super::ode::step(self.plant, &xs, &us, &d, self.dt)
            .map_err(|error| ControlError::Integration { interval, error })?;
        Ok(next
            .iter()
            .zip(&self.op.state)
            .map(|(a, b)| a - b)
            .collect())
    }
}

#[derive(Clone, Debug, serde::Serialize)]
pub struct Trajectory {
    /// x_0 .. x_T
    pub x: Vec<Vec<f64>>,
    /// u_0 .. u_{T-1}
    pub u: Vec<Vec<f64>>,
    /// The realised factors, one per interval.
    pub xi: Vec<Vec<f64>>,
    /// Intervals whose realised factor lay outside its set: the guarantee did not hold there.
    pub outside_set: Vec<usize>,
    /// Counterparts this run used (solved for it, or reused).
    pub solves: usize,
    /// Of those, the counterparts taken from the cache, solved for another run.
    pub reused: usize,
    /// Online MPC: intervals whose QP had no solution, where the last plan was applied.
    pub unsolved: usize,
    /// Online MPC: times the QP was built (once, and at each set-point change).
    pub builds: usize,
    /// aro-MPC with a `nominal` objective: the run's factors vanished, so it asked for laws
    /// with any robust slopes, not the tie-break's (see [`slopes_needed`]; a solver failure on
    /// that route falls back to the tie-break's laws).
    pub without_tie_break: bool,
    pub offline_seconds: f64,
    pub online_seconds: f64,
}

impl Trajectory {
    /// A trajectory at its initial state, before any interval.
    pub fn start(x0: &[f64]) -> Trajectory {
        Trajectory {
            x: vec![x0.to_vec()],
            u: vec![],
            xi: vec![],
            outside_set: vec![],
            solves: 0,
            reused: 0,
            unsolved: 0,
            builds: 0,
            without_tie_break: false,
            offline_seconds: 0.0,
            online_seconds: 0.0,
        }
    }
}

fn apply(m: &Matrix, v: &[f64]) -> Vec<f64> {
    (0..m.rows)
        .map(|r| (0..m.cols).map(|c| m.get(r, c) * v[c]).sum())
        .collect()
}

/// Runs the explicit controller for `steps` intervals from `x0`, with plant disturbances
/// `dist[k]` (missing ones at the plant's nominal value).
#[allow(clippy::too_many_arguments)]
pub fn run_aro(
    sys: &System,
    ctl: &Controller,
    bf: &BoundedFactor,
    plant: &mut dyn Plant,
    x0: &[f64],
    dist: &[Vec<f64>],
    steps: usize,
    mode: Dualisation,
) -> Result<Trajectory, ControlError> {
    run_aro_tracking(sys, ctl, bf, plant, x0, dist, steps, mode, &[])
}

/// The explicit laws of every counterpart solved during one run of the program, by what
/// defines the counterpart (the controller's settings with its horizons and set-point, its
/// system, its set, the nominal state, the dualisation), so that runs that meet the same
/// counterpart (every run of a controller starts its first block at the set's nominal state;
/// a controller in two simulations, or equal to another at one horizon of a sweep) solve it
/// once. Solves are deterministic, so a reused law is the law a new solve would give; it
/// keeps the seconds its solve took, which every run that uses it reports as its offline CPU
/// (so the tables do not depend on which run solved it first). Laws beyond `MAX_CACHED`
/// numbers in all are solved and not kept.
#[derive(Default)]
pub struct LawCache {
    /// A disabled cache solves every counterpart (a baseline for benchmarks).
    disabled: bool,
    /// Every run takes the tie-break's laws, even one whose factors vanish (a baseline).
    every_tie_break: bool,
    #[allow(clippy::type_complexity)]
    map: std::sync::Mutex<
        std::collections::HashMap<CounterpartKey, std::sync::Arc<std::sync::OnceLock<Solved>>>,
    >,
    reused: std::sync::atomic::AtomicUsize,
    /// Numbers held by the laws kept so far.
    stored: std::sync::atomic::AtomicUsize,
    /// Infeasibility proofs by counterpart with its horizons left out: (M, P, proof).
    #[allow(clippy::type_complexity)]
    proofs: std::sync::Mutex<
        std::collections::HashMap<
            CounterpartKey,
            Vec<(usize, usize, std::sync::Arc<crate::conic::Infeasibility>)>,
        >,
    >,
    /// Counterparts settled by a proof instead of a solve.
    proven: std::sync::atomic::AtomicUsize,
    /// The proof of every counterpart found infeasible, by its key.
    #[allow(clippy::type_complexity)]
    found: std::sync::Mutex<
        std::collections::HashMap<CounterpartKey, std::sync::Arc<crate::conic::Infeasibility>>,
    >,
}

/// The most numbers the laws in a [`LawCache`] hold: 2^26 (512 MiB).
const MAX_CACHED: usize = 1 << 26;

/// A counterpart's laws, or why it has none, and the seconds its solve took.
type Solved = (Result<std::sync::Arc<ControlLaws>, ControlError>, f64);

fn law_numbers(l: &ControlLaws) -> usize {
    let nested = |v: &Vec<Vec<Vec<f64>>>| v.iter().flatten().map(Vec::len).sum::<usize>();
    l.input_intercepts.iter().map(Vec::len).sum::<usize>()
        + l.state_intercepts.iter().map(Vec::len).sum::<usize>()
        + nested(&l.input_slopes)
        + nested(&l.state_slopes)
}

impl LawCache {
    /// The laws of the counterpart `key` describes, solved by `solve` unless another run
    /// already has (or is solving) them; with the seconds the solve took and whether they
    /// were reused.
    fn get(
        &self,
        key: CounterpartKey,
        solve: impl FnOnce() -> Result<ControlLaws, ControlError>,
    ) -> (Result<std::sync::Arc<ControlLaws>, ControlError>, f64, bool) {
        use std::sync::atomic::Ordering::Relaxed;
        let timed = |solve: Box<dyn FnOnce() -> Result<ControlLaws, ControlError> + '_>| {
            let t0 = std::time::Instant::now();
            let r = solve().map(std::sync::Arc::new);
            (r, t0.elapsed().as_secs_f64())
        };
        if self.disabled || self.stored.load(Relaxed) >= MAX_CACHED {
            let (r, t) = timed(Box::new(solve));
            return (r, t, false);
        }
        let cell = {
            let mut map = match self.map.lock() {
                Ok(m) => m,
                Err(p) => p.into_inner(),
            };
            map.entry(key).or_default().clone()
        };
        let mut solved_here = false;
        let (laws, seconds) = cell.get_or_init(|| {
            solved_here = true;
            let (r, t) = timed(Box::new(solve));
            if let Ok(l) = &r {
                self.stored.fetch_add(law_numbers(l), Relaxed);
            }
            (r, t)
        });
        if !solved_here {
            self.reused.fetch_add(1, Relaxed);
        }
        (laws.clone(), *seconds, !solved_here)
    }

    /// A cache that keeps nothing: every counterpart is solved.
    pub fn disabled() -> LawCache {
        LawCache {
            disabled: true,
            ..LawCache::default()
        }
    }

    /// The baseline of benchmarks: disabled, and every run takes the tie-break's laws, as if
    /// no run's factors vanished.
    pub fn baseline() -> LawCache {
        LawCache {
            disabled: true,
            every_tie_break: true,
            ..LawCache::default()
        }
    }

    /// How many counterparts were taken from the cache rather than solved.
    pub fn reused(&self) -> usize {
        self.reused.load(std::sync::atomic::Ordering::Relaxed)
    }

    /// How many counterparts were found infeasible by the proof of a shorter horizon.
    pub fn proven(&self) -> usize {
        self.proven.load(std::sync::atomic::Ordering::Relaxed)
    }

    /// The proof found for `base` at the longest horizon shorter than (m, p), with that
    /// horizon.
    fn proof_for(
        &self,
        base: &CounterpartKey,
        m: usize,
        p: usize,
    ) -> Option<(usize, usize, std::sync::Arc<crate::conic::Infeasibility>)> {
        if self.disabled {
            return None;
        }
        let map = match self.proofs.lock() {
            Ok(g) => g,
            Err(e) => e.into_inner(),
        };
        map.get(base)?
            .iter()
            .filter(|(m0, p0, _)| *m0 <= m && *p0 <= p && (*m0, *p0) != (m, p))
            .max_by_key(|(m0, p0, _)| (*m0, *p0))
            .cloned()
    }

    fn add_proof(
        &self,
        base: &CounterpartKey,
        m: usize,
        p: usize,
        proof: std::sync::Arc<crate::conic::Infeasibility>,
    ) {
        if self.disabled {
            return;
        }
        let mut map = match self.proofs.lock() {
            Ok(g) => g,
            Err(e) => e.into_inner(),
        };
        let list = map.entry(base.clone()).or_default();
        if !list
            .iter()
            .any(|(_, _, q)| std::sync::Arc::ptr_eq(q, &proof))
        {
            list.push((m, p, proof));
        }
    }
}

/// The laws of one block: the counterpart of `ctl` around `x_nom`, from `cache` or solved.
/// With `chain` (only [`sweep_first_block`] passes it: its order is fixed, so which
/// counterparts a proof settles never depends on timing or on the other simulations), the
/// infeasibility proof of the same counterpart at the longest shorter horizon is tried first:
/// if it holds for every row of this counterpart, it settles it without a solve; and the proof
/// of an infeasible result is kept for the longer horizons. `slopes` says which laws the run
/// needs (see [`factors_vanish`]).
#[allow(clippy::too_many_arguments)]
fn block_laws(
    sys: &System,
    ctl: &Controller,
    bf: &BoundedFactor,
    x_nom: &[f64],
    mode: Dualisation,
    cache: &LawCache,
    chain: bool,
    slopes: Slopes,
) -> (Result<std::sync::Arc<ControlLaws>, ControlError>, f64, bool) {
    let key = counterpart_key(sys, ctl, bf, x_nom, mode, slopes);
    let base = key.without_horizons();
    let (m, p) = (ctl.control_horizon, ctl.prediction_horizon);
    let id = key.clone();
    let lock_found = || match cache.found.lock() {
        Ok(g) => g,
        Err(e) => e.into_inner(),
    };
    let out = cache.get(key, || {
        let a = AroMpc::build(sys, ctl, bf, x_nom);
        if let Some((m0, p0, proof)) = cache.proof_for(&base, m, p).filter(|_| chain) {
            if let Some(error) = a.proven_infeasible(mode, &proof) {
                cache
                    .proven
                    .fetch_add(1, std::sync::atomic::Ordering::Relaxed);
                return Err(ControlError::Infeasible {
                    error,
                    shown_by: Some((m0, p0)),
                });
            }
        }
        a.solve_for(mode, slopes)
            .map(|(laws, _, _)| laws)
            .map_err(|e: AroError| {
                if let AroError::Infeasible {
                    proof: Some(proof), ..
                } = &e
                {
                    // Kept for chains, which start from the nominal state.
                    if !cache.disabled && x_nom == bf.x_nominal.as_slice() {
                        lock_found().insert(id.clone(), proof.clone());
                    }
                }
                ControlError::from_solve(e)
            })
    });
    if chain && out.0.is_err() {
        // Solved here or before (by another simulation of the run): its proof either way.
        let proof = lock_found().get(&id).cloned();
        if let Some(proof) = proof {
            cache.add_proof(&base, m, p, proof);
        }
    }
    out
}

/// One chain of first blocks of a horizon sweep: a controller with its system and set, and
/// the set-point changes of a run (the first block starts at its interval-0 set-point).
pub struct SweepChain<'a> {
    pub sys: &'a System,
    pub ctl: &'a Controller,
    pub bf: &'a BoundedFactor,
    pub references: &'a [(usize, Vec<f64>)],
    /// The slopes its runs' laws take (`AnyRobust` when their factors vanish).
    pub slopes: Slopes,
}

impl SweepChain<'_> {
    /// The controller of the chain's first blocks (its interval-0 set-point).
    fn first_controller(&self) -> Controller {
        let mut ctl = self.ctl.clone();
        if let Some((_, r)) = self.references.iter().rev().find(|(t, _)| *t == 0) {
            ctl.r = r.clone();
        }
        ctl
    }

    /// What the chain's counterparts share: chains with equal keys meet the same
    /// counterparts.
    pub fn key(&self, mode: Dualisation) -> CounterpartKey {
        counterpart_key(
            self.sys,
            &self.first_controller(),
            self.bf,
            &self.bf.x_nominal,
            mode,
            self.slopes,
        )
        .without_horizons()
    }
}

/// The first block of a horizon sweep's chain at horizon `m` (M = P = m), solved into `cache`
/// before the runs at that horizon. Called for each chain in ascending `m`: once the first
/// block is infeasible at some horizon, a longer one is usually settled by the same proof
/// (every row of the shorter counterpart is a row of the longer one) without a solve. Chains
/// of different keys share no counterpart and may run in parallel; each one's order is fixed,
/// so the results never depend on timing. The runs then take these blocks from the cache.
pub fn sweep_first_block(chain: &SweepChain, m: usize, mode: Dualisation, cache: &LawCache) {
    if cache.disabled {
        return;
    }
    let mut ctl = chain.first_controller();
    ctl.control_horizon = m;
    ctl.prediction_horizon = m;
    let _ = block_laws(
        chain.sys,
        &ctl,
        chain.bf,
        &chain.bf.x_nominal,
        mode,
        cache,
        true,
        chain.slopes,
    );
}

/// What defines a counterpart: every field that enters [`AroMpc::build`] (the controller's
/// and system's names aside) and the nominal state, dualisation and slopes, numbers by their
/// bits.
fn counterpart_key(
    sys: &System,
    ctl: &Controller,
    bf: &BoundedFactor,
    x_nom: &[f64],
    mode: Dualisation,
    slopes: Slopes,
) -> CounterpartKey {
    // Laws with any robust slopes are kept apart from the tie-break's, so that which laws a
    // run gets never depends on which simulation solved a counterpart first; objectives that
    // determine the slopes have one kind.
    let slopes = match ctl.objective {
        crate::base::ObjectiveKind::Nominal => slopes,
        crate::base::ObjectiveKind::Expected | crate::base::ObjectiveKind::WorstCase => {
            Slopes::TieBreak
        }
    };
    CounterpartKey::new(sys, ctl, bf, x_nom, mode, slopes)
}

/// As [`run_aro`], with set-point changes `(interval, r)`: at each change the counterpart is
/// solved again around the current prediction with the new set-point.
#[allow(clippy::too_many_arguments)]
pub fn run_aro_tracking(
    sys: &System,
    ctl: &Controller,
    bf: &BoundedFactor,
    plant: &mut dyn Plant,
    x0: &[f64],
    dist: &[Vec<f64>],
    steps: usize,
    mode: Dualisation,
    references: &[(usize, Vec<f64>)],
) -> Result<Trajectory, ControlError> {
    run_aro_cached(
        sys,
        ctl,
        bf,
        plant,
        x0,
        dist,
        steps,
        mode,
        references,
        &LawCache::default(),
    )
}

/// As [`run_aro_tracking`], taking counterparts already solved from `cache` and adding those
/// it solves. A trajectory's offline seconds are those of the solves of the counterparts it
/// used, wherever they were solved.
#[allow(clippy::too_many_arguments)]
pub fn run_aro_cached(
    sys: &System,
    ctl: &Controller,
    bf: &BoundedFactor,
    plant: &mut dyn Plant,
    x0: &[f64],
    dist: &[Vec<f64>],
    steps: usize,
    mode: Dualisation,
    references: &[(usize, Vec<f64>)],
    cache: &LawCache,
) -> Result<Trajectory, ControlError> {
    let mut tr = Trajectory::start(x0);
    let slopes = if cache.every_tie_break {
        Slopes::TieBreak
    } else {
        slopes_needed(plant, sys, ctl, bf, x0, dist, steps)
    };
    tr.without_tie_break =
        slopes == Slopes::AnyRobust && ctl.objective == crate::base::ObjectiveKind::Nominal;
    let dphi1 = sys.d.matmul(&bf.phi1);
    let (s0, s1) = super::aro_mpc::stage_sets(bf);
    let mut x_nom = bf.x_nominal.clone();
    let mut x = x0.to_vec();
    let mut ctl = ctl.clone();
    let mut k = 0;
    while k < steps {
        if let Some((_, r)) = references.iter().rev().find(|(t, _)| *t <= k) {
            ctl.r = r.clone();
        }
        // The block ends after M intervals or at the next set-point change.
        let next_change = references
            .iter()
            .map(|(t, _)| *t)
            .find(|t| *t > k)
            .unwrap_or(usize::MAX);
        let (laws, seconds, reused) = block_laws(sys, &ctl, bf, &x_nom, mode, cache, false, slopes);
        let laws = laws?;
        tr.offline_seconds += seconds;
        tr.solves += 1;
        tr.reused += usize::from(reused);
        let mut online = OnlineLaws::new(&laws, &bf.phi0, &dphi1);
        for i in 0..ctl.control_horizon {
            if k >= steps || k >= next_change {
                break;
            }
            let t1 = std::time::Instant::now();
            let u = online.step(&x);
            tr.online_seconds += t1.elapsed().as_secs_f64();
            let set = if i == 0 { &s0 } else { &s1 };
            if !contains(set, &online.xi[i], 1e-9) {
                tr.outside_set.push(k);
            }
            let d = dist.get(k).map_or(&[][..], |d| &d[..]);
            x = plant.step(&x, &u, d)?;
            tr.u.push(u);
            tr.xi.push(online.xi[i].clone());
            tr.x.push(x.clone());
            k += 1;
        }
        // The next block is solved around the last prediction, with the unrealised factor at 0.
        x_nom = online.next_nominal();
    }
    Ok(tr)
}

/// The online part of Table 1 for one block of solved laws: each step takes the measured state
/// and gives the input, in O(i (Nx + Nu) F) at interval i of the block.
pub struct OnlineLaws<'a> {
    pub laws: &'a ControlLaws,
    phi0: &'a Matrix,
    dphi1: &'a Matrix,
    /// The factors realised so far in this block.
    pub xi: Vec<Vec<f64>>,
}

impl<'a> OnlineLaws<'a> {
    /// `dphi1` is D Phi1, the map from a stage's factors to its model error.
    pub fn new(laws: &'a ControlLaws, phi0: &'a Matrix, dphi1: &'a Matrix) -> OnlineLaws<'a> {
        OnlineLaws {
            laws,
            phi0,
            dphi1,
            xi: Vec::with_capacity(laws.control_horizon),
        }
    }

    /// The input for the measured state `x`: the factor from eq. (4) at the first interval and
    /// from the prediction error, eq. (5), later; then the law of this interval.
    pub fn step(&mut self, x: &[f64]) -> Vec<f64> {
        let i = self.xi.len();
        let f = if i == 0 {
            let e: Vec<f64> = x
                .iter()
                .zip(&self.laws.x_nominal)
                .map(|(a, b)| a - b)
                .collect();
            lstsq(self.phi0, &e)
        } else {
            let pred = self.laws.state(i, &self.xi);
            let e: Vec<f64> = x.iter().zip(&pred).map(|(a, b)| a - b).collect();
            lstsq(self.dphi1, &e)
        };
        self.xi.push(f);
        self.laws.input(i, &self.xi)
    }

    /// The prediction for the interval after the last step, with its factor at 0: the nominal
    /// state of the next block.
    pub fn next_nominal(&self) -> Vec<f64> {
        self.laws.state(self.xi.len(), &self.xi)
    }
}

/// The online-MPC baseline in closed loop: the QP solved at every interval with the measured
/// state; at a set-point change the QP is built again with the new set-point.
pub fn run_mpc(
    sys: &System,
    ctl: &Controller,
    plant: &mut dyn Plant,
    x0: &[f64],
    dist: &[Vec<f64>],
    steps: usize,
    references: &[(usize, Vec<f64>)],
) -> Result<Trajectory, ControlError> {
    let mut tr = Trajectory::start(x0);
    let mut ctl = ctl.clone();
    if let Some((_, r)) = references.iter().find(|(t, _)| *t == 0) {
        ctl.r = r.clone();
    }
    let build = |c: &Controller| OnlineMpc::new(sys, c).ok_or(ControlError::OnlineMpcSetup);
    let t0 = std::time::Instant::now();
    let mut mpc = build(&ctl)?;
    tr.offline_seconds += t0.elapsed().as_secs_f64();
    tr.builds += 1;
    let mut x = x0.to_vec();
    for k in 0..steps {
        if let Some((_, r)) = references.iter().find(|(t, _)| *t == k) {
            if *r != ctl.r {
                ctl.r = r.clone();
                let t0 = std::time::Instant::now();
                mpc = build(&ctl)?;
                tr.offline_seconds += t0.elapsed().as_secs_f64();
                tr.builds += 1;
            }
        }
        let before = mpc.infeasible_steps;
        let (u, t) = mpc.input(&x);
        tr.online_seconds += t;
        tr.solves += 1;
        tr.unsolved += mpc.infeasible_steps - before;
        let d = dist.get(k).map_or(&[][..], |d| &d[..]);
        x = plant.step(&x, &u, d)?;
        tr.u.push(u);
        tr.x.push(x.clone());
    }
    Ok(tr)
}

/// The performance metric of eq. (15): sum_{k=1..T} q'(x_k - r)^2 + sum_{k=1..T-1} w'(u_k - u_{k-1})^2.
pub fn performance(tr: &Trajectory, q: &[f64], w: &[f64], r: &[f64]) -> f64 {
    performance_tracking(tr, q, w, &[r.to_vec()])
}

/// Eq. (15) with a set-point per interval: `r[k - 1]` is the set-point x_k is measured against.
pub fn performance_tracking(tr: &Trajectory, q: &[f64], w: &[f64], r: &[Vec<f64>]) -> f64 {
    let mut pm = 0.0;
    for (k, x) in tr.x.iter().enumerate().skip(1) {
        let rk = &r[(k - 1).min(r.len() - 1)];
        pm += x
            .iter()
            .zip(q.iter().zip(rk))
            .map(|(xn, (qn, rn))| qn * (xn - rn).powi(2))
            .sum::<f64>();
    }
    for k in 1..tr.u.len() {
        pm += tr.u[k]
            .iter()
            .zip(&tr.u[k - 1])
            .zip(w)
            .map(|((a, b), wm)| wm * (a - b).powi(2))
            .sum::<f64>();
    }
    pm
}
