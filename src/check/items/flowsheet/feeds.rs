//! Feeds: the conditions of a stream that enters a flowsheet, or the first estimate of one that
//! a block computes.

use super::names::{flow_expr, FlowNames};
use super::{dim, KG_PER_S, MOL_PER_S, PA};
use crate::check::eval::Scope;
use crate::check::value::{Num, Value};
use crate::check::{Bound as Args, Checker, Signature};
use crate::error::{codes, Error};
use crate::ir::{self, Basis, Component, FeedSpec};
use crate::syntax::ast::{Arg, Expr, ExprKind, Ident, Span};
use crate::units::Dim;

const FEED: Signature = &[
    ("T", true),
    ("P", true),
    ("mass_flow", false),
    ("molar_flow", false),
    ("mass_frac", false),
    ("mole_frac", false),
    ("phase", false),
];

/// `estimate(...)`: the first value of a stream a block computes, in the arguments of a feed.
pub(super) fn is_estimate(e: &Expr) -> bool {
    matches!(&e.kind, ExprKind::Call { callee, .. }
        if matches!(&callee.kind, ExprKind::Name(f) if f.name == "estimate"))
}

/// `feed(T: ..., P: ..., mass_flow: ..., mole_frac: {...})` or `estimate(...)`: the conditions
/// of a stream in SI, its composition summing to one. A feed's condition written over a
/// `param` (of the model or of the flowsheet) is kept as an expression (`FeedSpec::live`) that
/// the flowsheet evaluates whenever a parameter is set; an estimate is a first value only, in
/// numbers.
pub(super) fn feed(c: &mut Checker, e: &Expr, names: &mut FlowNames) -> Option<FeedSpec> {
    let (f, args) = feed_call(c, e)?;
    let estimate = f.name == "estimate";
    let b = c.bind(f, args, FEED, e.span)?;
    if estimate {
        for (name, _) in FEED {
            if let Some(x) = b.get(name).filter(|x| mentions_param(c, x, names)) {
                c.error(
                    Error::new(
                        codes::NOT_CONSTANT,
                        format!("an estimate's `{name}` cannot depend on a `param`: it is only the solver's first value"),
                        x.span,
                    )
                    .label("mentions a param")
                    .help("write a number here"),
                );
                return None;
            }
        }
    }
    let mut live: Vec<(ir::StreamAttr, ir::Expr)> = Vec::new();
    let mut arg = |c: &mut Checker,
                   names: &mut FlowNames,
                   x: &Expr,
                   what: &str,
                   attr: ir::StreamAttr,
                   want: &Dim,
                   absolute: bool|
     -> Option<f64> {
        if !mentions_param(c, x, names) {
            return c.scalar_of(x, what, want, absolute);
        }
        let sym = flow_expr(c, x, names)?;
        let n = Num {
            m: ir::Matrix::scalar(0.0),
            dim: sym.ty.dim,
            absolute: sym.ty.absolute,
        };
        let scalar = sym.ty.rows == 1 && sym.ty.cols == 1;
        (scalar && c.check_dim(what, want, absolute, &n, x.span)).then(|| {
            live.push((attr, sym.e));
            f64::NAN
        })
    };
    let t = b.get("T").and_then(|x| {
        arg(
            c,
            names,
            x,
            "the feed temperature",
            ir::StreamAttr::T,
            &Dim::base(3),
            true,
        )
    });
    let p = b.get("P").and_then(|x| {
        arg(
            c,
            names,
            x,
            "the feed pressure",
            ir::StreamAttr::P,
            &dim(PA),
            false,
        )
    });
    let (flow, basis) = match (b.get("mass_flow"), b.get("molar_flow")) {
        (Some(m), None) => (
            arg(
                c,
                names,
                m,
                "`mass_flow`",
                ir::StreamAttr::MassFlow,
                &dim(KG_PER_S),
                false,
            ),
            Basis::Mass,
        ),
        (None, Some(n)) => (
            arg(
                c,
                names,
                n,
                "`molar_flow`",
                ir::StreamAttr::MolarFlow,
                &dim(MOL_PER_S),
                false,
            ),
            Basis::Mole,
        ),
        _ => {
            c.error(
                Error::new(
                    codes::ONE_OF,
                    "a feed needs exactly one of `mass_flow` and `molar_flow`",
                    e.span,
                )
                .label("give one flow"),
            );
            return None;
        }
    };
    let mut problems: Vec<Error> = Vec::new();
    // Physical values only: a flow that is not negative, a temperature above absolute zero
    // and a pressure above vacuum.
    for (arg, value, rule) in [
        ("T", t, "an absolute temperature must be above 0 K"),
        ("P", p, "a pressure must be above 0 Pa"),
    ] {
        if let (Some(v), Some(x)) = (value, b.get(arg)) {
            if v <= 0.0 {
                problems.push(Error::new(codes::VALUE, rule, x.span).label("not physical"));
            }
        }
    }
    if flow.is_some_and(|v| v < 0.0) {
        let span = b
            .get("mass_flow")
            .or(b.get("molar_flow"))
            .map_or(e.span, |x| x.span);
        problems.push(
            Error::new(codes::VALUE, "a feed's flow cannot be negative", span)
                .label("negative")
                .help("a feed at zero flow is allowed; material leaves by outlets, not negative feeds"),
        );
    }
    let (fractions, fraction_basis) = match live_composition(c, &b, names)? {
        Some((fractions, fraction_basis, exprs)) => {
            live.extend(exprs);
            (fractions, fraction_basis)
        }
        None => composition(c, &b, e.span, names, &mut problems)?,
    };
    let phase = feed_phase(&b, &mut problems);
    let (t, p, flow) = (t?, p?, flow?);
    c.report_all(problems).map(|()| FeedSpec {
        phase,
        temperature: t,
        pressure: p,
        flow,
        basis,
        fractions,
        fraction_basis,
        live,
    })
}

