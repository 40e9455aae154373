//! Uncertainty sets: `box`, `budget`, `ellipsoid`, `polyhedron`, `bounded_factor`, `intersect`.

use super::{ReasonLink, ShapeReason};
use crate::check::eval::Scope;
use crate::check::value::Value;
use crate::check::{Checker, Signature};
use crate::error::{codes, Error};
use crate::ir::{BoundedFactor, Matrix, SetKind, UncertaintySet};
use crate::syntax::ast::{Decl, DeclBody, DeclKind, Expr, ExprKind, Ident, Span};
use crate::units::Dim;

pub(crate) const SET_CONSTRUCTORS: &[&str] = &[
    "box",
    "budget",
    "ellipsoid",
    "polyhedron",
    "bounded_factor",
    "intersect",
];

const BOX: Signature = &[
    ("lower", false),
    ("upper", false),
    ("interval", false),
    ("size", false),
];
const BUDGET: Signature = &[("radius", true), ("center", false), ("size", false)];
const ELLIPSOID: Signature = &[("shape", true), ("center", false), ("radius", false)];
const POLYHEDRON: Signature = &[("G", true), ("h", true)];
const BOUNDED_FACTOR: Signature = &[
    ("factors", true),
    ("beta", true),
    ("phi0", true),
    ("phi1", true),
    ("initial", true),
    ("error", true),
];

pub(super) fn check_uncertainty(c: &mut Checker, d: &Decl) -> Option<UncertaintySet> {
    let DeclBody::Expr(e) = &d.body else {
        c.error(Error::new(codes::DECLARATION_FORM, "an uncertainty set is declared with `= box(...)`, `= bounded_factor(...)` or another set constructor", d.name.span).label("expected `=`"));
        return None;
    };
    let (set, dim, quantity) = set_expr(c, e)?;
    Some(UncertaintySet {
        name: d.name.name.clone(),
        dim,
        unit: quantity.si(),
        quantity,
        set,
        span: d.name.span,
    })
}

/// An interval `c +- h` of `len` elements (a scalar interval is repeated), in the dimension
/// `want` or, when `want` is `None`, any dimension. Returns (centre, lower, upper, dimension).
type Interval = (Vec<f64>, Vec<f64>, Vec<f64>, Dim);

fn interval_of(
    c: &mut Checker,
    e: &Expr,
    what: &str,
    len: Option<usize>,
    want: Option<Dim>,
) -> Option<Interval> {
    match c.eval_const(e, &mut Scope::default())? {
        Value::Interval(centre, half) => {
            let dim = want.unwrap_or(centre.dim);
            let n = len.unwrap_or(centre.m.len().max(half.m.len()));
            let cv = c.vector_from(centre, e.span, what, Some(n), &dim, false, None)?;
            let hv = c.vector_from(half, e.span, what, Some(n), &dim, false, None)?;
            let lo = cv.iter().zip(&hv).map(|(a, b)| a - b).collect();
            let hi = cv.iter().zip(&hv).map(|(a, b)| a + b).collect();
            Some((cv, lo, hi, dim))
        }
        other => {
            c.error(
                Error::new(
                    codes::NOT_A_SET,
                    format!("{what} must be an interval such as `[1; 1] +- 0.05`"),
                    e.span,
                )
                .label(format!("found {}", other.describe())),
            );
            None
        }
    }
}

/// A set written in place (`box(...)`) or by name: the set, the number of parameters it is
/// over, and their physical dimension.
pub(crate) fn set_expr(c: &mut Checker, e: &Expr) -> Option<(SetKind, usize, Dim)> {
    let (f, args, span) = match &e.kind {
        ExprKind::Name(_) => {
            let name = c.expect_ref(e, DeclKind::Uncertainty)?;
            let s = c.model.uncertainty_sets.iter().find(|s| s.name == name)?;
            return Some((s.set.clone(), s.dim, s.quantity));
        }
        ExprKind::Call { callee, args } => match &callee.kind {
            ExprKind::Name(f) if SET_CONSTRUCTORS.contains(&f.name.as_str()) => (f, args, e.span),
            ExprKind::Name(f) => {
                let hint = crate::base::suggest::closest(&f.name, SET_CONSTRUCTORS.iter().copied())
                    .map(|s| format!("did you mean `{s}`?"));
                c.error(
                    Error::new(codes::UNKNOWN_CONSTRUCTOR, format!("`{}` is not an uncertainty set constructor", f.name), f.span)
                        .label("unknown set")
                        .note("sets are built by `box`, `budget`, `ellipsoid`, `polyhedron`, `bounded_factor` and `intersect`")
                        .help_opt(hint),
                );
                return None;
            }
            _ => {
                c.error(
                    Error::new(codes::NOT_A_SET, "expected an uncertainty set", e.span)
                        .label("not a set"),
                );
                return None;
            }
        },
        _ => {
            c.error(Error::new(codes::NOT_A_SET, "expected an uncertainty set", e.span).label("not a set").help("write a set such as `box(lower: -1, upper: 1, size: 2)` or the name of one"));
            return None;
        }
    };
    match f.name.as_str() {
        "box" => box_set(c, f, args, span),
        "budget" => budget(c, f, args, span),
        "ellipsoid" => ellipsoid(c, f, args, span),
        "polyhedron" => polyhedron(c, f, args, span),
        "bounded_factor" => bounded_factor(c, f, args, span),
        _ => intersection(c, args, span),
    }
}

