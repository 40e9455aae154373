//! `system name { state x[n]; input u[m]; disturbance d[k]; A = ...; B = ...; D = ...; bounds }`

use super::{apply_bound, BoundTarget, ReasonLink, ShapeReason};
use crate::check::Checker;
use crate::error::{codes, Error};
use crate::ir::{Bounds, Matrix, OdePlant, Signal, System};
use crate::syntax::ast::{
    Decl, DeclBody, Declarator, DeclareKind, Dim as AstDim, Expr, ExprKind, Span, Stmt, StmtKind,
};
use crate::units::Dim;

/// Reads a signal declaration (`x[2]: m^3`), reporting parts a signal cannot have.
/// Returns the signal, whether it was free of errors, and whether its unit is an absolute
/// temperature.
pub(super) fn signal(c: &mut Checker, d: &Declarator, kind: DeclareKind) -> (Signal, bool) {
    if d.dims.len() > 1 {
        c.error(
            Error::new(
                codes::SIGNAL_SIZE,
                format!("a {} is a vector and takes one size", kind.word()),
                d.span,
            )
            .label(format!("{} sizes given", d.dims.len())),
        );
    }
    let size = match d.dims.first() {
        None => 1,
        Some(AstDim::Size(e)) => c
            .count_of(e, &format!("the size of `{}`", d.name.name), 1)
            .unwrap_or(1),
        Some(AstDim::Binder(b)) => {
            c.error(
                Error::new(
                    codes::SIGNAL_SIZE,
                    format!("a {} takes a size, not a binder", kind.word()),
                    b.name.span,
                )
                .label("expected a whole number"),
            );
            1
        }
    };
    if let Some(dep) = &d.depends {
        let sp = match dep {
            crate::syntax::ast::Depends::Nothing(s) => *s,
            crate::syntax::ast::Depends::On(es) => es.first().map_or(d.span, |e| e.span),
        };
        c.error(
            Error::new(
                codes::QUALIFIER,
                format!(
                    "only adjustable variables have `depends on`, not a {}",
                    kind.word()
                ),
                sp,
            )
            .label("not allowed here"),
        );
    }
    if let Some(dom) = &d.domain {
        c.error(
            Error::new(
                codes::QUALIFIER,
                format!("a {} has no `in` set here", kind.word()),
                dom.span,
            )
            .label("not allowed here"),
        );
    }
    let (dim, absolute, unit, shown) = match &d.unit {
        None => (Dim::NONE, false, "1".to_string(), Default::default()),
        Some(u) => match c.resolve_unit(u) {
            Some(si) => (
                si.dim,
                si.absolute,
                si.dim.si(),
                crate::ir::Shown {
                    unit: u.to_string(),
                    scale: si.scale,
                    offset: if si.absolute {
                        si.offset * si.scale
                    } else {
                        0.0
                    },
                },
            ),
            None => (Dim::NONE, false, "1".into(), Default::default()),
        },
    };
    (
        Signal {
            name: d.name.name.clone(),
            size,
            unit,
            dim,
            span: d.name.span,
            shown,
        },
        absolute,
    )
}

fn not_allowed(c: &mut Checker, s: &Stmt, what: &str) {
    c.error(Error::new(codes::STRUCTURE, format!("{what} cannot appear in a system"), s.span).label("not allowed in a system").note("a system declares `state`, `input` and `disturbance` signals, the matrices `A`, `B`, `D`, `sample_time`, and bounds"));
}

const LINEARIZE: crate::check::Signature = &[
    ("plant", true),
    ("state", true),
    ("input", true),
    ("disturbance", false),
    ("sample_time", true),
];

