//! Closed-loop simulations of a model's `closed_loop` and `horizon_sweep` declarations against
//! linear and ODE plants: disturbance sequences from the scenarios, each controller run on
//! each, and the metrics of the thesis's Table 2.

use super::aro_mpc::Slopes;
use super::closed_loop::{
    performance_tracking, run_aro_cached, run_mpc, slopes_needed, sweep_first_block, LawCache,
    LinearPlant, OdeAt, Plant, SweepChain, Trajectory,
};
use super::ControlError;
use crate::ir::{
    BoundedFactor, Bounds, Controller, ControllerKind, Model, OperatingPoint, PlantKind,
    ScenarioKind, SetKind, Simulation, SimulationKind, System,
};
use crate::robust::Dualisation;
use rayon::prelude::*;
use serde::Serialize;

/// Deterministic uniform numbers in [0, 1) (xorshift64).
pub struct Uniform(u64);

impl Uniform {
    pub fn new(seed: u64) -> Uniform {
        Uniform(seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) | 1)
    }
    pub fn sample(&mut self) -> f64 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        (self.0 >> 11) as f64 / (1u64 << 53) as f64
    }
}

/// One run of a scenario: an initial state (or the nominal one), a disturbance per interval
/// and the set-point changes `(interval, r)` (none: the controller's own set-point).
pub struct Run {
    pub x0: Option<Vec<f64>>,
    pub disturbances: Vec<Vec<f64>>,
    pub references: Vec<(usize, Vec<f64>)>,
}

/// The runs of a scenario for a plant whose disturbances lie in `bounds` with nominal value
/// `nominal`; random initial states come from `[x_lo, x_hi]`.
pub fn runs(
    s: &ScenarioKind,
    bounds: &Bounds,
    nominal: &[f64],
    steps: usize,
    x_lo: &[f64],
    x_hi: &[f64],
) -> Vec<Run> {
    let nd = bounds.lower.len();
    match s {
        ScenarioKind::Nominal => vec![Run {
            x0: None,
            disturbances: vec![nominal.to_vec(); steps],
            references: vec![],
        }],
        ScenarioKind::Constant { value } => {
            let v = if value.len() == 1 {
                vec![value[0]; nd]
            } else {
                value.clone()
            };
            vec![Run {
                x0: None,
                disturbances: vec![v; steps],
                references: vec![],
            }]
        }
        // The upper bound for `period` intervals, then the lower, and so on.
        ScenarioKind::Switching { period } => vec![Run {
            x0: None,
            disturbances: (0..steps)
                .map(|k| {
                    if (k / period) % 2 == 0 {
                        bounds.upper.clone()
                    } else {
                        bounds.lower.clone()
                    }
                })
                .collect(),
            references: vec![],
        }],
        ScenarioKind::Random { count, seed } => {
            let mut u = Uniform::new(*seed);
            (0..*count)
                .map(|_| {
                    let x0 = x_lo
                        .iter()
                        .zip(x_hi)
                        .map(|(l, h)| l + (h - l) * u.sample())
                        .collect();
                    let d = (0..steps)
                        .map(|_| {
                            bounds
                                .lower
                                .iter()
                                .zip(&bounds.upper)
                                .map(|(l, h)| l + (h - l) * u.sample())
                                .collect()
                        })
                        .collect();
                    Run {
                        x0: Some(x0),
                        disturbances: d,
                        references: vec![],
                    }
                })
                .collect()
        }
        // The nominal disturbance, with the set-point changes.
        ScenarioKind::Setpoints { times, values } => vec![Run {
            x0: None,
            disturbances: vec![nominal.to_vec(); steps],
            references: times
                .iter()
                .enumerate()
                .map(|(k, t)| {
                    (
                        *t,
                        (0..values.cols)
                            .map(|c| values.get(k, c))
                            .collect::<Vec<_>>(),
                    )
                })
                .collect(),
        }],
    }
}

