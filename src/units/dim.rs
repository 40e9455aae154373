//! Dimensions as rational exponents over the base quantities.

use std::fmt;

/// A small exact rational, always normalised (positive denominator, lowest terms).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct Ratio {
    pub num: i64,
    pub den: i64,
}

fn gcd(a: i64, b: i64) -> i64 {
    let (mut a, mut b) = (a.abs(), b.abs());
    while b != 0 {
        (a, b) = (b, a % b);
    }
    a.max(1)
}

impl Ratio {
    pub const ZERO: Ratio = Ratio { num: 0, den: 1 };
    pub const ONE: Ratio = Ratio { num: 1, den: 1 };
    pub fn new(num: i64, den: i64) -> Ratio {
        let (num, den) = if den < 0 { (-num, -den) } else { (num, den) };
        let g = gcd(num, den);
        Ratio {
            num: num / g,
            den: den / g,
        }
    }
    pub fn int(n: i64) -> Ratio {
        Ratio { num: n, den: 1 }
    }
    pub fn plus(self, o: Ratio) -> Ratio {
        Ratio::new(self.num * o.den + o.num * self.den, self.den * o.den)
    }
    pub fn times(self, o: Ratio) -> Ratio {
        Ratio::new(self.num * o.num, self.den * o.den)
    }
    pub fn to_f64(self) -> f64 {
        self.num as f64 / self.den as f64
    }
    /// The ratio nearest `x` with a denominator up to 12, if it is exact to 1e-9.
    pub fn from_f64(x: f64) -> Option<Ratio> {
        if !x.is_finite() || x.abs() > 1e6 {
            return None;
        }
        (1..=12).find_map(|d| {
            let n = (x * d as f64).round();
            ((n / d as f64 - x).abs() < 1e-9).then(|| Ratio::new(n as i64, d))
        })
    }
}

impl fmt::Display for Ratio {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if self.den == 1 {
            write!(f, "{}", self.num)
        } else {
            write!(f, "({}/{})", self.num, self.den)
        }
    }
}

/// Base quantities: length, mass, time, temperature, amount, current, luminous intensity,
/// currency.
pub const BASE_SYMBOLS: [&str; 8] = ["m", "kg", "s", "K", "mol", "A", "cd", "USD"];

#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct Dim(pub [Ratio; 8]);

impl Dim {
    pub const NONE: Dim = Dim([Ratio::ZERO; 8]);

    pub fn base(i: usize) -> Dim {
        let mut d = Dim::NONE;
        d.0[i] = Ratio::ONE;
        d
    }
    /// Builds a dimension from integer exponents in [`BASE_SYMBOLS`] order.
    pub fn from_ints(e: [i64; 8]) -> Dim {
        Dim(e.map(Ratio::int))
    }
    pub fn is_none(&self) -> bool {
        *self == Dim::NONE
    }
    pub fn is_temperature(&self) -> bool {
        *self == Dim::base(3)
    }
    pub fn mul(&self, o: &Dim) -> Dim {
        let mut r = *self;
        for (a, b) in r.0.iter_mut().zip(o.0.iter()) {
            *a = a.plus(*b);
        }
        r
    }
    pub fn inv(&self) -> Dim {
        self.pow(Ratio::int(-1))
    }
    pub fn div(&self, o: &Dim) -> Dim {
        self.mul(&o.inv())
    }
    pub fn pow(&self, e: Ratio) -> Dim {
        Dim(self.0.map(|a| a.times(e)))
    }
    /// The SI unit of the dimension as written in data files: `1` when dimensionless.
    pub fn si(&self) -> String {
        if self.is_none() {
            "1".into()
        } else {
            self.to_string()
        }
    }
}

/// Names engineers use for common dimensions, with the unit they would write.
const NAMED: &[([i64; 8], &str)] = &[
    ([1, 0, 0, 0, 0, 0, 0, 0], "m"),
    ([0, 1, 0, 0, 0, 0, 0, 0], "kg"),
    ([0, 0, 1, 0, 0, 0, 0, 0], "s"),
    ([0, 0, 0, 1, 0, 0, 0, 0], "K"),
    ([0, 0, 0, 0, 1, 0, 0, 0], "mol"),
    ([0, 0, 0, 0, 0, 0, 0, 1], "USD"),
    ([2, 0, 0, 0, 0, 0, 0, 0], "m^2"),
    ([3, 0, 0, 0, 0, 0, 0, 0], "m^3"),
    ([1, 0, -1, 0, 0, 0, 0, 0], "m/s"),
    ([3, 0, -1, 0, 0, 0, 0, 0], "m^3/s"),
    ([0, 1, -1, 0, 0, 0, 0, 0], "kg/s"),
    ([0, 0, -1, 0, 1, 0, 0, 0], "mol/s"),
    ([-1, 1, -2, 0, 0, 0, 0, 0], "Pa"),
    ([2, 1, -2, 0, 0, 0, 0, 0], "J"),
    ([2, 1, -3, 0, 0, 0, 0, 0], "W"),
    ([1, 1, -2, 0, 0, 0, 0, 0], "N"),
    ([2, 0, -2, -1, 0, 0, 0, 0], "J/(kg K)"),
    ([2, 1, -2, -1, -1, 0, 0, 0], "J/(mol K)"),
    ([2, 1, -2, 0, -1, 0, 0, 0], "J/mol"),
    ([2, 0, -2, 0, 0, 0, 0, 0], "J/kg"),
    ([0, 1, 0, 0, -1, 0, 0, 0], "kg/mol"),
    ([-3, 1, 0, 0, 0, 0, 0, 0], "kg/m^3"),
    ([0, -1, 0, 0, 0, 0, 0, 1], "USD/kg"),
    ([0, 0, -1, 0, 0, 0, 0, 1], "USD/s"),
    ([0, 0, -1, 0, 0, 0, 0, 0], "1/s"),
    ([0, 1, -3, -1, 0, 0, 0, 0], "W/(m^2 K)"),
];

impl fmt::Display for Dim {
    /// Writes the dimension as an SI unit the way an engineer would: `J/(kg K)`, `m^3/s`.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if self.is_none() {
            return f.write_str("dimensionless units");
        }
        if let Some((_, name)) = NAMED.iter().find(|(e, _)| Dim::from_ints(*e) == *self) {
            return f.write_str(name);
        }
        let mut num = Vec::new();
        let mut den = Vec::new();
        for (i, e) in self.0.iter().enumerate() {
            let sym = BASE_SYMBOLS[i];
            let write = |e: Ratio| {
                if e == Ratio::ONE {
                    sym.to_string()
                } else {
                    format!("{sym}^{e}")
                }
            };
            if e.num > 0 {
                num.push(write(*e));
            } else if e.num < 0 {
                den.push(write(Ratio::new(-e.num, e.den)));
            }
        }
        let top = if num.is_empty() {
            "1".to_string()
        } else {
            num.join(" ")
        };
        match den.len() {
            0 => f.write_str(&top),
            1 => write!(f, "{top}/{}", den[0]),
            _ => write!(f, "{top}/({})", den.join(" ")),
        }
    }
}
