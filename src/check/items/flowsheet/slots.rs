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
        let unit = m.get(&b.unit);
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
