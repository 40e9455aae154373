//! The names a flowsheet's expressions see: its streams, blocks, parameters and outputs, and
//! those of the flowsheets it uses as blocks; and the quantities a spec, calculator or study can
//! set.

use super::{dim, KG_PER_S, MOL_PER_S, PA, W};
use crate::check::eval::{FieldResolver, Scope, ScopeKind, Sym, Ty, Val};
use crate::check::Checker;
use crate::error::{codes, Error};
use crate::flowsheet::units;
use crate::ir::{self, Flowsheet, Quantity, StreamAttr, UnitOp};
use crate::syntax::ast::{Expr, Ident, Span};
use crate::units::Dim;

/// The streams and blocks of a flowsheet, for `s.T` and `B1.duty` in its expressions.
pub(super) struct FlowNames {
    pub(super) streams: Vec<(String, Span)>,
    pub(super) blocks: Vec<(String, UnitOp)>,
    pub(super) components: Vec<(String, f64)>,
    pub(super) outputs: Vec<String>,
    /// The flowsheet's own parameters: name, dimension, absolute temperature.
    pub(super) params: Vec<(String, Dim, bool)>,
    /// Per block, the parameters it has (given or by default): which of a mode group it uses.
    pub(super) given: Vec<Vec<String>>,
    pub(super) quantities: Vec<Quantity>,
    /// Flowsheets used as blocks, for `F1.H.duty` and `F1.mid.T` before they are flattened.
    pub(super) subs: Vec<SubNames>,
    /// The energy streams (`stream q: W`), by name.
    pub(super) energy: Vec<String>,
    /// A study's statistics over its samples; `None` where statistics cannot appear.
    pub(super) statistics: Option<Vec<ir::Statistic>>,
}

/// What a flowsheet used as a block shows its parent: its own streams and blocks (under their
/// names in the child) and its interface streams with the parent's streams they are bound to.
pub(super) struct SubNames {
    pub(super) name: String,
    pub(super) streams: Vec<String>,
    pub(super) ports: Vec<(String, Option<String>)>,
    pub(super) blocks: Vec<(String, UnitOp)>,
    pub(super) outputs: Vec<(String, Dim)>,
    /// Its own streams with feed conditions.
    pub(super) feeds: Vec<String>,
    /// Per block, what it is given (as `FlowNames::given`).
    pub(super) given: Vec<Vec<String>>,
    /// Its energy streams.
    pub(super) energy: Vec<String>,
}

/// The index of a quantity whose stream or block a flowsheet used as a block adds when it is
/// flattened; the name is resolved then.
pub(super) const UNRESOLVED: usize = usize::MAX;

/// The slot of a block quantity before [`resolve_slots`](super::slots::resolve_slots) gives it
/// its own.
pub(super) const UNRESOLVED_SLOT: ir::BlockField = ir::BlockField::Param(usize::MAX);

impl FlowNames {
    pub(super) fn slot(&mut self, q: Quantity) -> usize {
        match self.quantities.iter().position(|x| *x == q) {
            Some(i) => i,
            None => {
                self.quantities.push(q);
                self.quantities.len() - 1
            }
        }
    }

    /// The component of this name, by its index among the model's components.
    pub(super) fn component(&self, name: &str) -> Option<ir::Id<ir::Component>> {
        self.components
            .iter()
            .position(|(n, _)| n == name)
            .map(|i| ir::Id::new(i, name))
    }

    /// A stream attribute as written (`T`, `x_SO2`), with its dimension and whether it is an
    /// absolute temperature.
    pub(super) fn stream_attr(&self, attr: &str) -> Option<(StreamAttr, Dim, bool)> {
        Some(match attr {
            "T" => (StreamAttr::T, Dim::base(3), true),
            "P" => (StreamAttr::P, dim(PA), false),
            "mass_flow" => (StreamAttr::MassFlow, dim(KG_PER_S), false),
            "molar_flow" => (StreamAttr::MolarFlow, dim(MOL_PER_S), false),
            "vapor_fraction" => (StreamAttr::VaporFraction, Dim::NONE, false),
            "enthalpy_flow" => (StreamAttr::EnthalpyFlow, dim(W), false),
            a => {
                if let Some(c) = self.component(a) {
                    (StreamAttr::ComponentFlow(c), dim(MOL_PER_S), false)
                } else if let Some(c) = a.strip_prefix("x_").and_then(|n| self.component(n)) {
                    (StreamAttr::MoleFraction(c), Dim::NONE, false)
                } else if let Some(c) = a.strip_prefix("w_").and_then(|n| self.component(n)) {
                    (StreamAttr::MassFraction(c), Dim::NONE, false)
                } else {
                    return None;
                }
            }
        })
    }

