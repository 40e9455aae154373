//! The lowering of a checked problem: its stages, columns, decision rules, rows and objective.

use super::eval::{broadcast, ix, Aff, Lowerer};
use super::*;

/// The most solver variables a problem's decision rules may take (about 2 GB with their
/// names and rows).
pub(super) const MAX_PROGRAM_VARIABLES: usize = 10_000_000;

/// Every combination of the loops' values, as binder environments.
fn loops_product(loops: &[crate::ir::Loop]) -> Vec<BTreeMap<usize, i64>> {
    let mut out = vec![BTreeMap::new()];
    for l in loops {
        let mut next = Vec::new();
        for env in &out {
            for t in l.lo..=l.hi {
                let mut e = env.clone();
                e.insert(l.binder, t);
                next.push(e);
            }
        }
        out = next;
    }
    out
}

/// An error of `kind` at `span`.
fn err(kind: LowerErrorKind, span: Span) -> LowerError {
    LowerError { kind, span }
}

/// An expression outside what the lowering accepts, as an error at `site`.
fn at(site: Site, span: Span) -> impl Fn(NotAffine) -> LowerError {
    move |reason: NotAffine| LowerError {
        kind: LowerErrorKind::Expression {
            site: site.clone(),
            reason,
        },
        span,
    }
}

/// Lowers a checked problem to the robust IR.
pub fn lower_problem(model: &Model, p: &Problem) -> Result<ProblemProgram, LowerError> {
    let mut prog = RobustProgram::default();
    let mut lw = Lowerer {
        problem: p,
        hn: BTreeMap::new(),
        unc: BTreeMap::new(),
        adj: BTreeMap::new(),
        rules: vec![],
    };
    let stage_scale = declare_stages(model, p, &mut prog, &mut lw)?;
    let (here_and_now, slope_names) = declare_columns(p, &mut prog, &mut lw)?;
    let rules = decision_rules(p, &lw, &slope_names);
    lower_constraints(p, &lw, &mut prog)?;
    let (kind, minimize) = p
        .objective
        .as_ref()
        .map_or((ObjectiveKind::Nominal, true), |o| {
            (o.kind, o.sense == crate::base::Sense::Minimize)
        });
    if let Some(o) = &p.objective {
        lower_objective(o, &lw, &mut prog)?;
    }
    prog.linear = prog.linear.clone().compact();
    Ok(ProblemProgram {
        name: p.name.clone(),
        program: prog,
        here_and_now,
        rules,
        stage_scale,
        objective_unit: p
            .objective
            .as_ref()
            .map(|o| o.unit.clone())
            .filter(|u| u != "1")
            .unwrap_or_default(),
        kind,
        minimize,
        shown: p
            .vars
            .iter()
            .map(|v| (v.shown.clone(), v.shape.clone()))
            .collect(),
        names: p.vars.iter().map(|v| v.name.clone()).collect(),
    })
}

/// Declares the stages: one per uncertain variable, or one per element when declared over an
/// index; returns the exact power-of-two scale of each stage.
fn declare_stages(
    model: &Model,
    p: &Problem,
    prog: &mut RobustProgram,
    lw: &mut Lowerer,
) -> Result<Vec<f64>, LowerError> {
    let mut stage_scale: Vec<f64> = Vec::new();
    for (vi, v) in p
        .vars
        .iter()
        .enumerate()
        .filter(|(_, v)| v.role == VarRole::Uncertain)
    {
        let set = v.set.as_ref().map(|id| &model[*id]).ok_or_else(|| {
            err(
                LowerErrorKind::MissingSet {
                    var: v.name.clone(),
                },
                v.span,
            )
        })?;
        let ss = stage_set(&set.set).map_err(at(Site::Declaration, v.span))?;
        let mut coords = Vec::new();
        if v.over.iter().any(Option::is_some) {
            // A stage per value of the binder indices, over the indices declared by size.
            let mut stage_of: BTreeMap<Vec<usize>, (usize, usize)> = BTreeMap::new();
            for e in 0..v.size {
                let m = v.multi_index(e);
                let key: Vec<usize> = m
                    .iter()
                    .zip(&v.over)
                    .map(|(i, o)| if o.is_some() { *i } else { 0 })
                    .collect();
                let entry = stage_of.entry(key.clone()).or_insert_with(|| {
                    let shown: Vec<String> = key
                        .iter()
                        .map(|i| if *i == 0 { ":".into() } else { i.to_string() })
                        .collect();
                    prog.stages.push(Stage {
                        name: format!("{}[{}]", v.name, shown.join(",")),
                        set: ss.clone(),
                    });
                    stage_scale.push(exact_power_of_two(v.shown.scale));
                    (prog.stages.len() - 1, 0)
                });
                coords.push(*entry);
                entry.1 += 1;
            }
        } else {
            let s = prog.stages.len();
            prog.stages.push(Stage {
                name: v.name.clone(),
                set: ss,
            });
            stage_scale.push(exact_power_of_two(v.shown.scale));
            coords.extend((0..v.size).map(|k| (s, k)));
        }
        lw.unc.insert(vi, coords);
    }
    Ok(stage_scale)
}

