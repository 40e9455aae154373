//! Online implementation of explicit aro-MPC laws (thesis Table 1 and section 3.2.3) against a
//! linear plant: at the first interval of a block the factor xi_0 comes from the measured state
//! and eq. (4); at each later interval xi_i comes from the measured state minus the prediction,
//! eq. (5) with D Phi1; the law gives the input; after M intervals the counterpart is solved
//! again around the last prediction.

use super::aro_mpc::{AroError, AroMpc};
use crate::ir::{BoundedFactor, Controller, Matrix, System};
use crate::robust::{Dualisation, StageSet};

/// x+ = A x + B u + D d
#[derive(Clone, Debug)]
pub struct LinearPlant {
    pub a: Matrix,
    pub b: Matrix,
    pub d: Matrix,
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
    pub solves: usize,
    pub offline_seconds: f64,
    pub online_seconds: f64,
}

/// Least squares `min ||M x - b||` by the normal equations (M has full column rank).
pub fn lstsq(m: &Matrix, b: &[f64]) -> Vec<f64> {
    let n = m.cols;
    let mut a = vec![vec![0.0; n + 1]; n];
    for i in 0..n {
        for j in 0..n {
            a[i][j] = (0..m.rows).map(|r| m.get(r, i) * m.get(r, j)).sum();
        }
        a[i][n] = (0..m.rows).map(|r| m.get(r, i) * b[r]).sum();
    }
    for c in 0..n {
        let p = (c..n)
            .max_by(|&x, &y| a[x][c].abs().total_cmp(&a[y][c].abs()))
            .unwrap_or(c);
        a.swap(c, p);
        let d = a[c][c];
        if d.abs() < 1e-300 {
            continue;
        }
        for r in 0..n {
            if r != c {
                let f = a[r][c] / d;
                for k in c..=n {
                    a[r][k] -= f * a[c][k];
                }
            }
        }
    }
    (0..n)
        .map(|i| {
            if a[i][i].abs() < 1e-300 {
                0.0
            } else {
                a[i][n] / a[i][i]
            }
        })
        .collect()
}

/// Whether `xi` lies in `set`, with a small tolerance.
pub fn contains(set: &StageSet, xi: &[f64], tol: f64) -> bool {
    match set {
        StageSet::Box { lower, upper } => xi
            .iter()
            .zip(lower.iter().zip(upper))
            .all(|(x, (l, u))| *x >= l - tol && *x <= u + tol),
        StageSet::L1Ball { center, radius } => {
            xi.iter()
                .zip(center)
                .map(|(x, c)| (x - c).abs())
                .sum::<f64>()
                <= radius + tol
        }
        StageSet::Polyhedron { g, h } => {
            (0..g.rows).all(|i| (0..g.cols).map(|j| g.get(i, j) * xi[j]).sum::<f64>() <= h[i] + tol)
        }
        StageSet::Ellipsoid {
            center,
            shape,
            radius,
        } => {
            let d: Vec<f64> = xi.iter().zip(center).map(|(x, c)| x - c).collect();
            let u = lstsq(shape, &d);
            u.iter().map(|v| v * v).sum::<f64>().sqrt() <= radius + tol
        }
        StageSet::Intersection(parts) => parts.iter().all(|p| contains(p, xi, tol)),
    }
}

fn apply(m: &Matrix, v: &[f64]) -> Vec<f64> {
    (0..m.rows)
        .map(|r| (0..m.cols).map(|c| m.get(r, c) * v[c]).sum())
        .collect()
}

/// Runs the explicit controller for `steps` intervals from `x0`, with plant disturbances
/// `dist[k]` (missing ones zero).
#[allow(clippy::too_many_arguments)]
pub fn run_aro(
    sys: &System,
    ctl: &Controller,
    bf: &BoundedFactor,
    plant: &LinearPlant,
    x0: &[f64],
    dist: &[Vec<f64>],
    steps: usize,
    mode: Dualisation,
) -> Result<Trajectory, AroError> {
    let mut tr = Trajectory {
        x: vec![x0.to_vec()],
        u: vec![],
        xi: vec![],
        outside_set: vec![],
        solves: 0,
        offline_seconds: 0.0,
        online_seconds: 0.0,
    };
    let dphi1 = sys.d.matmul(&bf.phi1);
    let mut x_nom = bf.x_nominal.clone();
    let mut x = x0.to_vec();
    let mut k = 0;
    while k < steps {
        let t0 = std::time::Instant::now();
        let a = AroMpc::build(sys, ctl, bf, &x_nom);
        let (laws, _, _) = a.solve(mode)?;
        tr.offline_seconds += t0.elapsed().as_secs_f64();
        tr.solves += 1;
        let mut xi: Vec<Vec<f64>> = Vec::new();
        for i in 0..ctl.control_horizon {
            if k >= steps {
                break;
            }
            let t1 = std::time::Instant::now();
            let f = if i == 0 {
                let e: Vec<f64> = x.iter().zip(&x_nom).map(|(a, b)| a - b).collect();
                lstsq(&bf.phi0, &e)
            } else {
                let pred = laws.state(i, &xi);
                let e: Vec<f64> = x.iter().zip(&pred).map(|(a, b)| a - b).collect();
                lstsq(&dphi1, &e)
            };
            if !contains(&a.program.stages[i].set, &f, 1e-9) {
                tr.outside_set.push(k);
            }
            xi.push(f);
            let u = laws.input(i, &xi);
            tr.online_seconds += t1.elapsed().as_secs_f64();
            let d = dist
                .get(k)
                .cloned()
                .unwrap_or_else(|| vec![0.0; plant.d.cols]);
            let (ax, bu, dd) = (
                apply(&plant.a, &x),
                apply(&plant.b, &u),
                apply(&plant.d, &d),
            );
            x = (0..x.len()).map(|n| ax[n] + bu[n] + dd[n]).collect();
            tr.u.push(u);
            tr.xi.push(xi[i].clone());
            tr.x.push(x.clone());
            k += 1;
        }
        // The next block is solved around the last prediction, with the unrealised factor at 0.
        x_nom = laws.state(xi.len(), &xi);
    }
    Ok(tr)
}

/// The performance metric of eq. (15): sum_{k=1..T} q'(x_k - r)^2 + sum_{k=1..T-1} w'(u_k - u_{k-1})^2.
pub fn performance(tr: &Trajectory, q: &[f64], w: &[f64], r: &[f64]) -> f64 {
    let mut pm = 0.0;
    for x in tr.x.iter().skip(1) {
        pm += x
            .iter()
            .zip(q.iter().zip(r))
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
