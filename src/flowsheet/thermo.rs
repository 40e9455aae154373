//! Ideal-gas thermodynamics of the components a model declares: heat capacity, enthalpy (with
//! the enthalpy of formation at 298.15 K, so that every energy balance has one reference),
//! entropy and Gibbs energy at the standard pressure, and temperature from enthalpy by a
//! bracketed solve that stays inside the data.
//!
//! A species' ranges (Shomate or NASA 7-coefficient) are joined so that enthalpy and entropy
//! are continuous: the range holding 298.15 K is shifted to meet the declared enthalpy of
//! formation exactly, and each range after or before it by the difference at the shared
//! boundary (tens of J/mol for the shipped data, where NIST and NASA agree to 0.02 kJ/mol).
//! A property outside the data is an error naming the species and its range, never an
//! extrapolation.

use crate::ir::{Component, ThermoForm, ThermoRange};

/// The reference temperature of enthalpies of formation, K.
pub const T_REF: f64 = 298.15;
/// The standard pressure of the data (1 bar), Pa.
pub const P_STANDARD: f64 = 1e5;
/// The molar gas constant (CODATA 2018, exact), J/(mol K).
pub const R: f64 = 8.314_462_618;

/// Why a property could not be computed.
#[derive(Clone, Debug, PartialEq)]
pub enum ThermoError {
    /// A species with a non-zero flow has no ideal-gas data.
    NoData { component: String },
    /// A temperature outside a species' data.
    OutOfRange {
        component: String,
        t: f64,
        t_min: f64,
        t_max: f64,
    },
    /// No temperature in the data of the species present gives this enthalpy.
    NoTemperature { t_min: f64, t_max: f64, below: bool },
}

impl std::fmt::Display for ThermoError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            ThermoError::NoData { component } => write!(
                f,
                "component `{component}` has no heat-capacity data (`ideal_gas = ...` or `liquid = ...`), so its enthalpy is unknown"
            ),
            ThermoError::OutOfRange {
                component,
                t,
                t_min,
                t_max,
            } => write!(
                f,
                "{t:.2} K is outside the data of `{component}` ({t_min} K to {t_max} K)"
            ),
            ThermoError::NoTemperature { t_min, t_max, below } => write!(
                f,
                "the energy balance needs a temperature {} the data of the species present ({t_min} K to {t_max} K)",
                if *below { "below" } else { "above" }
            ),
        }
    }
}

#[derive(Clone, Debug)]
struct Range {
    form: ThermoForm,
    t_min: f64,
    t_max: f64,
    c: Vec<f64>,
    /// Added to the range's enthalpy (J/mol) and entropy (J/(mol K)).
    dh: f64,
    ds: f64,
}

impl Range {
    /// (Cp J/(mol K), H J/mol, S J/(mol K)) of the polynomial, before the shifts.
    fn raw(&self, t: f64) -> (f64, f64, f64) {
        let c = &self.c;
        match self.form {
            ThermoForm::Shomate => {
                let x = t / 1000.0;
                let cp = c[0] + c[1] * x + c[2] * x * x + c[3] * x.powi(3) + c[4] / (x * x);
                let h = (c[0] * x
                    + c[1] * x * x / 2.0
                    + c[2] * x.powi(3) / 3.0
                    + c[3] * x.powi(4) / 4.0
                    - c[4] / x
                    + c[5]
                    - c[7])
                    * 1000.0;
                let s = c[0] * x.ln() + c[1] * x + c[2] * x * x / 2.0 + c[3] * x.powi(3) / 3.0
                    - c[4] / (2.0 * x * x)
                    + c[6];
                (cp, h, s)
            }
            ThermoForm::Nasa7 => {
                let cp = R * (c[0] + c[1] * t + c[2] * t * t + c[3] * t.powi(3) + c[4] * t.powi(4));
                let h = R
                    * t
                    * (c[0]
                        + c[1] * t / 2.0
                        + c[2] * t * t / 3.0
                        + c[3] * t.powi(3) / 4.0
                        + c[4] * t.powi(4) / 5.0
                        + c[5] / t);
                let s = R
                    * (c[0] * t.ln()
                        + c[1] * t
                        + c[2] * t * t / 2.0
                        + c[3] * t.powi(3) / 3.0
                        + c[4] * t.powi(4) / 4.0
                        + c[6]);
                (cp, h, s)
            }
        }
    }

    fn eval(&self, t: f64) -> (f64, f64, f64) {
        let (cp, h, s) = self.raw(t);
        (cp, h + self.dh, s + self.ds)
    }
}

/// The phase a species' data describe.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Phase {
    Gas,
    Liquid,
}

/// One species: its molar mass and joined ranges of one phase (empty when it has none). A
/// species with ideal-gas data is a gas; one with liquid data only (molten sulfur) stays
/// liquid wherever it flows.
#[derive(Clone, Debug)]
pub struct Species {
    pub name: String,
    /// kg/mol
    pub molar_mass: f64,
    pub phase: Phase,
    ranges: Vec<Range>,
}

