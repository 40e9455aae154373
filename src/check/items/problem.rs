//! General robust problems: here-and-now (`var`), adjustable (`adjustable ... depends on ...`) and
//! uncertain (`uncertain ... in set`) variables, constraints, and an objective.

use crate::check::eval::{index_range, LocalVar, Scope, ScopeKind, Ty, Val};
use crate::check::value::Value;
use crate::check::Checker;
use crate::error::{codes, Error};
use crate::ir::{self, IndexExpr, Loop, Problem, ProblemVar, Relation, Slice, VarRole};
use crate::syntax::ast::{
    Binder, CmpOp, Decl, DeclBody, DeclKind, Declarator, DeclareKind, Depends, Dim as AstDim, Expr,
    ExprKind, Ident, ObjectiveKind, Sense, Span, Stmt, StmtKind,
};
use crate::units::Dim;

/// The most indices a problem variable takes.
const MAX_RANK: usize = 4;
/// The most elements a problem variable holds.
const MAX_ELEMENTS: usize = 10_000_000;

struct VarDecl<'d> {
    var: ProblemVar,
    ty: Ty,
    decl: &'d Declarator,
}

/// The declared variable (kept in scope even when its declaration has errors, so that its uses
/// report nothing more) and whether the declaration was free of errors.
fn declare<'d>(c: &mut Checker, kind: DeclareKind, d: &'d Declarator) -> VarDecl<'d> {
    let role = match kind {
        DeclareKind::Var => VarRole::HereAndNow,
        DeclareKind::Adjustable => VarRole::Adjustable,
        _ => VarRole::Uncertain,
    };
    if d.dims.len() > MAX_RANK {
        c.error(
            Error::new(
                codes::INDEX_COUNT,
                format!("a problem variable takes at most {MAX_RANK} indices"),
                d.span,
            )
            .label(format!("{} indices given", d.dims.len())),
        );
    }
    let (over, shape) = declared_dims(c, d);
    let size = element_count(c, d, &shape);
    let (dim, absolute, unit, shown) = declared_unit(c, d);
    check_clauses(c, kind, &role, d);
    let set = match (&role, &d.domain) {
        (VarRole::Uncertain, Some(dom)) => uncertainty_set(c, d, dom, dim, &shape, &over, size),
        _ => None,
    };
    // A matrix variable is a matrix where it is used whole; a vector a column.
    let (rows, cols) = match shape.as_slice() {
        [r, c] => (*r, *c),
        _ => (size.max(1), 1),
    };
    let ty = Ty {
        rows: rows.max(1),
        cols: cols.max(1),
        dim,
        absolute,
    };
    VarDecl {
        var: ProblemVar {
            name: d.name.name.clone(),
            role,
            size: size.max(1),
            shape,
            unit,
            shown,
            over,
            depends_on: vec![],
            set,
            span: d.name.span,
        },
        ty,
        decl: d,
    }
}

/// The loops and the extents of a variable's indices: a size gives no loop, a binder
/// `t in 1..T` a loop over its range; an extent that failed is 0.
fn declared_dims(c: &mut Checker, d: &Declarator) -> (Vec<Option<Loop>>, Vec<usize>) {
    let mut over = Vec::new();
    let mut shape = Vec::new();
    for dim in &d.dims {
        match dim {
            AstDim::Size(e) => {
                shape.push(
                    c.count_of(e, &format!("the size of `{}`", d.name.name), 1)
                        .unwrap_or(0),
                );
                over.push(None);
            }
            AstDim::Binder(b) => {
                let l = binder_dim(c, b, &over);
                shape.push(l.as_ref().map_or(0, |l| l.hi as usize));
                over.push(l);
            }
        }
    }
    (over, shape)
}

/// The loop of one binder index `t in 1..T` of a variable, given the loops of the indices
/// before it; `None` if its range failed or does not start at 1.
fn binder_dim(c: &mut Checker, b: &Binder, before: &[Option<Loop>]) -> Option<Loop> {
    match c.eval_range(&b.domain, &mut Scope::default()) {
        Some((lo, hi)) if lo == 1 && hi >= 1 => {
            if before
                .iter()
                .flatten()
                .any(|l: &Loop| l.name == b.name.name)
            {
                c.error(
                    Error::new(
                        codes::BOUND_TWICE,
                        format!("the index `{}` is bound twice", b.name.name),
                        b.name.span,
                    )
                    .label("bound again"),
                );
            }
            Some(Loop {
                binder: c.next_binder(),
                name: b.name.name.clone(),
                lo,
                hi,
            })
        }
        Some((lo, hi)) => {
            c.error(if lo == 1 {
                Error::new(
                    codes::INDEX_DECLARATION,
                    format!("the index range {lo}..{hi} is empty"),
                    b.domain.span,
                )
                .label("no elements")
            } else {
                Error::new(
                    codes::INDEX_DECLARATION,
                    format!("a variable's index range must start at 1, found {lo}..{hi}"),
                    b.domain.span,
                )
                .label("indices start at 1")
            });
            None
        }
        None => None,
    }
}

