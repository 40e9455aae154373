//! Stage sets, their simplification, and their support functions as conic epigraphs.

use crate::conic::{ConicProgram, Lin, RowOrigin};
use crate::ir::Matrix;

/// An uncertainty set over one stage's parameters.
#[derive(Clone, Debug, PartialEq)]
pub enum StageSet {
    Box {
        lower: Vec<f64>,
        upper: Vec<f64>,
    },
    /// ||xi - center||_1 <= radius
    L1Ball {
        center: Vec<f64>,
        radius: f64,
    },
    /// { center + shape u : ||u||_2 <= radius }
    Ellipsoid {
        center: Vec<f64>,
        shape: Matrix,
        radius: f64,
    },
    /// G xi <= h
    Polyhedron {
        g: Matrix,
        h: Vec<f64>,
    },
    Intersection(Vec<StageSet>),
}

impl StageSet {
    /// The set of xi / `g`: the same set with its parameters in units `g` times larger.
    pub fn divided(&self, g: f64) -> StageSet {
        if g == 1.0 {
            return self.clone();
        }
        let div = |v: &[f64]| -> Vec<f64> { v.iter().map(|x| x / g).collect() };
        match self {
            StageSet::Box { lower, upper } => StageSet::Box {
                lower: div(lower),
                upper: div(upper),
            },
            StageSet::L1Ball { center, radius } => StageSet::L1Ball {
                center: div(center),
                radius: radius / g,
            },
            StageSet::Ellipsoid {
                center,
                shape,
                radius,
            } => StageSet::Ellipsoid {
                center: div(center),
                shape: shape.clone(),
                radius: radius / g,
            },
            StageSet::Polyhedron { g: m, h } => StageSet::Polyhedron {
                g: m.clone(),
                h: div(h),
            },
            StageSet::Intersection(p) => {
                StageSet::Intersection(p.iter().map(|s| s.divided(g)).collect())
            }
        }
    }

    pub fn dim(&self) -> usize {
        match self {
            StageSet::Box { lower, .. } => lower.len(),
            StageSet::L1Ball { center, .. } | StageSet::Ellipsoid { center, .. } => center.len(),
            StageSet::Polyhedron { g, .. } => g.cols,
            StageSet::Intersection(p) => p.first().map_or(0, StageSet::dim),
        }
    }

    /// Boxes as `G xi <= h`; other sets unchanged; intersections of polyhedra merged.
    pub fn as_polyhedral(&self) -> StageSet {
        match self {
            StageSet::Box { lower, upper } => {
                let k = lower.len();
                let mut g = Matrix::filled(2 * k, k, 0.0);
                let mut h = Vec::with_capacity(2 * k);
                for j in 0..k {
                    g.data[j * k + j] = 1.0;
                    h.push(upper[j]);
                }
                for j in 0..k {
                    g.data[(k + j) * k + j] = -1.0;
                    h.push(-lower[j]);
                }
                StageSet::Polyhedron { g, h }
            }
            StageSet::Intersection(parts) => {
                let parts: Vec<StageSet> = parts.iter().map(StageSet::as_polyhedral).collect();
                let (polys, other): (Vec<_>, Vec<_>) = parts
                    .into_iter()
                    .partition(|p| matches!(p, StageSet::Polyhedron { .. }));
                let mut merged = other;
                if !polys.is_empty() {
                    let k = polys[0].dim();
                    let mut data = Vec::new();
                    let mut h = Vec::new();
                    for p in polys {
                        if let StageSet::Polyhedron { g, h: hp } = p {
                            data.extend(g.data);
                            h.extend(hp);
                        }
                    }
                    merged.push(StageSet::Polyhedron {
                        g: Matrix {
                            rows: h.len(),
                            cols: k,
                            data,
                        },
                        h,
                    });
                }
                if merged.len() == 1 {
                    merged.pop().unwrap_or(StageSet::Intersection(vec![]))
                } else {
                    StageSet::Intersection(merged)
                }
            }
            other @ StageSet::L1Ball { .. }
            | other @ StageSet::Ellipsoid { .. }
            | other @ StageSet::Polyhedron { .. } => other.clone(),
        }
    }
}

