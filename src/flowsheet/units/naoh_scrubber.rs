//! The NaOH scrubber of a sulfuric acid plant's tail gas.

use super::towers::{check_phases, fraction, index, split_energy};
use super::{Evaluated, OpError, Params, Signature, UnitModel};
use crate::flowsheet::thermo::Thermo;
use crate::flowsheet::{steam, sulfite, StreamState};

pub const SIGNATURE: Signature = Signature {
    optional: &["T_vent"],
    ..Signature::new(
        &["gas", "caustic"],
        &["vent", "liquor"],
        &["efficiency", "T_vent", "water_saturation", "equilibrium"],
        &["absorbed_SO2", "NaOH_excess", "T_liquor", "heat", "pH"],
    )
};

const EFFICIENCY: usize = SIGNATURE.param("efficiency");
const T_VENT: usize = SIGNATURE.param("T_vent");
const WATER_SATURATION: usize = SIGNATURE.param("water_saturation");
const EQUILIBRIUM: usize = SIGNATURE.param("equilibrium");

/// A NaOH scrubber: SO2 + NaOH -> NaHSO3 (sodium bisulfite, in solution), as far as the NaOH
/// allows. Results: the SO2 absorbed (mol/s), the NaOH fed over the SO2 to absorb less one
/// (`NaOH_excess`, negative when the caustic runs out), the liquor's temperature, the heat it
/// took up and its pH.
///
/// With `equilibrium: 0` (the default) `efficiency` of the gas's SO2 reacts. With
/// `equilibrium: 1` the liquor holds SO2 back: the pump-around keeps it mixed, so that the gas
/// approaches the SO2 partial pressure over the leaving liquor: the vent carries `1 -
/// efficiency` of the gas's SO2 and `efficiency` of what it would carry in equilibrium with
/// the liquor, `n_out = (1 - eff) n_in + eff y* V_out` (a packed section of `1 - exp(-NTU)`
/// approach; with `y* = 0`, the fixed efficiency), with `y*` from the liquor's
/// sulfite-bisulfite equilibrium ([`sulfite`]): a liquor near pure bisulfite takes up little more,
/// one with free hydroxide all that its packing reaches. The formal NaOH and NaHSO3 of the
/// liquor stand for its hydroxide, sulfite and bisulfite (Na2SO3 + H2O = NaOH + NaHSO3).
///
/// Water evaporates from the liquor into the gas (or condenses from it) until the vent's water
/// is `water_saturation` of saturation at the vent's temperature, by Raoult's law on the
/// liquor's water (`x_w p_sat(T)`, IAPWS-IF97): with 1, a scrubber without a cooler on its
/// pump-around settles near the gas's adiabatic saturation temperature, as a wet scrubber
/// does; with 0 (the default) no water crosses.
pub struct Scrubber;

/// The water that crosses with the reaction: the vent to `saturation` of Raoult's at `t_vent`.
#[derive(Clone, Copy)]
struct Water {
    saturation: f64,
    t_vent: f64,
    p: f64,
}

/// What the reaction needs to know of the unit: the species' slots and its mode.
struct Absorption {
    so2: usize,
    naoh: usize,
    nahso3: usize,
    water: usize,
    efficiency: f64,
    equilibrium: bool,
    p_gas: f64,
}

impl Absorption {
    /// Reacts the SO2 absorbed into the liquor at `t` (the liquor's temperature): moves it
    /// from `vent` to `liquor`, returns it (mol/s; negative when the liquor gives SO2 up).
    fn react(&self, vent: &mut [f64], liquor: &mut [f64], t: f64) -> Result<f64, OpError> {
        if self.equilibrium {
            let (v, l, x) = self.at_equilibrium(vent, liquor, t, None, None)?;
            vent.copy_from_slice(&v);
            liquor.copy_from_slice(&l);
            return Ok(x);
        }
        let x = (self.efficiency * vent[self.so2]).min(liquor[self.naoh]);
        self.shift(vent, liquor, x);
        Ok(x)
    }

    /// Moves `x` of SO2 from the gas into the liquor as bisulfite.
    fn shift(&self, vent: &mut [f64], liquor: &mut [f64], x: f64) {
        vent[self.so2] -= x;
        liquor[self.naoh] -= x;
        liquor[self.nahso3] += x;
    }

