//! The values of the parameters a flowsheet reads and sets (`Quantity::Param`), by the
//! [`ParamRef`] the checker resolved: no name is looked up while the flowsheet runs.

use crate::ir::{Flowsheet, Model, ParamRef};

/// The model's parameters (by their index among `Model::constants`; `None` for a constant
/// that is not a `param`) and the flowsheet's own (by their index among `Flowsheet::params`).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ParamValues {
    model: Vec<Option<f64>>,
    flowsheet: Vec<Option<f64>>,
}

impl ParamValues {
    /// The values the model and the flowsheet declare (a matrix's first entry).
    pub fn new(m: &Model, fs: &Flowsheet) -> ParamValues {
        ParamValues {
            model: m
                .constants
                .iter()
                .map(|c| c.value.data.first().copied().filter(|_| c.param))
                .collect(),
            flowsheet: fs
                .params
                .iter()
                .map(|c| c.value.data.first().copied())
                .collect(),
        }
    }

    fn slot(&mut self, r: ParamRef) -> Option<&mut Option<f64>> {
        match r {
            ParamRef::Model(i) => self.model.get_mut(i),
            ParamRef::Flowsheet(i) => self.flowsheet.get_mut(i),
        }
    }

    /// The parameter's value; `None` for a reference the checker could not resolve.
    pub fn get(&self, r: ParamRef) -> Option<f64> {
        match r {
            ParamRef::Model(i) => self.model.get(i).copied().flatten(),
            ParamRef::Flowsheet(i) => self.flowsheet.get(i).copied().flatten(),
        }
    }

    /// Sets the parameter (a study's sample, a spec's or a calculator's value).
    pub fn set(&mut self, r: ParamRef, v: f64) {
        if let Some(s) = self.slot(r) {
            *s = Some(v);
        }
    }
}
