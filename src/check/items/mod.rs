//! Checking of each kind of declaration, and the typed extractors they share.

mod control;
mod flowsheet;
mod problem;
mod sets;
mod simulation;
mod system;

pub(super) use flowsheet::resolve_params;

use super::eval::{plural, Scope};
use super::value::{Num, Value};
use super::{article, Checker};
use crate::error::{codes, Error};
use crate::ir::{Bounds, Matrix};
use crate::syntax::ast::{CmpOp, Decl, DeclBody, DeclKind, Expr, ExprKind, Ident, Span};
use crate::units::Dim;
use std::ops::Range;

/// Checks one declaration and adds it to the model; `false` if it failed.
/// Checks one declaration and adds what it declares to the model; `None` (with its errors
/// reported) when it fails.
pub(super) fn check_item(c: &mut Checker, d: &Decl) -> Option<()> {
    match d.kind {
        DeclKind::System => {
            let x = system::check_system(c, d)?;
            c.model.systems.push(x);
        }
        DeclKind::Uncertainty => {
            let x = sets::check_uncertainty(c, d)?;
            c.model.uncertainty_sets.push(x);
        }
        DeclKind::Controller => {
            let x = control::check_controller(c, d)?;
            c.model.controllers.push(x);
        }
        DeclKind::Plant => {
            let x = control::check_plant(c, d)?;
            c.model.plants.push(x);
        }
        DeclKind::Scenario => {
            let x = simulation::check_scenario(c, d)?;
            c.model.scenarios.push(x);
        }
        DeclKind::Simulation => {
            let x = simulation::check_simulation(c, d)?;
            c.model.simulations.push(x);
        }
        DeclKind::Problem => {
            let x = problem::check_problem(c, d)?;
            c.model.problems.push(x);
        }
        DeclKind::Component => {
            let x = flowsheet::check_component(c, d)?;
            c.model.components.push(x);
        }
        DeclKind::Unit => {
            let x = flowsheet::check_unit(c, d)?;
            c.model.units.push(x);
        }
        DeclKind::Flowsheet => {
            let x = flowsheet::check_flowsheet(c, d)?;
            c.model.flowsheets.push(x);
        }
        DeclKind::Study => {
            let x = flowsheet::check_study(c, d)?;
            c.model.studies.push(x);
        }
    }
    Some(())
}

/// The constructor call of `kind name = f(...)`, reporting a block or a non-call body.
pub(super) fn constructor<'d>(
    c: &mut Checker,
    d: &'d Decl,
    allowed: &[&str],
) -> Option<(&'d Ident, &'d [crate::syntax::ast::Arg], Span)> {
    let list = allowed
        .iter()
        .map(|a| format!("`{a}(...)`"))
        .collect::<Vec<_>>()
        .join(", ");
    match &d.body {
        DeclBody::Expr(Expr {
            kind: ExprKind::Call { callee, args },
            span,
        }) => match &callee.kind {
            ExprKind::Name(f) if allowed.contains(&f.name.as_str()) => {
                Some((f, args.as_slice(), *span))
            }
            ExprKind::Name(f) => {
                let hint = crate::base::suggest::closest(&f.name, allowed.iter().copied())
                    .map(|s| format!("did you mean `{s}`?"));
                c.error(
                    Error::new(
                        codes::UNKNOWN_CONSTRUCTOR,
                        format!(
                            "`{}` does not build {} {}",
                            f.name,
                            article(d.kind.word()),
                            d.kind.word()
                        ),
                        f.span,
                    )
                    .label(format!("not {} constructor", article(d.kind.word())))
                    .note(format!(
                        "{} {} is built by {list}",
                        article(d.kind.word()),
                        d.kind.word()
                    ))
                    .help_opt(hint),
                );
                None
            }
            _ => {
                c.error(
                    Error::new(
                        codes::CONSTRUCTOR_EXPECTED,
                        "expected a constructor call",
                        callee.span,
                    )
                    .label("not a name"),
                );
                None
            }
        },
        DeclBody::Expr(e) => {
            c.error(
                Error::new(
                    codes::CONSTRUCTOR_EXPECTED,
                    format!(
                        "{} {} is built by {list}",
                        article(d.kind.word()),
                        d.kind.word()
                    ),
                    e.span,
                )
                .label("not a constructor call"),
            );
            None
        }
        DeclBody::Block(_) => {
            c.error(
                Error::new(
                    codes::DECLARATION_FORM,
                    format!(
                        "{} {} is declared with `= constructor(...)`, not a block",
                        article(d.kind.word()),
                        d.kind.word()
                    ),
                    d.name.span,
                )
                .label(format!("expected {list}")),
            );
            None
        }
    }
}

