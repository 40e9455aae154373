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

use super::acid::Acid;
use super::{steam, Phase, StreamState};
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
    /// A species with a non-zero flow has no data for its phase.
    NoData {
        component: String,
        phase: &'static str,
    },
    /// Water or steam outside IAPWS-IF97, or a state it cannot give.
    Steam(String),
    /// A liquid the mixing model does not describe.
    Liquid(String),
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
            ThermoError::NoData { component, phase } => write!(
                f,
                "component `{component}` has no {phase} heat-capacity data (`{}`), so its enthalpy there is unknown",
                if *phase == "liquid" { "liquid = ..." } else { "ideal_gas = ..." }
            ),
            ThermoError::Steam(s) | ThermoError::Liquid(s) => f.write_str(s),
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

    /// Heat capacity and enthalpy alone (no logarithm): what energy balances need.
    fn eval_ch(&self, t: f64) -> (f64, f64) {
        let c = &self.c;
        match self.form {
            ThermoForm::Shomate => {
                let x = t / 1000.0;
                let (x2, x3) = (x * x, x * x * x);
                let cp = c[0] + c[1] * x + c[2] * x2 + c[3] * x3 + c[4] / x2;
                let h = (c[0] * x + c[1] * x2 / 2.0 + c[2] * x3 / 3.0 + c[3] * x3 * x / 4.0
                    - c[4] / x
                    + c[5]
                    - c[7])
                    * 1000.0;
                (cp, h + self.dh)
            }
            ThermoForm::Nasa7 => {
                let (t2, t3) = (t * t, t * t * t);
                let cp = R * (c[0] + c[1] * t + c[2] * t2 + c[3] * t3 + c[4] * t3 * t);
                let h = R
                    * t
                    * (c[0]
                        + c[1] * t / 2.0
                        + c[2] * t2 / 3.0
                        + c[3] * t3 / 4.0
                        + c[4] * t3 * t / 5.0
                        + c[5] / t);
                (cp, h + self.dh)
            }
        }
    }
}

/// One species: its molar mass and its joined ranges of ideal-gas and of liquid data (either
/// may be empty). A species with liquid data only (molten sulfur) stays liquid wherever it
/// flows, also in a gas stream; a solute's liquid data are its aqueous state.
#[derive(Clone, Debug)]
pub struct Species {
    pub name: String,
    pub formula: String,
    /// kg/mol
    pub molar_mass: f64,
    gas: Vec<Range>,
    liquid: Vec<Range>,
}