/// `system s = linearize(plant, state:, input:, disturbance:, sample_time:)`: the ODE plant
/// linearised at the operating point and discretised by forward Euler over the sampling time,
/// in deviation variables: A = I + dt df/dx, B = dt df/du, D = dt df/dd, with the plant's bounds
/// shifted by the operating point. The derivatives are exact (forward-mode differentiation of
/// the right-hand sides as written). The operating point need not be a steady state; the
/// residual dt f(x0, u0, d0) is left out of the model and shows up as model error.
fn linearize(c: &mut Checker, d: &Decl) -> Option<System> {
    let (f, args, span) = super::constructor(c, d, &["linearize"])?;
    let b = c.bind(f, args, LINEARIZE, span)?;
    let pname = b
        .get("plant")
        .and_then(|e| c.expect_ref(e, crate::syntax::ast::DeclKind::Plant))?;
    let plant = c.model.plants.iter().find(|p| p.name == pname).cloned()?;
    let crate::ir::PlantKind::Ode(o) = &plant.plant else {
        c.error(
            Error::new(
                codes::LINEARISATION,
                format!("plant `{pname}` is already linear"),
                b.get("plant").map_or(span, |e| e.span),
            )
            .label("`linearize` takes an ODE plant")
            .secondary(plant.span, "declared here"),
        );
        return None;
    };
    let x0 = b
        .get("state")
        .and_then(|e| super::signal_values(c, e, "`state`", &o.states));
    let u0 = b
        .get("input")
        .and_then(|e| super::signal_values(c, e, "`input`", &o.inputs));
    let d0 = match b.get("disturbance") {
        Some(e) => super::signal_values(c, e, "`disturbance`", &o.disturbances),
        None => Some(vec![0.0; o.disturbances.len()]),
    };
    let dt = b
        .get("sample_time")
        .and_then(|e| c.scalar_of(e, "`sample_time`", &Dim::base(2), false));
    let (Some(x0), Some(u0), Some(d0), Some(dt)) = (x0, u0, d0, dt) else {
        return None;
    };
    if dt <= 0.0 {
        c.error(
            Error::new(codes::SAMPLE_TIME, "`sample_time` must be positive", span)
                .label("not positive"),
        );
        return None;
    }
    let point = LinearizationPoint {
        x: &x0,
        u: &u0,
        d: &d0,
    };
    let (a, bm, dm) = euler_jacobians(c, o, &point, dt, span, plant.span)?;
    Some(System {
        name: d.name.name.clone(),
        states: deviation_signal(&o.states, "x", plant.span),
        inputs: deviation_signal(&o.inputs, "u", plant.span),
        disturbances: deviation_signal(&o.disturbances, "d", plant.span),
        a,
        b: bm,
        d: dm,
        state_bounds: shift_bounds(&o.state_bounds, &x0),
        input_bounds: shift_bounds(&o.input_bounds, &u0),
        sample_time: Some(dt),
        span: d.name.span,
        bound_spans: Default::default(),
    })
}

/// The state, input and disturbance values an ODE plant is linearised at.
struct LinearizationPoint<'a> {
    x: &'a [f64],
    u: &'a [f64],
    d: &'a [f64],
}

