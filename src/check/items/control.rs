//! Controllers (`aro_mpc`, `mpc`) and plants (`linear`, and ODE blocks).

use super::system::signal;
use super::{apply_bound, constructor, BoundTarget, ReasonLink, ShapeReason};
use crate::check::eval::{LocalVar, Scope, ScopeKind, Ty};
use crate::check::{Bound, Checker, Signature};
use crate::error::{codes, Error};
use crate::ir::{
    BoundedFactor, Bounds, Controller, ControllerKind, OdePlant, Plant, PlantKind, SetKind, Signal,
    System,
};
use crate::syntax::ast::{
    Decl, DeclBody, DeclKind, DeclareKind, Expr, ExprKind, Ident, ObjectiveKind, Span, StmtKind,
};
use crate::units::Dim;

const ARO_MPC: Signature = &[
    ("system", true),
    ("uncertainty", true),
    ("control_horizon", true),
    ("prediction_horizon", false),
    ("q", true),
    ("w", true),
    ("r", true),
    ("objective", false),
];
const MPC: Signature = &[
    ("system", true),
    ("control_horizon", true),
    ("prediction_horizon", false),
    ("q", true),
    ("w", true),
    ("r", true),
];
const LINEAR: Signature = &[("system", true), ("D", false), ("disturbance", false)];

fn objective_kind(c: &mut Checker, e: &Expr) -> Option<ObjectiveKind> {
    let word = match &e.kind {
        ExprKind::Name(id) => id.name.clone(),
        ExprKind::Str(s) => s.clone(),
        _ => String::new(),
    };
    match word.as_str() {
        "nominal" => Some(ObjectiveKind::Nominal),
        "expected" => Some(ObjectiveKind::Expected),
        "worst_case" => {
            c.error(
                Error::new(
                    codes::UNSUPPORTED,
                    "an MPC objective cannot be `worst_case`",
                    e.span,
                )
                .label("the MPC cost is quadratic")
                .note("`worst_case` objectives are dualised like constraints and must be linear")
                .help("use `nominal` or `expected`"),
            );
            None
        }
        _ => {
            c.error(
                Error::new(
                    codes::UNKNOWN_OPTION,
                    "expected `nominal` or `expected`",
                    e.span,
                )
                .label("unknown objective kind"),
            );
            None
        }
    }
}

pub(super) fn check_controller(c: &mut Checker, d: &Decl) -> Option<Controller> {
    let (f, args, span) = constructor(c, d, &["aro_mpc", "mpc"])?;
    let aro = f.name == "aro_mpc";
    let b = c.bind(f, args, if aro { ARO_MPC } else { MPC }, span)?;
    let sys_e = b.get("system")?;
    let sys_name = c.expect_ref(sys_e, DeclKind::System);
    let unc = if aro {
        b.get("uncertainty")
            .map(|e| (e, c.expect_ref(e, DeclKind::Uncertainty)))
    } else {
        None
    };
    let m_e = b.get("control_horizon");
    let m = m_e.and_then(|e| c.count_of(e, "the control horizon", 1));
    let p = prediction_horizon(c, b.get("prediction_horizon"), m_e, m);
    let objective = match b.get("objective") {
        Some(e) => objective_kind(c, e),
        None => Some(ObjectiveKind::Nominal),
    };
    let sys_name = sys_name?;
    let sys_id = c.model.find::<crate::ir::System>(&sys_name)?;
    let sys = c.model[sys_id].clone();
    let Weights { q, w, r } = weights(c, &b, &sys)?;
    let mut uncertainty = None;
    if let Some((ue, uname)) = unc {
        let uname = uname?;
        check_uncertainty_fits(c, ue, &uname, &sys)?;
        uncertainty = c.model.find::<crate::ir::UncertaintySet>(&uname);
    }
    let (Some(m), Some(p), Some(q), Some(w), Some(r), Some(objective)) = (m, p, q, w, r, objective)
    else {
        return None;
    };
    Some(Controller {
        name: d.name.name.clone(),
        kind: if aro {
            ControllerKind::AroMpc
        } else {
            ControllerKind::Mpc
        },
        system: sys_id,
        uncertainty,
        control_horizon: m,
        prediction_horizon: p,
        q,
        w,
        r,
        objective,
        span: d.name.span,
    })
}

