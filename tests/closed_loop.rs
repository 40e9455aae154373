//! Explicit laws in closed loop against a linear plant (thesis Table 1).

mod common;

use aro::control::aro_mpc::{AroMpc, Slopes};
use aro::control::closed_loop::{
    factors_vanish, intercepts_unique, performance, run_aro, run_aro_cached, slopes_needed,
    LawCache, LinearPlant, Plant,
};
use aro::ir::{Matrix, Model, SetKind};
use aro::robust::Dualisation;
use std::path::Path;

fn cs1(m: usize) -> Model {
    let text = std::fs::read_to_string("models/cs1.aro").expect("model");
    let text = text.replace(
        "control_horizon: 50, prediction_horizon: 50",
        &format!("control_horizon: {m}, prediction_horizon: {m}"),
    );
    let (model, sources, errors) = common::check_text(Path::new("models/cs1.aro"), &text);
    assert!(
        errors.is_empty(),
        "{}",
        aro::diagnostics::render(&sources, &errors, false)
    );
    model
}

#[test]
fn nominal_closed_loop_follows_the_prediction_and_costs_the_objective() {
    let m = cs1(20);
    let (sys, ctl) = (&m.systems[0], &m.controllers[0]);
    let SetKind::BoundedFactor(bf) = &m.uncertainty_sets[0].set else {
        panic!()
    };
    let a = AroMpc::build(sys, ctl, bf, &bf.x_nominal);
    // The run's factors vanish, so it takes the laws without the tie-break.
    let (laws, _, report) = a
        .solve_for(Dualisation::Compact, Slopes::AnyRobust)
        .expect("solves");
    let mut plant = LinearPlant {
        a: sys.a.clone(),
        b: sys.b.clone(),
        d: sys.d.clone(),
    };
    let tr = run_aro(
        sys,
        ctl,
        bf,
        &mut plant,
        &bf.x_nominal,
        &[],
        20,
        Dualisation::Compact,
    )
    .expect("runs");
    assert_eq!(tr.solves, 1);
    assert!(tr.outside_set.is_empty());
    for k in 1..=20 {
        for n in 0..2 {
            assert!(
                (tr.x[k][n] - laws.state_intercepts[k - 1][n]).abs() < 1e-9,
                "step {k}: {} against {}",
                tr.x[k][n],
                laws.state_intercepts[k - 1][n]
            );
        }
    }
    let pm = performance(&tr, &ctl.q, &ctl.w, &ctl.r);
    assert!(
        (pm - report.objective).abs() <= 1e-6 * report.objective,
        "PM {pm} against the ARC objective {}",
        report.objective
    );
    // The tie-break's laws, on a plant that does not say it follows the model, follow their
    // own prediction as closely.
    let (laws, _, _) = a.solve(Dualisation::Compact).expect("solves");
    let tr = run_aro(
        sys,
        ctl,
        bf,
        &mut Opaque(plant.clone()),
        &bf.x_nominal,
        &[],
        20,
        Dualisation::Compact,
    )
    .expect("runs");
    assert!(!tr.without_tie_break);
    for k in 1..=20 {
        for n in 0..2 {
            assert!((tr.x[k][n] - laws.state_intercepts[k - 1][n]).abs() < 1e-9);
        }
    }
}

/// A linear plant that does not say it follows the model: its runs take the tie-break's laws.
struct Opaque(LinearPlant);

impl Plant for Opaque {
    fn step(
        &mut self,
        x: &[f64],
        u: &[f64],
        d: &[f64],
    ) -> Result<Vec<f64>, aro::control::ControlError> {
        self.0.step(x, u, d)
    }
}

