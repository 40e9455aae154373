//! A flowsheet's settings: `solver.NAME = value`, and the units of the stream table and the
//! outputs, `table.COLUMN = unit`.

use super::names::FlowNames;
use super::{dim, KG_PER_S, MOL_PER_S, PA};
use crate::base::fmt::fmt_number;
use crate::check::Checker;
use crate::error::{codes, Error};
use crate::ir::{self};
use crate::syntax::ast::{Expr, ExprKind, Ident};
use crate::units::Dim;
use std::collections::BTreeMap;

/// `table.COLUMN = unit`: the unit a stream-table column is shown in, written as a unit
/// (`degC`, `bar`, `t/h`, `kmol/h`).
pub(super) const STREAM_COLUMNS: [&str; 4] = ["T", "P", "molar_flow", "mass_flow"];

/// `table.T = degC` (a column of the stream table) or `table.profit = USD/day` (an output):
/// the unit reports show it in. `outputs` holds each output's dimension and whether it is an
/// absolute temperature.
pub(super) fn table_unit(
    c: &mut Checker,
    column: &Ident,
    value: &Expr,
    outputs: Option<&BTreeMap<String, (Dim, bool)>>,
) -> Option<ir::TableUnit> {
    let (want, absolute) = match column.name.as_str() {
        "T" => (Dim::base(3), true),
        "P" => (dim(PA), false),
        "molar_flow" => (dim(MOL_PER_S), false),
        "mass_flow" => (dim(KG_PER_S), false),
        other => match outputs.and_then(|o| o.get(other)) {
            Some((d, a)) => (*d, *a),
            None => {
                let known: Vec<&str> = STREAM_COLUMNS
                    .iter()
                    .copied()
                    .chain(
                        outputs
                            .into_iter()
                            .flat_map(|o| o.keys().map(String::as_str)),
                    )
                    .collect();
                let hint = crate::base::suggest::closest(other, known)
                    .map(|s| format!("did you mean `{s}`?"));
                c.error(
                    Error::new(
                        codes::UNKNOWN_SETTING,
                        format!("the stream table has no column `{other}`, and the flowsheet no output `{other}`"),
                        column.span,
                    )
                    .label("unknown column")
                    .note("the stream table's columns with units are `T`, `P`, `molar_flow`, `mass_flow`; an output is shown in a unit by `table.name = unit`")
                    .help_opt(hint),
                );
                return None;
            }
        },
    };
    // The value is a unit written as an expression of unit symbols.
    fn factors(e: &Expr, sign: i32, out: &mut Vec<crate::syntax::ast::UnitFactor>) -> bool {
        use crate::syntax::ast::BinOp;
        match &e.kind {
            ExprKind::Name(id) => {
                out.push(crate::syntax::ast::UnitFactor {
                    symbol: id.name.clone(),
                    num: sign,
                    den: 1,
                    span: id.span,
                });
                true
            }
            ExprKind::Binary(BinOp::Mul, a, b) => factors(a, sign, out) && factors(b, sign, out),
            ExprKind::Binary(BinOp::Div, a, b) => factors(a, sign, out) && factors(b, -sign, out),
            ExprKind::Binary(BinOp::Pow, a, b) => match (&a.kind, &b.kind) {
                (ExprKind::Name(id), ExprKind::Number { value, unit: None })
                    if value.fract() == 0.0 =>
                {
                    out.push(crate::syntax::ast::UnitFactor {
                        symbol: id.name.clone(),
                        num: sign * (*value as i32),
                        den: 1,
                        span: id.span,
                    });
                    true
                }
                _ => false,
            },
            _ => false,
        }
    }
    let mut fs = Vec::new();
    if !factors(value, 1, &mut fs) {
        c.error(
            Error::new(
                codes::NAME_EXPECTED,
                "expected a unit, such as `degC`, `bar` or `t/h`",
                value.span,
            )
            .label("not a unit"),
        );
        return None;
    }
    let u = crate::syntax::ast::UnitExpr {
        factors: fs,
        span: value.span,
    };
    let si = c.resolve_unit(&u)?;
    if si.dim != want || (want.is_temperature() && si.absolute != absolute) {
        c.error(
            Error::new(
                codes::DISPLAY_UNIT,
                format!(
                    "{} `{}` is in {}, but `{u}` is in {}",
                    if STREAM_COLUMNS.contains(&column.name.as_str()) {
                        "column"
                    } else {
                        "output"
                    },
                    column.name,
                    want,
                    si.dim
                ),
                value.span,
            )
            .label("a unit of another quantity"),
        );
        return None;
    }
    Some(ir::TableUnit {
        column: column.name.clone(),
        unit: u.to_string(),
        scale: si.scale,
        // Shown values v give SI = v scale + offset (the unit's own offset is added before
        // its scale).
        offset: si.offset * si.scale,
        output: !STREAM_COLUMNS.contains(&column.name.as_str()),
        dim: Some(want),
    })
}

