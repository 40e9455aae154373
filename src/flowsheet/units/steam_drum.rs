//! A steam drum, and the check every unit of the steam side makes of its feeds.

use super::{Evaluated, OpError, Params, Signature, UnitModel};
use crate::flowsheet::thermo::Thermo;
use crate::flowsheet::{steam, Phase, StreamState};

pub const SIGNATURE: Signature = Signature::new(
    &["feed"],
    &["vapour", "liquid"],
    &[],
    &["vapor_fraction", "T_out"],
);

pub(super) fn water_feed(s: &StreamState, th: &Thermo, unit: &str) -> Result<(), OpError> {
    if s.total() > 0.0 && s.phase != Phase::Water {
        return Err(OpError::Failed(format!(
            "a {unit} takes water or steam, and this stream is {} (holding {})",
            s.phase.name(),
            th.species
                .iter()
                .zip(&s.flows)
                .filter(|(_, n)| **n > 0.0)
                .map(|(sp, _)| sp.name.as_str())
                .collect::<Vec<_>>()
                .join(", ")
        )));
    }
    Ok(())
}

/// A steam drum: wet steam separated at its pressure into saturated vapour and saturated
/// liquid (the blowdown or the downcomer flow); a single-phase feed leaves by one outlet.
pub struct SteamDrum;

impl UnitModel for SteamDrum {
    fn evaluate(&self, i: &[&StreamState], _: &Params, th: &Thermo) -> Result<Evaluated, OpError> {
        let feed = i[0];
        water_feed(feed, th, "steam drum")?;
        let vf = feed.vf.clamp(0.0, 1.0);
        let two_phase = vf > 0.0 && vf < 1.0;
        let t = if two_phase {
            steam::t_sat(feed.p).map_err(|e| OpError::Failed(e.0))?
        } else {
            feed.t
        };
        let part = |f: f64, v: f64| StreamState {
            flows: feed.flows.iter().map(|n| n * f).collect(),
            t,
            p: feed.p,
            phase: Phase::Water,
            vf: v,
        };
        let (vapour, liquid) = if two_phase {
            (part(vf, 1.0), part(1.0 - vf, 0.0))
        } else if vf >= 1.0 {
            (part(1.0, 1.0), part(0.0, 0.0))
        } else {
            (part(0.0, 1.0), part(1.0, 0.0))
        };
        Ok(Evaluated {
            outlets: vec![vapour, liquid],
            results: vec![vf, t],
        })
    }
}