/// The number of elements of a variable of the given extents; 0, reported, if there are more
/// than `MAX_ELEMENTS`.
fn element_count(c: &mut Checker, d: &Declarator, shape: &[usize]) -> usize {
    let total = shape
        .iter()
        .try_fold(1usize, |acc, &n| acc.checked_mul(n))
        .filter(|&n| n <= MAX_ELEMENTS);
    match total {
        Some(n) => n,
        None => {
            c.error(
                Error::new(
                    codes::SIZE_LIMIT,
                    format!("`{}` has more than {MAX_ELEMENTS} elements", d.name.name),
                    d.span,
                )
                .label("too large"),
            );
            0
        }
    }
}

/// A variable's dimension, whether it is absolute, its SI unit and how it is shown; without a
/// unit (or with one that failed) a plain number.
fn declared_unit(c: &mut Checker, d: &Declarator) -> (Dim, bool, String, ir::Shown) {
    match &d.unit {
        None => (Dim::NONE, false, "1".to_string(), ir::Shown::default()),
        Some(u) => match c.resolve_unit(u) {
            Some(si) => (
                si.dim,
                si.absolute,
                si.dim.si(),
                ir::Shown {
                    unit: u.to_string(),
                    scale: si.scale,
                    offset: if si.absolute {
                        si.offset * si.scale
                    } else {
                        0.0
                    },
                },
            ),
            None => (Dim::NONE, false, "1".into(), ir::Shown::default()),
        },
    }
}

/// The clauses a variable's role allows: no value; `depends on` exactly for adjustable
/// variables, `in set` exactly for uncertain ones.
fn check_clauses(c: &mut Checker, kind: DeclareKind, role: &VarRole, d: &Declarator) {
    if let Some(v) = &d.value {
        c.error(
            Error::new(
                codes::HAS_NO_VALUE,
                "a problem variable has no value",
                v.span,
            )
            .label("not allowed here")
            .help("fix a value with an equality constraint, or use a `const`"),
        );
    }
    match (role, &d.depends, &d.domain) {
        (VarRole::Adjustable, None, _) => {
            c.error(
                Error::new(codes::MISSING_QUALIFIER, format!("adjustable `{}` does not say what it depends on", d.name.name), d.name.span)
                    .label("missing `depends on ...`")
                    .help("write its information set, e.g. `depends on d[1..t-1]`, or `depends on nothing`"),
            );
        }
        (VarRole::HereAndNow | VarRole::Uncertain, Some(dep), _) => {
            let sp = match dep {
                Depends::Nothing(s) => *s,
                Depends::On(es) => es.first().map_or(d.span, |e| e.span),
            };
            c.error(
                Error::new(
                    codes::QUALIFIER,
                    format!(
                        "only adjustable variables have `depends on`, not `{}`",
                        kind.word()
                    ),
                    sp,
                )
                .label("not allowed here"),
            );
        }
        (VarRole::Uncertain, _, None) => {
            c.error(
                Error::new(
                    codes::MISSING_QUALIFIER,
                    format!("uncertain `{}` has no uncertainty set", d.name.name),
                    d.name.span,
                )
                .label("missing `in set`"),
            );
        }
        (VarRole::HereAndNow | VarRole::Adjustable, _, Some(dom)) => {
            c.error(
                Error::new(
                    codes::QUALIFIER,
                    "only uncertain parameters belong to a set",
                    dom.span,
                )
                .label("not allowed here")
                .help("bound decision variables with constraints"),
            );
        }
        _ => {}
    }
}