    /// The SO2 absorbed where the vent's SO2 is what the rate law gives against the leaving
    /// liquor's equilibrium: the root of `r(x) = n_out - eff y* V_out - (1 - eff) n_in`, which
    /// falls as the liquor takes up SO2 (the vent loses it, the back-pressure rises), between
    /// the liquor giving up all its bisulfite and taking up all its hydroxide (or all the gas's
    /// SO2), by the Illinois method of false position. With `water`, each trial also moves the
    /// water of [`evaporate`] (Raoult's over the trial's vent and liquor), so that `y*` is over
    /// the liquor's final water. Returns the vent and liquor with both done, and the SO2.
    fn at_equilibrium(
        &self,
        vent: &[f64],
        liquor: &[f64],
        t: f64,
        water: Option<Water>,
        hint: Option<f64>,
    ) -> Result<(Vec<f64>, Vec<f64>, f64), OpError> {
        let k = sulfite::Constants::at(t);
        let k_water = match water {
            Some(w) => Some(w.saturation * water_pressure(w.t_vent)? / w.p),
            None => None,
        };
        let (n_in, eff) = (vent[self.so2], self.efficiency);
        let (x_lo, x_hi) = (-liquor[self.nahso3], liquor[self.naoh].min(n_in));
        let (mut v, mut l) = (vent.to_vec(), liquor.to_vec());
        // The vent and liquor with `x` taken up (and the water moved), into `v` and `l`.
        let state = |x: f64, v: &mut Vec<f64>, l: &mut Vec<f64>| {
            v.copy_from_slice(vent);
            l.copy_from_slice(liquor);
            self.shift(v, l, x);
            if let Some(k_w) = k_water {
                evaporate_at(v, l, self.water, k_w);
            }
        };
        let mut residual = |x: f64| -> Result<f64, OpError> {
            state(x, &mut v, &mut l);
            let kg_water = l[self.water] * sulfite::WATER_KG_PER_MOL;
            if kg_water <= 0.0 {
                return Err(OpError::Failed(
                    "the liquor has no water to hold SO2 at equilibrium".into(),
                ));
            }
            let m_na = (l[self.naoh] + l[self.nahso3]) / kg_water;
            let m_s = l[self.nahso3] / kg_water;
            let y_star = sulfite::speciate(&k, m_na, m_s).p_so2 / self.p_gas;
            let v_out = v.iter().sum::<f64>();
            Ok(v[self.so2] - eff * y_star * v_out - (1.0 - eff) * n_in)
        };
        let x = root(
            &mut residual,
            x_lo,
            x_hi,
            hint,
            1e-13 * (n_in + liquor[self.nahso3]),
        )?;
        let (mut v, mut l) = (vent.to_vec(), liquor.to_vec());
        state(x, &mut v, &mut l);
        Ok((v, l, x))
    }

    /// The pH of a liquor at `t`.
    fn ph(&self, liquor: &StreamState) -> Result<f64, OpError> {
        let kg_water = liquor.flows[self.water] * sulfite::WATER_KG_PER_MOL;
        if kg_water <= 0.0 {
            return Err(OpError::Failed(
                "the liquor leaves without water: it has no pH".into(),
            ));
        }
        let k = sulfite::Constants::at(liquor.t);
        let m_na = (liquor.flows[self.naoh] + liquor.flows[self.nahso3]) / kg_water;
        let m_s = liquor.flows[self.nahso3] / kg_water;
        Ok(sulfite::speciate(&k, m_na, m_s).ph)
    }
}

impl UnitModel for Scrubber {
    fn evaluate(&self, i: &[&StreamState], p: &Params, th: &Thermo) -> Result<Evaluated, OpError> {
        let (gas, caustic) = (i[0], i[1]);
        check_phases(gas, caustic, "caustic")?;
        let mode = p.require(EQUILIBRIUM, "equilibrium")?;
        if mode != 0.0 && mode != 1.0 {
            return Err(OpError::Param {
                name: "equilibrium".into(),
                reason: format!(
                    "is {mode}: 0 (a fixed efficiency) or 1 (against the liquor's equilibrium)"
                ),
            });
        }
        let ab = Absorption {
            so2: index(th, "SO2")?,
            naoh: index(th, "NaOH")?,
            nahso3: index(th, "NaHSO3")?,
            water: index(th, "H2O")?,
            efficiency: fraction(p, EFFICIENCY, "efficiency")?,
            equilibrium: mode == 1.0,
            p_gas: gas.p,
        };
        let saturation = fraction(p, WATER_SATURATION, "water_saturation")?;
        let t_vent = p.get(T_VENT);
        let wet = saturation > 0.0 && caustic.total() > 0.0;
        let (vent, liquor, heat, x) = match (wet, t_vent) {
            (true, None) => saturate(th, &ab, gas, caustic, saturation)?,
            (wet, _) => settle(
                th,
                &ab,
                gas,
                caustic,
                if wet { saturation } else { 0.0 },
                t_vent,
            )?,
        };
        let want = ab.efficiency * gas.flows[ab.so2];
        let excess = if want > 0.0 {
            caustic.flows[ab.naoh] / want - 1.0
        } else {
            0.0
        };
        let ph = ab.ph(&liquor)?;
        let t = liquor.t;
        Ok(Evaluated {
            outlets: vec![vent, liquor],
            results: vec![x, excess, t, heat, ph],
        })
    }
}

