//! Name resolution, shapes, dimensions and units: from parsed modules to the checked
//! [`Model`]. Every independent error is collected; a failed item is left out of the model and
//! does not cause follow-on errors where it is used.

pub mod eval;
pub mod imports;
mod items;
mod value;

pub use value::{fmt_num as fmt_number, Num, Value};

use crate::error::{codes, Error};
use crate::ir::Model;
use crate::syntax::ast::{
    Arg, ArgValue, Decl, DeclKind, Expr, ExprKind, Ident, ItemKind, Module, Span, UnitExpr,
};
use eval::{Scope, Val};
use std::collections::{BTreeMap, HashMap, HashSet};

#[derive(Clone, Copy)]
enum Global<'a> {
    Const {
        name: &'a Ident,
        unit: Option<&'a UnitExpr>,
        value: &'a Expr,
        param: bool,
    },
    Index {
        name: &'a Ident,
        value: &'a Expr,
    },
    Decl(&'a Decl),
}

impl Global<'_> {
    fn span(&self) -> Span {
        match self {
            Global::Const { name, .. } | Global::Index { name, .. } => name.span,
            Global::Decl(d) => d.name.span,
        }
    }
    fn what(&self) -> String {
        match self {
            Global::Const { param: true, .. } => "a parameter".into(),
            Global::Const { .. } => "a constant".into(),
            Global::Index { .. } => "an index".into(),
            Global::Decl(d) => format!("{} {}", article(d.kind.word()), d.kind.word()),
        }
    }
}

pub fn article(word: &str) -> &'static str {
    if word.starts_with(['a', 'e', 'i', 'o', 'u']) {
        "an"
    } else {
        "a"
    }
}

enum ConstState {
    InProgress,
    Done(Box<Option<Value>>),
}

/// What a constructor function builds, for messages when one is used as a value.
pub fn constructor_kind(f: &str) -> Option<&'static str> {
    Some(match f {
        "box" | "budget" | "ellipsoid" | "polyhedron" | "bounded_factor" | "intersect" => {
            "an uncertainty set"
        }
        "aro_mpc" | "mpc" => "a controller",
        "linear" => "a plant",
        "nominal" | "constant" | "switching" | "random" | "setpoints" => "a scenario",
        "normal" | "uniform" | "triangular" => "a distribution for `sample`",
        _ => return None,
    })
}

pub struct Checker<'a> {
    globals: BTreeMap<String, Global<'a>>,
    consts: HashMap<String, ConstState>,
    const_order: Vec<String>,
    errors: Vec<Error>,
    pub(crate) model: Model,
    /// Items whose checking failed; references to them report nothing more.
    failed: HashSet<String>,
    /// Items being checked, to catch a set that refers to itself.
    /// Declarations being checked, innermost last (a reference checks its target on demand).
    in_progress: Vec<String>,
    /// Declarations an error was reported for while they were being checked.
    tainted: HashSet<String>,
    /// Items checked and added to the model.
    checked: HashSet<String>,
    binders: usize,
    /// Depth of divisors the evaluator is inside (a product there is not a sensible heat).
    in_divisor: usize,
    /// While a problem's constraints and objective are checked: per variable, its name, whether
    /// it is (or holds) a decision and whether it depends on uncertain parameters (an
    /// uncertain parameter, or a decision rule), so that a product that is not affine is
    /// reported where it is written.
    pub(crate) problem_kinds: Option<Vec<(String, bool, bool)>>,
    /// Dimensions of the named outputs of each flowsheet.
    pub(crate) output_dims: HashMap<(String, String), crate::units::Dim>,
}

/// The most elements a matrix may have (`zeros(r, c)`, `eye(n)`, a system's `A`).
pub const MAX_MATRIX_ELEMENTS: usize = 10_000_000;

