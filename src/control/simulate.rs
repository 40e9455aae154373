//! Closed-loop simulations of a model's `closed_loop` declarations against linear plants:
//! disturbance sequences from the scenarios, each controller run on each, and the metrics of
//! the thesis's Table 2.

use super::closed_loop::{performance, run_aro, LinearPlant, Trajectory};
use super::online_mpc::OnlineMpc;
use crate::ir::{Bounds, ControllerKind, Model, PlantKind, ScenarioKind, SetKind, Simulation};
use crate::robust::Dualisation;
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

/// One run of a scenario: an initial state (or the nominal one) and a disturbance per interval.
pub struct Run {
    pub x0: Option<Vec<f64>>,
    pub disturbances: Vec<Vec<f64>>,
}

/// The runs of a scenario for a plant whose disturbances lie in `bounds`; random initial states
/// come from `[x_lo, x_hi]`.
pub fn runs(
    s: &ScenarioKind,
    bounds: &Bounds,
    steps: usize,
    x_lo: &[f64],
    x_hi: &[f64],
) -> Result<Vec<Run>, String> {
    let nd = bounds.lower.len();
    Ok(match s {
        ScenarioKind::Nominal => vec![Run {
            x0: None,
            disturbances: vec![vec![0.0; nd]; steps],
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
                    }
                })
                .collect()
        }
        ScenarioKind::Setpoints { .. } => {
            return Err("set-point scenarios are not simulated against linear plants yet".into())
        }
    })
}

/// Table 2's numbers for one controller and scenario.
#[derive(Clone, Debug, Serialize)]
pub struct Row {
    pub controller: String,
    pub scenario: String,
    pub runs: usize,
    /// Mean performance metric of eq. (15) over the runs.
    pub pm: f64,
    pub runs_with_violation: usize,
    pub intervals_with_violation: usize,
    pub largest_violation: f64,
    /// Realised factors outside their sets (aro-MPC only): the guarantee did not apply there.
    pub factors_outside_set: usize,
    pub offline_seconds: f64,
    pub online_seconds: f64,
}

fn violations(tr: &Trajectory, xb: &Bounds, ub: &Bounds) -> (usize, f64) {
    let mut count = 0;
    let mut worst: f64 = 0.0;
    for (k, x) in tr.x.iter().enumerate().skip(1) {
        let mut v: f64 = 0.0;
        for (n, xn) in x.iter().enumerate() {
            v = v.max(xb.lower[n] - xn).max(xn - xb.upper[n]);
        }
        if let Some(u) = tr.u.get(k - 1) {
            for (m, um) in u.iter().enumerate() {
                v = v.max(ub.lower[m] - um).max(um - ub.upper[m]);
            }
        }
        if v > 1e-7 {
            count += 1;
            worst = worst.max(v);
        }
    }
    (count, worst)
}