    fn attr_names(&self) -> Vec<String> {
        let mut v: Vec<String> = [
            "T",
            "P",
            "mass_flow",
            "molar_flow",
            "vapor_fraction",
            "enthalpy_flow",
        ]
        .map(String::from)
        .to_vec();
        for (c, _) in &self.components {
            v.push(c.clone());
            v.push(format!("x_{c}"));
            v.push(format!("w_{c}"));
        }
        v
    }
}

impl FieldResolver for FlowNames {
    fn statistic(
        &mut self,
        kind: ir::StatKind,
        expr: ir::Expr,
        p: f64,
    ) -> Option<Result<usize, &'static str>> {
        let stats = self.statistics.as_ref()?;
        if stats.iter().any(|st| expr.vars().contains(&st.slot)) {
            return Some(Err("another statistic"));
        }
        let k = stats.len();
        let slot = self.slot(Quantity::output(format!("#statistic{k}")));
        self.statistics.as_mut()?.push(ir::Statistic {
            slot,
            kind,
            expr,
            p,
        });
        Some(Ok(slot))
    }
    fn path(&mut self, path: &[&Ident]) -> Option<Result<Sym, Error>> {
        let (field, bases) = path.split_last()?;
        let joined = bases
            .iter()
            .map(|i| i.name.as_str())
            .collect::<Vec<_>>()
            .join(".");
        let span = bases[0].span.to(bases[bases.len() - 1].span);
        // A qualified name of this flowsheet (a flattened one's `F1.H`).
        let qualified = Ident {
            name: joined.clone(),
            span,
        };
        if let Some(r) = self.field(&qualified, field) {
            return Some(r);
        }
        let sub = self.subs.iter().position(|x| x.name == bases[0].name)?;
        let rest = bases[1..]
            .iter()
            .map(|i| i.name.as_str())
            .collect::<Vec<_>>()
            .join(".");
        let sn = &self.subs[sub];
        if let Some((port, bound)) = sn.ports.iter().find(|(p, _)| *p == rest) {
            return Some(Err(Error::new(
                codes::NESTED_PATH,
                format!("`{joined}` is an interface stream of `{}`", sn.name),
                span,
            )
            .label("bound to a stream of this flowsheet")
            .help(match bound {
                Some(b) => format!(
                    "write `{b}.{}`: `{port}` is this flowsheet's `{b}`",
                    field.name
                ),
                None => format!("`{port}` is not bound here"),
            })));
        }
        if sn.energy.contains(&rest) {
            return Some(if field.name == "power" {
                let var = self.slot(Quantity::Stream {
                    stream: ir::Id::new(UNRESOLVED, joined),
                    attribute: StreamAttr::Power,
                });
                Ok(Sym {
                    e: ir::Expr::Var { var },
                    ty: Ty::scalar(dim(W), false),
                })
            } else {
                Err(Error::new(
                    codes::STREAM_ATTRIBUTE,
                    format!("energy stream `{joined}` has only `power`"),
                    field.span,
                )
                .label("not an attribute of an energy stream"))
            });
        }
        if sn.streams.contains(&rest) && field.name == "power" {
            return Some(Err(Error::new(
                codes::STREAM_ATTRIBUTE,
                format!("`{joined}` is a stream of material; `power` belongs to energy streams"),
                field.span,
            )
            .label("not an attribute of a material stream")));
        }
        if sn.streams.contains(&rest) {
            return Some(match self.stream_attr(&field.name) {
                Some((attribute, dm, absolute)) => {
                    let var = self.slot(Quantity::Stream {
                        stream: ir::Id::new(UNRESOLVED, joined),
                        attribute,
                    });
                    Ok(Sym {
                        e: ir::Expr::Var { var },
                        ty: Ty::scalar(dm, absolute),
                    })
                }
                None => Err(Error::new(
                    codes::STREAM_ATTRIBUTE,
                    format!("a stream has no attribute `{}`", field.name),
                    field.span,
                )
                .label("unknown stream attribute")),
            });
        }
        if let Some((_, unit)) = sn.blocks.iter().find(|(b, _)| *b == rest) {
            let unit = unit.clone();
            return Some(
                match unit
                    .params
                    .iter()
                    .chain(unit.results.iter())
                    .find(|p| p.name == field.name)
                {
                    Some(p) => {
                        let var = self.slot(Quantity::Block {
                            block: ir::Id::new(UNRESOLVED, joined),
                            field: field.name.clone(),
                            slot: UNRESOLVED_SLOT,
                        });
                        Ok(Sym {
                            e: ir::Expr::Var { var },
                            ty: Ty::scalar(p.dim, p.absolute),
                        })
                    }
                    None => Err(Error::new(
                        codes::UNKNOWN_FIELD,
                        format!(
                            "block `{joined}` (a `{}`) has no parameter or result `{}`",
                            unit.name, field.name
                        ),
                        field.span,
                    )
                    .label("unknown field")),
                },
            );
        }
        let known: Vec<&str> = sn
            .streams
            .iter()
            .map(String::as_str)
            .chain(sn.blocks.iter().map(|b| b.0.as_str()))
            .collect();
        let hint = crate::base::suggest::closest(&rest, known.iter().copied())
            .map(|s| format!("did you mean `{}.{s}`?", sn.name));
        Some(Err(Error::new(
            codes::NESTED_PATH,
            format!(
                "flowsheet block `{}` has no stream or block `{rest}`",
                sn.name
            ),
            span,
        )
        .label("not in the flowsheet used as this block")
        .help_opt(hint)))
    }

    fn field(&mut self, base: &Ident, field: &Ident) -> Option<Result<Sym, Error>> {
        // A named output of a flowsheet used as a block, `F1.heat`.
        if let Some(sn) = self.subs.iter().find(|x| x.name == base.name) {
            let name = format!("{}.{}", base.name, field.name);
            if let Some((_, dm)) = sn.outputs.iter().find(|(o, _)| *o == field.name) {
                let dm = *dm;
                let var = self.slot(Quantity::output(name));
                return Some(Ok(Sym {
                    e: ir::Expr::Var { var },
                    ty: Ty::scalar(dm, false),
                }));
            }
            if !sn.streams.contains(&field.name) && !sn.blocks.iter().any(|b| b.0 == field.name) {
                return Some(Err(Error::new(
                    codes::NESTED_PATH,
                    format!(
                        "flowsheet block `{}` has no output `{}`",
                        base.name, field.name
                    ),
                    field.span,
                )
                .label("not an output of the flowsheet used as this block")
                .help(
                    "reach its streams and blocks with `F.stream.T` and `F.block.duty`",
                )));
            }
            return Some(Err(Error::new(
                codes::BARE_PATH,
                format!(
                    "`{name}` is a stream or block of `{}`: name one of its attributes",
                    base.name
                ),
                field.span,
            )
            .label("needs an attribute")
            .help(format!("for example `{name}.T` or `{name}.duty`"))));
        }
        if let Some(index) = self.streams.iter().position(|(s, _)| *s == base.name) {
            let energy = self.energy.contains(&base.name);
            if energy || field.name == "power" {
                return Some(if energy && field.name == "power" {
                    let var = self.slot(Quantity::Stream {
                        stream: ir::Id::new(index, base.name.clone()),
                        attribute: StreamAttr::Power,
                    });
                    Ok(Sym {
                        e: ir::Expr::Var { var },
                        ty: Ty::scalar(dim(W), false),
                    })
                } else if energy {
                    Err(Error::new(
                        codes::STREAM_ATTRIBUTE,
                        format!("energy stream `{}` has only `power`", base.name),
                        field.span,
                    )
                    .label("not an attribute of an energy stream")
                    .help(format!("write `{}.power`", base.name)))
                } else {
                    Err(Error::new(
                        codes::STREAM_ATTRIBUTE,
                        format!("`{}` is a stream of material; `power` belongs to energy streams (`stream q: W`)", base.name),
                        field.span,
                    )
                    .label("not an attribute of a material stream"))
                });
            }
            return Some(match self.stream_attr(&field.name) {
                Some((attribute, dm, absolute)) => {
                    let var = self.slot(Quantity::Stream {
                        stream: ir::Id::new(index, base.name.clone()),
                        attribute,
                    });
                    Ok(Sym {
                        e: ir::Expr::Var { var },
                        ty: Ty::scalar(dm, absolute),
                    })
                }
                None => {
                    let names = self.attr_names();
                    let hint = crate::base::suggest::closest(
                        &field.name,
                        names.iter().map(String::as_str),
                    )
                    .map(|s| format!("did you mean `{s}`?"));
                    Err(Error::new(codes::STREAM_ATTRIBUTE, format!("a stream has no attribute `{}`", field.name), field.span)
                        .label("unknown stream attribute")
                        .note("streams have `T`, `P`, `mass_flow`, `molar_flow`, `vapor_fraction`, `enthalpy_flow`, and per component `C` (molar flow), `x_C` and `w_C` (mole and mass fractions)")
                        .help_opt(hint))
                }
            });
        }
        let index = self.blocks.iter().position(|(b, _)| *b == base.name)?;
        let (_, unit) = self.blocks[index].clone();
        Some(
            match unit
                .params
                .iter()
                .chain(unit.results.iter())
                .find(|p| p.name == field.name)
            {
                Some(p) => {
                    let var = self.slot(Quantity::Block {
                        block: ir::Id::new(index, base.name.clone()),
                        field: field.name.clone(),
                        slot: UNRESOLVED_SLOT,
                    });
                    Ok(Sym {
                        e: ir::Expr::Var { var },
                        ty: Ty::scalar(p.dim, p.absolute),
                    })
                }
                None => {
                    let hint = crate::base::suggest::closest(
                        &field.name,
                        unit.params
                            .iter()
                            .chain(unit.results.iter())
                            .map(|p| p.name.as_str()),
                    )
                    .map(|s| format!("did you mean `{s}`?"));
                    Err(Error::new(
                        codes::UNKNOWN_FIELD,
                        format!(
                            "block `{}` (a `{}`) has no parameter or result `{}`",
                            base.name, unit.name, field.name
                        ),
                        field.span,
                    )
                    .label("unknown field")
                    .secondary(unit.span, format!("`{}` declared here", unit.name))
                    .help_opt(hint))
                }
            },
        )
    }

    fn names(&self) -> Vec<String> {
        self.streams
            .iter()
            .map(|s| s.0.clone())
            .chain(self.blocks.iter().map(|b| b.0.clone()))
            .chain(self.outputs.iter().cloned())
            .chain(self.params.iter().map(|p| p.0.clone()))
            .collect()
    }

    fn local(&mut self, id: &Ident) -> Option<Sym> {
        let (_, dm, absolute) = self.params.iter().find(|p| p.0 == id.name)?.clone();
        let var = self.slot(Quantity::param(id.name.clone()));
        Some(Sym {
            e: ir::Expr::Var { var },
            ty: Ty::scalar(dm, absolute),
        })
    }

    fn param_slot(&mut self, name: &str) -> Option<usize> {
        Some(self.slot(Quantity::param(name)))
    }
}