/// The forward-Euler matrices `A = I + dt df/dx`, `B = dt df/du` and `D = dt df/dd` of an ODE
/// plant at an operating point, or an error at `span` when a right-hand side cannot be
/// evaluated or differentiated there.
fn euler_jacobians(
    c: &mut Checker,
    o: &OdePlant,
    point: &LinearizationPoint<'_>,
    dt: f64,
    span: Span,
    plant_span: Span,
) -> Option<(Matrix, Matrix, Matrix)> {
    let mut slots: Vec<f64> = point
        .x
        .iter()
        .chain(point.u)
        .chain(point.d)
        .copied()
        .collect();
    slots.extend(o.params.iter().map(|p| p.1));
    let (nx, nu, nd) = (point.x.len(), point.u.len(), point.d.len());
    let mut a = Matrix::filled(nx, nx, 0.0);
    let mut bm = Matrix::filled(nx, nu, 0.0);
    let mut dm = Matrix::filled(nx, nd, 0.0);
    for (i, rhs) in o.derivatives.iter().enumerate() {
        let (v, g) = match crate::ir::eval::value_and_gradient(rhs, &slots) {
            Ok(vg) => vg,
            Err(e) => {
                c.error(
                    Error::new(
                        codes::LINEARISATION,
                        format!(
                            "the right-hand side of `{}` cannot be evaluated at the operating point: {e}",
                            o.states[i].name
                        ),
                        span,
                    )
                    .label("evaluated here")
                    .secondary(plant_span, "in this plant"),
                );
                return None;
            }
        };
        if !v.is_finite() || g.iter().any(|x| !x.is_finite()) {
            c.error(
                Error::new(
                    codes::LINEARISATION,
                    format!(
                        "the right-hand side of `{}` cannot be differentiated at the operating point",
                        o.states[i].name
                    ),
                    span,
                )
                .label("not finite there")
                .secondary(plant_span, "in this plant"),
            );
            return None;
        }
        for j in 0..nx {
            a.data[i * nx + j] = f64::from(u8::from(i == j)) + dt * g[j];
        }
        for j in 0..nu {
            bm.data[i * nu + j] = dt * g[nx + j];
        }
        for j in 0..nd {
            dm.data[i * nd + j] = dt * g[nx + nu + j];
        }
    }
    Some((a, bm, dm))
}

/// The linearised system's vector of the plant's scalar signals `sigs`: named after the one
/// signal, or `fallback` when there are several.
fn deviation_signal(sigs: &[Signal], fallback: &str, plant_span: Span) -> Signal {
    let first = sigs.first();
    Signal {
        name: if sigs.len() == 1 {
            sigs[0].name.clone()
        } else {
            fallback.to_string()
        },
        size: sigs.len(),
        unit: first.map_or_else(|| "1".to_string(), |s| s.unit.clone()),
        dim: first.map_or(Dim::NONE, |s| s.dim),
        span: first.map_or(plant_span, |s| s.span),
        shown: deviation_shown(sigs),
    }
}

/// One unit for the system's vector: the plant's when its signals share it, as a difference
/// (deviations from the operating point); SI otherwise.
fn deviation_shown(sigs: &[Signal]) -> crate::ir::Shown {
    match sigs.first() {
        Some(f) if sigs.iter().all(|s| s.dim == f.dim && s.shown == f.shown) => {
            if f.dim.is_temperature()
                && !f.shown.unit.is_empty()
                && !f.shown.unit.starts_with("delta_")
            {
                // An absolute temperature (`degC`, `K`, `mK`): its difference unit, or SI.
                match difference_unit(&f.shown.unit) {
                    Some(d) => crate::ir::Shown {
                        unit: d.to_string(),
                        scale: f.shown.scale,
                        offset: 0.0,
                    },
                    None => Default::default(),
                }
            } else if f.shown.offset != 0.0 {
                Default::default()
            } else {
                f.shown.clone()
            }
        }
        _ => crate::ir::Shown {
            unit: "SI".into(),
            ..Default::default()
        },
    }
}

/// Bounds shifted by an operating point, as bounds on the deviations from it.
fn shift_bounds(bd: &Bounds, by: &[f64]) -> Bounds {
    Bounds {
        lower: bd.lower.iter().zip(by).map(|(l, o)| l - o).collect(),
        upper: bd.upper.iter().zip(by).map(|(u, o)| u - o).collect(),
    }
}

/// The difference unit of the same scale as an absolute temperature unit, as written.
fn difference_unit(unit: &str) -> Option<&'static str> {
    match unit {
        "K" => Some("delta_K"),
        "degC" => Some("delta_degC"),
        "degF" | "degR" => Some("delta_degF"),
        _ => None,
    }
}