impl Species {
    fn new(c: &Component) -> Species {
        let (phase, data) = if c.ideal_gas.is_empty() && !c.liquid.is_empty() {
            (Phase::Liquid, &c.liquid)
        } else {
            (Phase::Gas, &c.ideal_gas)
        };
        let mut ranges: Vec<Range> = data
            .iter()
            .map(|r: &ThermoRange| Range {
                form: r.form,
                t_min: r.t_min,
                t_max: r.t_max,
                c: r.coeffs.clone(),
                dh: 0.0,
                ds: 0.0,
            })
            .collect();
        if let (Some(hf), false) = (c.formation_enthalpy, ranges.is_empty()) {
            // Anchor: the range holding 298.15 K (else the first). A Shomate polynomial gives
            // H - H(298.15 K) of its phase, to which the enthalpy of formation is added (NIST's
            // definition, also for a range that starts above 298.15 K); a NASA polynomial carries
            // the enthalpy of formation itself and is moved (by a few J/mol for the shipped
            // data) to meet the declared one at 298.15 K.
            let k = ranges
                .iter()
                .position(|r| r.t_min <= T_REF && T_REF <= r.t_max)
                .unwrap_or(0);
            ranges[k].dh = match ranges[k].form {
                ThermoForm::Shomate => hf,
                ThermoForm::Nasa7 => hf - ranges[k].raw(T_REF).1,
            };
            for j in k + 1..ranges.len() {
                let t = ranges[j].t_min;
                let (_, h0, s0) = ranges[j - 1].eval(t);
                let (_, h1, s1) = ranges[j].raw(t);
                ranges[j].dh = h0 - h1;
                ranges[j].ds = s0 - s1;
            }
            for j in (0..k).rev() {
                let t = ranges[j].t_max;
                let (_, h0, s0) = ranges[j + 1].eval(t);
                let (_, h1, s1) = ranges[j].raw(t);
                ranges[j].dh = h0 - h1;
                ranges[j].ds = s0 - s1;
            }
        }
        Species {
            name: c.name.clone(),
            molar_mass: c.molar_mass,
            phase,
            ranges,
        }
    }

    pub fn has_data(&self) -> bool {
        !self.ranges.is_empty()
    }

    /// The temperatures the data cover.
    pub fn t_range(&self) -> Option<(f64, f64)> {
        Some((self.ranges.first()?.t_min, self.ranges.last()?.t_max))
    }

    fn at(&self, t: f64) -> Result<(f64, f64, f64), ThermoError> {
        let Some((t_min, t_max)) = self.t_range() else {
            return Err(ThermoError::NoData {
                component: self.name.clone(),
            });
        };
        if !(t >= t_min && t <= t_max) {
            return Err(ThermoError::OutOfRange {
                component: self.name.clone(),
                t,
                t_min,
                t_max,
            });
        }
        let r = self
            .ranges
            .iter()
            .find(|r| t <= r.t_max)
            .unwrap_or(&self.ranges[self.ranges.len() - 1]);
        Ok(r.eval(t))
    }

    /// Heat capacity, J/(mol K).
    pub fn cp(&self, t: f64) -> Result<f64, ThermoError> {
        Ok(self.at(t)?.0)
    }
    /// Enthalpy on the formation reference, J/mol.
    pub fn h(&self, t: f64) -> Result<f64, ThermoError> {
        Ok(self.at(t)?.1)
    }
    /// Entropy at the standard pressure, J/(mol K).
    pub fn s(&self, t: f64) -> Result<f64, ThermoError> {
        Ok(self.at(t)?.2)
    }
    /// Gibbs energy at the standard pressure, J/mol.
    pub fn g(&self, t: f64) -> Result<f64, ThermoError> {
        let (_, h, s) = self.at(t)?;
        Ok(h - t * s)
    }
}

/// The thermodynamics of a model's components, indexed like `Model::components`.
#[derive(Clone, Debug)]
pub struct Thermo {
    pub species: Vec<Species>,
}

impl Thermo {
    pub fn new(components: &[Component]) -> Thermo {
        Thermo {
            species: components.iter().map(Species::new).collect(),
        }
    }

    /// Enthalpy flow of component flows `n` (mol/s) at `t`, W. Species without flow are skipped.
    pub fn enthalpy_flow(&self, n: &[f64], t: f64) -> Result<f64, ThermoError> {
        let mut h = 0.0;
        for (sp, &ni) in self.species.iter().zip(n) {
            if ni != 0.0 {
                h += ni * sp.h(t)?;
            }
        }
        Ok(h)
    }

