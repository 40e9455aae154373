//! Literals: numbers with their units, records and matrices of constants.

use super::{plural, Scope, Val};
use crate::check::value::{Num, Value};
use crate::check::Checker;
use crate::error::{codes, Error};
use crate::ir::Matrix;
use crate::syntax::ast::{Expr, Ident, Span, UnitExpr};
use crate::units::{self, Dim, UnitError};

impl Checker<'_> {
    /// A number, with its unit if written, in SI.
    pub(super) fn eval_number(
        &mut self,
        value: f64,
        unit: Option<&UnitExpr>,
        span: Span,
    ) -> Option<Val> {
        if !value.is_finite() {
            let label = if value.is_nan() {
                "too small for a 64-bit float: it would be 0"
            } else {
                "too large for a 64-bit float"
            };
            self.error(Error::new(codes::NOT_FINITE, "number out of range", span).label(label));
            return None;
        }
        match unit {
            None => Some(Val::C(Value::Num(Num::scalar(value)))),
            Some(u) => {
                let si = self.resolve_unit(u)?;
                Some(Val::C(Value::Num(Num {
                    m: Matrix::scalar(si.to_si(value)),
                    dim: si.dim,
                    absolute: si.absolute,
                })))
            }
        }
    }

    /// A record of constants; a field given twice is reported and the first kept.
    pub(super) fn eval_record(&mut self, fields: &[(Ident, Expr)], sc: &mut Scope) -> Option<Val> {
        let mut out: Vec<(String, Value)> = Vec::new();
        for (k, v) in fields {
            let val = self.eval_const(v, sc);
            if let Some(prev) = fields.iter().find(|(k2, _)| {
                k2.name == k.name && k2.span != k.span && k2.span.start < k.span.start
            }) {
                self.error(
                    Error::new(
                        codes::SET_TWICE,
                        format!("field `{}` is given twice", k.name),
                        k.span,
                    )
                    .label("given again here")
                    .secondary(prev.0.span, "first given here"),
                );
                continue;
            }
            if let Some(val) = val {
                out.push((k.name.clone(), val));
            }
        }
        Some(Val::C(Value::Record(out)))
    }

    /// `c +- h`, or `+- h` about zero: an interval of constants in one dimension.
    pub(super) fn eval_interval(
        &mut self,
        c: Option<&Expr>,
        h: &Expr,
        span: Span,
        sc: &mut Scope,
    ) -> Option<Val> {
        let half = self.eval_num(h, sc)?;
        let centre = match c {
            Some(c) => self.eval_num(c, sc)?,
            None => Num {
                m: Matrix::scalar(0.0),
                dim: half.dim,
                absolute: false,
            },
        };
        if centre.dim != half.dim {
            self.error(
                Error::new(
                    codes::DIMENSION,
                    format!(
                        "the centre is in {} but the half-width in {}",
                        centre.dim, half.dim
                    ),
                    span,
                )
                .label("centre and half-width differ in dimension"),
            );
            return None;
        }
        if half.absolute {
            self.error(
                Error::new(
                    codes::TEMPERATURE,
                    "the half-width of an interval cannot be an absolute temperature",
                    h.span,
                )
                .label("an absolute temperature")
                .help("write it as a difference, e.g. `+- 5 delta_K`"),
            );
            return None;
        }
        if half.m.data.iter().any(|x| *x < 0.0) {
            self.error(
                Error::new(
                    codes::NEGATIVE,
                    "the half-width of an interval must not be negative",
                    h.span,
                )
                .label("negative half-width"),
            );
            return None;
        }
        Some(Val::C(Value::Interval(centre, half)))
    }

    pub fn resolve_unit(&mut self, u: &crate::syntax::ast::UnitExpr) -> Option<units::SiUnit> {
        match units::resolve(u) {
            Ok(si) => Some(si),
            Err(UnitError::Unknown {
                factor,
                symbol,
                suggestion,
            }) => {
                let f = &u.factors[factor];
                // A power written without `^` (`m3`), a gauge pressure (`psig`).
                let digits = symbol.trim_start_matches(|c: char| !c.is_ascii_digit());
                let stem = &symbol[..symbol.len() - digits.len()];
                let hint = if !stem.is_empty()
                    && !digits.is_empty()
                    && digits.chars().all(|c| c.is_ascii_digit())
                    && units::lookup(stem).is_some()
                {
                    Some(format!("powers are written with `^`: `{stem}^{digits}`"))
                } else if let Some(base) = symbol
                    .strip_suffix('g')
                    .filter(|b| ["psi", "bar", "kPa", "MPa", "Pa", "atm"].contains(b))
                {
                    Some(format!("a gauge pressure is not a unit: write the absolute pressure in `{base}` (gauge plus the atmosphere's)"))
                } else {
                    suggestion.map(|s| format!("did you mean `{s}`?"))
                };
                self.error(
                    Error::new(
                        codes::UNKNOWN_UNIT,
                        format!("unknown unit `{symbol}`"),
                        f.span,
                    )
                    .label("not a unit aro knows")
                    .help_opt(hint),
                );
                None
            }
            Err(UnitError::AffineMisuse { factor, symbol }) => {
                let f = &u.factors[factor];
                self.error(
                    Error::new(codes::TEMPERATURE, format!("`{symbol}` is an offset temperature scale and cannot take a prefix or a power"), f.span)
                        .label("offset scale used in a compound unit")
                        .help("write the unit with `K` (or `delta_degC` for a difference)"),
                );
                None
            }
            Err(UnitError::BadExponent { factor }) => {
                self.error(
                    Error::new(
                        codes::EXPONENT,
                        "unit exponent out of range",
                        u.factors[factor].span,
                    )
                    .label("exponents must be small integers or fractions"),
                );
                None
            }
        }
    }

    pub(super) fn eval_matrix(
        &mut self,
        rows: &[Vec<Expr>],
        span: Span,
        sc: &mut Scope,
    ) -> Option<Val> {
        let mut problems: Vec<Error> = Vec::new();
        let mut elements: Vec<Vec<Option<(Value, Span)>>> = Vec::new();
        for row in rows {
            let mut r = Vec::new();
            for el in row {
                r.push(match self.eval(el, sc) {
                    Some(Val::C(v)) => Some((v, el.span)),
                    Some(other) => {
                        let what = self.describe_val(&other);
                        problems.push(
                            Error::new(
                                codes::NOT_CONSTANT,
                                "matrix elements must be constants",
                                el.span,
                            )
                            .label(what),
                        );
                        None
                    }
                    None => None,
                });
            }
            elements.push(r);
        }
        self.report_all(problems)?;
        let vals: Vec<Vec<(Value, Span)>> = elements
            .into_iter()
            .map(|r| r.into_iter().collect::<Option<Vec<_>>>())
            .collect::<Option<Vec<_>>>()?;
        let all_refs = vals
            .iter()
            .flatten()
            .all(|(v, _)| matches!(v, Value::Ref(..) | Value::Str(_) | Value::Record(_)));
        if all_refs && vals.iter().flatten().next().is_some() {
            return Some(Val::C(Value::List(
                vals.into_iter().flatten().map(|(v, _)| v).collect(),
            )));
        }
        let cols = vals.first().map_or(0, |r| r.len());
        for (i, r) in vals.iter().enumerate().skip(1) {
            if r.len() != cols {
                let sp = rows[i].first().map_or(span, |f| {
                    f.span.to(rows[i].last().map_or(f.span, |l| l.span))
                });
                self.error(
                    Error::new(
                        codes::RAGGED_MATRIX,
                        format!(
                            "row {} has {} but row 1 has {}",
                            i + 1,
                            plural(r.len(), "element"),
                            cols
                        ),
                        sp,
                    )
                    .label(plural(r.len(), "element"))
                    .secondary(
                        rows[0].first().map_or(span, |f| {
                            f.span.to(rows[0].last().map_or(f.span, |l| l.span))
                        }),
                        plural(cols, "element"),
                    ),
                );
                return None;
            }
        }
        let mut data = Vec::new();
        let mut dim: Option<(Dim, bool, Span)> = None;
        for (v, sp) in vals.iter().flatten() {
            match v {
                Value::Num(n) if n.m.is_scalar() => {
                    match &dim {
                        None => dim = Some((n.dim, n.absolute, *sp)),
                        Some((d, _, first)) if *d != n.dim => {
                            self.error(
                                Error::new(
                                    codes::DIMENSION,
                                    format!(
                                        "matrix elements must share one dimension, found {} and {}",
                                        d, n.dim
                                    ),
                                    *sp,
                                )
                                .label(format!("in {}", n.dim))
                                .secondary(*first, format!("in {d}")),
                            );
                            return None;
                        }
                        _ => {}
                    }
                    data.push(n.m.data[0]);
                }
                other => {
                    self.error(
                        Error::new(codes::TYPE, "matrix elements must be scalars", *sp)
                            .label(other.describe()),
                    );
                    return None;
                }
            }
        }
        let (dim, absolute) = dim.map_or((Dim::NONE, false), |(d, a, _)| (d, a));
        Some(Val::C(Value::Num(Num {
            m: Matrix {
                rows: vals.len(),
                cols,
                data,
            },
            dim,
            absolute,
        })))
    }
}