/// The vent at `t_vent` (else the caustic's temperature), its water `saturation` of Raoult's
/// there (given `t_vent`), and the liquor at the temperature of the energy balance; against the
/// liquor's equilibrium, which depends on that temperature, the two are iterated to a fixed
/// point.
fn settle(
    th: &Thermo,
    ab: &Absorption,
    gas: &StreamState,
    caustic: &StreamState,
    saturation: f64,
    t_vent: Option<f64>,
) -> Result<(StreamState, StreamState, f64, f64), OpError> {
    let mut t = caustic.t;
    let mut last = None;
    for _ in 0..100 {
        let (v, l, x) = match t_vent {
            Some(t_v) if saturation > 0.0 => {
                let water = Water {
                    saturation,
                    t_vent: t_v,
                    p: gas.p,
                };
                exchange(th, ab, &gas.flows, &caustic.flows, water, t, last)?
            }
            _ => {
                let (mut v, mut l) = (gas.flows.clone(), caustic.flows.clone());
                let x = ab.react(&mut v, &mut l, t)?;
                (v, l, x)
            }
        };
        last = Some(x);
        let (v, l, heat) = split_energy(th, gas, caustic, v, l, t_vent)?;
        if !ab.equilibrium || (l.t - t).abs() <= 1e-9 {
            return Ok((v, l, heat, x));
        }
        t = l.t;
    }
    Err(OpError::Failed(format!(
        "the liquor's temperature and its SO2 equilibrium did not settle in 100 passes (last {t:.6} K)"
    )))
}

/// The reaction and the evaporation, the vent's water by `water`, the liquor at `t`: the vent's
/// water Raoult's over the leaving vent and liquor, and the SO2 taken up the reaction's over the
/// liquor's final water. With a fixed efficiency the SO2 does not depend on the water:
/// reaction, then evaporation. Against the equilibrium it does, and each trial of the
/// reaction's root moves the water.
fn exchange(
    th: &Thermo,
    ab: &Absorption,
    vent: &[f64],
    liquor: &[f64],
    water: Water,
    t: f64,
    hint: Option<f64>,
) -> Result<(Vec<f64>, Vec<f64>, f64), OpError> {
    if !ab.equilibrium {
        let (mut v, mut l) = (vent.to_vec(), liquor.to_vec());
        let x = ab.react(&mut v, &mut l, t)?;
        evaporate(th, &mut v, &mut l, water.saturation, water.t_vent, water.p)?;
        return Ok((v, l, x));
    }
    ab.at_equilibrium(vent, liquor, t, Some(water), hint)
}

/// The root of a falling `r` on `[lo, hi]` (an end, where `r` keeps its sign there), by the
/// Illinois method of false position to a bracket of `tol`. From a `hint`, the bracket is first
/// sought around it (steps doubling from a thousandth of its size), which a caller that solves
/// nearby problems in turn (a temperature search) gives.
fn root(
    r: &mut impl FnMut(f64) -> Result<f64, OpError>,
    lo: f64,
    hi: f64,
    hint: Option<f64>,
    tol: f64,
) -> Result<f64, OpError> {
    let (a, b, ra, rb);
    match hint.filter(|h| h.is_finite() && *h > lo && *h < hi) {
        Some(x0) => {
            let r0 = r(x0)?;
            if r0 == 0.0 {
                return Ok(x0);
            }
            let mut step = 1e-3 * x0.abs().max(tol * 1e3);
            let (mut near, mut r_near) = (x0, r0);
            loop {
                let far = if r0 > 0.0 {
                    (near + step).min(hi)
                } else {
                    (near - step).max(lo)
                };
                let r_far = r(far)?;
                if (r_far > 0.0) != (r0 > 0.0) || r_far == 0.0 {
                    (a, b, ra, rb) = if r0 > 0.0 {
                        (near, far, r_near, r_far)
                    } else {
                        (far, near, r_far, r_near)
                    };
                    break;
                }
                if far == hi || far == lo {
                    return Ok(far);
                }
                (near, r_near) = (far, r_far);
                step *= 2.0;
            }
        }
        None => {
            (a, b) = (lo, hi);
            rb = r(b)?;
            if rb >= 0.0 {
                return Ok(b);
            }
            ra = r(a)?;
            if ra <= 0.0 {
                return Ok(a);
            }
        }
    }
    if rb == 0.0 {
        return Ok(b);
    }
    false_position(r, (a, ra), (b, rb), tol)
}

