//! Studies: what they vary and sample, their cases, objective, constraints, reports and settings,
//! and the rules that tie these together.

use super::block_of;
use super::distributions::distribution;
use super::names::{output_dim, settable, FlowNames};
use super::slots::resolve_study_slots;
use crate::check::eval::{Scope, ScopeKind, Sym, Ty};
use crate::check::Checker;
use crate::error::{codes, Error};
use crate::ir::{self, Flowsheet, Quantity, StreamAttr, Study, StudyMethod, StudyVar, VaryKind};
use crate::syntax::ast::{CmpOp, Decl, DeclKind, Expr, ExprKind, Span, StmtKind, VaryRange};
use crate::units::Dim;

pub(in crate::check::items) fn check_study(c: &mut Checker, d: &Decl) -> Option<Study> {
    let stmts = block_of(c, d)?;
    let fs_id = studied_flowsheet(c, d)?;
    let fs = c.model[fs_id].clone();
    let names = study_names(c, &fs);
    let feeds: Vec<String> = fs
        .streams
        .iter()
        .filter(|s| s.feed.is_some())
        .map(|s| s.name.clone())
        .collect();
    let study = Study {
        name: d.name.name.clone(),
        flowsheet: fs_id,
        quantities: vec![],
        vary: vec![],
        samples: vec![],
        sample_units: vec![],
        objective: None,
        constraints: vec![],
        report: vec![],
        objective_dim: None,
        report_dims: vec![],
        runs: None,
        seed: None,
        method: None,
        tolerance: None,
        statistics: vec![],
        latin_hypercube: false,
        cases: vec![],
        start: None,
        span: d.name.span,
    };
    let mut cx = StudyCx {
        fs: &fs,
        names,
        feeds,
        study,
        spans: ShapeSpans::default(),
    };
    for s in stmts {
        match &s.kind {
            StmtKind::Vary { target, range } => {
                if let Some(v) = study_vary(c, target, range, &mut cx.names, &cx.feeds) {
                    cx.study.vary.push(v);
                    cx.spans.vary.push(s.span);
                }
            }
            StmtKind::Sample { target, dist } => study_sample(c, &mut cx, s, target, dist),
            StmtKind::Case { name, values } => study_case(c, &mut cx, name, values),
            StmtKind::Objective { sense, kind, expr } => {
                if let Some((_, ksp)) = kind {
                    c.error(
                        Error::new(
                            codes::STUDY_OBJECTIVE_KIND,
                            "a flowsheet study's objective has no robust kind",
                            *ksp,
                        )
                        .label("not allowed here"),
                    );
                    continue;
                }
                if cx.study.objective.is_some() {
                    c.error(
                        Error::new(codes::TWO_OBJECTIVES, "a study has one objective", s.span)
                            .label("second objective"),
                    );
                    continue;
                }
                if let Some(v) = study_expr(c, expr, &mut cx.names, cx.fs) {
                    cx.study.objective_dim = Some(v.ty.dim);
                    cx.study.objective = Some((*sense, v.e));
                    cx.spans.objective = Some(s.span);
                }
            }
            StmtKind::Constraint {
                label: _,
                binders,
                expr,
            } if binders.is_empty() => study_constraint(c, &mut cx, s, expr),
            StmtKind::Report(es) => {
                for e in es {
                    if let Some(v) = study_expr(c, e, &mut cx.names, cx.fs) {
                        cx.study.report_dims.push(v.ty.dim);
                        cx.study.report.push(v.e);
                        cx.spans.report.push(e.span);
                    }
                }
            }
            StmtKind::Assign { target, value } => {
                study_setting(c, target, value, &mut cx.study);
            }
            _ => {
                c.error(Error::new(codes::STRUCTURE, "this statement cannot appear in a study", s.span).label("not allowed in a study").note("a study has `vary`, `sample`, `case`, an objective, constraints, `report`, and the settings `runs`, `seed`, `method`, `sampling`, `start`, `tolerance`"));
            }
        }
    }
    c.stop_if_failed()?;
    let StudyCx {
        mut names,
        mut study,
        spans,
        ..
    } = cx;
    study.statistics = names.statistics.take().unwrap_or_default();
    study.quantities = names.quantities;
    check_study_shape(c, &mut study, &fs, &spans);
    resolve_study_slots(&c.model, &fs, &mut study);
    c.stop_if_failed()?;
    Some(study)
}

