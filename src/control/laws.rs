//! Explicit control laws: the result of an aro-MPC solve, written as JSON and evaluated online.

use super::aro_mpc::AroMpc;
use crate::ir::{BoundedFactor, Shown, Signal, System};
use serde::Serialize;

/// A sequence of time-varying affine laws u_i = v0_i + sum_{j<=i} U_{i,j} xi_j (i = 0..M-1) and
/// the predicted states x^_i = chi0_i + sum_{j<=i} X_{i,j} xi_j (i = 1..P). Slope matrices are
/// row-major, inputs (or states) by factors.
#[derive(Clone, Debug, Serialize)]
pub struct ControlLaws {
    pub controller: String,
    pub states: usize,
    pub inputs: usize,
    pub factors: usize,
    pub control_horizon: usize,
    pub prediction_horizon: usize,
    /// The nominal initial state the laws were computed for.
    pub x_nominal: Vec<f64>,
    /// v0_i, i = 0..M-1
    pub input_intercepts: Vec<Vec<f64>>,
    /// U_{i,j}, i = 0..M-1, j = 0..i
    pub input_slopes: Vec<Vec<Vec<f64>>>,
    /// chi0_i, i = 1..P (index 0 is step 1)
    pub state_intercepts: Vec<Vec<f64>>,
    /// X_{i,j}, i = 1..P, j = 0..i
    pub state_slopes: Vec<Vec<Vec<f64>>>,
    /// The factor set the laws are robust for.
    pub uncertainty: BoundedFactor,
    /// The same laws in the units the system's states and inputs were declared in; set for
    /// the laws a solve writes out (the fields above stay in SI).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub declared: Option<DeclaredLaws>,
}

/// Laws between the declared units of the states and inputs. The factors are dimensionless,
/// so an input slope is in the input's unit per unit factor. An aro-MPC system's values are
/// deviations (its initial state and set-point must be temperature differences, not absolute
/// temperatures), so every value here is converted by its unit's scale alone.
#[derive(Clone, Debug, Serialize)]
pub struct DeclaredLaws {
    /// Empty for a dimensionless signal.
    pub state_unit: String,
    pub input_unit: String,
    /// The unit of the model error (the system's disturbance).
    pub error_unit: String,
    pub x_nominal: Vec<f64>,
    /// The factor set's box of initial states and of model errors.
    pub x_lower: Vec<f64>,
    pub x_upper: Vec<f64>,
    pub e_lower: Vec<f64>,
    pub e_upper: Vec<f64>,
    pub input_intercepts: Vec<Vec<f64>>,
    pub input_slopes: Vec<Vec<Vec<f64>>>,
    pub state_intercepts: Vec<Vec<f64>>,
    pub state_slopes: Vec<Vec<Vec<f64>>>,
}

impl ControlLaws {
    pub fn from_solution(a: &AroMpc, z: &[f64]) -> ControlLaws {
        let l = &a.layout;
        let pick = |ix: &[usize]| ix.iter().map(|&i| z[i]).collect::<Vec<f64>>();
        ControlLaws {
            controller: a.name.clone(),
            states: l.nx,
            inputs: l.nu,
            factors: l.nf,
            control_horizon: l.m,
            prediction_horizon: l.p,
            x_nominal: a.x_nominal.clone(),
            input_intercepts: l.v0.iter().map(|v| pick(v)).collect(),
            input_slopes: l
                .u_slope
                .iter()
                .map(|row| row.iter().map(|b| pick(b)).collect())
                .collect(),
            state_intercepts: l
                .states
                .iter()
                .map(|r| r.c.iter().map(|c| c.eval(z)).collect())
                .collect(),
            state_slopes: l
                .states
                .iter()
                .map(|r| {
                    r.s.iter()
                        .map(|b| b.iter().map(|c| c.eval(z)).collect())
                        .collect()
                })
                .collect(),
            uncertainty: a.set.clone(),
            declared: None,
        }
    }

    /// The laws in the units the states, inputs and disturbances of `sys` were declared in.
    pub fn in_units(&self, sys: &System) -> DeclaredLaws {
        let each =
            |v: &[f64], u: &Shown| -> Vec<f64> { v.iter().map(|&a| u.of_difference(a)).collect() };
        let values =
            |v: &[Vec<f64>], u: &Shown| -> Vec<Vec<f64>> { v.iter().map(|b| each(b, u)).collect() };
        let slopes = |v: &[Vec<Vec<f64>>], u: &Shown| -> Vec<Vec<Vec<f64>>> {
            v.iter().map(|row| values(row, u)).collect()
        };
        let name = |s: &Signal| -> String {
            match s.shown.name_or(&s.unit) {
                "1" => String::new(),
                n => n.to_string(),
            }
        };
        let (x, u, e) = (
            &sys.states.shown,
            &sys.inputs.shown,
            &sys.disturbances.shown,
        );
        let set = &self.uncertainty;
        DeclaredLaws {
            state_unit: name(&sys.states),
            input_unit: name(&sys.inputs),
            error_unit: name(&sys.disturbances),
            x_nominal: each(&self.x_nominal, x),
            x_lower: each(&set.x_lower, x),
            x_upper: each(&set.x_upper, x),
            e_lower: each(&set.e_lower, e),
            e_upper: each(&set.e_upper, e),
            input_intercepts: values(&self.input_intercepts, u),
            input_slopes: slopes(&self.input_slopes, u),
            state_intercepts: values(&self.state_intercepts, x),
            state_slopes: slopes(&self.state_slopes, x),
        }
    }

    /// u_i from the factors realised so far (`xi[j]` for j = 0..=i), in O(i Nu F).
    pub fn input(&self, i: usize, xi: &[Vec<f64>]) -> Vec<f64> {
        let b = i.min(self.control_horizon - 1);
        let mut u = self.input_intercepts[b].clone();
        for (j, s) in self.input_slopes[b].iter().enumerate() {
            let Some(x) = xi.get(j) else { continue };
            for (k, uk) in u.iter_mut().enumerate() {
                *uk += (0..self.factors)
                    .map(|f| s[k * self.factors + f] * x[f])
                    .sum::<f64>();
            }
        }
        u
    }

    /// x^_i for i >= 1 from the factors `xi[j]`, j = 0..=i (missing ones count as zero).
    pub fn state(&self, i: usize, xi: &[Vec<f64>]) -> Vec<f64> {
        let mut x = self.state_intercepts[i - 1].clone();
        for (j, s) in self.state_slopes[i - 1].iter().enumerate() {
            let Some(f) = xi.get(j) else { continue };
            for (n, xn) in x.iter_mut().enumerate() {
                *xn += (0..self.factors)
                    .map(|k| s[n * self.factors + k] * f[k])
                    .sum::<f64>();
            }
        }
        x
    }
}