#[test]
fn runs_whose_factors_vanish_skip_the_tie_break_and_follow_the_same_trajectory() {
    let m = cs1(20);
    let (sys, ctl) = (&m.systems[0], &m.controllers[0]);
    let SetKind::BoundedFactor(bf) = &m.uncertainty_sets[0].set else {
        panic!()
    };
    let plant = LinearPlant {
        a: sys.a.clone(),
        b: sys.b.clone(),
        d: sys.d.clone(),
    };
    let x_nom = bf.x_nominal.clone();
    // Which runs realise zero factors.
    let zeros = vec![vec![0.0; 2]; 45];
    let late = [vec![0.0, 0.0], vec![0.0, 1e-3]];
    assert!(factors_vanish(&plant, sys, bf, &x_nom, &[], 45));
    assert!(factors_vanish(&plant, sys, bf, &x_nom, &zeros, 45));
    assert!(!factors_vanish(&plant, sys, bf, &x_nom, &late, 45));
    // A disturbance after the last interval does not count.
    assert!(factors_vanish(&plant, sys, bf, &x_nom, &late, 1));
    assert!(!factors_vanish(&plant, sys, bf, &[1.0, 1.01], &[], 45));
    let mut other = plant.clone();
    other.a.data[0] += 1e-3;
    assert!(!factors_vanish(&other, sys, bf, &x_nom, &[], 45));
    assert!(!factors_vanish(
        &Opaque(plant.clone()),
        sys,
        bf,
        &x_nom,
        &[],
        45
    ));
    // A zero state weight or a rank-deficient B leaves optimal intercepts to choose from:
    // those runs keep the tie-break.
    let mut flat = ctl.clone();
    flat.q = vec![1.0, 0.0];
    let mut twin = sys.clone();
    twin.b = Matrix {
        rows: 2,
        cols: 2,
        data: vec![0.0609, 0.0609, 0.0064, 0.0064],
    };
    assert!(intercepts_unique(sys, ctl));
    assert!(!intercepts_unique(sys, &flat) && !intercepts_unique(&twin, ctl));
    let needed = |c: &aro::ir::Controller| slopes_needed(&plant, sys, c, bf, &x_nom, &[], 45);
    assert_eq!(needed(ctl), Slopes::AnyRobust);
    assert_eq!(needed(&flat), Slopes::TieBreak);

    // The laws without the tie-break: the same intercepts, other slopes, robust both.
    let a = AroMpc::build(sys, ctl, bf, &x_nom);
    let (tb, z_tb, _) = a
        .solve_for(Dualisation::Compact, Slopes::TieBreak)
        .expect("solves");
    let (any, z_any, report) = a
        .solve_for(Dualisation::Compact, Slopes::AnyRobust)
        .expect("solves");
    assert!(report.tie_break.is_none());
    for z in [&z_tb, &z_any] {
        let cert = aro::robust::certify::certify(&a.program, z).expect("certifies");
        assert!(cert.violation() <= 1e-7, "violation {}", cert.violation());
    }
    let largest = |a: &mut dyn Iterator<Item = (&f64, &f64)>| {
        a.map(|(p, q)| (p - q).abs()).fold(0.0, f64::max)
    };
    let intercepts = largest(
        &mut tb
            .input_intercepts
            .iter()
            .flatten()
            .zip(any.input_intercepts.iter().flatten()),
    );
    let slopes = largest(
        &mut tb
            .input_slopes
            .iter()
            .flatten()
            .flatten()
            .zip(any.input_slopes.iter().flatten().flatten()),
    );
    let states = largest(
        &mut tb
            .state_intercepts
            .iter()
            .flatten()
            .zip(any.state_intercepts.iter().flatten()),
    );
    assert!(
        intercepts <= 1e-6,
        "input intercepts differ by {intercepts}"
    );
    assert!(states <= 1e-6, "state intercepts differ by {states}");
    assert!(slopes > 0.1, "slopes differ by only {slopes}");

    // Three blocks in closed loop: the trajectory is the tie-break laws' one. The two kinds
    // of laws are kept apart in the cache, each solved once per block.
    let cache = LawCache::default();
    let run = |p: &mut dyn Plant| {
        run_aro_cached(
            sys,
            ctl,
            bf,
            p,
            &x_nom,
            &[],
            45,
            Dualisation::Compact,
            &[],
            &cache,
        )
        .expect("runs")
    };
    let fast = run(&mut plant.clone());
    let slow = run(&mut Opaque(plant.clone()));
    assert_eq!((fast.solves, fast.reused, slow.reused), (3, 0, 0));
    assert!(fast.without_tie_break && !slow.without_tie_break);
    assert_eq!(run(&mut plant.clone()).reused, 3);
    for (p, q) in fast.x.iter().flatten().zip(slow.x.iter().flatten()) {
        assert!((p - q).abs() <= 1e-6, "state {p} against {q}");
    }
    for (p, q) in fast.u.iter().flatten().zip(slow.u.iter().flatten()) {
        assert!((p - q).abs() <= 1e-6, "input {p} against {q}");
    }
    let (pf, ps) = (
        performance(&fast, &ctl.q, &ctl.w, &ctl.r),
        performance(&slow, &ctl.q, &ctl.w, &ctl.r),
    );
    assert!((pf - ps).abs() <= 1e-8 * ps, "PM {pf} against {ps}");
}

