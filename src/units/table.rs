//! The unit symbols aro knows, with their SI scale.
//!
//! Conversion factors are the exact SI definitions (BIPM SI Brochure, 9th ed., tables 6-8; NIST
//! SP 811 appendix B for the non-SI units). The year is the Julian year, 365.25 d.

use super::dim::Dim;

#[derive(Clone, Debug, PartialEq)]
pub struct UnitDef {
    pub scale: f64,
    pub dim: Dim,
    /// For `degC` and `degF`: the offset added before scaling when the unit is an absolute
    /// temperature.
    pub affine_offset: f64,
    /// A temperature scale (`K`, `degC`, `degF`, `degR`): absolute when written alone.
    pub temperature_scale: bool,
    /// Explicitly a temperature difference (`delta_K`, `delta_degC`, `delta_degF`).
    pub difference: bool,
    /// The symbol carried an SI prefix.
    pub prefixed: bool,
}

const L: usize = 0;
const M: usize = 1;
const T: usize = 2;
const TH: usize = 3;
const N: usize = 4;
const I: usize = 5;
const J: usize = 6;
const C: usize = 7;

fn d(e: &[(usize, i64)]) -> Dim {
    let mut x = [0i64; 8];
    for &(i, v) in e {
        x[i] = v;
    }
    Dim::from_ints(x)
}

/// (symbol, scale, exponents, takes SI prefixes)
fn base_units() -> Vec<(&'static str, f64, Dim, bool)> {
    vec![
        ("m", 1.0, d(&[(L, 1)]), true),
        ("g", 1e-3, d(&[(M, 1)]), true),
        ("t", 1e3, d(&[(M, 1)]), false),
        ("tonne", 1e3, d(&[(M, 1)]), false),
        ("lb", 0.45359237, d(&[(M, 1)]), false),
        ("s", 1.0, d(&[(T, 1)]), true),
        ("min", 60.0, d(&[(T, 1)]), false),
        ("h", 3600.0, d(&[(T, 1)]), false),
        ("day", 86400.0, d(&[(T, 1)]), false),
        ("yr", 365.25 * 86400.0, d(&[(T, 1)]), false),
        ("K", 1.0, d(&[(TH, 1)]), true),
        ("mol", 1.0, d(&[(N, 1)]), true),
        ("A", 1.0, d(&[(I, 1)]), true),
        ("cd", 1.0, d(&[(J, 1)]), false),
        ("USD", 1.0, d(&[(C, 1)]), true),
        ("N", 1.0, d(&[(L, 1), (M, 1), (T, -2)]), true),
        ("Pa", 1.0, d(&[(L, -1), (M, 1), (T, -2)]), true),
        ("bar", 1e5, d(&[(L, -1), (M, 1), (T, -2)]), true),
        ("atm", 101_325.0, d(&[(L, -1), (M, 1), (T, -2)]), false),
        (
            "psi",
            6_894.757_293_168,
            d(&[(L, -1), (M, 1), (T, -2)]),
            false,
        ),
        (
            "mmHg",
            133.322_387_415,
            d(&[(L, -1), (M, 1), (T, -2)]),
            false,
        ),
        ("J", 1.0, d(&[(L, 2), (M, 1), (T, -2)]), true),
        ("Wh", 3600.0, d(&[(L, 2), (M, 1), (T, -2)]), true),
        ("cal", 4.184, d(&[(L, 2), (M, 1), (T, -2)]), true),
        (
            "Btu",
            1_055.055_852_62,
            d(&[(L, 2), (M, 1), (T, -2)]),
            false,
        ),
        ("W", 1.0, d(&[(L, 2), (M, 1), (T, -3)]), true),
        ("L", 1e-3, d(&[(L, 3)]), true),
        ("Hz", 1.0, d(&[(T, -1)]), true),
        ("rad", 1.0, Dim::NONE, false),
        ("deg", std::f64::consts::PI / 180.0, Dim::NONE, false),
        ("%", 1e-2, Dim::NONE, false),
        ("ppm", 1e-6, Dim::NONE, false),
        ("ppb", 1e-9, Dim::NONE, false),
    ]
}

const PREFIXES: &[(&str, f64)] = &[
    ("G", 1e9),
    ("M", 1e6),
    ("k", 1e3),
    ("c", 1e-2),
    ("m", 1e-3),
    ("u", 1e-6),
    ("µ", 1e-6),
    ("n", 1e-9),
    ("p", 1e-12),
];

fn temperature(sym: &str) -> Option<UnitDef> {
    let th = d(&[(TH, 1)]);
    let mk = |scale: f64, offset: f64, difference: bool| UnitDef {
        scale,
        dim: th,
        affine_offset: offset,
        temperature_scale: true,
        difference,
        prefixed: false,
    };
    Some(match sym {
        "K" => mk(1.0, 0.0, false),
        "degC" => mk(1.0, 273.15, false),
        "degF" => mk(5.0 / 9.0, 459.67, false),
        "degR" => mk(5.0 / 9.0, 0.0, false),
        "delta_K" => mk(1.0, 0.0, true),
        "delta_degC" => mk(1.0, 0.0, true),
        "delta_degF" => mk(5.0 / 9.0, 0.0, true),
        _ => return None,
    })
}

/// Looks a unit symbol up, with or without an SI prefix.
pub fn lookup(sym: &str) -> Option<UnitDef> {
    if let Some(t) = temperature(sym) {
        return Some(t);
    }
    let units = base_units();
    if let Some((_, scale, dim, _)) = units.iter().find(|u| u.0 == sym) {
        return Some(UnitDef {
            scale: *scale,
            dim: *dim,
            affine_offset: 0.0,
            temperature_scale: false,
            difference: false,
            prefixed: false,
        });
    }
    for (p, f) in PREFIXES {
        if let Some(rest) = sym.strip_prefix(p) {
            if let Some((_, scale, dim, _)) = units.iter().find(|u| u.0 == rest && u.3) {
                return Some(UnitDef {
                    scale: scale * f,
                    dim: *dim,
                    affine_offset: 0.0,
                    temperature_scale: rest == "K",
                    difference: false,
                    prefixed: true,
                });
            }
            if rest == "degC" || rest == "degF" {
                let mut t = temperature(rest)?;
                t.prefixed = true;
                return Some(t);
            }
        }
    }
    None
}

/// A likely intended symbol for an unknown one.
pub fn suggest(sym: &str) -> Option<String> {
    let alias = match sym {
        "C" | "oC" | "celsius" | "Celsius" => Some("degC"),
        "F" | "oF" => Some("degF"),
        "R" => Some("degR"),
        "hr" | "hrs" | "hour" | "hours" => Some("h"),
        "sec" | "secs" => Some("s"),
        "kmole" => Some("kmol"),
        "mole" => Some("mol"),
        "l" => Some("L"),
        "year" | "y" | "a" => Some("yr"),
        "d" | "days" => Some("day"),
        "percent" => Some("%"),
        "usd" | "dollar" | "$" => Some("USD"),
        _ => None,
    };
    if let Some(a) = alias {
        return Some(a.to_string());
    }
    let mut names: Vec<String> = base_units().iter().map(|u| u.0.to_string()).collect();
    names.extend(
        [
            "degC",
            "degF",
            "degR",
            "delta_K",
            "delta_degC",
            "delta_degF",
        ]
        .map(String::from),
    );
    for (p, _) in PREFIXES {
        for u in base_units().iter().filter(|u| u.3) {
            names.push(format!("{p}{}", u.0));
        }
    }
    crate::base::suggest::closest(sym, names.iter().map(String::as_str))
}
