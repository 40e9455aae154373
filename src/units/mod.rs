//! Physical dimensions and units: exponents over the SI base quantities plus currency, a table of
//! unit symbols with SI prefixes, conversion to SI, and the absolute-temperature distinction.
//!
//! Every function here is span-free; callers attach the span of the unit they converted.

mod dim;
mod table;

pub use dim::{Dim, Ratio, BASE_SYMBOLS};
pub use table::{lookup, UnitDef};

use crate::base::unit_expr::UnitExpr;

/// A unit resolved to SI: `value_si = (value + offset) * scale` in `dim`.
#[derive(Clone, Debug, PartialEq)]
pub struct SiUnit {
    pub scale: f64,
    pub offset: f64,
    pub dim: Dim,
    /// The unit denotes an absolute temperature (`K`, `degC`, `degF`, `degR` written alone).
    pub absolute: bool,
}

/// Why a unit could not be resolved; the index points at the offending factor.
#[derive(Clone, Debug, PartialEq)]
pub enum UnitError {
    Unknown {
        factor: usize,
        symbol: String,
        suggestion: Option<String>,
    },
    /// `degC^2`, `kdegC`: affine temperature scales have no prefix or power.
    AffineMisuse {
        factor: usize,
        symbol: String,
    },
    BadExponent {
        factor: usize,
    },
}

/// Resolves a written unit to its SI scale, offset and dimension.
pub fn resolve(u: &UnitExpr) -> Result<SiUnit, UnitError> {
    let lone = u.factors.len() == 1 && u.factors[0].num == 1 && u.factors[0].den == 1;
    let mut scale = 1.0;
    let mut offset = 0.0;
    let mut dim = Dim::NONE;
    let mut absolute = false;
    for (i, f) in u.factors.iter().enumerate() {
        if f.den <= 0 || f.num == i32::MAX || f.den == i32::MAX || f.num.abs() > 64 || f.den > 64 {
            return Err(UnitError::BadExponent { factor: i });
        }
        let def = lookup(&f.symbol).ok_or_else(|| UnitError::Unknown {
            factor: i,
            symbol: f.symbol.clone(),
            suggestion: table::suggest(&f.symbol),
        })?;
        let exp = Ratio::new(f.num as i64, f.den as i64);
        if def.affine_offset != 0.0 || def.temperature_scale {
            if def.prefixed && def.affine_offset != 0.0 {
                return Err(UnitError::AffineMisuse {
                    factor: i,
                    symbol: f.symbol.clone(),
                });
            }
            if lone && !def.difference {
                absolute = true;
                offset = def.affine_offset;
            } else if def.affine_offset != 0.0 && exp != Ratio::ONE && exp != Ratio::new(-1, 1) {
                return Err(UnitError::AffineMisuse {
                    factor: i,
                    symbol: f.symbol.clone(),
                });
            }
        }
        scale *= def.scale.powf(exp.to_f64());
        dim = dim.mul(&def.dim.pow(exp));
    }
    Ok(SiUnit {
        scale,
        offset,
        dim,
        absolute,
    })
}

impl SiUnit {
    pub fn to_si(&self, v: f64) -> f64 {
        (v + self.offset) * self.scale
    }
}