/// A quantity that a spec, calculator or study can set: a block parameter or a feed attribute.
pub(super) fn settable(
    c: &mut Checker,
    e: &Expr,
    names: &mut FlowNames,
    feeds: &[String],
) -> Option<(Quantity, Dim, bool)> {
    let mut sc = Scope {
        fields: Some(names),
        context: ScopeKind::Flowsheet,
        ..Default::default()
    };
    let v = c.eval(e, &mut sc)?;
    let Val::S(Sym {
        e: ir::Expr::Var { var },
        ty,
    }) = v
    else {
        c.error(Error::new(codes::NAME_EXPECTED, "expected a block parameter or a feed attribute, such as `B1.T_out` or `air.mass_flow`", e.span).label("not a settable quantity"));
        return None;
    };
    let q = names.quantities[var].clone();
    match &q {
        // Inside a flowsheet used as a block: a parameter of one of its blocks, or one of its
        // own feeds.
        Quantity::Block { block, field, .. } if block.index == UNRESOLVED => {
            let found = names.subs.iter().find_map(|sn| {
                let k = sn
                    .blocks
                    .iter()
                    .position(|(b, _)| format!("{}.{b}", sn.name) == block.name)?;
                Some((sn.blocks[k].1.clone(), sn.given[k].clone()))
            });
            let Some((unit, given)) = found else {
                return Some((q, ty.dim, ty.absolute));
            };
            if unit.results.iter().any(|r| r.name == *field) {
                c.error(Error::new(codes::SET_COMPUTED, format!("`{block}.{field}` is a result the unit computes; it cannot be varied or set"), e.span).label("a computed result").help("vary one of the unit's parameters instead"));
                return None;
            }
            if let Some(group) = units::signature(unit.implementation).group(field) {
                if !given.contains(field) {
                    let mode = group
                        .iter()
                        .find(|g| given.iter().any(|x| x == *g))
                        .copied()
                        .unwrap_or("another parameter");
                    c.error(Error::new(codes::SET_COMPUTED, format!("`{block}.{field}` is computed: block `{block}` is set by `{mode}`"), e.span).label("computed in this block's mode").help(format!("a block's mode is the parameter it is given: give `{block}` `{field}` instead of `{mode}` to vary it")));
                    return None;
                }
            }
        }
        Quantity::Stream { stream, attribute } if stream.index == UNRESOLVED => {
            let feed = names.subs.iter().any(|sn| {
                sn.feeds
                    .iter()
                    .any(|f| format!("{}.{f}", sn.name) == stream.name)
            });
            if !feed || !feed_settable(attribute) {
                c.error(Error::new(codes::SET_COMPUTED, format!("`{stream}.{attribute}` is computed by the flowsheet; only feed conditions and block parameters can be varied or set"), e.span).label("a computed stream value").help("vary the parameter of the block that makes this stream"));
                return None;
            }
        }
        Quantity::Block { block, field, .. } => {
            let unit = &names.blocks.get(block.index)?.1;
            if unit.results.iter().any(|r| r.name == *field) {
                c.error(Error::new(codes::SET_COMPUTED, format!("`{block}.{field}` is a result the unit computes; it cannot be varied or set"), e.span).label("a computed result").help("vary one of the unit's parameters instead"));
                return None;
            }
            let given = names.given.get(block.index)?;
            if let Some(group) = units::signature(unit.implementation).group(field) {
                if !given.contains(field) {
                    let mode = group
                        .iter()
                        .find(|g| given.iter().any(|x| x == *g))
                        .copied()
                        .unwrap_or("another parameter");
                    c.error(Error::new(codes::SET_COMPUTED, format!("`{block}.{field}` is computed: block `{block}` is set by `{mode}`"), e.span).label("computed in this block's mode").help(format!("a block's mode is the parameter it is given: give `{block}` `{field}` instead of `{mode}` to vary it")));
                    return None;
                }
            }
        }
        Quantity::Stream { stream, attribute }
            if !feeds.iter().any(|f| *f == stream.name) || !feed_settable(attribute) =>
        {
            c.error(Error::new(codes::SET_COMPUTED, format!("`{stream}.{attribute}` is computed by the flowsheet; only feed conditions and block parameters can be varied or set"), e.span).label("a computed stream value").help("vary the parameter of the block that makes this stream"));
            return None;
        }
        _ => {}
    }
    Some((q, ty.dim, ty.absolute))
}

/// The attributes of a feed a study, spec or calculator may set: its temperature, pressure,
/// flow and any component's fraction (the others renormalised).
fn feed_settable(a: &StreamAttr) -> bool {
    matches!(
        a,
        StreamAttr::T
            | StreamAttr::P
            | StreamAttr::MassFlow
            | StreamAttr::MolarFlow
            | StreamAttr::MoleFraction(_)
            | StreamAttr::MassFraction(_)
    )
}

pub(super) fn flow_expr(c: &mut Checker, e: &Expr, names: &mut FlowNames) -> Option<Sym> {
    let mut sc = Scope {
        fields: Some(names),
        context: ScopeKind::Flowsheet,
        ..Default::default()
    };
    let v = c.eval(e, &mut sc)?;
    c.lift(v, e.span)
}

/// The dimension of a named flowsheet output, recorded when the flowsheet was checked.
pub(super) fn output_dim(c: &Checker, fs: &Flowsheet, name: &str) -> Dim {
    c.output_dims
        .get(&(fs.name.clone(), name.to_string()))
        .copied()
        .unwrap_or(Dim::NONE)
}
