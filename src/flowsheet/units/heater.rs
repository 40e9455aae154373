//! Heater or cooler, by outlet temperature or by duty (or the power of a connected energy
//! inlet), with a pressure drop; its results are the duty and the outlet temperature, and its
//! energy outlet carries minus the duty.

use super::{after_drop, Evaluated, OpError, Params, Signature, UnitModel};
use crate::flowsheet::thermo::Thermo;
use crate::flowsheet::StreamState;

pub const SIGNATURE: Signature = Signature {
    one_of: &[&["T_out", "duty", "heat_in"]],
    energy_inlets: &["heat_in"],
    energy_outlets: &["heat_out"],
    ..Signature::new(
        &["feed"],
        &["product"],
        &["T_out", "duty", "dp"],
        &["duty", "T_out"],
    )
};

const T_OUT: usize = SIGNATURE.param("T_out");
const DUTY: usize = SIGNATURE.param("duty");
const DP: usize = SIGNATURE.param("dp");
const HEAT_IN: usize = SIGNATURE.param("heat_in");

/// How a heater is set: the mode the checker let its block give exactly one of.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum HeaterSpec {
    /// To an outlet temperature, K.
    OutletT(f64),
    /// By a duty (or the power of its energy inlet), W.
    Duty(f64),
}

struct HeaterParams {
    spec: HeaterSpec,
    dp: Option<f64>,
}

impl HeaterParams {
    fn read(p: &Params) -> Result<HeaterParams, OpError> {
        let spec = match (p.get(T_OUT), p.get(DUTY).or(p.get(HEAT_IN))) {
            (Some(t), _) => HeaterSpec::OutletT(t),
            (None, Some(q)) => HeaterSpec::Duty(q),
            (None, None) => {
                return Err(OpError::Param {
                    name: "T_out".into(),
                    reason: "or `duty` must be given".into(),
                })
            }
        };
        Ok(HeaterParams {
            spec,
            dp: p.get(DP),
        })
    }
}

pub struct Heater;

impl UnitModel for Heater {
    fn evaluate(&self, i: &[&StreamState], p: &Params, th: &Thermo) -> Result<Evaluated, OpError> {
        let feed = i[0];
        let hp = HeaterParams::read(p)?;
        let p_out = after_drop(feed.p, hp.dp, "dp")?;
        let h_in = th.enthalpy(feed)?;
        let (out, duty) = match hp.spec {
            HeaterSpec::OutletT(t) => {
                let out = th.state_at(&feed.flows, p_out, feed.phase, t, feed.vf);
                let q = th.enthalpy(&out)? - h_in;
                (out, q)
            }
            HeaterSpec::Duty(q) => (
                th.with_enthalpy(feed.flows.clone(), p_out, feed.phase, h_in + q, feed.t)?,
                q,
            ),
        };
        let t_out = out.t;
        let mut results = vec![0.0; SIGNATURE.result_count()];
        results[SIGNATURE.result("duty")] = duty;
        results[SIGNATURE.result("T_out")] = t_out;
        results[SIGNATURE.result("heat_out")] = -duty;
        Ok(Evaluated {
            outlets: vec![out],
            results,
        })
    }
}
