//! An adiabatic mixer at the lowest inlet pressure.

use super::{Evaluated, OpError, Params, Signature, UnitModel};
use crate::flowsheet::thermo::Thermo;
use crate::flowsheet::{Phase, StreamState};

pub const SIGNATURE: Signature = Signature {
    many: &["feeds"],
    ..Signature::new(&["feeds"], &["product"], &[], &[])
};

/// Adiabatic mixer at the lowest inlet pressure.
pub struct Mixer;

impl UnitModel for Mixer {
    fn evaluate(&self, i: &[&StreamState], _: &Params, th: &Thermo) -> Result<Evaluated, OpError> {
        let n = i[0].flows.len();
        let mut flows = vec![0.0; n];
        let mut h = 0.0;
        let mut p = f64::INFINITY;
        let mut guess = 0.0;
        let mut total = 0.0;
        let phase = mixed_phase(i)?;
        for s in i {
            for (a, b) in flows.iter_mut().zip(&s.flows) {
                *a += b;
            }
            h += th.enthalpy(s)?;
            let m = s.total();
            if m > 0.0 {
                p = p.min(s.p);
                guess += m * s.t;
                total += m;
            }
        }
        if total == 0.0 {
            p = i.iter().map(|s| s.p).fold(f64::INFINITY, f64::min);
            guess = i[0].t;
        } else {
            guess /= total;
        }
        let (flows, phase) = match phase {
            Phase::Liquid | Phase::Water => {
                let flows = th.react_liquid(flows);
                let phase = th.liquid_phase(&flows);
                (flows, phase)
            }
            Phase::Vapour => (flows, Phase::Vapour),
        };
        let out = th.with_enthalpy(flows, p, phase, h, guess)?;
        Ok(Evaluated {
            outlets: vec![out],
            results: vec![],
        })
    }
}

/// The phase of a mixture of streams: gases give a gas (steam joins them as a gas), liquids
/// and liquid water a liquid (pure water stays water by IAPWS-IF97); a gas and a liquid
/// together would need phase equilibrium, which no unit here computes.
fn mixed_phase(i: &[&StreamState]) -> Result<Phase, OpError> {
    let flowing: Vec<&&StreamState> = i.iter().filter(|s| s.total() > 0.0).collect();
    let Some(first) = flowing.first() else {
        return Ok(i[0].phase);
    };
    let gas = |s: &StreamState| s.phase == Phase::Vapour || s.phase == Phase::Water && s.vf >= 1.0;
    let liquid =
        |s: &StreamState| s.phase == Phase::Liquid || s.phase == Phase::Water && s.vf <= 0.0;
    if flowing.iter().all(|s| s.phase == Phase::Water) {
        Ok(Phase::Water)
    } else if flowing.iter().all(|s| gas(s)) {
        Ok(Phase::Vapour)
    } else if flowing.iter().all(|s| liquid(s)) {
        Ok(Phase::Liquid)
    } else {
        let g = flowing.iter().position(|s| gas(s)).unwrap_or(0);
        let l = flowing.iter().position(|s| !gas(s)).unwrap_or(0);
        let _ = first;
        Err(OpError::Failed(format!(
            "a gas (inlet {}) and a liquid (inlet {}) cannot be mixed here: that needs phase equilibrium, which the backend does not compute",
            g + 1,
            l + 1
        )))
    }
}