/// The prediction horizon `p_e`, at least the control horizon `m`, or the control horizon when
/// it is left out; `None` after an error.
fn prediction_horizon(
    c: &mut Checker,
    p_e: Option<&Expr>,
    m_e: Option<&Expr>,
    m: Option<usize>,
) -> Option<usize> {
    match (p_e, m) {
        (Some(e), Some(mv)) => {
            let pv = c.count_of(e, "the prediction horizon", 1);
            if let Some(pv) = pv {
                if pv < mv {
                    c.error(
                        Error::new(codes::HORIZON, format!("the prediction horizon ({pv}) is shorter than the control horizon ({mv})"), e.span)
                            .label(format!("P = {pv}"))
                            .secondary(m_e.map_or(e.span, |x| x.span), format!("M = {mv}")),
                    );
                    None
                } else {
                    Some(pv)
                }
            } else {
                None
            }
        }
        (None, mv) => mv,
        _ => None,
    }
}

/// An MPC controller's state and input weights and its set-point, each `None` after its own
/// error.
struct Weights {
    q: Option<Vec<f64>>,
    w: Option<Vec<f64>>,
    r: Option<Vec<f64>>,
}

/// Reads `q`, `w` and `r` for the sizes and units of `sys`; `None` (reported) when a weight is
/// negative.
fn weights(c: &mut Checker, b: &Bound<'_>, sys: &System) -> Option<Weights> {
    let n = sys.states.size;
    let nu = sys.inputs.size;
    let sreason = ShapeReason {
        link: ReasonLink::For,
        what: format!("the {n} states of `{}`", sys.name),
        span: Some(sys.states.span),
    };
    let ureason = ShapeReason {
        link: ReasonLink::For,
        what: format!("the {nu} inputs of `{}`", sys.name),
        span: Some(sys.inputs.span),
    };
    // The cost is a number: a weight carries the inverse square of its signal's unit
    // (`q: [1 m^-6]` for a volume in m^3), so that it says which unit it weighs the signal in.
    let q_dim = sys.states.dim.pow(crate::units::Ratio::int(-2));
    let w_dim = sys.inputs.dim.pow(crate::units::Ratio::int(-2));
    let q = b
        .get("q")
        .and_then(|e| c.vector_of(e, "`q`", Some(n), &q_dim, false, Some(&sreason)));
    let w = b
        .get("w")
        .and_then(|e| c.vector_of(e, "`w`", Some(nu), &w_dim, false, Some(&ureason)));
    let r = b.get("r").and_then(|e| {
        c.vector_of(
            e,
            "the set-point `r`",
            Some(n),
            &sys.states.dim,
            false,
            Some(&sreason),
        )
    });
    for (name, v, e) in [("q", &q, b.get("q")), ("w", &w, b.get("w"))] {
        if let (Some(v), Some(e)) = (v, e) {
            if v.iter().any(|x| *x < 0.0) {
                c.error(
                    Error::new(
                        codes::NEGATIVE,
                        format!("the weights `{name}` must not be negative"),
                        e.span,
                    )
                    .label("a negative weight makes the cost non-convex"),
                );
                return None;
            }
        }
    }
    Some(Weights { q, w, r })
}

/// Checks that the uncertainty set `uname` (written at `ue`) is a bounded-factor set whose
/// factors fit the states and model errors of `sys`; `None` (reported) otherwise.
fn check_uncertainty_fits(c: &mut Checker, ue: &Expr, uname: &str, sys: &System) -> Option<()> {
    let set = c
        .model
        .uncertainty_sets
        .iter()
        .find(|s| s.name == uname)
        .cloned()?;
    let SetKind::BoundedFactor(bf) = &set.set else {
        c.error(
            Error::new(
                codes::WRONG_KIND,
                "aro-MPC needs a bounded-factor uncertainty set",
                ue.span,
            )
            .label(format!("`{uname}` is another kind of set"))
            .secondary(set.span, "declared here")
            .note("the initial state and the model error are written in factors, eqs. (4)-(6)"),
        );
        return None;
    };
    let problems = factor_problems(bf, set.span, uname, sys, ue.span);
    c.report_all(problems)
}