/// What a shape is required to be, and why: `for the 2 states of `s``, `to match `lower`'s 3`.
pub(super) struct ShapeReason {
    pub link: ReasonLink,
    /// What fixes the size, after the link word.
    pub what: String,
    pub span: Option<Span>,
}

/// How a [`ShapeReason`] joins the size it requires.
#[derive(Clone, Copy)]
pub(super) enum ReasonLink {
    For,
    ToMatch,
}

impl ShapeReason {
    /// The reason as the message says it.
    pub(super) fn text(&self) -> String {
        match self.link {
            ReasonLink::For => format!("for {}", self.what),
            ReasonLink::ToMatch => format!("to match {}", self.what),
        }
    }

    /// The label at the declaration that fixes the size: what it is (`the 2 states of `s``),
    /// or the whole reason when that does not read alone.
    pub(super) fn label(&self) -> String {
        match self.link {
            ReasonLink::For => self.what.clone(),
            ReasonLink::ToMatch => self.text(),
        }
    }
}

impl Checker<'_> {
    pub(super) fn num(&mut self, e: &Expr) -> Option<Num> {
        self.eval_num(e, &mut Scope::default())
    }

    /// Reports a dimension mismatch.
    pub(super) fn dim_error(&mut self, what: &str, want: &Dim, n: &Num, span: Span) {
        self.error(
            Error::new(
                codes::DECLARED_UNIT,
                format!("{what} must be in {want}, found {}", n.dim),
                span,
            )
            .label(format!("in {}", n.dim)),
        );
    }

    /// Checks the dimension (and, for temperatures, absoluteness) of a value.
    pub(super) fn check_dim(
        &mut self,
        what: &str,
        want: &Dim,
        absolute: bool,
        n: &Num,
        span: Span,
    ) -> bool {
        if n.dim != *want {
            self.dim_error(what, want, n, span);
            return false;
        }
        if want.is_temperature() && absolute != n.absolute {
            let (w, f) = if absolute {
                ("an absolute temperature", "a temperature difference")
            } else {
                ("a temperature difference", "an absolute temperature")
            };
            self.error(
                Error::new(
                    codes::TEMPERATURE,
                    format!("{what} must be {w}, found {f}"),
                    span,
                )
                .label(f.to_string())
                .help(if absolute {
                    "write an absolute temperature such as `300 K` or `25 degC`"
                } else {
                    "write a difference such as `5 delta_K`"
                }),
            );
            return false;
        }
        true
    }

    pub(super) fn scalar_of(
        &mut self,
        e: &Expr,
        what: &str,
        want: &Dim,
        absolute: bool,
    ) -> Option<f64> {
        let n = self.num(e)?;
        if !n.m.is_scalar() {
            self.error(
                Error::new(
                    codes::WRONG_RANK,
                    format!("{what} must be a scalar, found {}", n.shape_str()),
                    e.span,
                )
                .label(n.shape_str()),
            );
            return None;
        }
        self.check_dim(what, want, absolute, &n, e.span)
            .then_some(n.m.data[0])
    }

    /// A whole number in `min..`.
    pub(super) fn count_of(&mut self, e: &Expr, what: &str, min: i64) -> Option<usize> {
        let v = self.eval_int(e, &mut Scope::default())?;
        if v < min || v > 1_000_000 {
            self.error(
                Error::new(
                    codes::VALUE,
                    format!("{what} must be at least {min}, found {v}"),
                    e.span,
                )
                .label(format!("{v}")),
            );
            return None;
        }
        Some(v as usize)
    }

    /// A vector of `len` values (a scalar is repeated), in `want`.
    pub(super) fn vector_of(
        &mut self,
        e: &Expr,
        what: &str,
        len: Option<usize>,
        want: &Dim,
        absolute: bool,
        reason: Option<&ShapeReason>,
    ) -> Option<Vec<f64>> {
        let n = self.num(e)?;
        self.no_written_singleton(e, &n, what, len, reason)?;
        self.vector_from(n, e.span, what, len, want, absolute, reason)
    }

    /// A scalar stands for every element; a vector written out in brackets, even of one
    /// element, has exactly the length required: `None` (reported) for `[1]` where two are
    /// needed.
    pub(super) fn no_written_singleton(
        &mut self,
        e: &Expr,
        n: &Num,
        what: &str,
        len: Option<usize>,
        reason: Option<&ShapeReason>,
    ) -> Option<()> {
        if let (ExprKind::Matrix(_), Some(k)) = (&e.kind, len) {
            if n.m.is_scalar() && k != 1 {
                self.error(length_error(what, k, 1, e.span, reason).help(format!(
                    "write a scalar (without brackets) to give all {k} elements one value"
                )));
                return None;
            }
        }
        Some(())
    }

    #[allow(clippy::too_many_arguments)]
    pub(super) fn vector_from(
        &mut self,
        n: Num,
        span: Span,
        what: &str,
        len: Option<usize>,
        want: &Dim,
        absolute: bool,
        reason: Option<&ShapeReason>,
    ) -> Option<Vec<f64>> {
        if !self.check_dim(what, want, absolute, &n, span) {
            return None;
        }
        if !n.m.is_vector() {
            self.error(
                Error::new(
                    codes::WRONG_RANK,
                    format!("{what} must be a vector, found {}", n.shape_str()),
                    span,
                )
                .label(n.shape_str()),
            );
            return None;
        }
        match len {
            Some(k) if n.m.is_scalar() => Some(vec![n.m.data[0]; k]),
            Some(k) if n.m.len() != k => {
                self.error(length_error(what, k, n.m.len(), span, reason));
                None
            }
            _ => Some(n.m.data),
        }
    }

    /// A matrix of exactly `shape`.
    pub(super) fn matrix_of(
        &mut self,
        e: &Expr,
        what: &str,
        shape: (usize, usize),
        want: &Dim,
        reason: &ShapeReason,
    ) -> Option<Matrix> {
        let n = self.num(e)?;
        if !self.check_dim(what, want, false, &n, e.span) {
            return None;
        }
        if n.m.shape() != shape {
            let mut err = Error::new(
                codes::WRONG_SIZE,
                format!(
                    "{what} must be {} x {} {}, found {} x {}",
                    shape.0,
                    shape.1,
                    reason.text(),
                    n.m.rows,
                    n.m.cols
                ),
                e.span,
            )
            .label(format!("{} x {}", n.m.rows, n.m.cols));
            if let Some(s) = reason.span {
                err = err.secondary(s, reason.label());
            }
            self.error(err);
            return None;
        }
        Some(n.m)
    }

    pub(super) fn string_of(&mut self, e: &Expr, what: &str) -> Option<String> {
        match self.eval_const(e, &mut Scope::default())? {
            Value::Str(s) => Some(s),
            other => {
                self.error(
                    Error::new(codes::TYPE, format!("{what} must be a string"), e.span)
                        .label(format!("found {}", other.describe())),
                );
                None
            }
        }
    }
}