/// The set `in dom` of an uncertain variable, checked against the variable's dimension, extents,
/// loops and element count (per stage when it has binder indices); `None` if it names no checked set.
fn uncertainty_set(
    c: &mut Checker,
    d: &Declarator,
    dom: &Expr,
    dim: Dim,
    shape: &[usize],
    over: &[Option<Loop>],
    size: usize,
) -> Option<ir::Id<ir::UncertaintySet>> {
    let name = c.expect_ref(dom, DeclKind::Uncertainty)?;
    if let Some(s) = c.model.uncertainty_sets.iter().find(|s| s.name == name) {
        let per_stage = over.iter().any(Option::is_some);
        // Per stage: the product of the indices declared by their sizes.
        let want: usize = shape
            .iter()
            .zip(over)
            .filter(|(_, o)| o.is_none())
            .map(|(n, _)| *n)
            .product();
        if matches!(s.set, ir::SetKind::BoundedFactor(_)) {
            c.error(
                Error::new(
                    codes::SET_KIND,
                    "a bounded-factor set belongs to an `aro_mpc` controller",
                    dom.span,
                )
                .label("not a set over a parameter vector")
                .help("use `box`, `budget`, `ellipsoid`, `polyhedron` or `intersect`"),
            );
        } else if s.quantity != dim {
            c.error(
                Error::new(
                    codes::DECLARED_UNIT,
                    format!(
                        "`{name}` is a set of quantities in {}, but `{}` is in {}",
                        s.quantity, d.name.name, dim
                    ),
                    dom.span,
                )
                .label(format!("in {}", s.quantity))
                .secondary(d.name.span, format!("in {dim}")),
            );
        } else if s.dim != want && shape.iter().all(|n| *n > 0) {
            c.error(
                Error::new(
                    codes::SET_DIMENSION,
                    if per_stage {
                        format!(
                            "`{name}` is over {} parameters, but each stage of `{}` has {want}",
                            s.dim, d.name.name
                        )
                    } else {
                        format!(
                            "`{name}` is over {} parameters, but `{}` has {size}",
                            s.dim, d.name.name
                        )
                    },
                    dom.span,
                )
                .label(format!("a set over {}", s.dim))
                .secondary(d.name.span, format!("{want} per set")),
            );
        }
    }
    // A set that failed its own check is already reported.
    c.model.find::<ir::UncertaintySet>(&name)
}

fn index_of(c: &mut Checker, e: &Expr, sc: &mut Scope) -> Option<IndexExpr> {
    match c.eval(e, sc)? {
        Val::I(ix) => Some(ix),
        Val::C(Value::Num(n))
            if n.m.is_scalar() && n.dim.is_none() && n.m.data[0].fract() == 0.0 =>
        {
            Some(IndexExpr {
                constant: n.m.data[0] as i64,
                terms: vec![],
            })
        }
        other => {
            let what = c.describe_val(&other);
            c.error(
                Error::new(
                    codes::INDEX_TYPE,
                    "expected a whole number or a loop index",
                    e.span,
                )
                .label(what),
            );
            None
        }
    }
}

fn depends(c: &mut Checker, v: &VarDecl, vars: &[VarDecl]) -> Option<Vec<Slice>> {
    let Some(Depends::On(exprs)) = &v.decl.depends else {
        return Some(vec![]);
    };
    let mut sc = Scope {
        context: ScopeKind::Problem,
        ..Default::default()
    };
    for l in v.var.over.iter().flatten() {
        sc.binders.push((l.name.clone(), l.binder, l.lo, l.hi));
    }
    let mut out = Vec::new();
    for e in exprs {
        let (base, ranges) = depends_block(c, e)?;
        let (target_index, target) = depends_target(c, base, vars)?;
        let shape = &target.var.shape;
        let bounds = match ranges {
            None => {
                let whole = |k: i64| IndexExpr {
                    constant: k,
                    terms: vec![],
                };
                shape.iter().map(|&n| (whole(1), whole(n as i64))).collect()
            }
            Some(ixs) => block_ranges(c, e, base, target, ixs, &mut sc)?,
        };
        out.push(Slice {
            var: ir::Id::new(target_index, base.name.clone()),
            ranges: bounds,
        });
    }
    Some(out)
}

/// The parameter named by one entry of `depends on`, `d` or `d[...]`, and its indices if any.
fn depends_block<'e>(c: &mut Checker, e: &'e Expr) -> Option<(&'e Ident, Option<&'e [Expr]>)> {
    match &e.kind {
        ExprKind::Name(id) => return Some((id, None)),
        ExprKind::Index { base, indices } => {
            if let ExprKind::Name(id) = &base.kind {
                return Some((id, Some(indices)));
            }
        }
        _ => {}
    }
    c.error(
        Error::new(
            codes::NAME_EXPECTED,
            "expected an uncertain parameter such as `d` or `d[1..t-1]`",
            e.span,
        )
        .label("not a parameter block"),
    );
    None
}