/// The ways the bounded-factor set `uname` (declared at `set_span`, used at `span`) does not fit
/// `sys`: the rows of `phi0` and `phi1`, and the units of the initial state and model error.
fn factor_problems(
    bf: &BoundedFactor,
    set_span: Span,
    uname: &str,
    sys: &System,
    span: Span,
) -> Vec<Error> {
    let n = sys.states.size;
    let mut problems: Vec<Error> = Vec::new();
    if bf.phi0.rows != n {
        problems.push(
            Error::new(
                codes::WRONG_SIZE,
                format!(
                    "`phi0` of `{uname}` has {} rows but `{}` has {n} states",
                    bf.phi0.rows, sys.name
                ),
                span,
            )
            .label(format!("phi0 is {} x {}", bf.phi0.rows, bf.phi0.cols))
            .secondary(sys.states.span, format!("{n} states")),
        );
    }
    let ne = sys.disturbances.size;
    if bf.phi1.rows != ne {
        problems.push(
            Error::new(
                codes::WRONG_SIZE,
                format!(
                    "`phi1` of `{uname}` has {} rows but `D` of `{}` has {ne} columns",
                    bf.phi1.rows, sys.name
                ),
                span,
            )
            .label(format!("phi1 is {} x {}", bf.phi1.rows, bf.phi1.cols))
            .secondary(sys.disturbances.span, format!("{ne} model errors")),
        );
    }
    if bf.x_dim != sys.states.dim || bf.e_dim != sys.disturbances.dim {
        let (what, have, want) = if bf.x_dim != sys.states.dim {
            ("initial state and `phi0`", bf.x_dim, sys.states.dim)
        } else {
            ("model error and `phi1`", bf.e_dim, sys.disturbances.dim)
        };
        problems.push(
            Error::new(codes::DECLARED_UNIT, format!("the {what} of `{uname}` are in {have}, but `{}` needs {want}", sys.name), span)
                .label("units differ")
                .secondary(set_span, "set declared here")
                .help("the factors are dimensionless, so `phi0`, `phi1` and the bounds carry the units of the signals"),
        );
    }
    problems
}

pub(super) fn check_plant(c: &mut Checker, d: &Decl) -> Option<Plant> {
    match &d.body {
        DeclBody::Block(_) => ode_plant(c, d),
        DeclBody::Expr(_) => linear_plant(c, d),
    }
}

/// A plant disturbance given as an interval `c +- h`, one centre and half-width per column of
/// `D`, in the unit `want`.
fn interval_bounds(c: &mut Checker, e: &Expr, nd: usize, want: &Dim) -> Option<Bounds> {
    match c.eval_const(e, &mut Scope::default()) {
        Some(crate::check::Value::Interval(ce, h)) => {
            let cv = c.vector_from(
                ce,
                e.span,
                "the disturbance centre",
                Some(nd),
                want,
                false,
                None,
            );
            let hv = c.vector_from(
                h,
                e.span,
                "the disturbance half-width",
                Some(nd),
                want,
                false,
                None,
            );
            let (Some(cv), Some(hv)) = (cv, hv) else {
                return None;
            };
            Some(Bounds {
                lower: cv.iter().zip(&hv).map(|(a, b)| a - b).collect(),
                upper: cv.iter().zip(&hv).map(|(a, b)| a + b).collect(),
            })
        }
        _ => None,
    }
}

