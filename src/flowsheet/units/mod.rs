//! The unit catalogue: one file per unit operation, each holding the unit's signature (ports,
//! parameters, modes, results) beside its model, as BioSTEAM keeps `_mixer.py` with its
//! `_run`. The checker holds `unit` declarations to these signatures ([`signature`]) and
//! resolves `B1.duty` to a parameter or result slot by them ([`field`]); the solver evaluates
//! blocks through [`model`]. A block's parameters reach its model by position ([`Params`],
//! read once per evaluation into the unit's own typed parameters) and its results leave by
//! position, named by the signature.
//!
//! Adding a unit: ARCHITECTURE.md, "Adding a unit operation".

mod absorber;
mod compressor;
mod conversion_reactor;
mod converter_bed;
mod cooling_tower;
mod deaerator;
mod equilibrium_bed;
mod heat_exchanger;
mod heater;
mod mixer;
mod multi_splitter;
mod naoh_scrubber;
pub(super) mod oxidation;
mod pump;
mod splitter;
mod steam_drum;
mod sulfur_burner;
pub(super) mod towers;

pub use splitter::{FLOW_A as SPLITTER_FLOW_A, SHORTFALL as SPLITTER_SHORTFALL};

use super::thermo::{Thermo, ThermoError};
use super::StreamState;
use crate::ir::{Implementation, UnitOp};

/// What a Rust unit computes from and into: the ports, parameters and results a `unit` naming
/// it must declare (parameters and results in SI, `absolute` for a temperature).
#[derive(Debug)]
pub struct Signature {
    pub inlets: &'static [&'static str],
    pub outlets: &'static [&'static str],
    pub params: &'static [&'static str],
    /// What the unit computes, in the order its model returns them; a `unit` may declare any
    /// of them. A block's energy outlets follow these in [`Evaluated::results`].
    pub results: &'static [&'static str],
    /// Groups of parameters of which a block gives exactly one (a heater by its outlet
    /// temperature or by its duty): the unit's mode.
    pub one_of: &'static [&'static [&'static str]],
    /// Ports that take a list of streams (a mixer's feeds).
    pub many: &'static [&'static str],
    /// Energy ports: an inlet's power sets the parameter slot of its name (after the
    /// parameters), an outlet carries the result of its name (after the results); both may be
    /// left unconnected.
    pub energy_inlets: &'static [&'static str],
    pub energy_outlets: &'static [&'static str],
    /// Parameters without a default that a block may leave out: the implementation then
    /// computes them (a tower's vent at the liquid's temperature).
    pub optional: &'static [&'static str],
}

const fn same(a: &str, b: &str) -> bool {
    let (a, b) = (a.as_bytes(), b.as_bytes());
    if a.len() != b.len() {
        return false;
    }
    let mut i = 0;
    while i < a.len() {
        if a[i] != b[i] {
            return false;
        }
        i += 1;
    }
    true
}

const fn position(names: &[&str], name: &str) -> Option<usize> {
    let mut i = 0;
    while i < names.len() {
        if same(names[i], name) {
            return Some(i);
        }
        i += 1;
    }
    None
}

impl Signature {
    /// A signature with these ports, parameters and results, and no modes, lists, energy
    /// ports or optional parameters.
    pub const fn new(
        inlets: &'static [&'static str],
        outlets: &'static [&'static str],
        params: &'static [&'static str],
        results: &'static [&'static str],
    ) -> Signature {
        Signature {
            inlets,
            outlets,
            params,
            results,
            one_of: &[],
            many: &[],
            energy_inlets: &[],
            energy_outlets: &[],
            optional: &[],
        }
    }

    /// The group a parameter belongs to, if any.
    pub fn group(&self, param: &str) -> Option<&'static [&'static str]> {
        self.one_of.iter().copied().find(|g| g.contains(&param))
    }

    /// The slot of a parameter or energy inlet, at compile time (a name the signature lacks
    /// does not compile).
    pub const fn param(&self, name: &str) -> usize {
        match position(self.params, name) {
            Some(i) => i,
            None => match position(self.energy_inlets, name) {
                Some(i) => self.params.len() + i,
                None => panic!("no such parameter in the signature"),
            },
        }
    }

    /// The slot of a result or energy outlet, at compile time.
    pub const fn result(&self, name: &str) -> usize {
        match position(self.results, name) {
            Some(i) => i,
            None => match position(self.energy_outlets, name) {
                Some(i) => self.results.len() + i,
                None => panic!("no such result in the signature"),
            },
        }
    }

    /// How many values a model returns: its results, then its energy outlets.
    pub const fn result_count(&self) -> usize {
        self.results.len() + self.energy_outlets.len()
    }
}