/// Table 2's numbers for one controller and scenario (and, in a sweep, one horizon).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Row {
    pub controller: String,
    pub scenario: String,
    /// The control horizon M (= P) of a sweep point; absent outside sweeps.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub horizon: Option<usize>,
    pub runs: usize,
    /// Mean performance metric of eq. (15) over the runs (null when a run failed).
    pub pm: f64,
    pub runs_with_violation: usize,
    pub intervals_with_violation: usize,
    /// The largest violation of a state or input bound, in SI.
    pub largest_violation: f64,
    /// Each signal's largest violation in SI: the states, then the inputs.
    #[serde(skip)]
    pub signal_violations: Vec<f64>,
    /// The largest violation in the unit its signal was declared in, the largest there.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub largest_violation_in: Option<Violation>,
    /// Every violated signal's largest violation, in its declared unit.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub violations: Vec<Violation>,
    /// Realised factors outside their sets (aro-MPC only): the guarantee did not apply there.
    pub factors_outside_set: usize,
    /// Online MPC: intervals whose QP had no solution (the last plan was applied).
    pub unsolved_qps: usize,
    /// Counterpart solves (aro-MPC) or QP builds (online MPC) over all runs.
    pub offline_solves: usize,
    /// Of those, counterparts taken from the cache of the program's run: solved for another
    /// run, or (a sweep's first blocks) ahead of the runs.
    pub reused_counterparts: usize,
    /// Runs whose factors vanished (the plant is the controller's model, the run starts at
    /// the set's nominal state, the disturbance is zero) and whose `nominal` laws were
    /// therefore asked for without the tie-break: their slopes never act.
    pub runs_without_tie_break: usize,
    /// Seconds of the solves (or builds) counted in `offline_solves`.
    pub offline_seconds: f64,
    pub online_seconds: f64,
    /// Why the runs stopped, when they did (e.g. no robust controller exists at this horizon).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub failure: Option<ControlError>,
}

/// A bound violation of one signal, in the unit the signal was declared in.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Violation {
    pub signal: String,
    pub value: f64,
    /// Empty for a signal without a unit.
    pub unit: String,
}

/// The trajectories of one controller on one scenario, in the plant's coordinates.
#[derive(Clone, Debug, Serialize)]
pub struct Trace {
    pub controller: String,
    pub scenario: String,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub horizon: Option<usize>,
    pub runs: Vec<Trajectory>,
    /// The set-point of every interval 0..T, in the plant's coordinates.
    pub reference: Vec<Vec<f64>>,
}

/// What a simulation gives: its table and its trajectories.
#[derive(Clone, Debug, Serialize)]
pub struct Outcome {
    pub rows: Vec<Row>,
    #[serde(skip)]
    pub traces: Vec<Trace>,
    /// State and input bounds in the plant's coordinates, for figures.
    #[serde(skip)]
    pub state_bounds: Bounds,
    #[serde(skip)]
    pub input_bounds: Bounds,
    /// Names of the plant's states and inputs, for figures.
    #[serde(skip)]
    pub state_names: Vec<String>,
    #[serde(skip)]
    pub input_names: Vec<String>,
    /// The units the plant's states and inputs were declared in, for figures and tables.
    #[serde(skip)]
    pub state_units: Vec<crate::ir::Shown>,
    #[serde(skip)]
    pub input_units: Vec<crate::ir::Shown>,
}

/// Intervals with a bound violation, and each signal's largest violation (SI; the states,
/// then the inputs).
fn violations(tr: &Trajectory, xb: &Bounds, ub: &Bounds) -> (usize, Vec<f64>) {
    let nx = xb.lower.len();
    let mut count = 0;
    let mut worst = vec![0.0f64; nx + ub.lower.len()];
    for (k, x) in tr.x.iter().enumerate().skip(1) {
        let mut here = vec![0.0f64; worst.len()];
        for (n, xn) in x.iter().enumerate() {
            here[n] = (xb.lower[n] - xn).max(xn - xb.upper[n]).max(0.0);
        }
        if let Some(u) = tr.u.get(k - 1) {
            for (m, um) in u.iter().enumerate() {
                here[nx + m] = (ub.lower[m] - um).max(um - ub.upper[m]).max(0.0);
            }
        }
        if here.iter().any(|v| *v > 1e-7) {
            count += 1;
            for (w, h) in worst.iter_mut().zip(&here) {
                if *h > 1e-7 {
                    *w = w.max(*h);
                }
            }
        }
    }
    (count, worst)
}