/// The columns of each problem variable, by element.
type Columns = Vec<(usize, Vec<usize>)>;

/// Declares the columns of here-and-now variables and the intercept and slope columns of the
/// decision rules; returns the here-and-now columns by variable and, for each rule, the
/// names of the parameter elements its slopes are on.
fn declare_columns(
    p: &Problem,
    prog: &mut RobustProgram,
    lw: &mut Lowerer,
) -> Result<(Columns, Vec<Vec<String>>), LowerError> {
    let mut here_and_now = Vec::new();
    let mut slope_names = Vec::new();
    for (vi, v) in p.vars.iter().enumerate() {
        match v.role {
            VarRole::HereAndNow => {
                let cols: Vec<usize> = (0..v.size)
                    .map(|e| prog.add_var(v.element_name(e)))
                    .collect();
                here_and_now.push((vi, cols.clone()));
                lw.hn.insert(vi, cols);
            }
            VarRole::Adjustable => {
                let mut ids = Vec::new();
                for e in 0..v.size {
                    let elem = v.element_name(e);
                    let intercept = prog.add_var(format!("{elem} intercept"));
                    let mut env = BTreeMap::new();
                    for (l, i) in v.over.iter().zip(v.multi_index(e)) {
                        if let Some(l) = l {
                            env.insert(l.binder, i as i64);
                        }
                    }
                    let (slopes, names) = rule_slopes(p, v, &elem, &env, prog, lw)?;
                    ids.push(lw.rules.len());
                    lw.rules.push((intercept, slopes));
                    slope_names.push(names);
                }
                lw.adj.insert(vi, ids);
            }
            VarRole::Uncertain => {}
        }
    }
    Ok((here_and_now, slope_names))
}

/// The slope columns of the rule of element `elem` of adjustable `v` (its loop binders at
/// `env`), by (stage, coordinate), with the names of the parameter elements they are on.
#[allow(clippy::type_complexity)]
fn rule_slopes(
    p: &Problem,
    v: &crate::ir::ProblemVar,
    elem: &str,
    env: &BTreeMap<usize, i64>,
    prog: &mut RobustProgram,
    lw: &Lowerer,
) -> Result<(Vec<((usize, usize), usize)>, Vec<String>), LowerError> {
    let mut slopes = Vec::new();
    let mut names = Vec::new();
    let mut taken = std::collections::BTreeSet::new();
    for sl in &v.depends_on {
        let dv = sl.var.index;
        let dvar = p.vars.get(dv).ok_or_else(|| {
            err(
                LowerErrorKind::UnknownParameter {
                    name: sl.var.to_string(),
                },
                v.span,
            )
        })?;
        let mut ranges = Vec::new();
        for (lo, hi) in &sl.ranges {
            ranges.push((
                ix(lo, env).map_err(at(Site::Declaration, v.span))?,
                ix(hi, env).map_err(at(Site::Declaration, v.span))?,
            ));
        }
        // Every element of the block, row-major.
        let mut picks: Vec<Vec<i64>> = vec![vec![]];
        for &(lo, hi) in &ranges {
            picks = picks
                .into_iter()
                .flat_map(|p| {
                    (lo..=hi).map(move |k| {
                        let mut q = p.clone();
                        q.push(k);
                        q
                    })
                })
                .collect();
        }
        for pick in picks {
            let Some(at) = dvar.position(&pick) else {
                let shown: Vec<String> = pick.iter().map(ToString::to_string).collect();
                return Err(err(
                    LowerErrorKind::OutsideParameter {
                        name: dvar.name.clone(),
                        index: shown.join(","),
                    },
                    v.span,
                ));
            };
            let coord = lw
                .unc
                .get(&dv)
                .and_then(|c| c.get(at).copied())
                .ok_or_else(|| {
                    err(
                        LowerErrorKind::NotUncertain {
                            name: dvar.name.clone(),
                        },
                        v.span,
                    )
                })?;
            // Blocks may overlap (`d[1..2, 1..t-1], d[i, 1..t-1]`): one slope per parameter
            // element.
            if !taken.insert(coord) {
                continue;
            }
            if prog.vars.len() >= MAX_PROGRAM_VARIABLES {
                return Err(err(
                    LowerErrorKind::TooManyCoefficients {
                        var: v.name.clone(),
                    },
                    v.span,
                ));
            }
            let on = dvar.element_name(at);
            let col = prog.add_var(format!("{elem} slope on {on}"));
            slopes.push((coord, col));
            names.push(on);
        }
    }
    Ok((slopes, names))
}