/// The flowsheet a study is `on`.
fn studied_flowsheet(c: &mut Checker, d: &Decl) -> Option<ir::Id<Flowsheet>> {
    let Some(on) = &d.on else {
        c.error(
            Error::new(
                codes::STUDY_TARGET,
                format!(
                    "study `{}` does not say which flowsheet it studies",
                    d.name.name
                ),
                d.name.span,
            )
            .label(format!(
                "write `study {} on flowsheet_name {{ ... }}`",
                d.name.name
            )),
        );
        return None;
    };
    let on_expr = Expr {
        kind: ExprKind::Name(on.clone()),
        span: on.span,
    };
    let fs_name = c.expect_ref(&on_expr, DeclKind::Flowsheet)?;
    c.model.find::<Flowsheet>(&fs_name)
}

/// The names a study of `fs` can use: its streams, blocks, outputs and parameters, and
/// statistics over samples.
fn study_names(c: &Checker, fs: &Flowsheet) -> FlowNames {
    let components: Vec<(String, f64)> = c
        .model
        .components
        .iter()
        .map(|k| (k.name.clone(), k.molar_mass))
        .collect();
    let blocks = fs
        .blocks
        .iter()
        .map(|b| (b.name.clone(), c.model[b.unit].clone()))
        .collect();
    FlowNames {
        streams: fs
            .streams
            .iter()
            .map(|s| (s.name.clone(), s.span))
            .collect(),
        blocks,
        components,
        outputs: fs.outputs.iter().map(|o| o.0.clone()).collect(),
        params: fs
            .params
            .iter()
            .map(|p| (p.name.clone(), p.dim, p.absolute))
            .collect(),
        given: fs
            .blocks
            .iter()
            .map(|b| b.params.keys().cloned().collect())
            .collect(),
        quantities: vec![],
        subs: vec![],
        energy: fs
            .streams
            .iter()
            .filter(|x| x.energy)
            .map(|x| x.name.clone())
            .collect(),
        statistics: Some(vec![]),
    }
}

/// A study being checked: the flowsheet it studies, the names it can use, and what its
/// statements have made so far with where they are.
struct StudyCx<'a> {
    fs: &'a Flowsheet,
    names: FlowNames,
    /// The flowsheet's streams with feed conditions.
    feeds: Vec<String>,
    study: Study,
    spans: ShapeSpans,
}

/// `sample target ~ dist`: a sampled quantity, its distribution in the quantity's unit, and the
/// unit of the distribution's first argument (the mean or the lower limit) for display.
fn study_sample(
    c: &mut Checker,
    cx: &mut StudyCx,
    s: &crate::syntax::ast::Stmt,
    target: &Expr,
    dist: &Expr,
) {
    let Some((q, vd, vabs)) = study_target(c, target, &mut cx.names, &cx.feeds) else {
        return;
    };
    if let Some(dd) = distribution(c, dist, &vd, vabs) {
        cx.study.samples.push((q, dd));
        cx.spans.samples.push(s.span);
        // The unit of the first argument (the mean or the lower limit).
        let first = match &dist.kind {
            ExprKind::Call { args, .. } => args.first().and_then(|a| match &a.value {
                crate::syntax::ast::ArgValue::Expr(e) => Some(e.clone()),
                _ => None,
            }),
            _ => None,
        };
        let u = first.and_then(|e| display_unit(c, &e));
        cx.study.sample_units.push(u);
    }
}

/// `case name { target = value, ... }`: a named case setting each quantity once.
fn study_case(
    c: &mut Checker,
    cx: &mut StudyCx,
    name: &crate::syntax::ast::Ident,
    values: &[(Expr, Expr)],
) {
    if cx.study.cases.iter().any(|k| k.name == name.name) {
        c.error(
            Error::new(
                codes::DUPLICATE,
                format!("case `{}` is defined twice", name.name),
                name.span,
            )
            .label("second definition"),
        );
        return;
    }
    let mut vals: Vec<(Quantity, f64)> = Vec::new();
    for (target, value) in values {
        let Some((q, vd, vabs)) = study_target(c, target, &mut cx.names, &cx.feeds) else {
            continue;
        };
        if vals.iter().any(|v| v.0 == q) {
            c.error(
                Error::new(
                    codes::SET_TWICE,
                    "this case sets the quantity twice",
                    target.span,
                )
                .label("set again"),
            );
            continue;
        }
        if let Some(v) = c.scalar_of(value, "the value", &vd, vabs) {
            vals.push((q, v));
        }
    }
    cx.study.cases.push(ir::Case {
        name: name.name.clone(),
        values: vals,
        span: name.span,
    });
}

