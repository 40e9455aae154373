//! Controllers: the aro-MPC controller of the thesis lowered to a robust program, and the
//! explicit control laws it yields.

#![warn(clippy::wildcard_enum_match_arm)]

pub mod aro_mpc;
pub mod closed_loop;
pub mod error;
pub mod export;
pub mod figures;
pub mod key;
pub mod laws;
pub mod ode;
pub mod online_mpc;
pub mod simulate;

pub use error::ControlError;

use crate::ir::{Controller, ControllerKind, Model, SetKind};

/// The robust program of one aro-MPC controller, around the nominal initial state of its set.
/// `Err` when the controller is not an aro-MPC controller with a bounded-factor set (which the
/// checker guarantees for every aro-MPC controller of a checked model).
pub fn aro_controller(
    model: &Model,
    c: &Controller,
    form: aro_mpc::Formulation,
) -> Result<aro_mpc::AroMpc, ControlError> {
    if c.kind != ControllerKind::AroMpc {
        return Err(ControlError::NotAroMpc {
            controller: c.name.clone(),
        });
    }
    let sys = &model[c.system];
    let set = c.uncertainty.as_ref().map(|u| &model[*u]).ok_or_else(|| {
        ControlError::NoBoundedFactor {
            controller: c.name.clone(),
            set: None,
        }
    })?;
    let SetKind::BoundedFactor(bf) = &set.set else {
        return Err(ControlError::NoBoundedFactor {
            controller: c.name.clone(),
            set: Some(set.name.clone()),
        });
    };
    Ok(aro_mpc::AroMpc::build_with(sys, c, bf, &bf.x_nominal, form))
}

/// The robust programs of every aro-MPC controller a model declares, in declaration order.
pub fn aro_controllers(
    model: &Model,
    form: aro_mpc::Formulation,
) -> Result<Vec<aro_mpc::AroMpc>, ControlError> {
    model
        .controllers
        .iter()
        .filter(|c| c.kind == ControllerKind::AroMpc)
        .map(|c| aro_controller(model, c, form))
        .collect()
}
