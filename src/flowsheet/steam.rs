//! Water and steam by IAPWS-IF97, through the `seuif97` crate (which works in MPa, degC, kJ/kg
//! and kJ/(kg K)), wrapped here once in SI: Pa, K, J/kg, J/(kg K), m^3/kg. Every function checks
//! that its state lies where IF97 is defined (273.15-1073.15 K up to 100 MPa, and 1073.15-2273.15
//! K up to 50 MPa) and returns an error otherwise, never an extrapolation. Units on the steam side
//! of the plant (boiler, economiser, superheater, deaerator) compute with these.

/// Why a water or steam property could not be computed.
#[derive(Clone, Debug, PartialEq)]
pub struct SteamError(pub String);

impl std::fmt::Display for SteamError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.0)
    }
}

/// The critical pressure, Pa, and the triple-point pressure of the saturation line, Pa.
pub const P_CRIT: f64 = 22.064e6;
pub const P_TRIPLE: f64 = 611.213;
/// The critical temperature, K.
pub const T_CRIT: f64 = 647.096;

const C: f64 = 273.15;

fn in_range(p: f64, t: f64) -> Result<(), SteamError> {
    let ok = p > 0.0
        && ((273.15..=1073.15).contains(&t) && p <= 100e6
            || (1073.15..=2273.15).contains(&t) && p <= 50e6);
    if ok {
        Ok(())
    } else {
        Err(SteamError(format!(
            "water at {t:.2} K and {:.6} MPa is outside IAPWS-IF97 (273.15 to 1073.15 K up to 100 MPa, to 2273.15 K up to 50 MPa)",
            p / 1e6
        )))
    }
}

fn finite(v: f64, what: &str) -> Result<f64, SteamError> {
    if v.is_finite() {
        Ok(v)
    } else {
        Err(SteamError(format!("IAPWS-IF97 gave no {what}")))
    }
}

/// Specific enthalpy at (p, T), J/kg.
pub fn h_pt(p: f64, t: f64) -> Result<f64, SteamError> {
    in_range(p, t)?;
    Ok(finite(seuif97::pt2h(p / 1e6, t - C), "enthalpy")? * 1e3)
}

/// Specific entropy at (p, T), J/(kg K).
pub fn s_pt(p: f64, t: f64) -> Result<f64, SteamError> {
    in_range(p, t)?;
    Ok(finite(seuif97::pt2s(p / 1e6, t - C), "entropy")? * 1e3)
}

/// Specific volume at (p, T), m^3/kg.
pub fn v_pt(p: f64, t: f64) -> Result<f64, SteamError> {
    in_range(p, t)?;
    finite(seuif97::pt2v(p / 1e6, t - C), "specific volume")
}

fn on_saturation_line(p: f64) -> Result<(), SteamError> {
    if (P_TRIPLE..=P_CRIT).contains(&p) {
        Ok(())
    } else {
        Err(SteamError(format!(
            "{:.6} MPa is off the saturation line (611.213 Pa to 22.064 MPa)",
            p / 1e6
        )))
    }
}

/// Saturation temperature at pressure p, K.
pub fn t_sat(p: f64) -> Result<f64, SteamError> {
    on_saturation_line(p)?;
    Ok(finite(seuif97::px2t(p / 1e6, 0.0), "saturation temperature")? + C)
}

/// Saturation pressure at temperature t, Pa.
pub fn p_sat(t: f64) -> Result<f64, SteamError> {
    if !(273.16..=T_CRIT).contains(&t) {
        return Err(SteamError(format!(
            "{t:.2} K is off the saturation line (273.16 K to 647.096 K)"
        )));
    }
    Ok(finite(seuif97::tx2p(t - C, 0.0), "saturation pressure")? * 1e6)
}

/// Enthalpy of wet steam of vapour fraction x at pressure p, J/kg.
pub fn h_px(p: f64, x: f64) -> Result<f64, SteamError> {
    on_saturation_line(p)?;
    if !(0.0..=1.0).contains(&x) {
        return Err(SteamError(format!("vapour fraction {x} is outside [0, 1]")));
    }
    Ok(finite(seuif97::px2h(p / 1e6, x), "enthalpy")? * 1e3)
}

/// Specific volume of wet steam of vapour fraction x at pressure p, m^3/kg.
pub fn v_px(p: f64, x: f64) -> Result<f64, SteamError> {
    on_saturation_line(p)?;
    if !(0.0..=1.0).contains(&x) {
        return Err(SteamError(format!("vapour fraction {x} is outside [0, 1]")));
    }
    finite(seuif97::px2v(p / 1e6, x), "specific volume")
}

/// Temperature at (p, h), K: the backward equations polished with the forward ones (the
/// backward equations alone are accurate to about 25 mK).
pub fn t_ph(p: f64, h: f64) -> Result<f64, SteamError> {
    let t0 = finite(seuif97::ph2t(p / 1e6, h / 1e3), "temperature")? + C;
    in_range(p, t0)?;
    // Inside the two-phase region T is the saturation temperature; elsewhere, Newton on the
    // forward enthalpy with a numerical heat capacity, kept inside a bracket on one side of the
    // saturation line (just off it the forward equations of the other phase would answer).
    let top = if p <= 50e6 { 2273.15 } else { 1073.15 };
    let (mut a, mut b) = (273.15, top);
    if (P_TRIPLE..=P_CRIT).contains(&p) {
        let ts = t_sat(p)?;
        let (hl, hv) = (h_px(p, 0.0)?, h_px(p, 1.0)?);
        if h >= hl && h <= hv {
            return Ok(ts);
        }
        let off = 1e-9 * ts;
        if h > hv {
            a = ts + off;
        } else {
            b = ts - off;
        }
    }
    // The target must lie inside the bracket: outside it IF97 has no such state here.
    if h_pt(p, a)? > h || h_pt(p, b)? < h {
        return Err(SteamError(format!(
            "no temperature for {:.3} kJ/kg at {:.6} MPa between {a:.2} K and {b:.2} K",
            h / 1e3,
            p / 1e6
        )));
    }
    let mut t = t0.clamp(a, b);
    for _ in 0..100 {
        let f = h_pt(p, t)? - h;
        if f > 0.0 {
            b = t;
        } else {
            a = t;
        }
        // The heat capacity by a difference that stays inside the bracket.
        let dt = (1e-4f64).min(0.5 * (b - a).max(1e-12));
        let (lo, hi) = if t + dt <= b {
            (t, t + dt)
        } else {
            (t - dt, t)
        };
        let cp = (h_pt(p, hi)? - h_pt(p, lo)?) / (hi - lo);
        let mut next = t - f / cp;
        if !next.is_finite() || next <= a || next >= b {
            next = 0.5 * (a + b);
        }
        if (next - t).abs() < 1e-9 || b - a < 1e-9 {
            return Ok(next);
        }
        t = next;
    }
    Err(SteamError(format!(
        "no temperature found for {:.3} kJ/kg at {:.6} MPa",
        h / 1e3,
        p / 1e6
    )))
}