fn bounded_factor(
    c: &mut Checker,
    f: &crate::syntax::ast::Ident,
    args: &[crate::syntax::ast::Arg],
    span: crate::syntax::ast::Span,
) -> Option<(SetKind, usize, Dim)> {
    let b = c.bind(f, args, BOUNDED_FACTOR, span)?;
    let fe = b.get("factors")?;
    let factors = c.count_of(fe, "`factors`", 1);
    let beta_e = b.get("beta")?;
    let beta = c.scalar_of(beta_e, "`beta`", &Dim::NONE, false);
    if let Some(bv) = beta {
        if !(0.0..=1.0).contains(&bv) {
            c.error(
                Error::new(
                    codes::VALUE,
                    format!("`beta` must lie in [0, 1], found {bv}"),
                    beta_e.span,
                )
                .label("outside [0, 1]")
                .note("eq. (6): the factor sum is bounded by beta F"),
            );
            return None;
        }
    }
    let factors = factors?;
    let beta = beta?;
    let col_check = |c: &mut Checker, e: &Expr, what: &str| -> Option<(Matrix, Dim)> {
        let m = c.num(e)?;
        if m.m.cols != factors {
            c.error(
                Error::new(
                    codes::WRONG_SIZE,
                    format!(
                        "{what} must have {factors} columns for {factors} factor{}, found {} x {}",
                        if factors == 1 { "" } else { "s" },
                        m.m.rows,
                        m.m.cols
                    ),
                    e.span,
                )
                .label(format!("{} x {}", m.m.rows, m.m.cols))
                .secondary(
                    fe.span,
                    format!("{factors} factor{}", if factors == 1 { "" } else { "s" }),
                ),
            );
            return None;
        }
        Some((m.m, m.dim))
    };
    let phi0 = col_check(c, b.get("phi0")?, "`phi0`");
    let phi1 = col_check(c, b.get("phi1")?, "`phi1`");
    let ((phi0, d0), (phi1, d1)) = (phi0?, phi1?);
    let nx = phi0.rows;
    let ne = phi1.rows;
    // The factors are dimensionless, so each Phi carries the unit of the signal it maps to.
    let (x_nominal, x_lower, x_upper, x_dim) =
        interval_of(c, b.get("initial")?, "`initial`", Some(nx), Some(d0))?;
    let (_, e_lower, e_upper, e_dim) =
        interval_of(c, b.get("error")?, "`error`", Some(ne), Some(d1))?;
    // The set is x_nom + Phi0 xi (and Phi1 xi) with |xi| <= 1, cut by the declared bounds: a
    // bound that Phi xi cannot reach would leave the set narrower than declared, and laws
    // robust for it only, with nothing to show for it.
    let beyond = |c: &mut Checker,
                  phi: &Matrix,
                  lower: &[f64],
                  upper: &[f64],
                  centre: Option<&[f64]>,
                  e: &Expr,
                  what: &str,
                  name: &str| {
        for r in 0..phi.rows {
            let reach: f64 = (0..phi.cols).map(|f| phi.get(r, f).abs()).sum();
            let at = centre.map_or(0.0, |x| x[r]);
            let half = (upper[r] - at).max(at - lower[r]);
            if half > reach * (1.0 + 1e-9) + 1e-300 {
                let row = if phi.rows == 1 {
                    String::new()
                } else {
                    format!(" (row {})", r + 1)
                };
                c.error(
                    Error::new(
                        codes::SET_CUT,
                        format!(
                            "{what}{row} reaches {} from its centre, but `{name}` times factors in [-1, 1] reaches only {} (in SI): the set would be cut to that without a word",
                            crate::base::fmt::fmt_number(half),
                            crate::base::fmt::fmt_number(reach)
                        ),
                        e.span,
                    )
                    .label("wider than the factors reach")
                    .help(format!(
                        "scale `{name}` to the half-width (the factors are dimensionless and lie in [-1, 1]), or narrow {what}"
                    )),
                );
            }
        }
    };
    beyond(
        c,
        &phi0,
        &x_lower,
        &x_upper,
        Some(&x_nominal),
        b.get("initial")?,
        "the initial-state box",
        "phi0",
    );
    beyond(
        c,
        &phi1,
        &e_lower,
        &e_upper,
        None,
        b.get("error")?,
        "the model-error box",
        "phi1",
    );
    Some((
        SetKind::BoundedFactor(Box::new(BoundedFactor {
            factors,
            beta,
            phi0,
            phi1,
            x_nominal,
            x_lower,
            x_upper,
            e_lower,
            e_upper,
            x_dim,
            e_dim,
        })),
        factors,
        Dim::NONE,
    ))
}