/// The signature of a Rust unit (`Equations` has none: its ports and parameters are the ones
/// it declares).
pub fn signature(i: Implementation) -> &'static Signature {
    match i {
        Implementation::Heater => &heater::SIGNATURE,
        Implementation::Compressor => &compressor::SIGNATURE,
        Implementation::HeatExchanger => &heat_exchanger::SIGNATURE,
        Implementation::Mixer => &mixer::SIGNATURE,
        Implementation::Splitter => &splitter::SIGNATURE,
        Implementation::MultiSplitter => &multi_splitter::SIGNATURE,
        Implementation::SulfurBurner => &sulfur_burner::SIGNATURE,
        Implementation::ConverterBed => &converter_bed::SIGNATURE,
        Implementation::EquilibriumBed => &equilibrium_bed::SIGNATURE,
        Implementation::ConversionReactor => &conversion_reactor::SIGNATURE,
        Implementation::Absorber => &absorber::SIGNATURE,
        Implementation::NaohScrubber => &naoh_scrubber::SIGNATURE,
        Implementation::Pump => &pump::SIGNATURE,
        Implementation::SteamDrum => &steam_drum::SIGNATURE,
        Implementation::Deaerator => &deaerator::SIGNATURE,
        Implementation::CoolingTower => &cooling_tower::SIGNATURE,
        Implementation::Equations => &EQUATIONS,
    }
}

/// Inlets and outlets in the order the backend passes them: the Rust implementation's, or as
/// declared for a unit written in aro.
pub fn ports(u: &UnitOp) -> (Vec<&str>, Vec<&str>) {
    match (&u.equations, u.implementation) {
        (None, imp) if imp != Implementation::Equations => {
            let s = signature(imp);
            (s.inlets.to_vec(), s.outlets.to_vec())
        }
        _ => (
            u.inlets.iter().map(String::as_str).collect(),
            u.outlets.iter().map(String::as_str).collect(),
        ),
    }
}

/// Its ports and parameters are the ones it declares; see [`ports`].
const EQUATIONS: Signature = Signature::new(&[], &[], &[], &[]);

/// The model behind an implementation.
pub fn model(i: Implementation) -> &'static dyn UnitModel {
    match i {
        Implementation::Heater => &heater::Heater,
        Implementation::Compressor => &compressor::Compressor,
        Implementation::HeatExchanger => &heat_exchanger::HeatExchanger,
        Implementation::Mixer => &mixer::Mixer,
        Implementation::Splitter => &splitter::Splitter,
        Implementation::MultiSplitter => &multi_splitter::MultiSplitter,
        Implementation::SulfurBurner => &sulfur_burner::SulfurBurner,
        Implementation::ConverterBed => &converter_bed::KineticBed,
        Implementation::EquilibriumBed => &equilibrium_bed::EquilibriumBed,
        Implementation::ConversionReactor => &conversion_reactor::ConversionReactor,
        Implementation::Absorber => &absorber::Absorber,
        Implementation::NaohScrubber => &naoh_scrubber::Scrubber,
        Implementation::Pump => &pump::Pump,
        Implementation::SteamDrum => &steam_drum::SteamDrum,
        Implementation::Deaerator => &deaerator::Deaerator,
        Implementation::CoolingTower => &cooling_tower::CoolingTower,
        // Evaluated by `equations`, which needs the unit's equations.
        Implementation::Equations => {
            &Unavailable("a unit written in aro is evaluated from its equations")
        }
    }
}

/// A unit operation's model.
pub trait UnitModel {
    /// Outlets and results from the inlets (in the implementation's port order) and the
    /// block's parameters (by slot).
    fn evaluate(
        &self,
        inlets: &[&StreamState],
        p: &Params,
        th: &Thermo,
    ) -> Result<Evaluated, OpError>;
}

/// The outlet pressure after a pressure drop `dp` (the parameter `name`, 0 when absent), which
/// must leave a positive pressure.
pub(super) fn after_drop(p_in: f64, dp: Option<f64>, name: &str) -> Result<f64, OpError> {
    let dp = dp.unwrap_or(0.0);
    if !(dp >= 0.0 && dp < p_in) {
        return Err(OpError::Param {
            name: name.into(),
            reason: format!(
                "({dp} Pa) must be at least 0 and below the inlet pressure ({p_in} Pa)"
            ),
        });
    }
    Ok(p_in - dp)
}