#[test]
fn random_disturbances_never_violate_bounds_while_factors_stay_in_their_sets() {
    let m = cs1(10);
    let (sys, ctl) = (&m.systems[0], &m.controllers[0]);
    let SetKind::BoundedFactor(bf) = &m.uncertainty_sets[0].set else {
        panic!()
    };
    // Eq. (13): the plant's own disturbance matrix and bounds.
    let mut plant = LinearPlant {
        a: sys.a.clone(),
        b: sys.b.clone(),
        d: Matrix {
            rows: 2,
            cols: 2,
            data: vec![0.1, 0.0, 0.0, 0.07],
        },
    };
    let mut s: u64 = 0x00C0_FFEE;
    let mut uniform = move || {
        s ^= s << 13;
        s ^= s >> 7;
        s ^= s << 17;
        (s >> 11) as f64 / (1u64 << 53) as f64
    };
    for _ in 0..5 {
        let x0: Vec<f64> = (0..2).map(|_| 0.95 + 0.1 * uniform()).collect();
        let dist: Vec<Vec<f64>> = (0..40)
            .map(|_| (0..2).map(|_| -0.11 + 0.22 * uniform()).collect())
            .collect();
        let tr = run_aro(
            sys,
            ctl,
            bf,
            &mut plant,
            &x0,
            &dist,
            40,
            Dualisation::Compact,
        )
        .expect("runs");
        assert_eq!(tr.solves, 4);
        assert!(
            tr.outside_set.is_empty(),
            "factors left their sets at {:?}",
            tr.outside_set
        );
        for x in &tr.x {
            assert!(
                x.iter().all(|v| *v >= -0.5 - 1e-7),
                "state bound violated: {x:?}"
            );
        }
        for u in &tr.u {
            assert!(u[0].abs() <= 10.0 + 1e-7, "input bound violated: {u:?}");
        }
    }
}

#[test]
fn online_mpc_equals_the_counterpart_without_uncertainty() {
    // With alpha = 0 the factor sets are {0}, and the first law's intercept is the nominal MPC
    // input: an independent route to the same QP optimum.
    let text = std::fs::read_to_string("models/cs1.aro")
        .expect("model")
        .replace("const alpha = 0.05", "const alpha = 0")
        .replace(
            "control_horizon: 50, prediction_horizon: 50",
            "control_horizon: 15, prediction_horizon: 15",
        )
        .replace(
            "mpc(tank2, control_horizon: 50",
            "mpc(tank2, control_horizon: 15",
        );
    let (m, sources, errors) = common::check_text(Path::new("models/cs1.aro"), &text);
    assert!(
        errors.is_empty(),
        "{}",
        aro::diagnostics::render(&sources, &errors, false)
    );
    let sys = &m.systems[0];
    let SetKind::BoundedFactor(bf) = &m.uncertainty_sets[0].set else {
        panic!()
    };
    let mut mpc = aro::control::online_mpc::OnlineMpc::new(sys, &m.controllers[1]).expect("builds");
    for x0 in [[1.0, 1.0], [0.3, -0.2], [2.0, 0.5]] {
        let mut set = bf.clone();
        set.x_nominal = x0.to_vec();
        set.x_lower = x0.to_vec();
        set.x_upper = x0.to_vec();
        let a = AroMpc::build(sys, &m.controllers[0], &set, &x0);
        let (laws, _, _) = a.solve(Dualisation::Compact).expect("solves");
        let (u, _) = mpc.input(&x0);
        assert!(
            (u[0] - laws.input_intercepts[0][0]).abs() < 1e-5,
            "x0 {x0:?}: online MPC {} against the counterpart {}",
            u[0],
            laws.input_intercepts[0][0]
        );
    }
}

#[test]
fn online_mpc_violates_the_state_bound_in_some_random_runs() {
    // Thesis Figure 5a: nominal online MPC (M = 50) is not robust to the plant's disturbances.
    let m = cs1(50);
    let sys = &m.systems[0];
    let mut mpc = aro::control::online_mpc::OnlineMpc::new(sys, &m.controllers[1]).expect("builds");
    let dp = [0.1, 0.07];
    let mut s: u64 = 0x5EED_F165;
    let mut uniform = move || {
        s ^= s << 13;
        s ^= s >> 7;
        s ^= s << 17;
        (s >> 11) as f64 / (1u64 << 53) as f64
    };
    let mut runs_violating = 0;
    for _ in 0..20 {
        let mut x: Vec<f64> = (0..2).map(|_| 0.95 + 0.1 * uniform()).collect();
        let mut violated = false;
        for _ in 0..100 {
            let (u, _) = mpc.input(&x);
            let d: Vec<f64> = (0..2).map(|_| -0.11 + 0.22 * uniform()).collect();
            x = (0..2)
                .map(|n| {
                    sys.a.get(n, 0) * x[0]
                        + sys.a.get(n, 1) * x[1]
                        + sys.b.get(n, 0) * u[0]
                        + dp[n] * d[n]
                })
                .collect();
            violated |= x.iter().any(|v| *v < -0.5 - 1e-9);
        }
        runs_violating += usize::from(violated);
    }
    assert!(runs_violating > 0, "no run violated the state bound");
}

