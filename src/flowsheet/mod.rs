//! The flowsheet backend: a checked `ir::Flowsheet` converged sequential-modularly.
//!
//! `thermo` computes ideal-gas properties from the components' data; `ops` holds the unit
//! operations behind one trait; `graph` finds the strongly connected components, their tear
//! streams and the calculation order; `solve` converges the tears with an accelerator, runs the
//! calculators on every pass and solves the design specs around the flowsheet. The result is a
//! [`Solution`] that says whether it converged, with its convergence report; the driver turns a
//! [`FlowError`] into a diagnostic.

pub mod graph;
pub mod ops;

pub mod solve;
pub mod steam;
pub mod thermo;

use crate::base::Span;
use crate::ir::{Basis, FeedSpec, Flowsheet, Model, StreamAttr};
use serde::Serialize;

pub use solve::{solve, LoopReport, Method, Options, Solution, SpecReport};

/// The state of a stream: component molar flows (mol/s, indexed like `Model::components`),
/// temperature (K) and pressure (Pa).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct StreamState {
    pub flows: Vec<f64>,
    pub t: f64,
    pub p: f64,
}

impl StreamState {
    /// Total molar flow, mol/s.
    pub fn total(&self) -> f64 {
        self.flows.iter().sum()
    }

    pub fn empty(n: usize, t: f64, p: f64) -> StreamState {
        StreamState {
            flows: vec![0.0; n],
            t,
            p,
        }
    }

    /// Mass flow, kg/s.
    pub fn mass_flow(&self, m: &Model) -> f64 {
        self.flows
            .iter()
            .zip(&m.components)
            .map(|(n, c)| n * c.molar_mass)
            .sum()
    }

    /// The value of a stream attribute.
    pub fn attribute(
        &self,
        a: &StreamAttr,
        m: &Model,
        th: &thermo::Thermo,
    ) -> Result<f64, FlowError> {
        let total = self.total();
        Ok(match a {
            StreamAttr::T => self.t,
            StreamAttr::P => self.p,
            StreamAttr::MassFlow => self.mass_flow(m),
            StreamAttr::MolarFlow => total,
            StreamAttr::ComponentFlow(c) => self.flows[c.index],
            StreamAttr::MoleFraction(c) => {
                if total > 0.0 {
                    self.flows[c.index] / total
                } else {
                    0.0
                }
            }
            StreamAttr::MassFraction(c) => {
                let mass = self.mass_flow(m);
                if mass > 0.0 {
                    self.flows[c.index] * m.components[c.index].molar_mass / mass
                } else {
                    0.0
                }
            }
            StreamAttr::EnthalpyFlow => th
                .enthalpy_flow(&self.flows, self.t)
                .map_err(|e| FlowError::new(e.to_string()))?,
            StreamAttr::VaporFraction => {
                return Err(FlowError::new(
                    "the vapour fraction needs phase equilibrium, which the backend does not compute yet",
                ))
            }
        })
    }
}

/// A feed's conditions as the solver sees them: what the model declares, changed by
/// calculators, specs and studies.
#[derive(Clone, Debug, PartialEq)]
pub struct Feed {
    pub t: f64,
    pub p: f64,
    /// kg/s or mol/s, per `basis`.
    pub flow: f64,
    pub basis: Basis,
    /// Fractions on `fraction_basis`, indexed like `Model::components`.
    pub fractions: Vec<f64>,
    pub fraction_basis: Basis,
}

impl Feed {
    pub fn new(spec: &FeedSpec, m: &Model) -> Feed {
        let mut fractions = vec![0.0; m.components.len()];
        for (c, x) in &spec.fractions {
            fractions[c.index] = *x;
        }
        Feed {
            t: spec.temperature,
            p: spec.pressure,
            flow: spec.flow,
            basis: spec.basis,
            fractions,
            fraction_basis: spec.fraction_basis,
        }
    }

