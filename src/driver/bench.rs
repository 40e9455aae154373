//! `aro bench`: parse, lower and solve one aro-MPC controller at several control horizons, or
//! generated systems of growing size, and report medians.

use super::{FileSystem, Settings};
use crate::conic::ProgramSize;
use crate::error::{codes, Error};
use crate::ir;
use std::path::{Path, PathBuf};

/// A 30-unit gas train for the flowsheet benchmark: six equilibrium beds with 18 coolers and
/// heaters, and three interacting recycles (from splitters `SA`, `SB`, `SC` back to mixers
/// `MA`, `MB`, `MC`, each loop overlapping the others), with two design specs solved together:
/// the first mixer carries 1.5 times the feed (by `SA.fraction_a`) and bed `R3` leaves at
/// 760 K (by `H5.T_out`). `flow` is the feed in kmol/h; a neighbouring case changes it.
pub fn generated_flowsheet(flow: f64) -> String {
    let heat = |name: &str, from: &str, to: &str, t: f64| {
        format!("  block {name} = Heater(feed: {from}, product: {to}, T_out: {t} K)\n")
    };
    let mut s = String::from("use stdlib::components\nuse stdlib::units\n\nflowsheet train {\n");
    s += &format!(
        "  stream feed = feed(T: 700 K, P: 1.3 bar, molar_flow: {flow} kmol/h, mole_frac: {{SO2: 0.08, O2: 0.13, N2: 0.79}})\n"
    );
    s += "  stream sA0, s1, s2, s3, s4, s5, s6, s7, s8, s9, s10, s11, s12, s13, s14, s15, s16\n";
    s += "  stream s17, s18, s19, s20, s21, s22, s23, product\n";
    s += "  stream rA0, rA1, rA, rB0, rB1, rB, rC0, rC\n";
    s += "  block MA = Mixer(feeds: [feed, rA], product: sA0)\n";
    s += &heat("H1", "sA0", "s1", 700.0);
    s += "  block R1 = EquilibriumBed(feed: s1, product: s2)\n";
    s += &heat("H2", "s2", "s3", 680.0);
    s += "  block MB = Mixer(feeds: [s3, rB], product: s4)\n";
    s += &heat("H3", "s4", "s5", 700.0);
    s += "  block R2 = EquilibriumBed(feed: s5, product: s6)\n";
    s += &heat("H4", "s6", "s7", 690.0);
    s += "  block MC = Mixer(feeds: [s7, rC], product: s8)\n";
    s += &heat("H5", "s8", "s9", 720.0);
    s += "  block R3 = EquilibriumBed(feed: s9, product: s10)\n";
    s += &heat("H6", "s10", "s11", 700.0);
    s += "  block SA = Splitter(feed: s11, a: rA0, b: s12, fraction_a: 0.3)\n";
    s += &heat("H7", "rA0", "rA1", 650.0);
    s += &heat("H8", "rA1", "rA", 700.0);
    s += &heat("H9", "s12", "s13", 690.0);
    s += "  block R4 = EquilibriumBed(feed: s13, product: s14)\n";
    s += &heat("H10", "s14", "s15", 680.0);
    s += "  block SB = Splitter(feed: s15, a: rB0, b: s16, fraction_a: 0.2)\n";
    s += &heat("H11", "rB0", "rB1", 660.0);
    s += &heat("H12", "rB1", "rB", 700.0);
    s += &heat("H13", "s16", "s17", 690.0);
    s += "  block R5 = EquilibriumBed(feed: s17, product: s18)\n";
    s += &heat("H14", "s18", "s19", 680.0);
    s += "  block SC = Splitter(feed: s19, a: rC0, b: s20, fraction_a: 0.15)\n";
    s += &heat("H15", "rC0", "rC", 700.0);
    s += &heat("H16", "s20", "s21", 690.0);
    s += "  block R6 = EquilibriumBed(feed: s21, product: s22)\n";
    s += &heat("H17", "s22", "s23", 600.0);
    s += &heat("H18", "s23", "product", 450.0);
    s += "  spec sA0.molar_flow == 1.5 * feed.molar_flow by varying SA.fraction_a within [0.05, 0.9]\n";
    s += "  spec s10.T == 760 K by varying H5.T_out within [650 K, 780 K]\n";
    s += "  conversion = 1 - product.SO2 / feed.SO2\n}\n";
    s
}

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
        super::size_guard(&model, &c, settings.formulation, settings.memory_limit)
            .map_err(|e| other(e.message))?;
        let a = crate::control::aro_controller(&model, &c, settings.formulation)
            .map_err(|e| other(e.to_string()))?;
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
