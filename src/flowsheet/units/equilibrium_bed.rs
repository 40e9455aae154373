//! An adiabatic catalytic bed run to the SO2 oxidation equilibrium.

use super::oxidation::{bed_result, Oxidation};
use super::{Evaluated, OpError, Params, Signature, UnitModel};
use crate::flowsheet::thermo::Thermo;
use crate::flowsheet::StreamState;

pub const SIGNATURE: Signature =
    Signature::new(&["feed"], &["product"], &[], &["conversion", "T_out"]);

/// An adiabatic catalytic bed run to the SO2 oxidation equilibrium.
pub struct EquilibriumBed;

impl UnitModel for EquilibriumBed {
    fn evaluate(&self, i: &[&StreamState], _: &Params, th: &Thermo) -> Result<Evaluated, OpError> {
        let ox = Oxidation::new(th)?;
        let feed = i[0];
        let h = th.enthalpy_flow(&feed.flows, feed.t)?;
        let x = ox.equilibrium(feed, h)?;
        bed_result(&ox, feed, x, h)
    }
}