/// A constraint `a <= b` (or a chain of comparisons): each inequality as `lhs <= rhs`.
fn study_constraint(c: &mut Checker, cx: &mut StudyCx, s: &crate::syntax::ast::Stmt, expr: &Expr) {
    let ExprKind::Compare(ops, cmp) = &expr.kind else {
        c.error(
            Error::new(
                codes::NOT_CONSTRAINT,
                "expected a constraint such as `vent.x_SO2 <= 100 ppm`",
                expr.span,
            )
            .label("not a constraint"),
        );
        return;
    };
    let vals: Vec<Option<Sym>> = ops
        .iter()
        .map(|o| study_expr(c, o, &mut cx.names, cx.fs))
        .collect();
    for (k, (op, opsp)) in cmp.iter().enumerate() {
        let (Some(l), Some(r)) = (vals[k].clone(), vals[k + 1].clone()) else {
            continue;
        };
        if !crate::check::items::check_comparable(c, &l, &r, *opsp, ops[k].span, ops[k + 1].span) {
            continue;
        }
        match op {
            CmpOp::Le | CmpOp::Lt => {
                cx.study.constraints.push((l.e, r.e));
                cx.spans.constraints.push(s.span);
            }
            CmpOp::Ge | CmpOp::Gt => {
                cx.study.constraints.push((r.e, l.e));
                cx.spans.constraints.push(s.span);
            }
            _ => {
                c.error(
                    Error::new(
                        codes::CONSTRAINT_FORM,
                        "a study constraint is an inequality",
                        *opsp,
                    )
                    .label("use `<=` or `>=`"),
                );
            }
        }
    }
}

/// Where a study's statements are, for the errors of [`check_study_shape`].
#[derive(Default)]
struct ShapeSpans {
    objective: Option<Span>,
    vary: Vec<Span>,
    samples: Vec<Span>,
    constraints: Vec<Span>,
    report: Vec<Span>,
}

/// What the rules of a study's shape look at: its method, whether it samples, which of its
/// variables are statistics, and where its statements are.
struct Shape<'a> {
    /// The study's name, where an error without a statement of its own is reported.
    sp: Span,
    stat_slots: Vec<usize>,
    sampled: bool,
    method: StudyMethod,
    spans: &'a ShapeSpans,
}

impl Shape<'_> {
    /// Whether an expression takes statistics, and whether it takes per-sample quantities.
    fn kinds(&self, e: &ir::Expr) -> (bool, bool) {
        let vars = e.vars();
        (
            vars.iter().any(|v| self.stat_slots.contains(v)),
            vars.iter().any(|v| !self.stat_slots.contains(v)),
        )
    }

    /// A structure error at a statement, or at the study where there is none.
    fn fail_at(&self, c: &mut Checker, at: Option<Span>, msg: String, help: &str) {
        let (span, label) = match at {
            Some(s) => (s, "here"),
            None => (self.sp, "in this study"),
        };
        c.error(
            Error::new(codes::STUDY_PLAN, msg, span)
                .label(label)
                .help(help.to_string()),
        );
    }

    /// A structure error at the study.
    fn fail(&self, c: &mut Checker, msg: String, help: &str) {
        self.fail_at(c, None, msg, help)
    }
}

/// The rules that tie a study's parts together (ARCHITECTURE.md, "Studies"): what its method
/// needs, and where statistics over the samples belong.
fn check_study_shape(c: &mut Checker, study: &mut Study, fs: &Flowsheet, spans: &ShapeSpans) {
    let sampled = !study.samples.is_empty();
    let method = study.method.unwrap_or(if study.objective.is_some() {
        StudyMethod::PatternSearch
    } else if sampled {
        StudyMethod::MonteCarlo
    } else {
        StudyMethod::OneAtATime
    });
    study.method = Some(method);
    let sh = Shape {
        sp: study.span,
        stat_slots: study.statistics.iter().map(|s| s.slot).collect(),
        sampled,
        method,
        spans,
    };
    if let Some((_, obj)) = &study.objective {
        check_optimisation(c, &sh, study, obj);
    } else {
        check_sweep(c, &sh, study);
    }
    check_statistics(c, &sh, study);
    check_set_once(c, &sh, study);
    check_spec_conflicts(c, study, fs);
}