pub(super) fn check_system(c: &mut Checker, d: &Decl) -> Option<System> {
    if matches!(d.body, DeclBody::Expr(_)) {
        return linearize(c, d);
    }
    let DeclBody::Block(stmts) = &d.body else {
        c.error(
            Error::new(
                codes::DECLARATION_FORM,
                "a system is declared with a block `{ ... }`",
                d.name.span,
            )
            .label("expected `{`"),
        );
        return None;
    };
    let SystemParts {
        states,
        inputs,
        dist,
        mats,
        bounds,
    } = system_parts(c, stmts);
    let Some((states, x_abs)) = states else {
        c.error(
            Error::new(
                codes::NO_STATES,
                format!("system `{}` declares no states", d.name.name),
                d.name.span,
            )
            .label("missing `state x[n]`"),
        );
        return None;
    };
    let (inputs, _) = inputs.unwrap_or_else(|| (no_inputs(d.name.span), false));
    let n = states.size;
    let m = inputs.size;
    // Its matrices are n x n and n x m: beyond ten million elements they would not fit.
    if n.saturating_mul(n.max(m)) > crate::check::MAX_MATRIX_ELEMENTS {
        c.error(
            Error::new(
                codes::SIZE_LIMIT,
                format!(
                    "system `{}` has {n} states and {m} inputs: its matrices would have more than ten million elements",
                    d.name.name
                ),
                if n >= m { states.span } else { inputs.span },
            )
            .label(if n >= m { "too many states" } else { "too many inputs" }),
        );
        return None;
    }
    let get = |name: &str| mats.iter().find(|(k, _, _)| *k == name).map(|(_, e, _)| *e);
    let a = a_matrix(c, d, get("A"), &states);
    let b = b_matrix(c, d, get("B"), &states, &inputs);
    let (dist, dmat) = disturbance(c, d, dist, get("D"), &states);
    let sample_time = get("sample_time").and_then(|e| sample_time_of(c, e));
    let sb = system_bounds(c, &bounds, (&states, x_abs), &inputs);
    let (Some(a), Some(b), Some(dm)) = (a, b, dmat) else {
        return None;
    };
    c.stop_if_failed()?;
    if get("sample_time").is_some() && sample_time.is_none() {
        return None;
    }
    Some(System {
        name: d.name.name.clone(),
        states,
        inputs,
        disturbances: dist,
        a,
        b,
        d: dm,
        state_bounds: sb.state,
        input_bounds: sb.input,
        sample_time,
        span: d.name.span,
        bound_spans: crate::ir::BoundSpans {
            state: sb.state_spans,
            input: sb.input_spans,
        },
    })
}

/// The input signal of a system that declares none: `u`, of size zero.
fn no_inputs(span: Span) -> Signal {
    Signal {
        name: "u".into(),
        size: 0,
        unit: "1".into(),
        dim: Dim::NONE,
        span,
        shown: Default::default(),
    }
}

/// The `A` matrix, n x n and without a unit; required.
fn a_matrix(c: &mut Checker, d: &Decl, e: Option<&Expr>, states: &Signal) -> Option<Matrix> {
    let n = states.size;
    match e {
        Some(e) => c.matrix_of(
            e,
            "`A`",
            (n, n),
            &Dim::NONE.mul(&states.dim).div(&states.dim),
            &ShapeReason {
                link: ReasonLink::For,
                what: format!("{n} state{}", if n == 1 { "" } else { "s" }),
                span: Some(states.span),
            },
        ),
        None => {
            c.error(
                Error::new(
                    codes::MISSING_MATRIX,
                    format!("system `{}` has no `A` matrix", d.name.name),
                    d.name.span,
                )
                .label("missing `A = ...`"),
            );
            None
        }
    }
}

