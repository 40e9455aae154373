//! A counter-current two-stream exchanger, by one outlet temperature, the duty, or UA.

use super::{after_drop, Evaluated, OpError, Params, Signature, UnitModel};
use crate::flowsheet::thermo::Thermo;
use crate::flowsheet::StreamState;

pub const SIGNATURE: Signature = Signature {
    one_of: &[&["hot_T_out", "cold_T_out", "duty", "UA"]],
    ..Signature::new(
        &["hot_in", "cold_in"],
        &["hot_out", "cold_out"],
        &["hot_T_out", "cold_T_out", "duty", "UA", "hot_dp", "cold_dp"],
        &["duty", "hot_T_out", "cold_T_out", "UA", "LMTD"],
    )
};

const HOT_T_OUT: usize = SIGNATURE.param("hot_T_out");
const COLD_T_OUT: usize = SIGNATURE.param("cold_T_out");
const DUTY: usize = SIGNATURE.param("duty");
const UA: usize = SIGNATURE.param("UA");
const HOT_DP: usize = SIGNATURE.param("hot_dp");
const COLD_DP: usize = SIGNATURE.param("cold_dp");

/// The exchanger's mode.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum ExchangerSpec {
    /// The hot outlet's temperature, K.
    HotOutlet(f64),
    /// The cold outlet's temperature, K.
    ColdOutlet(f64),
    /// The duty, W.
    Duty(f64),
    /// The conductance, W/K, with the log-mean temperature difference.
    Ua(f64),
}

/// A counter-current two-stream exchanger, by one outlet temperature, the duty, or UA (with
/// the log-mean temperature difference). A temperature cross (at either end the hot stream
/// not hotter than the cold one) is an error that gives both temperatures.
pub struct HeatExchanger;

/// Both outlets and the LMTD of an exchanger moving duty `q` from hot to cold.
struct Exchange {
    hot: StreamState,
    cold: StreamState,
    lmtd: f64,
}

impl HeatExchanger {
    fn at_duty(
        hot: &StreamState,
        cold: &StreamState,
        q: f64,
        pressures: (f64, f64),
        th: &Thermo,
    ) -> Result<Exchange, OpError> {
        let hot_out = th.with_enthalpy(
            hot.flows.clone(),
            pressures.0,
            hot.phase,
            th.enthalpy(hot)? - q,
            hot.t,
        )?;
        let cold_out = th.with_enthalpy(
            cold.flows.clone(),
            pressures.1,
            cold.phase,
            th.enthalpy(cold)? + q,
            cold.t,
        )?;
        let (th_out, tc_out) = (hot_out.t, cold_out.t);
        let d1 = hot.t - tc_out;
        let d2 = th_out - cold.t;
        if q > 0.0 && (d1 <= 0.0 || d2 <= 0.0) {
            return Err(OpError::Failed(format!(
                "temperature cross: the hot side goes from {:.2} K to {:.2} K and the cold side from {:.2} K to {:.2} K; at each end of a counter-current exchanger the hot stream must stay hotter",
                hot.t, th_out, cold.t, tc_out
            )));
        }
        let lmtd = if (d1 - d2).abs() < 1e-9 * d1.abs().max(1e-300) {
            d1
        } else {
            (d1 - d2) / (d1 / d2).ln()
        };
        Ok(Exchange {
            hot: hot_out,
            cold: cold_out,
            lmtd,
        })
    }

    /// The duty at which `UA * LMTD` equals the duty: `UA * LMTD(q) - q` falls from positive
    /// to negative on (0, q_max), the largest duty without a cross; bisection.
    fn duty_for_ua(
        hot: &StreamState,
        cold: &StreamState,
        ua: f64,
        pressures: (f64, f64),
        th: &Thermo,
    ) -> Result<f64, OpError> {
        let q_hot = th.enthalpy(hot)?
            - th.enthalpy(&th.state_at(&hot.flows, pressures.0, hot.phase, cold.t, 0.0))?;
        let q_cold = th.enthalpy(&th.state_at(&cold.flows, pressures.1, cold.phase, hot.t, 1.0))?
            - th.enthalpy(cold)?;
        let q_max = q_hot.min(q_cold);
        let (mut lo, mut hi) = (0.0, q_max * (1.0 - 1e-12));
        for _ in 0..200 {
            let mid = 0.5 * (lo + hi);
            let x = Self::at_duty(hot, cold, mid, pressures, th)?;
            if ua * x.lmtd > mid {
                lo = mid;
            } else {
                hi = mid;
            }
            if hi - lo <= 1e-12 * q_max.abs().max(1e-300) {
                break;
            }
        }
        Ok(0.5 * (lo + hi))
    }
}

impl UnitModel for HeatExchanger {
    fn evaluate(&self, i: &[&StreamState], p: &Params, th: &Thermo) -> Result<Evaluated, OpError> {
        let (hot, cold) = (i[0], i[1]);
        let pressures = (
            after_drop(hot.p, p.get(HOT_DP), "hot_dp")?,
            after_drop(cold.p, p.get(COLD_DP), "cold_dp")?,
        );
        if hot.t <= cold.t {
            return Err(OpError::Failed(format!(
                "the hot inlet ({:.2} K) is not hotter than the cold inlet ({:.2} K)",
                hot.t, cold.t
            )));
        }
        let spec = if let Some(t) = p.get(HOT_T_OUT) {
            ExchangerSpec::HotOutlet(t)
        } else if let Some(t) = p.get(COLD_T_OUT) {
            ExchangerSpec::ColdOutlet(t)
        } else if let Some(q) = p.get(DUTY) {
            ExchangerSpec::Duty(q)
        } else if let Some(ua) = p.get(UA) {
            ExchangerSpec::Ua(ua)
        } else {
            return Err(OpError::Param {
                name: "duty".into(),
                reason: "or `hot_T_out`, `cold_T_out` or `UA` must be given".into(),
            });
        };
        let q = match spec {
            ExchangerSpec::HotOutlet(t) => {
                th.enthalpy(hot)?
                    - th.enthalpy(&th.state_at(&hot.flows, pressures.0, hot.phase, t, hot.vf))?
            }
            ExchangerSpec::ColdOutlet(t) => {
                th.enthalpy(&th.state_at(&cold.flows, pressures.1, cold.phase, t, cold.vf))?
                    - th.enthalpy(cold)?
            }
            ExchangerSpec::Duty(q) => q,
            ExchangerSpec::Ua(ua) => {
                if ua.is_nan() || ua < 0.0 {
                    return Err(OpError::Param {
                        name: "UA".into(),
                        reason: format!("is {ua}, below 0"),
                    });
                }
                Self::duty_for_ua(hot, cold, ua, pressures, th)?
            }
        };
        if q < 0.0 {
            return Err(OpError::Failed(format!(
                "the duty asked for ({q:.6e} W) would move heat from the cold stream ({:.2} K) to the hot one ({:.2} K)",
                cold.t, hot.t
            )));
        }
        let x = Self::at_duty(hot, cold, q, pressures, th)?;
        let ua = if x.lmtd > 0.0 { q / x.lmtd } else { 0.0 };
        // In the order of the signature's results.
        let results = vec![q, x.hot.t, x.cold.t, ua, x.lmtd];
        Ok(Evaluated {
            outlets: vec![x.hot, x.cold],
            results,
        })
    }
}
