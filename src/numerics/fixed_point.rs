//! Accelerators for a fixed point `x = g(x)` (a flowsheet's tear streams): each proposes the
//! next point from the point tried and what the units computed from it. Direct substitution,
//! bounded Wegstein and Broyden's good method are the implementations of one trait, and the
//! inverse-Jacobian update behind Broyden's method is the one the solver of design specs and
//! tears together uses too. The arithmetic is written out in loops in a fixed order, so a
//! solve is the same to the last bit on every machine.

/// Proposes the next point of a fixed-point iteration.
pub trait Accelerator {
    /// The next point from the point `x` tried and `g = g(x)`.
    fn step(&mut self, x: &[f64], g: &[f64]) -> Vec<f64>;
    /// Forgets every earlier point (after a step was taken back).
    fn reset(&mut self);
}

/// Direct substitution: the next point is what the units computed.
#[derive(Clone, Debug, Default)]
pub struct Direct;

impl Accelerator for Direct {
    fn step(&mut self, _: &[f64], g: &[f64]) -> Vec<f64> {
        g.to_vec()
    }
    fn reset(&mut self) {}
}

/// Wegstein's method per variable, its factor `q = s / (s - 1)` (from the secant slope `s` of
/// `g`) bounded to `[q_min, q_max]`; the first step is direct substitution.
#[derive(Clone, Debug)]
pub struct Wegstein {
    pub q_min: f64,
    pub q_max: f64,
    prev: Option<(Vec<f64>, Vec<f64>)>,
}

impl Wegstein {
    pub fn new(q_min: f64, q_max: f64) -> Wegstein {
        Wegstein {
            q_min,
            q_max,
            prev: None,
        }
    }
}

impl Accelerator for Wegstein {
    fn step(&mut self, x: &[f64], g: &[f64]) -> Vec<f64> {
        let next = match &self.prev {
            None => g.to_vec(),
            Some((xp, gp)) => (0..x.len())
                .map(|i| {
                    let dx = x[i] - xp[i];
                    let q = if dx.abs() > 1e-14 * x[i].abs().max(xp[i].abs()) {
                        let s = (g[i] - gp[i]) / dx;
                        if (s - 1.0).abs() < 1e-12 {
                            self.q_min
                        } else {
                            (s / (s - 1.0)).clamp(self.q_min, self.q_max)
                        }
                    } else {
                        0.0
                    };
                    q * x[i] + (1.0 - q) * g[i]
                })
                .collect(),
        };
        self.prev = Some((x.to_vec(), g.to_vec()));
        next
    }
    fn reset(&mut self) {
        self.prev = None;
    }
}

/// An approximate inverse Jacobian `H` of a residual `f`, kept by Broyden's good update.
#[derive(Clone, Debug, PartialEq)]
pub struct InverseJacobian {
    h: Vec<Vec<f64>>,
}

impl InverseJacobian {
    /// `H = scale I` in `n` variables.
    pub fn scaled_identity(n: usize, scale: f64) -> InverseJacobian {
        InverseJacobian {
            h: (0..n)
                .map(|i| (0..n).map(|j| if i == j { scale } else { 0.0 }).collect())
                .collect(),
        }
    }

    /// From a computed inverse, by rows.
    pub fn from_rows(h: Vec<Vec<f64>>) -> InverseJacobian {
        InverseJacobian { h }
    }

    /// `H f`.
    pub fn apply(&self, f: &[f64]) -> Vec<f64> {
        let n = f.len();
        (0..n)
            .map(|i| (0..n).map(|j| self.h[i][j] * f[j]).sum::<f64>())
            .collect()
    }

    /// Broyden's good update along the step `dx` that changed the residual by `df`:
    /// `H += (dx - H df) dx^T H / (dx^T H df)`, skipped when the denominator vanishes.
    pub fn update(&mut self, dx: &[f64], df: &[f64]) {
        let dim = dx.len();
        let h = &mut self.h;
        let hdf: Vec<f64> = (0..dim)
            .map(|i| (0..dim).map(|j| h[i][j] * df[j]).sum())
            .collect();
        let dxh: Vec<f64> = (0..dim)
            .map(|j| (0..dim).map(|i| dx[i] * h[i][j]).sum())
            .collect();
        let den: f64 = (0..dim).map(|i| dx[i] * hdf[i]).sum();
        if den.abs() > 1e-300 {
            for i in 0..dim {
                for j in 0..dim {
                    h[i][j] += (dx[i] - hdf[i]) * dxh[j] / den;
                }
            }
        }
    }
}

/// Broyden's good method on `f(x) = g(x) - x`, from `H = -I` (so its first step is direct
/// substitution): the next point is `x - H f`.
#[derive(Clone, Debug, Default)]
pub struct Broyden {
    h: Option<InverseJacobian>,
    prev: Option<(Vec<f64>, Vec<f64>)>,
}

impl Broyden {
    pub fn new() -> Broyden {
        Broyden::default()
    }
}