/// The Illinois method of false position on a bracket `a < b` of a falling `r` (`ra > 0 >
/// rb`), to a bracket of `tol`: the last point tried.
fn false_position(
    r: &mut impl FnMut(f64) -> Result<f64, OpError>,
    (mut a, mut ra): (f64, f64),
    (mut b, mut rb): (f64, f64),
    tol: f64,
) -> Result<f64, OpError> {
    let mut side = 0;
    let mut x = 0.5 * (a + b);
    for _ in 0..200 {
        if b - a <= tol {
            break;
        }
        let next = (a * rb - b * ra) / (rb - ra);
        x = if next > a && next < b {
            next
        } else {
            0.5 * (a + b)
        };
        let rx = r(x)?;
        if rx == 0.0 {
            break;
        }
        if rx > 0.0 {
            a = x;
            ra = rx;
            if side == 1 {
                rb *= 0.5;
            }
            side = 1;
        } else {
            b = x;
            rb = rx;
            if side == -1 {
                ra *= 0.5;
            }
            side = -1;
        }
    }
    Ok(x)
}

/// Moves water between the liquor and the vent (at `t` and `p`) so that the vent's water is
/// `saturation` of `x_w p_sat(t) / p`, `x_w` the leaving liquor's, as far as the liquor's water
/// (or the gas's) allows.
fn evaporate(
    th: &Thermo,
    vent: &mut [f64],
    liquor: &mut [f64],
    saturation: f64,
    t: f64,
    p: f64,
) -> Result<(), OpError> {
    let w = index(th, "H2O")?;
    evaporate_at(vent, liquor, w, saturation * water_pressure(t)? / p);
    Ok(())
}

/// IAPWS-IF97's saturation pressure of water at `t`.
fn water_pressure(t: f64) -> Result<f64, OpError> {
    steam::p_sat(t)
        .map_err(|e| OpError::Failed(format!("the vent's water saturation at {t:.2} K: {}", e.0)))
}

/// [`evaporate`] with `k = saturation p_sat / p`, the water's slot `w`.
fn evaporate_at(vent: &mut [f64], liquor: &mut [f64], w: usize, k: f64) {
    let (v_total, l_total) = (vent.iter().sum::<f64>(), liquor.iter().sum::<f64>());
    if v_total <= 0.0 || l_total <= 0.0 {
        return;
    }
    // The vent's water fraction less its target, with `m` moved into the vent: increasing in
    // `m` (the vent gains water, the liquor's water fraction falls), so bisection on
    // [-V_w, L_w] finds the root, or the end the clamp holds. At most 99 % water in the vent:
    // a liquor at its boiling point would otherwise evaporate without bound.
    let gap = |m: f64| {
        let rest = l_total - m;
        let x_w = if rest > 0.0 {
            ((liquor[w] - m) / rest).max(0.0)
        } else {
            0.0
        };
        let y = (k * x_w).min(0.99);
        (vent[w] + m) / (v_total + m) - y
    };
    let (mut lo, mut hi) = (-vent[w], liquor[w]);
    let moved = if gap(hi) <= 0.0 {
        hi
    } else if gap(lo) >= 0.0 {
        lo
    } else if let Some(m) = moved_in_closed_form(vent, liquor, w, k, lo, hi) {
        m
    } else {
        for _ in 0..200 {
            let mid = 0.5 * (lo + hi);
            if gap(mid) > 0.0 {
                hi = mid;
            } else {
                lo = mid;
            }
            if hi - lo <= 1e-15 * (liquor[w] + vent[w]) {
                break;
            }
        }
        0.5 * (lo + hi)
    };
    vent[w] += moved;
    liquor[w] -= moved;
}

