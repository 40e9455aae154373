//! An adiabatic packed bed of V2O5 catalyst with an Eklund-type rate.

use super::oxidation::{bed_result, Oxidation};
use super::{Evaluated, OpError, Params, Signature, UnitModel};
use crate::flowsheet::thermo::{Thermo, P_STANDARD};
use crate::flowsheet::StreamState;

pub const SIGNATURE: Signature = Signature::new(
    &["feed"],
    &["product"],
    &["activity", "catalyst", "bulk_density"],
    &["conversion", "T_out", "equilibrium_conversion", "approach"],
);

const ACTIVITY: usize = SIGNATURE.param("activity");
const CATALYST: usize = SIGNATURE.param("catalyst");
const BULK_DENSITY: usize = SIGNATURE.param("bulk_density");

/// Pre-exponential and activation terms of the Eklund-type rate on V2O5 catalyst:
/// `ln k1 = 12.07 - 31000 / (1.987 T)`, k1 in mol/(g s atm^1.5) (Eklund 1956, as used in
/// public converter models; see the engineering notes of the repository's design).
const EKLUND_LN_A: f64 = 12.07;
const EKLUND_E_OVER_R: f64 = 31000.0 / 1.987;
const ATM: f64 = 101_325.0;

/// An adiabatic packed bed with the Eklund-type rate
/// `r = a k1 (pSO2 pO2 - pSO3 sqrt(pO2) / Kp) / sqrt(pSO2)` (atm, mol per gram of catalyst per
/// second), whose reverse term uses the equilibrium constant of the same data so that a long
/// bed approaches the equilibrium bed. The rate is integrated along the catalyst volume in
/// `y = -ln((x_eq - x) / (x_eq - x_0))`, the logarithm of the distance to the adiabatic
/// equilibrium extent, which stays smooth where `dx/dV` vanishes; adaptive Dormand-Prince 5(4)
/// steps to 1e-10 in `y`.
pub struct KineticBed;

impl UnitModel for KineticBed {
    fn evaluate(&self, i: &[&StreamState], p: &Params, th: &Thermo) -> Result<Evaluated, OpError> {
        let ox = Oxidation::new(th)?;
        let feed = i[0];
        let activity = p.require(ACTIVITY, "activity")?;
        let volume = p.require(CATALYST, "catalyst")?;
        let rho = p.require(BULK_DENSITY, "bulk_density")?;
        for (name, v) in [
            ("activity", activity),
            ("catalyst", volume),
            ("bulk_density", rho),
        ] {
            if !(v >= 0.0 && v.is_finite()) {
                return Err(OpError::Param {
                    name: name.into(),
                    reason: format!("is {v}, but must be a finite number >= 0"),
                });
            }
        }
        let h = th.enthalpy_flow(&feed.flows, feed.t)?;
        let x_eq = ox.equilibrium(feed, h)?;
        let mut res = {
            let x0 = 0.0;
            let span = x_eq - x0;
            // A feed within 1e-9 of its SO2 and SO3 of equilibrium (the product of a bed that
            // reached it, with no quench): the bed cannot change it by more, and its rate is
            // the difference of two terms equal to rounding, which no step size resolves.
            let at_equilibrium = 1e-9 * feed.flows[ox.so2].max(feed.flows[ox.so3]);
            if span.abs() <= at_equilibrium.max(1e-14 * feed.total())
                || activity * volume * rho == 0.0
            {
                bed_result(&ox, feed, 0.0, h)?
            } else {
                let t_guess = std::cell::Cell::new(feed.t);
                // dy/dV = rho a r(x) / (x_eq - x), with x = x_eq - span e^-y.
                let mut rhs = |y: f64| -> Result<f64, OpError> {
                    let gap = span * (-y).exp();
                    let x = x_eq - gap;
                    let n = ox.advance(&feed.flows, x);
                    let t = th.temperature(&n, h, t_guess.get())?;
                    t_guess.set(t);
                    let total = ox.gas_total(&n);
                    let pa = |k: usize| n[k] / total * feed.p / ATM;
                    let (p2, po, p3) = (pa(ox.so2), pa(ox.o2), pa(ox.so3));
                    let k1 = (EKLUND_LN_A - EKLUND_E_OVER_R / t).exp();
                    let kp_atm = (ox.ln_k(t)? + 0.5 * (ATM / P_STANDARD).ln()).exp();
                    // per gram per second, per m^3 of bed: * rho [kg/m^3] * 1000 g/kg
                    let r = if p2 > 0.0 {
                        k1 * (p2 * po - p3 * po.sqrt() / kp_atm) / p2.sqrt()
                    } else {
                        0.0
                    };
                    let dxdv = activity * rho * 1000.0 * r;
                    Ok(if gap.abs() > 0.0 { dxdv / gap } else { 0.0 })
                };
                // A bed that reaches its equilibrium within 90 % of its catalyst even by a
                // loose integration (1e-6 in `y`, whose error moves that point by far less
                // than the other 10 %) surely reaches it by its end: its outlet is the
                // equilibrium extent, whatever the path, found with a tenth of the steps. Any
                // other bed is integrated to the full tolerance.
                let y = match integrate(&mut rhs, 0.9 * volume, 1e-6, Y_EQUILIBRIUM) {
                    Ok(y) if y.is_infinite() => y,
                    _ => {
                        t_guess.set(feed.t);
                        integrate(&mut rhs, volume, 1e-10, Y_EQUILIBRIUM)?
                    }
                };
                bed_result(&ox, feed, x_eq - span * (-y).exp(), h)?
            }
        };
        let conv = res.results[0];
        let eq_conv = if feed.flows[ox.so2] > 0.0 {
            x_eq / feed.flows[ox.so2]
        } else {
            0.0
        };
        res.results.push(eq_conv);
        res.results
            .push(if eq_conv > 0.0 { conv / eq_conv } else { 1.0 });
        Ok(res)
    }
}

