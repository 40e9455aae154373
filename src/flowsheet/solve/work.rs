//! The working state of a solve: the streams, feeds, block parameters and results as the
//! passes change them, how the flowsheet's quantities are read and set, and the tears packed
//! into the vectors the accelerators work on.

use super::node::{node_names, Node};
use super::params::ParamValues;
use super::solution::{slot_value, LoopReport};
use super::topology::{energy_ports_of, graph_of, graph_ports, ports_of, EnergyPorts};
use super::Options;
use crate::flowsheet::graph;
use crate::flowsheet::thermo::{Thermo, T_REF};
use crate::flowsheet::units::{self, Layout, Params};
use crate::flowsheet::{Feed, FlowError, NoRest, Phase, StreamState};
use crate::ir::{self, BlockField, Flowsheet, Model, Quantity, StreamAttr};

/// The working state of a solve.
pub(super) struct Work<'a> {
    pub(super) m: &'a Model,
    pub(super) fs: &'a Flowsheet,
    pub(super) th: &'a Thermo,
    pub(super) opt: &'a Options,
    pub(super) plan: Vec<graph::Component>,
    /// Per block, its inlet and outlet streams in the implementation's port order.
    pub(super) ports: Vec<(Vec<usize>, Vec<usize>)>,
    /// Per block, its connected energy ports.
    pub(super) energy: Vec<EnergyPorts>,
    /// The power of each energy stream, W (zero for streams of material).
    pub(super) power: Vec<f64>,
    pub(super) streams: Vec<StreamState>,
    pub(super) feeds: Vec<Option<Feed>>,
    /// Per block, its parameters by slot.
    pub(super) params: Vec<Params>,
    /// Per block, its results by slot (empty until it is computed).
    pub(super) results: Vec<Vec<f64>>,
    /// Per block, the names of its slots.
    pub(super) layouts: Vec<Layout>,
    pub(super) loops: Vec<LoopReport>,
    pub(super) evaluations: usize,
    /// Per block, its last inlets, parameters and what it computed from them: a unit is a
    /// function of its inlets and parameters, so a block whose inputs have not changed bit
    /// for bit (the gas train inside the acid circuits' loop, whose towers give it back the
    /// same gas) is not evaluated again.
    pub(super) memo: Vec<Option<(Vec<StreamState>, Params, units::Evaluated)>>,
    /// Block evaluations answered from `memo`.
    pub(super) reused: usize,
    /// The design specs' Jacobian (scaled residuals over the varied quantities) from the last
    /// Newton step, carried to a solve warm-started from this one.
    pub(super) spec_jacobian: Option<Vec<Vec<f64>>>,
    /// Flowsheet solves the specs asked for.
    pub(super) spec_evaluations: usize,
    pub(super) unit_seconds: f64,
    /// Parameter values: the model's and the flowsheet's own.
    pub(super) param_values: ParamValues,
    /// Per stream, the feed attributes set directly (a study's point, a spec, a calculator;
    /// bits of [`pin_of`]): a feed written over parameters no longer recomputes them.
    pub(super) pinned: Vec<u8>,
}

/// The bit of a feed attribute in [`Work::pinned`]: T, P, the flow, the composition.
fn pin_of(a: &StreamAttr) -> u8 {
    match a {
        StreamAttr::T => 1,
        StreamAttr::P => 2,
        StreamAttr::MassFlow | StreamAttr::MolarFlow => 4,
        StreamAttr::MoleFraction(_) | StreamAttr::MassFraction(_) => 8,
        StreamAttr::VaporFraction
        | StreamAttr::EnthalpyFlow
        | StreamAttr::Power
        | StreamAttr::ComponentFlow(_) => 0,
    }
}

/// How a quantity is named in messages: `stream.attribute`, `block.field` or its name.
pub(super) fn describe(fs: &Flowsheet, q: &Quantity) -> String {
    match q {
        Quantity::Stream { stream, attribute } => format!("{}.{attribute}", stream.name),
        Quantity::Block { block, field, .. } => format!("{}.{field}", block.name),
        Quantity::Output { name, .. } | Quantity::Param { name, .. } => {
            let _ = fs;
            name.clone()
        }
    }
}