/// The problem variable a `depends on` entry names, with its position; it must be uncertain.
fn depends_target<'v, 'd>(
    c: &mut Checker,
    base: &Ident,
    vars: &'v [VarDecl<'d>],
) -> Option<(usize, &'v VarDecl<'d>)> {
    let Some((target_index, target)) = vars
        .iter()
        .enumerate()
        .find(|(_, x)| x.var.name == base.name)
    else {
        let uncertain: Vec<&str> = vars
            .iter()
            .filter(|x| x.var.role == VarRole::Uncertain)
            .map(|x| x.var.name.as_str())
            .collect();
        let hint = crate::base::suggest::closest(&base.name, uncertain)
            .map(|s| format!("did you mean `{s}`?"));
        c.error(
            Error::new(
                codes::UNDEFINED,
                format!("cannot find uncertain parameter `{}`", base.name),
                base.span,
            )
            .label("not declared in this problem")
            .help_opt(hint),
        );
        return None;
    };
    if target.var.role != VarRole::Uncertain {
        c.error(
            Error::new(
                codes::WRONG_KIND,
                format!(
                    "`{}` is not uncertain; a decision rule depends only on uncertain parameters",
                    base.name
                ),
                base.span,
            )
            .label("a decision variable")
            .secondary(target.var.span, "declared here"),
        );
        return None;
    }
    Some((target_index, target))
}

/// The index ranges of a block `d[lo..hi, ...]` of the uncertain parameter `target`, one per
/// index, each within the parameter's extent over the loops in scope.
fn block_ranges(
    c: &mut Checker,
    e: &Expr,
    base: &Ident,
    target: &VarDecl,
    ixs: &[Expr],
    sc: &mut Scope,
) -> Option<Vec<(IndexExpr, IndexExpr)>> {
    let shape = &target.var.shape;
    if ixs.len() != shape.len().max(1) {
        c.error(
            Error::new(
                codes::INDEX_COUNT,
                format!(
                    "`{}` takes {}, found {}",
                    base.name,
                    if shape.len() > 1 {
                        format!("{} indices", shape.len())
                    } else {
                        "one index".to_string()
                    },
                    ixs.len()
                ),
                e.span,
            )
            .label("wrong number of indices")
            .secondary(target.var.span, "declared here"),
        );
        return None;
    }
    let mut bounds = Vec::new();
    for (k, ix) in ixs.iter().enumerate() {
        let n = shape.get(k).copied().unwrap_or(1) as i64;
        let (lo, hi) = match &ix.kind {
            ExprKind::Range(a, b) => (index_of(c, a, sc)?, index_of(c, b, sc)?),
            _ => {
                let i = index_of(c, ix, sc)?;
                (i.clone(), i)
            }
        };
        let (lmin, _) = index_range(&lo, &sc.binders);
        let (_, hmax) = index_range(&hi, &sc.binders);
        if lmin < 1 || hmax > n {
            let which = if ixs.len() > 1 {
                format!("index {} of `{}`", k + 1, base.name)
            } else {
                format!("`{}`", base.name)
            };
            c.error(
                Error::new(
                    codes::INDEX_RANGE,
                    format!("{which} takes 1..{n}, but this block reaches {lmin}..{hmax}"),
                    ix.span,
                )
                .label("out of range")
                .secondary(target.var.span, format!("`{}` is declared here", base.name)),
            );
            return None;
        }
        bounds.push((lo, hi));
    }
    Some(bounds)
}

fn relation(c: &mut Checker, op: CmpOp, span: Span) -> Option<(Relation, bool)> {
    match op {
        CmpOp::Le | CmpOp::Lt => Some((Relation::Le, false)),
        CmpOp::Ge | CmpOp::Gt => Some((Relation::Le, true)),
        CmpOp::Eq => Some((Relation::Eq, false)),
        CmpOp::Ne => {
            c.error(
                Error::new(
                    codes::CONSTRAINT_FORM,
                    "`!=` is not a convex constraint",
                    span,
                )
                .label("use `<=`, `>=` or `==`"),
            );
            None
        }
    }
}

