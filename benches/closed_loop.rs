//! Online cost of the explicit controller against online MPC on case study 1 (M = 50): one law
//! step at the last (largest) interval of a block, and a whole 100-interval closed loop with the
//! laws of both blocks solved beforehand, against the same loop with a QP solved at every
//! interval. Run with `cargo bench --bench closed_loop`.

use aro::control::aro_mpc::AroMpc;
use aro::control::closed_loop::{LinearPlant, OnlineLaws, Plant};
use aro::control::laws::ControlLaws;
use aro::control::online_mpc::OnlineMpc;
use aro::control::simulate::Uniform;
use aro::ir::{Matrix, Model, SetKind};
use aro::robust::Dualisation;
use criterion::{black_box, criterion_group, criterion_main, Criterion};
use std::path::Path;

fn model() -> Model {
    let checked = aro::driver::check_file(
        Path::new("models/cs1.aro"),
        Path::new("stdlib"),
        &aro::driver::RealFs,
    )
    .expect("models/cs1.aro");
    assert!(checked.ok());
    checked.model
}

fn bench(c: &mut Criterion) {
    let m = model();
    let sys = m.systems.iter().find(|s| s.name == "tank2").expect("tank2");
    let ctl = m.controllers.iter().find(|c| c.name == "cs1").expect("cs1");
    let online_ctl = m
        .controllers
        .iter()
        .find(|c| c.name == "cs1_online")
        .expect("cs1_online");
    let bf = match &m
        .uncertainty_sets
        .iter()
        .find(|s| s.name == "alpha05")
        .expect("set")
        .set
    {
        SetKind::BoundedFactor(bf) => (**bf).clone(),
        _ => panic!("a bounded-factor set"),
    };
    let dphi1 = sys.d.matmul(&bf.phi1);
    let mut plant = LinearPlant {
        a: sys.a.clone(),
        b: sys.b.clone(),
        d: Matrix {
            rows: 2,
            cols: 2,
            data: vec![0.1, 0.0, 0.0, 0.07],
        },
    };
    // One seeded disturbance sequence and the laws of both 50-interval blocks along it.
    let mut rng = Uniform::new(7);
    let dist: Vec<Vec<f64>> = (0..100)
        .map(|_| (0..2).map(|_| -0.11 + 0.22 * rng.sample()).collect())
        .collect();
    let solve = |x_nom: &[f64]| -> ControlLaws {
        AroMpc::build(sys, ctl, &bf, x_nom)
            .solve(Dualisation::Compact)
            .expect("solves")
            .0
    };
    let first = solve(&bf.x_nominal);
    let mut x = bf.x_nominal.clone();
    let second = {
        let mut o = OnlineLaws::new(&first, &bf.phi0, &dphi1);
        for d in &dist[..50] {
            let u = o.step(&x);
            x = plant.step(&x, &u, d).expect("steps");
        }
        solve(&o.next_nominal())
    };
    let closed_loop = |plant: &mut LinearPlant| {
        let mut x = bf.x_nominal.clone();
        let mut pm = 0.0;
        for (b, laws) in [&first, &second].into_iter().enumerate() {
            let mut o = OnlineLaws::new(laws, &bf.phi0, &dphi1);
            for d in &dist[50 * b..50 * (b + 1)] {
                let u = o.step(&x);
                x = plant.step(&x, &u, d).expect("steps");
                pm += x[0] * x[0] + x[1] * x[1];
            }
        }
        pm
    };
    println!(
        "case study 1, M = P = 50: {} factor stages per block",
        first.control_horizon
    );

    let mut g = c.benchmark_group("case study 1 online (M = 50)");
    // Interval 49 of a block: the largest law, with 50 realised factors.
    let mut o = OnlineLaws::new(&first, &bf.phi0, &dphi1);
    let mut x = bf.x_nominal.clone();
    for d in &dist[..49] {
        let u = o.step(&x);
        x = plant.step(&x, &u, d).expect("steps");
    }
    // Each iteration drops the last factor and realises it again: the step as run online.
    o.step(&x);
    g.bench_function("one law step at interval 49", |b| {
        b.iter(|| {
            o.xi.truncate(49);
            black_box(o.step(black_box(&x)))
        })
    });
    g.bench_function("100-interval closed loop, explicit laws", |b| {
        b.iter(|| black_box(closed_loop(&mut plant)))
    });
    g.sample_size(10);
    g.bench_function("100-interval closed loop, online MPC", |b| {
        b.iter(|| {
            let mut mpc = OnlineMpc::new(sys, online_ctl).expect("builds");
            let mut x = bf.x_nominal.clone();
            for d in &dist {
                let (u, _) = mpc.input(&x);
                x = plant.step(&x, &u, d).expect("steps");
            }
            black_box(x)
        })
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