fn shift(b: &Bounds, by: &[f64], sign: f64) -> Bounds {
    Bounds {
        lower: b.lower.iter().zip(by).map(|(l, o)| l + sign * o).collect(),
        upper: b.upper.iter().zip(by).map(|(u, o)| u + sign * o).collect(),
    }
}

/// Everything a simulation needs about its plant, in the controllers' coordinates.
struct Setting<'m> {
    kind: PlantSetting<'m>,
    op: OperatingPoint,
    /// Disturbance bounds and nominal disturbance, in the plant's own coordinates.
    disturbance: Bounds,
    /// State and input bounds of the plant, in the controllers' coordinates.
    state_bounds: Bounds,
    input_bounds: Bounds,
}

enum PlantSetting<'m> {
    Linear(LinearPlant),
    Ode(&'m crate::ir::OdePlant),
}

impl Setting<'_> {
    fn plant(&self, sys: &System) -> Box<dyn Plant + '_> {
        match &self.kind {
            PlantSetting::Linear(lp) => Box::new(lp.clone()),
            PlantSetting::Ode(o) => Box::new(OdeAt {
                plant: o,
                op: self.op.clone(),
                dt: sys.sample_time.unwrap_or(1.0),
                interval: 0,
            }),
        }
    }
}

fn setting<'m>(model: &'m Model, sim: &Simulation) -> Result<Setting<'m>, ControlError> {
    let plant = &model[sim.plant];
    Ok(match &plant.plant {
        PlantKind::Linear {
            system,
            d,
            disturbance,
            ..
        } => {
            let psys = &model[*system];
            Setting {
                kind: PlantSetting::Linear(LinearPlant {
                    a: psys.a.clone(),
                    b: psys.b.clone(),
                    d: d.clone(),
                }),
                op: OperatingPoint {
                    state: vec![0.0; psys.states.size],
                    input: vec![0.0; psys.inputs.size],
                    disturbance: vec![0.0; d.cols],
                },
                disturbance: disturbance.clone(),
                state_bounds: psys.state_bounds.clone(),
                input_bounds: psys.input_bounds.clone(),
            }
        }
        PlantKind::Ode(o) => {
            let op = sim.operating_point.clone().unwrap_or(OperatingPoint {
                state: vec![0.0; o.states.len()],
                input: vec![0.0; o.inputs.len()],
                disturbance: vec![0.0; o.disturbances.len()],
            });
            Setting {
                kind: PlantSetting::Ode(o),
                state_bounds: shift(&o.state_bounds, &op.state, -1.0),
                input_bounds: shift(&o.input_bounds, &op.input, -1.0),
                disturbance: o.disturbance_bounds.clone(),
                op,
            }
        }
    })
}

fn bounded_factor(model: &Model, ctl: &Controller) -> Option<BoundedFactor> {
    let u = ctl.uncertainty.as_ref()?;
    match &model[*u].set {
        SetKind::BoundedFactor(bf) => Some((**bf).clone()),
        SetKind::Box { .. }
        | SetKind::Budget { .. }
        | SetKind::Ellipsoid { .. }
        | SetKind::Polyhedron { .. }
        | SetKind::Intersection { .. } => None,
    }
}

/// Controllers of a sweep that meet the same counterparts: their chains' keys and their
/// indices among the simulation's controllers.
type Group = (Vec<super::key::CounterpartKey>, Vec<usize>);

