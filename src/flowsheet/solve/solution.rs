//! What a solve returns: the [`Solution`] with its loop and spec reports, and the blocks'
//! parameters and results by name for reports.

use super::Options;
use crate::flowsheet::graph;
use crate::flowsheet::thermo::Thermo;
use crate::flowsheet::units::{Layout, Params, Slot};
use crate::flowsheet::{Feed, FlowError, StreamState};
use crate::ir::{BlockField, Model, Quantity, StreamAttr};
use serde::Serialize;
use std::collections::BTreeMap;

/// One recycle loop (a strongly connected component with tears).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct LoopReport {
    pub blocks: Vec<String>,
    pub tears: Vec<String>,
    /// Simple cycles of the loop.
    pub cycles: usize,
    /// Whether the tear set was proven minimal by enumeration.
    pub minimal_tears: bool,
    pub converged: bool,
    /// Passes of the last convergence.
    pub iterations: usize,
    /// Passes over every convergence (specs converge the loop many times).
    pub total_iterations: usize,
    /// Largest scaled tear residual per pass of the last convergence.
    pub history: Vec<f64>,
}

/// One design spec.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct SpecReport {
    pub vary: String,
    pub vary_value: f64,
    pub value: f64,
    pub target: f64,
    pub error: f64,
    pub tolerance: f64,
    pub iterations: usize,
    pub converged: bool,
}

/// A converged (or failed) flowsheet.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Solution {
    pub flowsheet: String,
    pub converged: bool,
    pub streams: Vec<StreamState>,
    /// The power of each energy stream, W (zero for streams of material).
    pub power: Vec<f64>,
    /// Per block: its parameters as used and its results, by name (for reports; lists as
    /// `name` for the first element and `name[k]` for each).
    pub params: Vec<BTreeMap<String, f64>>,
    pub results: Vec<BTreeMap<String, f64>>,
    /// Per block: its parameters and results by slot, as `Quantity::Block` reads them.
    #[serde(skip)]
    pub param_slots: Vec<Params>,
    #[serde(skip)]
    pub result_slots: Vec<Vec<f64>>,
    pub outputs: Vec<(String, f64)>,
    pub loops: Vec<LoopReport>,
    pub specs: Vec<SpecReport>,
    /// Unit operations evaluated.
    pub unit_evaluations: usize,
    /// The design specs' Jacobian at the solution, for a solve warm-started from it.
    #[serde(skip)]
    pub spec_jacobian: Option<Vec<Vec<f64>>>,
    /// The calculation order and tears, and the options they were found with, for a solve
    /// warm-started from this one.
    #[serde(skip)]
    pub plan: Vec<graph::Component>,
    #[serde(skip)]
    pub options: Options,
    /// Wall time inside unit operations (thermodynamics included), for benchmarks; not part
    /// of the serialised result, which stays deterministic.
    #[serde(skip)]
    pub unit_seconds: f64,
    #[serde(skip)]
    pub feeds: Vec<Option<Feed>>,
    /// The parameters' values as solved (model and flowsheet parameters, by name).
    #[serde(skip)]
    pub param_values: BTreeMap<String, f64>,
    pub error: Option<FlowError>,
}

impl Solution {
    /// The value of a quantity of the solved flowsheet: a stream attribute, a block parameter
    /// or result, a named output or a parameter.
    pub fn quantity(&self, m: &Model, th: &Thermo, q: &Quantity) -> Result<f64, FlowError> {
        match q {
            Quantity::Stream {
                stream,
                attribute: StreamAttr::Power,
            } => Ok(self.power[stream.index]),
            Quantity::Stream { stream, attribute } => {
                self.streams[stream.index].attribute(attribute, m, th)
            }
            Quantity::Block { block, field, slot } => {
                slot_value(&self.param_slots, &self.result_slots, block.index, *slot)
                    .ok_or_else(|| FlowError::new(format!("`{}.{field}` has no value", block.name)))
            }
            Quantity::Output { name } => self
                .outputs
                .iter()
                .find(|(n, _)| n == name)
                .map(|o| o.1)
                .ok_or_else(|| FlowError::new(format!("output `{name}` has no value"))),
            Quantity::Param { name } => self
                .param_values
                .get(name)
                .copied()
                .ok_or_else(|| FlowError::new(format!("no parameter `{name}`"))),
        }
    }
}

/// The value of a block's parameter or result slot.
pub(super) fn slot_value(
    params: &[Params],
    results: &[Vec<f64>],
    block: usize,
    slot: BlockField,
) -> Option<f64> {
    match slot {
        BlockField::Param(i) => params.get(block)?.get(i),
        BlockField::Result(j) => results.get(block)?.get(j).copied(),
    }
}

/// A block's parameters by name, for reports: the unit's own parameters (not its energy
/// inlets), a list as `name` (its first element) and `name[k]` for each element.
pub(super) fn named_params(p: &Params, l: &Layout) -> BTreeMap<String, f64> {
    let mut out = BTreeMap::new();
    for (i, name) in l.params.iter().enumerate().take(p.len()) {
        match p.slot(i) {
            Slot::Absent => {}
            Slot::Scalar(v) => {
                out.insert(name.clone(), *v);
            }
            Slot::List(vs) => {
                if let Some(first) = vs.first() {
                    out.insert(name.clone(), *first);
                }
                for (k, v) in vs.iter().enumerate() {
                    out.insert(format!("{name}[{k}]"), *v);
                }
            }
        }
    }
    out
}

/// A block's results by name, for reports; a unit written in aro leaves out the outputs its
/// equations did not set.
pub(super) fn named_results(r: &[f64], l: &Layout, written_in_aro: bool) -> BTreeMap<String, f64> {
    l.results
        .iter()
        .zip(r)
        .filter(|(_, v)| !(written_in_aro && v.is_nan()))
        .map(|(n, v)| (n.clone(), *v))
        .collect()
}
