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

    /// ln K - ln Q at extent `x`, adiabatic from `feed` (Q on partial pressures over 1 bar), and
    /// its derivative in `x`: along the adiabat `dT/dx = -dH_r / Cp`,
    /// `d ln K / dT = dH_r / (R T^2)` (van 't Hoff, exact for these data), and
    /// `d ln Q / dx = 1/n_SO3 + 1/n_SO2 + 1/(4 n_O2) - 1/(4 n_gas)`. The adiabat's temperature
    /// is solved from `t_guess`, and the point found is returned with `dT/dx` there, from which
    /// the next extent's temperature is predicted.
    pub fn gap_slope(
        &self,
        feed: &StreamState,
        h: f64,
        x: f64,
        t_guess: f64,
    ) -> Result<GapPoint, OpError> {
        let n = self.advance(&feed.flows, x);
        let t = self.th.temperature(&n, h, t_guess)?;
        let total = self.gas_total(&n);
        let y = |k: usize| n[k] / total;
        let ln_q = y(self.so3).ln()
            - y(self.so2).ln()
            - 0.5 * y(self.o2).ln()
            - 0.5 * (feed.p / P_STANDARD).ln();
        let gap = self.ln_k(t)? - ln_q;
        let dh = self.sp(self.so3).h(t)? - self.sp(self.so2).h(t)? - 0.5 * self.sp(self.o2).h(t)?;
        let cp = self.th.cp_flow(&n, t)?;
        let dlnq = 1.0 / n[self.so3] + 1.0 / n[self.so2] + 0.25 / n[self.o2] - 0.25 / total;
        Ok(GapPoint {
            gap,
            slope: -dh * dh / (R * t * t * cp) - dlnq,
            t,
            dt_dx: -dh / cp,
        })
    }

    /// The adiabatic equilibrium extent: the root of ln K - ln Q, which decreases strictly in
    /// the extent (Q rises and, the reaction being exothermic, K falls) and is infinite at both
    /// ends of the allowed extents. Newton's method in `r = ln(n_SO3 / n_SO2)`, in which
    /// ln Q is nearly linear (in the extent itself it has logarithmic poles at both ends, and
    /// Newton creeps towards a root near one of them), from the isothermal estimate
    /// `r = ln K(T_feed) + ln(y_O2 p)/2`; each step is kept inside a bracket of extents that
    /// every evaluation narrows (bisection when a step would leave it), down to a few units in
    /// the last place of the flows the extent moves (a finer extent does not change the
    /// outlet): a kinetic bed integrates towards this extent, and its error shows as a bias
    /// that grows as the bed nears equilibrium. Each point's temperature is solved from the
    /// one the previous point's `dT/dx` predicts.
    pub fn equilibrium(&self, feed: &StreamState, h: f64) -> Result<f64, OpError> {
        let (mut lo, mut hi) = self.extent_bounds(&feed.flows);
        if hi - lo <= 0.0 {
            return Ok(0.0);
        }
        let xtol = 4.0 * f64::EPSILON * lo.abs().max(hi.abs()) + 1e-300;
        let (n2, n3) = (feed.flows[self.so2], feed.flows[self.so3]);
        // The extent at which ln(n_SO3 / n_SO2) is `r`, and dx/dr there.
        let extent = |r: f64| {
            let e = (-r.abs()).exp();
            if r > 0.0 {
                (n2 - n3 * e) / (1.0 + e)
            } else {
                (n2 * e - n3) / (1.0 + e)
            }
        };
        let mut x = {
            let total = self.gas_total(&feed.flows);
            let y_o2 = feed.flows[self.o2] / total;
            let r = self.ln_k(feed.t)? + 0.5 * (y_o2 * feed.p / P_STANDARD).ln();
            let x = extent(r);
            if x.is_finite() && x > lo && x < hi {
                x
            } else {
                0.5 * (lo + hi)
            }
        };
        let mut t = feed.t;
        let mut from: Option<(f64, f64)> = None;
        for _ in 0..300 {
            let guess = match from {
                Some((x0, dt_dx)) => t + (x - x0) * dt_dx,
                None => t,
            };
            let p = self.gap_slope(feed, h, x, guess)?;
            (t, from) = (p.t, Some((x, p.dt_dx)));
            if p.gap == 0.0 {
                return Ok(x);
            }
            if p.gap > 0.0 {
                lo = x;
            } else {
                hi = x;
            }
            if hi - lo <= xtol {
                break;
            }
            let (a, b) = (n3 + x, n2 - x);
            let newton = if a > 0.0 && b > 0.0 {
                let dx_dr = a * b / (a + b);
                extent((a / b).ln() - p.gap / (p.slope * dx_dr))
            } else {
                x - p.gap / p.slope
            };
            let next = if newton.is_finite() && newton > lo && newton < hi {
                newton
            } else {
                0.5 * (lo + hi)
            };
            if (next - x).abs() <= xtol {
                // The step is below the resolution of the flows: the root is found.
                return Ok(next);
            }
            x = next;
        }
        Ok(0.5 * (lo + hi))
    }
}

/// A point on the adiabat: ln K - ln Q, its derivative in the extent, the temperature and its
/// derivative in the extent.
pub struct GapPoint {
    pub gap: f64,
    pub slope: f64,
    pub t: f64,
    pub dt_dx: f64,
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