/// The water moved in closed form, where the root lies inside `(lo, hi)`: with `k = saturation
/// p_sat / p`, `(V_w + m) / (V + m) = k (L_w - m) / (L - m)` is the quadratic
/// `(k - 1) m^2 + (L - V_w + k (V - L_w)) m + V_w L - k L_w V = 0`; where its root asks for
/// more than 99 % water in the vent, `(V_w + m) / (V + m) = 0.99`. `None` when neither root is
/// inside (the caller bisects).
fn moved_in_closed_form(
    vent: &[f64],
    liquor: &[f64],
    w: usize,
    k: f64,
    lo: f64,
    hi: f64,
) -> Option<f64> {
    let (v, l) = (vent.iter().sum::<f64>(), liquor.iter().sum::<f64>());
    let (vw, lw) = (vent[w], liquor[w]);
    let (a, b, c) = (k - 1.0, l - vw + k * (v - lw), vw * l - k * lw * v);
    let inside = |m: f64| m.is_finite() && m > lo && m < hi;
    let roots = if a.abs() <= 1e-12 * b.abs() {
        [-c / b, f64::NAN]
    } else {
        let disc = b * b - 4.0 * a * c;
        if disc < 0.0 {
            return None;
        }
        // Without cancellation: q = -(b + sign(b) sqrt(disc)) / 2, roots q / a and c / q.
        let q = -0.5 * (b + b.signum() * disc.sqrt());
        [q / a, c / q]
    };
    let m = roots.into_iter().find(|&m| inside(m))?;
    let x_w = (lw - m) / (l - m);
    if k * x_w <= 0.99 {
        return Some(m);
    }
    let capped = (0.99 * v - vw) / (1.0 - 0.99);
    inside(capped).then_some(capped)
}

/// The scrubber as an adiabatic saturator: the vent and the liquor leave at one temperature,
/// the vent's water `saturation` of saturation there, the temperature where the enthalpy
/// balances (between 298.15 K, where the gas data of SO2 begin, and the liquor's boiling
/// point, by false position). The SO2 absorbed is the reaction's at each trial temperature.
fn saturate(
    th: &Thermo,
    ab: &Absorption,
    gas: &StreamState,
    caustic: &StreamState,
    saturation: f64,
) -> Result<(StreamState, StreamState, f64, f64), OpError> {
    let h_in = th.enthalpy(gas)? + th.enthalpy(caustic)?;
    let p = gas.p;
    // Each trial starts the reaction's root from the last trial's.
    let last = std::cell::Cell::new(None);
    let at = |t: f64| -> Result<(StreamState, StreamState, f64, f64), OpError> {
        let water = Water {
            saturation,
            t_vent: t,
            p,
        };
        let (v, l, x) = exchange(th, ab, &gas.flows, &caustic.flows, water, t, last.get())?;
        last.set(Some(x));
        let v = StreamState::gas(v, t, p);
        let phase = th.liquid_phase(&l);
        let l = th.state_at(&l, caustic.p, phase, t, 0.0);
        let rest = h_in - th.enthalpy(&v)? - th.enthalpy(&l)?;
        Ok((v, l, rest, x))
    };
    let t_boil = steam::t_sat(caustic.p.min(p)).unwrap_or(373.15);
    let (lo, hi) = (298.15, (t_boil - 0.01).min(420.0));
    let r_lo = at(lo)?.2;
    let r_hi = at(hi)?.2;
    if r_lo < 0.0 || r_hi > 0.0 {
        return Err(OpError::Failed(format!(
            "no temperature between {lo:.2} K and {hi:.2} K balances the saturated vent and the liquor (the heat left over is {r_lo:.6e} W and {r_hi:.6e} W)"
        )));
    }
    // The heat left over falls with the temperature.
    let t = false_position(&mut |t| Ok(at(t)?.2), (lo, r_lo), (hi, r_hi), 1e-10)?;
    let (v, l, _, x) = at(t)?;
    // The liquor's temperature is the vent's; what is left of the balance (below the root's
    // width) goes into the liquor's enthalpy.
    let phase = l.phase;
    let h_l = h_in - th.enthalpy(&v)?;
    let l = th.with_enthalpy(l.flows.clone(), caustic.p, phase, h_l, l.t)?;
    let at_inlet_t = th.state_at(&l.flows, caustic.p, phase, caustic.t, 0.0);
    let heat = h_l - th.enthalpy(&at_inlet_t)?;
    Ok((v, l, heat, x))
}
