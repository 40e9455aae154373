//! A sulfur furnace: sulfur burnt to SO2 with the air's oxygen.

use super::{species, Evaluated, OpError, Params, Signature, UnitModel};
use crate::flowsheet::thermo::Thermo;
use crate::flowsheet::StreamState;

pub const SIGNATURE: Signature = Signature::new(
    &["air", "sulfur"],
    &["gas"],
    &["heat_loss"],
    &["T_out", "excess_O2"],
);

const HEAT_LOSS: usize = SIGNATURE.param("heat_loss");

/// A sulfur furnace: all the sulfur of both inlets burns to SO2 (S + O2 -> SO2) with the air's
/// oxygen, adiabatically but for `heat_loss`; the gas leaves at the air's pressure. Not enough
/// oxygen is an error; `excess_O2` is the oxygen left over the oxygen burnt.
pub struct SulfurBurner;

impl UnitModel for SulfurBurner {
    fn evaluate(&self, i: &[&StreamState], p: &Params, th: &Thermo) -> Result<Evaluated, OpError> {
        let (s, o2, so2) = (species(th, "S")?, species(th, "O2")?, species(th, "SO2")?);
        let (air, sulfur) = (i[0], i[1]);
        let mut n: Vec<f64> = air
            .flows
            .iter()
            .zip(&sulfur.flows)
            .map(|(a, b)| a + b)
            .collect();
        let burnt = n[s];
        if n[o2] < burnt {
            return Err(OpError::Failed(format!(
                "not enough oxygen: {:.6} mol/s of O2 for {:.6} mol/s of sulfur",
                n[o2], burnt
            )));
        }
        let heat_loss = p.get(HEAT_LOSS).unwrap_or(0.0);
        let h = th.enthalpy(air)? + th.enthalpy(sulfur)? - heat_loss;
        n[s] = 0.0;
        n[o2] -= burnt;
        n[so2] += burnt;
        let t = th.temperature(&n, h, air.t.max(sulfur.t) + 500.0)?;
        let excess = if burnt > 0.0 {
            n[o2] / burnt
        } else {
            f64::INFINITY
        };
        Ok(Evaluated {
            outlets: vec![StreamState::gas(n, t, air.p)],
            results: vec![t, excess],
        })
    }
}
