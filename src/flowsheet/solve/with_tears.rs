//! The design specs solved with the tears: one Broyden iteration over the tear variables and
//! the specs' variables together.

use super::brent::unreachable;
use super::node::Node;
use super::specs::spec_residuals;
use super::work::Work;
use crate::flowsheet::FlowError;
use crate::numerics::{self, fixed_point::InverseJacobian};

/// One pass over the whole flowsheet (each unit once, the tears at `x`, the specs' variables
/// at `u`): the tears the units computed and the specs' scaled residuals.
fn one_pass(
    w: &mut Work,
    tears: &[usize],
    x: &[f64],
    u: &[f64],
) -> Result<(Vec<f64>, Vec<f64>), FlowError> {
    let specs = w.fs.specs.clone();
    for (s, &v) in specs.iter().zip(u) {
        w.set(&s.vary, v)?;
    }
    w.unpack(tears, x);
    w.spec_evaluations += 1;
    for ci in 0..w.plan.len() {
        for k in 0..w.plan[ci].order.len() {
            let v = w.plan[ci].order[k];
            w.exec(Node::of(v, w.fs))?;
        }
    }
    let g = w.pack(tears);
    let r = specs
        .iter()
        .map(|s| Ok((w.expr(&s.target)? - w.expr(&s.value)?) / w.spec_scale(s)))
        .collect::<Result<Vec<f64>, FlowError>>()?;
    Ok((g, r))
}

/// Why specs solved with the tears failed, when one spec cannot reach its target: with the
/// other specs' variables at `u`, the flowsheet converged around its loops at each end of
/// the spec's range (as `solver.specs = around` brackets it) gives its value minus its target
/// the same sign at both ends. `None` when every spec's target lies between its ends, or when
/// the flowsheet does not converge at an end (nothing is known then).
fn out_of_reach(w: &mut Work, u: &[f64]) -> Option<FlowError> {
    let specs = w.fs.specs.clone();
    for (k, s) in specs.iter().enumerate() {
        let mut ends = [0.0; 2];
        for (end, bound) in ends.iter_mut().zip([s.lo, s.hi]) {
            let mut at = u.to_vec();
            at[k] = bound;
            *end = spec_residuals(w, &at).ok()?[k];
        }
        let tol = w.spec_tolerance(s);
        if ends[0].abs() > tol && ends[1].abs() > tol && ends[0].signum() == ends[1].signum() {
            return Some(unreachable(w, k, ends[0], ends[1]).note(
                "found with the tears converged at each end of the range, after the specs and the tears solved together failed",
            ));
        }
    }
    None
}

