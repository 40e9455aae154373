//! The construction of the robust program: stages, rules, model rows, bounds and objective.

use super::*;
use crate::base::Span;
use crate::conic::{BoundRef, Side, Signal};
use std::collections::BTreeMap;

/// A program under construction, with what it is built from.
struct Build<'a> {
    sys: &'a System,
    ctl: &'a Controller,
    /// D Phi1: how a later stage's factors enter the model.
    dphi1: Matrix,
    prog: RobustProgram,
    layout: Layout,
    bound_sites: BTreeMap<BoundRef, BoundSite>,
}

/// One signal's bounds: their limits, where they were written, and how they are named.
struct BoundSide<'a> {
    lo: &'a [f64],
    hi: &'a [f64],
    spans: &'a [[Option<Span>; 2]],
    /// The signal the bounds limit.
    signal: Signal,
    /// `state` or `input`.
    what: &'a str,
    /// The signal's name.
    name: &'a str,
}

/// The input rule of step `i`: blocked after the control horizon, (1f)/(A7).
fn u_rule(i: usize, layout: &Layout) -> Rule {
    let b = i.min(layout.m - 1);
    Rule {
        c: layout.v0[b].iter().map(|&v| Lin::var(v)).collect(),
        s: layout.u_slope[b]
            .iter()
            .map(|blk| blk.iter().map(|&v| Lin::var(v)).collect())
            .collect(),
    }
}

impl AroMpc {
    pub fn build_with(
        sys: &System,
        ctl: &Controller,
        bf: &BoundedFactor,
        x_nom: &[f64],
        form: Formulation,
    ) -> AroMpc {
        let mut b = Build::new(sys, ctl, bf);
        b.predicted_states(bf, x_nom, form);
        b.robust_bounds();
        let slope_squares = b.objective();
        AroMpc {
            name: ctl.name.clone(),
            program: b.prog,
            layout: b.layout,
            objective: ctl.objective,
            x_nominal: x_nom.to_vec(),
            set: bf.clone(),
            formulation: form,
            slope_squares,
            bound_sites: b.bound_sites,
        }
    }
}

impl<'a> Build<'a> {
    /// The stages of eq. (6) and the input rules' variables.
    fn new(sys: &'a System, ctl: &'a Controller, bf: &BoundedFactor) -> Self {
        let (nx, nu, nf, m, p) = (
            sys.states.size,
            sys.inputs.size,
            bf.factors,
            ctl.control_horizon,
            ctl.prediction_horizon,
        );
        let mut prog = RobustProgram::default();
        let (s0, s1) = stage_sets(bf);
        prog.stages.push(Stage {
            name: "xi_0".into(),
            set: s0,
        });
        for j in 1..=p {
            prog.stages.push(Stage {
                name: format!("xi_{j}"),
                set: s1.clone(),
            });
        }
        let mut layout = Layout {
            nx,
            nu,
            nf,
            m,
            p,
            v0: vec![],
            u_slope: vec![],
            states: vec![],
        };
        for i in 0..m {
            layout.v0.push(
                (0..nu)
                    .map(|k| prog.add_var(format!("v0[{i}][{}]", k + 1)))
                    .collect(),
            );
            layout.u_slope.push(
                (0..=i)
                    .map(|j| {
                        (0..nu * nf)
                            .map(|kf| {
                                prog.add_var(format!("U[{i},{j}][{},{}]", kf / nf + 1, kf % nf + 1))
                            })
                            .collect()
                    })
                    .collect(),
            );
        }
        Build {
            sys,
            ctl,
            dphi1: sys.d.matmul(&bf.phi1),
            prog,
            layout,
            bound_sites: BTreeMap::new(),
        }
    }

