//! A unit as it is written (`kJ/(kg K)`), flattened to symbols with exponents: the parser
//! builds it, `units` resolves it, diagnostics print it back. It lives here, below both, so
//! that resolving units needs nothing of the syntax tree.

use super::Span;
use std::fmt;

/// A unit as written, flattened: each symbol with its exponent (`kJ/(kg K)` is
/// `kJ^1 kg^-1 K^-1`).
#[derive(Clone, Debug, PartialEq)]
pub struct UnitExpr {
    pub factors: Vec<UnitFactor>,
    pub span: Span,
}

#[derive(Clone, Debug, PartialEq)]
pub struct UnitFactor {
    pub symbol: String,
    pub num: i32,
    pub den: i32,
    pub span: Span,
}

/// A unit as it is usually written: the factors with positive powers, then `/` and those
/// with negative ones (`USD/day`, `J/(kg K)`, `1/h`).
impl fmt::Display for UnitExpr {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        fn power(f: &mut fmt::Formatter<'_>, u: &UnitFactor, num: i32) -> fmt::Result {
            f.write_str(&u.symbol)?;
            if u.den != 1 {
                write!(f, "^({}/{})", num, u.den)
            } else if num != 1 {
                write!(f, "^{num}")
            } else {
                Ok(())
            }
        }
        let up: Vec<&UnitFactor> = self.factors.iter().filter(|u| u.num > 0).collect();
        let down: Vec<&UnitFactor> = self.factors.iter().filter(|u| u.num < 0).collect();
        if up.is_empty() && !down.is_empty() {
            f.write_str("1")?;
        }
        for (i, u) in up.iter().enumerate() {
            if i > 0 {
                f.write_str(" ")?;
            }
            power(f, u, u.num)?;
        }
        if !down.is_empty() {
            f.write_str("/")?;
            if down.len() > 1 {
                f.write_str("(")?;
            }
            for (i, u) in down.iter().enumerate() {
                if i > 0 {
                    f.write_str(" ")?;
                }
                power(f, u, -u.num)?;
            }
            if down.len() > 1 {
                f.write_str(")")?;
            }
        }
        Ok(())
    }
}
