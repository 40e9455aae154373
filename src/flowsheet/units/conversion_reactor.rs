//! An adiabatic reactor at a fixed conversion of SO2 by SO2 + 1/2 O2 = SO3 (Aspen Plus's
//! RStoic for the converter's one reaction): the short-cut model of a bed when its kinetics are
//! not to hand. The outlet keeps the feed's enthalpy less `heat_loss`; a conversion beyond the
//! adiabatic equilibrium is not a physical state and is refused.

use super::oxidation::Oxidation;
use super::{Evaluated, OpError, Params, Signature, UnitModel};
use crate::flowsheet::thermo::Thermo;
use crate::flowsheet::{Phase, StreamState};

pub const SIGNATURE: Signature = Signature::new(
    &["feed"],
    &["product"],
    &["conversion", "heat_loss"],
    &["T_out", "extent", "equilibrium_conversion"],
);

const CONVERSION: usize = SIGNATURE.param("conversion");
const HEAT_LOSS: usize = SIGNATURE.param("heat_loss");

struct ReactorParams {
    /// The fraction of the feed's SO2 converted.
    conversion: f64,
    /// W.
    heat_loss: f64,
}

impl ReactorParams {
    fn read(p: &Params) -> Result<ReactorParams, OpError> {
        let conversion = p.require(CONVERSION, "conversion")?;
        if !(0.0..=1.0).contains(&conversion) {
            return Err(OpError::Param {
                name: "conversion".into(),
                reason: format!("is {conversion}, outside [0, 1]"),
            });
        }
        let heat_loss = p.get(HEAT_LOSS).unwrap_or(0.0);
        if !heat_loss.is_finite() {
            return Err(OpError::Param {
                name: "heat_loss".into(),
                reason: format!("is {heat_loss}, not a finite number"),
            });
        }
        Ok(ReactorParams {
            conversion,
            heat_loss,
        })
    }
}

pub struct ConversionReactor;

impl UnitModel for ConversionReactor {
    fn evaluate(&self, i: &[&StreamState], p: &Params, th: &Thermo) -> Result<Evaluated, OpError> {
        let rp = ReactorParams::read(p)?;
        let ox = Oxidation::new(th)?;
        let feed = i[0];
        if feed.total() > 0.0 && feed.phase != Phase::Vapour {
            return Err(OpError::Failed(format!(
                "the reactor takes a gas, and this feed is {}",
                feed.phase.name()
            )));
        }
        let x = rp.conversion * feed.flows[ox.so2];
        if x > 2.0 * feed.flows[ox.o2] {
            return Err(OpError::Failed(format!(
                "not enough oxygen: {:.6} mol/s of O2 for {:.6} mol/s of SO2 to convert",
                feed.flows[ox.o2], x
            )));
        }
        let h = th.enthalpy_flow(&feed.flows, feed.t)? - rp.heat_loss;
        // The adiabatic equilibrium of the same gas: the largest conversion it can reach.
        let x_eq = ox.equilibrium(feed, h)?;
        let so2 = feed.flows[ox.so2];
        let eq_conversion = if so2 > 0.0 { x_eq / so2 } else { 0.0 };
        if x > x_eq + 1e-12 * so2 {
            return Err(OpError::Param {
                name: "conversion".into(),
                reason: format!(
                    "({}) is beyond the adiabatic equilibrium conversion of this feed ({eq_conversion:.6}): the gas cannot react that far",
                    rp.conversion
                ),
            });
        }
        let n = ox.advance(&feed.flows, x);
        let t = th.temperature(&n, h, feed.t)?;
        let mut results = vec![0.0; SIGNATURE.result_count()];
        results[SIGNATURE.result("T_out")] = t;
        results[SIGNATURE.result("extent")] = x;
        results[SIGNATURE.result("equilibrium_conversion")] = eq_conversion;
        Ok(Evaluated {
            outlets: vec![StreamState::gas(n, t, feed.p)],
            results,
        })
    }
}