/// Simplifies a set without changing it: intersected boxes become one box, polyhedron rows
/// that bound a single parameter move into the box, and rows or budgets that the box already
/// implies are dropped (a budget `|1'xi| <= beta F` with beta = 1 inside `[-1, 1]^F`, for one).
pub fn compact(set: &StageSet) -> StageSet {
    let mut parts = Vec::new();
    flatten(set, &mut parts);
    let k = set.dim();
    let mut lower = vec![f64::NEG_INFINITY; k];
    let mut upper = vec![f64::INFINITY; k];
    let mut rest: Vec<StageSet> = Vec::new();
    let mut rows: Vec<(Vec<f64>, f64)> = Vec::new();
    for p in parts {
        match p {
            StageSet::Box { lower: l, upper: u } => {
                for j in 0..k {
                    lower[j] = lower[j].max(l[j]);
                    upper[j] = upper[j].min(u[j]);
                }
            }
            StageSet::Polyhedron { g, h } => {
                for (i, hi) in h.iter().enumerate() {
                    let row: Vec<f64> = (0..k).map(|j| g.get(i, j)).collect();
                    let nz: Vec<usize> = (0..k).filter(|&j| row[j] != 0.0).collect();
                    match nz.as_slice() {
                        [] => rows.push((row, *hi)),
                        [j] => {
                            let a = row[*j];
                            if a > 0.0 {
                                upper[*j] = upper[*j].min(hi / a);
                            } else {
                                lower[*j] = lower[*j].max(hi / a);
                            }
                        }
                        _ => rows.push((row, *hi)),
                    }
                }
            }
            other @ StageSet::L1Ball { .. }
            | other @ StageSet::Ellipsoid { .. }
            | other @ StageSet::Intersection(_) => rest.push(other),
        }
    }
    let bounded = lower.iter().chain(&upper).all(|x| x.is_finite());
    let mut out: Vec<StageSet> = Vec::new();
    if bounded {
        // Drop rows the box implies.
        rows.retain(|(g, h)| {
            let worst: f64 = g
                .iter()
                .zip(lower.iter().zip(&upper))
                .map(|(a, (l, u))| (a * l).max(a * u))
                .sum();
            worst > *h + 1e-12 * h.abs().max(1.0)
        });
        rest.retain(|p| match p {
            StageSet::L1Ball { center, radius } => {
                let worst: f64 = center
                    .iter()
                    .zip(lower.iter().zip(&upper))
                    .map(|(c, (l, u))| (c - l).abs().max((u - c).abs()))
                    .sum();
                worst > *radius + 1e-12 * radius.abs().max(1.0)
            }
            StageSet::Box { .. }
            | StageSet::Ellipsoid { .. }
            | StageSet::Polyhedron { .. }
            | StageSet::Intersection(_) => true,
        });
    }
    if lower
        .iter()
        .zip(&upper)
        .any(|(l, u)| l.is_finite() || u.is_finite())
    {
        if bounded {
            out.push(StageSet::Box { lower, upper });
        } else {
            // A half-bounded box stays polyhedral.
            let mut g = Vec::new();
            let mut h = Vec::new();
            for j in 0..k {
                if upper[j].is_finite() {
                    let mut r = vec![0.0; k];
                    r[j] = 1.0;
                    g.extend(r);
                    h.push(upper[j]);
                }
                if lower[j].is_finite() {
                    let mut r = vec![0.0; k];
                    r[j] = -1.0;
                    g.extend(r);
                    h.push(-lower[j]);
                }
            }
            out.push(StageSet::Polyhedron {
                g: Matrix {
                    rows: h.len(),
                    cols: k,
                    data: g,
                },
                h,
            });
        }
    }
    if !rows.is_empty() {
        let h: Vec<f64> = rows.iter().map(|r| r.1).collect();
        let data: Vec<f64> = rows.into_iter().flat_map(|r| r.0).collect();
        out.push(StageSet::Polyhedron {
            g: Matrix {
                rows: h.len(),
                cols: k,
                data,
            },
            h,
        });
    }
    out.extend(rest);
    match out.len() {
        0 => StageSet::Polyhedron {
            g: Matrix::filled(0, k, 0.0),
            h: vec![],
        },
        1 => out.pop().unwrap_or(StageSet::Intersection(vec![])),
        _ => StageSet::Intersection(out),
    }
}

