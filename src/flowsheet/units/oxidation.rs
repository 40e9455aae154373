//! SO2 + 1/2 O2 = SO3: its equilibrium from the components' data and the results every bed
//! reports; shared by the equilibrium bed, the kinetic bed and the conversion reactor.

use super::{species, Evaluated, OpError};
use crate::flowsheet::thermo::{Species, Thermo, P_STANDARD, R};
use crate::flowsheet::StreamState;

/// The species of SO2 + 1/2 O2 = SO3, by component index.
pub struct Oxidation<'a> {
    pub so2: usize,
    pub o2: usize,
    pub so3: usize,
    pub th: &'a Thermo,
}

impl<'a> Oxidation<'a> {
    pub fn new(th: &'a Thermo) -> Result<Oxidation<'a>, OpError> {
        Ok(Oxidation {
            so2: species(th, "SO2")?,
            o2: species(th, "O2")?,
            so3: species(th, "SO3")?,
            th,
        })
    }

    pub fn sp(&self, i: usize) -> &Species {
        &self.th.species[i]
    }

    /// The total flow of the gases: partial pressures are over the gas phase alone.
    pub fn gas_total(&self, n: &[f64]) -> f64 {
        self.th
            .species
            .iter()
            .zip(n)
            .filter(|(s, _)| s.is_gas())
            .map(|(_, x)| x)
            .sum()
    }

    /// ln K of SO2 + 1/2 O2 = SO3 at `t`, standard state 1 bar.
    pub fn ln_k(&self, t: f64) -> Result<f64, OpError> {
        let dg = self.sp(self.so3).g(t)? - self.sp(self.so2).g(t)? - 0.5 * self.sp(self.o2).g(t)?;
        Ok(-dg / (R * t))
    }

    /// Flows after extent `x` (mol/s) of the reaction.
    pub fn advance(&self, n0: &[f64], x: f64) -> Vec<f64> {
        let mut n = n0.to_vec();
        n[self.so2] -= x;
        n[self.o2] -= 0.5 * x;
        n[self.so3] += x;
        // The limiting species ends at zero, not at a rounding error below it.
        for k in [self.so2, self.o2, self.so3] {
            if n[k] < 0.0 && n[k] > -1e-12 * n0.iter().sum::<f64>().max(1e-300) {
                n[k] = 0.0;
            }
        }
        n
    }

    /// The extents the feed allows: SO3 all back to SO2, or the limiting reactant used up.
    pub fn extent_bounds(&self, n0: &[f64]) -> (f64, f64) {
        (-n0[self.so3], n0[self.so2].min(2.0 * n0[self.o2]))
    }

    /// ln K - ln Q at extent `x`, adiabatic from `feed` (Q on partial pressures over 1 bar).
    pub fn gap(
        &self,
        feed: &StreamState,
        h: f64,
        x: f64,
        t_guess: &mut f64,
    ) -> Result<f64, OpError> {
        let n = self.advance(&feed.flows, x);
        let t = self.th.temperature(&n, h, *t_guess)?;
        *t_guess = t;
        let total = self.gas_total(&n);
        let y = |k: usize| n[k] / total;
        let ln_q = y(self.so3).ln()
            - y(self.so2).ln()
            - 0.5 * y(self.o2).ln()
            - 0.5 * (feed.p / P_STANDARD).ln();
        Ok(self.ln_k(t)? - ln_q)
    }

    /// ln K - ln Q at extent `x` and its derivative in `x`: along the adiabat
    /// `dT/dx = -dH_r / Cp`, `d ln K / dT = dH_r / (R T^2)` (van 't Hoff, exact for these data),
    /// and `d ln Q / dx = 1/n_SO3 + 1/n_SO2 + 1/(4 n_O2) - 1/(4 n_gas)`.
    pub fn gap_slope(
        &self,
        feed: &StreamState,
        h: f64,
        x: f64,
        t_guess: &mut f64,
    ) -> Result<(f64, f64), OpError> {
        let g = self.gap(feed, h, x, t_guess)?;
        let t = *t_guess;
        let n = self.advance(&feed.flows, x);
        let dh = self.sp(self.so3).h(t)? - self.sp(self.so2).h(t)? - 0.5 * self.sp(self.o2).h(t)?;
        let cp = self.th.cp_flow(&n, t)?;
        let total = self.gas_total(&n);
        let dlnq = 1.0 / n[self.so3] + 1.0 / n[self.so2] + 0.25 / n[self.o2] - 0.25 / total;
        Ok((g, -dh * dh / (R * t * t * cp) - dlnq))
    }

    /// The adiabatic equilibrium extent: the root of ln K - ln Q, which decreases strictly in
    /// the extent (Q rises and, the reaction being exothermic, K falls) and is infinite at both
    /// ends of the allowed extents. Newton's method with its exact slope, kept inside a bracket
    /// that every evaluation narrows (bisection when a step would leave it), down to a few
    /// units in the last place of the extent: a kinetic bed integrates towards this extent,
    /// and its error shows as a bias that grows as the bed nears equilibrium.
    pub fn equilibrium(&self, feed: &StreamState, h: f64) -> Result<f64, OpError> {
        let (mut lo, mut hi) = self.extent_bounds(&feed.flows);
        if hi - lo <= 0.0 {
            return Ok(0.0);
        }
        let xtol = |lo: f64, hi: f64| 4.0 * f64::EPSILON * lo.abs().max(hi.abs()) + 1e-300;
        let mut t = feed.t;
        let mut x = 0.5 * (lo + hi);
        for _ in 0..300 {
            let (g, slope) = self.gap_slope(feed, h, x, &mut t)?;
            if g == 0.0 {
                return Ok(x);
            }
            if g > 0.0 {
                lo = x;
            } else {
                hi = x;
            }
            if hi - lo <= xtol(lo, hi) {
                break;
            }
            let newton = x - g / slope;
            let next = if newton.is_finite() && newton > lo && newton < hi {
                newton
            } else {
                0.5 * (lo + hi)
            };
            if (next - x).abs() <= xtol(lo, hi) {
                // The step is below the resolution of the extent: the root is found.
                return Ok(next);
            }
            x = next;
        }
        Ok(0.5 * (lo + hi))
    }
}

/// The results every bed reports: its conversion of SO2 and outlet temperature.
pub fn bed_result(
    ox: &Oxidation,
    feed: &StreamState,
    x: f64,
    h: f64,
) -> Result<Evaluated, OpError> {
    let n = ox.advance(&feed.flows, x);
    let t = ox.th.temperature(&n, h, feed.t)?;
    let conversion = if feed.flows[ox.so2] > 0.0 {
        x / feed.flows[ox.so2]
    } else {
        0.0
    };
    Ok(Evaluated {
        outlets: vec![StreamState::gas(n, t, feed.p)],
        // `conversion`, `T_out`: the first results of both beds.
        results: vec![conversion, t],
    })
}
