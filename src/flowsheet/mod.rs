//! The flowsheet backend: a checked `ir::Flowsheet` converged sequential-modularly.
//!
//! `thermo` computes ideal-gas properties from the components' data; `units` is the unit
//! catalogue (one file per unit operation: its signature beside its model); `equations`
//! evaluates units written in aro; `graph` finds the strongly connected components, their tear
//! streams and the calculation order; `solve` converges the tears with an accelerator, runs the
//! calculators on every pass and solves the design specs around the flowsheet. The result is a
//! [`Solution`] that says whether it converged, with its convergence report; the driver turns a
//! [`FlowError`] into a diagnostic.

#![warn(clippy::wildcard_enum_match_arm)]

pub mod acid;
pub mod equations;
pub mod graph;

pub mod solve;
pub mod steam;
pub mod sulfite;
pub mod thermo;
pub mod units;

use crate::base::Span;
use crate::ir::{Basis, FeedPhase, FeedSpec, Flowsheet, Model, StreamAttr};
use serde::Serialize;

pub use solve::{solve, LoopReport, Method, Options, Solution, SpecReport};

/// How a stream's properties are computed.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Phase {
    /// An ideal-gas mixture (a species with liquid data only, molten sulfur, stays liquid in it).
    Vapour,
    /// A liquid solution: the species' liquid data and the mixing enthalpies of sulfuric acid
    /// and oleum.
    Liquid,
    /// Pure water or steam by IAPWS-IF97, liquid, vapour or both (`vf`).
    Water,
}

impl Phase {
    pub fn name(self) -> &'static str {
        match self {
            Phase::Vapour => "vapour",
            Phase::Liquid => "liquid",
            Phase::Water => "water",
        }
    }
}

/// The state of a stream: component molar flows (mol/s, indexed like `Model::components`),
/// temperature (K), pressure (Pa), phase and vapour fraction (molar; 1 for a gas, 0 for a
/// liquid, from IAPWS-IF97 for water, where a two-phase state is at the saturation
/// temperature).
#[derive(Debug, PartialEq, Serialize)]
pub struct StreamState {
    pub flows: Vec<f64>,
    pub t: f64,
    pub p: f64,
    pub phase: Phase,
    pub vf: f64,
}

/// `clone_from` reuses the flows' allocation: the solver's memo of inlet states is rewritten
/// on every evaluation.
impl Clone for StreamState {
    fn clone(&self) -> StreamState {
        StreamState {
            flows: self.flows.clone(),
            t: self.t,
            p: self.p,
            phase: self.phase,
            vf: self.vf,
        }
    }

    fn clone_from(&mut self, other: &StreamState) {
        self.flows.clone_from(&other.flows);
        self.t = other.t;
        self.p = other.p;
        self.phase = other.phase;
        self.vf = other.vf;
    }
}

impl StreamState {
    /// Total molar flow, mol/s.
    pub fn total(&self) -> f64 {
        self.flows.iter().sum()
    }

    pub fn empty(n: usize, t: f64, p: f64) -> StreamState {
        StreamState::gas(vec![0.0; n], t, p)
    }

    /// A gas stream.
    pub fn gas(flows: Vec<f64>, t: f64, p: f64) -> StreamState {
        StreamState {
            flows,
            t,
            p,
            phase: Phase::Vapour,
            vf: 1.0,
        }
    }

    /// Mass flow, kg/s, from the thermodynamics' molar masses.
    pub fn mass_flow_of(&self, th: &thermo::Thermo) -> f64 {
        self.flows
            .iter()
            .zip(&th.species)
            .map(|(n, s)| n * s.molar_mass)
            .sum()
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
                .enthalpy(self)
                .map_err(|e| FlowError::new(e.to_string()))?,
            StreamAttr::VaporFraction => self.vf,
            StreamAttr::Power => {
                return Err(FlowError::new(
                    "`power` is the attribute of an energy stream",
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
    pub phase: FeedPhase,
    /// The composition as declared (on `declared_basis`): the proportions of the other
    /// components when a set fraction has left none.
    pub declared: Vec<f64>,
    pub declared_basis: Basis,
}

/// Why a fraction cannot be set on a feed.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum NoRest {
    /// The feed holds, and declared, no other component to make up the rest.
    Nothing,
    /// The value is not a fraction (outside [0, 1], or not a number).
    OutOfRange,
}

/// A pure-water feed whose declared phase its temperature and pressure contradict.
#[derive(Clone, Debug, PartialEq)]
pub struct PhaseMismatch {
    pub declared: FeedPhase,
    /// K and Pa.
    pub t: f64,
    pub p: f64,
}

impl std::fmt::Display for PhaseMismatch {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let (said, is) = match self.declared {
            FeedPhase::Liquid => ("liquid", "steam"),
            FeedPhase::Vapour | FeedPhase::Computed => ("vapour", "liquid"),
        };
        write!(
            f,
            "the feed is declared {said}, but water at {:.2} K and {:.4} bar is {is}",
            self.t,
            self.p / 1e5
        )
    }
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
            declared: fractions.clone(),
            declared_basis: spec.fraction_basis,
            fractions,
            fraction_basis: spec.fraction_basis,
            phase: spec.phase,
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
        let flows: Vec<f64> = x.iter().map(|xi| xi * total).collect();
        // Pure water (by composition, also at zero flow) is water or steam by IAPWS-IF97.
        let water = x
            .iter()
            .zip(&m.components)
            .all(|(f, c)| *f == 0.0 || c.formula == "H2O" && !c.liquid.is_empty())
            && x.iter().any(|f| *f > 0.0);
        let all_gas = flows
            .iter()
            .zip(&m.components)
            .all(|(f, c)| *f == 0.0 || !c.ideal_gas.is_empty());
        let phase = match self.phase {
            _ if water => Phase::Water,
            FeedPhase::Vapour => Phase::Vapour,
            FeedPhase::Liquid => Phase::Liquid,
            FeedPhase::Computed if all_gas => Phase::Vapour,
            FeedPhase::Computed => Phase::Liquid,
        };
        let vf = match phase {
            Phase::Vapour => 1.0,
            Phase::Liquid => 0.0,
            Phase::Water => {
                let t_sat = steam::t_sat(self.p).unwrap_or(steam::T_CRIT);
                if self.t > t_sat {
                    1.0
                } else if self.t < t_sat {
                    0.0
                } else if self.phase == FeedPhase::Vapour {
                    1.0
                } else {
                    0.0
                }
            }
        };
        StreamState {
            flows,
            t: self.t,
            p: self.p,
            phase,
            vf,
        }
    }

    /// Whether the declared phase agrees with the state: a pure-water feed declared liquid
    /// must be below its saturation temperature, one declared vapour above it.
    pub fn check_phase(&self, m: &Model) -> Result<(), PhaseMismatch> {
        let st = self.state(m);
        let declared = match (self.phase, st.phase, st.vf) {
            (FeedPhase::Liquid, Phase::Water, v) if v > 0.0 => FeedPhase::Liquid,
            (FeedPhase::Vapour, Phase::Water, v) if v < 1.0 => FeedPhase::Vapour,
            _ => return Ok(()),
        };
        Err(PhaseMismatch {
            declared,
            t: self.t,
            p: self.p,
        })
    }

    /// Sets a settable attribute: T, P, mass or molar flow (keeping the composition), or a
    /// component's mole or mass fraction (the others renormalised, see [`Feed::set_fraction`]).
    pub fn set(&mut self, a: &StreamAttr, v: f64, m: &Model) -> Result<(), NoRest> {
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
            StreamAttr::MoleFraction(c) => return self.set_fraction(c.index, v, Basis::Mole, m),
            StreamAttr::MassFraction(c) => return self.set_fraction(c.index, v, Basis::Mass, m),
            StreamAttr::VaporFraction
            | StreamAttr::EnthalpyFlow
            | StreamAttr::Power
            | StreamAttr::ComponentFlow(_) => {}
        }
        Ok(())
    }