/// A named signal of a block (a state, input or disturbance vector) for bound statements.
pub(super) struct BoundTarget<'b> {
    pub name: String,
    pub size: usize,
    pub dim: Dim,
    pub absolute: bool,
    pub span: Span,
    pub bounds: &'b mut Bounds,
    /// Where each element's binding lower and upper bound were written, when kept.
    pub spans: Option<&'b mut Vec<[Option<Span>; 2]>>,
}

/// Applies a bound statement such as `x >= -0.5`, `-10 <= u <= 10` or `x[2] <= 3`.
pub(super) fn apply_bound(c: &mut Checker, e: &Expr, targets: &mut [BoundTarget]) {
    let ExprKind::Compare(operands, ops) = &e.kind else {
        let hint = matches!(e.kind, ExprKind::Unary(..)).then(|| "a line that starts with an operator begins a new statement; to continue an expression, end the line before with the operator".to_string());
        c.error(
            Error::new(
                codes::BOUND_FORM,
                "expected a bound such as `x >= 0` or `-1 <= u <= 1`",
                e.span,
            )
            .label("not a bound")
            .help_opt(hint),
        );
        return;
    };
    let Some(p) = bound_operand(c, e, operands, targets) else {
        return;
    };
    let Some((name, index)) = bound_signal(&operands[p]) else {
        return;
    };
    let Some(ti) = targets.iter().position(|t| t.name == name) else {
        return;
    };
    let (size, dim, absolute, decl_span) = (
        targets[ti].size,
        targets[ti].dim,
        targets[ti].absolute,
        targets[ti].span,
    );
    let range = match index {
        None => 0..size,
        Some(ix) => match bound_element(c, ix, &name, size, decl_span) {
            Some(i) => i..i + 1,
            None => return,
        },
    };
    for (k, (op, op_span)) in ops.iter().enumerate() {
        let Some((other, upper)) = bound_side(c, operands, k, p, *op, *op_span) else {
            return;
        };
        let len = range.len();
        let what = format!("the bound on `{name}`");
        let reason = ShapeReason {
            link: ReasonLink::For,
            what: format!(
                "the {len} element{} of `{name}`",
                if len == 1 { "" } else { "s" }
            ),
            span: Some(decl_span),
        };
        let Some(vals) = c.vector_of(other, &what, Some(len), &dim, absolute, Some(&reason)) else {
            continue;
        };
        // From the first operand to the last: without a trailing comment.
        let (first, last) = (operands[0].span, operands[operands.len() - 1].span);
        let written = Span {
            start: first.start,
            end: last.end.max(first.start),
            ..first
        };
        tighten(&mut targets[ti], range.clone(), &vals, upper, written);
    }
    let b = &*targets[ti].bounds;
    if let Some(i) = range.clone().find(|&i| b.lower[i] > b.upper[i]) {
        c.error(
            Error::new(
                codes::EMPTY_BOUNDS,
                format!("the bounds on `{name}` leave no feasible value"),
                e.span,
            )
            .label(format!(
                "element {} must lie in [{}, {}]",
                i + 1,
                crate::check::value::fmt_num(b.lower[i]),
                crate::check::value::fmt_num(b.upper[i])
            )),
        );
    }
}

