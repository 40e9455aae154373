//! Statistics of a sample: mean, standard deviation, quantiles (linear interpolation between
//! order statistics, Hyndman and Fan's type 7), conditional value at risk, histograms.

use crate::ir::StatKind;
use serde::Serialize;

pub fn mean(x: &[f64]) -> f64 {
    if x.is_empty() {
        return f64::NAN;
    }
    x.iter().sum::<f64>() / x.len() as f64
}

/// The sample standard deviation (divisor n - 1).
pub fn std(x: &[f64]) -> f64 {
    if x.len() < 2 {
        return f64::NAN;
    }
    let m = mean(x);
    (x.iter().map(|v| (v - m).powi(2)).sum::<f64>() / (x.len() - 1) as f64).sqrt()
}

/// The `p`-quantile of sorted values.
pub fn quantile_sorted(s: &[f64], p: f64) -> f64 {
    if s.is_empty() {
        return f64::NAN;
    }
    let h = (s.len() - 1) as f64 * p;
    let (lo, frac) = (h.floor() as usize, h - h.floor());
    if lo + 1 < s.len() {
        s[lo] + frac * (s[lo + 1] - s[lo])
    } else {
        s[lo]
    }
}

fn sorted(x: &[f64]) -> Vec<f64> {
    let mut s = x.to_vec();
    s.sort_by(f64::total_cmp);
    s
}

pub fn quantile(x: &[f64], p: f64) -> f64 {
    quantile_sorted(&sorted(x), p)
}

/// The mean beyond the `p`-quantile on the side of the nearer tail: of the lowest `p` of the
/// values for `p < 0.5`, of the highest `1 - p` otherwise. At least one value is averaged.
pub fn cvar(x: &[f64], p: f64) -> f64 {
    let s = sorted(x);
    if s.is_empty() {
        return f64::NAN;
    }
    if p < 0.5 {
        let k = ((p * s.len() as f64 - 1e-9).ceil() as usize).clamp(1, s.len());
        mean(&s[..k])
    } else {
        let k = (((1.0 - p) * s.len() as f64 - 1e-9).ceil() as usize).clamp(1, s.len());
        mean(&s[s.len() - k..])
    }
}

/// A statistic of the per-sample values `x`.
pub fn statistic(kind: StatKind, x: &[f64], p: f64) -> f64 {
    match kind {
        StatKind::Mean => mean(x),
        StatKind::Std => std(x),
        StatKind::Quantile => quantile(x, p),
        StatKind::Cvar => cvar(x, p),
        StatKind::Prob => {
            if x.is_empty() {
                f64::NAN
            } else {
                // `p = 1` counts the limit itself (`prob(a >= b)`).
                let hit = |v: f64| if p >= 0.5 { v >= 0.0 } else { v > 0.0 };
                x.iter().filter(|&&v| hit(v)).count() as f64 / x.len() as f64
            }
        }
    }
}

/// What a study reports of one quantity over its samples.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Summary {
    pub n: usize,
    pub mean: f64,
    pub std: f64,
    /// The standard error of the mean.
    pub sem: f64,
    pub min: f64,
    pub p05: f64,
    pub p50: f64,
    pub p95: f64,
    pub max: f64,
    /// The mean of the lowest and of the highest 5 %.
    pub cvar05_low: f64,
    pub cvar95_high: f64,
}

pub fn summary(x: &[f64]) -> Summary {
    let s = sorted(x);
    let sd = std(x);
    Summary {
        n: x.len(),
        mean: mean(x),
        std: sd,
        sem: sd / (x.len() as f64).sqrt(),
        min: s.first().copied().unwrap_or(f64::NAN),
        p05: quantile_sorted(&s, 0.05),
        p50: quantile_sorted(&s, 0.5),
        p95: quantile_sorted(&s, 0.95),
        max: s.last().copied().unwrap_or(f64::NAN),
        cvar05_low: cvar(x, 0.05),
        cvar95_high: cvar(x, 0.95),
    }
}

/// Equal-width bins over the values' range: (lower edges, width, counts).
pub fn histogram(x: &[f64], bins: usize) -> (Vec<f64>, f64, Vec<usize>) {
    let lo = x.iter().copied().fold(f64::INFINITY, f64::min);
    let hi = x.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    if !lo.is_finite() || bins == 0 {
        return (vec![], 0.0, vec![]);
    }
    let width = if hi > lo {
        (hi - lo) / bins as f64
    } else {
        1e-9_f64.max(lo.abs() * 1e-9)
    };
    let mut counts = vec![0; bins];
    for v in x {
        let k = (((v - lo) / width).floor() as usize).min(bins - 1);
        counts[k] += 1;
    }
    let edges = (0..bins).map(|k| lo + k as f64 * width).collect();
    (edges, width, counts)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn quantiles_interpolate_between_order_statistics() {
        let x = [4.0, 1.0, 3.0, 2.0, 5.0];
        assert_eq!(quantile(&x, 0.5), 3.0);
        assert_eq!(quantile(&x, 0.25), 2.0);
        assert!((quantile(&x, 0.1) - 1.4).abs() < 1e-15);
        assert_eq!(std(&[1.0, 3.0]), 2f64.sqrt());
    }

    #[test]
    fn cvar_averages_the_nearer_tail() {
        let x: Vec<f64> = (1..=100).map(f64::from).collect();
        assert_eq!(cvar(&x, 0.05), 3.0);
        assert_eq!(cvar(&x, 0.95), 98.0);
        assert_eq!(statistic(StatKind::Prob, &[-1.0, 0.5, 2.0, 0.0], 0.0), 0.5);
    }
}
