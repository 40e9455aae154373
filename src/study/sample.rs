//! Random samples of a study's uncertain inputs: one ChaCha8 stream per sample index (so a
//! sample is the same whatever thread, chunk or shard computes it), inverse-CDF draws (so that
//! truncation and Latin hypercube sampling are exact), and the distributions' moments for tests
//! and reports.

use crate::ir::Distribution;
use rand_chacha::rand_core::{RngCore, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// The standard normal CDF.
pub fn norm_cdf(x: f64) -> f64 {
    0.5 * libm::erfc(-x / std::f64::consts::SQRT_2)
}

/// The standard normal quantile: Acklam's rational approximation (relative error 1.15e-9)
/// refined by one Halley step on `erfc`, which brings it to about machine precision.
pub fn norm_quantile(p: f64) -> f64 {
    if p <= 0.0 {
        return f64::NEG_INFINITY;
    }
    if p >= 1.0 {
        return f64::INFINITY;
    }
    const A: [f64; 6] = [
        -3.969_683_028_665_376e1,
        2.209_460_984_245_205e2,
        -2.759_285_104_469_687e2,
        1.383_577_518_672_69e2,
        -3.066_479_806_614_716e1,
        2.506_628_277_459_239,
    ];
    const B: [f64; 5] = [
        -5.447_609_879_822_406e1,
        1.615_858_368_580_409e2,
        -1.556_989_798_598_866e2,
        6.680_131_188_771_972e1,
        -1.328_068_155_288_572e1,
    ];
    const C: [f64; 6] = [
        -7.784_894_002_430_293e-3,
        -3.223_964_580_411_365e-1,
        -2.400_758_277_161_838,
        -2.549_732_539_343_734,
        4.374_664_141_464_968,
        2.938_163_982_698_783,
    ];
    const D: [f64; 4] = [
        7.784_695_709_041_462e-3,
        3.224_671_290_700_398e-1,
        2.445_134_137_142_996,
        3.754_408_661_907_416,
    ];
    let p_low = 0.02425;
    let x = if p < p_low {
        let q = (-2.0 * p.ln()).sqrt();
        (((((C[0] * q + C[1]) * q + C[2]) * q + C[3]) * q + C[4]) * q + C[5])
            / ((((D[0] * q + D[1]) * q + D[2]) * q + D[3]) * q + 1.0)
    } else if p <= 1.0 - p_low {
        let q = p - 0.5;
        let r = q * q;
        (((((A[0] * r + A[1]) * r + A[2]) * r + A[3]) * r + A[4]) * r + A[5]) * q
            / (((((B[0] * r + B[1]) * r + B[2]) * r + B[3]) * r + B[4]) * r + 1.0)
    } else {
        let q = (-2.0 * (1.0 - p).ln()).sqrt();
        -(((((C[0] * q + C[1]) * q + C[2]) * q + C[3]) * q + C[4]) * q + C[5])
            / ((((D[0] * q + D[1]) * q + D[2]) * q + D[3]) * q + 1.0)
    };
    // Halley's step (Acklam's refinement).
    let e = norm_cdf(x) - p;
    let u = e * (2.0 * std::f64::consts::PI).sqrt() * (x * x / 2.0).exp();
    x - u / (1.0 + x * u / 2.0)
}

/// The parameters of the normal distribution of `ln X` for a lognormal `X` of this mean and
/// standard deviation.
pub fn lognormal_params(mean: f64, sd: f64) -> (f64, f64) {
    let s2 = (1.0 + (sd / mean).powi(2)).ln();
    (mean.ln() - s2 / 2.0, s2.sqrt())
}

/// A standard normal truncated to `[a, b]` at probability `u`. Above the mean the upper tail's
/// probabilities are used, which stay accurate where the CDF rounds to 1.
fn truncated_standard(a: f64, b: f64, u: f64) -> f64 {
    if a > 0.0 {
        let (sa, sb) = (norm_cdf(-a), norm_cdf(-b));
        -norm_quantile(sa - u * (sa - sb))
    } else {
        let (fa, fb) = (norm_cdf(a), norm_cdf(b));
        norm_quantile(fa + u * (fb - fa))
    }
}

/// The value of `d` at probability `u` in (0, 1): its quantile function, truncation included.
pub fn quantile(d: &Distribution, u: f64) -> f64 {
    match *d {
        Distribution::Normal { mean, sd, min, max } => {
            if sd == 0.0 {
                return mean.clamp(min, max);
            }
            let z = truncated_standard((min - mean) / sd, (max - mean) / sd, u);
            (mean + sd * z).clamp(min, max)
        }
        Distribution::Lognormal { mean, sd, min, max } => {
            if sd == 0.0 {
                return mean.clamp(min, max);
            }
            let (mu, s) = lognormal_params(mean, sd);
            let log = |x: f64| {
                if x <= 0.0 {
                    f64::NEG_INFINITY
                } else {
                    (x.ln() - mu) / s
                }
            };
            let z = truncated_standard(log(min), log(max), u);
            (mu + s * z).exp().clamp(min, max)
        }
        Distribution::Uniform { lo, hi } => lo + u * (hi - lo),
        Distribution::Triangular { lo, mode, hi } => {
            if hi == lo {
                return lo;
            }
            let fc = (mode - lo) / (hi - lo);
            if u < fc {
                lo + (u * (hi - lo) * (mode - lo)).sqrt()
            } else {
                hi - ((1.0 - u) * (hi - lo) * (hi - mode)).sqrt()
            }
        }
    }
}

/// The mean and standard deviation of `d` without truncation (for reports and tests).
pub fn moments(d: &Distribution) -> (f64, f64) {
    match *d {
        Distribution::Normal { mean, sd, .. } | Distribution::Lognormal { mean, sd, .. } => {
            (mean, sd)
        }
        Distribution::Uniform { lo, hi } => ((lo + hi) / 2.0, (hi - lo) / 12f64.sqrt()),
        Distribution::Triangular { lo, mode, hi } => {
            let m = (lo + mode + hi) / 3.0;
            let v = (lo * lo + mode * mode + hi * hi - lo * mode - lo * hi - mode * hi) / 18.0;
            (m, v.sqrt())
        }
    }
}

/// A uniform number in (0, 1) from 53 random bits, never exactly 0 or 1.
fn unit(rng: &mut ChaCha8Rng) -> f64 {
    ((rng.next_u64() >> 11) as f64 + 0.5) / (1u64 << 53) as f64
}

/// How samples fill the probability space.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Design {
    /// Independent draws.
    Random,
    /// Latin hypercube: each input's range cut into `n` strata of equal probability, each used
    /// once, in a random order per input.
    LatinHypercube,
}