/// Checks loaded modules (in dependency order) and returns the model and every error found.
pub fn check(modules: &[Module]) -> (Model, Vec<Error>) {
    let mut c = Checker {
        globals: BTreeMap::new(),
        consts: HashMap::new(),
        const_order: vec![],
        errors: vec![],
        model: Model::default(),
        failed: HashSet::new(),
        in_progress: Vec::new(),
        tainted: HashSet::new(),
        checked: HashSet::new(),
        binders: 0,
        in_divisor: 0,
        problem_kinds: None,
        output_dims: HashMap::new(),
    };
    let mut decls: Vec<&Decl> = Vec::new();
    for m in modules {
        for item in &m.items {
            let (name, g) = match &item.kind {
                ItemKind::Use { .. } => continue,
                ItemKind::Const {
                    name,
                    unit,
                    value,
                    param,
                } => (
                    name,
                    Global::Const {
                        name,
                        unit: unit.as_ref(),
                        value,
                        param: *param,
                    },
                ),
                ItemKind::Index { name, value } => (name, Global::Index { name, value }),
                ItemKind::Decl(d) => {
                    decls.push(d);
                    (&d.name, Global::Decl(d))
                }
            };
            if let Some(prev) = c.globals.get(&name.name) {
                let e = Error::new(
                    codes::DUPLICATE,
                    format!("`{}` is defined more than once", name.name),
                    name.span,
                )
                .label("defined again here")
                .secondary(
                    prev.span(),
                    format!("first defined here as {}", prev.what()),
                );
                c.errors.push(e);
                continue;
            }
            if matches!(g, Global::Const { .. }) {
                c.const_order.push(name.name.clone());
            }
            c.globals.insert(name.name.clone(), g);
        }
    }
    // Declarations are checked kind by kind, in source order within a kind; a reference to a
    // later declaration checks it on demand.
    decls.sort_by_key(|d| check_order(d.kind));
    for d in &decls {
        c.check_decl(d);
    }
    for name in c.const_order.clone() {
        let Some(Global::Const {
            name: id, param, ..
        }) = c.globals.get(&name).copied()
        else {
            continue;
        };
        if let Some(Value::Num(n)) = c.const_value(id) {
            c.model.constants.push(crate::ir::Constant {
                name: name.clone(),
                value: n.m,
                unit: n.dim.si(),
                absolute: n.absolute,
                param,
                dim: n.dim,
            });
        }
    }
    items::resolve_params(&mut c.model);
    c.errors
        .sort_by_key(|e| (e.span.file, e.span.start, e.span.end));
    c.errors.dedup();
    (c.model, c.errors)
}

/// Every result, once all were computed (so that each has reported its errors); `None` if any
/// failed.
pub fn all<T>(results: Vec<Option<T>>) -> Option<Vec<T>> {
    results.into_iter().collect()
}

/// The order in which kinds of declarations are checked: what others refer to comes first.
fn check_order(kind: DeclKind) -> u8 {
    match kind {
        DeclKind::Component => 0,
        DeclKind::Unit => 1,
        DeclKind::System => 2,
        DeclKind::Uncertainty => 3,
        DeclKind::Scenario => 4,
        DeclKind::Controller => 5,
        DeclKind::Plant => 6,
        DeclKind::Problem => 7,
        DeclKind::Simulation => 8,
        DeclKind::Flowsheet => 9,
        DeclKind::Study => 10,
    }
}

impl<'a> Checker<'a> {
    /// Reports a warning: the model still checks (the driver keeps warnings apart).
    pub fn warn(&mut self, e: Error) {
        self.errors.push(Error {
            severity: crate::error::Severity::Warning,
            ..e
        });
    }

    /// Reports an error; it fails the declaration being checked.
    pub fn error(&mut self, e: Error) {
        if let Some(current) = self.in_progress.last() {
            self.tainted.insert(current.clone());
        }
        self.errors.push(e);
    }

    /// `None` once an error has been reported while checking the current declaration, or it
    /// refers to one that failed: a declaration checker writes `c.stop_if_failed()?` where it
    /// has reported every independent mistake and later checks would only repeat them.
    pub fn stop_if_failed(&self) -> Option<()> {
        match self.in_progress.last() {
            Some(current) if self.tainted.contains(current) => None,
            _ => Some(()),
        }
    }

    /// Fails the current declaration without a message of its own: it refers to one that
    /// failed, whose error is already reported.
    fn fail_silently(&mut self) {
        if let Some(current) = self.in_progress.last() {
            self.tainted.insert(current.clone());
        }
    }

    /// Reports the errors of a set of independent checks, all of them; `None` when there was
    /// any, so that `c.report_all(problems)?` stops a declaration that failed one.
    pub fn report_all(&mut self, problems: Vec<Error>) -> Option<()> {
        if problems.is_empty() {
            return Some(());
        }
        for e in problems {
            self.error(e);
        }
        None
    }

    pub fn next_binder(&mut self) -> usize {
        self.binders += 1;
        self.binders
    }

    pub(crate) fn global_names(&self) -> Vec<String> {
        self.globals.keys().cloned().collect()
    }

    /// Whether a global name is a `param`.
    pub(crate) fn is_param(&self, name: &str) -> bool {
        matches!(
            self.globals.get(name),
            Some(Global::Const { param: true, .. })
        )
    }

    pub(crate) fn global_kind(&self, name: &str) -> Option<String> {
        self.globals.get(name).map(|g| g.what())
    }