#[test]
fn runge_kutta_matches_closed_form_solutions() {
    use aro::control::ode::integrate;
    // dx/dt = -x: x(2) = e^-2.
    let x = integrate(
        &|x: &[f64], out: &mut [f64]| out[0] = -x[0],
        &[1.0],
        2.0,
        1e-10,
    )
    .expect("integrates");
    assert!((x[0] - (-2.0f64).exp()).abs() < 1e-9, "{}", x[0]);
    // x'' = -x over one period returns to the start.
    let y = integrate(
        &|x: &[f64], out: &mut [f64]| {
            out[0] = x[1];
            out[1] = -x[0];
        },
        &[1.0, 0.0],
        2.0 * std::f64::consts::PI,
        1e-10,
    )
    .expect("integrates");
    assert!((y[0] - 1.0).abs() < 1e-8 && y[1].abs() < 1e-8, "{y:?}");
}

#[test]
fn tank_plant_integrates_to_the_implicit_closed_form() {
    // Case study 3's tank, dV/dt = c - k sqrt(V): with s = sqrt(V),
    // t(s) = -2 s / k - (2 c / k^2) ln|c - k s| + const.
    let (m, _, errors) = common::check_file(Path::new("models/cs3.aro"));
    assert!(errors.is_empty());
    let aro::ir::PlantKind::Ode(plant) = &m.plants[0].plant else {
        panic!("an ODE plant")
    };
    let (fc, fh) = (0.9925 / 3600.0, 0.1 / 3600.0);
    let k = 1.0 / 3600.0;
    let c = fc + fh;
    let v0 = 2.19;
    let dt = 3600.0;
    let v1 = aro::control::ode::step(plant, &[v0], &[fc], &[fh], dt).expect("integrates")[0];
    let t = |v: f64| -2.0 * v.sqrt() / k - 2.0 * c / (k * k) * (c - k * v.sqrt()).abs().ln();
    assert!(
        ((t(v1) - t(v0)) - dt).abs() < 1e-3,
        "elapsed {} s against {dt} s",
        t(v1) - t(v0)
    );
    assert!(
        v1 < v0 && v1 > (c / k).powi(2),
        "drains towards the steady state"
    );
}

#[test]
fn case_study_3_holds_its_bounds_on_the_nonlinear_tank_in_every_random_run() {
    // Figure 7: 20 random F_h sequences on the ODE plant, controllers in deviation variables.
    let (_, out) = common::simulate_shipped("models/cs3.aro", "figure7");
    let aro = out
        .rows
        .iter()
        .find(|r| r.controller == "cs3")
        .expect("row");
    assert!(aro.failure.is_none(), "{:?}", aro.failure);
    assert_eq!(aro.runs, 20);
    assert_eq!(aro.factors_outside_set, 0, "a factor left its set");
    assert_eq!(
        aro.runs_with_violation, 0,
        "largest violation {}",
        aro.largest_violation
    );
    // The trajectories are in the plant's own variables: V near V0 = 1.19 m^3 at the end, every
    // run starting in V0 + (1 -+ 0.4) m^3.
    let trace = out
        .traces
        .iter()
        .find(|t| t.controller == "cs3")
        .expect("trace");
    for run in &trace.runs {
        assert!(
            (1.79 - 1e-9..=2.59 + 1e-9).contains(&run.x[0][0]),
            "{}",
            run.x[0][0]
        );
        assert!((run.x[100][0] - 1.19).abs() < 0.15, "{}", run.x[100][0]);
        assert!(run.x.iter().all(|x| x[0] >= 0.9 - 1e-7));
    }
}