    /// The right-hand side of eq. (3) for step i + 1 from the rules of step i.
    fn propagate(&self, xi: &Rule, ui: &Rule, i: usize) -> Rule {
        let (nx, nu, nf) = (self.layout.nx, self.layout.nu, self.layout.nf);
        let c = (0..nx)
            .map(|n| {
                let mut l = Lin::default();
                for k in 0..nx {
                    l.add_scaled(&xi.c[k], self.sys.a.get(n, k));
                }
                for k in 0..nu {
                    l.add_scaled(&ui.c[k], self.sys.b.get(n, k));
                }
                l.compact()
            })
            .collect();
        let s = (0..=i + 1)
            .map(|j| {
                (0..nx * nf)
                    .map(|k| {
                        let (n, f) = (k / nf, k % nf);
                        let mut l = Lin::default();
                        if let Some(sx) = xi.s.get(j) {
                            for q in 0..nx {
                                l.add_scaled(&sx[q * nf + f], self.sys.a.get(n, q));
                            }
                        }
                        if let Some(su) = ui.s.get(j) {
                            for q in 0..nu {
                                l.add_scaled(&su[q * nf + f], self.sys.b.get(n, q));
                            }
                        }
                        if j == i + 1 {
                            l.constant += self.dphi1.get(n, f);
                        }
                        l.compact()
                    })
                    .collect()
            })
            .collect();
        Rule { c, s }
    }

    /// The predicted states of steps 1..=P: in the sparse formulation variables tied to the
    /// model by coefficient matching (A2), in the condensed one the propagated rules.
    fn predicted_states(&mut self, bf: &BoundedFactor, x_nom: &[f64], form: Formulation) {
        let (nx, nf, p) = (self.layout.nx, self.layout.nf, self.layout.p);
        // x^_0 = x_nom + Phi0 xi_0, eq. (4).
        let x0 = Rule {
            c: x_nom.iter().map(|v| Lin::constant(*v)).collect(),
            s: vec![(0..nx * nf)
                .map(|k| Lin::constant(bf.phi0.get(k / nf, k % nf)))
                .collect()],
        };
        let mut prev = x0;
        for i in 0..p {
            let rhs = self.propagate(&prev, &u_rule(i, &self.layout), i);
            let next = match form {
                Formulation::Condensed => rhs,
                Formulation::Sparse => {
                    // State variables, tied to the model by coefficient matching (A2).
                    let step = i + 1;
                    let var = Rule {
                        c: (0..nx)
                            .map(|n| {
                                Lin::var(self.prog.add_var(format!("chi0[{step}][{}]", n + 1)))
                            })
                            .collect(),
                        s: (0..=step)
                            .map(|j| {
                                (0..nx * nf)
                                    .map(|k| {
                                        Lin::var(self.prog.add_var(format!(
                                            "X[{step},{j}][{},{}]",
                                            k / nf + 1,
                                            k % nf + 1
                                        )))
                                    })
                                    .collect()
                            })
                            .collect(),
                    };
                    for n in 0..nx {
                        let mut a0 = var.c[n].clone();
                        a0.add_scaled(&rhs.c[n], -1.0);
                        let stages = (0..=step)
                            .map(|j| {
                                let coefs = (0..nf)
                                    .map(|f| {
                                        let mut l = var.s[j][n * nf + f].clone();
                                        l.add_scaled(&rhs.s[j][n * nf + f], -1.0);
                                        l.compact()
                                    })
                                    .collect();
                                (j, coefs)
                            })
                            .collect();
                        self.prog.rows.push(RobustRow {
                            a0: a0.compact(),
                            stages,
                            kind: RowKind::Eq,
                            origin: RowOrigin::new(
                                "model eq. (3)",
                                Place::StepState { step, state: n + 1 },
                            ),
                        });
                    }
                    var
                }
            };
            self.layout.states.push(next.clone());
            prev = next;
        }
    }

    /// Robust state bounds (1d), i = 1..P, and input bounds (1e), i = 0..M-1.
    fn robust_bounds(&mut self) {
        let sys = self.sys;
        let state = BoundSide {
            lo: &sys.state_bounds.lower,
            hi: &sys.state_bounds.upper,
            spans: &sys.bound_spans.state,
            signal: Signal::State,
            what: "state",
            name: &sys.states.name,
        };
        for i in 1..=self.layout.p {
            let r = self.layout.states[i - 1].clone();
            self.bound_rows(&r, &state, i);
        }
        let input = BoundSide {
            lo: &sys.input_bounds.lower,
            hi: &sys.input_bounds.upper,
            spans: &sys.bound_spans.input,
            signal: Signal::Input,
            what: "input",
            name: &sys.inputs.name,
        };
        for i in 0..self.layout.m {
            let r = u_rule(i, &self.layout);
            self.bound_rows(&r, &input, i);
        }
    }

