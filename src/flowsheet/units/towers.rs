//! Gas-liquid contactors with their chemistry: the drying and absorption towers of a
//! sulfuric acid plant (water and SO3 into sulfuric acid or oleum) and the NaOH scrubber
//! (SO2 + NaOH -> NaHSO3). Each is adiabatic and counter-current: the gas leaves at the
//! temperature of the liquid it meets at the top (or at `T_vent`), and the liquid takes the
//! heat of absorption, reaction and mixing. What is absorbed is set by an efficiency (the
//! fraction of the gas's species taken up), the figure plant data give; mass balances close
//! exactly, energy balances to the temperature solve's tolerance.

use super::{OpError, Params};
use crate::flowsheet::thermo::Thermo;
use crate::flowsheet::{Phase, StreamState};

pub(super) fn index(th: &Thermo, formula: &'static str) -> Result<usize, OpError> {
    th.species
        .iter()
        .position(|s| s.formula == formula)
        .ok_or(OpError::MissingComponent { component: formula })
}

pub(super) fn fraction(p: &Params, slot: usize, name: &str) -> Result<f64, OpError> {
    let f = p.require(slot, name)?;
    if !(0.0..=1.0).contains(&f) {
        return Err(OpError::Param {
            name: name.into(),
            reason: format!("is {f}, outside [0, 1]"),
        });
    }
    Ok(f)
}

pub(super) fn check_phases(
    gas: &StreamState,
    liquid: &StreamState,
    what: &str,
) -> Result<(), OpError> {
    if gas.total() > 0.0 && gas.phase != Phase::Vapour {
        return Err(OpError::Failed(format!(
            "the gas inlet is {}, not a gas",
            gas.phase.name()
        )));
    }
    let liquid_ok =
        liquid.phase == Phase::Liquid || liquid.phase == Phase::Water && liquid.vf <= 0.0;
    if liquid.total() > 0.0 && !liquid_ok {
        return Err(OpError::Failed(format!(
            "the {what} inlet is not a liquid (declare its feed `phase: liquid`)"
        )));
    }
    Ok(())
}

/// The vent at `t_vent` (else the liquid inlet's temperature) and the liquid with the rest of
/// the enthalpy; the heat is what the liquid took up over staying at its inlet temperature.
pub(super) fn split_energy(
    th: &Thermo,
    gas: &StreamState,
    liquid: &StreamState,
    vent: Vec<f64>,
    product: Vec<f64>,
    t_vent: Option<f64>,
) -> Result<(StreamState, StreamState, f64), OpError> {
    let h_in = th.enthalpy(gas)? + th.enthalpy(liquid)?;
    let t_liquid = if liquid.total() > 0.0 {
        liquid.t
    } else {
        gas.t
    };
    let t_vent = t_vent.unwrap_or(t_liquid);
    let vent = StreamState::gas(vent, t_vent, gas.p);
    let h_vent = th.enthalpy(&vent)?;
    let phase = th.liquid_phase(&product);
    let out = th.with_enthalpy(product.clone(), liquid.p, phase, h_in - h_vent, t_liquid)?;
    let at_inlet_t = th.state_at(&product, liquid.p, phase, t_liquid, 0.0);
    let heat = h_in - h_vent - th.enthalpy(&at_inlet_t)?;
    Ok((vent, out, heat))
}