/// The decision rules of the adjustable variables, element by element.
fn decision_rules(p: &Problem, lw: &Lowerer, slope_names: &[Vec<String>]) -> Vec<DecisionRule> {
    // The parameter of each (stage, coordinate).
    let coord_var: BTreeMap<(usize, usize), usize> = lw
        .unc
        .iter()
        .flat_map(|(vi, coords)| coords.iter().map(move |c| (*c, *vi)))
        .collect();
    p.vars
        .iter()
        .enumerate()
        .filter(|(_, v)| v.role == VarRole::Adjustable)
        .flat_map(|(vi, v)| {
            lw.adj[&vi]
                .iter()
                .enumerate()
                .map(|(e, r)| {
                    let (ic, sl) = &lw.rules[*r];
                    DecisionRule {
                        variable: v.name.clone(),
                        var: vi,
                        element: e + 1,
                        index: v.multi_index(e),
                        intercept_col: *ic,
                        slope_cols: sl
                            .iter()
                            .zip(&slope_names[*r])
                            .map(|((_, c), name)| (name.clone(), *c))
                            .collect(),
                        slope_vars: sl
                            .iter()
                            .map(|(coord, _)| coord_var.get(coord).copied().unwrap_or(0))
                            .collect(),
                    }
                })
                .collect::<Vec<_>>()
        })
        .collect()
}

/// An affine value's nominal part and its stage coefficients, compacted.
fn finish(a: Aff) -> (Lin, Vec<(usize, Vec<Lin>)>) {
    (
        a.a0.compact(),
        a.stages
            .into_iter()
            .map(|(s, v)| (s, v.into_iter().map(Lin::compact).collect()))
            .collect(),
    )
}

/// The rows of every constraint, one per loop instance and element.
fn lower_constraints(
    p: &Problem,
    lw: &Lowerer,
    prog: &mut RobustProgram,
) -> Result<(), LowerError> {
    for c in &p.constraints {
        for mut env in loops_product(&c.loops) {
            let l = lw
                .eval(&c.lhs, &mut env)
                .map_err(at(Site::Constraint(c.label.clone()), c.span))?;
            let r = lw
                .eval(&c.rhs, &mut env)
                .map_err(at(Site::Constraint(c.label.clone()), c.span))?;
            let diff = broadcast(&l, &r, |x, y| {
                let mut d = x.clone();
                d.add_scaled(y, -1.0);
                Ok(d)
            })
            .map_err(at(Site::Declaration, c.span))?;
            let binders: Vec<(String, i64)> = c
                .loops
                .iter()
                .map(|lp| (lp.name.clone(), env[&lp.binder]))
                .collect();
            let elements = diff.rows * diff.cols > 1;
            for (k, d) in diff.data.into_iter().enumerate() {
                let (a0, stages) = finish(d);
                let element = elements.then_some(k + 1);
                let place = if binders.is_empty() && element.is_none() {
                    Place::Whole
                } else {
                    Place::Instance {
                        at: binders.clone(),
                        element,
                    }
                };
                let kind = if c.rel == Relation::Eq {
                    RowKind::Eq
                } else {
                    RowKind::Le
                };
                prog.rows.push(RobustRow {
                    a0,
                    stages,
                    kind,
                    origin: RowOrigin::new(format!("`{}`", c.label), place),
                });
            }
        }
    }
    Ok(())
}

/// The objective: a worst case by its epigraph row, a nominal or expected one by its squared
/// terms and affine rest.
fn lower_objective(
    o: &crate::ir::Objective,
    lw: &Lowerer,
    prog: &mut RobustProgram,
) -> Result<(), LowerError> {
    let sign = if o.sense == crate::base::Sense::Minimize {
        1.0
    } else {
        -1.0
    };
    match o.kind {
        ObjectiveKind::WorstCase => {
            let v = lw
                .eval(&o.expr, &mut BTreeMap::new())
                .map_err(at(Site::Objective, o.span))?;
            let tau = prog.add_var("worst-case objective");
            let (mut a0, stages) =
                finish(v.data.into_iter().next().unwrap_or_default().scaled(sign));
            a0.add_scaled(&Lin::var(tau), -1.0);
            prog.rows.push(RobustRow {
                a0,
                stages,
                kind: RowKind::Le,
                origin: RowOrigin::new("the worst-case objective", Place::Whole),
            });
            // tau bounds sign * objective over the set; the program minimises it (the
            // solution negates it back for a maximisation).
            prog.linear = Lin::var(tau);
            Ok(())
        }
        ObjectiveKind::Nominal | ObjectiveKind::Expected => nominal_objective(o, sign, lw, prog),
    }
}