/// One controller on the runs of one scenario: its row and its trajectories.
#[allow(clippy::too_many_arguments)]
fn evaluate(
    model: &Model,
    st: &Setting,
    ctl: &Controller,
    scenario: &str,
    horizon: Option<usize>,
    runs: &[Run],
    x_nom: &[f64],
    steps: usize,
    progress: &(dyn Fn() + Sync),
    cache: &LawCache,
) -> Result<(Row, Trace), ControlError> {
    let sys = &model[ctl.system];
    let bf = bounded_factor(model, ctl);
    let results: Vec<Result<Trajectory, ControlError>> = runs
        .par_iter()
        .map(|run| {
            let x0 = run.x0.clone().unwrap_or_else(|| x_nom.to_vec());
            let mut plant = st.plant(sys);
            let r = match ctl.kind {
                ControllerKind::AroMpc => {
                    let bf = bf.as_ref().ok_or_else(|| ControlError::NoBoundedFactor {
                        controller: ctl.name.clone(),
                        set: None,
                    })?;
                    run_aro_cached(
                        sys,
                        ctl,
                        bf,
                        plant.as_mut(),
                        &x0,
                        &run.disturbances,
                        steps,
                        Dualisation::Compact,
                        &run.references,
                        cache,
                    )
                }
                ControllerKind::Mpc => run_mpc(
                    sys,
                    ctl,
                    plant.as_mut(),
                    &x0,
                    &run.disturbances,
                    steps,
                    &run.references,
                ),
            };
            progress();
            r
        })
        .collect();
    let mut row = Row {
        controller: ctl.name.clone(),
        scenario: scenario.to_string(),
        horizon,
        runs: runs.len(),
        pm: 0.0,
        runs_with_violation: 0,
        intervals_with_violation: 0,
        largest_violation: 0.0,
        signal_violations: vec![],
        largest_violation_in: None,
        violations: vec![],
        factors_outside_set: 0,
        unsolved_qps: 0,
        offline_solves: 0,
        reused_counterparts: 0,
        runs_without_tie_break: 0,
        offline_seconds: 0.0,
        online_seconds: 0.0,
        failure: None,
    };
    let reference_at = |run: &Run, k: usize| {
        run.references
            .iter()
            .rev()
            .find(|(t, _)| *t <= k)
            .map_or_else(|| ctl.r.clone(), |(_, r)| r.clone())
    };
    let mut trace = Trace {
        controller: ctl.name.clone(),
        scenario: scenario.to_string(),
        horizon,
        runs: vec![],
        reference: runs.first().map_or_else(Vec::new, |run| {
            (0..=steps)
                .map(|k| {
                    reference_at(run, k)
                        .iter()
                        .zip(&st.op.state)
                        .map(|(r, o)| r + o)
                        .collect()
                })
                .collect()
        }),
    };
    for (run, res) in runs.iter().zip(results) {
        let tr = match res {
            Ok(tr) => tr,
            Err(e) => {
                row.pm = f64::NAN;
                row.failure = Some(e);
                break;
            }
        };
        let refs: Vec<Vec<f64>> = (0..steps).map(|k| reference_at(run, k)).collect();
        row.pm += performance_tracking(&tr, &ctl.q, &ctl.w, &refs) / runs.len() as f64;
        let (cnt, worst) = violations(&tr, &st.state_bounds, &st.input_bounds);
        row.runs_with_violation += usize::from(cnt > 0);
        row.intervals_with_violation += cnt;
        row.largest_violation = worst.iter().fold(row.largest_violation, |a, b| a.max(*b));
        if row.signal_violations.len() < worst.len() {
            row.signal_violations.resize(worst.len(), 0.0);
        }
        for (a, b) in row.signal_violations.iter_mut().zip(&worst) {
            *a = a.max(*b);
        }
        row.factors_outside_set += tr.outside_set.len();
        row.unsolved_qps += tr.unsolved;
        row.offline_seconds += tr.offline_seconds;
        row.online_seconds += tr.online_seconds;
        row.reused_counterparts += tr.reused;
        row.runs_without_tie_break += usize::from(tr.without_tie_break);
        row.offline_solves += if ctl.kind == ControllerKind::AroMpc {
            tr.solves
        } else {
            tr.builds
        };
        let mut tr = tr;
        for x in &mut tr.x {
            for (v, o) in x.iter_mut().zip(&st.op.state) {
                *v += o;
            }
        }
        for u in &mut tr.u {
            for (v, o) in u.iter_mut().zip(&st.op.input) {
                *v += o;
            }
        }
        trace.runs.push(tr);
    }
    Ok((row, trace))
}