    /// The value of a global name, or `None` if the name is not global. `Some(None)` means an
    /// error was already reported.
    pub(crate) fn global_value(&mut self, id: &Ident) -> Option<Option<Val>> {
        let g = *self.globals.get(&id.name)?;
        Some(match g {
            Global::Const { .. } => self.const_value(id).map(Val::C),
            Global::Index { value, .. } => {
                let mut sc = Scope::default();
                match self.eval_const(value, &mut sc) {
                    Some(Value::Range(lo, hi)) => Some(Val::C(Value::Range(lo, hi))),
                    Some(other) => {
                        self.error(
                            Error::new(
                                codes::INDEX_TYPE,
                                "an index must be a range `lo..hi`",
                                value.span,
                            )
                            .label(format!("found {}", other.describe())),
                        );
                        None
                    }
                    None => None,
                }
            }
            Global::Decl(d) => Some(Val::C(Value::Ref(d.kind, d.name.name.clone()))),
        })
    }

    fn const_value(&mut self, id: &Ident) -> Option<Value> {
        let Some(Global::Const {
            name, unit, value, ..
        }) = self.globals.get(&id.name).copied()
        else {
            return None;
        };
        match self.consts.get(&id.name) {
            Some(ConstState::Done(v)) => return (**v).clone(),
            Some(ConstState::InProgress) => {
                self.error(
                    Error::new(
                        codes::RECURSIVE,
                        format!("the value of `{}` depends on itself", id.name),
                        id.span,
                    )
                    .label("used while it is being computed")
                    .secondary(name.span, "defined here"),
                );
                self.consts
                    .insert(id.name.clone(), ConstState::Done(Box::new(None)));
                return None;
            }
            None => {}
        }
        self.consts.insert(id.name.clone(), ConstState::InProgress);
        let mut sc = Scope::default();
        // A constant is checked on its own, whatever expression first used it (a divisor, a
        // problem).
        let outer = (
            std::mem::take(&mut self.in_divisor),
            self.problem_kinds.take(),
        );
        let mut v = self.eval_const(value, &mut sc);
        (self.in_divisor, self.problem_kinds) = outer;
        if let (Some(u), Some(Value::Num(n))) = (unit, &v) {
            if let Some(si) = self.resolve_unit(u) {
                if si.dim != n.dim {
                    self.error(
                        Error::new(
                            codes::DECLARED_UNIT,
                            format!(
                                "`{}` is declared in {} but its value is in {}",
                                id.name, si.dim, n.dim
                            ),
                            value.span,
                        )
                        .label(format!("in {}", n.dim))
                        .secondary(u.span, format!("declared in {}", si.dim)),
                    );
                    v = None;
                }
            }
        }
        if matches!(self.consts.get(&id.name), Some(ConstState::Done(v)) if v.is_none()) {
            v = None;
        }
        self.consts
            .insert(id.name.clone(), ConstState::Done(Box::new(v.clone())));
        v
    }

    fn check_decl(&mut self, d: &'a Decl) {
        if self.checked.contains(&d.name.name) || self.failed.contains(&d.name.name) {
            return;
        }
        self.in_progress.push(d.name.name.clone());
        let built = items::check_item(self, d);
        self.in_progress.pop();
        // An error reported while checking a declaration fails it, whatever it returned.
        if built.is_none() || self.tainted.contains(&d.name.name) {
            self.failed.insert(d.name.name.clone());
        } else {
            self.checked.insert(d.name.name.clone());
        }
    }

    /// Resolves `e` as a reference to a declaration of `kind`, checking it first if needed.
    /// `None` (after an error, or silently if the item itself failed) when it is not one.
    pub fn expect_ref(&mut self, e: &Expr, kind: DeclKind) -> Option<String> {
        let ExprKind::Name(id) = &e.kind else {
            self.error(
                Error::new(
                    codes::NAME_EXPECTED,
                    format!(
                        "expected the name of {} {}",
                        article(kind.word()),
                        kind.word()
                    ),
                    e.span,
                )
                .label("not a name"),
            );
            return None;
        };
        match self.globals.get(&id.name).copied() {
            Some(Global::Decl(d)) if d.kind == kind => {
                if self.in_progress.contains(&id.name) {
                    self.error(
                        Error::new(
                            codes::RECURSIVE,
                            format!("`{}` refers to itself", id.name),
                            id.span,
                        )
                        .label("used inside its own definition"),
                    );
                    return None;
                }
                self.check_decl(d);
                if self.failed.contains(&id.name) {
                    self.fail_silently();
                    return None;
                }
                Some(id.name.clone())
            }
            Some(g) => {
                self.error(
                    Error::new(
                        codes::WRONG_KIND,
                        format!(
                            "expected {} {}, found {}",
                            article(kind.word()),
                            kind.word(),
                            g.what()
                        ),
                        id.span,
                    )
                    .label(format!("`{}` is {}", id.name, g.what()))
                    .secondary(g.span(), "declared here"),
                );
                None
            }
            None => {
                let same_kind: Vec<&str> = self
                    .globals
                    .iter()
                    .filter(|(_, g)| matches!(g, Global::Decl(d) if d.kind == kind))
                    .map(|(k, _)| k.as_str())
                    .collect();
                let hint = crate::base::suggest::closest(&id.name, same_kind)
                    .map(|s| format!("did you mean `{s}`?"));
                self.error(
                    Error::new(
                        codes::UNDEFINED,
                        format!("cannot find {} `{}`", kind.word(), id.name),
                        id.span,
                    )
                    .label("not defined")
                    .help_opt(hint),
                );
                None
            }
        }
    }