/// `intersect(a, b, ...)`: sets over the same parameters in the same unit.
fn intersection(
    c: &mut Checker,
    args: &[crate::syntax::ast::Arg],
    span: Span,
) -> Option<(SetKind, usize, Dim)> {
    // intersect(a, b, ...)
    if let Some(a) = args.iter().find(|a| a.name.is_some()) {
        c.error(
            Error::new(
                codes::UNKNOWN_ARG,
                "`intersect` takes sets as positional arguments",
                a.span,
            )
            .label("unexpected name"),
        );
        return None;
    }
    if args.len() < 2 {
        c.error(
            Error::new(
                codes::MISSING_ARG,
                "`intersect` needs at least two sets",
                span,
            )
            .label(format!("{} given", args.len())),
        );
        return None;
    }
    let mut parts = Vec::new();
    let mut dim: Option<(usize, crate::syntax::ast::Span, Dim)> = None;
    for a in args {
        let crate::syntax::ast::ArgValue::Expr(ae) = &a.value else {
            c.error(Error::new(codes::NOT_A_SET, "expected a set", a.span).label("a binder here"));
            return None;
        };
        let (s, n, qd) = set_expr(c, ae)?;
        if matches!(s, SetKind::BoundedFactor(_)) {
            c.error(Error::new(codes::SET_KIND, "a bounded-factor set cannot be intersected", ae.span).label("bounded-factor set").help("a bounded-factor set already intersects a box, a budget and the parameter bounds"));
            return None;
        }
        if let Some((d0, s0, q0)) = dim {
            if d0 != n {
                c.error(
                    Error::new(
                        codes::SET_DIMENSION,
                        format!("cannot intersect a set over {d0} parameters with one over {n}"),
                        ae.span,
                    )
                    .label(format!("over {n}"))
                    .secondary(s0, format!("over {d0}")),
                );
                return None;
            }
            if q0 != qd {
                c.error(
                    Error::new(
                        codes::DIMENSION,
                        format!("cannot intersect a set of quantities in {q0} with one in {qd}"),
                        ae.span,
                    )
                    .label(format!("in {qd}"))
                    .secondary(s0, format!("in {q0}")),
                );
                return None;
            }
        } else {
            dim = Some((n, ae.span, qd));
        }
        match s {
            SetKind::Intersection { parts: p } => parts.extend(p),
            s => parts.push(s),
        }
    }
    let (n, _, qd) = dim?;
    Some((SetKind::Intersection { parts }, n, qd))
}

/// `polyhedron(G:, h:)`: the rows G xi <= h.
fn polyhedron(
    c: &mut Checker,
    f: &Ident,
    args: &[crate::syntax::ast::Arg],
    span: Span,
) -> Option<(SetKind, usize, Dim)> {
    let b = c.bind(f, args, POLYHEDRON, span)?;
    let ge = b.get("G")?;
    let g = c.num(ge)?;
    let rows = g.m.rows;
    let he = b.get("h")?;
    let hn = c.num(he)?;
    let hdim = hn.dim;
    c.no_written_singleton(he, &hn, "`h`", Some(rows), None)?;
    let h = c.vector_from(
        hn,
        he.span,
        "`h`",
        Some(rows),
        &hdim,
        false,
        Some(&ShapeReason {
            link: ReasonLink::For,
            what: format!("the {rows} rows of `G`"),
            span: Some(ge.span),
        }),
    )?;
    let n = g.m.cols;
    // G xi <= h: the parameters are in h's dimension over G's.
    Some((SetKind::Polyhedron { g: g.m, h }, n, hdim.div(&g.dim)))
}