/// A composition written over a `param` (`mole_frac: {SO2: y, O2: 0.1, N2: 0.9 - y}`): every
/// fraction as an expression (the components named, each fraction dimensionless), the values
/// placeholders. `Some(None)` when the composition mentions no param.
#[allow(clippy::type_complexity)]
fn live_composition(
    c: &mut Checker,
    b: &Args,
    names: &mut FlowNames,
) -> Option<Option<(Fractions, Basis, Vec<(ir::StreamAttr, ir::Expr)>)>> {
    let (frac_e, basis) = match (b.get("mass_frac"), b.get("mole_frac")) {
        (Some(x), None) => (x, Basis::Mass),
        (None, Some(x)) => (x, Basis::Mole),
        _ => return Some(None),
    };
    let ExprKind::Record(written) = &frac_e.kind else {
        return Some(None);
    };
    if !written.iter().any(|(_, x)| mentions_param(c, x, names)) {
        return Some(None);
    }
    let mut fractions = Vec::new();
    let mut exprs = Vec::new();
    let mut ok = true;
    for (id, x) in written {
        let Some(component) = names.component(&id.name) else {
            c.error(
                Error::new(
                    codes::UNKNOWN_COMPONENT,
                    format!("cannot find component `{}`", id.name),
                    id.span,
                )
                .label("not a declared component"),
            );
            ok = false;
            continue;
        };
        let Some(sym) = flow_expr(c, x, names) else {
            ok = false;
            continue;
        };
        if sym.ty.dim != Dim::NONE || sym.ty.rows != 1 || sym.ty.cols != 1 {
            c.error(
                Error::new(
                    codes::VALUE,
                    "a fraction must be a dimensionless number in [0, 1]",
                    x.span,
                )
                .label(format!("in {}", sym.ty.dim)),
            );
            ok = false;
            continue;
        }
        let attr = match basis {
            Basis::Mole => ir::StreamAttr::MoleFraction(component),
            Basis::Mass => ir::StreamAttr::MassFraction(component),
        };
        fractions.push((component, f64::NAN));
        exprs.push((attr, sym.e));
    }
    ok.then_some(Some((fractions, basis, exprs)))
}

/// Whether an expression names a `param` of the model or of the flowsheet (in a composition,
/// in any fraction).
fn mentions_param(c: &Checker, e: &Expr, names: &FlowNames) -> bool {
    let mentions_param = |c: &Checker, e: &Expr| mentions_param(c, e, names);
    match &e.kind {
        ExprKind::Name(id) => c.is_param(&id.name) || names.params.iter().any(|p| p.0 == id.name),
        ExprKind::Unary(_, a) | ExprKind::Transpose(a) => mentions_param(c, a),
        ExprKind::Binary(_, a, b) | ExprKind::Range(a, b) => {
            mentions_param(c, a) || mentions_param(c, b)
        }
        ExprKind::Record(fields) => fields.iter().any(|(_, v)| mentions_param(c, v)),
        ExprKind::Matrix(rows) => rows.iter().flatten().any(|x| mentions_param(c, x)),
        ExprKind::Call { args, .. } => args.iter().any(|a| match &a.value {
            crate::syntax::ast::ArgValue::Expr(x) => mentions_param(c, x),
            crate::syntax::ast::ArgValue::Binder(_) => false,
        }),
        ExprKind::Compare(xs, _) => xs.iter().any(|x| mentions_param(c, x)),
        ExprKind::PlusMinus(a, b) => {
            a.as_deref().is_some_and(|a| mentions_param(c, a)) || mentions_param(c, b)
        }
        ExprKind::Index { base, indices } => {
            mentions_param(c, base) || indices.iter().any(|x| mentions_param(c, x))
        }
        ExprKind::Field { base, .. } => mentions_param(c, base),
        ExprKind::Number { .. } | ExprKind::Str(_) | ExprKind::Bool(_) => false,
    }
}