/// A nominal or expected objective: split into squared terms and an affine rest, evaluated
/// at the set centres (with the variance of a box's parameters for `expected`).
fn nominal_objective(
    o: &crate::ir::Objective,
    sign: f64,
    lw: &Lowerer,
    prog: &mut RobustProgram,
) -> Result<(), LowerError> {
    let mut terms = Vec::new();
    split_terms(&o.expr, 1.0, &mut terms);
    for (k, t) in terms {
        let (base, squared) = match t {
            Expr::Pow { base, exp } if *exp == 2.0 => (&**base, true),
            other @ Expr::Const { .. }
            | other @ Expr::Var { .. }
            | other @ Expr::Elem { .. }
            | other @ Expr::ConstElem { .. }
            | other @ Expr::Binder { .. }
            | other @ Expr::Neg { .. }
            | other @ Expr::Add { .. }
            | other @ Expr::Sub { .. }
            | other @ Expr::Mul { .. }
            | other @ Expr::Div { .. }
            | other @ Expr::ElemMul { .. }
            | other @ Expr::ElemDiv { .. }
            | other @ Expr::Pow { .. }
            | other @ Expr::Call { .. }
            | other @ Expr::Sum { .. } => (other, false),
        };
        let v = lw
            .eval(base, &mut BTreeMap::new())
            .map_err(at(Site::Objective, o.span))?;
        let a = v.data.into_iter().next().unwrap_or_default();
        let mut nominal = a.a0.clone();
        for (s, coefs) in &a.stages {
            let c = centre(&prog.stages[*s].set).ok_or_else(|| {
                err(
                    LowerErrorKind::NoCentre {
                        stage: prog.stages[*s].name.clone(),
                    },
                    o.span,
                )
            })?;
            for (ck, l) in c.iter().zip(coefs) {
                nominal.add_scaled(l, *ck);
            }
        }
        if squared {
            if sign * k < 0.0 {
                return Err(err(LowerErrorKind::MaximisedSquare, o.span));
            }
            prog.squares.push((sign * k, nominal));
            if o.kind == ObjectiveKind::Expected {
                for (s, coefs) in &a.stages {
                    let var = variance(&prog.stages[*s].set).ok_or_else(|| {
                        err(
                            LowerErrorKind::NotBoxForExpected {
                                stage: prog.stages[*s].name.clone(),
                            },
                            o.span,
                        )
                    })?;
                    for (vk, l) in var.iter().zip(coefs) {
                        prog.squares.push((sign * k * vk, l.clone()));
                    }
                }
            }
        } else {
            prog.linear.add_scaled(&nominal, sign * k);
        }
    }
    Ok(())
}

/// Splits a sum into (coefficient, term), pulling out constant factors of squares.
fn split_terms<'e>(e: &'e Expr, k: f64, out: &mut Vec<(f64, &'e Expr)>) {
    match e {
        Expr::Add { lhs, rhs } => {
            split_terms(lhs, k, out);
            split_terms(rhs, k, out);
        }
        Expr::Sub { lhs, rhs } => {
            split_terms(lhs, k, out);
            split_terms(rhs, -k, out);
        }
        Expr::Neg { arg } => split_terms(arg, -k, out),
        Expr::Mul { lhs, rhs }
            if matches!(&**lhs, Expr::Const { value } if value.is_scalar())
                && matches!(&**rhs, Expr::Pow { .. }) =>
        {
            if let Expr::Const { value } = &**lhs {
                split_terms(rhs, k * value.data[0], out);
            }
        }
        other @ Expr::Const { .. }
        | other @ Expr::Var { .. }
        | other @ Expr::Elem { .. }
        | other @ Expr::ConstElem { .. }
        | other @ Expr::Binder { .. }
        | other @ Expr::Mul { .. }
        | other @ Expr::Div { .. }
        | other @ Expr::ElemMul { .. }
        | other @ Expr::ElemDiv { .. }
        | other @ Expr::Pow { .. }
        | other @ Expr::Call { .. }
        | other @ Expr::Sum { .. } => out.push((k, other)),
    }
}
