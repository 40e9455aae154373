//! Certification independent of the dualisation: for a solution `z`, every robust inequality
//! is maximised over its stage sets directly (closed forms for boxes, l1 balls and ellipsoids;
//! a primal LP or SOCP for polyhedra and intersections), and every matched coefficient of an
//! uncertain equality is evaluated.

use super::{RobustProgram, RowKind, StageSet};
use crate::conic::{self, ConicProgram, Lin, Place, RowOrigin, SolveStatus, SolverOptions};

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

/// Why a robust row could not be checked: the solve of `sup { y'xi }` over a polyhedral or
/// intersected set stopped with this status.
#[derive(Clone, Debug, PartialEq)]
pub struct SupremumFailed(pub SolveStatus);

impl std::fmt::Display for SupremumFailed {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "maximising over the set failed: {:?}", self.0)
    }
}

/// `sup { y'xi : xi in set }`, computed on the primal side.
pub fn max_linear(set: &StageSet, y: &[f64]) -> Result<f64, SupremumFailed> {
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
            let sol = solve_tight(&cp);
            match sol.status {
                SolveStatus::Optimal | SolveStatus::AlmostOptimal => Ok(-sol.objective),
                SolveStatus::Unbounded => Ok(f64::INFINITY),
                s @ SolveStatus::Infeasible
                | s @ SolveStatus::IterationLimit
                | s @ SolveStatus::NumericalError => Err(SupremumFailed(s)),
            }
        }
    }
}

/// Solves a program over a set's rows to 1e-10: certificates compare values near 0.
fn solve_tight(cp: &ConicProgram) -> conic::Solution {
    conic::solve(
        cp,
        &SolverOptions {
            tolerance: 1e-10,
            ..SolverOptions::default()
        },
    )
}

fn primal_constraints(cp: &mut ConicProgram, set: &StageSet, xi: &[usize]) {
    labelled_constraints(cp, set, xi, "set");
}

/// The rows of `set` over `xi`, each with an origin that names it for a reader (`row 2 of the
/// polyhedron`, `the box on xi[1]`), prefixed by `part` for the parts of an intersection.
fn labelled_constraints(cp: &mut ConicProgram, set: &StageSet, xi: &[usize], part: &str) {
    let origin = |what: String| {
        RowOrigin::new(
            String::new(),
            Place::Named(if part == "set" {
                what
            } else {
                format!("{part}: {what}")
            }),
        )
    };
    match set {
        StageSet::Box { lower, upper } => {
            for (j, &x) in xi.iter().enumerate() {
                cp.add_le(
                    Lin {
                        terms: vec![(x, 1.0)],
                        constant: -upper[j],
                    },
                    &origin(format!("upper bound of parameter {}", j + 1)),
                );
                cp.add_le(
                    Lin {
                        terms: vec![(x, -1.0)],
                        constant: lower[j],
                    },
                    &origin(format!("lower bound of parameter {}", j + 1)),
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
                    &origin(format!("row {} of G xi <= h", i + 1)),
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
                    &origin("the budget (l1 ball)".into()),
                );
                cp.add_le(
                    Lin {
                        terms: vec![(x, -1.0), (t[j], -1.0)],
                        constant: center[j],
                    },
                    &origin("the budget (l1 ball)".into()),
                );
            }
            cp.add_le(
                Lin {
                    terms: t.iter().map(|&v| (v, 1.0)).collect(),
                    constant: -radius,
                },
                &origin("the budget (l1 ball)".into()),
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
                    &origin("the ellipsoid".into()),
                );
            }
            cp.add_soc(
                Lin::constant(*radius),
                u.iter().map(|&v| Lin::var(v)).collect(),
                &origin("the ellipsoid".into()),
            );
        }
        StageSet::Intersection(parts) => {
            for (k, p) in parts.iter().enumerate() {
                let name = if part == "set" {
                    format!("part {}", k + 1)
                } else {
                    format!("{part}, part {}", k + 1)
                };
                labelled_constraints(cp, p, xi, &name);
            }
        }
    }
}

/// Whether a set has a point.
#[derive(Clone, Debug, PartialEq)]
pub enum Emptiness {
    HasPoint,
    /// No point satisfies every row; the rows the infeasibility certificate weighs most, as
    /// `(which part, which row)`, heaviest first.
    Empty {
        conflicting: Vec<String>,
    },
    /// The feasibility solve did not decide.
    Undecided(String),
}

/// Decides whether `set` has a point by a feasibility solve over its rows (on the primal side,
/// as certification does), and names the rows that conflict when it has none.
pub fn emptiness(set: &StageSet) -> Emptiness {
    // Intersected boxes are one box: decided in closed form. Otherwise the rows are solved as
    // written, so that a conflict names them as the model does.
    if let StageSet::Box { lower, upper } = &super::compact(set) {
        return if lower.iter().zip(upper).all(|(l, u)| l <= u) {
            Emptiness::HasPoint
        } else {
            Emptiness::Empty {
                conflicting: lower
                    .iter()
                    .zip(upper)
                    .enumerate()
                    .filter(|(_, (l, u))| l > u)
                    .flat_map(|(j, _)| {
                        [
                            format!("lower bound of parameter {}", j + 1),
                            format!("upper bound of parameter {}", j + 1),
                        ]
                    })
                    .collect(),
            }
        };
    }
    let k = set.dim();
    // Most sets hold the origin or their centre: no solve needed.
    let candidates = [Some(vec![0.0; k]), super::problem::centre(set)];
    if candidates
        .iter()
        .flatten()
        .any(|p| p.len() == k && super::contains(set, p, 0.0))
    {
        return Emptiness::HasPoint;
    }
    let mut cp = ConicProgram::default();
    let xi: Vec<usize> = (0..k).map(|j| cp.add_var(format!("xi{}", j + 1))).collect();
    labelled_constraints(&mut cp, set, &xi, "set");
    let sol = solve_tight(&cp);
    match sol.status {
        SolveStatus::Optimal | SolveStatus::AlmostOptimal => Emptiness::HasPoint,
        SolveStatus::Infeasible => Emptiness::Empty {
            // The certificate's weights, normalised to sum to 1; rows below a tenth of the
            // heaviest are an interior-point solver's spread, not part of the conflict.
            conflicting: {
                let rows = conic::culprits(&cp, &sol.z);
                let top = rows.first().map_or(0.0, |r| r.1);
                rows.into_iter()
                    .filter(|(_, w)| *w >= 0.1 * top)
                    .map(|(row, _)| row.to_string())
                    .collect()
            },
        },
        s
        @ (SolveStatus::Unbounded | SolveStatus::IterationLimit | SolveStatus::NumericalError) => {
            Emptiness::Undecided(format!("the feasibility solve stopped with status {s:?}"))
        }
    }
}

/// Checks every robust row of `prog` at `z`.
pub fn certify(prog: &RobustProgram, z: &[f64]) -> Result<Certificate, SupremumFailed> {
    let mut c = Certificate {
        worst_inequality: f64::NEG_INFINITY,
        worst_inequality_row: String::new(),
        worst_equality_residual: 0.0,
        worst_equality_row: String::new(),
        rows_checked: 0,
    };
    for row in &prog.rows {
        c.rows_checked += 1;
        let name = || row.origin.to_string();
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