/// `ellipsoid(shape:, center:, radius:)`.
fn ellipsoid(
    c: &mut Checker,
    f: &Ident,
    args: &[crate::syntax::ast::Arg],
    span: Span,
) -> Option<(SetKind, usize, Dim)> {
    let b = c.bind(f, args, ELLIPSOID, span)?;
    let shape_e = b.get("shape")?;
    let shape = c.num(shape_e)?;
    if shape.m.rows != shape.m.cols {
        c.error(
            Error::new(
                codes::WRONG_SIZE,
                format!(
                    "an ellipsoid's `shape` must be square, found {} x {}",
                    shape.m.rows, shape.m.cols
                ),
                shape_e.span,
            )
            .label(format!("{} x {}", shape.m.rows, shape.m.cols)),
        );
        return None;
    }
    let qdim = shape.dim;
    let n = shape.m.rows;
    let center = match b.get("center") {
        Some(ce) => c.vector_of(
            ce,
            "`center`",
            Some(n),
            &qdim,
            false,
            Some(&ShapeReason {
                link: ReasonLink::For,
                what: format!("a {n} x {n} shape"),
                span: Some(shape_e.span),
            }),
        )?,
        None => vec![0.0; n],
    };
    let radius = match b.get("radius") {
        Some(r) => c.scalar_of(r, "`radius`", &Dim::NONE, false)?,
        None => 1.0,
    };
    if radius < 0.0 {
        c.error(
            Error::new(
                codes::NEGATIVE,
                "an ellipsoid radius must not be negative",
                b.get("radius")?.span,
            )
            .label(format!("{radius}")),
        );
        return None;
    }
    Some((
        SetKind::Ellipsoid {
            center,
            shape: shape.m,
            radius,
        },
        n,
        qdim,
    ))
}

/// `budget(radius:, center:, size:)`: an l1 ball.
fn budget(
    c: &mut Checker,
    f: &Ident,
    args: &[crate::syntax::ast::Arg],
    span: Span,
) -> Option<(SetKind, usize, Dim)> {
    let b = c.bind(f, args, BUDGET, span)?;
    let re = b.get("radius")?;
    let rn = c.num(re)?;
    let qdim = rn.dim;
    let radius = c.scalar_of(re, "`radius`", &qdim, false)?;
    if radius < 0.0 {
        c.error(
            Error::new(
                codes::NEGATIVE,
                "a budget radius must not be negative",
                b.get("radius")?.span,
            )
            .label(format!("{radius}")),
        );
        return None;
    }
    let center = match (b.get("center"), b.get("size")) {
        (Some(ce), size) => {
            let size = match size {
                Some(s) => Some(c.count_of(s, "`size`", 1)?),
                None => None,
            };
            c.vector_of(ce, "`center`", size, &qdim, false, None)?
        }
        (None, Some(s)) => vec![0.0; c.count_of(s, "`size`", 1)?],
        (None, None) => {
            c.error(
                Error::new(codes::ONE_OF, "`budget` needs a `center` or a `size`", span)
                    .label("dimension unknown"),
            );
            return None;
        }
    };
    let n = center.len();
    Some((SetKind::Budget { center, radius }, n, qdim))
}

/// `box(lower:, upper:)`, `box(interval:)`, with an optional `size`.
fn box_set(
    c: &mut Checker,
    f: &Ident,
    args: &[crate::syntax::ast::Arg],
    span: Span,
) -> Option<(SetKind, usize, Dim)> {
    let b = c.bind(f, args, BOX, span)?;
    let size = match b.get("size") {
        Some(s) => Some(c.count_of(s, "`size`", 1)?),
        None => None,
    };
    let (lower, upper, qdim) = match (b.get("interval"), b.get("lower"), b.get("upper")) {
        (Some(iv), None, None) => {
            let (_, lo, hi, qd) = interval_of(c, iv, "`interval`", size, None)?;
            (lo, hi, qd)
        }
        (None, Some(lo), Some(hi)) => {
            let ln = c.num(lo)?;
            let qd = ln.dim;
            c.no_written_singleton(lo, &ln, "`lower`", size, None)?;
            let lv = c.vector_from(ln, lo.span, "`lower`", size, &qd, false, None)?;
            let len = size.unwrap_or(lv.len());
            let hv = c.vector_of(
                hi,
                "`upper`",
                Some(len),
                &qd,
                false,
                Some(&ShapeReason {
                    link: ReasonLink::ToMatch,
                    what: format!("`lower`'s {len}"),
                    span: Some(lo.span),
                }),
            )?;
            let lv = if lv.len() == 1 && len > 1 {
                vec![lv[0]; len]
            } else {
                lv
            };
            (lv, hv, qd)
        }
        _ => {
            c.error(
                Error::new(
                    codes::ONE_OF,
                    "`box` needs `lower` and `upper`, or an `interval`",
                    span,
                )
                .label("give the bounds one way"),
            );
            return None;
        }
    };
    if let Some(i) = (0..lower.len()).find(|&i| lower[i] > upper[i]) {
        c.error(
            Error::new(codes::EMPTY_BOUNDS, "the box is empty", span).label(format!(
                "element {} has lower bound {} above upper bound {}",
                i + 1,
                lower[i],
                upper[i]
            )),
        );
        return None;
    }
    let n = lower.len();
    Some((SetKind::Box { lower, upper }, n, qdim))
}