impl Accelerator for Broyden {
    fn step(&mut self, x: &[f64], g: &[f64]) -> Vec<f64> {
        let dim = x.len();
        let f: Vec<f64> = (0..dim).map(|i| g[i] - x[i]).collect();
        let h = self
            .h
            .get_or_insert_with(|| InverseJacobian::scaled_identity(dim, -1.0));
        if let Some((xp, gp)) = &self.prev {
            let dx: Vec<f64> = (0..dim).map(|i| x[i] - xp[i]).collect();
            let df: Vec<f64> = (0..dim).map(|i| f[i] - (gp[i] - xp[i])).collect();
            h.update(&dx, &df);
        }
        let hf = h.apply(&f);
        self.prev = Some((x.to_vec(), g.to_vec()));
        (0..dim).map(|i| x[i] - hf[i]).collect()
    }
    fn reset(&mut self) {
        self.h = None;
        self.prev = None;
    }
}

/// Broyden's good update of a Jacobian `J` (by rows) along the step `s` that changed the
/// residual by `y`: `J += (y - J s) s^T / (s^T s)`, skipped for a zero step.
pub fn update_jacobian(j: &mut [Vec<f64>], s: &[f64], y: &[f64]) {
    let n = s.len();
    let ss: f64 = s.iter().map(|v| v * v).sum();
    if ss > 0.0 {
        for i in 0..n {
            let js: f64 = (0..n).map(|k| j[i][k] * s[k]).sum();
            for k in 0..n {
                j[i][k] += (y[i] - js) * s[k] / ss;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Iterates `g` from `x0` with an accelerator until the step is below 1e-12; the number of
    /// evaluations of `g`.
    fn iterate(
        acc: &mut dyn Accelerator,
        g: impl Fn(&[f64]) -> Vec<f64>,
        x0: &[f64],
    ) -> (Vec<f64>, usize) {
        let mut x = x0.to_vec();
        for it in 1..=500 {
            let gx = g(&x);
            if x.iter().zip(&gx).all(|(a, b)| (a - b).abs() < 1e-12) {
                return (gx, it);
            }
            x = acc.step(&x, &gx);
        }
        (x, 500)
    }

    /// A linear recycle: x = A x + b with spectral radius 0.9, fixed point (I - A)^-1 b.
    fn recycle(x: &[f64]) -> Vec<f64> {
        vec![0.5 * x[0] + 0.4 * x[1] + 1.0, 0.3 * x[0] + 0.6 * x[1] + 2.0]
    }

    #[test]
    fn every_accelerator_finds_the_fixed_point_of_a_linear_recycle() {
        // (I - A) x = b: [0.5 -0.4; -0.3 0.4] x = [1; 2] gives x = (15, 16.25).
        for acc in [
            &mut Direct as &mut dyn Accelerator,
            &mut Wegstein::new(-5.0, 0.0),
            &mut Broyden::new(),
        ] {
            let (x, _) = iterate(acc, recycle, &[0.0, 0.0]);
            assert!(
                (x[0] - 15.0).abs() < 1e-9 && (x[1] - 16.25).abs() < 1e-9,
                "{x:?}"
            );
        }
    }

    #[test]
    fn broyden_is_exact_on_a_linear_map_in_few_steps_and_direct_substitution_is_slow() {
        let (_, direct) = iterate(&mut Direct, recycle, &[0.0, 0.0]);
        let (_, broyden) = iterate(&mut Broyden::new(), recycle, &[0.0, 0.0]);
        // Broyden's method ends a linear problem in at most 2n steps (Gay, 1979).
        assert!(broyden <= 2 * 2 + 2, "{broyden}");
        assert!(direct > 50, "{direct}");
    }

    #[test]
    fn wegstein_solves_a_scalar_linear_map_in_two_steps() {
        // g(x) = 0.9 x + 1: the secant slope is exact, so the second step lands on x = 10.
        let mut w = Wegstein::new(-20.0, 0.0);
        let x1 = w.step(&[0.0], &[1.0]);
        assert_eq!(x1, vec![1.0]);
        let x2 = w.step(&x1, &[0.9 * x1[0] + 1.0]);
        assert!((x2[0] - 10.0).abs() < 1e-12, "{x2:?}");
        w.reset();
        assert_eq!(w.step(&[3.0], &[4.0]), vec![4.0]);
    }

    #[test]
    fn the_jacobian_update_satisfies_the_secant_condition() {
        let mut j = vec![vec![1.0, 0.0], vec![0.0, 1.0]];
        let (s, y) = ([1.0, 2.0], [3.0, -1.0]);
        update_jacobian(&mut j, &s, &y);
        for i in 0..2 {
            let js = j[i][0] * s[0] + j[i][1] * s[1];
            assert!((js - y[i]).abs() < 1e-14);
        }
        let mut h = InverseJacobian::scaled_identity(2, 1.0);
        h.update(&y, &s);
        let hs = h.apply(&s);
        // The inverse update makes H df = dx.
        for i in 0..2 {
            assert!((hs[i] - y[i]).abs() < 1e-14, "{hs:?}");
        }
    }
}