/// Ranges joined so that H and S are continuous, anchored at 298.15 K on `hf` (J/mol), or for
/// a Shomate range without a declared value on its own H coefficient (NIST's definition).
fn joined(data: &[ThermoRange], hf: Option<f64>) -> Vec<Range> {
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
    if ranges.is_empty() {
        return ranges;
    }
    // Anchor: the range holding 298.15 K (else the first). A Shomate polynomial gives
    // H - H(298.15 K) of its phase, to which the enthalpy of formation is added (NIST's
    // definition, also for a range that starts above 298.15 K); a NASA polynomial carries
    // the enthalpy of formation itself and is moved (by a few J/mol for the shipped data) to
    // meet the declared one at 298.15 K.
    let k = ranges
        .iter()
        .position(|r| r.t_min <= T_REF && T_REF <= r.t_max)
        .unwrap_or(0);
    ranges[k].dh = match (ranges[k].form, hf) {
        (ThermoForm::Shomate, Some(hf)) => hf,
        (ThermoForm::Shomate, None) => ranges[k].c[7] * 1000.0,
        (ThermoForm::Nasa7, Some(hf)) => hf - ranges[k].raw(T_REF).1,
        (ThermoForm::Nasa7, None) => 0.0,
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
    ranges
}

fn span(ranges: &[Range]) -> Option<(f64, f64)> {
    Some((ranges.first()?.t_min, ranges.last()?.t_max))
}

fn eval_in(
    ranges: &[Range],
    name: &str,
    what: &'static str,
    t: f64,
) -> Result<(f64, f64, f64), ThermoError> {
    let Some((t_min, t_max)) = span(ranges) else {
        return Err(ThermoError::NoData {
            component: name.to_string(),
            phase: what,
        });
    };
    if !(t >= t_min && t <= t_max) {
        return Err(ThermoError::OutOfRange {
            component: name.to_string(),
            t,
            t_min,
            t_max,
        });
    }
    let r = ranges
        .iter()
        .find(|r| t <= r.t_max)
        .unwrap_or(&ranges[ranges.len() - 1]);
    Ok(r.eval(t))
}

/// [`eval_in`] for the heat capacity and enthalpy alone.
fn eval_in_ch(
    ranges: &[Range],
    name: &str,
    what: &'static str,
    t: f64,
) -> Result<(f64, f64), ThermoError> {
    let (Some(first), Some(last)) = (ranges.first(), ranges.last()) else {
        return Err(ThermoError::NoData {
            component: name.to_string(),
            phase: what,
        });
    };
    if !(t >= first.t_min && t <= last.t_max) {
        // The full check words the error.
        return eval_in(ranges, name, what, t).map(|(cp, h, _)| (cp, h));
    }
    let r = ranges.iter().find(|r| t <= r.t_max).unwrap_or(last);
    Ok(r.eval_ch(t))
}

impl Species {
    fn new(c: &Component) -> Species {
        let (gas_hf, liquid_hf) = if c.ideal_gas.is_empty() {
            (None, c.formation_enthalpy)
        } else {
            (c.formation_enthalpy, c.liquid_formation_enthalpy)
        };
        Species {
            name: c.name.clone(),
            formula: c.formula.clone(),
            molar_mass: c.molar_mass,
            gas: joined(&c.ideal_gas, gas_hf),
            liquid: joined(&c.liquid, liquid_hf),
        }
    }

    /// Whether the species is a gas in a gas stream (it has ideal-gas data, or no data).
    pub fn is_gas(&self) -> bool {
        !self.gas.is_empty() || self.liquid.is_empty()
    }

    /// Whether the species has liquid data.
    pub fn has_liquid(&self) -> bool {
        !self.liquid.is_empty()
    }

    /// The data a gas stream uses: the ideal gas, or the liquid for a species without gas data.
    fn vapour_ranges(&self) -> (&[Range], &'static str) {
        if self.gas.is_empty() && !self.liquid.is_empty() {
            (&self.liquid, "liquid")
        } else {
            (&self.gas, "ideal-gas")
        }
    }

    fn at(&self, t: f64) -> Result<(f64, f64, f64), ThermoError> {
        let (r, what) = self.vapour_ranges();
        eval_in(r, &self.name, what, t)
    }

    fn at_liquid(&self, t: f64) -> Result<(f64, f64, f64), ThermoError> {
        eval_in(&self.liquid, &self.name, "liquid", t)
    }

    /// Liquid heat capacity, J/(mol K), and enthalpy on the formation reference, J/mol.
    pub fn cp_liquid(&self, t: f64) -> Result<f64, ThermoError> {
        Ok(eval_in_ch(&self.liquid, &self.name, "liquid", t)?.0)
    }
    pub fn h_liquid(&self, t: f64) -> Result<f64, ThermoError> {
        Ok(eval_in_ch(&self.liquid, &self.name, "liquid", t)?.1)
    }
    pub fn s_liquid(&self, t: f64) -> Result<f64, ThermoError> {
        Ok(self.at_liquid(t)?.2)
    }

    /// The temperatures of the liquid data.
    pub fn t_range_liquid(&self) -> Option<(f64, f64)> {
        span(&self.liquid)
    }

    pub fn has_data(&self) -> bool {
        !self.vapour_ranges().0.is_empty()
    }

    /// The temperatures the data of a gas stream cover.
    pub fn t_range(&self) -> Option<(f64, f64)> {
        span(self.vapour_ranges().0)
    }

    /// Heat capacity, J/(mol K), and enthalpy on the formation reference, J/mol.
    pub fn cp_h(&self, t: f64) -> Result<(f64, f64), ThermoError> {
        let (r, what) = self.vapour_ranges();
        eval_in_ch(r, &self.name, what, t)
    }
    /// Heat capacity, J/(mol K).
    pub fn cp(&self, t: f64) -> Result<f64, ThermoError> {
        Ok(self.cp_h(t)?.0)
    }
    /// Enthalpy on the formation reference, J/mol.
    pub fn h(&self, t: f64) -> Result<f64, ThermoError> {
        Ok(self.cp_h(t)?.1)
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
    /// Water for IAPWS-IF97 streams: its index, liquid enthalpy of formation (J/mol) and the
    /// IF97 enthalpy (J/kg) at the same reference state, 298.15 K and 1 bar.
    water: Option<(usize, f64, f64)>,
    acid: Acid,
}

impl Thermo {
    pub fn new(components: &[Component]) -> Thermo {
        let species: Vec<Species> = components.iter().map(Species::new).collect();
        let water = species
            .iter()
            .position(|s| s.formula == "H2O" && s.has_liquid())
            .and_then(|i| {
                let hl = species[i].h_liquid(T_REF).ok()?;
                let h97 = steam::h_pt(P_STANDARD, T_REF).ok()?;
                Some((i, hl, h97))
            });
        let acid = Acid::new(&species);
        Thermo {
            species,
            water,
            acid,
        }
    }

    /// Whether flows `n` are pure water (a stream of them is computed by IAPWS-IF97).
    pub fn is_water(&self, n: &[f64]) -> bool {
        match self.water {
            Some((w, ..)) => n.iter().enumerate().all(|(i, x)| *x == 0.0 || i == w) && n[w] > 0.0,
            None => false,
        }
    }

    /// A liquid's flows after free SO3 and free water have reacted to sulfuric acid (they
    /// cannot coexist in a liquid: the reaction is instantaneous and complete).
    pub fn react_liquid(&self, n: Vec<f64>) -> Vec<f64> {
        self.acid.react(n)
    }

    /// The phase of a liquid with flows `n`: water by IAPWS-IF97 when it is pure water.
    pub fn liquid_phase(&self, n: &[f64]) -> Phase {
        if self.is_water(n) {
            Phase::Water
        } else {
            Phase::Liquid
        }
    }

    /// Enthalpy flow of a stream on the formation reference, W.
    pub fn enthalpy(&self, st: &StreamState) -> Result<f64, ThermoError> {
        match st.phase {
            Phase::Vapour => self.enthalpy_flow(&st.flows, st.t),
            Phase::Liquid => self.liquid_enthalpy(&st.flows, st.t),
            Phase::Water => self.water_enthalpy(st),
        }
    }

    /// The stream of flows `n` at pressure `p` in `phase` whose enthalpy flow is `h` (W): its
    /// temperature (and for water its vapour fraction), starting from `guess` (K).
    pub fn with_enthalpy(
        &self,
        n: Vec<f64>,
        p: f64,
        phase: Phase,
        h: f64,
        guess: f64,
    ) -> Result<StreamState, ThermoError> {
        match phase {
            Phase::Vapour => {
                let t = self.temperature(&n, h, guess)?;
                Ok(StreamState {
                    flows: n,
                    t,
                    p,
                    phase,
                    vf: 1.0,
                })
            }
            Phase::Liquid => {
                let t = self.liquid_temperature(&n, h, guess)?;
                Ok(StreamState {
                    flows: n,
                    t,
                    p,
                    phase,
                    vf: 0.0,
                })
            }
            Phase::Water => self.water_state(n, p, h, guess),
        }
    }

    /// The stream of flows `n` at `t` and `p` in `phase`; water takes the vapour fraction its
    /// temperature gives (at the saturation temperature, `vf`).
    pub fn state_at(&self, n: &[f64], p: f64, phase: Phase, t: f64, vf: f64) -> StreamState {
        let vf = match phase {
            Phase::Vapour => 1.0,
            Phase::Liquid => 0.0,
            Phase::Water => match steam::t_sat(p) {
                Ok(ts) if p < steam::P_CRIT => {
                    if t > ts + 1e-9 {
                        1.0
                    } else if t < ts - 1e-9 {
                        0.0
                    } else {
                        vf
                    }
                }
                _ => {
                    if t > steam::T_CRIT {
                        1.0
                    } else {
                        0.0
                    }
                }
            },
        };
        StreamState {
            flows: n.to_vec(),
            t,
            p,
            phase,
            vf,
        }
    }

    fn water(&self) -> Result<(usize, f64, f64), ThermoError> {
        self.water.ok_or_else(|| {
            ThermoError::Steam(
                "water or steam needs a component with formula \"H2O\" and liquid data (its liquid enthalpy of formation is the reference of IAPWS-IF97 enthalpies)".into(),
            )
        })
    }

    /// IF97 specific enthalpy (J/kg) of a water stream's state.
    fn water_h97(st: &StreamState) -> Result<f64, ThermoError> {
        let steam = |e: steam::SteamError| ThermoError::Steam(e.0);
        let on_line = (steam::P_TRIPLE..steam::P_CRIT).contains(&st.p);
        if on_line {
            let ts = steam::t_sat(st.p).map_err(steam)?;
            if st.vf > 0.0 && st.vf < 1.0 || (st.t - ts).abs() < 1e-6 {
                return steam::h_px(st.p, st.vf.clamp(0.0, 1.0)).map_err(steam);
            }
        }
        steam::h_pt(st.p, st.t).map_err(steam)
    }

    fn water_enthalpy(&self, st: &StreamState) -> Result<f64, ThermoError> {
        let (w, hl, h97_ref) = self.water()?;
        if st.total() == 0.0 {
            return Ok(0.0);
        }
        if !self.is_water(&st.flows) {
            return Err(ThermoError::Steam(
                "a water or steam stream holds a species other than water".into(),
            ));
        }
        let n = st.flows[w];
        let mm = self.species[w].molar_mass;
        Ok(n * (hl + mm * (Self::water_h97(st)? - h97_ref)))
    }

    fn water_state(
        &self,
        n: Vec<f64>,
        p: f64,
        h: f64,
        guess: f64,
    ) -> Result<StreamState, ThermoError> {
        let steam = |e: steam::SteamError| ThermoError::Steam(e.0);
        let (w, hl, h97_ref) = self.water()?;
        let nw = n[w];
        if nw == 0.0 {
            return Ok(StreamState {
                flows: n,
                t: guess,
                p,
                phase: Phase::Water,
                vf: 0.0,
            });
        }
        let mm = self.species[w].molar_mass;
        let h97 = (h / nw - hl) / mm + h97_ref;
        let (t, vf) = if (steam::P_TRIPLE..steam::P_CRIT).contains(&p) {
            let (l, v) = (
                steam::h_px(p, 0.0).map_err(steam)?,
                steam::h_px(p, 1.0).map_err(steam)?,
            );
            if h97 >= l && h97 <= v {
                (steam::t_sat(p).map_err(steam)?, (h97 - l) / (v - l))
            } else {
                let t = steam::t_ph(p, h97).map_err(steam)?;
                (t, if h97 < l { 0.0 } else { 1.0 })
            }
        } else {
            let t = steam::t_ph(p, h97).map_err(steam)?;
            (t, if t > steam::T_CRIT { 1.0 } else { 0.0 })
        };
        Ok(StreamState {
            flows: n,
            t,
            p,
            phase: Phase::Water,
            vf,
        })
    }

    /// Specific volume flow of a liquid or water stream, m^3/s, where it is known: water by
    /// IAPWS-IF97 (a single phase).
    pub fn water_volume_flow(&self, st: &StreamState) -> Result<f64, ThermoError> {
        let (w, ..) = self.water()?;
        if st.phase != Phase::Water || st.vf > 0.0 {
            return Err(ThermoError::Steam(
                "the volume of this stream is known only for liquid water".into(),
            ));
        }
        let mm = self.species[w].molar_mass;
        let steam = |e: steam::SteamError| ThermoError::Steam(e.0);
        // On the saturation line (t_sat exactly) IF97's region by (p, T) is a matter of
        // rounding: the liquid's volume from the saturation line itself.
        let saturated = (steam::P_TRIPLE..steam::P_CRIT).contains(&st.p)
            && (st.t - steam::t_sat(st.p).map_err(steam)?).abs() < 1e-6;
        let v = if saturated {
            steam::v_px(st.p, 0.0).map_err(steam)?
        } else {
            steam::v_pt(st.p, st.t).map_err(steam)?
        };
        Ok(st.flows[w] * mm * v)
    }

    /// Enthalpy flow of a liquid solution, W: the species' liquid enthalpies and the mixing
    /// enthalpy of sulfuric acid or oleum.
    pub fn liquid_enthalpy(&self, n: &[f64], t: f64) -> Result<f64, ThermoError> {
        let mut h = 0.0;
        for (sp, &ni) in self.species.iter().zip(n) {
            if ni != 0.0 {
                h += ni * sp.h_liquid(t)?;
            }
        }
        Ok(h + self.acid.excess(n, t, &self.species)?.0)
    }

    /// Heat-capacity flow of a liquid solution, W/K.
    pub fn liquid_cp(&self, n: &[f64], t: f64) -> Result<f64, ThermoError> {
        let mut c = 0.0;
        for (sp, &ni) in self.species.iter().zip(n) {
            if ni != 0.0 {
                c += ni * sp.cp_liquid(t)?;
            }
        }
        Ok(c + self.acid.excess(n, t, &self.species)?.1)
    }

    /// The temperatures the liquid data of every species with a flow cover.
    pub fn liquid_range(&self, n: &[f64]) -> Result<(f64, f64), ThermoError> {
        let mut lo = f64::NEG_INFINITY;
        let mut hi = f64::INFINITY;
        for (sp, &ni) in self.species.iter().zip(n) {
            if ni != 0.0 {
                let (a, b) = sp.t_range_liquid().ok_or_else(|| ThermoError::NoData {
                    component: sp.name.clone(),
                    phase: "liquid",
                })?;
                lo = lo.max(a);
                hi = hi.min(b);
            }
        }
        Ok((lo, hi))
    }

    /// The temperature at which a liquid of flows `n` has enthalpy flow `h`.
    pub fn liquid_temperature(&self, n: &[f64], h: f64, guess: f64) -> Result<f64, ThermoError> {
        if n.iter().all(|&x| x == 0.0) {
            return Ok(guess);
        }
        let (lo, hi) = self.liquid_range(n)?;
        solve_t(
            lo,
            hi,
            |t| self.liquid_enthalpy(n, t),
            |t| self.liquid_cp(n, t),
            h,
            guess,
        )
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
            .filter(|(sp, _)| sp.is_gas())
            .map(|(_, x)| x)
            .sum();
        let mut s = 0.0;
        for (sp, &ni) in self.species.iter().zip(n) {
            if ni > 0.0 {
                s += ni * sp.s(t)?;
                if sp.is_gas() {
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
                    phase: "ideal-gas",
                })?;
                lo = lo.max(a);
                hi = hi.min(b);
            }
        }
        Ok((lo, hi))
    }

    /// The temperature at which gas flows `n` have enthalpy flow `h` (W): safeguarded Newton
    /// inside the common data range, to 1e-9 K. A stream without flow keeps `guess`.
    pub fn temperature(&self, n: &[f64], h: f64, guess: f64) -> Result<f64, ThermoError> {
        if n.iter().all(|&x| x == 0.0) {
            return Ok(guess);
        }
        let (lo, hi) = self.common_range(n)?;
        solve_t_with(lo, hi, |t| self.enthalpy_cp_flow(n, t), h, guess)
    }

    /// Enthalpy flow (W) and heat-capacity flow (W/K) of a gas stream, in one pass.
    pub fn enthalpy_cp_flow(&self, n: &[f64], t: f64) -> Result<(f64, f64), ThermoError> {
        let (mut h, mut c) = (0.0, 0.0);
        for (sp, &ni) in self.species.iter().zip(n) {
            if ni != 0.0 {
                let (cpi, hi) = sp.cp_h(t)?;
                h += ni * hi;
                c += ni * cpi;
            }
        }
        Ok((h, c))
    }
}

/// [`solve_t`] with the enthalpy and the heat capacity from one function, `hc(t) = (h, cp)`.
fn solve_t_with(
    mut lo: f64,
    mut hi: f64,
    hc: impl Fn(f64) -> Result<(f64, f64), ThermoError>,
    target: f64,
    guess: f64,
) -> Result<f64, ThermoError> {
    let (t_min, t_max) = (lo, hi);
    if !target.is_finite() {
        return Err(ThermoError::Liquid(format!(
            "an energy balance gave a non-finite enthalpy ({target})"
        )));
    }
    if lo > hi {
        return Err(ThermoError::NoTemperature {
            t_min,
            t_max,
            below: false,
        });
    }
    // The guess first: a warm guess is usually a Newton step or two from the answer, and the
    // ends of the range are needed only when it is not inside them.
    let mut t = if guess > lo && guess < hi {
        guess
    } else {
        0.5 * (lo + hi)
    };
    let mut bracketed = false;
    for _ in 0..200 {
        let (h, cp) = hc(t)?;
        let f = h - target;
        if f > 0.0 {
            hi = t;
        } else {
            lo = t;
        }
        let mut next = t - f / cp;
        if !(next > lo && next < hi) {
            if !bracketed {
                // Leaving the range: make sure the target lies inside it.
                if hc(t_min)?.0 > target {
                    return Err(ThermoError::NoTemperature {
                        t_min,
                        t_max,
                        below: true,
                    });
                }
                if hc(t_max)?.0 < target {
                    return Err(ThermoError::NoTemperature {
                        t_min,
                        t_max,
                        below: false,
                    });
                }
                bracketed = true;
            }
            next = 0.5 * (lo + hi);
        }
        if (next - t).abs() < 1e-9 || hi - lo < 1e-9 {
            if !bracketed && (next <= t_min || next >= t_max) {
                return solve_t(
                    t_min,
                    t_max,
                    |x| Ok(hc(x)?.0),
                    |x| Ok(hc(x)?.1),
                    target,
                    guess,
                );
            }
            return Ok(next);
        }
        t = next;
    }
    Ok(t)
}

/// The temperature in `[lo, hi]` where `h(t) = target`, by Newton on `cp` safeguarded by
/// bisection, to 1e-9 K; an error when the target lies outside `[h(lo), h(hi)]`.
fn solve_t(
    mut lo: f64,
    mut hi: f64,
    h: impl Fn(f64) -> Result<f64, ThermoError>,
    cp: impl Fn(f64) -> Result<f64, ThermoError>,
    target: f64,
    guess: f64,
) -> Result<f64, ThermoError> {
    let (t_min, t_max) = (lo, hi);
    if !target.is_finite() {
        return Err(ThermoError::Liquid(format!(
            "an energy balance gave a non-finite enthalpy ({target})"
        )));
    }
    if lo > hi {
        return Err(ThermoError::NoTemperature {
            t_min,
            t_max,
            below: false,
        });
    }
    if h(lo)? > target {
        return Err(ThermoError::NoTemperature {
            t_min,
            t_max,
            below: true,
        });
    }
    if h(hi)? < target {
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
        let f = h(t)? - target;
        if f > 0.0 {
            hi = t;
        } else {
            lo = t;
        }
        let mut next = t - f / cp(t)?;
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