const SOLVER_SETTINGS: [&str; 8] = [
    "tolerance",
    "max_iterations",
    "accelerator",
    "wegstein_bounds",
    "tear",
    "spec_tolerance",
    "spec_max_iterations",
    "specs",
];

/// `solver.NAME = value` in a flowsheet.
pub(super) fn solver_setting(
    c: &mut Checker,
    name: &Ident,
    value: &Expr,
    names: &FlowNames,
    out: &mut ir::SolverSettings,
) {
    let tolerance = |c: &mut Checker, what: &str| -> Option<f64> {
        let v = c.scalar_of(value, what, &Dim::NONE, false)?;
        if !(v > 0.0 && v < 1.0) {
            c.error(
                Error::new(
                    codes::VALUE,
                    format!("{what} must be between 0 and 1, found {v}"),
                    value.span,
                )
                .label("not a relative tolerance"),
            );
            return None;
        }
        Some(v)
    };
    match name.name.as_str() {
        "tolerance" => out.tolerance = tolerance(c, "`solver.tolerance`"),
        "spec_tolerance" => out.spec_tolerance = tolerance(c, "`solver.spec_tolerance`"),
        "max_iterations" => out.max_iterations = c.count_of(value, "`solver.max_iterations`", 1),
        "spec_max_iterations" => {
            out.spec_max_iterations = c.count_of(value, "`solver.spec_max_iterations`", 1)
        }
        "specs" => match &value.kind {
            ExprKind::Name(m) if m.name == "around" => out.specs_with_tears = Some(false),
            ExprKind::Name(m) if m.name == "with_tears" => out.specs_with_tears = Some(true),
            _ => {
                c.error(
                    Error::new(
                        codes::UNKNOWN_OPTION,
                        "`solver.specs` is `around` (each spec around the converged flowsheet) or `with_tears` (the specs and the tears in one iteration)",
                        value.span,
                    )
                    .label("not `around` or `with_tears`"),
                );
            }
        },
        "accelerator" => {
            let a = match &value.kind {
                ExprKind::Name(m) => Some(m.name.clone()),
                _ => c.string_of(value, "`solver.accelerator`"),
            };
            if let Some(a) = a {
                match ir::Accelerator::from_name(&a) {
                    Some(acc) => out.accelerator = Some(acc),
                    None => {
                        c.error(
                            Error::new(
                                codes::UNKNOWN_OPTION,
                                format!("unknown accelerator `{a}`"),
                                value.span,
                            )
                            .label("expected `broyden`, `wegstein` or `direct`"),
                        );
                    }
                }
            }
        }
        "wegstein_bounds" => {
            let Some(v) = c.vector_of(
                value,
                "`solver.wegstein_bounds`",
                Some(2),
                &Dim::NONE,
                false,
                None,
            ) else {
                return;
            };
            if !(v[0] < v[1] && v[1] < 1.0) {
                c.error(
                    Error::new(
                        codes::NOT_INCREASING,
                        format!(
                            "Wegstein's bounds must satisfy q_min < q_max < 1, found [{}, {}]",
                            fmt_number(v[0]),
                            fmt_number(v[1])
                        ),
                        value.span,
                    )
                    .label("not a bound on q")
                    .note("q < 0 accelerates, 0 < q < 1 damps; the default is [-5, 0]"),
                );
                return;
            }
            out.wegstein_bounds = Some((v[0], v[1]));
        }
        "tear" => {
            let items: Vec<&Expr> = match &value.kind {
                ExprKind::Matrix(rows) => rows.iter().flatten().collect(),
                _ => vec![value],
            };
            for it in items {
                let ExprKind::Name(sid) = &it.kind else {
                    c.error(
                        Error::new(
                            codes::STREAM_LIST,
                            "`solver.tear` lists stream names",
                            it.span,
                        )
                        .label("not a stream"),
                    );
                    continue;
                };
                match names.streams.iter().position(|(s, _)| *s == sid.name) {
                    Some(i) => out.tears.push(ir::Id::new(i, sid.name.clone())),
                    None => {
                        let hint = crate::base::suggest::closest(
                            &sid.name,
                            names.streams.iter().map(|(s, _)| s.as_str()),
                        )
                        .map(|s| format!("did you mean `{s}`?"));
                        c.error(
                            Error::new(
                                codes::UNKNOWN_STREAM,
                                format!("cannot find stream `{}`", sid.name),
                                sid.span,
                            )
                            .label("not a stream of this flowsheet")
                            .help_opt(hint),
                        );
                    }
                }
            }
        }
        other => {
            let hint = crate::base::suggest::closest(other, SOLVER_SETTINGS)
                .map(|s| format!("did you mean `{s}`?"));
            c.error(
                Error::new(
                    codes::UNKNOWN_SETTING,
                    format!("the flowsheet solver has no setting `{other}`"),
                    name.span,
                )
                .label("unknown setting")
                .note(format!(
                    "the settings are {}",
                    SOLVER_SETTINGS.map(|s| format!("`{s}`")).join(", ")
                ))
                .help_opt(hint),
            );
        }
    }
}