/// The signal an operand of a bound names, `x` or `x[i]`, with its index if any.
fn bound_signal(x: &Expr) -> Option<(String, Option<&Expr>)> {
    match &x.kind {
        ExprKind::Name(id) => Some((id.name.clone(), None)),
        ExprKind::Index { base, indices } if indices.len() == 1 => match &base.kind {
            ExprKind::Name(id) => Some((id.name.clone(), Some(&indices[0]))),
            _ => None,
        },
        _ => None,
    }
}

/// The position of the one operand of a bound that names a signal of `targets`; reported when
/// there is none or more than one.
fn bound_operand(
    c: &mut Checker,
    e: &Expr,
    operands: &[Expr],
    targets: &[BoundTarget],
) -> Option<usize> {
    let pos: Vec<usize> = operands
        .iter()
        .enumerate()
        .filter(|(_, x)| bound_signal(x).is_some_and(|(n, _)| targets.iter().any(|t| t.name == n)))
        .map(|(i, _)| i)
        .collect();
    if pos.len() != 1 {
        let names: Vec<String> = targets.iter().map(|t| format!("`{}`", t.name)).collect();
        c.error(
            Error::new(
                codes::BOUND_FORM,
                if pos.is_empty() {
                    "a bound must constrain one signal"
                } else {
                    "a bound must constrain exactly one signal"
                },
                e.span,
            )
            .label(if pos.is_empty() {
                format!("none of {} appears here", names.join(", "))
            } else {
                "more than one signal".into()
            })
            .note(
                "bounds have the form `x >= lo`, `x <= hi` or `lo <= x <= hi` with constant limits",
            ),
        );
        return None;
    }
    Some(pos[0])
}

/// The 0-based element `x[ix]` of a signal of `size` elements bounds; `None` if the index
/// failed or is out of range.
fn bound_element(
    c: &mut Checker,
    ix: &Expr,
    name: &str,
    size: usize,
    decl_span: Span,
) -> Option<usize> {
    let i = c.eval_int(ix, &mut Scope::default())?;
    if i < 1 || i as usize > size {
        c.error(
            Error::new(
                codes::INDEX_RANGE,
                format!("index {i} is out of range 1..{size} of `{name}`"),
                ix.span,
            )
            .label("out of range")
            .secondary(decl_span, format!("`{name}` has {size} elements")),
        );
        return None;
    }
    Some(i as usize - 1)
}

/// The limit of the `k`th comparison of a bound whose signal is operand `p`, and whether it is
/// an upper limit; `None`, reported, if the comparison does not involve the signal or is not
/// `<=`/`>=`.
fn bound_side<'e>(
    c: &mut Checker,
    operands: &'e [Expr],
    k: usize,
    p: usize,
    op: CmpOp,
    op_span: Span,
) -> Option<(&'e Expr, bool)> {
    // The comparison is operands[k] op operands[k+1]; one side must be the target.
    let (other, target_on_left) = if k == p {
        (&operands[k + 1], true)
    } else if k + 1 == p {
        (&operands[k], false)
    } else {
        c.error(
            Error::new(
                codes::BOUND_FORM,
                "a chained bound must have the signal in the middle",
                op_span,
            )
            .label("compare the signal with constants"),
        );
        return None;
    };
    let upper = match (op, target_on_left) {
        (CmpOp::Le | CmpOp::Lt, true) | (CmpOp::Ge | CmpOp::Gt, false) => true,
        (CmpOp::Ge | CmpOp::Gt, true) | (CmpOp::Le | CmpOp::Lt, false) => false,
        _ => {
            c.error(
                Error::new(
                    codes::BOUND_FORM,
                    format!("`{}` cannot bound a signal", op.symbol()),
                    op_span,
                )
                .label("use `<=` or `>=`"),
            );
            return None;
        }
    };
    Some((other, upper))
}