/// A study with an objective: a method that optimises, decision variables, and an objective
/// that is a statistic exactly when the study samples.
fn check_optimisation(c: &mut Checker, sh: &Shape, study: &Study, obj: &ir::Expr) {
    let (method, sampled) = (sh.method, sh.sampled);
    let obj_at = sh.spans.objective;
    if !method.optimises() {
        sh.fail_at(
            c,
            obj_at,
            format!(
                "a study with an objective searches, but its method is `{}`",
                method.name()
            ),
            "write `method = pattern_search` or `method = cobyla`, or drop the objective to sweep",
        );
    }
    let (stats, plain) = sh.kinds(obj);
    if sampled && plain {
        sh.fail_at(
            c,
            obj_at,
            "with samples, the objective is a statistic over them".into(),
            "write `maximize mean(profit)`, `minimize std(profit)`, `maximize mean(profit) - 2 * std(profit)` or `maximize quantile(profit, 5 %)`",
        );
    }
    if !sampled && stats {
        sh.fail_at(
            c,
            obj_at,
            "the objective takes a statistic, but the study samples nothing".into(),
            "add `sample` lines, or optimise the quantity itself",
        );
    }
    if study.vary.is_empty() {
        sh.fail(
            c,
            "an optimisation needs decision variables".into(),
            "add `vary x within [lo, hi]`",
        );
    }
}

/// A study without an objective: a method that does not optimise, something varied, sampled
/// or set by cases, and levels for what it varies.
fn check_sweep(c: &mut Checker, sh: &Shape, study: &Study) {
    let (method, sampled) = (sh.method, sh.sampled);
    if method.optimises() {
        sh.fail(
            c,
            format!(
                "method `{}` optimises, but the study has no objective",
                method.name()
            ),
            "add `maximize ...` or `minimize ...`",
        );
    }
    if method == StudyMethod::MonteCarlo && !sampled {
        sh.fail(
            c,
            "a Monte-Carlo study samples something".into(),
            "add `sample x ~ normal(mean: ..., rsd: ...)`",
        );
    }
    if !sampled && study.vary.is_empty() && study.cases.is_empty() {
        sh.fail(
            c,
            "this study varies and samples nothing".into(),
            "add `vary x from a to b steps n`, `sample x ~ ...` or a `case`",
        );
    }
    for (k, v) in study.vary.iter().enumerate() {
        if matches!(v.range, ir::VaryKind::Within { .. }) {
            sh.fail_at(
                c,
                sh.spans.vary.get(k).copied(),
                "a sweep evaluates levels: `vary ... within [lo, hi]` gives none".into(),
                "write `vary x from lo to hi steps n` (n levels, both ends included)",
            );
            break;
        }
    }
}

/// Where statistics belong: constraints on statistics or per sample, not both; reports per
/// sample; sampling settings and statistics only with samples.
fn check_statistics(c: &mut Checker, sh: &Shape, study: &Study) {
    let sampled = sh.sampled;
    for (k, (lhs, rhs)) in study.constraints.iter().enumerate() {
        let (s1, p1) = sh.kinds(lhs);
        let (s2, p2) = sh.kinds(rhs);
        if (s1 || s2) && (p1 || p2) {
            sh.fail_at(
                c,
                sh.spans.constraints.get(k).copied(),
                "a constraint mixes a statistic with a per-sample quantity".into(),
                "a constraint holds in every sample (`vent.x_SO2 <= 100 ppm`) or on statistics (`prob(vent.x_SO2 > 100 ppm) <= 5 %`)",
            );
        }
    }
    for (k, r) in study.report.iter().enumerate() {
        if sh.kinds(r).0 {
            sh.fail_at(
                c,
                sh.spans.report.get(k).copied(),
                "a report lists per-sample quantities; their statistics are reported for each"
                    .into(),
                "report `profit`: the study gives its mean, standard deviation, quantiles and CVaR",
            );
        }
    }
    if !sampled && (study.runs.is_some() || study.seed.is_some() || study.latin_hypercube) {
        sh.fail(
            c,
            "`runs`, `seed` and `sampling` are about samples, but the study samples nothing".into(),
            "add `sample x ~ ...`, or drop the setting",
        );
    }
    let objective_stats = study.objective.as_ref().is_some_and(|(_, e)| sh.kinds(e).0);
    if !sampled && !study.statistics.is_empty() && !objective_stats {
        sh.fail(c, "a statistic needs samples".into(), "add `sample` lines");
    }
}

