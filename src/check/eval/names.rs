//! Names and fields: locals, binders, parameters and globals by name, and `a.b` paths.

use super::builtins::Builtin;
use super::{Scope, ScopeKind, Sym, Ty, Val};
use crate::check::value::{Num, Value};
use crate::check::Checker;
use crate::error::{codes, Error};
use crate::ir::{self, IndexExpr};
use crate::syntax::ast::{Expr, ExprKind, Ident, Span};
use crate::units;

impl Checker<'_> {
    pub(super) fn eval_name(&mut self, id: &Ident, sc: &mut Scope) -> Option<Val> {
        if let Some((_, v)) = sc.unrolled.iter().rev().find(|(n, _)| *n == id.name) {
            return Some(Val::C(Value::Num(Num::scalar(*v as f64))));
        }
        if let Some((_, bid, _, _)) = sc.binders.iter().rev().find(|(n, ..)| *n == id.name) {
            return Some(Val::I(IndexExpr {
                constant: 0,
                terms: vec![(*bid, 1)],
            }));
        }
        if let Some(v) = sc.vars.iter().find(|v| v.name == id.name) {
            if sc.context == ScopeKind::Constant {
                self.error(
                    Error::new(
                        codes::NOT_CONSTANT,
                        format!("`{}` is not a constant", id.name),
                        id.span,
                    )
                    .label("a variable cannot appear here")
                    .secondary(v.span, "declared here"),
                );
                return None;
            }
            if v.shape.len() > 2 && !std::mem::take(&mut sc.indexing) {
                self.error(
                    Error::new(
                        codes::INDEX_COUNT,
                        format!(
                            "`{}` has {} indices and is used element by element",
                            id.name,
                            v.shape.len()
                        ),
                        id.span,
                    )
                    .label("not a vector or matrix")
                    .secondary(v.span, "declared here")
                    .help(format!(
                        "index it, e.g. `{}[{}]`",
                        id.name,
                        vec!["1"; v.shape.len()].join(", ")
                    )),
                );
                return None;
            }
            return Some(Val::S(Sym {
                e: ir::Expr::Var { var: v.id },
                ty: v.ty.clone(),
            }));
        }
        if let Some(f) = sc.fields.as_mut() {
            if let Some(s) = f.local(id) {
                return Some(Val::S(s));
            }
        }
        if self.is_param(&id.name) {
            if let Some(var) = sc.fields.as_mut().and_then(|f| f.param_slot(&id.name)) {
                let n = match self.global_value(id)?? {
                    Val::C(Value::Num(n)) => n,
                    _ => return None,
                };
                if !n.m.is_scalar() {
                    self.error(
                        Error::new(
                            codes::WRONG_RANK,
                            format!("parameter `{}` is not a number", id.name),
                            id.span,
                        )
                        .label("a flowsheet uses parameters that are numbers"),
                    );
                    return None;
                }
                return Some(Val::S(Sym {
                    e: ir::Expr::Var { var },
                    ty: Ty::scalar(n.dim, n.absolute),
                }));
            }
        }
        if let Some(v) = self.global_value(id) {
            return v;
        }
        let mut names: Vec<String> = sc.vars.iter().map(|v| v.name.clone()).collect();
        names.extend(sc.binders.iter().map(|b| b.0.clone()));
        names.extend(self.global_names());
        if let Some(f) = sc.fields.as_ref() {
            names.extend(f.names());
        }
        let hint = if Builtin::from_name(&id.name).is_some() {
            Some(format!(
                "`{}` is a function; call it with arguments",
                id.name
            ))
        } else if units::lookup(&id.name).is_some() && !names.contains(&id.name) {
            Some(format!(
                "`{}` is a unit: a unit sticks to its number, with no spaces around `/` or `*` (`3 m^3/h`)",
                id.name
            ))
        } else {
            crate::base::suggest::closest(&id.name, names.iter().map(String::as_str))
                .map(|s| format!("did you mean `{s}`?"))
        };
        self.error(
            Error::new(
                codes::UNDEFINED,
                format!("cannot find `{}` in this scope", id.name),
                id.span,
            )
            .label("not defined")
            .help_opt(hint),
        );
        None
    }

    pub(super) fn eval_field(
        &mut self,
        base: &Expr,
        name: &Ident,
        span: Span,
        sc: &mut Scope,
    ) -> Option<Val> {
        // `a.b.c`: a path of names, which the resolver may know.
        if let ExprKind::Field { .. } = &base.kind {
            let mut path = vec![name];
            let mut e = base;
            loop {
                match &e.kind {
                    ExprKind::Field { base, name } => {
                        path.push(name);
                        e = base;
                    }
                    ExprKind::Name(n) => {
                        path.push(n);
                        break;
                    }
                    _ => {
                        path.clear();
                        break;
                    }
                }
            }
            path.reverse();
            if path.len() >= 3 {
                if let Some(f) = sc.fields.as_deref_mut() {
                    if let Some(r) = f.path(&path) {
                        return match r {
                            Ok(s) => Some(Val::S(s)),
                            Err(e) => {
                                self.error(e);
                                None
                            }
                        };
                    }
                }
            }
        }
        if let ExprKind::Name(b) = &base.kind {
            if let Some(f) = sc.fields.as_deref_mut() {
                if let Some(r) = f.field(b, name) {
                    return match r {
                        Ok(s) => Some(Val::S(s)),
                        Err(e) => {
                            self.error(e);
                            None
                        }
                    };
                }
            }
        }
        match self.eval(base, sc)? {
            Val::C(Value::Record(fields)) => match fields.iter().find(|(k, _)| *k == name.name) {
                Some((_, v)) => Some(Val::C(v.clone())),
                None => {
                    let hint = crate::base::suggest::closest(
                        &name.name,
                        fields.iter().map(|(k, _)| k.as_str()),
                    )
                    .map(|s| format!("did you mean `{s}`?"));
                    self.error(
                        Error::new(
                            codes::UNKNOWN_FIELD,
                            format!("no field `{}` in this record", name.name),
                            name.span,
                        )
                        .label("unknown field")
                        .help_opt(hint),
                    );
                    None
                }
            },
            other => {
                let what = self.describe_val(&other);
                self.error(
                    Error::new(
                        codes::UNKNOWN_FIELD,
                        format!("{what} has no field `{}`", name.name),
                        span,
                    )
                    .label("no fields here"),
                );
                None
            }
        }
    }
}