/// The number of closed-loop runs `sim` makes, for progress reports.
pub fn run_count(model: &Model, sim: &Simulation) -> usize {
    let per_scenario: usize = sim
        .scenarios
        .iter()
        .map(|id| match model[*id].scenario {
            ScenarioKind::Random { count, .. } => count,
            ScenarioKind::Nominal
            | ScenarioKind::Constant { .. }
            | ScenarioKind::Switching { .. }
            | ScenarioKind::Setpoints { .. } => 1,
        })
        .sum();
    let points = match &sim.kind {
        SimulationKind::ClosedLoop => 1,
        SimulationKind::HorizonSweep { horizons } => horizons.len(),
    };
    per_scenario * sim.controllers.len() * points
}

/// Runs every controller of `sim` on every scenario (at every horizon of a sweep).
/// `progress` is called once per finished run, possibly from several threads.
pub fn simulate(
    model: &Model,
    sim: &Simulation,
    progress: &(dyn Fn() + Sync),
) -> Result<Outcome, ControlError> {
    simulate_cached(model, sim, progress, &LawCache::default())
}

/// As [`simulate`], reusing the counterparts `cache` holds (a run of the program keeps one for
/// all its simulations). Every (scenario, controller, horizon) is evaluated in parallel, and
/// the rows keep the declaration order.
pub fn simulate_cached(
    model: &Model,
    sim: &Simulation,
    progress: &(dyn Fn() + Sync),
    cache: &LawCache,
) -> Result<Outcome, ControlError> {
    simulate_with(model, sim, progress, cache, true)
}

/// As [`simulate_cached`]; `parallel_points: false` evaluates the (scenario, controller,
/// horizon) points one after another, as a baseline for benchmarks (the runs of a point are
/// parallel either way).
pub fn simulate_with(
    model: &Model,
    sim: &Simulation,
    progress: &(dyn Fn() + Sync),
    cache: &LawCache,
    parallel_points: bool,
) -> Result<Outcome, ControlError> {
    let st = setting(model, sim)?;
    let (x_nom, x_lo, x_hi) = initial_state(model, sim, &st);
    let horizons: Vec<Option<usize>> = match &sim.kind {
        SimulationKind::ClosedLoop => vec![None],
        SimulationKind::HorizonSweep { horizons } => horizons.iter().map(|h| Some(*h)).collect(),
    };
    let scenario_runs: Vec<(&str, Vec<Run>)> = sim
        .scenarios
        .iter()
        .map(|sc_id| {
            let sc = &model[*sc_id];
            (
                sc.name.as_str(),
                runs(
                    &sc.scenario,
                    &st.disturbance,
                    &st.op.disturbance,
                    sim.steps,
                    &x_lo,
                    &x_hi,
                ),
            )
        })
        .collect();
    // (scenario, controller position, horizon)
    let mut jobs = Vec::new();
    for (si, _) in scenario_runs.iter().enumerate() {
        for k in 0..sim.controllers.len() {
            for h in &horizons {
                jobs.push((si, k, *h));
            }
        }
    }
    let points = Points {
        model,
        sim,
        st: &st,
        scenario_runs,
        x_nom,
        jobs,
        progress,
        cache,
    };
    let evaluated: Vec<Result<(Row, Trace), ControlError>> = match &sim.kind {
        SimulationKind::HorizonSweep { horizons } if parallel_points => points.sweep(horizons),
        _ if parallel_points => points.jobs.par_iter().map(|j| points.eval(j)).collect(),
        SimulationKind::ClosedLoop | SimulationKind::HorizonSweep { .. } => {
            points.jobs.iter().map(|j| points.eval(j)).collect()
        }
    };
    let mut rows = Vec::new();
    let mut traces = Vec::new();
    for r in evaluated {
        let (row, trace) = r?;
        rows.push(row);
        traces.push(trace);
    }
    let (state_units, input_units) = label_violations(model, sim, &mut rows);
    let (state_names, input_names) = signal_names(model, sim);
    Ok(Outcome {
        rows,
        traces,
        state_bounds: shift(&st.state_bounds, &st.op.state, 1.0),
        input_bounds: shift(&st.input_bounds, &st.op.input, 1.0),
        state_names,
        input_names,
        state_units,
        input_units,
    })
}

