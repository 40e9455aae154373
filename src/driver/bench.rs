//! `aro bench`: parse, lower and solve one aro-MPC controller at several control horizons, or
//! generated systems of growing size, and report medians.

use super::{FileSystem, Settings};
use crate::conic::ProgramSize;
use crate::error::{codes, Error};
use crate::ir;
use std::path::{Path, PathBuf};

/// A stable n-state system with n inputs and a factor per state, as model text, with an
/// aro-MPC controller of control horizon `m`.
pub fn generated_model(n: usize, m: usize) -> String {
    let mat = |f: &dyn Fn(usize, usize) -> f64| {
        (0..n)
            .map(|i| {
                (0..n)
                    .map(|j| format!("{}", f(i, j)))
                    .collect::<Vec<_>>()
                    .join(", ")
            })
            .collect::<Vec<_>>()
            .join("; ")
    };
    let a = mat(&|i, j| {
        if i == j {
            0.8
        } else if j == i + 1 {
            0.1
        } else if i == j + 1 {
            -0.05
        } else {
            0.0
        }
    });
    let b = mat(&|i, j| {
        if i == j {
            0.5
        } else if j == i + 1 {
            0.05
        } else {
            0.0
        }
    });
    format!(
        "system g {{\n  state x[{n}]\n  input u[{n}]\n  A = [{a}]\n  B = [{b}]\n  D = eye({n})\n  -0.5 <= x <= 10\n  -1.5 <= u <= 1.5\n}}\n\
         uncertainty s = bounded_factor(factors: {n}, beta: 1, phi0: eye({n}), phi1: eye({n}), initial: ones({n}) +- 0.05, error: +- 0.05)\n\
         controller c = aro_mpc(g, s, control_horizon: {m}, q: ones({n}), w: 0.1 * ones({n}), r: zeros({n}))\n"
    )
}

/// What to time: a model text, and the control horizon to impose on its controller (M = P).
pub struct Point {
    pub label: String,
    pub path: PathBuf,
    pub text: String,
    pub horizon: Option<usize>,
}

/// The points of `aro bench`: generated systems with `states` states at the first horizon, or
/// the model `text` at every horizon.
pub fn points(file: Option<(&Path, &str)>, horizons: &[usize], states: &[usize]) -> Vec<Point> {
    if !states.is_empty() {
        let m = horizons.first().copied().unwrap_or(10);
        return states
            .iter()
            .map(|&n| Point {
                label: format!("{n} states, M = {m}"),
                path: PathBuf::from("generated.aro"),
                text: generated_model(n, m),
                horizon: None,
            })
            .collect();
    }
    let Some((path, text)) = file else {
        return vec![];
    };
    horizons
        .iter()
        .map(|&m| Point {
            label: format!("M = {m}"),
            path: path.to_path_buf(),
            text: text.to_string(),
            horizon: Some(m),
        })
        .collect()
}

/// One point's measurements.
pub struct Row {
    pub label: String,
    pub size: ProgramSize,
    /// Nonzeros of the whole counterpart's KKT factor and seconds of one factorisation.
    pub nnz_l: usize,
    pub factor_seconds: f64,
    /// Interior-point iterations of the first solve and of the tie-break (deterministic).
    pub iterations: (u32, u32),
    pub median_seconds: f64,
}

/// Why a point could not be timed: diagnostics of its model (with their sources) or a message.
pub enum BenchError {
    Check(Box<super::Checked>),
    Other(Box<Error>),
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    let n = v.len();
    if n == 0 {
        return f64::NAN;
    }
    if n % 2 == 1 {
        v[n / 2]
    } else {
        (v[n / 2 - 1] + v[n / 2]) / 2.0
    }
}

/// Parses, checks, lowers and solves the point's controller `repeat` times (the one named, or
/// the first aro-MPC controller); the median of the whole pipeline's wall time.
pub fn time_point(
    p: &Point,
    controller: Option<&str>,
    repeat: usize,
    stdlib: &Path,
    fs: &dyn FileSystem,
    settings: &Settings,
) -> Result<Row, BenchError> {
    let other = |msg: String| {
        BenchError::Other(Box::new(Error::new(codes::BENCH, msg, Default::default())))
    };
    let mut times = Vec::new();
    let mut size = None;
    let mut last = None;
    let mut iterations = (0, 0);
    for _ in 0..repeat.max(1) {
        let t0 = std::time::Instant::now();
        let checked = super::check(&[(p.path.clone(), p.text.clone())], stdlib, fs);
        if !checked.ok() {
            return Err(BenchError::Check(Box::new(checked)));
        }
        let model = checked.model;
        let Some(name) = controller.map(str::to_string).or_else(|| {
            model
                .controllers
                .iter()
                .find(|c| c.kind == ir::ControllerKind::AroMpc)
                .map(|c| c.name.clone())
        }) else {
            return Err(other(format!(
                "{} declares no aro-MPC controller",
                p.path.display()
            )));
        };
        let Some(mut c) = model
            .controllers
            .iter()
            .find(|c| c.name == name && c.kind == ir::ControllerKind::AroMpc)
            .cloned()
        else {
            return Err(other(format!(
                "no aro-MPC controller `{name}` in {}",
                p.path.display()
            )));
        };
        if let Some(m) = p.horizon {
            c.control_horizon = m;
            c.prediction_horizon = m;
        }
        let a = crate::control::aro_controller(&model, &c, settings.formulation).map_err(other)?;
        match a.solve(settings.dualisation) {
            Ok((_, _, r)) => {
                iterations = (
                    r.iterations,
                    r.tie_break.as_ref().map_or(0, |t| t.iterations),
                );
                size = Some(r.size);
                last = Some(a);
            }
            Err(e) => return Err(other(e.to_string())),
        }
        times.push(t0.elapsed().as_secs_f64());
    }
    // The KKT system of the whole counterpart: the factor's size and one factorisation.
    let (nnz_l, factor_seconds) = last.map_or((0, 0.0), |a| {
        let cp = a.program.lower(settings.dualisation);
        let (_, _, l, t) = crate::conic::kkt_fill(&cp);
        (l, t)
    });
    Ok(Row {
        label: p.label.clone(),
        size: size.unwrap_or_default(),
        nnz_l,
        factor_seconds,
        iterations,
        median_seconds: median(times),
    })
}
