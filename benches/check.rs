//! Front-end speed on a generated 10,000-line model: parse alone (the baseline) and
//! parse + import resolution + checking. Run with `cargo bench --bench check`.

use aro::driver::FileSystem;
use criterion::{criterion_group, criterion_main, Criterion};
use std::path::Path;

struct NoFs;

impl FileSystem for NoFs {
    fn read(&self, _: &Path) -> Option<String> {
        None
    }
}

/// A model of `n` blocks of ten lines: constants with units, a system, a set and a controller.
fn generate(n: usize) -> String {
    let mut s = String::new();
    for i in 0..n {
        s.push_str(&format!(
            "const gain{i} = {} kJ/(kg K) * 2 kg/h\n\
             system sys{i} {{\n\
             \x20 state x[2]; input u[1]\n\
             \x20 A = [0.7326, -0.0861; 0.1722, 0.9909]\n\
             \x20 B = [0.0609; 0.0064]\n\
             \x20 x >= -0.5; -10 <= u <= 10\n\
             }}\n\
             uncertainty set{i} = bounded_factor(factors: 2, beta: 1, phi0: eye(2), phi1: eye(2),\n\
             \x20                                 initial: [1; 1] +- 0.05, error: +- 0.05)\n\
             controller c{i} = aro_mpc(sys{i}, set{i}, control_horizon: 50, q: [1, 1], w: [1], r: [0; 0])\n",
            1.0 + i as f64 / 1000.0
        ));
    }
    s
}

fn bench(c: &mut Criterion) {
    let src = generate(1000);
    let lines = src.lines().count();
    assert!(lines >= 10_000, "generated {lines} lines");
    let check = || {
        let checked = aro::driver::check(
            &[("gen.aro".into(), src.clone())],
            Path::new("stdlib"),
            &NoFs,
        );
        assert!(checked.ok(), "the generated model checks clean");
        checked.model
    };
    let m = check();
    println!(
        "generated model: {lines} lines, {} systems, {} controllers",
        m.systems.len(),
        m.controllers.len()
    );
    let mut g = c.benchmark_group(format!("front end, {lines} lines"));
    g.sample_size(20);
    g.bench_function("parse (baseline)", |b| {
        b.iter(|| aro::syntax::parse(0, &src).expect("parses"))
    });
    g.bench_function("parse + check", |b| b.iter(check));
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
