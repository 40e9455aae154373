//! Controllers: the aro-MPC controller of the thesis lowered to a robust program, and the
//! explicit control laws it yields.

pub mod aro_mpc;
pub mod closed_loop;
pub mod figures;
pub mod laws;
pub mod ode;
pub mod online_mpc;
pub mod simulate;

use crate::ir::{ControllerKind, Model, SetKind};

/// The robust programs of every aro-MPC controller a model declares, around the nominal
/// initial state of its set.
pub fn aro_controllers(model: &Model, form: aro_mpc::Formulation) -> Vec<aro_mpc::AroMpc> {
    let mut out = Vec::new();
    for c in model
        .controllers
        .iter()
        .filter(|c| c.kind == ControllerKind::AroMpc)
    {
        let Some(sys) = model.systems.iter().find(|s| s.name == c.system) else {
            continue;
        };
        let Some(set) = c
            .uncertainty
            .as_ref()
            .and_then(|u| model.uncertainty_sets.iter().find(|s| &s.name == u))
        else {
            continue;
        };
        let SetKind::BoundedFactor(bf) = &set.set else {
            continue;
        };
        out.push(aro_mpc::AroMpc::build_with(sys, c, bf, &bf.x_nominal, form));
    }
    out
}