/// The specs and every tear in one Broyden iteration on `[g(x, u) - x, r(x, u)]`, the specs'
/// variables scaled to their ranges, from a forward-difference Jacobian (a Newton first step);
/// steps that leave what the units accept are halved.
pub(super) fn with_tears(w: &mut Work, u0: Vec<f64>) -> Result<(), FlowError> {
    let specs = w.fs.specs.clone();
    let ns = specs.len();
    let tears: Vec<usize> = w.plan.iter().flat_map(|c| c.tears.clone()).collect();
    let lo: Vec<f64> = specs.iter().map(|s| s.lo).collect();
    let width: Vec<f64> = specs.iter().map(|s| (s.hi - s.lo).max(1e-300)).collect();
    let to_u = |v: &[f64]| -> Vec<f64> { (0..ns).map(|j| lo[j] + v[j] * width[j]).collect() };
    let mut v: Vec<f64> = (0..ns).map(|j| (u0[j] - lo[j]) / width[j]).collect();
    // Start from the flowsheet converged at the specs' starting values: the tears are then
    // filled and the Jacobian below is the one near the answer.
    for (s, &u) in specs.iter().zip(&to_u(&v)) {
        w.set(&s.vary, u)?;
    }
    w.converge_all()?;
    let mut x = w.pack(&tears);
    let nx = x.len();
    let (mut g, mut r) = one_pass(w, &tears, &x, &to_u(&v))?;
    // The first Jacobian of [g - x, r] by forward differences in every tear variable that is
    // not zero (a species absent from a stream stays absent) and in the specs' variables, so
    // that a spec that sees its variable only through the loop is solved from the start.
    let dim = nx + ns;
    let mut jac = vec![vec![0.0; dim]; dim];
    for (k, row) in jac.iter_mut().enumerate().take(nx) {
        row[k] = -1.0;
    }
    let n = w.m.components.len();
    for k in 0..dim {
        let (mut xk, mut vk) = (x.clone(), v.clone());
        let step = if k < nx {
            if x[k] == 0.0 {
                continue;
            }
            // Flows on the stream's total, T and P relative, the vapour fraction absolute.
            let c = k % (n + 3);
            let base = k - c;
            let h = if c < n {
                1e-7 * x[base..base + n].iter().sum::<f64>()
            } else if c < n + 2 {
                1e-7 * x[k].abs()
            } else if x[k] + 1e-7 <= 1.0 {
                1e-7
            } else {
                -1e-7
            };
            xk[k] += h;
            h
        } else {
            let j = k - nx;
            let h = if v[j] + 1e-6 <= 1.0 { 1e-6 } else { -1e-6 };
            vk[j] += h;
            h
        };
        let (gk, rk) = one_pass(w, &tears, &xk, &to_u(&vk))?;
        for i in 0..nx {
            jac[i][k] = (gk[i] - g[i]) / step - if i == k { 1.0 } else { 0.0 };
        }
        for i in 0..ns {
            jac[nx + i][k] = (rk[i] - r[i]) / step;
        }
    }
    let mut h = numerics::Lu::new(&jac)
        .map(|lu| InverseJacobian::from_rows(lu.inverse()))
        .map_err(|_| {
            FlowError::new(
                "the design specs and the tears have a singular Jacobian at the start: a spec may not depend on what it varies",
            )
            .at(specs[0].span, "first of the specs")
        })?;
    let f_of = |x: &[f64], g: &[f64], r: &[f64]| -> Vec<f64> {
        (0..nx)
            .map(|i| g[i] - x[i])
            .chain(r.iter().copied())
            .collect()
    };
    let mut history = Vec::new();
    for it in 1..=w.opt.max_iter {
        let tear_res = w.residual(&x, &g);
        let spec_res = r.iter().fold(0.0f64, |a, b| a.max(b.abs()));
        history.push(tear_res.max(spec_res / w.opt.spec_rtol * w.opt.rtol));
        if tear_res <= w.opt.rtol && spec_res <= w.opt.spec_rtol {
            // One more pass from the converged tears, as around the loops.
            let (g2, _) = one_pass(w, &tears, &g, &to_u(&v))?;
            let _ = g2;
            for l in w.loops.iter_mut() {
                l.converged = true;
                l.iterations = it;
                l.total_iterations += it;
                l.history = history.clone();
            }
            return Ok(());
        }
        let f = f_of(&x, &g, &r);
        let step: Vec<f64> = h.apply(&f).into_iter().map(|v| -v).collect();
        // Halve the step until the units accept the point.
        let mut t = 1.0;
        let mut next = None;
        for _ in 0..30 {
            let mut xn: Vec<f64> = (0..nx).map(|i| x[i] + t * step[i]).collect();
            w.clamp(&tears, &mut xn, &g);
            let vn: Vec<f64> = (0..ns)
                .map(|j| (v[j] + t * step[nx + j]).clamp(0.0, 1.0))
                .collect();
            match one_pass(w, &tears, &xn, &to_u(&vn)) {
                Ok((gn, rn)) if gn.iter().chain(&rn).all(|a| a.is_finite()) => {
                    next = Some((xn, vn, gn, rn));
                    break;
                }
                _ => t *= 0.5,
            }
        }
        let Some((xn, vn, gn, rn)) = next else {
            break;
        };
        // Broyden's good update of the inverse Jacobian, on the step actually taken.
        let fnew = f_of(&xn, &gn, &rn);
        let dz: Vec<f64> = (0..nx)
            .map(|i| xn[i] - x[i])
            .chain((0..ns).map(|j| vn[j] - v[j]))
            .collect();
        let df: Vec<f64> = (0..dim).map(|i| fnew[i] - f[i]).collect();
        h.update(&dz, &df);
        (x, v, g, r) = (xn, vn, gn, rn);
    }
    for l in w.loops.iter_mut() {
        l.converged = false;
        l.history = history.clone();
        l.iterations = history.len();
        l.total_iterations += history.len();
    }
    let u = to_u(&v);
    // The probes converge the loops; the report is of the failed solve.
    let loops = w.loops.clone();
    let unreachable = out_of_reach(w, &u);
    w.loops = loops;
    if let Some(e) = unreachable {
        // The last iterate is the one reported, not the probes'.
        let _ = one_pass(w, &tears, &x, &u);
        return Err(e);
    }
    Err(FlowError::new(format!(
        "the design specs and the tears solved together did not converge in {} iterations (last tear residual {:.3e}, largest scaled spec residual {:.3e})",
        w.opt.max_iter,
        w.residual(&x, &g),
        r.iter().fold(0.0f64, |a, b| a.max(b.abs()))
    ))
    .note("`solver.specs = around` solves each spec around the converged flowsheet, more slowly but more robustly"))
}