/// The index of a species by its component name.
pub(super) fn species(th: &Thermo, name: &'static str) -> Result<usize, OpError> {
    th.species
        .iter()
        .position(|s| s.name == name)
        .ok_or(OpError::MissingComponent { component: name })
}

struct Unavailable(&'static str);

impl UnitModel for Unavailable {
    fn evaluate(&self, _: &[&StreamState], _: &Params, _: &Thermo) -> Result<Evaluated, OpError> {
        Err(OpError::NotAvailable { reason: self.0 })
    }
}

/// Why a unit could not be computed.
#[derive(Clone, Debug, PartialEq)]
pub enum OpError {
    Thermo(ThermoError),
    /// A parameter outside what the unit accepts.
    Param {
        name: String,
        reason: String,
    },
    /// A component the unit needs is not declared.
    MissingComponent {
        component: &'static str,
    },
    /// The unit's model is not in this version of the backend.
    NotAvailable {
        reason: &'static str,
    },
    /// Anything else, in words.
    Failed(String),
}

impl From<ThermoError> for OpError {
    fn from(e: ThermoError) -> OpError {
        OpError::Thermo(e)
    }
}

impl std::fmt::Display for OpError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            OpError::Thermo(e) => write!(f, "{e}"),
            OpError::Param { name, reason } => write!(f, "parameter `{name}` {reason}"),
            OpError::MissingComponent { component } => {
                write!(
                    f,
                    "the unit needs component `{component}`, which the model does not declare"
                )
            }
            OpError::NotAvailable { reason } => f.write_str(reason),
            OpError::Failed(s) => f.write_str(s),
        }
    }
}

/// One parameter slot of a block: a number, a list (`fractions: [0.2, 0.8]`), or nothing where
/// the block leaves the parameter out (the other members of its mode group, an optional
/// parameter, an energy inlet left unconnected).
#[derive(Clone, Debug, PartialEq)]
pub enum Slot {
    Absent,
    Scalar(f64),
    List(Vec<f64>),
}

/// A block's parameters by slot: the unit's parameters in its order, then its energy inlets
/// (SI values). The checker fills the slots a block gives and the defaults; calculators,
/// specs and studies set them by slot as the solver runs.
#[derive(Debug, PartialEq, Default)]
pub struct Params {
    slots: Vec<Slot>,
}

/// `clone_from` reuses the allocations (see [`StreamState`]'s).
impl Clone for Params {
    fn clone(&self) -> Params {
        Params {
            slots: self.slots.clone(),
        }
    }

    fn clone_from(&mut self, other: &Params) {
        self.slots.clone_from(&other.slots);
    }
}

impl Params {
    /// `n` empty slots.
    pub fn empty(n: usize) -> Params {
        Params {
            slots: vec![Slot::Absent; n],
        }
    }

    pub fn len(&self) -> usize {
        self.slots.len()
    }

    pub fn is_empty(&self) -> bool {
        self.slots.is_empty()
    }

    /// The value of a slot (a list's first element), if it has one.
    pub fn get(&self, i: usize) -> Option<f64> {
        match self.slots.get(i)? {
            Slot::Absent => None,
            Slot::Scalar(v) => Some(*v),
            Slot::List(v) => v.first().copied(),
        }
    }

    /// The values of a slot: a list's elements, a number as a list of one, empty when absent.
    pub fn list(&self, i: usize) -> &[f64] {
        match self.slots.get(i) {
            Some(Slot::Scalar(v)) => std::slice::from_ref(v),
            Some(Slot::List(v)) => v,
            Some(Slot::Absent) | None => &[],
        }
    }

    /// The value of a slot the unit cannot do without.
    pub fn require(&self, i: usize, name: &str) -> Result<f64, OpError> {
        self.get(i).ok_or_else(|| OpError::Param {
            name: name.to_string(),
            reason: "is not set".to_string(),
        })
    }

    /// Sets a slot to a number (growing the slots if a unit written in aro reads more).
    pub fn set(&mut self, i: usize, v: f64) {
        if i >= self.slots.len() {
            self.slots.resize(i + 1, Slot::Absent);
        }
        self.slots[i] = Slot::Scalar(v);
    }