/// Each quantity is varied or sampled once.
fn check_set_once(c: &mut Checker, sh: &Shape, study: &Study) {
    let name_of = |q: &Quantity| match q {
        Quantity::Stream { stream, attribute } => format!("{}.{attribute}", stream.name),
        Quantity::Block { block, field, .. } => format!("{}.{field}", block.name),
        Quantity::Output { name, .. } | Quantity::Param { name, .. } => name.clone(),
    };
    let mut set: Vec<(&Quantity, Option<Span>)> = Vec::new();
    for (k, v) in study.vary.iter().enumerate() {
        set.push((&v.target, sh.spans.vary.get(k).copied()));
    }
    for (k, (q, _)) in study.samples.iter().enumerate() {
        set.push((q, sh.spans.samples.get(k).copied()));
    }
    for (i, (q, at)) in set.iter().enumerate() {
        if set[..i].iter().any(|(p, _)| p == q) {
            sh.fail_at(
                c,
                *at,
                format!("the study varies or samples `{}` twice", name_of(q)),
                "vary a quantity or sample it, once",
            );
        }
    }
}

/// A study may not set what a design spec adjusts.
fn check_spec_conflicts(c: &mut Checker, study: &Study, fs: &Flowsheet) {
    let sp = study.span;
    let case_values = study
        .cases
        .iter()
        .flat_map(|k| k.values.iter().map(|v| &v.0));
    for v in study
        .vary
        .iter()
        .map(|v| &v.target)
        .chain(study.samples.iter().map(|s| &s.0))
        .chain(case_values)
    {
        if let Some(spec) = fs.specs.iter().find(|s| s.vary == *v) {
            c.error(
                Error::new(
                    codes::SET_COMPUTED,
                    "the study sets a quantity that a design spec adjusts",
                    sp,
                )
                .label("in this study")
                .secondary(spec.span, "this spec varies it")
                .help("vary the spec's target instead, or drop the spec"),
            );
        }
    }
}

/// What a study's `sample` or `case` line sets: a parameter (the flowsheet's or the model's), a
/// feed attribute or a block parameter, with its dimension and whether it is an absolute
/// temperature.
fn study_target(
    c: &mut Checker,
    target: &Expr,
    names: &mut FlowNames,
    feeds: &[String],
) -> Option<(Quantity, Dim, bool)> {
    match &target.kind {
        ExprKind::Name(id) if names.params.iter().any(|p| p.0 == id.name) => {
            let (_, dm, absolute) = names.params.iter().find(|p| p.0 == id.name).cloned()?;
            Some((Quantity::param(id.name.clone()), dm, absolute))
        }
        ExprKind::Name(id) if c.is_param(&id.name) => {
            let mut sc = Scope::default();
            let n = c.eval_num(target, &mut sc)?;
            Some((Quantity::param(id.name.clone()), n.dim, n.absolute))
        }
        ExprKind::Name(id) if c.global_kind(&id.name).as_deref() == Some("a constant") => {
            c.error(
                Error::new(
                    codes::SET_COMPUTED,
                    format!(
                        "`{}` is a constant, which is folded where it is used; a study cannot change it",
                        id.name
                    ),
                    id.span,
                )
                .label("a constant")
                .help(format!("declare it `param {} = ...` to sample it", id.name)),
            );
            None
        }
        _ => settable(c, target, names, feeds),
    }
}

/// An expression of a study: flowsheet quantities, the flowsheet's named outputs, constants.
fn study_expr(c: &mut Checker, e: &Expr, names: &mut FlowNames, fs: &Flowsheet) -> Option<Sym> {
    // Named outputs of the flowsheet are plain names here.
    let outputs: Vec<String> = fs.outputs.iter().map(|o| o.0.clone()).collect();
    let mut vars = Vec::new();
    for o in &outputs {
        let id = names.slot(Quantity::output(o.clone()));
        vars.push(crate::check::eval::LocalVar {
            name: o.clone(),
            ty: Ty::scalar(output_dim(c, fs, o), false),
            span: fs.span,
            id,
            shape: vec![],
        });
    }
    let mut sc = Scope {
        vars,
        fields: Some(names),
        context: ScopeKind::Study,
        ..Default::default()
    };
    let v = c.eval(e, &mut sc)?;
    c.lift(v, e.span)
}

