//! Certification independent of the dualisation: for a solution `z`, every robust inequality
//! is maximised over its stage sets directly (closed forms for boxes, l1 balls and ellipsoids;
//! a primal LP or SOCP for polyhedra and intersections), and every matched coefficient of an
//! uncertain equality is evaluated.

use super::{RobustProgram, RowKind, StageSet};
use crate::conic::{self, ConicProgram, Lin, RowOrigin, SolveStatus, SolverOptions};

#[derive(Clone, Debug, serde::Serialize)]
pub struct Certificate {
    /// Largest value of `a0 + sum_s max_xi xi' a_s` over the inequality rows (<= 0 is satisfied).
    pub worst_inequality: f64,
    pub worst_inequality_row: String,
    /// Largest |coefficient| left in an uncertain equality after substitution.
    pub worst_equality_residual: f64,
    pub worst_equality_row: String,
    pub rows_checked: usize,
}

impl Certificate {
    /// The largest violation of any robust constraint (0 when all hold).
    pub fn violation(&self) -> f64 {
        self.worst_inequality
            .max(0.0)
            .max(self.worst_equality_residual)
    }
}

/// `sup { y'xi : xi in set }`, computed on the primal side.
pub fn max_linear(set: &StageSet, y: &[f64]) -> Result<f64, String> {
    match set {
        StageSet::Box { lower, upper } => Ok(y
            .iter()
            .zip(lower.iter().zip(upper))
            .map(|(a, (l, u))| (a * l).max(a * u))
            .sum()),
        StageSet::L1Ball { center, radius } => {
            let c: f64 = y.iter().zip(center).map(|(a, b)| a * b).sum();
            Ok(c + radius * y.iter().fold(0.0f64, |m, a| m.max(a.abs())))
        }
        StageSet::Ellipsoid {
            center,
            shape,
            radius,
        } => {
            let c: f64 = y.iter().zip(center).map(|(a, b)| a * b).sum();
            let norm: f64 = (0..shape.cols)
                .map(|col| {
                    (0..shape.rows)
                        .map(|r| y[r] * shape.get(r, col))
                        .sum::<f64>()
                        .powi(2)
                })
                .sum::<f64>()
                .sqrt();
            Ok(c + radius * norm)
        }
        StageSet::Polyhedron { .. } | StageSet::Intersection(_) => {
            let k = set.dim();
            let mut cp = ConicProgram::default();
            let xi: Vec<usize> = (0..k).map(|j| cp.add_var(format!("xi{}", j + 1))).collect();
            primal_constraints(&mut cp, set, &xi);
            let mut obj = Lin::default();
            for (j, a) in y.iter().enumerate() {
                obj.add_scaled(&Lin::var(xi[j]), -a);
            }
            cp.add_linear(&obj);
            let sol = conic::solve(
                &cp,
                &SolverOptions {
                    tolerance: 1e-10,
                    ..SolverOptions::default()
                },
            );
            match sol.status {
                SolveStatus::Optimal | SolveStatus::AlmostOptimal => Ok(-sol.objective),
                SolveStatus::Unbounded => Ok(f64::INFINITY),
                s => Err(format!("maximising over the set failed: {s:?}")),
            }
        }
    }
}

fn primal_constraints(cp: &mut ConicProgram, set: &StageSet, xi: &[usize]) {
    let o = RowOrigin {
        constraint: "set".into(),
        detail: String::new(),
    };
    match set {
        StageSet::Box { lower, upper } => {
            for (j, &x) in xi.iter().enumerate() {
                cp.add_le(
                    Lin {
                        terms: vec![(x, 1.0)],
                        constant: -upper[j],
                    },
                    &o,
                );
                cp.add_le(
                    Lin {
                        terms: vec![(x, -1.0)],
                        constant: lower[j],
                    },
                    &o,
                );
            }
        }
        StageSet::Polyhedron { g, h } => {
            for (i, hi) in h.iter().enumerate() {
                let terms = xi
                    .iter()
                    .enumerate()
                    .map(|(j, &x)| (x, g.get(i, j)))
                    .collect();
                cp.add_le(
                    Lin {
                        terms,
                        constant: -hi,
                    },
                    &o,
                );
            }
        }
        StageSet::L1Ball { center, radius } => {
            let t: Vec<usize> = xi.iter().map(|_| cp.add_var("t")).collect();
            for (j, &x) in xi.iter().enumerate() {
                cp.add_le(
                    Lin {
                        terms: vec![(x, 1.0), (t[j], -1.0)],
                        constant: -center[j],
                    },
                    &o,
                );
                cp.add_le(
                    Lin {
                        terms: vec![(x, -1.0), (t[j], -1.0)],
                        constant: center[j],
                    },
                    &o,
                );
            }
            cp.add_le(
                Lin {
                    terms: t.iter().map(|&v| (v, 1.0)).collect(),
                    constant: -radius,
                },
                &o,
            );
        }
        StageSet::Ellipsoid {
            center,
            shape,
            radius,
        } => {
            let u: Vec<usize> = (0..shape.cols).map(|_| cp.add_var("u")).collect();
            for (r, &x) in xi.iter().enumerate() {
                let mut terms = vec![(x, 1.0)];
                terms.extend(u.iter().enumerate().map(|(c, &uc)| (uc, -shape.get(r, c))));
                cp.add_eq(
                    Lin {
                        terms,
                        constant: -center[r],
                    },
                    &o,
                );
            }
            cp.add_soc(
                Lin::constant(*radius),
                u.iter().map(|&v| Lin::var(v)).collect(),
                &o,
            );
        }
        StageSet::Intersection(parts) => parts.iter().for_each(|p| primal_constraints(cp, p, xi)),
    }
}

/// Checks every robust row of `prog` at `z`.
pub fn certify(prog: &RobustProgram, z: &[f64]) -> Result<Certificate, String> {
    let mut c = Certificate {
        worst_inequality: f64::NEG_INFINITY,
        worst_inequality_row: String::new(),
        worst_equality_residual: 0.0,
        worst_equality_row: String::new(),
        rows_checked: 0,
    };
    for row in &prog.rows {
        c.rows_checked += 1;
        let name = || {
            format!("{} {}", row.origin.constraint, row.origin.detail)
                .trim()
                .to_string()
        };
        match row.kind {
            RowKind::Eq => {
                let mut worst = row.a0.eval(z).abs();
                for (_, coefs) in &row.stages {
                    for l in coefs {
                        worst = worst.max(l.eval(z).abs());
                    }
                }
                if worst > c.worst_equality_residual {
                    c.worst_equality_residual = worst;
                    c.worst_equality_row = name();
                }
            }
            RowKind::Le => {
                let mut v = row.a0.eval(z);
                for (s, coefs) in &row.stages {
                    let y: Vec<f64> = coefs.iter().map(|l| l.eval(z)).collect();
                    if y.iter().all(|a| *a == 0.0) {
                        continue;
                    }
                    v += max_linear(&prog.stages[*s].set, &y)?;
                }
                if v > c.worst_inequality {
                    c.worst_inequality = v;
                    c.worst_inequality_row = name();
                }
            }
        }
    }
    Ok(c)
}
