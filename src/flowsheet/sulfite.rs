//! SO2 over a sodium hydroxide / sulfite / bisulfite liquor: the ideal-solution speciation of
//! S(IV) in water and the partial pressure of SO2 it holds.
//!
//! The liquor is described by its sodium and its S(IV), each in mol per kg of water. Its
//! hydrogen ion follows from the charge balance
//! `Na+ + H+ = HSO3- + 2 SO3-- + OH-`, with
//! `SO2.H2O = H+ + HSO3-` (`K1`), `HSO3- = H+ + SO3--` (`K2`) and water's `Kw`; the dissolved
//! SO2 is then `S alpha0`, and its partial pressure `S alpha0 / H` by Henry's law. Activity
//! coefficients are taken as one, so that the liquor's strength changes the partial pressure
//! only through its concentrations.
//!
//! Constants at 298.15 K with their temperature dependence `d ln K / d (1/T)`:
//! - Henry's law, `H = 1.3e-2 mol/(m^3 Pa)`, 2,900 K: R. Sander, Compilation of Henry's law
//!   constants, version 5.0.0, Atmos. Chem. Phys. 23 (2023) 10901 (its recommended value, from
//!   Burkholder et al., JPL evaluation 19-5), taken per kg of water as per litre;
//! - `K1 = 1.3e-2 mol/kg`, 1,960 K and `K2 = 6.6e-8 mol/kg`, 1,500 K: J. H. Seinfeld and S. N.
//!   Pandis, Atmospheric Chemistry and Physics, 2nd ed. (2006), Table 7.4;
//! - `Kw = 1.0e-14 (mol/kg)^2`, -6,710 K: the same, Table 7.3.

/// Water's molar mass, kg/mol.
pub const WATER_KG_PER_MOL: f64 = 0.018_015;

const T_REF: f64 = 298.15;

/// The equilibrium constants at one temperature.
#[derive(Debug, Clone, Copy)]
pub struct Constants {
    /// Henry's law, mol/(kg Pa).
    pub henry: f64,
    pub k1: f64,
    pub k2: f64,
    pub kw: f64,
}

impl Constants {
    pub fn at(t: f64) -> Constants {
        let at = |k: f64, slope: f64| k * (slope * (1.0 / t - 1.0 / T_REF)).exp();
        Constants {
            henry: at(1.3e-5, 2900.0),
            k1: at(1.3e-2, 1960.0),
            k2: at(6.6e-8, 1500.0),
            kw: at(1.0e-14, -6710.0),
        }
    }
}

/// A liquor's speciation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Speciation {
    pub ph: f64,
    /// The hydrogen ion, mol/kg.
    pub h: f64,
    /// Dissolved SO2, bisulfite and sulfite, mol/kg.
    pub so2: f64,
    pub hso3: f64,
    pub so3: f64,
    /// The SO2 partial pressure over the liquor, Pa.
    pub p_so2: f64,
}

/// The speciation of a liquor of `na` sodium and `s` S(IV) (mol per kg of water, neither
/// negative): the charge balance solved for `ln h` by Newton's method inside a bisection
/// bracket (the balance rises with `h`, so its root is unique), to 1e-12 in `ln h`.
pub fn speciate(k: &Constants, na: f64, s: f64) -> Speciation {
    solve(k, na, s).0
}

/// The Newton steps [`speciate`] takes.
#[cfg(test)]
fn iterations(k: &Constants, na: f64, s: f64) -> usize {
    solve(k, na, s).1
}