impl<'a> Work<'a> {
    /// The state before the first pass: feeds and estimates in their streams, each block's
    /// parameters by slot, and the calculation order (`known_plan` when a warm start brings
    /// it) with a report for each of its loops.
    pub(super) fn new(
        m: &'a Model,
        fs: &'a Flowsheet,
        th: &'a Thermo,
        opt: &'a Options,
        known_plan: Option<&[graph::Component]>,
    ) -> Result<Work<'a>, FlowError> {
        let n = m.components.len();
        let ports = ports_of(m, fs);
        let p_default = fs
            .streams
            .iter()
            .filter_map(|s| s.feed.as_ref().map(|f| f.pressure))
            .fold(101_325.0, f64::max);
        let feeds: Vec<Option<Feed>> = fs
            .streams
            .iter()
            .map(|s| s.feed.as_ref().map(|f| Feed::new(f, m)))
            .collect();
        for (f, s) in feeds.iter().zip(&fs.streams) {
            if let Some(f) = f {
                f.check_phase(m)
                    .map_err(|e| FlowError::new(e.to_string()).at(s.span, "this feed"))?;
            }
        }
        let mut streams = Vec::with_capacity(fs.streams.len());
        for (f, s) in feeds.iter().zip(&fs.streams) {
            streams.push(match (f, &s.estimate) {
                (Some(f), _) => f.state(m),
                (None, Some(e)) => {
                    let e = Feed::new(e, m);
                    e.check_phase(m)
                        .map_err(|x| FlowError::new(x.to_string()).at(s.span, "this estimate"))?;
                    e.state(m)
                }
                (None, None) => StreamState::empty(n, T_REF, p_default),
            });
        }
        let layouts: Vec<Layout> = fs
            .blocks
            .iter()
            .map(|b| units::layout(&m[b.unit]))
            .collect();
        let mut params = Vec::with_capacity(fs.blocks.len());
        for (b, l) in fs.blocks.iter().zip(&layouts) {
            let mut p = Params::empty(l.params.len());
            for (name, v) in &b.params {
                let Some(i) = l.params.iter().position(|x| x == name) else {
                    return Err(FlowError::new(format!(
                        "block `{}` has a parameter `{name}` its unit does not declare",
                        b.name
                    ))
                    .at(b.span, "this block"));
                };
                p.set_values(i, &v.data);
            }
            params.push(p);
        }
        let energy = energy_ports_of(m, fs);
        let g = graph_of(fs, &graph_ports(&ports, &energy));
        // Tears named in the solver settings first, then the streams with an estimate.
        let mut preferred: Vec<usize> = opt
            .preferred_tears
            .iter()
            .filter_map(|name| fs.streams.iter().position(|s| &s.name == name))
            .collect();
        for (k, s) in fs.streams.iter().enumerate() {
            if s.estimate.is_some() && !preferred.contains(&k) {
                preferred.push(k);
            }
        }
        // The plan depends on the flowsheet and the options alone: a solve warm-started from
        // one of the same flowsheet reuses it.
        let plan = match known_plan {
            Some(p) => Ok(p.to_vec()),
            None => g.plan(&preferred),
        }
        .map_err(|e| match e {
            graph::GraphError::NoStreamInCycle { nodes } => FlowError::new(format!(
                "a loop through {} carries no stream to tear: a calculator sets what it reads",
                node_names(fs, &nodes)
            )),
        })?;
        let mut loops = Vec::new();
        for c in &plan {
            if !c.tears.is_empty() {
                loops.push(LoopReport {
                    blocks: c.order.iter().map(|&v| Node::of(v, fs).name(fs)).collect(),
                    tears: c
                        .tears
                        .iter()
                        .map(|&s| fs.streams[s].name.clone())
                        .collect(),
                    cycles: c.cycles,
                    minimal_tears: c.exact,
                    converged: false,
                    iterations: 0,
                    total_iterations: 0,
                    history: vec![],
                });
            }
        }
        let mut w = Work {
            m,
            fs,
            th,
            opt,
            plan,
            ports,
            power: vec![0.0; fs.streams.len()],
            energy,
            streams,
            feeds,
            params,
            results: vec![Vec::new(); fs.blocks.len()],
            layouts,
            loops,
            evaluations: 0,
            memo: vec![None; fs.blocks.len()],
            reused: 0,
            spec_jacobian: None,
            spec_evaluations: 0,
            unit_seconds: 0.0,
            param_values: ParamValues::new(m, fs),
            pinned: vec![0; fs.streams.len()],
        };
        w.refresh_feeds()?;
        Ok(w)
    }

    /// Evaluates the feed conditions written over parameters (`FeedSpec::live`) at the
    /// parameters' present values; a value that is not physical (a negative flow or fraction,
    /// a temperature or pressure at or below zero, fractions that do not sum to one) is an
    /// error at the feed.
    pub(super) fn refresh_feeds(&mut self) -> Result<(), FlowError> {
        for s in 0..self.fs.streams.len() {
            let Some(spec) = &self.fs.streams[s].feed else {
                continue;
            };
            if spec.live.is_empty() {
                continue;
            }
            let stream = &self.fs.streams[s];
            let bad = |what: String| {
                FlowError::new(format!("feed `{}`: {what}", stream.name))
                    .at(stream.span, "this feed")
            };
            let mut comp: Vec<(usize, f64)> = Vec::new();
            let mut basis = spec.fraction_basis;
            let mut sets = Vec::new();
            let pinned = self.pinned[s];
            for (attr, e) in &spec.live {
                if pinned & pin_of(attr) != 0 {
                    continue;
                }
                let v = self
                    .expr(e)
                    .map_err(|err| bad(format!("`{attr}` cannot be computed: {}", err.message)))?;
                let ok = v.is_finite()
                    && match attr {
                        StreamAttr::T | StreamAttr::P => v > 0.0,
                        StreamAttr::MassFlow
                        | StreamAttr::MolarFlow
                        | StreamAttr::VaporFraction
                        | StreamAttr::EnthalpyFlow
                        | StreamAttr::Power
                        | StreamAttr::ComponentFlow(_)
                        | StreamAttr::MoleFraction(_)
                        | StreamAttr::MassFraction(_) => v >= 0.0,
                    };
                if !ok {
                    return Err(bad(format!(
                        "`{attr}` is {} at the parameters' present values, which is not physical",
                        crate::base::fmt::fmt_number(v)
                    )));
                }
                match attr {
                    StreamAttr::MoleFraction(c) => comp.push((c.index, v)),
                    StreamAttr::MassFraction(c) => {
                        basis = ir::Basis::Mass;
                        comp.push((c.index, v));
                    }
                    StreamAttr::T
                    | StreamAttr::P
                    | StreamAttr::MassFlow
                    | StreamAttr::MolarFlow
                    | StreamAttr::VaporFraction
                    | StreamAttr::EnthalpyFlow
                    | StreamAttr::Power
                    | StreamAttr::ComponentFlow(_) => sets.push((attr.clone(), v)),
                }
            }
            let total: f64 = comp.iter().map(|c| c.1).sum();
            if !comp.is_empty() && (total - 1.0).abs() > 1e-6 {
                return Err(bad(format!(
                    "its fractions sum to {} at the parameters' present values, not 1 (write one of them as the balance, `N2: 1 - y - 0.05`)",
                    crate::base::fmt::fmt_number(total)
                )));
            }
            let Some(f) = &mut self.feeds[s] else {
                continue;
            };
            for (attr, v) in &sets {
                // T, P and flows are always settable.
                let _ = f.set(attr, *v, self.m);
            }
            if !comp.is_empty() {
                f.set_composition(basis, &comp);
            }
            f.check_phase(self.m)
                .map_err(|e| FlowError::new(e.to_string()).at(stream.span, "this feed"))?;
            self.streams[s] = f.state(self.m);
        }
        Ok(())
    }

    /// The value of a flowsheet quantity.
    pub(super) fn quantity(&self, q: &Quantity) -> Result<f64, FlowError> {
        match q {
            Quantity::Stream {
                stream,
                attribute: StreamAttr::Power,
            } => Ok(self.power[stream.index]),
            Quantity::Stream { stream, attribute } => {
                self.streams[stream.index].attribute(attribute, self.m, self.th)
            }
            Quantity::Block { block, field, slot } => {
                slot_value(&self.params, &self.results, block.index, *slot).ok_or_else(|| {
                    FlowError::new(format!(
                        "`{}.{field}` has no value: the block has not been computed",
                        block.name
                    ))
                })
            }
            Quantity::Output { name, output } => {
                let (_, e) = self
                    .fs
                    .outputs
                    .get(*output)
                    .ok_or_else(|| FlowError::new(format!("no output `{name}`")))?;
                self.expr(e)
            }
            Quantity::Param { name, param } => self
                .param_values
                .get(*param)
                .ok_or_else(|| FlowError::new(format!("no parameter `{name}`"))),
        }
    }

    /// The value of an expression over the flowsheet's quantities.
    pub(super) fn expr(&self, e: &ir::Expr) -> Result<f64, FlowError> {
        let mut slots = vec![f64::NAN; self.fs.quantities.len()];
        for v in e.vars() {
            slots[v] = self.quantity(&self.fs.quantities[v])?;
        }
        ir::eval::value(e, &slots).map_err(|err| FlowError::new(err.to_string()))
    }

    /// Sets a settable quantity (a feed attribute or a block parameter).
    pub(super) fn set(&mut self, q: &Quantity, v: f64) -> Result<(), FlowError> {
        match q {
            Quantity::Stream { stream, attribute } => {
                if let Some(f) = &mut self.feeds[stream.index] {
                    f.set(attribute, v, self.m).map_err(|why| {
                        let reason = match why {
                            NoRest::Nothing => {
                                "the feed holds no other component to make up the rest"
                            }
                            NoRest::OutOfRange => "a fraction lies in [0, 1]",
                        };
                        FlowError::new(format!(
                            "`{}` cannot be set to {}: {reason}",
                            describe(self.fs, q),
                            crate::base::fmt::fmt_number(v)
                        ))
                        .at(self.fs.streams[stream.index].span, "this feed")
                    })?;
                    // Set directly, the attribute no longer follows what the feed wrote.
                    self.pinned[stream.index] |= pin_of(attribute);
                    self.streams[stream.index] = f.state(self.m);
                }
            }
            Quantity::Block { block, slot, .. } => match slot {
                BlockField::Param(i) => self.params[block.index].set(*i, v),
                // The checker refuses to set a result.
                BlockField::Result(_) => {}
            },
            Quantity::Param { param, .. } => {
                self.param_values.set(*param, v);
                self.refresh_feeds()?;
            }
            Quantity::Output { .. } => {}
        }
        Ok(())
    }

    pub(super) fn get(&self, q: &Quantity) -> Result<f64, FlowError> {
        match q {
            Quantity::Stream { stream, attribute } => match &self.feeds[stream.index] {
                Some(f) => f.get(attribute, self.m).ok_or_else(|| {
                    FlowError::new(format!("`{}` cannot be set", describe(self.fs, q)))
                }),
                None => Err(FlowError::new(format!("`{}` is not a feed", stream.name))),
            },
            Quantity::Block { .. } | Quantity::Output { .. } | Quantity::Param { .. } => {
                self.quantity(q)
            }
        }
    }

    pub(super) fn pack(&self, tears: &[usize]) -> Vec<f64> {
        let mut x = Vec::new();
        for &s in tears {
            let st = &self.streams[s];
            if self.fs.streams[s].energy {
                // An energy stream: its power where a temperature would be.
                x.extend(std::iter::repeat_n(0.0, st.flows.len()));
                x.extend([self.power[s], 1.0, 0.0]);
                continue;
            }
            x.extend_from_slice(&st.flows);
            x.push(st.t);
            x.push(st.p);
            x.push(st.vf);
        }
        x
    }

    pub(super) fn unpack(&mut self, tears: &[usize], x: &[f64]) {
        let n = self.m.components.len();
        for (k, &s) in tears.iter().enumerate() {
            let c = &x[k * (n + 3)..(k + 1) * (n + 3)];
            if self.fs.streams[s].energy {
                self.power[s] = c[n];
                continue;
            }
            let st = &mut self.streams[s];
            st.flows.copy_from_slice(&c[..n]);
            st.t = c[n];
            st.p = c[n + 1];
            st.vf = c[n + 2];
            // A tear first estimated as pure water (water or steam by IAPWS-IF97) whose iterate
            // now holds another species is a liquid or a vapour by its vapour fraction, as the
            // unit that makes it labels it: IF97 cannot price a solution.
            if st.phase == Phase::Water && st.total() > 0.0 && !self.th.is_water(&st.flows) {
                (st.phase, st.vf) = if st.vf < 0.5 {
                    (Phase::Liquid, 0.0)
                } else {
                    (Phase::Vapour, 1.0)
                };
            }
        }
    }

    /// Largest scaled difference between two packed tear vectors.
    pub(super) fn residual(&self, x: &[f64], g: &[f64]) -> f64 {
        let n = self.m.components.len();
        let mut worst: f64 = 0.0;
        for (a, b) in x.chunks(n + 3).zip(g.chunks(n + 3)) {
            let total = a[..n].iter().sum::<f64>().max(b[..n].iter().sum::<f64>());
            for i in 0..n {
                let d = (a[i] - b[i]).abs();
                if d.is_nan() {
                    return f64::INFINITY;
                }
                if d > 0.0 {
                    worst = worst.max(if total > 0.0 {
                        d / total
                    } else {
                        f64::INFINITY
                    });
                }
            }
            // T and P relative (a power, in the T slot of an energy stream, relative to at
            // least 1 W).
            for i in [n, n + 1] {
                let d = (a[i] - b[i]).abs();
                if d.is_nan() {
                    return f64::INFINITY;
                }
                if d > 0.0 {
                    worst = worst.max(d / a[i].abs().max(b[i].abs()).max(1.0));
                }
            }
            // The vapour fraction, absolutely (it lies in [0, 1]).
            let d = (a[n + 2] - b[n + 2]).abs();
            if d.is_nan() {
                return f64::INFINITY;
            }
            worst = worst.max(d);
        }
        worst
    }

    /// Keeps an accelerated tear physical: flows >= 0 (and zero where the units give zero), T and
    /// P positive, vapour fraction in [0, 1].
    pub(super) fn clamp(&self, tears: &[usize], x: &mut [f64], g: &[f64]) {
        let n = self.m.components.len();
        for (k, (c, gc)) in x.chunks_mut(n + 3).zip(g.chunks(n + 3)).enumerate() {
            if self.fs.streams[tears[k]].energy {
                // A power may have either sign.
                if c[n].is_nan() {
                    c[n] = gc[n];
                }
                continue;
            }
            // A species the units leave out of a stream stays out (an accelerator couples the
            // variables and would give it a trace).
            for (v, gv) in c[..n].iter_mut().zip(&gc[..n]) {
                if *v < 0.0 || *gv == 0.0 {
                    *v = 0.0;
                }
            }
            for i in [n, n + 1] {
                if c[i].is_nan() || c[i] <= 0.0 {
                    c[i] = gc[i];
                }
            }
            c[n + 2] = if c[n + 2].is_nan() {
                gc[n + 2]
            } else {
                c[n + 2].clamp(0.0, 1.0)
            };
        }
    }
}