    /// Sets the whole composition: component index and fraction on `basis` (the rest zero).
    pub fn set_composition(&mut self, basis: Basis, fractions: &[(usize, f64)]) {
        self.fractions.iter_mut().for_each(|x| *x = 0.0);
        for &(i, x) in fractions {
            if let Some(f) = self.fractions.get_mut(i) {
                *f = x;
            }
        }
        self.fraction_basis = basis;
    }

    /// The fractions on `basis`, summing to one (zero for an empty composition).
    fn fractions_on(&self, basis: Basis, m: &Model) -> Vec<f64> {
        let raw: Vec<f64> = match (basis, self.fraction_basis) {
            (Basis::Mole, _) => return self.mole_fractions(m),
            (Basis::Mass, Basis::Mass) => self.fractions.clone(),
            (Basis::Mass, Basis::Mole) => self
                .fractions
                .iter()
                .zip(&m.components)
                .map(|(x, c)| x * c.molar_mass)
                .collect(),
        };
        let s: f64 = raw.iter().sum();
        raw.iter()
            .map(|x| if s > 0.0 { x / s } else { 0.0 })
            .collect()
    }

    /// Sets component `i`'s fraction on `basis` to `v`, in [0, 1]; the other components keep
    /// their proportions among themselves and make up the rest, `1 - v`: their present
    /// proportions, or the feed's declared ones when none is left (after a fraction of one).
    /// The feed's flow stays on its own basis (a feed given by mass keeps its mass flow).
    /// Refused for a value outside [0, 1] and when no other component was ever present.
    fn set_fraction(&mut self, i: usize, v: f64, basis: Basis, m: &Model) -> Result<(), NoRest> {
        if !(0.0..=1.0).contains(&v) {
            return Err(NoRest::OutOfRange);
        }
        let mut f = self.fractions_on(basis, m);
        let mut rest: Vec<f64> = f.clone();
        rest[i] = 0.0;
        if rest.iter().sum::<f64>() <= 0.0 {
            let declared = Feed {
                fractions: self.declared.clone(),
                fraction_basis: self.declared_basis,
                ..self.clone()
            };
            rest = declared.fractions_on(basis, m);
            rest[i] = 0.0;
        }
        let others: f64 = rest.iter().sum();
        if others <= 0.0 {
            if v < 1.0 {
                return Err(NoRest::Nothing);
            }
            rest.iter_mut().for_each(|x| *x = 0.0);
        }
        for (k, x) in f.iter_mut().enumerate() {
            *x = if k == i {
                v
            } else if others > 0.0 {
                rest[k] * (1.0 - v) / others
            } else {
                0.0
            };
        }
        self.fractions = f;
        self.fraction_basis = basis;
        Ok(())
    }

    pub fn get(&self, a: &StreamAttr, m: &Model) -> Option<f64> {
        let st = self.state(m);
        match a {
            StreamAttr::T => Some(self.t),
            StreamAttr::P => Some(self.p),
            StreamAttr::MassFlow => Some(st.mass_flow(m)),
            StreamAttr::MolarFlow => Some(st.total()),
            StreamAttr::MoleFraction(c) => self.fractions_on(Basis::Mole, m).get(c.index).copied(),
            StreamAttr::MassFraction(c) => self.fractions_on(Basis::Mass, m).get(c.index).copied(),
            StreamAttr::VaporFraction
            | StreamAttr::EnthalpyFlow
            | StreamAttr::Power
            | StreamAttr::ComponentFlow(_) => None,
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
