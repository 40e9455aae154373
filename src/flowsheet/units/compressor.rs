//! A compressor or blower of a gas: to an outlet pressure (or a pressure ratio) with an
//! isentropic efficiency. The isentropic outlet keeps the inlet's entropy at the outlet
//! pressure; the work is the isentropic enthalpy rise over the efficiency.

use super::{Evaluated, OpError, Params, Signature, UnitModel};
use crate::flowsheet::thermo::Thermo;
use crate::flowsheet::{Phase, StreamState};

pub const SIGNATURE: Signature = Signature {
    one_of: &[&["P_out", "ratio"]],
    energy_outlets: &["power"],
    ..Signature::new(
        &["feed"],
        &["product"],
        &["P_out", "ratio", "efficiency"],
        &["work", "T_out", "T_isentropic"],
    )
};

const P_OUT: usize = SIGNATURE.param("P_out");
const RATIO: usize = SIGNATURE.param("ratio");
const EFFICIENCY: usize = SIGNATURE.param("efficiency");

/// The compressor's mode.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum PressureSpec {
    /// To an outlet pressure, Pa.
    Outlet(f64),
    /// By a ratio of outlet to inlet pressure.
    Ratio(f64),
}

pub struct Compressor;

impl UnitModel for Compressor {
    fn evaluate(&self, i: &[&StreamState], p: &Params, th: &Thermo) -> Result<Evaluated, OpError> {
        let feed = i[0];
        let spec = match (p.get(P_OUT), p.get(RATIO)) {
            (Some(v), _) => PressureSpec::Outlet(v),
            (None, Some(r)) => PressureSpec::Ratio(r),
            (None, None) => {
                return Err(OpError::Param {
                    name: "P_out".into(),
                    reason: "or `ratio` must be given".into(),
                })
            }
        };
        let p_out = match spec {
            PressureSpec::Outlet(v) => v,
            PressureSpec::Ratio(r) => r * feed.p,
        };
        let eff = p.require(EFFICIENCY, "efficiency")?;
        if !(eff > 0.0 && eff <= 1.0) {
            return Err(OpError::Param {
                name: "efficiency".into(),
                reason: format!("is {eff}, outside (0, 1]"),
            });
        }
        if p_out.is_nan() || p_out < feed.p {
            return Err(OpError::Param {
                name: "P_out".into(),
                reason: format!(
                    "({p_out} Pa) is below the inlet pressure ({} Pa): a compressor raises the pressure",
                    feed.p
                ),
            });
        }
        if feed.phase != Phase::Vapour {
            return Err(OpError::Failed(format!(
                "a compressor takes a gas, and this feed is {}: a liquid is raised in pressure by a `Pump`",
                feed.phase.name()
            )));
        }
        let h_in = th.enthalpy_flow(&feed.flows, feed.t)?;
        let s_in = th.entropy_flow(&feed.flows, feed.t, feed.p)?;
        let t_s = th.temperature_at_entropy(&feed.flows, p_out, s_in, feed.t)?;
        let work = (th.enthalpy_flow(&feed.flows, t_s)? - h_in) / eff;
        let t_out = th.temperature(&feed.flows, h_in + work, t_s)?;
        let mut results = vec![0.0; SIGNATURE.result_count()];
        results[SIGNATURE.result("work")] = work;
        results[SIGNATURE.result("T_out")] = t_out;
        results[SIGNATURE.result("T_isentropic")] = t_s;
        // Its energy outlet carries the power it delivers: minus the work it takes.
        results[SIGNATURE.result("power")] = -work;
        Ok(Evaluated {
            outlets: vec![StreamState::gas(feed.flows.clone(), t_out, p_out)],
            results,
        })
    }
}