pub(super) fn check_problem(c: &mut Checker, d: &Decl) -> Option<Problem> {
    let DeclBody::Block(stmts) = &d.body else {
        c.error(
            Error::new(
                codes::DECLARATION_FORM,
                "a problem is declared with a block `{ ... }`",
                d.name.span,
            )
            .label("expected `{`"),
        );
        return None;
    };
    let vars = problem_vars(c, stmts);
    let mut deps = Vec::new();
    for v in &vars {
        match depends(c, v, &vars) {
            Some(dp) => deps.push(dp),
            None => {
                deps.push(vec![]);
            }
        }
    }
    let locals: Vec<LocalVar> = vars
        .iter()
        .enumerate()
        .map(|(i, v)| LocalVar {
            name: v.var.name.clone(),
            ty: v.ty.clone(),
            span: v.var.span,
            id: i,
            shape: v.var.shape.clone(),
        })
        .collect();
    c.problem_kinds = Some(
        vars.iter()
            .zip(&deps)
            .map(|(v, dp)| {
                let (dec, unc) = match v.var.role {
                    VarRole::HereAndNow => (true, false),
                    VarRole::Adjustable => (true, !dp.is_empty()),
                    VarRole::Uncertain => (false, true),
                };
                (v.var.name.clone(), dec, unc)
            })
            .collect(),
    );
    let mut constraints = Vec::new();
    let mut objective: Option<ir::Objective> = None;
    let mut counter = 0;
    for s in stmts {
        match &s.kind {
            StmtKind::Declare { .. } => {}
            StmtKind::Constraint {
                label,
                binders,
                expr,
            } => {
                counter += 1;
                constraints.extend(problem_constraints(
                    c, s, label, binders, expr, &locals, counter,
                ));
            }
            StmtKind::Objective { sense, kind, expr } => {
                if let Some(prev) = &objective {
                    c.error(
                        Error::new(codes::TWO_OBJECTIVES, "a problem has one objective", s.span)
                            .label("second objective")
                            .secondary(prev.span, "first objective"),
                    );
                    continue;
                }
                if let Some(o) = problem_objective(c, s, *sense, *kind, expr, &locals) {
                    objective = Some(o);
                }
            }
            _ => {
                c.error(
                    Error::new(
                        codes::STRUCTURE,
                        "this statement cannot appear in a problem",
                        s.span,
                    )
                    .label("not allowed in a problem")
                    .note("a problem declares variables, constraints and one objective"),
                );
            }
        }
    }
    c.problem_kinds = None;
    c.stop_if_failed()?;
    let vars = vars.into_iter().zip(deps).map(|(mut v, dp)| {
        v.var.depends_on = dp;
        v.var
    });
    Some(Problem {
        name: d.name.name.clone(),
        vars: vars.collect(),
        constraints,
        objective,
        span: d.name.span,
    })
}

/// The variables the `var`, `adjustable` and `uncertain` statements of a problem declare, in
/// order; other declarations and repeated names are reported and left out.
fn problem_vars<'d>(c: &mut Checker, stmts: &'d [Stmt]) -> Vec<VarDecl<'d>> {
    let mut vars: Vec<VarDecl> = Vec::new();
    for s in stmts {
        let StmtKind::Declare {
            kind,
            kind_span,
            items,
        } = &s.kind
        else {
            continue;
        };
        if !matches!(
            kind,
            DeclareKind::Var | DeclareKind::Adjustable | DeclareKind::Uncertain
        ) {
            c.error(
                Error::new(
                    codes::STRUCTURE,
                    format!("`{}` cannot appear in a problem", kind.word()),
                    *kind_span,
                )
                .label("not allowed in a problem")
                .note("a problem declares `var`, `adjustable` and `uncertain` variables"),
            );
            continue;
        }
        for it in items {
            if let Some(prev) = vars.iter().find(|v| v.var.name == it.name.name) {
                c.error(
                    Error::new(
                        codes::DUPLICATE,
                        format!("`{}` is declared twice", it.name.name),
                        it.name.span,
                    )
                    .label("declared again")
                    .secondary(prev.var.span, "first declared here"),
                );
                continue;
            }
            let v = declare(c, *kind, it);
            vars.push(v);
        }
    }
    vars
}

/// The objective statement `minimize expr` of a problem, which must be a scalar; `None` if it
/// failed.
fn problem_objective(
    c: &mut Checker,
    s: &Stmt,
    sense: Sense,
    kind: Option<(ObjectiveKind, Span)>,
    expr: &Expr,
    locals: &[LocalVar],
) -> Option<ir::Objective> {
    let mut sc = Scope {
        vars: locals.to_vec(),
        context: ScopeKind::Problem,
        ..Default::default()
    };
    let v = c.eval(expr, &mut sc).and_then(|v| c.lift(v, expr.span))?;
    if v.ty.shape() != (1, 1) {
        c.error(
            Error::new(
                codes::WRONG_RANK,
                format!(
                    "an objective must be a scalar, found {}",
                    crate::check::value::shape_str(v.ty.rows, v.ty.cols)
                ),
                expr.span,
            )
            .label("not a scalar")
            .help("sum it with `sum(...)` or weight it with a row vector"),
        );
        return None;
    }
    Some(ir::Objective {
        sense,
        kind: kind.map_or(ObjectiveKind::Nominal, |k| k.0),
        unit: v.ty.dim.si(),
        expr: v.e,
        span: s.span,
    })
}

