//! The online-MPC baseline, eqs. (1a)-(1f): a nominal QP over the inputs and predicted states,
//! built once and re-solved at every interval with only the measured state changed.

use crate::conic::{ConicProgram, Lin, Persistent, Place, RowOrigin, SolveStatus, SolverOptions};
use crate::ir::{Controller, System};

pub struct OnlineMpc {
    solver: Persistent,
    /// Solver rows of x_1 = A x_0 + B u_0, one per state, whose right-hand side is (A x_0)_n.
    first_rows: Vec<usize>,
    a: crate::ir::Matrix,
    base_b: Vec<f64>,
    /// Solver columns of u_0.
    u0: Vec<usize>,
    /// Control horizon.
    m: usize,
    /// The last plan's inputs, for intervals whose QP has no solution.
    fallback: Vec<Vec<f64>>,
    pub infeasible_steps: usize,
}

impl OnlineMpc {
    pub fn new(sys: &System, ctl: &Controller) -> Option<OnlineMpc> {
        let (nx, nu, m, p) = (
            sys.states.size,
            sys.inputs.size,
            ctl.control_horizon,
            ctl.prediction_horizon,
        );
        let mut cp = ConicProgram::default();
        let u: Vec<Vec<usize>> = (0..m)
            .map(|i| {
                (0..nu)
                    .map(|k| cp.add_var(format!("u[{i}][{}]", k + 1)))
                    .collect()
            })
            .collect();
        let x: Vec<Vec<usize>> = (1..=p)
            .map(|i| {
                (0..nx)
                    .map(|n| cp.add_var(format!("x[{i}][{}]", n + 1)))
                    .collect()
            })
            .collect();
        let o = RowOrigin::new("model (1b)", Place::Whole);
        // Equalities come first in solver order, in insertion order: the first nx are step 1.
        for i in 0..p {
            let ui = &u[i.min(m - 1)];
            for n in 0..nx {
                let mut e = Lin::var(x[i][n]);
                if i > 0 {
                    for k in 0..nx {
                        e.add_scaled(&Lin::var(x[i - 1][k]), -sys.a.get(n, k));
                    }
                }
                for k in 0..nu {
                    e.add_scaled(&Lin::var(ui[k]), -sys.b.get(n, k));
                }
                cp.add_eq(e, &o);
            }
        }
        let ob = RowOrigin::new("bounds (1d)-(1e)", Place::Whole);
        for xi in &x {
            for n in 0..nx {
                let (lo, hi) = (sys.state_bounds.lower[n], sys.state_bounds.upper[n]);
                if lo.is_finite() {
                    cp.add_le(
                        Lin {
                            terms: vec![(xi[n], -1.0)],
                            constant: lo,
                        },
                        &ob,
                    );
                }
                if hi.is_finite() {
                    cp.add_le(
                        Lin {
                            terms: vec![(xi[n], 1.0)],
                            constant: -hi,
                        },
                        &ob,
                    );
                }
            }
        }
        for ui in &u {
            for k in 0..nu {
                let (lo, hi) = (sys.input_bounds.lower[k], sys.input_bounds.upper[k]);
                if lo.is_finite() {
                    cp.add_le(
                        Lin {
                            terms: vec![(ui[k], -1.0)],
                            constant: lo,
                        },
                        &ob,
                    );
                }
                if hi.is_finite() {
                    cp.add_le(
                        Lin {
                            terms: vec![(ui[k], 1.0)],
                            constant: -hi,
                        },
                        &ob,
                    );
                }
            }
        }
        for xi in &x {
            for n in 0..nx {
                cp.add_square(
                    ctl.q[n],
                    &Lin {
                        terms: vec![(xi[n], 1.0)],
                        constant: -ctl.r[n],
                    },
                );
            }
        }
        for i in 1..m {
            for k in 0..nu {
                cp.add_square(
                    ctl.w[k],
                    &Lin {
                        terms: vec![(u[i][k], 1.0), (u[i - 1][k], -1.0)],
                        constant: 0.0,
                    },
                );
            }
        }
        let solver = Persistent::new(&cp, &SolverOptions::default())?;
        let base_b = solver.rhs().to_vec();
        Some(OnlineMpc {
            solver,
            first_rows: (0..nx).collect(),
            a: sys.a.clone(),
            base_b,
            u0: u[0].clone(),
            m,
            fallback: vec![],
            infeasible_steps: 0,
        })
    }

    /// The input for the measured state `x0`, and the solve time in seconds.
    pub fn input(&mut self, x0: &[f64]) -> (Vec<f64>, f64) {
        let mut b = self.base_b.clone();
        for (n, &r) in self.first_rows.iter().enumerate() {
            b[r] = (0..x0.len()).map(|k| self.a.get(n, k) * x0[k]).sum();
        }
        let sol = self.solver.solve(&b);
        if matches!(
            sol.status,
            SolveStatus::Optimal | SolveStatus::AlmostOptimal
        ) {
            let u: Vec<f64> = self.u0.iter().map(|&c| sol.x[c]).collect();
            let nu = self.u0.len();
            // The inputs are the first columns, step by step.
            self.fallback = (0..self.m)
                .map(|i| (0..nu).map(|k| sol.x[i * nu + k]).collect())
                .collect();
            (u, sol.solve_seconds)
        } else {
            // No input keeps the nominal prediction within bounds: apply the last plan, shifted.
            self.infeasible_steps += 1;
            let u = if self.fallback.len() > 1 {
                self.fallback.remove(1)
            } else {
                self.fallback
                    .first()
                    .cloned()
                    .unwrap_or_else(|| vec![0.0; self.u0.len()])
            };
            (u, sol.solve_seconds)
        }
    }
}
