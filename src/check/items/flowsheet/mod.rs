//! Components, unit operations, flowsheets and studies.

mod blocks;
mod components;
mod distributions;
mod feeds;
mod flatten;
mod flowsheets;
mod names;
mod settings;
mod slots;
mod studies;
mod units;

pub(super) use components::check_component;
pub(super) use flowsheets::check_flowsheet;
pub(crate) use slots::resolve_params;
pub(super) use studies::check_study;
pub(super) use units::check_unit;

use crate::check::Checker;
use crate::error::{codes, Error};
use crate::syntax::ast::{Decl, DeclBody};
use crate::units::Dim;

fn dim(e: [i64; 8]) -> Dim {
    Dim::from_ints(e)
}
const KG_PER_MOL: [i64; 8] = [0, 1, 0, 0, -1, 0, 0, 0];
const J_PER_MOL: [i64; 8] = [2, 1, -2, 0, -1, 0, 0, 0];
const PA: [i64; 8] = [-1, 1, -2, 0, 0, 0, 0, 0];
const KG_PER_S: [i64; 8] = [0, 1, -1, 0, 0, 0, 0, 0];
const MOL_PER_S: [i64; 8] = [0, 0, -1, 0, 1, 0, 0, 0];
const W: [i64; 8] = [2, 1, -3, 0, 0, 0, 0, 0];

fn block_of<'d>(c: &mut Checker, d: &'d Decl) -> Option<&'d [crate::syntax::ast::Stmt]> {
    match &d.body {
        DeclBody::Block(s) => Some(s),
        DeclBody::Expr(e) => {
            c.error(
                Error::new(
                    codes::DECLARATION_FORM,
                    format!("a {} is declared with a block `{{ ... }}`", d.kind.word()),
                    e.span,
                )
                .label("expected a block"),
            );
            None
        }
    }
}
