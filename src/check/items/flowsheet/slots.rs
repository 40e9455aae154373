//! The slots of block quantities, given once a flowsheet is flattened.

use crate::flowsheet::units;
use crate::ir::{self, Flowsheet, Quantity, Study};

/// Gives every block quantity of a flowsheet (its expressions' quantities, its calculators'
/// targets, its specs' varied quantities) and of the studies on it the slot the unit catalogue
/// numbers its name with: the parameter's when the block has it (given, by default, or set by
/// a calculator), else the result's. Run once the flowsheet is flattened, when every block is
/// known.
pub(super) fn resolve_slots(m: &ir::Model, fs: &Flowsheet, qs: &mut [&mut Quantity]) {
    for q in qs.iter_mut() {
        let Quantity::Block { block, field, slot } = &mut **q else {
            continue;
        };
        let Some(b) = fs.blocks.get(block.index) else {
            continue;
        };
        let unit = &m[b.unit];
        let mut given: Vec<String> = b.params.keys().cloned().collect();
        given.extend(
            b.connections
                .keys()
                .filter(|p| unit.energy_inlets.contains(p))
                .cloned(),
        );
        for c in &fs.calculators {
            if let Quantity::Block {
                block: cb,
                field: cf,
                ..
            } = &c.target
            {
                if cb.index == block.index {
                    given.push(cf.clone());
                }
            }
        }
        if let Some(f) = units::field(unit, &given, field) {
            *slot = f;
        }
    }
}

/// [`resolve_slots`] over every quantity a flowsheet holds.
pub(super) fn resolve_flowsheet_slots(m: &ir::Model, fs: &mut Flowsheet) {
    let shape = fs.clone();
    let mut qs: Vec<&mut Quantity> = fs.quantities.iter_mut().collect();
    qs.extend(fs.calculators.iter_mut().map(|c| &mut c.target));
    qs.extend(fs.specs.iter_mut().map(|s| &mut s.vary));
    resolve_slots(m, &shape, &mut qs);
}

/// [`resolve_slots`] over every quantity a study holds.
pub(super) fn resolve_study_slots(m: &ir::Model, fs: &Flowsheet, st: &mut Study) {
    let mut qs: Vec<&mut Quantity> = st.quantities.iter_mut().collect();
    qs.extend(st.vary.iter_mut().map(|v| &mut v.target));
    qs.extend(st.samples.iter_mut().map(|s| &mut s.0));
    for c in st.cases.iter_mut() {
        qs.extend(c.values.iter_mut().map(|v| &mut v.0));
    }
    resolve_slots(m, fs, &mut qs);
}

/// Resolves every `param` and output a flowsheet or a study reads or sets: a `param` to the
/// parameter it names, the flowsheet's own first (a flattened sub-flowsheet's are among them,
/// qualified), else the model's; an output to its index among the flowsheet's outputs. Run
/// last, once the model's constants are in [`ir::Model::constants`]. A name that is neither
/// stays unresolved (a study's statistic among them), which the solver reports as unknown.
pub(crate) fn resolve_params(m: &mut ir::Model) {
    let model: Vec<(String, bool)> = m
        .constants
        .iter()
        .map(|c| (c.name.clone(), c.param))
        .collect();
    let resolve = |fs: &Flowsheet, qs: Vec<&mut Quantity>| {
        for q in qs {
            match q {
                Quantity::Param { name, param } => {
                    *param = fs
                        .params
                        .iter()
                        .position(|p| p.name == *name)
                        .map(ir::ParamRef::Flowsheet)
                        .or_else(|| {
                            model
                                .iter()
                                .position(|(n, is_param)| *is_param && n == name)
                                .map(ir::ParamRef::Model)
                        })
                        .unwrap_or(ir::ParamRef::UNRESOLVED);
                }
                Quantity::Output { name, output } => {
                    *output = fs
                        .outputs
                        .iter()
                        .position(|(n, _)| n == name)
                        .unwrap_or(Quantity::UNRESOLVED_OUTPUT);
                }
                Quantity::Stream { .. } | Quantity::Block { .. } => {}
            }
        }
    };
    let ir::Model {
        flowsheets,
        studies,
        ..
    } = m;
    for st in studies.iter_mut() {
        let Some(fs) = flowsheets.get(st.flowsheet.index) else {
            continue;
        };
        let mut qs: Vec<&mut Quantity> = st.quantities.iter_mut().collect();
        qs.extend(st.vary.iter_mut().map(|v| &mut v.target));
        qs.extend(st.samples.iter_mut().map(|s| &mut s.0));
        for c in st.cases.iter_mut() {
            qs.extend(c.values.iter_mut().map(|v| &mut v.0));
        }
        resolve(fs, qs);
    }
    for fs in flowsheets.iter_mut() {
        let shape = fs.clone();
        let mut qs: Vec<&mut Quantity> = fs.quantities.iter_mut().collect();
        qs.extend(fs.calculators.iter_mut().map(|c| &mut c.target));
        qs.extend(fs.specs.iter_mut().map(|s| &mut s.vary));
        resolve(&shape, qs);
    }
}