/// `vary q within [lo, hi]` or `vary q from a to b steps n`: a settable quantity and its range
/// in the quantity's unit.
fn study_vary(
    c: &mut Checker,
    target: &Expr,
    range: &VaryRange,
    names: &mut FlowNames,
    feeds: &[String],
) -> Option<StudyVar> {
    let (q, vd, vabs) = settable(c, target, names, feeds)?;
    let r = match range {
        VaryRange::Within(lo, hi) => {
            let (l, h) = (
                c.scalar_of(lo, "the lower limit", &vd, vabs),
                c.scalar_of(hi, "the upper limit", &vd, vabs),
            );
            match (l, h) {
                (Some(l), Some(h)) if l < h => Some(VaryKind::Within { lo: l, hi: h }),
                (Some(_), Some(_)) => {
                    c.error(
                        Error::new(
                            codes::NOT_INCREASING,
                            "the limits must be increasing",
                            lo.span.to(hi.span),
                        )
                        .label("empty interval"),
                    );
                    None
                }
                _ => None,
            }
        }
        VaryRange::FromTo { from, to, steps } => {
            let f = c.scalar_of(from, "the start", &vd, vabs);
            let t = c.scalar_of(to, "the end", &vd, vabs);
            let n = match steps {
                Some(e) => c.count_of(e, "the number of steps", 2),
                None => Some(7),
            };
            match (f, t, n) {
                (Some(f), Some(t), Some(_)) if f == t => {
                    c.error(
                        Error::new(
                            codes::NOT_INCREASING,
                            "the start and the end are the same",
                            from.span.to(to.span),
                        )
                        .label("no range"),
                    );
                    None
                }
                (Some(f), Some(t), Some(n)) => Some(VaryKind::Steps {
                    from: f,
                    to: t,
                    steps: n,
                }),
                _ => None,
            }
        }
    };
    let first = match range {
        VaryRange::Within(lo, _) => lo,
        VaryRange::FromTo { from, .. } => from,
    };
    let (last, values) = match (range, &r) {
        (VaryRange::Within(_, hi), Some(VaryKind::Within { lo, hi: h })) => (hi, [*lo, *h]),
        (VaryRange::FromTo { to, .. }, Some(VaryKind::Steps { from, to: t, .. })) => {
            (to, [*from, *t])
        }
        _ => (first, [0.0, 0.0]),
    };
    if r.is_some() {
        if let Some((ok, rule)) = physical(&q, vabs) {
            if let Some((end, _)) = [(first, values[0]), (last, values[1])]
                .into_iter()
                .find(|(_, v)| !ok(*v))
            {
                c.error(
                    Error::new(
                        codes::VALUE,
                        format!("the range reaches a value that is not physical: {rule}"),
                        end.span,
                    )
                    .label("not physical"),
                );
                return None;
            }
        }
    }
    let unit = display_unit(c, first);
    r.map(|range| StudyVar {
        target: q,
        range,
        unit,
    })
}