#[test]
fn set_point_changes_are_tracked_by_the_online_mpc_on_the_tank() {
    // Figure 8: set-points 1.5, 1.7 and 2.2 m^3 from intervals 0, 30 and 60.
    let (_, out) = common::simulate_shipped("models/cs3.aro", "figure8");
    let mpc = out
        .traces
        .iter()
        .find(|t| t.controller == "cs3_online")
        .expect("trace");
    let x = &mpc.runs[0].x;
    // Offset-free up to the plant-model mismatch: close to each set-point before the next change.
    for (k, r) in [(29, 1.5), (59, 1.7)] {
        assert!(
            (x[k][0] - r).abs() < 0.05,
            "interval {k}: {} against {r}",
            x[k][0]
        );
        assert!((mpc.reference[k][0] - r).abs() < 1e-12);
    }
    let aro = out
        .rows
        .iter()
        .find(|r| r.controller == "cs3")
        .expect("row");
    assert!(aro.failure.is_none() && aro.runs_with_violation == 0);
    // The counterpart is solved again at each change as well as every M = 25 intervals.
    let trace = out
        .traces
        .iter()
        .find(|t| t.controller == "cs3")
        .expect("trace");
    assert_eq!(trace.runs[0].solves, 6, "blocks 0, 25, 30, 55, 60, 85");
}

#[test]
fn case_study_1_random_scenario_never_violates_a_bound_with_the_shipped_runs() {
    // The shipped `random_20` scenario (20 seeded runs of 100 intervals, random initial states)
    // through `simulate`, at M = P = 20 to keep the test short (five blocks per run).
    let m = cs1(20);
    let mut sim = m
        .simulations
        .iter()
        .find(|s| s.name == "table2")
        .expect("table2")
        .clone();
    sim.scenarios = vec![m.find("random_20").expect("scenario random_20")];
    let out = aro::control::simulate::simulate(&m, &sim, &|| {}).expect("simulates");
    let aro = out
        .rows
        .iter()
        .find(|r| r.controller == "cs1")
        .expect("aro row");
    assert!(aro.failure.is_none(), "{:?}", aro.failure);
    // Five blocks per run; every run's first block is one counterpart, solved once.
    assert_eq!((aro.runs, aro.offline_solves), (20, 100));
    assert!(aro.reused_counterparts >= 19, "{}", aro.reused_counterparts);
    assert_eq!(aro.factors_outside_set, 0);
    assert_eq!(aro.runs_with_violation, 0, "{}", aro.largest_violation);
    // The runs start from different initial states in the initial-state set.
    let trace = out
        .traces
        .iter()
        .find(|t| t.controller == "cs1")
        .expect("trace");
    let starts: std::collections::BTreeSet<u64> =
        trace.runs.iter().map(|r| r.x[0][0].to_bits()).collect();
    assert_eq!(starts.len(), 20);
    assert!(trace
        .runs
        .iter()
        .all(|r| r.x[0].iter().all(|v| (0.95..=1.05).contains(v))));
}

#[test]
fn derived_linearisation_equals_the_thesis_model_of_case_study_3() {
    // Eq. (18) as the thesis writes it (`tank_linear`) against `linearize(tank, ...)`.
    let (m, _, errors) = common::check_file(Path::new("models/cs3.aro"));
    assert!(errors.is_empty());
    let by = |n: &str| m.systems.iter().find(|s| s.name == n).expect(n);
    let (given, derived) = (by("tank_linear"), by("tank_derived"));
    for (g, d) in [
        (&given.a, &derived.a),
        (&given.b, &derived.b),
        (&given.d, &derived.d),
    ] {
        assert_eq!((g.rows, g.cols), (d.rows, d.cols));
        for (x, y) in g.data.iter().zip(&d.data) {
            assert!((x - y).abs() <= 1e-12 * x.abs().max(1.0), "{x} against {y}");
        }
    }
    let close = |a: &[f64], b: &[f64]| {
        a.iter()
            .zip(b)
            .all(|(x, y)| x == y || (x - y).abs() <= 1e-12 * x.abs().max(1e-3))
    };
    assert!(close(
        &given.state_bounds.lower,
        &derived.state_bounds.lower
    ));
    assert!(close(
        &given.input_bounds.lower,
        &derived.input_bounds.lower
    ));
    assert!(close(
        &given.input_bounds.upper,
        &derived.input_bounds.upper
    ));
    assert_eq!(given.sample_time, derived.sample_time);
}