fn flatten(set: &StageSet, out: &mut Vec<StageSet>) {
    match set {
        StageSet::Intersection(p) => p.iter().for_each(|x| flatten(x, out)),
        other @ StageSet::Box { .. }
        | other @ StageSet::L1Ball { .. }
        | other @ StageSet::Ellipsoid { .. }
        | other @ StageSet::Polyhedron { .. } => out.push(other.clone()),
    }
}

/// Absolute-value epigraphs already built, by the (sign-normalised) affine function they bound:
/// the lower and the upper bound of one signal need `|y|` of the same slope only once.
#[derive(Default)]
pub struct AbsCache {
    map: std::collections::HashMap<(Vec<(usize, u64)>, u64), usize>,
}

impl AbsCache {
    /// A variable `t >= |y|`, shared with every earlier request for `|y|` or `|-y|`.
    fn abs(&mut self, cp: &mut ConicProgram, y: &Lin, origin: &RowOrigin) -> usize {
        let flip = y.terms.first().is_some_and(|t| t.1 < 0.0);
        let n = if flip { y.scaled(-1.0) } else { y.clone() };
        let key = (
            n.terms.iter().map(|(c, v)| (*c, v.to_bits())).collect(),
            n.constant.to_bits(),
        );
        if let Some(&t) = self.map.get(&key) {
            return t;
        }
        let t = cp.add_var(format!("|{}| {}", origin.constraint, origin.detail()));
        let mut a = n.clone();
        a.add_scaled(&Lin::var(t), -1.0);
        cp.add_le(a, origin);
        let mut b = n.scaled(-1.0);
        b.add_scaled(&Lin::var(t), -1.0);
        cp.add_le(b, origin);
        self.map.insert(key, t);
        t
    }
}