/// A test of a value and the rule it applies, in words.
type Physical = (fn(f64) -> bool, &'static str);

/// The values a varied quantity can physically take, with the rule in words: flows not
/// negative, fractions in [0, 1], temperatures (absolute) and pressures above zero.
fn physical(q: &Quantity, absolute: bool) -> Option<Physical> {
    match q {
        Quantity::Stream { attribute, .. } => match attribute {
            StreamAttr::T => Some((|v| v > 0.0, "an absolute temperature must be above 0 K")),
            StreamAttr::P => Some((|v| v > 0.0, "a pressure must be above 0 Pa")),
            StreamAttr::MassFlow | StreamAttr::MolarFlow | StreamAttr::ComponentFlow(_) => {
                Some((|v| v >= 0.0, "a flow cannot be negative"))
            }
            StreamAttr::MoleFraction(_) | StreamAttr::MassFraction(_) => {
                Some((|v| (0.0..=1.0).contains(&v), "a fraction lies in [0, 1]"))
            }
            StreamAttr::VaporFraction | StreamAttr::EnthalpyFlow | StreamAttr::Power => None,
        },
        // An absolute temperature of a block (`T_out`) or a parameter.
        Quantity::Block { .. } | Quantity::Param { .. } | Quantity::Output { .. } if absolute => {
            Some((|v| v > 0.0, "an absolute temperature must be above 0 K"))
        }
        Quantity::Block { .. } | Quantity::Param { .. } | Quantity::Output { .. } => None,
    }
}

/// The unit a number is written in (`20536 kg/h`), to show results in.
pub(super) fn display_unit(c: &mut Checker, e: &Expr) -> Option<ir::DisplayUnit> {
    let ExprKind::Number { unit: Some(u), .. } = &e.kind else {
        return None;
    };
    let si = c.resolve_unit(u)?;
    Some(ir::DisplayUnit {
        unit: u.to_string(),
        scale: si.scale,
        // Shown values v give SI = v scale + offset (the unit's own offset is added before
        // its scale).
        offset: si.offset * si.scale,
    })
}

/// A study's settings: `runs`, `seed` and `method`.
fn study_setting(c: &mut Checker, target: &Expr, value: &Expr, study: &mut Study) {
    let ExprKind::Name(id) = &target.kind else {
        c.error(
            Error::new(
                codes::STRUCTURE,
                "expected `runs`, `seed` or `method`",
                target.span,
            )
            .label("cannot assign to this"),
        );
        return;
    };
    match id.name.as_str() {
        "runs" => study.runs = c.count_of(value, "`runs`", 1),
        "tolerance" => {
            if let Some(t) = c.scalar_of(value, "`tolerance`", &Dim::NONE, false) {
                if t > 0.0 && t < 1.0 {
                    study.tolerance = Some(t);
                } else {
                    c.error(
                        Error::new(
                            codes::VALUE,
                            "`tolerance` is a fraction of each input's range, between 0 and 1",
                            value.span,
                        )
                        .label(format!("{t}")),
                    );
                }
            }
        }
        "start" => {
            let found = match &value.kind {
                ExprKind::Name(n) => study.cases.iter().position(|k| k.name == n.name),
                _ => None,
            };
            match found {
                Some(k) => study.start = Some(k),
                None => {
                    let names: Vec<&str> = study.cases.iter().map(|k| k.name.as_str()).collect();
                    c.error(
                        Error::new(
                            codes::UNDEFINED,
                            "`start` names a case declared above it",
                            value.span,
                        )
                        .label("no such case")
                        .help(if names.is_empty() {
                            "declare `case NAME { input = value }` first".to_string()
                        } else {
                            format!("the cases are {}", names.join(", "))
                        }),
                    );
                }
            }
        }
        "sampling" => {
            let m = match &value.kind {
                ExprKind::Name(m) => Some(m.name.clone()),
                _ => c.string_of(value, "`sampling`"),
            };
            match m.as_deref() {
                Some("random") => study.latin_hypercube = false,
                Some("latin_hypercube") => study.latin_hypercube = true,
                Some(other) => {
                    c.error(
                        Error::new(
                            codes::UNKNOWN_OPTION,
                            format!("unknown sampling `{other}`"),
                            value.span,
                        )
                        .label("expected `random` or `latin_hypercube`"),
                    );
                }
                None => {}
            }
        }
        "seed" => study.seed = c.count_of(value, "`seed`", 0).map(|s| s as u64),
        "method" => {
            let m = match &value.kind {
                ExprKind::Name(m) => Some(m.name.clone()),
                _ => c.string_of(value, "`method`"),
            };
            match m.as_deref() {
                Some(name) if StudyMethod::from_name(name).is_some() => {
                    study.method = StudyMethod::from_name(name)
                }
                Some(other) => {
                    c.error(
                        Error::new(
                            codes::UNKNOWN_OPTION,
                            format!("unknown study method `{other}`"),
                            value.span,
                        )
                        .label(format!(
                            "expected one of {}",
                            StudyMethod::ALL
                                .map(|m| format!("`{}`", m.name()))
                                .join(", ")
                        ))
                        .help_opt(
                            crate::base::suggest::closest(
                                other,
                                StudyMethod::ALL.map(|m| m.name()),
                            )
                            .map(|s| format!("did you mean `{s}`?")),
                        ),
                    );
                }
                None => {}
            }
        }
        other => {
            let hint = crate::base::suggest::closest(
                other,
                ["runs", "seed", "method", "sampling", "start"],
            )
            .map(|s| format!("did you mean `{s}`?"));
            c.error(
                Error::new(
                    codes::UNKNOWN_SETTING,
                    format!("a study has no setting `{other}`"),
                    id.span,
                )
                .label("unknown setting")
                .help_opt(hint),
            );
        }
    }
}