#[test]
fn linearize_matches_central_differences_of_a_nonlinear_plant() {
    let text = "const tau = 10 s\n\
                plant p {\n\
                  state a = 1\n\
                  state b = 2\n\
                  input u\n\
                  disturbance w\n\
                  der(a) = (-a * a + u * b) / tau\n\
                  der(b) = (sqrt(b) * a - exp(-b) + w / (1 + a^2)) / tau\n\
                }\n\
                system lin = linearize(p, state: [1.5, 2.5], input: [0.3], disturbance: [0.1], sample_time: 2 s)\n";
    let (m, sources, errors) = common::check_text(Path::new("lin.aro"), text);
    assert!(
        errors.is_empty(),
        "{}",
        aro::diagnostics::render(&sources, &errors, false)
    );
    let aro::ir::PlantKind::Ode(plant) = &m.plants[0].plant else {
        panic!("an ODE plant")
    };
    let sys = &m.systems[0];
    let point = [1.5, 2.5, 0.3, 0.1];
    let f = |slots: &[f64], i: usize| {
        let mut s = slots.to_vec();
        s.extend(plant.params.iter().map(|p| p.1));
        aro::control::ode::eval(&plant.derivatives[i], &s)
    };
    let dt = 2.0;
    for i in 0..2 {
        for (j, (mat, col)) in [(&sys.a, 0), (&sys.a, 1), (&sys.b, 0), (&sys.d, 0)]
            .into_iter()
            .enumerate()
        {
            let h = 1e-6;
            let (mut up, mut down) = (point, point);
            up[j] += h;
            down[j] -= h;
            let fd = (f(&up, i) - f(&down, i)) / (2.0 * h);
            let expect = f64::from(u8::from(j < 2 && i == j)) + dt * fd;
            let got = mat.get(i, col);
            assert!(
                (got - expect).abs() < 1e-8,
                "row {i}, slot {j}: {got} against {expect}"
            );
        }
    }
}

/// Runs that meet a counterpart again take its laws from the cache, and the results are those
/// of solving every counterpart: case study 1 at M = 10 (five random runs of 20 intervals, so
/// every run starts with the same block), twice with one cache, against no cache.
#[test]
fn reused_counterparts_give_the_results_of_solving_each_one() {
    use aro::control::closed_loop::LawCache;
    use aro::control::simulate::{simulate_with, Row};
    let text = std::fs::read_to_string("models/cs1.aro").expect("model")
        + "scenario five = random(count: 5, seed: 3)\n\
           simulation short = closed_loop(controllers: [cs1_a10, cs1_a10_m10], plant: cs1_plant, steps: 20, scenarios: [five, nominal_disturbance])\n";
    let (m, sources, errors) = common::check_text(Path::new("models/cs1.aro"), &text);
    assert!(
        errors.is_empty(),
        "{}",
        aro::diagnostics::render(&sources, &errors, false)
    );
    let sim = m
        .simulations
        .iter()
        .find(|s| s.name == "short")
        .expect("simulation");
    let plain = |o: &aro::control::simulate::Outcome| -> Vec<Row> {
        o.rows
            .iter()
            .map(|r| Row {
                offline_seconds: 0.0,
                online_seconds: 0.0,
                reused_counterparts: 0,
                ..r.clone()
            })
            .collect()
    };
    let base = simulate_with(&m, sim, &|| {}, &LawCache::disabled(), false).expect("runs");
    let cache = LawCache::default();
    let first = simulate_with(&m, sim, &|| {}, &cache, true).expect("runs");
    assert_eq!(plain(&base), plain(&first));
    for (a, b) in base.traces.iter().zip(&first.traces) {
        for (ra, rb) in a.runs.iter().zip(&b.runs) {
            assert_eq!(ra.x, rb.x, "identical trajectories");
            assert_eq!(ra.u, rb.u);
        }
    }
    // Two controllers equal but for their names, 6 runs each, two blocks per run: the first
    // block is one counterpart for the 10 random runs and another for the 2 nominal ones
    // (their factors vanish, so they take laws without the tie-break), and the second blocks
    // of the second controller are those of the first.
    let reused = cache.reused();
    assert!(reused >= 9 + 1 + 6, "{reused} reused");
    // A second pass solves nothing, and reports the times of the solves it reused.
    let again = simulate_with(&m, sim, &|| {}, &cache, true).expect("runs");
    assert_eq!(plain(&base), plain(&again));
    for (r, f) in again.rows.iter().zip(&first.rows) {
        assert_eq!(r.reused_counterparts, r.offline_solves);
        assert_eq!(r.offline_seconds, f.offline_seconds);
    }
}