    /// Sets a slot to the values of a parameter as the checker gives them (a list of one is
    /// a number).
    pub fn set_values(&mut self, i: usize, values: &[f64]) {
        if i >= self.slots.len() {
            self.slots.resize(i + 1, Slot::Absent);
        }
        self.slots[i] = match values {
            [] => Slot::Absent,
            [v] => Slot::Scalar(*v),
            vs => Slot::List(vs.to_vec()),
        };
    }

    pub fn slot(&self, i: usize) -> &Slot {
        self.slots.get(i).unwrap_or(&Slot::Absent)
    }
}

/// What a unit computed: outlets in the implementation's port order, and its results by slot
/// (the signature's results, then its energy outlets; for a unit written in aro, the slots of
/// [`Layout::results`]).
#[derive(Debug, PartialEq)]
pub struct Evaluated {
    pub outlets: Vec<StreamState>,
    pub results: Vec<f64>,
}

/// `clone_from` reuses the allocations (see [`StreamState`]'s).
impl Clone for Evaluated {
    fn clone(&self) -> Evaluated {
        Evaluated {
            outlets: self.outlets.clone(),
            results: self.results.clone(),
        }
    }

    fn clone_from(&mut self, other: &Evaluated) {
        self.outlets.clone_from(&other.outlets);
        self.results.clone_from(&other.results);
    }
}

/// The slots of a unit: the names of its parameter slots and of its result slots, in order.
#[derive(Clone, Debug, PartialEq)]
pub struct Layout {
    pub params: Vec<String>,
    pub results: Vec<String>,
}

/// The slots of a unit, Rust or written in aro: parameters then energy inlets; results then
/// energy outlets (for a unit written in aro, its outputs in the order its equations compute
/// them, then its unknowns).
pub fn layout(u: &UnitOp) -> Layout {
    match (&u.equations, u.implementation) {
        (Some(eq), _) => {
            let mut results: Vec<String> = Vec::new();
            for (target, _) in &eq.steps {
                if let crate::ir::UnitTarget::Output { name } = target {
                    if !results.contains(name) {
                        results.push(name.clone());
                    }
                }
            }
            for (name, _) in &eq.unknowns {
                if !results.contains(name) {
                    results.push(name.clone());
                }
            }
            Layout {
                params: u
                    .params
                    .iter()
                    .map(|p| p.name.clone())
                    .chain(u.energy_inlets.iter().cloned())
                    .collect(),
                results,
            }
        }
        (None, imp) => {
            let s = signature(imp);
            Layout {
                params: s
                    .params
                    .iter()
                    .chain(s.energy_inlets)
                    .map(|x| x.to_string())
                    .collect(),
                results: s
                    .results
                    .iter()
                    .chain(s.energy_outlets)
                    .map(|x| x.to_string())
                    .collect(),
            }
        }
    }
}

/// What `B.name` in an expression reads or sets: the parameter slot when the block has the
/// parameter (given, by default, or a parameter the unit computes nothing under the same
/// name), else the result slot of that name. `given` lists the parameters the block has.
pub fn field(u: &UnitOp, given: &[String], name: &str) -> Option<crate::ir::BlockField> {
    let l = layout(u);
    let param = l.params.iter().position(|p| p == name);
    let result = l.results.iter().position(|r| r == name);
    match (param, result) {
        (Some(i), _) if given.iter().any(|g| g == name) => Some(crate::ir::BlockField::Param(i)),
        (Some(i), None) => Some(crate::ir::BlockField::Param(i)),
        (_, Some(j)) => Some(crate::ir::BlockField::Result(j)),
        (None, None) => None,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every Rust unit's slots are distinct names, and its modes, lists, energy ports and
    /// optional parameters are among its parameters and ports.
    #[test]
    fn signatures_are_consistent() {
        for imp in Implementation::ALL {
            let s = signature(imp);
            let slots: Vec<&str> = s.params.iter().chain(s.energy_inlets).copied().collect();
            for (k, a) in slots.iter().enumerate() {
                assert!(!slots[k + 1..].contains(a), "{imp:?}: `{a}` twice");
            }
            for g in s.one_of {
                for p in *g {
                    assert!(slots.contains(p), "{imp:?}: mode `{p}` is no parameter");
                }
            }
            for p in s.optional {
                assert!(s.params.contains(p), "{imp:?}: optional `{p}`");
            }
            for p in s.many {
                assert!(
                    s.inlets.contains(p) || s.outlets.contains(p),
                    "{imp:?}: list port `{p}`"
                );
            }
        }
    }
}