/// Runs every controller of `sim` on every scenario. `progress` is told each finished run.
pub fn simulate(
    model: &Model,
    sim: &Simulation,
    progress: &mut dyn FnMut(&str),
) -> Result<Vec<Row>, String> {
    let plant = model
        .plants
        .iter()
        .find(|p| p.name == sim.plant)
        .ok_or("plant missing")?;
    let PlantKind::Linear {
        system,
        d,
        disturbance,
    } = &plant.plant
    else {
        return Err(format!(
            "plant `{}` is an ODE plant; only linear plants are simulated yet",
            plant.name
        ));
    };
    let psys = model
        .systems
        .iter()
        .find(|s| s.name == *system)
        .ok_or("plant system missing")?;
    let lp = LinearPlant {
        a: psys.a.clone(),
        b: psys.b.clone(),
        d: d.clone(),
    };
    // Initial states: the nominal state and the initial-state set of the first aro controller.
    let first_set = sim
        .controllers
        .iter()
        .filter_map(|c| model.controllers.iter().find(|k| k.name == *c))
        .find_map(|c| {
            let u = c.uncertainty.as_ref()?;
            match &model.uncertainty_sets.iter().find(|s| &s.name == u)?.set {
                SetKind::BoundedFactor(bf) => Some(bf.clone()),
                _ => None,
            }
        });
    let n = psys.states.size;
    let (x_nom, x_lo, x_hi) = match &first_set {
        Some(bf) => (bf.x_nominal.clone(), bf.x_lower.clone(), bf.x_upper.clone()),
        None => (vec![0.0; n], vec![0.0; n], vec![0.0; n]),
    };
    let mut rows = Vec::new();
    for sc_name in &sim.scenarios {
        let sc = model
            .scenarios
            .iter()
            .find(|s| s.name == *sc_name)
            .ok_or("scenario missing")?;
        let runs = runs(&sc.scenario, disturbance, sim.steps, &x_lo, &x_hi)?;
        for c_name in &sim.controllers {
            let ctl = model
                .controllers
                .iter()
                .find(|c| c.name == *c_name)
                .ok_or("controller missing")?;
            let sys = model
                .systems
                .iter()
                .find(|s| s.name == ctl.system)
                .ok_or("system missing")?;
            let mut row = Row {
                controller: ctl.name.clone(),
                scenario: sc.name.clone(),
                runs: runs.len(),
                pm: 0.0,
                runs_with_violation: 0,
                intervals_with_violation: 0,
                largest_violation: 0.0,
                factors_outside_set: 0,
                offline_seconds: 0.0,
                online_seconds: 0.0,
            };
            for run in &runs {
                let x0 = run.x0.clone().unwrap_or_else(|| x_nom.clone());
                let tr = match ctl.kind {
                    ControllerKind::AroMpc => {
                        let bf = first_set_of(model, ctl)
                            .ok_or("aro-MPC without a bounded-factor set")?;
                        run_aro(
                            sys,
                            ctl,
                            &bf,
                            &lp,
                            &x0,
                            &run.disturbances,
                            sim.steps,
                            Dualisation::Compact,
                        )
                        .map_err(|e| format!("controller {}: {e}", ctl.name))?
                    }
                    ControllerKind::Mpc => {
                        let mut mpc =
                            OnlineMpc::new(sys, ctl).ok_or("the online MPC could not be set up")?;
                        let mut tr = Trajectory {
                            x: vec![x0.clone()],
                            u: vec![],
                            xi: vec![],
                            outside_set: vec![],
                            solves: 0,
                            offline_seconds: 0.0,
                            online_seconds: 0.0,
                        };
                        let mut x = x0.clone();
                        for k in 0..sim.steps {
                            let (u, t) = mpc.input(&x);
                            tr.online_seconds += t;
                            tr.solves += 1;
                            let dk = &run.disturbances[k];
                            x = (0..n)
                                .map(|i| {
                                    (0..n).map(|j| lp.a.get(i, j) * x[j]).sum::<f64>()
                                        + (0..u.len()).map(|j| lp.b.get(i, j) * u[j]).sum::<f64>()
                                        + (0..dk.len()).map(|j| lp.d.get(i, j) * dk[j]).sum::<f64>()
                                })
                                .collect();
                            tr.u.push(u);
                            tr.x.push(x.clone());
                        }
                        tr
                    }
                };
                row.pm += performance(&tr, &ctl.q, &ctl.w, &ctl.r) / runs.len() as f64;
                let (cnt, worst) = violations(&tr, &sys.state_bounds, &sys.input_bounds);
                row.runs_with_violation += usize::from(cnt > 0);
                row.intervals_with_violation += cnt;
                row.largest_violation = row.largest_violation.max(worst);
                row.factors_outside_set += tr.outside_set.len();
                row.offline_seconds += tr.offline_seconds;
                row.online_seconds += tr.online_seconds;
                progress(&format!("{} on {}: run done", ctl.name, sc.name));
            }
            rows.push(row);
        }
    }
    Ok(rows)
}

fn first_set_of(model: &Model, ctl: &crate::ir::Controller) -> Option<crate::ir::BoundedFactor> {
    let u = ctl.uncertainty.as_ref()?;
    match &model.uncertainty_sets.iter().find(|s| &s.name == u)?.set {
        SetKind::BoundedFactor(bf) => Some((**bf).clone()),
        _ => None,
    }
}

/// The rows as a Markdown table.
pub fn markdown(rows: &[Row]) -> String {
    let mut s = String::from("| scenario | controller | runs | PM (mean) | runs with a violation | intervals with a violation | largest violation | factors outside their set | offline CPU (s) | online CPU (s) |\n|---|---|---|---|---|---|---|---|---|---|\n");
    for r in rows {
        s.push_str(&format!(
            "| {} | {} | {} | {:.3} | {} | {} | {:.2e} | {} | {:.3} | {:.4} |\n",
            r.scenario,
            r.controller,
            r.runs,
            r.pm,
            r.runs_with_violation,
            r.intervals_with_violation,
            r.largest_violation,
            r.factors_outside_set,
            r.offline_seconds,
            r.online_seconds
        ));
    }
    s
}