/// The nominal initial state and the initial-state box of a simulation's runs: the first aro
/// controller's set (zero without one); an ODE plant starts where it says, in the
/// controllers' coordinates.
fn initial_state(model: &Model, sim: &Simulation, st: &Setting) -> (Vec<f64>, Vec<f64>, Vec<f64>) {
    // Initial states: the nominal state and the initial-state set of the first aro controller.
    let first_set = sim
        .controllers
        .iter()
        .find_map(|c| bounded_factor(model, &model[*c]));
    let n = st.state_bounds.lower.len();
    let (mut x_nom, x_lo, x_hi) = match &first_set {
        Some(bf) => (bf.x_nominal.clone(), bf.x_lower.clone(), bf.x_upper.clone()),
        None => (vec![0.0; n], vec![0.0; n], vec![0.0; n]),
    };
    // An ODE plant starts where it says; in the controllers' coordinates.
    if let PlantSetting::Ode(o) = &st.kind {
        x_nom = o
            .initial
            .iter()
            .zip(&st.op.state)
            .map(|(x, o)| x - o)
            .collect();
    }
    (x_nom, x_lo, x_hi)
}

/// The (scenario, controller, horizon) points of a simulation and what evaluating them needs.
struct Points<'a> {
    model: &'a Model,
    sim: &'a Simulation,
    st: &'a Setting<'a>,
    scenario_runs: Vec<(&'a str, Vec<Run>)>,
    x_nom: Vec<f64>,
    /// (scenario, controller position, horizon)
    jobs: Vec<(usize, usize, Option<usize>)>,
    progress: &'a (dyn Fn() + Sync),
    cache: &'a LawCache,
}