    /// The span of the declaration named `name`.
    pub fn decl_span(&self, name: &str) -> Option<Span> {
        self.globals.get(name).map(|g| g.span())
    }
}

/// Arguments bound to parameter names.
pub struct Bound<'e> {
    pub args: BTreeMap<String, &'e Expr>,
    pub spans: BTreeMap<String, Span>,
}

impl<'e> Bound<'e> {
    pub fn get(&self, k: &str) -> Option<&'e Expr> {
        self.args.get(k).copied()
    }
}

/// A constructor's parameters: (name, required).
pub type Signature = &'static [(&'static str, bool)];
type Sig<'s> = &'s [(&'s str, bool)];

impl Checker<'_> {
    /// Binds positional and keyword arguments to `sig`, reporting unknown, duplicate, missing
    /// and surplus arguments.
    pub fn bind<'e>(
        &mut self,
        func: &Ident,
        args: &'e [Arg],
        sig: Sig,
        call_span: Span,
    ) -> Option<Bound<'e>> {
        let mut out = Bound {
            args: BTreeMap::new(),
            spans: BTreeMap::new(),
        };
        let mut problems: Vec<Error> = Vec::new();
        let mut positional = 0;
        // Parameters that an unknown argument was probably meant to be; not reported missing.
        let mut suggested: Vec<String> = Vec::new();
        for a in args {
            let ArgValue::Expr(e) = &a.value else {
                problems.push(
                    Error::new(
                        codes::BINDER,
                        format!("`{}` does not bind an index", func.name),
                        a.span,
                    )
                    .label("unexpected binder"),
                );
                continue;
            };
            let name: &str = match &a.name {
                None => {
                    if out.args.len() > positional || positional >= sig.len() {
                        let msg = if positional >= sig.len() {
                            format!("`{}` takes at most {} arguments", func.name, sig.len())
                        } else {
                            "positional arguments must come before named ones".to_string()
                        };
                        problems.push(
                            Error::new(codes::TOO_MANY_ARGS, msg, a.span)
                                .label("unexpected argument"),
                        );
                        continue;
                    }
                    positional += 1;
                    sig[positional - 1].0
                }
                Some(n) => match sig.iter().find(|(s, _)| *s == n.name) {
                    Some((s, _)) => s,
                    None => {
                        let close =
                            crate::base::suggest::closest(&n.name, sig.iter().map(|(s, _)| *s));
                        suggested.extend(close.clone());
                        let hint = close.map(|s| format!("did you mean `{s}`?"));
                        let all: Vec<String> = sig.iter().map(|(s, _)| format!("`{s}`")).collect();
                        problems.push(
                            Error::new(
                                codes::UNKNOWN_ARG,
                                format!("`{}` has no parameter `{}`", func.name, n.name),
                                n.span,
                            )
                            .label("unknown parameter")
                            .note(format!("its parameters are {}", all.join(", ")))
                            .help_opt(hint),
                        );
                        continue;
                    }
                },
            };
            if let Some(prev) = out.spans.get(name) {
                problems.push(
                    Error::new(
                        codes::DUPLICATE_ARG,
                        format!("`{name}` is given twice"),
                        a.span,
                    )
                    .label("given again here")
                    .secondary(*prev, "first given here"),
                );
                continue;
            }
            out.args.insert(name.to_string(), e);
            out.spans.insert(name.to_string(), a.span);
        }
        let missing: Vec<String> = sig
            .iter()
            .filter(|(n, req)| {
                *req && !out.args.contains_key(*n) && !suggested.iter().any(|s| s == n)
            })
            .map(|(n, _)| format!("`{n}`"))
            .collect();
        if !missing.is_empty() {
            problems.push(
                Error::new(
                    codes::MISSING_ARG,
                    format!(
                        "`{}` is missing {} {}",
                        func.name,
                        if missing.len() == 1 {
                            "argument"
                        } else {
                            "arguments"
                        },
                        missing.join(", ")
                    ),
                    func.span,
                )
                .label(format!("missing {}", missing.join(", ")))
                .secondary(call_span, "in this call"),
            );
        }
        self.report_all(problems).map(|()| out)
    }
}