fn linear_plant(c: &mut Checker, d: &Decl) -> Option<Plant> {
    let (f, args, span) = constructor(c, d, &["linear"])?;
    let b = c.bind(f, args, LINEAR, span)?;
    let sys_name = b
        .get("system")
        .and_then(|e| c.expect_ref(e, DeclKind::System))?;
    let sys_id = c.model.find::<crate::ir::System>(&sys_name)?;
    let sys = c.model[sys_id].clone();
    let n = sys.states.size;
    let dm = match b.get("D") {
        Some(e) => {
            let m = c.num(e)?;
            if m.m.rows != n {
                c.error(Error::new(codes::WRONG_SIZE, format!("the plant's `D` must have {n} rows for the {n} states of `{}`, found {} x {}", sys.name, m.m.rows, m.m.cols), e.span).label(format!("{} x {}", m.m.rows, m.m.cols)).secondary(sys.states.span, format!("{n} states")));
                return None;
            }
            if !c.check_dim("the plant's `D`", &Dim::NONE, false, &m, e.span) {
                return None;
            }
            m.m
        }
        None => sys.d.clone(),
    };
    // D d is in the states' unit: a dimensionless D of the plant's own takes disturbances in
    // the states' unit, the system's D in the system's disturbance unit.
    let (want, want_shown) = if b.get("D").is_some() {
        (sys.states.dim, &sys.states)
    } else {
        (sys.disturbances.dim, &sys.disturbances)
    };
    let want_unit = want_shown.shown.name_or(&want_shown.unit).to_string();
    let nd = dm.cols;
    let disturbance = match b.get("disturbance") {
        None => Bounds {
            lower: vec![0.0; nd],
            upper: vec![0.0; nd],
        },
        Some(e) => {
            let bounds = match &e.kind {
                ExprKind::PlusMinus(..) => interval_bounds(c, e, nd, &want)?,
                _ => match super::sets::set_expr(c, e) {
                    Some((SetKind::Box { .. }, _, dim)) if dim != want => {
                        c.error(
                            Error::new(
                                codes::DECLARED_UNIT,
                                format!("the disturbance box must be in {want_unit}, found {dim}"),
                                e.span,
                            )
                            .label(format!("in {dim}"))
                            .secondary(
                                want_shown.span,
                                format!("the disturbance of `{}` is in {want_unit}", sys.name),
                            ),
                        );
                        return None;
                    }
                    Some((SetKind::Box { lower, upper }, k, _)) => {
                        let (lower, upper) = if k == 1 && nd > 1 {
                            (vec![lower[0]; nd], vec![upper[0]; nd])
                        } else {
                            (lower, upper)
                        };
                        if lower.len() != nd {
                            c.error(Error::new(codes::WRONG_SIZE, format!("the disturbance box has {k} elements but the plant's `D` has {nd} columns"), e.span).label(format!("{k} elements")));
                            return None;
                        }
                        Bounds { lower, upper }
                    }
                    Some(_) => {
                        c.error(
                            Error::new(
                                codes::SET_KIND,
                                "a plant disturbance must be a box or an interval",
                                e.span,
                            )
                            .label("sampled uniformly between its bounds"),
                        );
                        return None;
                    }
                    None => return None,
                },
            };
            bounds
        }
    };
    Some(Plant {
        name: d.name.name.clone(),
        plant: PlantKind::Linear {
            system: sys_id,
            d: dm,
            disturbance,
            disturbance_dim: want,
        },
        span: d.name.span,
    })
}

fn ode_plant(c: &mut Checker, d: &Decl) -> Option<Plant> {
    let DeclBody::Block(stmts) = &d.body else {
        return None;
    };
    let decls = plant_declarations(c, stmts);
    let order = [
        DeclareKind::State,
        DeclareKind::Input,
        DeclareKind::Disturbance,
        DeclareKind::Param,
    ];
    let mut slots: Vec<(DeclareKind, Signal, bool, Option<&Expr>)> = Vec::new();
    for k in order {
        slots.extend(decls.iter().filter(|x| x.0 == k).cloned());
    }
    let vars: Vec<LocalVar> = slots
        .iter()
        .enumerate()
        .map(|(i, (_, s, abs, _))| LocalVar {
            name: s.name.clone(),
            ty: Ty::scalar(s.dim, *abs),
            span: s.span,
            id: i,
            shape: vec![],
        })
        .collect();
    let by_kind = |k: DeclareKind| {
        slots
            .iter()
            .filter(|x| x.0 == k)
            .map(|x| x.1.clone())
            .collect::<Vec<_>>()
    };
    let states = by_kind(DeclareKind::State);
    let inputs = by_kind(DeclareKind::Input);
    let dists = by_kind(DeclareKind::Disturbance);
    if states.is_empty() {
        c.error(
            Error::new(
                codes::NO_STATES,
                format!("plant `{}` declares no states", d.name.name),
                d.name.span,
            )
            .label("missing `state x = ...`"),
        );
        return None;
    }
    let (initial, params) = ode_values(c, &slots);
    // Bounds apply to states, inputs and disturbances, one scalar each.
    let signals: Vec<_> = slots.iter().filter(|x| x.0 != DeclareKind::Param).collect();
    let (derivatives, sig_bounds) = ode_body(c, stmts, &states, &vars, &signals);
    for (i, s) in states.iter().enumerate() {
        if derivatives[i].is_none() && c.stop_if_failed().is_some() {
            c.error(
                Error::new(
                    codes::NO_VALUE,
                    format!("state `{}` has no derivative", s.name),
                    s.span,
                )
                .label(format!("add `der({}) = ...`", s.name)),
            );
        }
    }
    c.stop_if_failed()?;
    let collect = |k: DeclareKind| signal_bounds(&signals, &sig_bounds, k);
    let (xb, ub, db) = (
        collect(DeclareKind::State),
        collect(DeclareKind::Input),
        collect(DeclareKind::Disturbance),
    );
    Some(Plant {
        name: d.name.name.clone(),
        plant: PlantKind::Ode(OdePlant {
            states,
            inputs,
            disturbances: dists,
            params,
            initial,
            state_bounds: xb,
            input_bounds: ub,
            disturbance_bounds: db,
            derivatives: derivatives.into_iter().flatten().collect(),
        }),
        span: d.name.span,
    })
}