/// The `B` matrix, n x m in the states' unit per the inputs'; empty when there are no inputs.
fn b_matrix(
    c: &mut Checker,
    d: &Decl,
    e: Option<&Expr>,
    states: &Signal,
    inputs: &Signal,
) -> Option<Matrix> {
    let (n, m) = (states.size, inputs.size);
    match e {
        Some(e) => c.matrix_of(
            e,
            "`B`",
            (n, m),
            &states.dim.div(&inputs.dim),
            &ShapeReason {
                link: ReasonLink::For,
                what: format!(
                    "{n} state{} and {m} input{}",
                    if n == 1 { "" } else { "s" },
                    if m == 1 { "" } else { "s" }
                ),
                span: Some(inputs.span),
            },
        ),
        None if m == 0 => Some(Matrix::filled(n, 0, 0.0)),
        None => {
            c.error(
                Error::new(
                    codes::MISSING_MATRIX,
                    format!("system `{}` has inputs but no `B` matrix", d.name.name),
                    d.name.span,
                )
                .label("missing `B = ...`"),
            );
            None
        }
    }
}

/// A system's `sample_time`, in seconds and positive.
fn sample_time_of(c: &mut Checker, e: &Expr) -> Option<f64> {
    let t = c.scalar_of(e, "`sample_time`", &Dim::base(2), false)?;
    if t <= 0.0 {
        c.error(
            Error::new(codes::SAMPLE_TIME, "`sample_time` must be positive", e.span)
                .label(format!("{t} s")),
        );
        return None;
    }
    Some(t)
}

/// The state and input bounds of a system, with the spans of the statements that set each.
struct SystemBounds {
    state: Bounds,
    input: Bounds,
    state_spans: Vec<[Option<Span>; 2]>,
    input_spans: Vec<[Option<Span>; 2]>,
}

/// Applies a system's bound statements to its states and inputs, warning of each input that
/// its bounds pin to one value.
fn system_bounds(
    c: &mut Checker,
    bounds: &[&Expr],
    (states, x_abs): (&Signal, bool),
    inputs: &Signal,
) -> SystemBounds {
    let (n, m) = (states.size, inputs.size);
    let mut xb = Bounds::free(n);
    let mut ub = Bounds::free(m);
    let mut pinned = vec![false; m];
    let (mut xs, mut us) = (vec![[None; 2]; n], vec![[None; 2]; m]);
    for e in bounds {
        let mut targets = [
            BoundTarget {
                name: states.name.clone(),
                size: n,
                dim: states.dim,
                absolute: x_abs,
                span: states.span,
                bounds: &mut xb,
                spans: Some(&mut xs),
            },
            BoundTarget {
                name: inputs.name.clone(),
                size: m,
                dim: inputs.dim,
                absolute: false,
                span: inputs.span,
                bounds: &mut ub,
                spans: Some(&mut us),
            },
        ];
        apply_bound(c, e, &mut targets);
        // An input held at one value by its bounds can do nothing; the controller's laws
        // would be fixed by the bound rather than by the program.
        for i in 0..m {
            if ub.lower[i] == ub.upper[i] && !pinned[i] {
                pinned[i] = true;
                let el = if m == 1 {
                    format!("`{}`", inputs.name)
                } else {
                    format!("`{}[{}]`", inputs.name, i + 1)
                };
                c.warn(
                    Error::warning(
                        codes::NO_AUTHORITY,
                        format!("the bounds on {el} leave it no authority"),
                        e.span,
                    )
                    .label("its lower and upper bounds are equal")
                    .help("widen the bounds, or remove the input from the system if it is not manipulated"),
                );
            }
        }
    }
    SystemBounds {
        state: xb,
        input: ub,
        state_spans: xs,
        input_spans: us,
    }
}