    /// Heat-capacity flow, W/K.
    pub fn cp_flow(&self, n: &[f64], t: f64) -> Result<f64, ThermoError> {
        let mut c = 0.0;
        for (sp, &ni) in self.species.iter().zip(n) {
            if ni != 0.0 {
                c += ni * sp.cp(t)?;
            }
        }
        Ok(c)
    }

    /// Entropy flow at `t` and `p`, W/K: for the gases of the stream
    /// `sum n_i (S_i(T) - R ln(y_i p / p_standard))` with `y_i` over the gases, for liquids
    /// `n_i S_i(T)` (incompressible, unmixed).
    pub fn entropy_flow(&self, n: &[f64], t: f64, p: f64) -> Result<f64, ThermoError> {
        let gas: f64 = self
            .species
            .iter()
            .zip(n)
            .filter(|(sp, _)| sp.phase == Phase::Gas)
            .map(|(_, x)| x)
            .sum();
        let mut s = 0.0;
        for (sp, &ni) in self.species.iter().zip(n) {
            if ni > 0.0 {
                s += ni * sp.s(t)?;
                if sp.phase == Phase::Gas {
                    s -= ni * R * (ni / gas * p / P_STANDARD).ln();
                }
            }
        }
        Ok(s)
    }

    /// The temperature at which flows `n` at pressure `p` have entropy flow `s` (W/K), by the
    /// same safeguarded Newton as [`Thermo::temperature`] (`dS/dT = Cp / T`).
    pub fn temperature_at_entropy(
        &self,
        n: &[f64],
        p: f64,
        s: f64,
        guess: f64,
    ) -> Result<f64, ThermoError> {
        if n.iter().all(|&x| x == 0.0) {
            return Ok(guess);
        }
        let (mut lo, mut hi) = self.common_range(n)?;
        let (t_min, t_max) = (lo, hi);
        if self.entropy_flow(n, lo, p)? > s {
            return Err(ThermoError::NoTemperature {
                t_min,
                t_max,
                below: true,
            });
        }
        if self.entropy_flow(n, hi, p)? < s {
            return Err(ThermoError::NoTemperature {
                t_min,
                t_max,
                below: false,
            });
        }
        let mut t = if guess > lo && guess < hi {
            guess
        } else {
            0.5 * (lo + hi)
        };
        for _ in 0..200 {
            let f = self.entropy_flow(n, t, p)? - s;
            if f > 0.0 {
                hi = t;
            } else {
                lo = t;
            }
            let mut next = t - f * t / self.cp_flow(n, t)?;
            if !(next > lo && next < hi) {
                next = 0.5 * (lo + hi);
            }
            if (next - t).abs() < 1e-9 || hi - lo < 1e-9 {
                return Ok(next);
            }
            t = next;
        }
        Ok(t)
    }

    /// The temperatures the data of every species with a flow cover.
    pub fn common_range(&self, n: &[f64]) -> Result<(f64, f64), ThermoError> {
        let mut lo = f64::NEG_INFINITY;
        let mut hi = f64::INFINITY;
        for (sp, &ni) in self.species.iter().zip(n) {
            if ni != 0.0 {
                let (a, b) = sp.t_range().ok_or_else(|| ThermoError::NoData {
                    component: sp.name.clone(),
                })?;
                lo = lo.max(a);
                hi = hi.min(b);
            }
        }
        Ok((lo, hi))
    }

    /// The temperature at which flows `n` have enthalpy flow `h` (W): safeguarded Newton inside
    /// the common data range, to 1e-9 K. A stream without flow keeps `guess`.
    pub fn temperature(&self, n: &[f64], h: f64, guess: f64) -> Result<f64, ThermoError> {
        if n.iter().all(|&x| x == 0.0) {
            return Ok(guess);
        }
        let (mut lo, mut hi) = self.common_range(n)?;
        let (t_min, t_max) = (lo, hi);
        if lo > hi {
            return Err(ThermoError::NoTemperature {
                t_min,
                t_max,
                below: false,
            });
        }
        if self.enthalpy_flow(n, lo)? > h {
            return Err(ThermoError::NoTemperature {
                t_min,
                t_max,
                below: true,
            });
        }
        if self.enthalpy_flow(n, hi)? < h {
            return Err(ThermoError::NoTemperature {
                t_min,
                t_max,
                below: false,
            });
        }
        let mut t = if guess > lo && guess < hi {
            guess
        } else {
            0.5 * (lo + hi)
        };
        for _ in 0..200 {
            let f = self.enthalpy_flow(n, t)? - h;
            if f > 0.0 {
                hi = t;
            } else {
                lo = t;
            }
            let step = f / self.cp_flow(n, t)?;
            let mut next = t - step;
            if !(next > lo && next < hi) {
                next = 0.5 * (lo + hi);
            }
            if (next - t).abs() < 1e-9 || hi - lo < 1e-9 {
                return Ok(next);
            }
            t = next;
        }
        Ok(t)
    }
}
