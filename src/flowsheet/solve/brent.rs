//! Brent's method on one design spec over its bracket, the bracket found by secant probes
//! from the starting point.

use super::specs::spec_residuals;
use super::work::{describe, Work};
use crate::flowsheet::FlowError;

/// The error of spec `k` whose value minus its target has one sign, `fa` at the low end of
/// its range and `fb` at the high end (SI), in the units the spec was written in.
pub(super) fn unreachable(w: &Work, k: usize, fa: f64, fb: f64) -> FlowError {
    let s = &w.fs.specs[k];
    FlowError::new(format!(
        "the spec cannot reach its target by varying `{}` within [{}, {}]: its value minus the target is {} at the low end and {} at the high end",
        describe(w.fs, &s.vary),
        s.show_vary(s.lo),
        s.show_vary(s.hi),
        s.show_residual(fa),
        s.show_residual(fb)
    ))
    .at(s.span, "this spec")
    .note("widen the range, or check that the target is reachable")
}

/// Brent's method on one spec over its bracket.
pub(super) fn brent(w: &mut Work, x0: f64) -> Result<(), FlowError> {
    brent_one(w, 0, &[x0]).map_err(|u| u.error)
}

/// Why Brent's method did not meet a spec, and, when the flowsheet solved at both ends of
/// the range but the target lies outside what they give, the end nearer the target and its
/// residual.
pub(super) struct Unmet {
    pub error: FlowError,
    pub nearest: Option<(f64, f64)>,
}

impl From<FlowError> for Box<Unmet> {
    fn from(error: FlowError) -> Box<Unmet> {
        Box::new(Unmet {
            error,
            nearest: None,
        })
    }
}

/// Brent's method on spec `k` over its bracket, the other specs' variables held at `at`.
pub(super) fn brent_one(w: &mut Work, k: usize, at: &[f64]) -> Result<(), Box<Unmet>> {
    let s = w.fs.specs[k].clone();
    let x0 = at[k];
    let f = |w: &mut Work, x: f64| -> Result<f64, FlowError> {
        let mut v = at.to_vec();
        v[k] = x;
        Ok(spec_residuals(w, &v)?[k])
    };
    let tol_of = |w: &Work| -> f64 { w.spec_tolerance(&s) };
    let f0 = f(w, x0)?;
    if f0.abs() <= tol_of(w) {
        return Ok(());
    }
    // Secant probes from the starting point (a warm start is usually next to the root),
    // each step at most four times the last, until the sign changes; the ends of the range
    // only when the probes find no bracket.
    let mut bracket = None;
    let width = s.hi - s.lo;
    let mut step = 1e-3 * width;
    let dir = if x0 + step <= s.hi { 1.0 } else { -1.0 };
    let (mut xp, mut fp) = (x0, f0);
    let mut x1 = (x0 + dir * step).clamp(s.lo, s.hi);
    let mut f1 = f(w, x1)?;
    if f1.abs() <= tol_of(w) {
        return Ok(());
    }
    if f1.signum() != f0.signum() {
        bracket = Some((x0, f0, x1, f1));
    }
    for _ in 0..12 {
        if bracket.is_some() {
            break;
        }
        let slope = (f1 - fp) / (x1 - xp);
        let guess = if slope.is_finite() && slope != 0.0 {
            x1 - f1 / slope
        } else {
            x1 + dir * step
        };
        step *= 4.0;
        let xn = (x1 + (guess - x1).clamp(-step, step)).clamp(s.lo, s.hi);
        if xn == x1 {
            break;
        }
        let fnew = f(w, xn)?;
        if fnew.abs() <= tol_of(w) {
            return Ok(());
        }
        if fnew.signum() != f1.signum() {
            bracket = Some((x1, f1, xn, fnew));
        }
        (xp, fp, x1, f1) = (x1, f1, xn, fnew);
    }
    let (mut a, mut fa, mut b, mut fb) = match bracket {
        Some(br) => br,
        None => {
            let fa = f(w, s.lo)?;
            if fa.abs() <= tol_of(w) {
                return Ok(());
            }
            let fb = f(w, s.hi)?;
            if fb.abs() <= tol_of(w) {
                return Ok(());
            }
            if fa.signum() == fb.signum() {
                let nearest = if fa.abs() <= fb.abs() {
                    (s.lo, fa)
                } else {
                    (s.hi, fb)
                };
                return Err(Box::new(Unmet {
                    error: unreachable(w, k, fa, fb),
                    nearest: Some(nearest),
                }));
            }
            (s.lo, fa, s.hi, fb)
        }
    };
    let (mut c, mut fc) = (a, fa);
    let mut d = b - a;
    let mut e = d;
    for _ in 0..w.opt.spec_max_iter {
        if fb.signum() == fc.signum() {
            c = a;
            fc = fa;
            d = b - a;
            e = d;
        }
        if fc.abs() < fb.abs() {
            a = b;
            b = c;
            c = a;
            fa = fb;
            fb = fc;
            fc = fa;
        }
        let xtol = 2.0 * f64::EPSILON * b.abs() + 1e-300;
        let mid = 0.5 * (c - b);
        if fb.abs() <= tol_of(w) || mid.abs() <= xtol {
            let _ = f(w, b)?;
            return Ok(());
        }
        if e.abs() >= xtol && fa.abs() > fb.abs() {
            let s_ = fb / fa;
            let (mut p, mut q);
            if a == c {
                p = 2.0 * mid * s_;
                q = 1.0 - s_;
            } else {
                let q0 = fa / fc;
                let r = fb / fc;
                p = s_ * (2.0 * mid * q0 * (q0 - r) - (b - a) * (r - 1.0));
                q = (q0 - 1.0) * (r - 1.0) * (s_ - 1.0);
            }
            if p > 0.0 {
                q = -q;
            } else {
                p = -p;
            }
            if 2.0 * p < (3.0 * mid * q - (xtol * q).abs()).min((e * q).abs()) {
                e = d;
                d = p / q;
            } else {
                d = mid;
                e = d;
            }
        } else {
            d = mid;
            e = d;
        }
        a = b;
        fa = fb;
        b += if d.abs() > xtol {
            d
        } else {
            xtol.copysign(mid)
        };
        fb = f(w, b)?;
    }
    Err(FlowError::new(format!(
        "the spec varying `{}` did not converge in {} iterations",
        describe(w.fs, &s.vary),
        w.opt.spec_max_iter
    ))
    .at(s.span, "this spec")
    .into())
}
