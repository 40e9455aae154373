//! Explicit laws in closed loop against a linear plant (thesis Table 1).

mod common;

use aro::control::aro_mpc::AroMpc;
use aro::control::closed_loop::{performance, run_aro, LinearPlant};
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
    let (laws, _, report) = a.solve(Dualisation::Compact).expect("solves");
    let plant = LinearPlant {
        a: sys.a.clone(),
        b: sys.b.clone(),
        d: sys.d.clone(),
    };
    let tr = run_aro(
        sys,
        ctl,
        bf,
        &plant,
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
}

#[test]
fn random_disturbances_never_violate_bounds_while_factors_stay_in_their_sets() {
    let m = cs1(10);
    let (sys, ctl) = (&m.systems[0], &m.controllers[0]);
    let SetKind::BoundedFactor(bf) = &m.uncertainty_sets[0].set else {
        panic!()
    };
    // Eq. (13): the plant's own disturbance matrix and bounds.
    let plant = LinearPlant {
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
        let tr = run_aro(sys, ctl, bf, &plant, &x0, &dist, 40, Dualisation::Compact).expect("runs");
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
