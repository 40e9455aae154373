//! A drying or absorption tower of a sulfuric acid plant.

use super::towers::{check_phases, fraction, index, split_energy};
use super::{Evaluated, OpError, Params, Signature, UnitModel};
use crate::flowsheet::thermo::Thermo;
use crate::flowsheet::StreamState;

pub const SIGNATURE: Signature = Signature {
    optional: &["T_vent"],
    ..Signature::new(
        &["gas", "acid"],
        &["vent", "product"],
        &["so3_efficiency", "h2o_efficiency", "T_vent"],
        &[
            "absorbed_SO3",
            "absorbed_H2O",
            "T_product",
            "strength",
            "free_SO3",
            "heat",
        ],
    )
};

const SO3_EFFICIENCY: usize = SIGNATURE.param("so3_efficiency");
const H2O_EFFICIENCY: usize = SIGNATURE.param("h2o_efficiency");
const T_VENT: usize = SIGNATURE.param("T_vent");

/// A drying or absorption tower: `h2o_efficiency` of the gas's water and `so3_efficiency` of
/// its SO3 go into the acid (with any acid mist), where SO3 and water react to H2SO4; free SO3
/// beyond the acid's water makes oleum. Results: what was absorbed (mol/s), the product's
/// temperature, its strength (mass fraction of H2SO4) and free SO3 (mass fraction), and the
/// heat the acid took up (W; what its cooler must remove to return it to the inlet
/// temperature).
pub struct Absorber;

impl UnitModel for Absorber {
    fn evaluate(&self, i: &[&StreamState], p: &Params, th: &Thermo) -> Result<Evaluated, OpError> {
        let (gas, acid) = (i[0], i[1]);
        check_phases(gas, acid, "acid")?;
        let (so3, h2so4) = (index(th, "SO3")?, index(th, "H2SO4")?);
        let h2o = index(th, "H2O").ok();
        let (e_s, e_w) = (
            fraction(p, SO3_EFFICIENCY, "so3_efficiency")?,
            fraction(p, H2O_EFFICIENCY, "h2o_efficiency")?,
        );
        let mut vent = gas.flows.clone();
        let mut liquid = acid.flows.clone();
        let a = e_s * gas.flows[so3];
        vent[so3] -= a;
        liquid[so3] += a;
        let mut b = 0.0;
        if let Some(w) = h2o {
            b = e_w * gas.flows[w];
            vent[w] -= b;
            liquid[w] += b;
        }
        // Acid mist and anything else that is no gas stays in the liquid.
        for (k, sp) in th.species.iter().enumerate() {
            if !sp.is_gas() && vent[k] > 0.0 {
                liquid[k] += vent[k];
                vent[k] = 0.0;
            }
        }
        let liquid = th.react_liquid(liquid);
        let (vent, product, heat) = split_energy(th, gas, acid, vent, liquid, p.get(T_VENT))?;
        let mass = product.mass_flow_of(th);
        let w = |k: usize| {
            if mass > 0.0 {
                product.flows[k] * th.species[k].molar_mass / mass
            } else {
                0.0
            }
        };
        // In the order of the signature's results.
        let results = vec![a, b, product.t, w(h2so4), w(so3), heat];
        Ok(Evaluated {
            outlets: vec![vent, product],
            results,
        })
    }
}