impl Points<'_> {
    /// One point: its controller (at the point's horizon) on its scenario's runs.
    fn eval(
        &self,
        &(si, k, h): &(usize, usize, Option<usize>),
    ) -> Result<(Row, Trace), ControlError> {
        let mut ctl = self.model[self.sim.controllers[k]].clone();
        if let Some(m) = h {
            ctl.control_horizon = m;
            ctl.prediction_horizon = m;
        }
        let (name, runs) = &self.scenario_runs[si];
        evaluate(
            self.model,
            self.st,
            &ctl,
            name,
            h,
            runs,
            &self.x_nom,
            self.sim.steps,
            self.progress,
            self.cache,
        )
    }

    /// The points of a horizon sweep. Each controller's first blocks are solved in order of
    /// its horizons, so that an infeasibility found at one horizon settles the longer ones
    /// without their solves; the points of a horizon start as soon as its first blocks are
    /// there. Controllers that meet the same counterparts form one group; groups run in
    /// parallel.
    fn sweep(&self, horizons: &[usize]) -> Vec<Result<(Row, Trace), ControlError>> {
        let mut refs: Vec<&[(usize, Vec<f64>)]> = Vec::new();
        for (_, runs) in &self.scenario_runs {
            for r in runs {
                if !refs.contains(&r.references.as_slice()) {
                    refs.push(&r.references);
                }
            }
        }
        let factors: Vec<Option<BoundedFactor>> = self
            .sim
            .controllers
            .iter()
            .map(|id| {
                let c = &self.model[*id];
                (c.kind == ControllerKind::AroMpc)
                    .then(|| bounded_factor(self.model, c))
                    .flatten()
            })
            .collect();
        let chains_of = |k: usize| self.chains(k, &refs, &factors);
        let mut groups: Vec<Group> = Vec::new();
        for k in 0..self.sim.controllers.len() {
            let mut keys: Vec<super::key::CounterpartKey> = chains_of(k)
                .iter()
                .map(|c| c.key(Dualisation::Compact))
                .collect();
            keys.sort_unstable();
            keys.dedup();
            match groups.iter_mut().find(|g| !keys.is_empty() && g.0 == keys) {
                Some(g) => g.1.push(k),
                None => groups.push((keys, vec![k])),
            }
        }
        let mut order: Vec<usize> = horizons.to_vec();
        order.sort_unstable();
        order.dedup();
        let slots: Vec<std::sync::OnceLock<Result<(Row, Trace), ControlError>>> =
            (0..self.jobs.len())
                .map(|_| std::sync::OnceLock::new())
                .collect();
        groups.par_iter().for_each(|(_, members)| {
            // One chain per distinct key among the members.
            let mut seen = std::collections::HashSet::new();
            let chains: Vec<SweepChain> = members
                .iter()
                .flat_map(|&k| chains_of(k))
                .filter(|c| seen.insert(c.key(Dualisation::Compact)))
                .collect();
            rayon::scope(|s| {
                for &m in &order {
                    for c in &chains {
                        sweep_first_block(c, m, Dualisation::Compact, self.cache);
                    }
                    for (j, job) in self.jobs.iter().enumerate() {
                        if job.2 == Some(m) && members.contains(&job.1) {
                            let slot = &slots[j];
                            s.spawn(move |_| {
                                let _ = slot.set(self.eval(job));
                            });
                        }
                    }
                }
            });
        });
        slots
            .into_iter()
            .map(|c| c.into_inner().unwrap_or(Err(ControlError::NotEvaluated)))
            .collect()
    }

    /// The first-block chains of controller `k` in a sweep: one for each set-point sequence
    /// `refs` and kind of laws its runs need.
    fn chains<'c>(
        &'c self,
        k: usize,
        refs: &[&'c [(usize, Vec<f64>)]],
        factors: &'c [Option<BoundedFactor>],
    ) -> Vec<SweepChain<'c>> {
        let (model, sim, x_nom) = (self.model, self.sim, &self.x_nom);
        let c = &model[sim.controllers[k]];
        let sys = &model[c.system];
        let plant = self.st.plant(sys);
        factors[k].as_ref().map_or_else(Vec::new, |bf| {
            let mut chains = Vec::new();
            for references in refs {
                // One chain for each kind of laws the runs with these set-points need (any
                // robust slopes where their factors vanish).
                let mut kinds: Vec<Slopes> = self
                    .scenario_runs
                    .iter()
                    .flat_map(|(_, runs)| runs)
                    .filter(|r| r.references.as_slice() == *references)
                    .map(|r| {
                        let x0 = r.x0.as_deref().unwrap_or(x_nom);
                        slopes_needed(plant.as_ref(), sys, c, bf, x0, &r.disturbances, sim.steps)
                    })
                    .collect();
                kinds.sort_by_key(|k| *k == Slopes::AnyRobust);
                kinds.dedup();
                for slopes in kinds {
                    chains.push(SweepChain {
                        sys,
                        ctl: c,
                        bf,
                        references,
                        slopes,
                    });
                }
            }
            chains
        })
    }
}

/// Names the signals each row violates, in the units they are shown in; returns the state
/// and input units.
fn label_violations(
    model: &Model,
    sim: &Simulation,
    rows: &mut [Row],
) -> (Vec<crate::ir::Shown>, Vec<crate::ir::Shown>) {
    let units = |sigs: &[crate::ir::Signal]| -> Vec<crate::ir::Shown> {
        sigs.iter()
            .flat_map(|s| std::iter::repeat_n(s.shown.clone(), s.size))
            .collect()
    };
    let (state_units, input_units) = match &model[sim.plant].plant {
        PlantKind::Ode(o) => (units(&o.states), units(&o.inputs)),
        PlantKind::Linear { system, .. } => {
            let s = &model[*system];
            (
                units(std::slice::from_ref(&s.states)),
                units(std::slice::from_ref(&s.inputs)),
            )
        }
    };
    // Each signal's name and the unit shown with it (empty without one).
    let named = |sigs: &[crate::ir::Signal]| -> Vec<(String, String)> {
        sigs.iter()
            .flat_map(|s| {
                let unit = s.shown.name_or(&s.unit).to_string();
                let unit = if unit == "1" { String::new() } else { unit };
                (1..=s.size).map(move |k| {
                    let name = if s.size == 1 {
                        s.name.clone()
                    } else {
                        format!("{}[{k}]", s.name)
                    };
                    (name, unit.clone())
                })
            })
            .collect()
    };
    let (plain_states, plain_inputs) = match &model[sim.plant].plant {
        PlantKind::Ode(o) => (named(&o.states), named(&o.inputs)),
        PlantKind::Linear { system, .. } => {
            let s = &model[*system];
            (
                named(std::slice::from_ref(&s.states)),
                named(std::slice::from_ref(&s.inputs)),
            )
        }
    };
    let shown_units: Vec<crate::ir::Shown> =
        state_units.iter().chain(&input_units).cloned().collect();
    let names: Vec<&(String, String)> = plain_states.iter().chain(&plain_inputs).collect();
    for row in rows.iter_mut() {
        row.violations = row
            .signal_violations
            .iter()
            .enumerate()
            .filter(|(_, v)| **v > 0.0)
            .filter_map(|(i, v)| {
                let (name, unit) = names.get(i)?;
                // A difference: the scale converts it, the offset does not.
                let scale = shown_units.get(i).map_or(1.0, |s| s.scale);
                Some(Violation {
                    signal: name.clone(),
                    value: v / scale,
                    unit: unit.clone(),
                })
            })
            .collect();
        row.largest_violation_in = row
            .violations
            .iter()
            .max_by(|a, b| a.value.total_cmp(&b.value))
            .cloned();
    }
    (state_units, input_units)
}