/// The disturbance (or model-error) signal and the `D` matrix it enters through: declared or
/// of the states' size, and `D` given or the identity when the sizes allow.
fn disturbance(
    c: &mut Checker,
    d: &Decl,
    dist: Option<(Signal, bool)>,
    d_expr: Option<&Expr>,
    states: &Signal,
) -> (Signal, Option<Matrix>) {
    let n = states.size;
    match (dist, d_expr) {
        (Some((sig, _)), Some(e)) => {
            let k = sig.size;
            let reason = ShapeReason {
                link: ReasonLink::For,
                what: format!(
                    "{n} state{} and {k} disturbance{}",
                    if n == 1 { "" } else { "s" },
                    if k == 1 { "" } else { "s" }
                ),
                span: Some(sig.span),
            };
            let dm = c.matrix_of(e, "`D`", (n, k), &states.dim.div(&sig.dim), &reason);
            (sig, dm)
        }
        (Some((sig, _)), None) => {
            if sig.size != n {
                c.error(
                    Error::new(
                        codes::MISSING_MATRIX,
                        format!(
                            "system `{}` has {} disturbances for {n} states but no `D` matrix",
                            d.name.name, sig.size
                        ),
                        sig.span,
                    )
                    .label("give `D` to say how they enter"),
                );
                (sig, None)
            } else {
                (sig, Some(Matrix::identity(n)))
            }
        }
        (None, Some(e)) => {
            // Without a declared disturbance, `D` defines the model-error vector's size.
            let dm = c.num(e);
            let sig_size = dm.as_ref().map_or(n, |m| m.m.cols);
            let sig = Signal {
                name: "e".into(),
                size: sig_size,
                unit: states.unit.clone(),
                dim: states.dim,
                span: d.name.span,
                shown: states.shown.clone(),
            };
            let dm = dm.and_then(|dm| {
                if dm.m.rows != n {
                    c.error(
                        Error::new(
                            codes::WRONG_SIZE,
                            format!(
                                "`D` must have {n} rows for {n} states, found {} x {}",
                                dm.m.rows, dm.m.cols
                            ),
                            e.span,
                        )
                        .label(format!("{} x {}", dm.m.rows, dm.m.cols))
                        .secondary(states.span, format!("{n} states")),
                    );
                    None
                } else if !dm.dim.is_none() {
                    c.dim_error("`D`", &Dim::NONE, &dm, e.span);
                    None
                } else {
                    Some(dm.m)
                }
            });
            (sig, dm)
        }
        (None, None) => (
            Signal {
                name: "e".into(),
                size: n,
                unit: states.unit.clone(),
                dim: states.dim,
                span: d.name.span,
                shown: states.shown.clone(),
            },
            Some(Matrix::identity(n)),
        ),
    }
}

/// What the statements of a system block declare: its signals, its matrices and sampling time
/// (by name, still unchecked) and its bounds.
#[derive(Default)]
struct SystemParts<'s> {
    states: Option<(Signal, bool)>,
    inputs: Option<(Signal, bool)>,
    dist: Option<(Signal, bool)>,
    mats: Vec<(&'static str, &'s Expr, Span)>,
    bounds: Vec<&'s Expr>,
}

/// Sorts a system block's statements into its parts, reporting those a system cannot have.
fn system_parts<'s>(c: &mut Checker, stmts: &'s [Stmt]) -> SystemParts<'s> {
    let mut parts = SystemParts::default();
    for s in stmts {
        match &s.kind {
            StmtKind::Declare {
                kind,
                kind_span,
                items,
            } => parts.declare(c, *kind, *kind_span, items),
            StmtKind::Assign { target, value } => parts.assign(c, target, value),
            StmtKind::Constraint {
                label: None,
                binders,
                expr,
            } if binders.is_empty() => parts.bounds.push(expr),
            StmtKind::Constraint { .. } => {
                not_allowed(c, s, "a labelled or indexed constraint");
            }
            StmtKind::Objective { .. } => {
                not_allowed(c, s, "an objective");
            }
            _ => {
                not_allowed(c, s, "this statement");
            }
        }
    }
    parts
}

