//! `aro export`: the generated C99 compiles with the system C compiler under `-std=c99
//! -pedantic -Werror`, links without libm or any other library, and runs the closed loop of
//! `control::closed_loop` to 1e-12: over two blocks with the model error at zero, and over the
//! first block from a random initial state under random disturbances.

mod common;

use aro::control::closed_loop::{run_aro, LinearPlant, Plant};
use aro::control::simulate::Uniform;
use aro::ir::{Matrix, SetKind};
use aro::robust::Dualisation;
use std::path::Path;
use std::process::Command;

const MODEL: &str = "system tank2 {\n  state x[2]\n  input u[1]\n  A = [0.7326, -0.0861; 0.1722, 0.9909]\n  B = [0.0609; 0.0064]\n  D = eye(2)\n  x >= -0.5\n  -10 <= u <= 10\n}\n\
uncertainty s = bounded_factor(factors: 2, beta: 1, phi0: eye(2), phi1: eye(2), initial: [1; 1] +- 0.05, error: +- 0.05)\n\
controller c = aro_mpc(tank2, s, control_horizon: 8, q: [1, 1], w: [1], r: [0; 0])\n";

fn c_array(v: &[f64]) -> String {
    let items: Vec<String> = v.iter().map(|x| format!("{x:?}")).collect();
    format!("{{{}}}", items.join(", "))
}

/// Compiles the exported controller with a closed loop around the plant `d_plant` from `x0`
/// under `dist`, runs it, and gives the inputs and states it prints.
fn run_c(
    dir: &Path,
    x0: &[f64],
    dist: &[Vec<f64>],
    d_plant: &Matrix,
) -> (Vec<Vec<f64>>, Vec<Vec<f64>>) {
    let m = common::check_text(Path::new("ctl.aro"), MODEL).0;
    let sys = &m.systems[0];
    let steps = dist.len();
    let flat: Vec<f64> = dist.iter().flatten().copied().collect();
    let main = format!(
        "#include <stdio.h>\n#include \"ctl.h\"\n\
         static const double A[4] = {a};\nstatic const double B[2] = {b};\nstatic const double D[4] = {d};\n\
         static const double X0[2] = {x0};\nstatic const double DIST[{n}] = {dist};\n\
         int main(void) {{\n  aro_c_state s; double x[2], xn[2], u[1]; int k, r;\n  aro_c_init(&s);\n  x[0] = X0[0]; x[1] = X0[1];\n\
           for (k = 0; k < {steps}; k++) {{\n    aro_c_step(&s, x, u);\n\
             for (r = 0; r < 2; r++)\n      xn[r] = A[2 * r] * x[0] + A[2 * r + 1] * x[1] + B[r] * u[0] + D[2 * r] * DIST[2 * k] + D[2 * r + 1] * DIST[2 * k + 1];\n\
             x[0] = xn[0]; x[1] = xn[1];\n    printf(\"%.17g %.17g %.17g\\n\", u[0], x[0], x[1]);\n  }}\n  return 0;\n}}\n",
        a = c_array(&sys.a.data),
        b = c_array(&sys.b.data),
        d = c_array(&d_plant.data),
        x0 = c_array(x0),
        n = flat.len().max(1),
        dist = c_array(if flat.is_empty() { &[0.0] } else { &flat }),
    );
    std::fs::write(dir.join("main.c"), main).expect("harness written");
    let exe = dir.join("loop");
    let cc = Command::new("cc")
        .args([
            "-std=c99",
            "-pedantic",
            "-Wall",
            "-Wextra",
            "-Werror",
            "-nostdlib",
            "-c",
        ])
        .arg(dir.join("ctl.c"))
        .arg("-o")
        .arg(dir.join("ctl.o"))
        .output()
        .expect("the system C compiler runs");
    assert!(
        cc.status.success(),
        "{}",
        String::from_utf8_lossy(&cc.stderr)
    );
    // The controller needs no library: not even libc's symbols.
    let nm = Command::new("nm")
        .arg(dir.join("ctl.o"))
        .output()
        .expect("nm runs");
    let undefined: Vec<String> = String::from_utf8_lossy(&nm.stdout)
        .lines()
        .filter(|l| l.trim_start().starts_with("U "))
        .map(str::to_string)
        .collect();
    assert!(undefined.is_empty(), "the controller calls {undefined:?}");
    let link = Command::new("cc")
        .args(["-std=c99", "-O2"])
        .arg(dir.join("main.c"))
        .arg(dir.join("ctl.o"))
        .arg("-o")
        .arg(&exe)
        .output()
        .expect("links");
    assert!(
        link.status.success(),
        "{}",
        String::from_utf8_lossy(&link.stderr)
    );
    let out = Command::new(&exe).output().expect("the closed loop runs");
    let mut us = Vec::new();
    let mut xs = Vec::new();
    for line in String::from_utf8_lossy(&out.stdout).lines() {
        let v: Vec<f64> = line
            .split(' ')
            .map(|t| t.parse().expect("a number"))
            .collect();
        us.push(vec![v[0]]);
        xs.push(vec![v[1], v[2]]);
    }
    (us, xs)
}