    /// The rows of one signal's finite bounds under `rule` at `step`.
    fn bound_rows(&mut self, rule: &Rule, side: &BoundSide, step: usize) {
        let BoundSide {
            lo,
            hi,
            spans,
            signal,
            what,
            name,
        } = *side;
        let nf = self.layout.nf;
        for (n, (l, h)) in lo.iter().zip(hi).enumerate() {
            for (upper, limit) in [(false, *l), (true, *h)] {
                if !limit.is_finite() {
                    continue;
                }
                let sign = if upper { 1.0 } else { -1.0 };
                let a0 = Lin {
                    terms: vec![],
                    constant: -sign * limit,
                };
                let mut a0 = a0;
                a0.add_scaled(&rule.c[n], sign);
                let stages = rule
                    .s
                    .iter()
                    .enumerate()
                    .map(|(j, s)| (j, (0..nf).map(|f| s[n * nf + f].scaled(sign)).collect()))
                    .collect();
                let rel = if upper { "<=" } else { ">=" };
                let text = format!(
                    "{name}[{}] {rel} {}",
                    n + 1,
                    crate::base::fmt::fmt_number(limit)
                );
                let constraint = format!("the {what} bound {text}");
                let bound = BoundRef {
                    signal,
                    index: n,
                    side: if upper { Side::Upper } else { Side::Lower },
                };
                if let Some(span) = spans.get(n).and_then(|s| s[usize::from(upper)]) {
                    self.bound_sites.insert(bound, BoundSite { span, text });
                }
                self.prog.rows.push(RobustRow {
                    a0,
                    stages,
                    kind: RowKind::Le,
                    origin: RowOrigin::new(constraint, Place::Step(step)).with_bound(bound),
                });
            }
        }
    }

    /// Objective (A1) on the intercepts; returns the tie-break's slope squares (and adds the
    /// slope terms of an `expected` objective).
    fn objective(&mut self) -> Vec<(f64, Lin)> {
        let (nx, nu, nf, m, p) = (
            self.layout.nx,
            self.layout.nu,
            self.layout.nf,
            self.layout.m,
            self.layout.p,
        );
        // Objective (A1) on the intercepts, and the slope terms for `expected` and the tie-break.
        let variances: Vec<Vec<f64>> = self
            .prog
            .stages
            .iter()
            .map(|s| factor_variance(&s.set, nf))
            .collect();
        let mut slope_squares = Vec::new();
        let mut expected_squares = Vec::new();
        for i in 1..=p {
            for n in 0..nx {
                let mut l = self.layout.states[i - 1].c[n].clone();
                l.constant -= self.ctl.r[n];
                self.prog.squares.push((self.ctl.q[n], l));
                for j in 0..i {
                    for f in 0..nf {
                        let v = self.layout.states[i - 1].s[j][n * nf + f].clone();
                        slope_squares.push((self.ctl.q[n], v.clone()));
                        expected_squares.push((self.ctl.q[n] * variances[j][f], v));
                    }
                }
            }
        }
        for i in 1..m {
            for k in 0..nu {
                let mut l = Lin::var(self.layout.v0[i][k]);
                l.add_scaled(&Lin::var(self.layout.v0[i - 1][k]), -1.0);
                self.prog.squares.push((self.ctl.w[k], l));
                for j in 0..=i {
                    for f in 0..nf {
                        let mut d = Lin::var(self.layout.u_slope[i][j][k * nf + f]);
                        if j < i {
                            d.add_scaled(
                                &Lin::var(self.layout.u_slope[i - 1][j][k * nf + f]),
                                -1.0,
                            );
                        }
                        slope_squares.push((self.ctl.w[k], d.clone()));
                        expected_squares.push((self.ctl.w[k] * variances[j][f], d));
                    }
                }
            }
        }
        if self.ctl.objective == ObjectiveKind::Expected {
            self.prog.squares.extend(expected_squares);
        }
        slope_squares
    }
}
