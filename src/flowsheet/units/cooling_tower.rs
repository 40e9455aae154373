//! A cooling tower as a cooler of the cooling water.

use super::{Evaluated, OpError, Params, Signature, UnitModel};
use crate::flowsheet::thermo::Thermo;
use crate::flowsheet::StreamState;

pub const SIGNATURE: Signature = Signature {
    energy_outlets: &["heat"],
    ..Signature::new(
        &["feed"],
        &["product"],
        &["T_out", "max_duty"],
        &["duty", "margin", "utilisation"],
    )
};

const T_OUT: usize = SIGNATURE.param("T_out");
const MAX_DUTY: usize = SIGNATURE.param("max_duty");

/// A cooling tower as a cooler of the cooling water: to `T_out`, its duty (the heat rejected,
/// positive) against `max_duty`: `margin` is what is left, `utilisation` the share used.
pub struct CoolingTower;

impl UnitModel for CoolingTower {
    fn evaluate(&self, i: &[&StreamState], p: &Params, th: &Thermo) -> Result<Evaluated, OpError> {
        let feed = i[0];
        let t = p.require(T_OUT, "T_out")?;
        let max = p.require(MAX_DUTY, "max_duty")?;
        if max.is_nan() || max <= 0.0 {
            return Err(OpError::Param {
                name: "max_duty".into(),
                reason: format!("is {max}, not positive"),
            });
        }
        let out = th.state_at(&feed.flows, feed.p, feed.phase, t, feed.vf);
        let duty = th.enthalpy(feed)? - th.enthalpy(&out)?;
        if duty < 0.0 {
            return Err(OpError::Failed(format!(
                "the cooling tower would heat the water, from {:.2} K to {t:.2} K",
                feed.t
            )));
        }
        Ok(Evaluated {
            outlets: vec![out],
            results: {
                let mut r = vec![0.0; SIGNATURE.result_count()];
                r[SIGNATURE.result("duty")] = duty;
                r[SIGNATURE.result("heat")] = duty;
                r[SIGNATURE.result("margin")] = max - duty;
                r[SIGNATURE.result("utilisation")] = duty / max;
                r
            },
        })
    }
}