/// The name `feed` or `estimate` called, and the call's arguments.
fn feed_call<'e>(c: &mut Checker, e: &'e Expr) -> Option<(&'e Ident, &'e [Arg])> {
    let ExprKind::Call { callee, args } = &e.kind else {
        c.error(Error::new(codes::FEED_FORM, "a stream's value is a feed: `feed(T: ..., P: ..., mass_flow: ..., mole_frac: {...})`", e.span).label("not a feed"));
        return None;
    };
    let ExprKind::Name(f) = &callee.kind else {
        c.error(
            Error::new(codes::FEED_FORM, "expected `feed(...)`", callee.span)
                .label("not the name `feed`"),
        );
        return None;
    };
    if f.name != "feed" && f.name != "estimate" {
        c.error(
            Error::new(
                codes::UNKNOWN_CONSTRUCTOR,
                format!(
                    "expected `feed(...)` or `estimate(...)`, found `{}`",
                    f.name
                ),
                f.span,
            )
            .label("not a feed"),
        );
        return None;
    }
    Some((f, args))
}

/// Fractions of a composition, by component.
type Fractions = Vec<(ir::Id<Component>, f64)>;

/// A feed's composition by mass or mole fractions, a record of declared components written
/// out; problems with the fractions themselves are collected in `problems`.
fn composition(
    c: &mut Checker,
    b: &Args,
    span: Span,
    names: &FlowNames,
    problems: &mut Vec<Error>,
) -> Option<(Fractions, Basis)> {
    let (frac_e, fraction_basis) = match (b.get("mass_frac"), b.get("mole_frac")) {
        (Some(x), None) => (x, Basis::Mass),
        (None, Some(x)) => (x, Basis::Mole),
        _ => {
            c.error(
                Error::new(
                    codes::ONE_OF,
                    "a feed needs exactly one of `mass_frac` and `mole_frac`",
                    span,
                )
                .label("give the composition one way"),
            );
            return None;
        }
    };
    let fracs = match c.eval_const(frac_e, &mut Scope::default())? {
        Value::Record(fields) => fields,
        other => {
            c.error(
                Error::new(
                    codes::FEED_FORM,
                    "a composition is a record such as `{N2: 0.79, O2: 0.21}`",
                    frac_e.span,
                )
                .label(format!("found {}", other.describe())),
            );
            return None;
        }
    };
    let ExprKind::Record(written) = &frac_e.kind else {
        c.error(
            Error::new(
                codes::FEED_FORM,
                "write the composition out as a record, such as `{N2: 0.79, O2: 0.21}`",
                frac_e.span,
            )
            .label("not a record written here"),
        );
        return None;
    };
    let fractions = component_fractions(fracs, written, frac_e.span, names, problems);
    let total: f64 = fractions.iter().map(|(_, x)| x).sum();
    if problems.is_empty() && (total - 1.0).abs() > 1e-6 {
        let t = crate::check::value::fmt_num(total);
        problems.push(
            Error::new(
                codes::FRACTION_SUM,
                format!("the fractions sum to {t}, not 1"),
                frac_e.span,
            )
            .label(format!("sum = {t}")),
        );
    }
    Some((fractions, fraction_basis))
}

/// Each fraction of a composition: a declared component and a dimensionless number that is
/// not negative.
fn component_fractions(
    fracs: Vec<(String, Value)>,
    written: &[(Ident, Expr)],
    record_span: Span,
    names: &FlowNames,
    problems: &mut Vec<Error>,
) -> Fractions {
    let mut fractions: Fractions = Vec::new();
    for (k, v) in fracs {
        let sp = written
            .iter()
            .find(|(n, _)| n.name == k)
            .map_or(record_span, |(n, _)| n.span);
        let Some(component) = names.component(&k) else {
            let hint =
                crate::base::suggest::closest(&k, names.components.iter().map(|(n, _)| n.as_str()))
                    .map(|s| format!("did you mean `{s}`?"));
            problems.push(
                Error::new(
                    codes::UNKNOWN_COMPONENT,
                    format!("cannot find component `{k}`"),
                    sp,
                )
                .label("not a declared component")
                .help_opt(hint.or(Some("components come from `use stdlib::components`".into()))),
            );
            continue;
        };
        match v {
            Value::Num(n) if n.m.is_scalar() && n.dim.is_none() && n.m.data[0] >= 0.0 => {
                fractions.push((component, n.m.data[0]));
            }
            other => {
                problems.push(
                    Error::new(
                        codes::VALUE,
                        "a fraction must be a dimensionless number in [0, 1]",
                        sp,
                    )
                    .label(format!("found {}", other.describe())),
                );
            }
        }
    }
    fractions
}

/// `phase: vapour | liquid | computed`, computed when not given.
fn feed_phase(b: &Args, problems: &mut Vec<Error>) -> ir::FeedPhase {
    match b.get("phase") {
        None => ir::FeedPhase::Computed,
        Some(e) => match &e.kind {
            ExprKind::Name(n) if n.name == "vapour" || n.name == "vapor" => ir::FeedPhase::Vapour,
            ExprKind::Name(n) if n.name == "liquid" => ir::FeedPhase::Liquid,
            ExprKind::Name(n) if n.name == "computed" => ir::FeedPhase::Computed,
            _ => {
                problems.push(
                    Error::new(
                        codes::UNKNOWN_OPTION,
                        "a feed's phase is `vapour`, `liquid` or `computed`",
                        e.span,
                    )
                    .label("not a phase"),
                );
                ir::FeedPhase::Computed
            }
        },
    }
}