/// `y` at which a bed counts as at equilibrium: within e^-12 (6e-6) of the way from the inlet
/// extent to the equilibrium one, which the rest of the bed only approaches further. Closer
/// in, the driving force `1 - Q / K` is so small that rounding in the rate shows (at e^-15 it
/// is 1e-5 of it), and adaptive steps would shrink without end.
const Y_EQUILIBRIUM: f64 = 12.0;

/// Integrates `dy/dV = f(y)` from `y(0) = 0` to `V = end` (or until `y` reaches `y_max`) with
/// the adaptive Dormand-Prince 5(4) pair (Dormand & Prince 1980; first same as last), to the
/// absolute tolerance `tol` in `y`. At 1e-10 it takes about a twentieth of the steps of the
/// Bogacki-Shampine 3(2) pair it replaced, for the same outlet to 1e-10.
fn integrate(
    f: &mut dyn FnMut(f64) -> Result<f64, OpError>,
    end: f64,
    tol: f64,
    y_max: f64,
) -> Result<f64, OpError> {
    const A21: f64 = 1.0 / 5.0;
    const A31: f64 = 3.0 / 40.0;
    const A32: f64 = 9.0 / 40.0;
    const A41: f64 = 44.0 / 45.0;
    const A42: f64 = -56.0 / 15.0;
    const A43: f64 = 32.0 / 9.0;
    const A51: f64 = 19372.0 / 6561.0;
    const A52: f64 = -25360.0 / 2187.0;
    const A53: f64 = 64448.0 / 6561.0;
    const A54: f64 = -212.0 / 729.0;
    const A61: f64 = 9017.0 / 3168.0;
    const A62: f64 = -355.0 / 33.0;
    const A63: f64 = 46732.0 / 5247.0;
    const A64: f64 = 49.0 / 176.0;
    const A65: f64 = -5103.0 / 18656.0;
    const B1: f64 = 35.0 / 384.0;
    const B3: f64 = 500.0 / 1113.0;
    const B4: f64 = 125.0 / 192.0;
    const B5: f64 = -2187.0 / 6784.0;
    const B6: f64 = 11.0 / 84.0;
    // The fifth-order weights minus the fourth-order ones.
    const E1: f64 = 71.0 / 57600.0;
    const E3: f64 = -71.0 / 16695.0;
    const E4: f64 = 71.0 / 1920.0;
    const E5: f64 = -17253.0 / 339200.0;
    const E6: f64 = 22.0 / 525.0;
    const E7: f64 = -1.0 / 40.0;
    let mut v = 0.0;
    let mut y = 0.0;
    let mut k1 = f(y)?;
    let mut h = if k1 > 0.0 { (0.05 / k1).min(end) } else { end };
    for _ in 0..1_000_000 {
        // Past `y_max` the bed is at equilibrium: the outlet is the equilibrium extent.
        if y >= y_max {
            return Ok(f64::INFINITY);
        }
        if v >= end {
            return Ok(y);
        }
        h = h.min(end - v);
        let k2 = f(y + h * A21 * k1)?;
        let k3 = f(y + h * (A31 * k1 + A32 * k2))?;
        let k4 = f(y + h * (A41 * k1 + A42 * k2 + A43 * k3))?;
        let k5 = f(y + h * (A51 * k1 + A52 * k2 + A53 * k3 + A54 * k4))?;
        let k6 = f(y + h * (A61 * k1 + A62 * k2 + A63 * k3 + A64 * k4 + A65 * k5))?;
        let y_new = y + h * (B1 * k1 + B3 * k3 + B4 * k4 + B5 * k5 + B6 * k6);
        let k7 = f(y_new)?;
        let err = (h * (E1 * k1 + E3 * k3 + E4 * k4 + E5 * k5 + E6 * k6 + E7 * k7)).abs();
        if err <= tol || h <= 1e-12 * end {
            v += h;
            y = y_new;
            k1 = k7;
        }
        let factor = if err > 0.0 {
            0.9 * (tol / err).powf(0.2)
        } else {
            5.0
        };
        h *= factor.clamp(0.2, 5.0);
    }
    Err(OpError::Failed(
        "the bed's rate integration did not finish in 1,000,000 steps".into(),
    ))
}