/// Results in the declared units: case study 3's Figure 8 run gives its trajectories with the
/// tank's states and inputs in SI and in their declared units (F_c in m^3/h), and the figure
/// labels F_c in m^3/h.
#[test]
fn trajectories_are_given_in_declared_units() {
    let (m, sources, errors) = common::check_file(Path::new("models/cs3.aro"));
    assert!(
        errors.is_empty(),
        "{}",
        aro::diagnostics::render(&sources, &errors, false)
    );
    let sim = m
        .simulations
        .iter()
        .find(|s| s.name == "figure8")
        .expect("figure8");
    let cache = aro::control::closed_loop::LawCache::default();
    let r = aro::driver::simulate(
        &m,
        sim,
        &|| {},
        true,
        aro::driver::DEFAULT_MEMORY_LIMIT,
        &cache,
    )
    .expect("simulates");
    let json = r
        .artefacts
        .iter()
        .find(|a| a.name == "figure8.trajectories.json")
        .expect("trajectories");
    let v: serde_json::Value = serde_json::from_str(&json.text).expect("JSON");
    assert_eq!(v["inputs"][0]["unit"], "m^3/h");
    assert_eq!(v["states"][0]["unit"], "m^3");
    let run = &v["traces"][0]["runs"][0];
    let (u, ud) = (
        run["u"].as_array().expect("u"),
        run["u_declared"].as_array().expect("u"),
    );
    assert!(!u.is_empty());
    for (a, b) in u.iter().zip(ud) {
        let (a, b) = (a[0].as_f64().expect("SI"), b[0].as_f64().expect("declared"));
        assert!(
            (b - a * 3600.0).abs() <= 1e-9 * b.abs().max(1.0),
            "{a} m^3/s is {b} m^3/h"
        );
    }
    let svg = r
        .artefacts
        .iter()
        .find(|a| a.name.ends_with(".svg"))
        .expect("figure");
    assert!(
        svg.text.contains("F_c (m^3/h)"),
        "the input axis is in m^3/h"
    );
}

/// The largest violation is reported for its signal in the unit the signal was declared in:
/// case study 3's set-point changes drive F_c to about 1.49 m^3/h, over a plant bound narrowed
/// to 1.2 m^3/h.
#[test]
fn the_largest_violation_is_shown_in_its_signals_unit() {
    let text = std::fs::read_to_string("models/cs3.aro").expect("model");
    let narrowed = text.replace(
        "0.4925 m^3/h <= F_c <= 1.4925 m^3/h      // eq. (17c)",
        "0.4925 m^3/h <= F_c <= 1.2 m^3/h",
    );
    assert_ne!(narrowed, text);
    let (m, sources, errors) = common::check_text(Path::new("models/cs3.aro"), &narrowed);
    assert!(
        errors.is_empty(),
        "{}",
        aro::diagnostics::render(&sources, &errors, false)
    );
    let sim = m
        .simulations
        .iter()
        .find(|s| s.name == "figure8")
        .expect("simulation");
    let out = aro::control::simulate::simulate(&m, sim, &|| {}).expect("simulates");
    let row = out
        .rows
        .iter()
        .find(|r| r.controller == "cs3_online")
        .expect("row");
    let v = row.largest_violation_in.as_ref().expect("a violation");
    assert_eq!((v.signal.as_str(), v.unit.as_str()), ("F_c", "m^3/h"));
    // The same violation in SI (m^3/s) and in m^3/h, and what the trajectory shows.
    assert!((v.value * (1.0 / 3600.0) - row.largest_violation).abs() < 1e-15);
    let trace = out
        .traces
        .iter()
        .find(|t| t.controller == "cs3_online")
        .expect("trace");
    let peak = trace.runs[0]
        .u
        .iter()
        .map(|u| u[0] * 3600.0)
        .fold(f64::NEG_INFINITY, f64::max);
    assert!(
        v.value > 0.2 && (v.value - (peak - 1.2)).abs() < 1e-9,
        "{} against {peak}",
        v.value
    );
    let md = aro::control::simulate::markdown(&out.rows);
    assert!(md.contains(&format!("{:.2e} m^3/h (F_c)", v.value)), "{md}");
}

/// A horizon sweep settles the horizons past the first infeasible one by its proof, with the
/// same rows as solving every counterpart.
#[test]
fn a_sweep_settles_longer_horizons_by_proof() {
    // Under the nominal disturbance the runs' factors vanish and their laws skip the
    // tie-break; under the upper one they keep it; with both, the sweep chains both kinds.
    for (scenario, proven) in [
        ("nominal_disturbance", 4),
        ("upper_disturbance", 4),
        ("[nominal_disturbance, upper_disturbance]", 8),
    ] {
        sweep_settles_by_proof(scenario, proven);
    }
}