/// Tightens the upper (or lower) bounds of the elements `range` of `t` to `vals`, keeping
/// `written` as where each bound that binds was written.
fn tighten(t: &mut BoundTarget, range: Range<usize>, vals: &[f64], upper: bool, written: Span) {
    let b = &mut *t.bounds;
    for (j, i) in range.enumerate() {
        let binds = if upper {
            vals[j] <= b.upper[i]
        } else {
            vals[j] >= b.lower[i]
        };
        if upper {
            b.upper[i] = b.upper[i].min(vals[j]);
        } else {
            b.lower[i] = b.lower[i].max(vals[j]);
        }
        if let (true, Some(spans)) = (binds, t.spans.as_deref_mut()) {
            if let Some(sp) = spans.get_mut(i) {
                sp[usize::from(upper)] = Some(written);
            }
        }
    }
}

/// A hint for a statement that is really the continuation of the line before it.
pub(super) fn continuation_hint(s: &crate::syntax::ast::Stmt) -> Option<String> {
    match &s.kind {
        crate::syntax::ast::StmtKind::Constraint { label: None, binders, expr } if binders.is_empty() && matches!(expr.kind, ExprKind::Unary(..)) => {
            Some("a line that starts with an operator begins a new statement; to continue an expression, end the line before with the operator".into())
        }
        _ => None,
    }
}

/// Checks that the two sides of a comparison can be compared: one dimension, both absolute
/// temperatures or both differences, and shapes that broadcast. Reports and returns `false`
/// otherwise.
pub(super) fn check_comparable(
    c: &mut Checker,
    l: &super::eval::Sym,
    r: &super::eval::Sym,
    op_span: Span,
    lspan: Span,
    rspan: Span,
) -> bool {
    if l.ty.dim != r.ty.dim {
        c.error(
            Error::new(
                codes::DIMENSION,
                format!(
                    "cannot compare a quantity in {} with one in {}",
                    l.ty.dim, r.ty.dim
                ),
                op_span,
            )
            .label("the two sides differ in dimension")
            .secondary(lspan, format!("in {}", l.ty.dim))
            .secondary(rspan, format!("in {}", r.ty.dim)),
        );
        return false;
    }
    if l.ty.dim.is_temperature() && l.ty.absolute != r.ty.absolute {
        c.error(
            Error::new(
                codes::TEMPERATURE,
                "cannot compare an absolute temperature with a temperature difference",
                op_span,
            )
            .label("one side is absolute, the other a difference"),
        );
        return false;
    }
    if let Err(e) = super::value::broadcast(l.ty.shape(), r.ty.shape(), "compare") {
        c.error(
            e.at(op_span)
                .secondary(lspan, "left side")
                .secondary(rspan, "right side"),
        );
        return false;
    }
    true
}

/// One value per signal of an ODE plant (`[V0]`, in the signals' shared unit); `None` after an
/// error. The signals of a part must share a unit to be given as one vector.
pub(super) fn signal_values(
    c: &mut Checker,
    e: &Expr,
    what: &str,
    signals: &[crate::ir::Signal],
) -> Option<Vec<f64>> {
    let dim = signals.first().map_or(Dim::NONE, |s| s.dim);
    if signals.iter().any(|s| s.dim != dim) {
        c.error(
            Error::new(
                codes::DECLARED_UNIT,
                format!(
                    "the plant's signals for {what} have different units; give them in one unit"
                ),
                e.span,
            )
            .label("mixed units"),
        );
        return None;
    }
    c.vector_of(e, what, Some(signals.len()), &dim, true, None)
}

/// "`q` must have 2 elements for the 2 states of `tank`, found 1", pointing at the declaration
/// that fixes the length when there is one.
fn length_error(
    what: &str,
    want: usize,
    found: usize,
    span: Span,
    reason: Option<&ShapeReason>,
) -> Error {
    let mut err = Error::new(
        codes::WRONG_SIZE,
        format!(
            "{what} must have {}{}, found {found}",
            plural(want, "element"),
            reason.map_or(String::new(), |r| format!(" {}", r.text())),
        ),
        span,
    )
    .label(plural(found, "element"));
    if let Some(r @ ShapeReason { span: Some(s), .. }) = reason {
        err = err.secondary(*s, r.label());
    }
    err
}