/// The statements of an ODE plant's block after its declarations: `der(x) = ...` for each
/// state and bounds on its signals. Returns the derivatives, by state, and the bounds, by signal.
fn ode_body(
    c: &mut Checker,
    stmts: &[crate::syntax::ast::Stmt],
    states: &[Signal],
    vars: &[LocalVar],
    signals: &[&PlantDecl<'_>],
) -> (Vec<Option<crate::ir::Expr>>, Vec<Bounds>) {
    let mut derivatives: Vec<Option<crate::ir::Expr>> = vec![None; states.len()];
    let mut sig_bounds: Vec<Bounds> = signals.iter().map(|_| Bounds::free(1)).collect();
    for s in stmts {
        match &s.kind {
            StmtKind::Declare { .. } => {}
            StmtKind::Assign { target, value } => {
                ode_derivative(c, states, vars, &mut derivatives, target, value);
            }
            StmtKind::Constraint {
                label: None,
                binders,
                expr,
            } if binders.is_empty() => {
                let mut targets: Vec<BoundTarget> = signals
                    .iter()
                    .zip(sig_bounds.iter_mut())
                    .map(|((_, s, abs, _), b)| BoundTarget {
                        name: s.name.clone(),
                        size: 1,
                        dim: s.dim,
                        absolute: *abs,
                        span: s.span,
                        bounds: b,
                        spans: None,
                    })
                    .collect();
                apply_bound(c, expr, &mut targets);
            }
            _ => {
                c.error(
                    Error::new(
                        codes::STRUCTURE,
                        "this statement cannot appear in a plant",
                        s.span,
                    )
                    .label("not allowed in a plant")
                    .note("a plant declares signals, `der(x) = ...` for each state, and bounds"),
                );
            }
        }
    }
    (derivatives, sig_bounds)
}

/// The bounds of an ODE plant's signals of one kind, as one vector.
fn signal_bounds(signals: &[&PlantDecl<'_>], bounds: &[Bounds], k: DeclareKind) -> Bounds {
    let picked: Vec<&Bounds> = signals
        .iter()
        .zip(bounds)
        .filter(|(s, _)| s.0 == k)
        .map(|(_, b)| b)
        .collect();
    Bounds {
        lower: picked.iter().map(|b| b.lower[0]).collect(),
        upper: picked.iter().map(|b| b.upper[0]).collect(),
    }
}

/// The initial state values and the parameter values of an ODE plant, each checked against its
/// declared unit.
fn ode_values(c: &mut Checker, slots: &[PlantDecl<'_>]) -> (Vec<f64>, Vec<(String, f64)>) {
    let mut initial = Vec::new();
    let mut params = Vec::new();
    for (k, s, abs, v) in slots {
        let Some(v) = v else { continue };
        let what = format!("the value of `{}`", s.name);
        if let Some(x) = c.scalar_of(v, &what, &s.dim, *abs) {
            match k {
                DeclareKind::State => initial.push(x),
                _ => params.push((s.name.clone(), x)),
            }
        }
    }
    (initial, params)
}

/// The state `x` of an assignment target written `der(x)`.
fn der_target(target: &Expr) -> Option<&Ident> {
    match &target.kind {
        ExprKind::Call { callee, args }
            if matches!(&callee.kind, ExprKind::Name(f) if f.name == "der") && args.len() == 1 =>
        {
            match &args[0].value {
                crate::syntax::ast::ArgValue::Expr(Expr {
                    kind: ExprKind::Name(x),
                    ..
                }) => Some(x),
                _ => None,
            }
        }
        _ => None,
    }
}

/// One `der(x) = ...` of an ODE plant: the state it names, the unit and shape of its value, stored
/// into `derivatives` when it checks.
fn ode_derivative(
    c: &mut Checker,
    states: &[Signal],
    vars: &[LocalVar],
    derivatives: &mut [Option<crate::ir::Expr>],
    target: &Expr,
    value: &Expr,
) {
    let Some(x) = der_target(target) else {
        c.error(
            Error::new(
                codes::STRUCTURE,
                "a plant assigns only derivatives, `der(x) = ...`",
                target.span,
            )
            .label("expected `der(state)`"),
        );
        return;
    };
    let Some(i) = states.iter().position(|s| s.name == x.name) else {
        let hint = crate::base::suggest::closest(&x.name, states.iter().map(|s| s.name.as_str()))
            .map(|s| format!("did you mean `{s}`?"));
        c.error(
            Error::new(
                codes::NOT_MEMBER,
                format!("`{}` is not a state of this plant", x.name),
                x.span,
            )
            .label("not a state")
            .help_opt(hint),
        );
        return;
    };
    if derivatives[i].is_some() {
        c.error(
            Error::new(
                codes::SET_TWICE,
                format!("`der({})` is given twice", x.name),
                target.span,
            )
            .label("given again"),
        );
        return;
    }
    let mut sc = Scope {
        vars: vars.to_vec(),
        context: ScopeKind::Plant,
        ..Default::default()
    };
    let Some(v) = c.eval(value, &mut sc) else {
        return;
    };
    let Some(sym) = c.lift(v, value.span) else {
        return;
    };
    let want = states[i].dim.div(&Dim::base(2));
    if sym.ty.dim != want {
        c.error(
            Error::new(codes::DECLARED_UNIT, format!("`der({})` must be in {want}, found {}", x.name, sym.ty.dim), value.span)
                .label(format!("in {}", sym.ty.dim))
                .secondary(states[i].span, format!("`{}` is in {}", x.name, states[i].dim))
                .help("a coefficient with a unit can make the terms agree, e.g. `k * sqrt(V)` with `param k: m^(3/2)/h = 1 m^(3/2)/h`"),
        );
        return;
    }
    if sym.ty.shape() != (1, 1) {
        c.error(
            Error::new(
                codes::WRONG_RANK,
                "a derivative must be a scalar",
                value.span,
            )
            .label(format!("{} x {}", sym.ty.rows, sym.ty.cols)),
        );
        return;
    }
    derivatives[i] = Some(sym.e);
}

/// A plant's declared signal: its kind, the signal, whether it is an absolute temperature, and
/// its value as written.
type PlantDecl<'s> = (DeclareKind, Signal, bool, Option<&'s Expr>);

/// The `state`, `input`, `disturbance` and `param` scalars of an ODE plant, in source order.
fn plant_declarations<'s>(
    c: &mut Checker,
    stmts: &'s [crate::syntax::ast::Stmt],
) -> Vec<PlantDecl<'s>> {
    let mut decls: Vec<PlantDecl<'s>> = Vec::new();
    for s in stmts {
        if let StmtKind::Declare {
            kind,
            kind_span,
            items,
        } = &s.kind
        {
            if !matches!(
                kind,
                DeclareKind::State
                    | DeclareKind::Input
                    | DeclareKind::Disturbance
                    | DeclareKind::Param
            ) {
                c.error(Error::new(codes::STRUCTURE, format!("`{}` cannot appear in a plant", kind.word()), *kind_span).label("not allowed in a plant").note("a plant declares `state`, `input`, `disturbance` and `param` scalars, `der(x) = ...` for each state, and bounds"));
                continue;
            }
            for it in items {
                let (sig, abs) = signal(c, it, *kind);
                if sig.size != 1 {
                    c.error(
                        Error::new(
                            codes::WRONG_RANK,
                            "the signals of an ODE plant are scalars",
                            it.span,
                        )
                        .label(format!("{} elements", sig.size))
                        .help("declare one scalar per signal"),
                    );
                }
                if let Some(prev) = decls.iter().find(|x| x.1.name == sig.name) {
                    c.error(
                        Error::new(
                            codes::DUPLICATE,
                            format!("`{}` is declared twice", sig.name),
                            sig.span,
                        )
                        .label("declared again")
                        .secondary(prev.1.span, "first declared here"),
                    );
                    continue;
                }
                if matches!(kind, DeclareKind::State | DeclareKind::Param) && it.value.is_none() {
                    c.error(
                        Error::new(
                            codes::NO_VALUE,
                            format!("the {} `{}` needs a value", kind.word(), sig.name),
                            it.span,
                        )
                        .label(format!(
                            "write `{} {} = ...`",
                            kind.word(),
                            sig.name
                        )),
                    );
                }
                if matches!(kind, DeclareKind::Input | DeclareKind::Disturbance) {
                    if let Some(v) = &it.value {
                        c.error(
                            Error::new(
                                codes::HAS_NO_VALUE,
                                format!(
                                    "an {} has no value; the controller or the scenario sets it",
                                    kind.word()
                                ),
                                v.span,
                            )
                            .label("not allowed here"),
                        );
                    }
                }
                decls.push((*kind, sig, abs, it.value.as_ref()));
            }
        }
    }
    decls
}