/// The loop binders of a constraint (`[t in 1..T]`), each checked and added to the scope;
/// `None` if any failed.
fn constraint_loops(
    c: &mut Checker,
    binders: &[crate::syntax::ast::Binder],
    sc: &mut Scope,
) -> Option<()> {
    let results: Vec<Option<()>> = binders
        .iter()
        .enumerate()
        .map(|(k, b)| {
            if b.name.name.is_empty() {
                c.error(
                    Error::new(
                        codes::LABEL_BINDERS,
                        "a constraint label takes binders such as `[t in 1..T]`",
                        b.domain.span,
                    )
                    .label("expected `name in lo..hi`"),
                );
                return None;
            }
            if let Some(first) = binders[..k].iter().find(|a| a.name.name == b.name.name) {
                c.error(
                    Error::new(
                        codes::BOUND_TWICE,
                        format!("the index `{}` is bound twice", b.name.name),
                        b.name.span,
                    )
                    .label("bound again")
                    .secondary(first.name.span, "first bound here"),
                );
                return None;
            }
            let (lo, hi) = c.eval_range(&b.domain, sc)?;
            let id = c.next_binder();
            sc.binders.push((b.name.name.clone(), id, lo, hi));
            if crate::check::eval::loop_terms(&sc.binders) > crate::check::eval::MAX_LOOP_TERMS {
                c.error(
                    Error::new(
                        codes::SIZE_LIMIT,
                        format!(
                            "these loops make more than {} constraints",
                            crate::base::fmt::fmt_count(crate::check::eval::MAX_LOOP_TERMS)
                        ),
                        b.domain.span,
                    )
                    .label("too many"),
                );
                return None;
            }
            Some(())
        })
        .collect();
    crate::check::all(results).map(|_| ())
}

/// One constraint statement of a problem, `[t in 1..T] label: a <= b <= c`: a constraint per
/// comparison, over the statement's loops; those that fail are reported and left out.
#[allow(clippy::too_many_arguments)]
fn problem_constraints(
    c: &mut Checker,
    s: &crate::syntax::ast::Stmt,
    label: &Option<crate::syntax::ast::Ident>,
    binders: &[crate::syntax::ast::Binder],
    expr: &Expr,
    locals: &[LocalVar],
    counter: usize,
) -> Vec<ir::Constraint> {
    let mut out = Vec::new();
    let mut sc = Scope {
        vars: locals.to_vec(),
        context: ScopeKind::Problem,
        ..Default::default()
    };
    if constraint_loops(c, binders, &mut sc).is_none() {
        return out;
    }
    let ExprKind::Compare(operands, ops) = &expr.kind else {
        c.error(
            Error::new(
                codes::NOT_CONSTRAINT,
                "expected a constraint such as `a <= b` or `a == b`",
                expr.span,
            )
            .label("not a constraint")
            .help_opt(super::continuation_hint(s)),
        );
        return out;
    };
    let name = label
        .as_ref()
        .map_or_else(|| format!("constraint {counter}"), |l| l.name.clone());
    let mut vals = Vec::new();
    for o in operands {
        let v = c.eval(o, &mut sc).and_then(|v| c.lift(v, o.span));
        vals.push(v);
    }
    for (k, (op, op_span)) in ops.iter().enumerate() {
        let (Some(l), Some(r)) = (vals[k].clone(), vals[k + 1].clone()) else {
            continue;
        };
        let Some((rel, flip)) = relation(c, *op, *op_span) else {
            continue;
        };
        if !super::check_comparable(c, &l, &r, *op_span, operands[k].span, operands[k + 1].span) {
            continue;
        }
        let (lhs, rhs) = if flip { (r.e, l.e) } else { (l.e, r.e) };
        out.push(ir::Constraint {
            label: if ops.len() > 1 {
                format!("{name}.{}", k + 1)
            } else {
                name.clone()
            },
            loops: sc.loops(),
            lhs,
            rel,
            rhs,
            span: expr.span,
        });
    }
    out
}
