//! The NaOH scrubber of a sulfuric acid plant's tail gas.

use super::towers::{check_phases, fraction, index, split_energy};
use super::{Evaluated, OpError, Params, Signature, UnitModel};
use crate::flowsheet::thermo::Thermo;
use crate::flowsheet::{steam, StreamState};

pub const SIGNATURE: Signature = Signature {
    optional: &["T_vent"],
    ..Signature::new(
        &["gas", "caustic"],
        &["vent", "liquor"],
        &["efficiency", "T_vent", "water_saturation"],
        &["absorbed_SO2", "NaOH_excess", "T_liquor", "heat"],
    )
};

const EFFICIENCY: usize = SIGNATURE.param("efficiency");
const T_VENT: usize = SIGNATURE.param("T_vent");
const WATER_SATURATION: usize = SIGNATURE.param("water_saturation");

/// A NaOH scrubber: `efficiency` of the gas's SO2 reacts with the caustic,
/// SO2 + NaOH -> NaHSO3 (sodium bisulfite, in solution), as far as the NaOH allows. Results:
/// the SO2 absorbed (mol/s), the NaOH fed over the SO2 to absorb less one (`NaOH_excess`,
/// negative when the caustic runs out), the liquor's temperature and the heat it took up.
/// Water evaporates from the liquor into the gas (or condenses from it) until the vent's water
/// is `water_saturation` of saturation at the vent's temperature, by Raoult's law on the
/// liquor's water (`x_w p_sat(T)`, IAPWS-IF97): with 1, a scrubber without a cooler on its
/// pump-around settles near the gas's adiabatic saturation temperature, as a wet scrubber
/// does; with 0 (the default) no water crosses.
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
        let saturation = fraction(p, WATER_SATURATION, "water_saturation")?;
        let t_vent = p.get(T_VENT);
        let (vent, liquor, heat) =
            match (saturation > 0.0 && liquor.iter().sum::<f64>() > 0.0, t_vent) {
                (false, _) => split_energy(th, gas, caustic, vent, liquor, t_vent)?,
                (true, Some(t)) => {
                    evaporate(th, &mut vent, &mut liquor, saturation, t, gas.p)?;
                    split_energy(th, gas, caustic, vent, liquor, t_vent)?
                }
                (true, None) => saturate(th, gas, caustic, vent, liquor, saturation)?,
            };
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

/// Moves water between the liquor and the vent (at `t` and `p`) so that the vent's water is
/// `saturation` of `x_w p_sat(t) / p`, `x_w` the leaving liquor's, as far as the liquor's water
/// (or the gas's) allows.
fn evaporate(
    th: &Thermo,
    vent: &mut [f64],
    liquor: &mut [f64],
    saturation: f64,
    t: f64,
    p: f64,
) -> Result<(), OpError> {
    let w = index(th, "H2O")?;
    let p_sat = steam::p_sat(t).map_err(|e| {
        OpError::Failed(format!("the vent's water saturation at {t:.2} K: {}", e.0))
    })?;
    let (v_total, l_total) = (vent.iter().sum::<f64>(), liquor.iter().sum::<f64>());
    if v_total <= 0.0 || l_total <= 0.0 {
        return Ok(());
    }
    // The vent's water fraction less its target, with `m` moved into the vent: increasing in
    // `m` (the vent gains water, the liquor's water fraction falls), so bisection on
    // [-V_w, L_w] finds the root, or the end the clamp holds. At most 99 % water in the vent:
    // a liquor at its boiling point would otherwise evaporate without bound.
    let gap = |m: f64| {
        let rest = l_total - m;
        let x_w = if rest > 0.0 {
            ((liquor[w] - m) / rest).max(0.0)
        } else {
            0.0
        };
        let y = (saturation * x_w * p_sat / p).min(0.99);
        (vent[w] + m) / (v_total + m) - y
    };
    let (mut lo, mut hi) = (-vent[w], liquor[w]);
    let moved = if gap(hi) <= 0.0 {
        hi
    } else if gap(lo) >= 0.0 {
        lo
    } else {
        for _ in 0..200 {
            let mid = 0.5 * (lo + hi);
            if gap(mid) > 0.0 {
                hi = mid;
            } else {
                lo = mid;
            }
            if hi - lo <= 1e-15 * (liquor[w] + vent[w]) {
                break;
            }
        }
        0.5 * (lo + hi)
    };
    vent[w] += moved;
    liquor[w] -= moved;
    Ok(())
}

/// The scrubber as an adiabatic saturator: the vent and the liquor leave at one temperature,
/// the vent's water `saturation` of saturation there, the temperature where the enthalpy
/// balances (bisection between 298.15 K, where the gas data of SO2 begin, and the liquor's
/// boiling point).
fn saturate(
    th: &Thermo,
    gas: &StreamState,
    caustic: &StreamState,
    vent: Vec<f64>,
    liquor: Vec<f64>,
    saturation: f64,
) -> Result<(StreamState, StreamState, f64), OpError> {
    let h_in = th.enthalpy(gas)? + th.enthalpy(caustic)?;
    let p = gas.p;
    let at = |t: f64| -> Result<(StreamState, StreamState, f64), OpError> {
        let (mut v, mut l) = (vent.clone(), liquor.clone());
        evaporate(th, &mut v, &mut l, saturation, t, p)?;
        let v = StreamState::gas(v, t, p);
        let phase = th.liquid_phase(&l);
        let l = th.state_at(&l, caustic.p, phase, t, 0.0);
        let rest = h_in - th.enthalpy(&v)? - th.enthalpy(&l)?;
        Ok((v, l, rest))
    };
    let t_boil = steam::t_sat(caustic.p.min(p)).unwrap_or(373.15);
    let (mut lo, mut hi) = (298.15, (t_boil - 0.01).min(420.0));
    let (_, _, r_lo) = at(lo)?;
    let (_, _, r_hi) = at(hi)?;
    if r_lo < 0.0 || r_hi > 0.0 {
        return Err(OpError::Failed(format!(
            "no temperature between {lo:.2} K and {hi:.2} K balances the saturated vent and the liquor (the heat left over is {r_lo:.6e} W and {r_hi:.6e} W)"
        )));
    }
    for _ in 0..100 {
        let mid = 0.5 * (lo + hi);
        if at(mid)?.2 > 0.0 {
            lo = mid;
        } else {
            hi = mid;
        }
        if hi - lo < 1e-10 {
            break;
        }
    }
    let (v, l, _) = at(0.5 * (lo + hi))?;
    // The liquor's temperature is the vent's; what is left of the balance (below the
    // bisection's width) goes into the liquor's enthalpy.
    let phase = l.phase;
    let h_l = h_in - th.enthalpy(&v)?;
    let l = th.with_enthalpy(l.flows.clone(), caustic.p, phase, h_l, l.t)?;
    let at_inlet_t = th.state_at(&l.flows, caustic.p, phase, caustic.t, 0.0);
    let heat = h_l - th.enthalpy(&at_inlet_t)?;
    Ok((v, l, heat))
}