/// Adds variables and rows to `cp` so that the returned affine function is at least
/// `sup { y' xi : xi in set }` with `y` given, and equal to it at the optimum.
pub fn epigraph(
    cp: &mut ConicProgram,
    cache: &mut AbsCache,
    set: &StageSet,
    y: &[Lin],
    origin: &RowOrigin,
) -> Lin {
    match set {
        StageSet::Box { lower, upper } => {
            // sup = c'y + sum r_j |y_j|
            let mut out = Lin::default();
            for (j, yj) in y.iter().enumerate() {
                let (c, r) = ((lower[j] + upper[j]) / 2.0, (upper[j] - lower[j]) / 2.0);
                out.add_scaled(yj, c);
                if r == 0.0 || yj.is_zero() {
                    continue;
                }
                if yj.is_constant() {
                    out.constant += r * yj.constant.abs();
                    continue;
                }
                let t = cache.abs(cp, yj, origin);
                out.add_scaled(&Lin::var(t), r);
            }
            out
        }
        StageSet::L1Ball { center, radius } => {
            // sup = c'y + radius * max_j |y_j|
            let mut out = Lin::default();
            for (j, yj) in y.iter().enumerate() {
                out.add_scaled(yj, center[j]);
            }
            let tau = cp.add_var(format!("max|.| {} {}", origin.constraint, origin.detail()));
            for yj in y {
                let mut a = yj.clone();
                a.add_scaled(&Lin::var(tau), -1.0);
                cp.add_le(a, origin);
                let mut b = yj.scaled(-1.0);
                b.add_scaled(&Lin::var(tau), -1.0);
                cp.add_le(b, origin);
            }
            out.add_scaled(&Lin::var(tau), *radius);
            out
        }
        StageSet::Ellipsoid {
            center,
            shape,
            radius,
        } => {
            // sup = c'y + radius * ||S'y||_2
            let mut out = Lin::default();
            for (j, yj) in y.iter().enumerate() {
                out.add_scaled(yj, center[j]);
            }
            let tau = cp.add_var(format!("norm {} {}", origin.constraint, origin.detail()));
            let k = y.len();
            let v: Vec<Lin> = (0..shape.cols)
                .map(|c| {
                    let mut l = Lin::default();
                    for (r, yr) in y.iter().enumerate().take(k) {
                        l.add_scaled(yr, shape.get(r, c));
                    }
                    l
                })
                .collect();
            cp.add_soc(Lin::var(tau), v, origin);
            out.add_scaled(&Lin::var(tau), *radius);
            out
        }
        StageSet::Polyhedron { g, h } => {
            // sup { y'xi : G xi <= h } = min { h'lambda : G'lambda = y, lambda >= 0 }
            let m = g.rows;
            let lam: Vec<usize> = (0..m)
                .map(|i| {
                    cp.add_var(format!(
                        "dual {} {} row {}",
                        origin.constraint,
                        origin.detail(),
                        i + 1
                    ))
                })
                .collect();
            for &l in &lam {
                cp.add_le(Lin::var(l).scaled(-1.0), origin);
            }
            for (j, yj) in y.iter().enumerate() {
                let mut e = yj.scaled(-1.0);
                for (i, &l) in lam.iter().enumerate() {
                    let gij = g.get(i, j);
                    if gij != 0.0 {
                        e.add_scaled(&Lin::var(l), gij);
                    }
                }
                cp.add_eq(e, origin);
            }
            let mut out = Lin::default();
            for (i, &l) in lam.iter().enumerate() {
                out.add_scaled(&Lin::var(l), h[i]);
            }
            out
        }
        StageSet::Intersection(parts) => {
            // sup over an intersection = inf over y = y_1 + ... + y_p of the parts' sups.
            let mut remaining: Vec<Lin> = y.to_vec();
            let mut out = Lin::default();
            for (pi, part) in parts.iter().enumerate() {
                let piece: Vec<Lin> = if pi + 1 == parts.len() {
                    remaining.clone()
                } else {
                    let vars: Vec<Lin> = (0..y.len())
                        .map(|j| {
                            Lin::var(cp.add_var(format!(
                                "split {} {} part {} [{}]",
                                origin.constraint,
                                origin.detail(),
                                pi + 1,
                                j + 1
                            )))
                        })
                        .collect();
                    for (r, v) in remaining.iter_mut().zip(&vars) {
                        r.add_scaled(v, -1.0);
                    }
                    vars
                };
                let b = epigraph(cp, cache, part, &piece, origin);
                out.add_scaled(&b, 1.0);
            }
            out
        }
    }
}

/// Least squares `min ||M x - b||` (QR; the minimum-norm solution where the columns of `M` are
/// dependent); NaN where the shapes disagree, which the checker rules out.
pub fn lstsq(m: &Matrix, b: &[f64]) -> Vec<f64> {
    crate::numerics::lstsq(m.rows, m.cols, &m.data, b).unwrap_or_else(|_| vec![f64::NAN; m.cols])
}

/// Whether `xi` lies in `set`, with a small tolerance.
pub fn contains(set: &StageSet, xi: &[f64], tol: f64) -> bool {
    match set {
        StageSet::Box { lower, upper } => xi
            .iter()
            .zip(lower.iter().zip(upper))
            .all(|(x, (l, u))| *x >= l - tol && *x <= u + tol),
        StageSet::L1Ball { center, radius } => {
            xi.iter()
                .zip(center)
                .map(|(x, c)| (x - c).abs())
                .sum::<f64>()
                <= radius + tol
        }
        StageSet::Polyhedron { g, h } => {
            (0..g.rows).all(|i| (0..g.cols).map(|j| g.get(i, j) * xi[j]).sum::<f64>() <= h[i] + tol)
        }
        StageSet::Ellipsoid {
            center,
            shape,
            radius,
        } => {
            let d: Vec<f64> = xi.iter().zip(center).map(|(x, c)| x - c).collect();
            let u = lstsq(shape, &d);
            u.iter().map(|v| v * v).sum::<f64>().sqrt() <= radius + tol
        }
        StageSet::Intersection(parts) => parts.iter().all(|p| contains(p, xi, tol)),
    }
}
