//! The NaOH scrubber of a sulfuric acid plant's tail gas.

use super::towers::{check_phases, fraction, index, split_energy};
use super::{Evaluated, OpError, Params, Signature, UnitModel};
use crate::flowsheet::thermo::Thermo;
use crate::flowsheet::StreamState;

pub const SIGNATURE: Signature = Signature {
    optional: &["T_vent"],
    ..Signature::new(
        &["gas", "caustic"],
        &["vent", "liquor"],
        &["efficiency", "T_vent"],
        &["absorbed_SO2", "NaOH_excess", "T_liquor", "heat"],
    )
};

const EFFICIENCY: usize = SIGNATURE.param("efficiency");
const T_VENT: usize = SIGNATURE.param("T_vent");

/// A NaOH scrubber: `efficiency` of the gas's SO2 reacts with the caustic,
/// SO2 + NaOH -> NaHSO3 (sodium bisulfite, in solution), as far as the NaOH allows. Results:
/// the SO2 absorbed (mol/s), the NaOH fed over the SO2 to absorb less one (`NaOH_excess`,
/// negative when the caustic runs out), the liquor's temperature and the heat it took up.
/// Water exchanged with the gas is left out.
pub struct Scrubber;

impl UnitModel for Scrubber {
    fn evaluate(&self, i: &[&StreamState], p: &Params, th: &Thermo) -> Result<Evaluated, OpError> {
        let (gas, caustic) = (i[0], i[1]);
        check_phases(gas, caustic, "caustic")?;
        let (so2, naoh, nahso3) = (index(th, "SO2")?, index(th, "NaOH")?, index(th, "NaHSO3")?);
        let eff = fraction(p, EFFICIENCY, "efficiency")?;
        let want = eff * gas.flows[so2];
        let x = want.min(caustic.flows[naoh]);
        let mut vent = gas.flows.clone();
        let mut liquor = caustic.flows.clone();
        vent[so2] -= x;
        liquor[naoh] -= x;
        liquor[nahso3] += x;
        let (vent, liquor, heat) = split_energy(th, gas, caustic, vent, liquor, p.get(T_VENT))?;
        let excess = if want > 0.0 {
            caustic.flows[naoh] / want - 1.0
        } else {
            0.0
        };
        let t = liquor.t;
        Ok(Evaluated {
            outlets: vec![vent, liquor],
            results: vec![x, excess, t, heat],
        })
    }
}