fn sweep_settles_by_proof(scenario: &str, proven: usize) {
    let text = std::fs::read_to_string("models/cs1.aro").expect("model");
    let start = text.find("simulation table2").expect("table2");
    let end = text.find("// Figure 3: PM").expect("figure 3");
    let small = format!(
        "{}{}\nsimulation sweep = horizon_sweep(controllers: [cs1_a30], plant: cs1_plant, steps: 30, scenario: {scenario}, horizons: 9..20)\n",
        &text[..start],
        &text[end..text.find("simulation figure3").expect("figure3")]
    );
    let (m, sources, errors) = common::check_text(Path::new("models/cs1.aro"), &small);
    assert!(
        errors.is_empty(),
        "{}",
        aro::diagnostics::render(&sources, &errors, false)
    );
    let sim = m
        .simulations
        .iter()
        .find(|s| s.name == "sweep")
        .expect("sweep");
    let strip = |o: &aro::control::simulate::Outcome| -> Vec<String> {
        o.rows
            .iter()
            .map(|r| {
                // The first line: which proof shows an infeasibility may differ.
                let failure = r
                    .failure
                    .as_ref()
                    .map(|f| f.to_string().lines().next().unwrap_or_default().to_string());
                format!(
                    "{} {:?} {failure:?} {} {:?}",
                    r.scenario, r.horizon, r.pm, r.largest_violation_in
                )
            })
            .collect()
    };
    let cache = aro::control::closed_loop::LawCache::default();
    let fast = aro::control::simulate::simulate_cached(&m, sim, &|| {}, &cache).expect("simulates");
    let slow = aro::control::simulate::simulate_with(
        &m,
        sim,
        &|| {},
        &aro::control::closed_loop::LawCache::disabled(),
        false,
    )
    .expect("simulates");
    assert_eq!(strip(&fast), strip(&slow), "{scenario}");
    let skipped = |name: &str| {
        fast.rows
            .iter()
            .filter(|r| r.scenario == name && r.failure.is_none())
            .all(|r| r.runs_without_tie_break == usize::from(name == "nominal_disturbance"))
    };
    assert!(skipped("nominal_disturbance") && skipped("upper_disturbance"));
    // Nominal: later blocks fail from M = 11 on. Either way the first block fails from M = 16
    // on: 16 is solved, 17 to 20 are settled by its proof.
    let failed = |name: &str| -> Vec<usize> {
        fast.rows
            .iter()
            .filter(|r| r.scenario == name && r.failure.is_some())
            .filter_map(|r| r.horizon)
            .collect()
    };
    if scenario.contains("nominal") {
        assert_eq!(failed("nominal_disturbance"), (11..=20).collect::<Vec<_>>());
    }
    if scenario.contains("upper") {
        assert!(failed("upper_disturbance").ends_with(&[16, 17, 18, 19, 20]));
    }
    assert_eq!(cache.proven(), proven, "{scenario}");
    for r in fast
        .rows
        .iter()
        .filter(|r| r.horizon.is_some_and(|h| h > 16))
    {
        assert!(
            matches!(
                r.failure,
                Some(aro::control::ControlError::Infeasible {
                    shown_by: Some((16, 16)),
                    ..
                })
            ),
            "{scenario}: {:?}",
            r.failure.as_ref().map(ToString::to_string)
        );
    }
}

/// A controller named twice in a sweep gives its rows twice, as the serial evaluation does.
#[test]
fn a_sweep_gives_one_row_per_point() {
    let text = std::fs::read_to_string("models/cs1.aro").expect("model");
    let start = text.find("simulation table2").expect("table2");
    let small = format!(
        "{}\nsimulation sweep = horizon_sweep(controllers: [cs1_online, cs1, cs1_online, cs1], plant: cs1_plant, steps: 10, scenario: nominal_disturbance, horizons: 2..4)\n",
        &text[..start]
    );
    let (m, sources, errors) = common::check_text(Path::new("models/cs1.aro"), &small);
    assert!(
        errors.is_empty(),
        "{}",
        aro::diagnostics::render(&sources, &errors, false)
    );
    let sim = &m.simulations[0];
    let cache = aro::control::closed_loop::LawCache::default();
    let fast = aro::control::simulate::simulate_cached(&m, sim, &|| {}, &cache).expect("simulates");
    let slow = aro::control::simulate::simulate_with(
        &m,
        sim,
        &|| {},
        &aro::control::closed_loop::LawCache::disabled(),
        false,
    )
    .expect("simulates");
    let key = |o: &aro::control::simulate::Outcome| -> Vec<String> {
        o.rows
            .iter()
            .map(|r| format!("{} {:?} {}", r.controller, r.horizon, r.pm))
            .collect()
    };
    assert_eq!(fast.rows.len(), 12);
    assert_eq!(key(&fast), key(&slow));
}
