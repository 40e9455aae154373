//! A pump for a liquid.

use super::{Evaluated, OpError, Params, Signature, UnitModel};
use crate::flowsheet::thermo::Thermo;
use crate::flowsheet::{Phase, StreamState};

pub const SIGNATURE: Signature = Signature {
    one_of: &[&["P_out", "dp"]],
    energy_outlets: &["power"],
    optional: &["density"],
    ..Signature::new(
        &["feed"],
        &["product"],
        &["P_out", "dp", "efficiency", "density"],
        &["work", "T_out"],
    )
};

const P_OUT: usize = SIGNATURE.param("P_out");
const DP: usize = SIGNATURE.param("dp");
const EFFICIENCY: usize = SIGNATURE.param("efficiency");
const DENSITY: usize = SIGNATURE.param("density");

fn is_liquid(s: &StreamState) -> bool {
    s.phase == Phase::Liquid || s.phase == Phase::Water && s.vf <= 0.0
}

/// A pump for a liquid: to an outlet pressure (or by a pressure rise `dp`) with an efficiency;
/// the work is `V (P_out - P_in) / efficiency` (incompressible), the volume from IAPWS-IF97
/// for water or from `density` for any other liquid; the work the liquid does not keep as
/// pressure warms it.
pub struct Pump;

impl UnitModel for Pump {
    fn evaluate(&self, i: &[&StreamState], p: &Params, th: &Thermo) -> Result<Evaluated, OpError> {
        let feed = i[0];
        if feed.total() > 0.0 && !is_liquid(feed) {
            return Err(OpError::Failed(format!(
                "a pump takes a liquid, and this feed is {} (vapour fraction {})",
                feed.phase.name(),
                feed.vf
            )));
        }
        let p_out = match (p.get(P_OUT), p.get(DP)) {
            (Some(v), _) => v,
            (None, Some(d)) => feed.p + d,
            (None, None) => {
                return Err(OpError::Param {
                    name: "P_out".into(),
                    reason: "or `dp` must be given".into(),
                })
            }
        };
        if p_out.is_nan() || p_out < feed.p {
            return Err(OpError::Param {
                name: "P_out".into(),
                reason: format!(
                    "({p_out} Pa) is below the inlet pressure ({} Pa): a pump raises the pressure",
                    feed.p
                ),
            });
        }
        let eff = p.require(EFFICIENCY, "efficiency")?;
        if !(eff > 0.0 && eff <= 1.0) {
            return Err(OpError::Param {
                name: "efficiency".into(),
                reason: format!("is {eff}, outside (0, 1]"),
            });
        }
        let volume = if feed.total() == 0.0 {
            0.0
        } else if feed.phase == Phase::Water {
            th.water_volume_flow(feed)?
        } else {
            match p.get(DENSITY) {
                Some(rho) if rho > 0.0 => feed.mass_flow_of(th) / rho,
                _ => {
                    return Err(OpError::Param {
                        name: "density".into(),
                        reason: "must be given (and positive) to pump a liquid other than water"
                            .into(),
                    })
                }
            }
        };
        let work = volume * (p_out - feed.p) / eff;
        let out = th.with_enthalpy(
            feed.flows.clone(),
            p_out,
            feed.phase,
            th.enthalpy(feed)? + work,
            feed.t,
        )?;
        let t = out.t;
        Ok(Evaluated {
            outlets: vec![out],
            // Its energy outlet carries the power it delivers: minus the work it takes.
            results: vec![work, t, -work],
        })
    }
}