fn solve(k: &Constants, na: f64, s: f64) -> (Speciation, usize) {
    let (na, s) = (na.max(0.0), s.max(0.0));
    // The charge balance less its root, and its derivative in u = ln h.
    let balance = |u: f64| {
        let h = u.exp();
        let d = h * h + h * k.k1 + k.k1 * k.k2;
        let n = h * k.k1 + 2.0 * k.k1 * k.k2;
        let dn_dh = k.k1;
        let dd_dh = 2.0 * h + k.k1;
        let f = na + h - s * n / d - k.kw / h;
        let df_dh = 1.0 + k.kw / (h * h) - s * (dn_dh * d - n * dd_dh) / (d * d);
        (f, df_dh * h)
    };
    // pH from -2 to 16: a bracket for any liquor of this kind; Newton starts from the root of
    // the species that dominate (hydroxide, the bisulfite-sulfite buffer, or dissolved SO2).
    let (mut lo, mut hi) = ((1e-16f64).ln(), (1e2f64).ln());
    let h0 = if 2.0 * s < na {
        k.kw / (na - 2.0 * s)
    } else if s < na {
        k.k2 * (2.0 * s - na).max(1e-3 * s) / (na - s).max(1e-3 * s)
    } else if na > 0.0 {
        k.k1 * (s - na).max(1e-3 * s) / na
    } else {
        (k.k1 * s).sqrt()
    };
    let mut u = if h0 > 0.0 && h0.is_finite() {
        h0.ln().clamp(lo, hi)
    } else {
        0.5 * (lo + hi)
    };
    let mut steps = 0;
    for _ in 0..200 {
        steps += 1;
        let (f, df) = balance(u);
        if f == 0.0 {
            break;
        }
        if f > 0.0 {
            hi = u;
        } else {
            lo = u;
        }
        let step = f / df;
        if df > 0.0 && step.abs() <= 1e-12 {
            u -= step;
            break;
        }
        let newton = u - step;
        u = if df > 0.0 && newton > lo && newton < hi {
            newton
        } else {
            0.5 * (lo + hi)
        };
        if hi - lo <= 1e-12 {
            break;
        }
    }
    let h = u.exp();
    let d = h * h + h * k.k1 + k.k1 * k.k2;
    let so2 = s * h * h / d;
    let x = Speciation {
        ph: -h.log10(),
        h,
        so2,
        hso3: s * h * k.k1 / d,
        so3: s * k.k1 * k.k2 / d,
        p_so2: so2 / k.henry,
    };
    (x, steps)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Closed forms at 25 degC: a bisulfite solution sits at pH (pK1 + pK2) / 2 (its charge
    /// balance when HSO3- dominates), a sulfite solution at 7 + (pK2 + log c) / 2 (the
    /// hydrolysis of SO3--), a hydroxide solution at 14 + log c, and water at 7.
    #[test]
    fn liquors_of_one_salt_sit_at_their_textbook_ph() {
        let k = Constants::at(T_REF);
        let (pk1, pk2) = (-k.k1.log10(), -k.k2.log10());
        let bisulfite = speciate(&k, 1.0, 1.0);
        assert!(
            (bisulfite.ph - 0.5 * (pk1 + pk2)).abs() < 0.01,
            "{bisulfite:?}"
        );
        let c: f64 = 0.1;
        let sulfite = speciate(&k, 2.0 * c, c);
        assert!(
            (sulfite.ph - (7.0 + 0.5 * (pk2 + c.log10()))).abs() < 0.01,
            "{sulfite:?}"
        );
        let hydroxide = speciate(&k, 0.01, 0.0);
        assert!((hydroxide.ph - 12.0).abs() < 1e-6, "{hydroxide:?}");
        assert!((speciate(&k, 0.0, 0.0).ph - 7.0).abs() < 1e-6);
    }

    /// The species close the S(IV) balance and the charge balance; a bisulfite-sulfite buffer
    /// obeys Henderson-Hasselbalch; SO2 over pure water at Henry's law and K1 (a quadratic).
    #[test]
    fn species_close_their_balances_and_the_buffer_and_henry_forms_hold() {
        for t in [283.15, 298.15, 313.15, 333.15] {
            let k = Constants::at(t);
            for (na, s) in [
                (3.0, 2.9),
                (1.0, 0.6),
                (0.5, 0.1),
                (2.0, 0.01),
                (1e-3, 1e-3),
            ] {
                let x = speciate(&k, na, s);
                assert!((x.so2 + x.hso3 + x.so3 - s).abs() < 1e-12 * s.max(1.0));
                let charge = na + x.h - x.hso3 - 2.0 * x.so3 - k.kw / x.h;
                assert!(charge.abs() < 1e-10 * na.max(1.0), "{t} {na} {s}: {charge}");
            }
            // Equal bisulfite and sulfite: pH = pK2.
            let buffer = speciate(&k, 1.5, 1.0);
            assert!((buffer.ph + k.k2.log10()).abs() < 1e-3, "{buffer:?}");
        }
        // SO2 dissolved in water (no sodium): h = HSO3-, K1 = h^2 / (s - h), up to the
        // sulfite's share K2 / h (3e-6).
        let k = Constants::at(T_REF);
        let s: f64 = 0.05;
        let h = 0.5 * (-k.k1 + (k.k1 * k.k1 + 4.0 * k.k1 * s).sqrt());
        let x = speciate(&k, 0.0, s);
        assert!((x.h - h).abs() < 1e-5 * h, "{} {h}", x.h);
        assert!((x.p_so2 - (s - h) / k.henry).abs() < 1e-5 * x.p_so2);
    }

    /// Newton from the dominant species' root takes few steps across the liquors a scrubber
    /// sees.
    #[test]
    fn the_speciation_converges_in_few_newton_steps() {
        let k = Constants::at(308.15);
        for na in [1e-4, 0.1, 3.0, 8.0] {
            for ratio in [0.0, 0.2, 0.5, 0.51, 0.9, 0.99, 0.999, 1.0, 1.01, 2.0] {
                let steps = iterations(&k, na, na * ratio);
                assert!(steps <= 10, "{na} {ratio}: {steps} steps");
            }
        }
    }

    /// The partial pressure rises steeply as the liquor goes from sulfite to bisulfite, and
    /// falls as it cools (Henry's constant and K1 grow).
    #[test]
    fn the_back_pressure_rises_towards_bisulfite_and_with_temperature() {
        let k = Constants::at(T_REF);
        let mut last = 0.0;
        for ratio in [0.55, 0.7, 0.9, 0.99, 1.0] {
            let p = speciate(&k, 3.0, 3.0 * ratio).p_so2;
            assert!(p > last, "{ratio}: {p} after {last}");
            last = p;
        }
        let warm = speciate(&Constants::at(323.15), 3.0, 2.9).p_so2;
        let cool = speciate(&Constants::at(298.15), 3.0, 2.9).p_so2;
        assert!(warm > 2.0 * cool, "{warm} {cool}");
    }
}
