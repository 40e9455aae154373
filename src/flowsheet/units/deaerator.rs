//! A deaerator.

use super::steam_drum::water_feed;
use super::{Evaluated, OpError, Params, Signature, UnitModel};
use crate::flowsheet::thermo::Thermo;
use crate::flowsheet::{steam, Phase, StreamState};

pub const SIGNATURE: Signature = Signature {
    many: &["feeds"],
    optional: &["P_out"],
    ..Signature::new(&["feeds"], &["product"], &["P_out"], &["duty", "T_out"])
};

const P_OUT: usize = SIGNATURE.param("P_out");

/// A deaerator: water and steam mixed and brought to saturated liquid at `P_out` (else the
/// lowest inlet pressure); `duty` is the heat that takes (negative when steam is condensed,
/// the heat leaving with the vent).
pub struct Deaerator;

impl UnitModel for Deaerator {
    fn evaluate(&self, i: &[&StreamState], p: &Params, th: &Thermo) -> Result<Evaluated, OpError> {
        let mut flows = vec![0.0; i[0].flows.len()];
        let mut h = 0.0;
        let mut p_min = f64::INFINITY;
        for s in i {
            water_feed(s, th, "deaerator")?;
            for (a, b) in flows.iter_mut().zip(&s.flows) {
                *a += b;
            }
            h += th.enthalpy(s)?;
            if s.total() > 0.0 {
                p_min = p_min.min(s.p);
            }
        }
        if !p_min.is_finite() {
            p_min = i[0].p;
        }
        let p_out = p.get(P_OUT).unwrap_or(p_min);
        if p_out.is_nan() || p_out > p_min {
            return Err(OpError::Param {
                name: "P_out".into(),
                reason: format!(
                    "({p_out} Pa) is above the lowest inlet pressure ({p_min} Pa): a deaerator does not raise the pressure"
                ),
            });
        }
        let t = steam::t_sat(p_out).map_err(|e| OpError::Failed(e.0))?;
        let out = StreamState {
            flows,
            t,
            p: p_out,
            phase: Phase::Water,
            vf: 0.0,
        };
        let duty = th.enthalpy(&out)? - h;
        Ok(Evaluated {
            outlets: vec![out],
            results: vec![duty, t],
        })
    }
}