/// The names of the states and inputs, as the traces' columns show them.
fn signal_names(model: &Model, sim: &Simulation) -> (Vec<String>, Vec<String>) {
    match &model[sim.plant].plant {
        PlantKind::Ode(o) => (
            o.states
                .iter()
                .map(|s| format!("{} ({})", s.name, s.shown.name_or(&s.unit)))
                .collect(),
            o.inputs
                .iter()
                .map(|s| format!("{} ({})", s.name, s.shown.name_or(&s.unit)))
                .collect(),
        ),
        PlantKind::Linear { .. } => {
            // The system of the first of the simulation's controllers the model declares.
            let sys = sim
                .controllers
                .iter()
                .min_by_key(|c| c.index)
                .map(|c| &model[model[*c].system]);
            let names = |sig: Option<&crate::ir::Signal>| -> Vec<String> {
                sig.map_or_else(Vec::new, |s| {
                    (1..=s.size)
                        .map(|k| {
                            if s.size == 1 {
                                s.name.clone()
                            } else {
                                format!("{}[{k}]", s.name)
                            }
                        })
                        .collect()
                })
            };
            (names(sys.map(|s| &s.states)), names(sys.map(|s| &s.inputs)))
        }
    }
}

/// The rows as a Markdown table.
pub fn markdown(rows: &[Row]) -> String {
    let sweep = rows.iter().any(|r| r.horizon.is_some());
    let mut s = String::from("| scenario | controller |");
    if sweep {
        s.push_str(" M |");
    }
    s.push_str(" runs | PM (mean) | runs with a violation | intervals with a violation | largest violation | factors outside their set | QPs without solution | offline CPU (s) | online CPU (s) |\n|---|---|");
    if sweep {
        s.push_str("---|");
    }
    s.push_str("---|---|---|---|---|---|---|---|---|\n");
    for r in rows {
        s.push_str(&format!("| {} | {} |", r.scenario, r.controller));
        if let Some(h) = r.horizon {
            s.push_str(&format!(" {h} |"));
        }
        if let Some(f) = &r.failure {
            // The first line; the JSON keeps the whole message.
            let f = f.to_string();
            let f = f.lines().next().unwrap_or_default().trim();
            s.push_str(&format!(" {} | failed: {f} | | | | | | | |\n", r.runs));
            continue;
        }
        let largest = match &r.largest_violation_in {
            Some(v) if v.unit.is_empty() => format!("{:.2e} ({})", v.value, v.signal),
            Some(v) => format!("{:.2e} {} ({})", v.value, v.unit, v.signal),
            None => format!("{:.2e}", r.largest_violation),
        };
        s.push_str(&format!(
            " {} | {:.3} | {} | {} | {largest} | {} | {} | {:.3} | {:.4} |\n",
            r.runs,
            r.pm,
            r.runs_with_violation,
            r.intervals_with_violation,
            r.factors_outside_set,
            r.unsolved_qps,
            r.offline_seconds,
            r.online_seconds
        ));
    }
    s
}