impl<'s> SystemParts<'s> {
    /// A `state`, `input` or `disturbance` declaration: one vector of each, not an absolute
    /// temperature, without a value.
    fn declare(
        &mut self,
        c: &mut Checker,
        kind: DeclareKind,
        kind_span: Span,
        items: &[Declarator],
    ) {
        let slot = match kind {
            DeclareKind::State => &mut self.states,
            DeclareKind::Input => &mut self.inputs,
            DeclareKind::Disturbance => &mut self.dist,
            _ => {
                c.error(
                    Error::new(
                        codes::STRUCTURE,
                        format!("`{}` cannot appear in a system", kind.word()),
                        kind_span,
                    )
                    .label("not allowed in a system")
                    .help("a system declares `state`, `input` and `disturbance` signals"),
                );
                return;
            }
        };
        if items.len() > 1 {
            c.error(
                Error::new(
                    codes::SET_TWICE,
                    format!("a system has one {} vector", kind.word()),
                    items[1].name.span,
                )
                .label(format!("second {}", kind.word()))
                .help(format!("declare one vector, e.g. `{} x[2]`", kind.word())),
            );
            return;
        }
        if let Some((prev, _)) = slot.as_ref() {
            c.error(
                Error::new(
                    codes::DUPLICATE,
                    format!("the {} vector is declared twice", kind.word()),
                    items[0].name.span,
                )
                .label("declared again")
                .secondary(prev.span, "first declared here"),
            );
            return;
        }
        let (sig, abs) = signal(c, &items[0], kind);
        if abs {
            // x+ = A x + B u + D d holds in deviations: A (x + 273.15) is not
            // A x + 273.15, and the initial state, set-point and sets of the controllers
            // built on the system are differences.
            let unit = items[0]
                .unit
                .as_ref()
                .map(|u| u.to_string())
                .unwrap_or_default();
            c.error(
                Error::new(
                    codes::TEMPERATURE,
                    format!(
                        "a system's signals are deviations from an operating point: {} `{}` cannot be an absolute temperature",
                        kind.word(),
                        sig.name
                    ),
                    sig.span,
                )
                .label(format!("declared in {unit}"))
                .help(match difference_unit(&unit) {
                    Some(d) => format!("declare it as a difference, e.g. `{d}`"),
                    None => "declare it as a temperature difference (`delta_K`, `delta_degC` or `delta_degF`)".to_string(),
                }),
            );
        }
        *slot = Some((sig, abs));
        if let Some(v) = &items[0].value {
            c.error(Error::new(codes::HAS_NO_VALUE, "a system signal has no value; set initial states in a plant or an uncertainty set", v.span).label("not allowed here"));
        }
    }

    /// `A = ...`, `B = ...`, `D = ...` or `sample_time = ...`, each given once.
    fn assign(&mut self, c: &mut Checker, target: &Expr, value: &'s Expr) {
        let ExprKind::Name(id) = &target.kind else {
            c.error(
                Error::new(
                    codes::STRUCTURE,
                    "expected `A`, `B`, `D` or `sample_time`",
                    target.span,
                )
                .label("cannot assign to this"),
            );
            return;
        };
        const NAMES: [&str; 4] = ["A", "B", "D", "sample_time"];
        match NAMES.iter().find(|n| **n == id.name) {
            Some(n) => {
                if let Some((_, _, prev)) = self.mats.iter().find(|(m, _, _)| m == n) {
                    c.error(
                        Error::new(codes::SET_TWICE, format!("`{n}` is given twice"), id.span)
                            .label("given again")
                            .secondary(*prev, "first given here"),
                    );
                } else {
                    self.mats.push((n, value, id.span));
                }
            }
            None => {
                let hint = crate::base::suggest::closest(&id.name, NAMES)
                    .map(|s| format!("did you mean `{s}`?"));
                c.error(
                    Error::new(
                        codes::UNKNOWN_FIELD,
                        format!("a system has no `{}`", id.name),
                        id.span,
                    )
                    .label("unknown system field")
                    .note("a system sets `A`, `B`, `D` and `sample_time`")
                    .help_opt(hint),
                );
            }
        }
    }
}