    /// Mole fractions, normalised.
    fn mole_fractions(&self, m: &Model) -> Vec<f64> {
        let raw: Vec<f64> = match self.fraction_basis {
            Basis::Mole => self.fractions.clone(),
            Basis::Mass => self
                .fractions
                .iter()
                .zip(&m.components)
                .map(|(w, c)| w / c.molar_mass)
                .collect(),
        };
        let s: f64 = raw.iter().sum();
        raw.iter()
            .map(|x| if s > 0.0 { x / s } else { 0.0 })
            .collect()
    }

    /// Mean molar mass, kg/mol.
    fn molar_mass(&self, m: &Model) -> f64 {
        self.mole_fractions(m)
            .iter()
            .zip(&m.components)
            .map(|(x, c)| x * c.molar_mass)
            .sum()
    }

    pub fn state(&self, m: &Model) -> StreamState {
        let x = self.mole_fractions(m);
        let total = match self.basis {
            Basis::Mole => self.flow,
            Basis::Mass => self.flow / self.molar_mass(m),
        };
        StreamState {
            flows: x.iter().map(|xi| xi * total).collect(),
            t: self.t,
            p: self.p,
        }
    }

    /// Sets a settable attribute (T, P, mass or molar flow), keeping the composition.
    pub fn set(&mut self, a: &StreamAttr, v: f64, m: &Model) {
        match a {
            StreamAttr::T => self.t = v,
            StreamAttr::P => self.p = v,
            StreamAttr::MassFlow => {
                self.flow = match self.basis {
                    Basis::Mass => v,
                    Basis::Mole => v / self.molar_mass(m),
                }
            }
            StreamAttr::MolarFlow => {
                self.flow = match self.basis {
                    Basis::Mole => v,
                    Basis::Mass => v * self.molar_mass(m),
                }
            }
            _ => {}
        }
    }

    pub fn get(&self, a: &StreamAttr, m: &Model) -> Option<f64> {
        let st = self.state(m);
        match a {
            StreamAttr::T => Some(self.t),
            StreamAttr::P => Some(self.p),
            StreamAttr::MassFlow => Some(st.mass_flow(m)),
            StreamAttr::MolarFlow => Some(st.total()),
            _ => None,
        }
    }
}

/// A failure of the backend, in words, with the place in the model it concerns.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct FlowError {
    pub message: String,
    #[serde(skip)]
    pub span: Option<Span>,
    #[serde(skip)]
    pub label: Option<String>,
    pub notes: Vec<String>,
}

impl FlowError {
    pub fn new(message: impl Into<String>) -> FlowError {
        FlowError {
            message: message.into(),
            span: None,
            label: None,
            notes: vec![],
        }
    }
    pub fn at(mut self, span: Span, label: impl Into<String>) -> FlowError {
        self.span = Some(span);
        self.label = Some(label.into());
        self
    }
    pub fn note(mut self, n: impl Into<String>) -> FlowError {
        self.notes.push(n.into());
        self
    }
}

/// The flowsheets of a model that the backend can run, by index.
pub fn flowsheets(m: &Model) -> impl Iterator<Item = (usize, &Flowsheet)> {
    m.flowsheets.iter().enumerate()
}

/// Solves `a x = b` by Gaussian elimination with partial pivoting; `None` when `a` is
/// singular. For the small systems of design specs and of units written in aro.
pub(crate) fn solve_linear(mut a: Vec<Vec<f64>>, mut b: Vec<f64>) -> Option<Vec<f64>> {
    let n = b.len();
    for k in 0..n {
        let p = (k..n).max_by(|&i, &j| a[i][k].abs().total_cmp(&a[j][k].abs()))?;
        if a[p][k].abs() < 1e-300 {
            return None;
        }
        a.swap(k, p);
        b.swap(k, p);
        for i in k + 1..n {
            let f = a[i][k] / a[k][k];
            for j in k..n {
                a[i][j] -= f * a[k][j];
            }
            b[i] -= f * b[k];
        }
    }
    let mut x = vec![0.0; n];
    for k in (0..n).rev() {
        let s: f64 = (k + 1..n).map(|j| a[k][j] * x[j]).sum();
        x[k] = (b[k] - s) / a[k][k];
    }
    Some(x)
}