/// The samples of a study: `n` rows of one value per distribution.
pub struct Sampler {
    seed: u64,
    n: usize,
    dists: Vec<Distribution>,
    /// Per input, the stratum of each sample (Latin hypercube only).
    strata: Option<Vec<Vec<u32>>>,
}

/// The stream of sample `i`; the Latin hypercube permutations use streams from the top down.
fn rng_for(seed: u64, stream: u64) -> ChaCha8Rng {
    let mut r = ChaCha8Rng::seed_from_u64(seed);
    r.set_stream(stream);
    r
}

impl Sampler {
    pub fn new(seed: u64, n: usize, dists: Vec<Distribution>, design: Design) -> Sampler {
        let strata = (design == Design::LatinHypercube).then(|| {
            (0..dists.len())
                .map(|j| {
                    // Fisher-Yates with the input's own stream.
                    let mut rng = rng_for(seed, u64::MAX - j as u64);
                    let mut p: Vec<u32> = (0..n as u32).collect();
                    for i in (1..n).rev() {
                        let k = (rng.next_u64() % (i as u64 + 1)) as usize;
                        p.swap(i, k);
                    }
                    p
                })
                .collect()
        });
        Sampler {
            seed,
            n,
            dists,
            strata,
        }
    }

    /// The values of sample `i` (0-based), one per distribution in declaration order.
    pub fn sample(&self, i: usize) -> Vec<f64> {
        let mut rng = rng_for(self.seed, i as u64);
        self.dists
            .iter()
            .enumerate()
            .map(|(j, d)| {
                let u = unit(&mut rng);
                let u = match &self.strata {
                    Some(s) => (s[j][i] as f64 + u) / self.n as f64,
                    None => u,
                };
                quantile(d, u)
            })
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_normal_quantile_inverts_the_cdf_to_machine_precision() {
        for &p in &[
            1e-12, 1e-6, 0.001, 0.02425, 0.1, 0.3, 0.5, 0.7, 0.975, 0.999999,
        ] {
            let x = norm_quantile(p);
            assert!(((norm_cdf(x) - p) / p).abs() < 1e-13, "p = {p}");
        }
        // Known values.
        assert!((norm_quantile(0.975) - 1.959_963_984_540_054).abs() < 1e-14);
        assert!((norm_quantile(0.5)).abs() < 1e-15);
    }

    #[test]
    fn a_truncated_normal_stays_inside_its_limits() {
        let d = Distribution::Normal {
            mean: 1.0,
            sd: 1.5,
            min: 0.0,
            max: f64::INFINITY,
        };
        let s = Sampler::new(3, 2000, vec![d], Design::Random);
        let xs: Vec<f64> = (0..2000).map(|i| s.sample(i)[0]).collect();
        assert!(xs.iter().all(|&x| x >= 0.0));
        // The mean of a normal truncated at zero: mu + sigma phi(a) / (1 - Phi(a)), a = -mu/sigma.
        let a: f64 = -1.0 / 1.5;
        let phi = (-a * a / 2.0).exp() / (2.0 * std::f64::consts::PI).sqrt();
        let want = 1.0 + 1.5 * phi / (1.0 - norm_cdf(a));
        let mean = xs.iter().sum::<f64>() / 2000.0;
        // Standard error about 1.1 / sqrt(2000) = 0.025.
        assert!((mean - want).abs() < 0.1, "{mean} against {want}");
    }

    #[test]
    fn a_normal_truncated_far_in_its_upper_tail_stays_finite_and_inside() {
        let d = Distribution::Normal {
            mean: 0.0,
            sd: 1.0,
            min: 7.5,
            max: f64::INFINITY,
        };
        let s = Sampler::new(1, 500, vec![d], Design::Random);
        let xs: Vec<f64> = (0..500).map(|i| s.sample(i)[0]).collect();
        assert!(xs.iter().all(|x| x.is_finite() && *x >= 7.5));
        // The mean excess E[Z - a | Z > a] = phi(a) / Q(a) - a, with Q(a) / phi(a) = 1/a - 1/a^3
        // + 3/a^5 - ... = 0.131089 at a = 7.5: 0.1284 (standard error over 500 about 0.006).
        let excess = xs.iter().map(|x| x - 7.5).sum::<f64>() / 500.0;
        assert!((excess - 0.1284).abs() < 0.02, "{excess}");
        assert!(xs.windows(2).any(|w| w[0] != w[1]));
    }

    #[test]
    fn a_latin_hypercube_uses_every_stratum_once() {
        let d = Distribution::Uniform { lo: 0.0, hi: 1.0 };
        let n = 50;
        let s = Sampler::new(9, n, vec![d.clone(), d], Design::LatinHypercube);
        for j in 0..2 {
            let mut seen = vec![false; n];
            for i in 0..n {
                let k = (s.sample(i)[j] * n as f64).floor() as usize;
                assert!(!seen[k]);
                seen[k] = true;
            }
        }
    }

    #[test]
    fn a_sample_depends_on_its_index_only() {
        let d = Distribution::Triangular {
            lo: 1.0,
            mode: 2.0,
            hi: 4.0,
        };
        let a = Sampler::new(5, 10, vec![d.clone()], Design::Random);
        let b = Sampler::new(5, 1000, vec![d], Design::Random);
        assert_eq!(a.sample(7), b.sample(7));
        assert_ne!(a.sample(7), a.sample(8));
    }
}