/// The plant of the closed loop, not saying that it follows the model: the exported laws are
/// the tie-break's, and a run without disturbance on a plant that says so would take laws
/// solved without it (intercepts equal to the solver's tolerance, other slopes).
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

fn close(what: &str, c: &[Vec<f64>], rust: &[Vec<f64>]) {
    assert_eq!(c.len(), rust.len(), "{what}: lengths");
    for (k, (a, b)) in c.iter().zip(rust).enumerate() {
        for (x, y) in a.iter().zip(b) {
            assert!(
                (x - y).abs() <= 1e-12,
                "{what} at interval {k}: C {x}, Rust {y}"
            );
        }
    }
}

#[test]
fn exported_c_runs_the_closed_loop_of_the_explicit_laws() {
    let (m, sources, errors) = common::check_text(Path::new("ctl.aro"), MODEL);
    assert!(
        errors.is_empty(),
        "{}",
        aro::diagnostics::render(&sources, &errors, false)
    );
    let dir = std::env::temp_dir().join(format!("aro-export-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    let files = aro::driver::export_c(&m, "ctl", "ctl.aro", 2, &aro::driver::Settings::default())
        .expect("exports");
    for a in &files {
        assert!(!a.text.contains("malloc") && !a.text.contains("math.h"));
        std::fs::write(dir.join(&a.name), &a.text).expect("written");
    }
    // The same text again: deterministic.
    let again = aro::driver::export_c(&m, "ctl", "ctl.aro", 2, &aro::driver::Settings::default())
        .expect("exports");
    assert!(files.iter().zip(&again).all(|(a, b)| a.text == b.text));
    let sys = &m.systems[0];
    let ctl = &m.controllers[0];
    let SetKind::BoundedFactor(bf) = &m.uncertainty_sets[0].set else {
        panic!("a bounded-factor set")
    };
    let d_plant = Matrix {
        rows: 2,
        cols: 2,
        data: vec![0.1, 0.0, 0.0, 0.07],
    };
    let rust = |x0: &[f64], dist: &[Vec<f64>]| {
        let mut plant = Opaque(LinearPlant {
            a: sys.a.clone(),
            b: sys.b.clone(),
            d: d_plant.clone(),
        });
        run_aro(
            sys,
            ctl,
            bf,
            &mut plant,
            x0,
            dist,
            dist.len(),
            Dualisation::Compact,
        )
        .expect("closed loop")
    };
    // Two blocks of 8 intervals from the nominal state without disturbance.
    let dist = vec![vec![0.0, 0.0]; 16];
    let (cu, cx) = run_c(&dir, &bf.x_nominal, &dist, &d_plant);
    let tr = rust(&bf.x_nominal, &dist);
    close("nominal input", &cu, &tr.u);
    close("nominal state", &cx, &tr.x[1..]);
    // The first block from a random initial state in the set, under random disturbances.
    let mut rng = Uniform::new(11);
    for _ in 0..3 {
        let x0: Vec<f64> = bf
            .x_lower
            .iter()
            .zip(&bf.x_upper)
            .map(|(l, u)| l + (u - l) * rng.sample())
            .collect();
        let dist: Vec<Vec<f64>> = (0..8)
            .map(|_| (0..2).map(|_| -0.11 + 0.22 * rng.sample()).collect())
            .collect();
        let (cu, cx) = run_c(&dir, &x0, &dist, &d_plant);
        let tr = rust(&x0, &dist);
        close("random input", &cu, &tr.u);
        close("random state", &cx, &tr.x[1..]);
    }
}
