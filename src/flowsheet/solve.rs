//! Sequential-modular convergence: the flowsheet's components in calculation order, tears
//! converged by direct substitution, bounded Wegstein or Broyden, calculators run in
//! dependency order on every pass, design specs solved around the whole flowsheet (Brent's
//! method for one, a bounded Newton iteration on finite differences for several), and a
//! warm start from a previous solution.

use super::equations;
use super::graph::{self, Edge, Graph};
use super::thermo::{Thermo, T_REF};
use super::units::{self, Layout, Params, Slot};
use super::{Feed, FlowError, StreamState};
use crate::base::fmt::fmt_number;
use crate::ir::{self, BlockField, Flowsheet, Model, Quantity, StreamAttr};
use crate::numerics::{
    self,
    fixed_point::{self, Accelerator, InverseJacobian},
};
use serde::Serialize;
use std::collections::BTreeMap;

/// How tear streams are updated between passes.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum Method {
    /// x <- g(x).
    Direct,
    /// Per variable `x <- q x + (1 - q) g(x)`, `q = s / (s - 1)` from the secant slope `s`,
    /// clamped to `[q_min, q_max]`.
    Wegstein { q_min: f64, q_max: f64 },
    /// Broyden's (good) method on `g(x) - x`, starting from direct substitution.
    Broyden,
}

/// Solver settings; every one has a default.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Options {
    pub method: Method,
    /// Tear tolerance: every component flow within `rtol` of the stream's total flow, T and P
    /// within `rtol` relative.
    pub rtol: f64,
    pub max_iter: usize,
    /// Spec tolerance, relative to the larger of the target and its value.
    pub spec_rtol: f64,
    pub spec_max_iter: usize,
    /// Streams to tear when several tear sets are equally good.
    pub preferred_tears: Vec<String>,
    /// Solve the design specs with the tears (one Broyden iteration over both) instead of
    /// around the converged flowsheet.
    pub specs_with_tears: bool,
}

impl Default for Options {
    fn default() -> Options {
        // Broyden measured fastest on the benchmark train (`cargo bench --bench flowsheet`):
        // about 0.7 times Wegstein's time cold and 0.55 times warm.
        Options {
            method: Method::Broyden,
            rtol: 1e-10,
            max_iter: 200,
            spec_rtol: 1e-8,
            spec_max_iter: 100,
            preferred_tears: vec![],
            specs_with_tears: false,
        }
    }
}

impl Options {
    /// The defaults, changed by what the flowsheet's `solver.*` settings say.
    pub fn for_flowsheet(fs: &Flowsheet) -> Options {
        let d = Options::default();
        let s = &fs.solver;
        let (q_min, q_max) = s.wegstein_bounds.unwrap_or((-5.0, 0.0));
        Options {
            method: match s.accelerator {
                None => d.method,
                Some(ir::Accelerator::Broyden) => Method::Broyden,
                Some(ir::Accelerator::Direct) => Method::Direct,
                Some(ir::Accelerator::Wegstein) => Method::Wegstein { q_min, q_max },
            },
            rtol: s.tolerance.unwrap_or(d.rtol),
            max_iter: s.max_iterations.unwrap_or(d.max_iter),
            spec_rtol: s.spec_tolerance.unwrap_or(d.spec_rtol),
            spec_max_iter: s.spec_max_iterations.unwrap_or(d.spec_max_iter),
            preferred_tears: s.tears.iter().map(|t| t.name.clone()).collect(),
            specs_with_tears: s.specs_with_tears.unwrap_or(d.specs_with_tears),
        }
    }
}

/// One recycle loop (a strongly connected component with tears).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct LoopReport {
    pub blocks: Vec<String>,
    pub tears: Vec<String>,
    /// Simple cycles of the loop.
    pub cycles: usize,
    /// Whether the tear set was proven minimal by enumeration.
    pub minimal_tears: bool,
    pub converged: bool,
    /// Passes of the last convergence.
    pub iterations: usize,
    /// Passes over every convergence (specs converge the loop many times).
    pub total_iterations: usize,
    /// Largest scaled tear residual per pass of the last convergence.
    pub history: Vec<f64>,
}

/// One design spec.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct SpecReport {
    pub vary: String,
    pub vary_value: f64,
    pub value: f64,
    pub target: f64,
    pub error: f64,
    pub tolerance: f64,
    pub iterations: usize,
    pub converged: bool,
}

/// A converged (or failed) flowsheet.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Solution {
    pub flowsheet: String,
    pub converged: bool,
    pub streams: Vec<StreamState>,
    /// The power of each energy stream, W (zero for streams of material).
    pub power: Vec<f64>,
    /// Per block: its parameters as used and its results, by name (for reports; lists as
    /// `name` for the first element and `name[k]` for each).
    pub params: Vec<BTreeMap<String, f64>>,
    pub results: Vec<BTreeMap<String, f64>>,
    /// Per block: its parameters and results by slot, as `Quantity::Block` reads them.
    #[serde(skip)]
    pub param_slots: Vec<Params>,
    #[serde(skip)]
    pub result_slots: Vec<Vec<f64>>,
    pub outputs: Vec<(String, f64)>,
    pub loops: Vec<LoopReport>,
    pub specs: Vec<SpecReport>,
    /// Unit operations evaluated.
    pub unit_evaluations: usize,
    /// The design specs' Jacobian at the solution, for a solve warm-started from it.
    #[serde(skip)]
    pub spec_jacobian: Option<Vec<Vec<f64>>>,
    /// The calculation order and tears, and the options they were found with, for a solve
    /// warm-started from this one.
    #[serde(skip)]
    pub plan: Vec<graph::Component>,
    #[serde(skip)]
    pub options: Options,
    /// Wall time inside unit operations (thermodynamics included), for benchmarks; not part
    /// of the serialised result, which stays deterministic.
    #[serde(skip)]
    pub unit_seconds: f64,
    #[serde(skip)]
    pub feeds: Vec<Option<Feed>>,
    /// The parameters' values as solved (model and flowsheet parameters, by name).
    #[serde(skip)]
    pub param_values: BTreeMap<String, f64>,
    pub error: Option<FlowError>,
}

impl Solution {
    /// The value of a quantity of the solved flowsheet: a stream attribute, a block parameter
    /// or result, a named output or a parameter.
    pub fn quantity(&self, m: &Model, th: &Thermo, q: &Quantity) -> Result<f64, FlowError> {
        match q {
            Quantity::Stream {
                stream,
                attribute: StreamAttr::Power,
            } => Ok(self.power[stream.index]),
            Quantity::Stream { stream, attribute } => {
                self.streams[stream.index].attribute(attribute, m, th)
            }
            Quantity::Block { block, field, slot } => {
                slot_value(&self.param_slots, &self.result_slots, block.index, *slot)
                    .ok_or_else(|| FlowError::new(format!("`{}.{field}` has no value", block.name)))
            }
            Quantity::Output { name } => self
                .outputs
                .iter()
                .find(|(n, _)| n == name)
                .map(|o| o.1)
                .ok_or_else(|| FlowError::new(format!("output `{name}` has no value"))),
            Quantity::Param { name } => self
                .param_values
                .get(name)
                .copied()
                .ok_or_else(|| FlowError::new(format!("no parameter `{name}`"))),
        }
    }
}

/// The value of a block's parameter or result slot.
fn slot_value(
    params: &[Params],
    results: &[Vec<f64>],
    block: usize,
    slot: BlockField,
) -> Option<f64> {
    match slot {
        BlockField::Param(i) => params.get(block)?.get(i),
        BlockField::Result(j) => results.get(block)?.get(j).copied(),
    }
}

/// A block's parameters by name, for reports: the unit's own parameters (not its energy
/// inlets), a list as `name` (its first element) and `name[k]` for each element.
fn named_params(p: &Params, l: &Layout) -> BTreeMap<String, f64> {
    let mut out = BTreeMap::new();
    for (i, name) in l.params.iter().enumerate().take(p.len()) {
        match p.slot(i) {
            Slot::Absent => {}
            Slot::Scalar(v) => {
                out.insert(name.clone(), *v);
            }
            Slot::List(vs) => {
                if let Some(first) = vs.first() {
                    out.insert(name.clone(), *first);
                }
                for (k, v) in vs.iter().enumerate() {
                    out.insert(format!("{name}[{k}]"), *v);
                }
            }
        }
    }
    out
}

/// A block's results by name, for reports; a unit written in aro leaves out the outputs its
/// equations did not set.
fn named_results(r: &[f64], l: &Layout, written_in_aro: bool) -> BTreeMap<String, f64> {
    l.results
        .iter()
        .zip(r)
        .filter(|(_, v)| !(written_in_aro && v.is_nan()))
        .map(|(n, v)| (n.clone(), *v))
        .collect()
}

/// The working state of a solve.
struct Work<'a> {
    m: &'a Model,
    fs: &'a Flowsheet,
    th: &'a Thermo,
    opt: &'a Options,
    plan: Vec<graph::Component>,
    /// Per block, its inlet and outlet streams in the implementation's port order.
    ports: Vec<(Vec<usize>, Vec<usize>)>,
    /// Per block, its connected energy ports.
    energy: Vec<EnergyPorts>,
    /// The power of each energy stream, W (zero for streams of material).
    power: Vec<f64>,
    streams: Vec<StreamState>,
    feeds: Vec<Option<Feed>>,
    /// Per block, its parameters by slot.
    params: Vec<Params>,
    /// Per block, its results by slot (empty until it is computed).
    results: Vec<Vec<f64>>,
    /// Per block, the names of its slots.
    layouts: Vec<Layout>,
    loops: Vec<LoopReport>,
    evaluations: usize,
    /// Per block, its last inlets, parameters and what it computed from them: a unit is a
    /// function of its inlets and parameters, so a block whose inputs have not changed bit
    /// for bit (the gas train inside the acid circuits' loop, whose towers give it back the
    /// same gas) is not evaluated again.
    memo: Vec<Option<(Vec<StreamState>, Params, units::Evaluated)>>,
    /// Block evaluations answered from `memo`.
    reused: usize,
    /// The design specs' Jacobian (scaled residuals over the varied quantities) from the last
    /// Newton step, carried to a solve warm-started from this one.
    spec_jacobian: Option<Vec<Vec<f64>>>,
    /// Flowsheet solves the specs asked for.
    spec_evaluations: usize,
    unit_seconds: f64,
    /// Parameter values by name: the flowsheet's own over the model's.
    param_values: BTreeMap<String, f64>,
}

fn describe(fs: &Flowsheet, q: &Quantity) -> String {
    match q {
        Quantity::Stream { stream, attribute } => format!("{}.{attribute}", stream.name),
        Quantity::Block { block, field, .. } => format!("{}.{field}", block.name),
        Quantity::Output { name } | Quantity::Param { name } => {
            let _ = fs;
            name.clone()
        }
    }
}

/// Each block's inlet and outlet streams, in its implementation's port order.
fn ports_of(m: &Model, fs: &Flowsheet) -> Vec<(Vec<usize>, Vec<usize>)> {
    fs.blocks
        .iter()
        .map(|b| {
            let (ins, outs) = units::ports(m.get(&b.unit));
            let pick = |names: &[&str]| -> Vec<usize> {
                names
                    .iter()
                    .filter_map(|p| b.connections.get(*p))
                    .flatten()
                    .map(|s| s.index)
                    .collect()
            };
            (pick(&ins), pick(&outs))
        })
        .collect()
}

/// Each block's energy inlets and outlets that are connected: (port, stream).
/// A block's connected energy inlets and outlets: port, stream, and the parameter (inlet) or
/// result (outlet) slot of the port's name.
type EnergyPorts = (Vec<(String, usize, usize)>, Vec<(String, usize, usize)>);

fn energy_ports_of(m: &Model, fs: &Flowsheet) -> Vec<EnergyPorts> {
    fs.blocks
        .iter()
        .map(|b| {
            let u = m.get(&b.unit);
            let l = units::layout(u);
            let pick = |names: &[String], slots: &[String]| -> Vec<(String, usize, usize)> {
                names
                    .iter()
                    .filter_map(|p| {
                        let stream = b.connections.get(p)?.first()?.index;
                        // A port without a slot of its name fails where it is used.
                        let slot = slots.iter().position(|x| x == p).unwrap_or(usize::MAX);
                        Some((p.clone(), stream, slot))
                    })
                    .collect()
            };
            (
                pick(&u.energy_inlets, &l.params),
                pick(&u.energy_outlets, &l.results),
            )
        })
        .collect()
}

/// The ports the graph sees: material and energy streams alike.
fn graph_ports(
    ports: &[(Vec<usize>, Vec<usize>)],
    energy: &[EnergyPorts],
) -> Vec<(Vec<usize>, Vec<usize>)> {
    ports
        .iter()
        .zip(energy)
        .map(|((i, o), (ei, eo))| {
            (
                i.iter().copied().chain(ei.iter().map(|x| x.1)).collect(),
                o.iter().copied().chain(eo.iter().map(|x| x.1)).collect(),
            )
        })
        .collect()
}

/// The stream graph of a flowsheet: blocks are nodes `0..`, calculators follow.
pub fn graph(m: &Model, fs: &Flowsheet) -> Graph {
    graph_of(fs, &graph_ports(&ports_of(m, fs), &energy_ports_of(m, fs)))
}

impl<'a> Work<'a> {
    fn new(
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
            .map(|b| units::layout(m.get(&b.unit)))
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
                    blocks: c.order.iter().map(|&v| node_name(fs, v)).collect(),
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
        Ok(Work {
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
            param_values: m
                .constants
                .iter()
                .filter(|c| c.param)
                .chain(&fs.params)
                .filter_map(|c| Some((c.name.clone(), *c.value.data.first()?)))
                .collect(),
        })
    }

    /// The value of a flowsheet quantity.
    fn quantity(&self, q: &Quantity) -> Result<f64, FlowError> {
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
            Quantity::Output { name } => {
                let (_, e) = self
                    .fs
                    .outputs
                    .iter()
                    .find(|(n, _)| n == name)
                    .ok_or_else(|| FlowError::new(format!("no output `{name}`")))?;
                self.expr(e)
            }
            Quantity::Param { name } => self
                .param_values
                .get(name)
                .copied()
                .ok_or_else(|| FlowError::new(format!("no parameter `{name}`"))),
        }
    }

    /// The value of an expression over the flowsheet's quantities.
    fn expr(&self, e: &ir::Expr) -> Result<f64, FlowError> {
        let mut slots = vec![f64::NAN; self.fs.quantities.len()];
        for v in e.vars() {
            slots[v] = self.quantity(&self.fs.quantities[v])?;
        }
        ir::eval::value(e, &slots).map_err(|err| FlowError::new(err.to_string()))
    }

    /// Sets a settable quantity (a feed attribute or a block parameter).
    fn set(&mut self, q: &Quantity, v: f64) {
        match q {
            Quantity::Stream { stream, attribute } => {
                if let Some(f) = &mut self.feeds[stream.index] {
                    f.set(attribute, v, self.m);
                    self.streams[stream.index] = f.state(self.m);
                }
            }
            Quantity::Block { block, slot, .. } => match slot {
                BlockField::Param(i) => self.params[block.index].set(*i, v),
                // The checker refuses to set a result.
                BlockField::Result(_) => {}
            },
            Quantity::Param { name } => {
                self.param_values.insert(name.clone(), v);
            }
            Quantity::Output { .. } => {}
        }
    }

    fn get(&self, q: &Quantity) -> Result<f64, FlowError> {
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

    /// Runs one node: a block (unit operation) or a calculator.
    fn exec(&mut self, node: usize) -> Result<(), FlowError> {
        let nb = self.fs.blocks.len();
        if node >= nb {
            let c = &self.fs.calculators[node - nb];
            let v = self.expr(&c.value).map_err(|e| {
                FlowError::new(format!(
                    "the calculator for `{}` failed: {}",
                    describe(self.fs, &c.target),
                    e.message
                ))
                .at(c.span, "this calculator")
            })?;
            let target = c.target.clone();
            self.set(&target, v);
            return Ok(());
        }
        let block = &self.fs.blocks[node];
        let unit = self.m.get(&block.unit);
        let imp = unit.implementation;
        let (ins, outs) = &self.ports[node];
        let inlets: Vec<&StreamState> = ins.iter().map(|&s| &self.streams[s]).collect();
        // A connected energy inlet's power is the parameter of its name.
        let with_energy;
        let params = if self.energy[node].0.is_empty() {
            &self.params[node]
        } else {
            let mut p = self.params[node].clone();
            for (_, s, slot) in &self.energy[node].0 {
                p.set(*slot, self.power[*s]);
            }
            with_energy = p;
            &with_energy
        };
        let same = self.memo[node].as_ref().is_some_and(|(i, p, _)| {
            i.len() == inlets.len() && i.iter().zip(&inlets).all(|(a, b)| a == *b) && p == params
        });
        let r = if same {
            self.reused += 1;
            Ok(self.memo[node].as_ref().expect("checked").2.clone())
        } else {
            self.evaluations += 1;
            let clock = std::time::Instant::now();
            let r = match &unit.equations {
                Some(eq) => equations::equations(
                    eq,
                    &self.layouts[node],
                    outs.len(),
                    &inlets,
                    params,
                    self.th,
                ),
                None => units::model(imp).evaluate(&inlets, params, self.th),
            };
            self.unit_seconds += clock.elapsed().as_secs_f64();
            if let Ok(ev) = &r {
                let key: Vec<StreamState> = inlets.iter().map(|s| (*s).clone()).collect();
                self.memo[node] = Some((key, params.clone(), ev.clone()));
            }
            r
        };
        let r = r.map_err(|e| {
            FlowError::new(format!(
                "block `{}` ({}) failed: {e}",
                block.name,
                imp.name()
            ))
            .at(block.span, "this block")
        })?;
        if r.outlets.len() != outs.len() {
            return Err(FlowError::new(format!(
                "block `{}` ({}) computed {} outlets for its {} outlet streams",
                block.name,
                imp.name(),
                r.outlets.len(),
                outs.len()
            ))
            .at(block.span, "this block")
            .note("a multi-splitter takes one fraction per product stream"));
        }
        let written_in_aro = unit.equations.is_some();
        for (s, mut st) in outs.iter().zip(r.outlets) {
            // A unit written in aro sets T and flows of copies of its inlet: water takes the
            // vapour fraction its new temperature gives, and water with other species becomes
            // a liquid solution.
            if written_in_aro && st.phase == super::Phase::Water {
                if self.th.is_water(&st.flows) {
                    st = self.th.state_at(&st.flows, st.p, st.phase, st.t, st.vf);
                } else if st.total() > 0.0 {
                    st.phase = super::Phase::Liquid;
                    st.vf = 0.0;
                }
            }
            if st.flows.iter().any(|x| !x.is_finite()) || !st.t.is_finite() || !st.p.is_finite() {
                return Err(FlowError::new(format!(
                    "block `{}` produced a non-finite value in stream `{}`",
                    block.name, self.fs.streams[*s].name
                ))
                .at(block.span, "this block"));
            }
            self.streams[*s] = st;
        }
        if r.results.len() != self.layouts[node].results.len() {
            return Err(FlowError::new(format!(
                "block `{}` ({}) computed {} results for the {} of its unit",
                block.name,
                imp.name(),
                r.results.len(),
                self.layouts[node].results.len()
            ))
            .at(block.span, "this block"));
        }
        // A connected energy outlet carries the result of its name.
        for (port, s, slot) in &self.energy[node].1 {
            match r.results.get(*slot) {
                Some(&v) if v.is_finite() => self.power[*s] = v,
                Some(_) => {
                    return Err(FlowError::new(format!(
                        "block `{}` produced a non-finite power on `{port}`",
                        block.name
                    ))
                    .at(block.span, "this block"))
                }
                None => {
                    return Err(FlowError::new(format!(
                        "block `{}` ({}) gave no value for its energy outlet `{port}`",
                        block.name,
                        imp.name()
                    ))
                    .at(block.span, "this block"))
                }
            }
        }
        self.results[node] = r.results;
        Ok(())
    }

    fn pack(&self, tears: &[usize]) -> Vec<f64> {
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

    fn unpack(&mut self, tears: &[usize], x: &[f64]) {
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
        }
    }

    /// Largest scaled difference between two packed tear vectors.
    fn residual(&self, x: &[f64], g: &[f64]) -> f64 {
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
    fn clamp(&self, tears: &[usize], x: &mut [f64], g: &[f64]) {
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

    /// Converges one component; its loop report is updated.
    fn converge(&mut self, ci: usize, li: Option<usize>) -> Result<(), FlowError> {
        let comp = self.plan[ci].clone();
        if comp.tears.is_empty() {
            for &v in &comp.order {
                self.exec(v)?;
            }
            return Ok(());
        }
        let li = li.expect("a component with tears has a loop report");
        let mut x = self.pack(&comp.tears);
        let first = x.clone();
        let mut history = Vec::new();
        let mut accel: Box<dyn Accelerator> = match self.opt.method {
            Method::Direct => Box::new(fixed_point::Direct),
            Method::Wegstein { q_min, q_max } => Box::new(fixed_point::Wegstein::new(q_min, q_max)),
            Method::Broyden => Box::new(fixed_point::Broyden::new()),
        };
        // The last tears computed from an accelerated point (the accelerator has history).
        let mut prev_g: Option<Vec<f64>> = None;
        // The last tears the units computed themselves (a direct-substitution point).
        let mut last_g: Option<Vec<f64>> = None;
        for it in 1..=self.opt.max_iter {
            self.unpack(&comp.tears, &x);
            let mut failed = None;
            for &v in &comp.order {
                if let Err(e) = self.exec(v) {
                    failed = Some(e);
                    break;
                }
            }
            if let Some(e) = failed {
                // An accelerated step can leave what the units accept (a temperature outside
                // the data): go back to the last computed tears and restart the accelerator.
                // A unit that fails on values the units computed is an error.
                match last_g.take() {
                    Some(g) if prev_g.is_some() => {
                        x = g;
                        prev_g = None;
                        accel.reset();
                        continue;
                    }
                    _ => return Err(e),
                }
            }
            let g = self.pack(&comp.tears);
            last_g = Some(g.clone());
            let r = self.residual(&x, &g);
            history.push(r);
            let lr = &mut self.loops[li];
            lr.iterations = it;
            lr.total_iterations += 1;
            if r <= self.opt.rtol {
                lr.converged = true;
                lr.history = history;
                // One more pass from the converged tears, so that every unit downstream of a
                // tear sees the values its producer computed.
                self.unpack(&comp.tears, &g);
                for &v in &comp.order {
                    self.exec(v)?;
                }
                return Ok(());
            }
            if g.iter().any(|v| !v.is_finite()) {
                break;
            }
            let mut next = accel.step(&x, &g);
            self.clamp(&comp.tears, &mut next, &g);
            prev_g = Some(g);
            x = next;
        }
        let lr = &mut self.loops[li];
        lr.converged = false;
        lr.history = history;
        let last = prev_g.unwrap_or_else(|| x.clone());
        Err(self.divergence(&comp, li, &first, &last))
    }

    /// The error of a loop that did not converge: its tears, the last residual and the stream
    /// that changed most.
    fn divergence(
        &self,
        comp: &graph::Component,
        li: usize,
        first: &[f64],
        last: &[f64],
    ) -> FlowError {
        let n = self.m.components.len();
        let lr = &self.loops[li];
        let mut e = FlowError::new(format!(
            "the loop through {} did not converge in {} iterations (tears {}; last residual {:.3e}, tolerance {:.0e})",
            lr.blocks.iter().map(|b| format!("`{b}`")).collect::<Vec<_>>().join(", "),
            lr.iterations,
            lr.tears.iter().map(|b| format!("`{b}`")).collect::<Vec<_>>().join(", "),
            lr.history.last().copied().unwrap_or(f64::NAN),
            self.opt.rtol
        ));
        // A species that enters the loop and does not leave it accumulates, whatever the
        // accelerator makes of it: compare what enters the loop's blocks from outside with
        // what leaves them, species by species, on the last pass.
        let nb = self.fs.blocks.len();
        let blocks: Vec<usize> = comp.order.iter().copied().filter(|&v| v < nb).collect();
        let made: Vec<usize> = blocks
            .iter()
            .flat_map(|&b| self.ports[b].1.clone())
            .collect();
        let used: Vec<usize> = blocks
            .iter()
            .flat_map(|&b| self.ports[b].0.clone())
            .collect();
        let (mut enters, mut leaves) = (vec![0.0; n], vec![0.0; n]);
        for &st in used.iter().filter(|s| !made.contains(s)) {
            for (a, f) in enters.iter_mut().zip(&self.streams[st].flows) {
                *a += f;
            }
        }
        for &st in made.iter().filter(|s| !used.contains(s)) {
            for (a, f) in leaves.iter_mut().zip(&self.streams[st].flows) {
                *a += f;
            }
        }
        // By mass, which reactions conserve: a loop that lets out less than half of what it
        // takes in is still filling up.
        let mass = |v: &[f64]| -> f64 {
            v.iter()
                .zip(&self.m.components)
                .map(|(x, c)| x * c.molar_mass)
                .sum()
        };
        let (m_in, m_out) = (mass(&enters), mass(&leaves));
        if m_in > 0.0 && m_out < 0.5 * m_in {
            let i = (0..n)
                .max_by(|&i, &j| {
                    let d = |k: usize| (enters[k] - leaves[k]) * self.m.components[k].molar_mass;
                    d(i).total_cmp(&d(j))
                })
                .unwrap_or(0);
            // The tear that carries most of it, at the start and after the last pass.
            let k = (0..comp.tears.len())
                .max_by(|&p, &q| last[p * (n + 3) + i].total_cmp(&last[q * (n + 3) + i]))
                .unwrap_or(0);
            let a: f64 = first[k * (n + 3)..k * (n + 3) + n].iter().sum();
            let b: f64 = last[k * (n + 3)..k * (n + 3) + n].iter().sum();
            e = e.note(format!(
                "material enters the loop at {} kg/s and leaves it at {} kg/s, most of the difference {} ({} mol/s in, {} mol/s out): stream `{}` keeps growing ({} mol/s at the start, {} mol/s after the last pass); a species that enters the loop and cannot leave it accumulates (add a purge or a reaction that consumes it), and a loop that recycles nearly everything needs more passes (`solver.max_iterations`)",
                fmt_number(m_in),
                fmt_number(m_out),
                self.m.components[i].name,
                fmt_number(enters[i]),
                fmt_number(leaves[i]),
                self.fs.streams[comp.tears[k]].name,
                fmt_number(a),
                fmt_number(b)
            ));
        }
        e
    }

    /// Converges every component in calculation order.
    fn converge_all(&mut self) -> Result<(), FlowError> {
        let mut li = 0;
        for ci in 0..self.plan.len() {
            let has_loop = !self.plan[ci].tears.is_empty();
            self.converge(ci, has_loop.then_some(li))?;
            if has_loop {
                li += 1;
            }
        }
        Ok(())
    }
}

fn node_name(fs: &Flowsheet, v: usize) -> String {
    if v < fs.blocks.len() {
        fs.blocks[v].name.clone()
    } else {
        format!(
            "calc {}",
            describe(fs, &fs.calculators[v - fs.blocks.len()].target)
        )
    }
}

fn node_names(fs: &Flowsheet, nodes: &[usize]) -> String {
    nodes
        .iter()
        .map(|&v| format!("`{}`", node_name(fs, v)))
        .collect::<Vec<_>>()
        .join(", ")
}

/// The quantities an expression reads, with outputs expanded to what they read.
fn reads(fs: &Flowsheet, e: &ir::Expr, out: &mut Vec<Quantity>, depth: usize) {
    for v in e.vars() {
        let q = &fs.quantities[v];
        if let (Quantity::Output { name }, true) = (q, depth < 64) {
            if let Some((_, oe)) = fs.outputs.iter().find(|(n, _)| n == name) {
                reads(fs, oe, out, depth + 1);
            }
        } else if !out.contains(q) {
            out.push(q.clone());
        }
    }
}

/// The graph of a flowsheet given each block's ports (inlets, outlets).
fn graph_of(fs: &Flowsheet, ports: &[(Vec<usize>, Vec<usize>)]) -> Graph {
    let nb = fs.blocks.len();
    let mut producer: BTreeMap<usize, usize> = BTreeMap::new();
    let mut consumer: BTreeMap<usize, usize> = BTreeMap::new();
    for (b, (ins, outs)) in ports.iter().enumerate() {
        for &s in outs {
            producer.insert(s, b);
        }
        for &s in ins {
            consumer.insert(s, b);
        }
    }
    // Feeds and parameters set by calculators.
    let mut writer: BTreeMap<usize, usize> = BTreeMap::new();
    let mut param_writer: BTreeMap<(usize, BlockField), usize> = BTreeMap::new();
    // `param`s set by calculators (a sub-flowsheet's parameter given by an expression).
    let mut named_writer: BTreeMap<String, usize> = BTreeMap::new();
    for (k, c) in fs.calculators.iter().enumerate() {
        match &c.target {
            Quantity::Stream { stream, .. } => {
                writer.insert(stream.index, nb + k);
            }
            Quantity::Block { block, slot, .. } => {
                param_writer.insert((block.index, *slot), nb + k);
            }
            Quantity::Param { name } => {
                named_writer.insert(name.clone(), nb + k);
            }
            Quantity::Output { .. } => {}
        }
    }
    let mut edges = Vec::new();
    for (b, (ins, _)) in ports.iter().enumerate() {
        for &s in ins {
            if let Some(&p) = producer.get(&s) {
                edges.push(Edge {
                    from: p,
                    to: b,
                    stream: Some(s),
                });
            }
            if let Some(&w) = writer.get(&s) {
                edges.push(Edge {
                    from: w,
                    to: b,
                    stream: None,
                });
            }
        }
    }
    for ((b, _), &k) in &param_writer {
        edges.push(Edge {
            from: k,
            to: *b,
            stream: None,
        });
    }
    for (k, c) in fs.calculators.iter().enumerate() {
        let mut qs = Vec::new();
        reads(fs, &c.value, &mut qs, 0);
        for q in qs {
            match q {
                Quantity::Stream { stream, .. } => {
                    if let Some(&p) = producer.get(&stream.index) {
                        edges.push(Edge {
                            from: p,
                            to: nb + k,
                            stream: Some(stream.index),
                        });
                    }
                    if let Some(&w) = writer.get(&stream.index) {
                        if w != nb + k {
                            edges.push(Edge {
                                from: w,
                                to: nb + k,
                                stream: None,
                            });
                        }
                    }
                }
                Quantity::Block { block, slot, .. } => {
                    if let Some(&w) = param_writer.get(&(block.index, slot)) {
                        edges.push(Edge {
                            from: w,
                            to: nb + k,
                            stream: None,
                        });
                    } else {
                        edges.push(Edge {
                            from: block.index,
                            to: nb + k,
                            stream: None,
                        });
                    }
                }
                Quantity::Param { name } => {
                    if let Some(&w) = named_writer.get(&name) {
                        if w != nb + k {
                            edges.push(Edge {
                                from: w,
                                to: nb + k,
                                stream: None,
                            });
                        }
                    }
                }
                Quantity::Output { .. } => {}
            }
        }
    }
    edges.sort();
    edges.dedup();
    Graph {
        nodes: nb + fs.calculators.len(),
        edges,
    }
}

/// Checks before anything is solved: a spec's target depends on what it varies, no quantity
/// is varied by two specs, and no spec varies what a calculator sets.
fn check_specs(w: &Work) -> Result<(), FlowError> {
    let fs = w.fs;
    let all_ports = graph_ports(&w.ports, &w.energy);
    let g = graph_of(fs, &all_ports);
    let nb = fs.blocks.len();
    for (i, s) in fs.specs.iter().enumerate() {
        for t in &fs.specs[..i] {
            if t.vary == s.vary {
                return Err(
                    FlowError::new(format!("two specs vary `{}`", describe(fs, &s.vary)))
                        .at(s.span, "second spec varying it")
                        .note("each spec needs its own quantity to vary"),
                );
            }
        }
        if let Some(c) = fs.calculators.iter().find(|c| c.target == s.vary) {
            return Err(FlowError::new(format!(
                "a spec varies `{}`, which a calculator sets",
                describe(fs, &s.vary)
            ))
            .at(s.span, "this spec")
            .note(format!(
                "the calculator at byte {} sets it on every pass",
                c.span.start
            )));
        }
        // Nodes the varied quantity reaches.
        let start: Vec<usize> = match &s.vary {
            Quantity::Stream { stream, .. } => w
                .ports
                .iter()
                .enumerate()
                .filter(|(_, (ins, _))| ins.contains(&stream.index))
                .map(|(b, _)| b)
                .chain(
                    fs.calculators
                        .iter()
                        .enumerate()
                        .filter(|(_, c)| {
                            let mut qs = Vec::new();
                            reads(fs, &c.value, &mut qs, 0);
                            qs.iter().any(|q| matches!(q, Quantity::Stream { stream: st, .. } if st.index == stream.index))
                        })
                        .map(|(k, _)| nb + k),
                )
                .collect(),
            Quantity::Block { block, .. } => vec![block.index],
            Quantity::Param { .. } => fs
                .calculators
                .iter()
                .enumerate()
                .filter(|(_, c)| {
                    let mut qs = Vec::new();
                    reads(fs, &c.value, &mut qs, 0);
                    qs.contains(&s.vary)
                })
                .map(|(k, _)| nb + k)
                .collect(),
            Quantity::Output { .. } => vec![],
        };
        let mut reach = vec![false; g.nodes];
        let mut stack = start;
        while let Some(v) = stack.pop() {
            if reach[v] {
                continue;
            }
            reach[v] = true;
            for e in g.edges.iter().filter(|e| e.from == v) {
                stack.push(e.to);
            }
        }
        let mut qs = Vec::new();
        reads(fs, &s.target, &mut qs, 0);
        reads(fs, &s.value, &mut qs, 0);
        let depends = qs.iter().any(|q| match q {
            Quantity::Stream { stream, .. } => {
                matches!(&s.vary, Quantity::Stream { stream: v, .. } if v.index == stream.index)
                    || all_ports
                        .iter()
                        .enumerate()
                        .any(|(b, (_, outs))| reach[b] && outs.contains(&stream.index))
                    || fs.calculators.iter().enumerate().any(|(k, c)| {
                        reach[nb + k]
                            && matches!(&c.target, Quantity::Stream { stream: t, .. } if t.index == stream.index)
                    })
            }
            Quantity::Block { block, .. } => reach[block.index],
            Quantity::Param { .. } => *q == s.vary,
            Quantity::Output { .. } => false,
        });
        if !depends {
            return Err(FlowError::new(format!(
                "this spec's target does not depend on `{}`, which it varies",
                describe(fs, &s.vary)
            ))
            .at(
                s.span,
                "nothing it measures is downstream of what it varies",
            )
            .note("vary a feed or a block parameter upstream of the quantity the spec sets"));
        }
    }
    Ok(())
}

/// Converges a flowsheet of a model. `warm` starts the computed streams (the tears among them)
/// and the quantities the specs vary from a previous solution of the same flowsheet.
pub fn solve(
    m: &Model,
    fs: &Flowsheet,
    th: &Thermo,
    opt: &Options,
    warm: Option<&Solution>,
) -> Result<Solution, FlowError> {
    solve_with(m, fs, th, opt, warm, &[])
}

/// [`solve`] with some inputs set first: feed attributes, block parameters and parameters, as
/// a study's point or sample sets them.
pub fn solve_with(
    m: &Model,
    fs: &Flowsheet,
    th: &Thermo,
    opt: &Options,
    warm: Option<&Solution>,
    inputs: &[(Quantity, f64)],
) -> Result<Solution, FlowError> {
    let known = warm
        .filter(|p| {
            p.flowsheet == fs.name && p.streams.len() == fs.streams.len() && p.options == *opt
        })
        .map(|p| p.plan.as_slice());
    let mut w = Work::new(m, fs, th, opt, known)?;
    check_specs(&w)?;
    if let Some(prev) = warm {
        if prev.streams.len() == w.streams.len() {
            for (s, st) in prev.streams.iter().enumerate() {
                if w.feeds[s].is_none() {
                    w.streams[s] = st.clone();
                }
            }
            w.power.clone_from(&prev.power);
        }
        for (spec, rep) in fs.specs.iter().zip(&prev.specs) {
            if rep.vary_value.is_finite() {
                w.set(&spec.vary, rep.vary_value);
            }
        }
        w.spec_jacobian.clone_from(&prev.spec_jacobian);
    }
    for (q, v) in inputs {
        w.set(q, *v);
    }
    let outcome = solve_specs(&mut w);
    let mut specs = Vec::new();
    let mut error = outcome.err();
    for s in fs.specs.iter() {
        let vary_value = w.get(&s.vary).unwrap_or(f64::NAN);
        let value = w.expr(&s.target).unwrap_or(f64::NAN);
        let target = w.expr(&s.value).unwrap_or(f64::NAN);
        let tolerance = w.spec_tolerance(s);
        let err = value - target;
        specs.push(SpecReport {
            vary: describe(fs, &s.vary),
            vary_value,
            value,
            target,
            error: err,
            tolerance,
            iterations: w.spec_evaluations,
            converged: err.abs() <= tolerance,
        });
    }
    let mut outputs = Vec::new();
    if error.is_none() {
        for (name, e) in &fs.outputs {
            match w.expr(e) {
                Ok(v) => outputs.push((name.clone(), v)),
                Err(e) => {
                    error = Some(FlowError::new(format!("output `{name}`: {}", e.message)));
                    break;
                }
            }
        }
    }
    // A splitter asked for more than its feed holds.
    if error.is_none() {
        for (b, res) in w.results.iter().enumerate() {
            let splitter = m.get(&fs.blocks[b].unit).implementation == ir::Implementation::Splitter;
            if let Some(&short) = res.get(units::SPLITTER_SHORTFALL).filter(|_| splitter) {
                let asked = w.params[b].get(units::SPLITTER_FLOW_A).unwrap_or(0.0);
                if short > 1e-8 * asked.abs().max(1e-300) {
                    let block = &fs.blocks[b];
                    error = Some(
                        FlowError::new(format!(
                            "block `{}` is asked for {} mol/s more than its feed holds",
                            block.name,
                            fmt_number(short)
                        ))
                        .at(block.span, "this block")
                        .note("lower `flow_a`, or split by `fraction_a`"),
                    );
                    break;
                }
            }
        }
    }
    let converged =
        error.is_none() && w.loops.iter().all(|l| l.converged) && specs.iter().all(|s| s.converged);
    if error.is_none() && !converged {
        error = Some(FlowError::new("a design spec did not reach its target"));
    }
    Ok(Solution {
        flowsheet: fs.name.clone(),
        converged,
        streams: w.streams,
        power: w.power,
        params: w
            .params
            .iter()
            .zip(&w.layouts)
            .map(|(p, l)| named_params(p, l))
            .collect(),
        results: w
            .results
            .iter()
            .zip(&w.layouts)
            .zip(&fs.blocks)
            .map(|((r, l), b)| named_results(r, l, m.get(&b.unit).equations.is_some()))
            .collect(),
        param_slots: w.params,
        result_slots: w.results,
        outputs,
        loops: w.loops,
        specs,
        unit_evaluations: w.evaluations,
        spec_jacobian: w.spec_jacobian,
        plan: w.plan,
        options: opt.clone(),
        unit_seconds: w.unit_seconds,
        feeds: w.feeds,
        param_values: w.param_values,
        error,
    })
}

impl Work<'_> {
    /// The scale of a spec: the largest of its value, its target and every quantity they read
    /// (so that a target of zero, `a.T - b.T == 0 K`, has the scale of the temperatures).
    fn spec_scale(&self, s: &ir::DesignSpec) -> f64 {
        let mut qs = Vec::new();
        reads(self.fs, &s.target, &mut qs, 0);
        reads(self.fs, &s.value, &mut qs, 0);
        let mut scale = self
            .expr(&s.target)
            .unwrap_or(0.0)
            .abs()
            .max(self.expr(&s.value).unwrap_or(0.0).abs());
        for q in &qs {
            if let Ok(v) = self.quantity(q) {
                if v.is_finite() {
                    scale = scale.max(v.abs());
                }
            }
        }
        scale.max(1e-300)
    }

    /// A spec is met when its value is within `spec_rtol` of its scale of its target.
    fn spec_tolerance(&self, s: &ir::DesignSpec) -> f64 {
        self.opt.spec_rtol * self.spec_scale(s)
    }
}

/// Every spec's residual `(value - target)` scaled by its tolerance unit.
fn spec_residuals(w: &mut Work, x: &[f64]) -> Result<Vec<f64>, FlowError> {
    for (s, &v) in w.fs.specs.iter().zip(x) {
        w.set(&s.vary, v);
    }
    w.spec_evaluations += 1;
    w.converge_all()?;
    w.fs.specs
        .iter()
        .map(|s| Ok(w.expr(&s.target)? - w.expr(&s.value)?))
        .collect()
}

/// Solves the design specs (if any) around the whole flowsheet.
fn solve_specs(w: &mut Work) -> Result<(), FlowError> {
    let specs = w.fs.specs.clone();
    if specs.is_empty() {
        return w.converge_all();
    }
    let x0: Vec<f64> = specs
        .iter()
        .map(|s| w.get(&s.vary).map(|v| v.clamp(s.lo, s.hi)))
        .collect::<Result<_, _>>()?;
    if w.opt.specs_with_tears && w.plan.iter().any(|c| !c.tears.is_empty()) {
        return with_tears(w, x0);
    }
    if specs.len() == 1 {
        return brent(w, x0[0]);
    }
    match newton(w, x0.clone()) {
        Ok(()) => Ok(()),
        // Newton's error is kept for the report when the specs one at a time fail too.
        Err(e) => one_by_one(w, x0).map_err(|g| {
            let mut g = g;
            g.notes.push(format!(
                "Newton's method on the specs together failed first: {}",
                e.message
            ));
            g
        }),
    }
}

/// Several specs one at a time (Brent on each in turn, the others held), sweeping until every
/// spec is met: slower than Newton's method when the specs interact, but safe where a spec's
/// value stops responding to its variable (a boiler outlet that is all vapour) and Newton's
/// Jacobian is singular. Specs that do not feed back on earlier ones (the usual chain of a
/// plant: the furnace's feed, then the boiler's water) are met in one sweep.
fn one_by_one(w: &mut Work, mut x: Vec<f64>) -> Result<(), FlowError> {
    let specs = w.fs.specs.clone();
    let met = |w: &Work, r: &[f64]| {
        specs
            .iter()
            .zip(r)
            .all(|(s, ri)| ri.abs() <= w.spec_tolerance(s))
    };
    let mut last_failed = None;
    let mut probed = false;
    for _ in 0..w.opt.spec_max_iter {
        let r = spec_residuals(w, &x)?;
        if met(w, &r) {
            if probed {
                return Ok(());
            }
            // The Jacobian at the answer by differences, for solves warm-started from it (a
            // probe that fails leaves none), then the flowsheet back at the answer, checked.
            probed = true;
            let f0: Vec<f64> = specs
                .iter()
                .zip(&r)
                .map(|(s, ri)| ri / w.spec_scale(s))
                .collect();
            let n = specs.len();
            let mut jac = Some(vec![vec![0.0; n]; n]);
            for j in 0..n {
                let h = 1e-7 * (specs[j].hi - specs[j].lo).max(x[j].abs() * 1e-3);
                let mut xj = x.clone();
                xj[j] = if x[j] + h <= specs[j].hi {
                    x[j] + h
                } else {
                    x[j] - h
                };
                let step = xj[j] - x[j];
                match spec_residuals(w, &xj) {
                    Ok(rj) => {
                        if let Some(m) = jac.as_mut() {
                            for i in 0..n {
                                m[i][j] = (rj[i] / w.spec_scale(&specs[i]) - f0[i]) / step;
                            }
                        }
                    }
                    Err(_) => jac = None,
                }
            }
            w.spec_jacobian = jac;
            // The next pass restores x and checks it again.
            continue;
        }
        // A spec that cannot be met while the others are still far from theirs (a production
        // target before the furnace's feed is right) is tried again on the next sweep.
        let mut failed = None;
        for k in 0..specs.len() {
            match brent_one(w, k, &x) {
                Ok(()) => x[k] = w.get(&specs[k].vary)?,
                Err(e) => failed = failed.or(Some(e)),
            }
        }
        if let Some(e) = failed {
            if last_failed.is_some() {
                return Err(e);
            }
            last_failed = Some(());
        } else {
            last_failed = None;
        }
    }
    // The last sweep may have met every spec.
    let r = spec_residuals(w, &x)?;
    if met(w, &r) {
        return Ok(());
    }
    Err(FlowError::new(format!(
        "the design specs did not converge in {} sweeps, one spec at a time",
        w.opt.spec_max_iter
    ))
    .at(specs[0].span, "first of the specs"))
}

/// One pass over the whole flowsheet (each unit once, the tears at `x`, the specs' variables
/// at `u`): the tears the units computed and the specs' scaled residuals.
fn one_pass(
    w: &mut Work,
    tears: &[usize],
    x: &[f64],
    u: &[f64],
) -> Result<(Vec<f64>, Vec<f64>), FlowError> {
    let specs = w.fs.specs.clone();
    for (s, &v) in specs.iter().zip(u) {
        w.set(&s.vary, v);
    }
    w.unpack(tears, x);
    w.spec_evaluations += 1;
    for ci in 0..w.plan.len() {
        for k in 0..w.plan[ci].order.len() {
            let v = w.plan[ci].order[k];
            w.exec(v)?;
        }
    }
    let g = w.pack(tears);
    let r = specs
        .iter()
        .map(|s| Ok((w.expr(&s.target)? - w.expr(&s.value)?) / w.spec_scale(s)))
        .collect::<Result<Vec<f64>, FlowError>>()?;
    Ok((g, r))
}

/// The specs and every tear in one Broyden iteration on `[g(x, u) - x, r(x, u)]`, the specs'
/// variables scaled to their ranges, from a forward-difference Jacobian (a Newton first step);
/// steps that leave what the units accept are halved.
fn with_tears(w: &mut Work, u0: Vec<f64>) -> Result<(), FlowError> {
    let specs = w.fs.specs.clone();
    let ns = specs.len();
    let tears: Vec<usize> = w.plan.iter().flat_map(|c| c.tears.clone()).collect();
    let lo: Vec<f64> = specs.iter().map(|s| s.lo).collect();
    let width: Vec<f64> = specs.iter().map(|s| (s.hi - s.lo).max(1e-300)).collect();
    let to_u = |v: &[f64]| -> Vec<f64> { (0..ns).map(|j| lo[j] + v[j] * width[j]).collect() };
    let mut v: Vec<f64> = (0..ns).map(|j| (u0[j] - lo[j]) / width[j]).collect();
    // Start from the flowsheet converged at the specs' starting values: the tears are then
    // filled and the Jacobian below is the one near the answer.
    for (s, &u) in specs.iter().zip(&to_u(&v)) {
        w.set(&s.vary, u);
    }
    w.converge_all()?;
    let mut x = w.pack(&tears);
    let nx = x.len();
    let (mut g, mut r) = one_pass(w, &tears, &x, &to_u(&v))?;
    // The first Jacobian of [g - x, r] by forward differences in every tear variable that is
    // not zero (a species absent from a stream stays absent) and in the specs' variables, so
    // that a spec that sees its variable only through the loop is solved from the start.
    let dim = nx + ns;
    let mut jac = vec![vec![0.0; dim]; dim];
    for (k, row) in jac.iter_mut().enumerate().take(nx) {
        row[k] = -1.0;
    }
    let n = w.m.components.len();
    for k in 0..dim {
        let (mut xk, mut vk) = (x.clone(), v.clone());
        let step = if k < nx {
            if x[k] == 0.0 {
                continue;
            }
            // Flows on the stream's total, T and P relative, the vapour fraction absolute.
            let c = k % (n + 3);
            let base = k - c;
            let h = if c < n {
                1e-7 * x[base..base + n].iter().sum::<f64>()
            } else if c < n + 2 {
                1e-7 * x[k].abs()
            } else if x[k] + 1e-7 <= 1.0 {
                1e-7
            } else {
                -1e-7
            };
            xk[k] += h;
            h
        } else {
            let j = k - nx;
            let h = if v[j] + 1e-6 <= 1.0 { 1e-6 } else { -1e-6 };
            vk[j] += h;
            h
        };
        let (gk, rk) = one_pass(w, &tears, &xk, &to_u(&vk))?;
        for i in 0..nx {
            jac[i][k] = (gk[i] - g[i]) / step - if i == k { 1.0 } else { 0.0 };
        }
        for i in 0..ns {
            jac[nx + i][k] = (rk[i] - r[i]) / step;
        }
    }
    let mut h = numerics::Lu::new(&jac)
        .map(|lu| InverseJacobian::from_rows(lu.inverse()))
        .map_err(|_| {
            FlowError::new(
                "the design specs and the tears have a singular Jacobian at the start: a spec may not depend on what it varies",
            )
            .at(specs[0].span, "first of the specs")
        })?;
    let f_of = |x: &[f64], g: &[f64], r: &[f64]| -> Vec<f64> {
        (0..nx)
            .map(|i| g[i] - x[i])
            .chain(r.iter().copied())
            .collect()
    };
    let mut history = Vec::new();
    for it in 1..=w.opt.max_iter {
        let tear_res = w.residual(&x, &g);
        let spec_res = r.iter().fold(0.0f64, |a, b| a.max(b.abs()));
        history.push(tear_res.max(spec_res / w.opt.spec_rtol * w.opt.rtol));
        if tear_res <= w.opt.rtol && spec_res <= w.opt.spec_rtol {
            // One more pass from the converged tears, as around the loops.
            let (g2, _) = one_pass(w, &tears, &g, &to_u(&v))?;
            let _ = g2;
            for l in w.loops.iter_mut() {
                l.converged = true;
                l.iterations = it;
                l.total_iterations += it;
                l.history = history.clone();
            }
            return Ok(());
        }
        let f = f_of(&x, &g, &r);
        let step: Vec<f64> = h.apply(&f).into_iter().map(|v| -v).collect();
        // Halve the step until the units accept the point.
        let mut t = 1.0;
        let mut next = None;
        for _ in 0..30 {
            let mut xn: Vec<f64> = (0..nx).map(|i| x[i] + t * step[i]).collect();
            w.clamp(&tears, &mut xn, &g);
            let vn: Vec<f64> = (0..ns)
                .map(|j| (v[j] + t * step[nx + j]).clamp(0.0, 1.0))
                .collect();
            match one_pass(w, &tears, &xn, &to_u(&vn)) {
                Ok((gn, rn)) if gn.iter().chain(&rn).all(|a| a.is_finite()) => {
                    next = Some((xn, vn, gn, rn));
                    break;
                }
                _ => t *= 0.5,
            }
        }
        let Some((xn, vn, gn, rn)) = next else {
            break;
        };
        // Broyden's good update of the inverse Jacobian, on the step actually taken.
        let fnew = f_of(&xn, &gn, &rn);
        let dz: Vec<f64> = (0..nx)
            .map(|i| xn[i] - x[i])
            .chain((0..ns).map(|j| vn[j] - v[j]))
            .collect();
        let df: Vec<f64> = (0..dim).map(|i| fnew[i] - f[i]).collect();
        h.update(&dz, &df);
        (x, v, g, r) = (xn, vn, gn, rn);
    }
    for l in w.loops.iter_mut() {
        l.converged = false;
        l.history = history.clone();
        l.iterations = history.len();
        l.total_iterations += history.len();
    }
    Err(FlowError::new(format!(
        "the design specs and the tears solved together did not converge in {} iterations (last tear residual {:.3e}, largest scaled spec residual {:.3e})",
        w.opt.max_iter,
        w.residual(&x, &g),
        r.iter().fold(0.0f64, |a, b| a.max(b.abs()))
    ))
    .note("`solver.specs = around` solves each spec around the converged flowsheet, more slowly but more robustly"))
}

/// Brent's method on one spec over its bracket.
fn brent(w: &mut Work, x0: f64) -> Result<(), FlowError> {
    brent_one(w, 0, &[x0])
}

/// Brent's method on spec `k` over its bracket, the other specs' variables held at `at`.
fn brent_one(w: &mut Work, k: usize, at: &[f64]) -> Result<(), FlowError> {
    let s = w.fs.specs[k].clone();
    let x0 = at[k];
    let f = |w: &mut Work, x: f64| -> Result<f64, FlowError> {
        let mut v = at.to_vec();
        v[k] = x;
        Ok(spec_residuals(w, &v)?[k])
    };
    let tol_of = |w: &Work| -> f64 { w.spec_tolerance(&s) };
    let f0 = f(w, x0)?;
    if f0.abs() <= tol_of(w) {
        return Ok(());
    }
    // Secant probes from the starting point (a warm start is usually next to the root),
    // each step at most four times the last, until the sign changes; the ends of the range
    // only when the probes find no bracket.
    let mut bracket = None;
    let width = s.hi - s.lo;
    let mut step = 1e-3 * width;
    let dir = if x0 + step <= s.hi { 1.0 } else { -1.0 };
    let (mut xp, mut fp) = (x0, f0);
    let mut x1 = (x0 + dir * step).clamp(s.lo, s.hi);
    let mut f1 = f(w, x1)?;
    if f1.abs() <= tol_of(w) {
        return Ok(());
    }
    if f1.signum() != f0.signum() {
        bracket = Some((x0, f0, x1, f1));
    }
    for _ in 0..12 {
        if bracket.is_some() {
            break;
        }
        let slope = (f1 - fp) / (x1 - xp);
        let guess = if slope.is_finite() && slope != 0.0 {
            x1 - f1 / slope
        } else {
            x1 + dir * step
        };
        step *= 4.0;
        let xn = (x1 + (guess - x1).clamp(-step, step)).clamp(s.lo, s.hi);
        if xn == x1 {
            break;
        }
        let fnew = f(w, xn)?;
        if fnew.abs() <= tol_of(w) {
            return Ok(());
        }
        if fnew.signum() != f1.signum() {
            bracket = Some((x1, f1, xn, fnew));
        }
        (xp, fp, x1, f1) = (x1, f1, xn, fnew);
    }
    let (mut a, mut fa, mut b, mut fb) = match bracket {
        Some(br) => br,
        None => {
            let fa = f(w, s.lo)?;
            if fa.abs() <= tol_of(w) {
                return Ok(());
            }
            let fb = f(w, s.hi)?;
            if fb.abs() <= tol_of(w) {
                return Ok(());
            }
            if fa.signum() == fb.signum() {
                return Err(FlowError::new(format!(
                    "the spec cannot reach its target by varying `{}` within [{}, {}]: its value minus the target is {:.6e} at the low end and {:.6e} at the high end",
                    describe(w.fs, &s.vary),
                    s.lo,
                    s.hi,
                    fa,
                    fb
                ))
                .at(s.span, "this spec")
                .note("widen the range, or check that the target is reachable"));
            }
            (s.lo, fa, s.hi, fb)
        }
    };
    let (mut c, mut fc) = (a, fa);
    let mut d = b - a;
    let mut e = d;
    for _ in 0..w.opt.spec_max_iter {
        if fb.signum() == fc.signum() {
            c = a;
            fc = fa;
            d = b - a;
            e = d;
        }
        if fc.abs() < fb.abs() {
            a = b;
            b = c;
            c = a;
            fa = fb;
            fb = fc;
            fc = fa;
        }
        let xtol = 2.0 * f64::EPSILON * b.abs() + 1e-300;
        let mid = 0.5 * (c - b);
        if fb.abs() <= tol_of(w) || mid.abs() <= xtol {
            let _ = f(w, b)?;
            return Ok(());
        }
        if e.abs() >= xtol && fa.abs() > fb.abs() {
            let s_ = fb / fa;
            let (mut p, mut q);
            if a == c {
                p = 2.0 * mid * s_;
                q = 1.0 - s_;
            } else {
                let q0 = fa / fc;
                let r = fb / fc;
                p = s_ * (2.0 * mid * q0 * (q0 - r) - (b - a) * (r - 1.0));
                q = (q0 - 1.0) * (r - 1.0) * (s_ - 1.0);
            }
            if p > 0.0 {
                q = -q;
            } else {
                p = -p;
            }
            if 2.0 * p < (3.0 * mid * q - (xtol * q).abs()).min((e * q).abs()) {
                e = d;
                d = p / q;
            } else {
                d = mid;
                e = d;
            }
        } else {
            d = mid;
            e = d;
        }
        a = b;
        fa = fb;
        b += if d.abs() > xtol {
            d
        } else {
            xtol.copysign(mid)
        };
        fb = f(w, b)?;
    }
    Err(FlowError::new(format!(
        "the spec varying `{}` did not converge in {} iterations",
        describe(w.fs, &s.vary),
        w.opt.spec_max_iter
    ))
    .at(s.span, "this spec"))
}

/// Several specs at once: Newton's method with a forward-difference Jacobian, steps kept inside
/// the bounds and halved until the scaled residual falls.
fn newton(w: &mut Work, mut x: Vec<f64>) -> Result<(), FlowError> {
    let specs = w.fs.specs.clone();
    let n = specs.len();
    let scaled = |w: &Work, r: &[f64]| -> Vec<f64> {
        specs
            .iter()
            .zip(r)
            .map(|(s, ri)| ri / w.spec_scale(s))
            .collect()
    };
    let norm = |v: &[f64]| v.iter().map(|a| a * a).sum::<f64>().sqrt();
    let mut r = spec_residuals(w, &x)?;
    // A warm start brings the Jacobian of the solution it starts from; it is updated by
    // Broyden's rule after each step and computed afresh by differences when a step it gives
    // does not lower the residual.
    let mut jac: Option<Vec<Vec<f64>>> = w
        .spec_jacobian
        .take()
        .filter(|j| j.len() == n && j.iter().all(|row| row.len() == n));
    for _ in 0..w.opt.spec_max_iter {
        let done = specs
            .iter()
            .zip(&r)
            .all(|(s, ri)| ri.abs() <= w.spec_tolerance(s));
        if done {
            w.spec_jacobian = jac;
            return Ok(());
        }
        let f0 = scaled(w, &r);
        let fresh = jac.is_none();
        let j_now = match jac.take() {
            Some(j) => j,
            None => {
                let mut j_fd = vec![vec![0.0; n]; n];
                for j in 0..n {
                    let h = 1e-7 * (specs[j].hi - specs[j].lo).max(x[j].abs() * 1e-3);
                    let mut xj = x.clone();
                    xj[j] = if x[j] + h <= specs[j].hi {
                        x[j] + h
                    } else {
                        x[j] - h
                    };
                    let step = xj[j] - x[j];
                    let rj = spec_residuals(w, &xj)?;
                    let fj = scaled(w, &rj);
                    for i in 0..n {
                        j_fd[i][j] = (fj[i] - f0[i]) / step;
                    }
                }
                j_fd
            }
        };
        let minus_f0: Vec<f64> = f0.iter().map(|v| -v).collect();
        let Ok(dx) = numerics::solve(&j_now, &minus_f0) else {
            if fresh {
                return Err(FlowError::new(
                    "the design specs are not independent: their Jacobian is singular",
                )
                .at(specs[0].span, "first of the specs"));
            }
            // The carried Jacobian is stale: differences next time.
            continue;
        };
        let mut t = 1.0;
        let base = norm(&f0);
        let mut improved = false;
        let (xt, rt) = loop {
            let xt: Vec<f64> = (0..n)
                .map(|i| (x[i] + t * dx[i]).clamp(specs[i].lo, specs[i].hi))
                .collect();
            let rt = spec_residuals(w, &xt)?;
            if norm(&scaled(w, &rt)) < base {
                improved = true;
                break (xt, rt);
            }
            if !fresh || t < 1e-4 {
                break (xt, rt);
            }
            t *= 0.5;
        };
        if !improved && !fresh {
            // A step of the carried Jacobian that does not help: the flowsheet back at x (the
            // scales and the next differences read it), differences from there.
            r = spec_residuals(w, &x)?;
            continue;
        }
        // Broyden's update of the Jacobian along the step taken.
        let ft = scaled(w, &rt);
        let s: Vec<f64> = (0..n).map(|i| xt[i] - x[i]).collect();
        let y: Vec<f64> = (0..n).map(|i| ft[i] - f0[i]).collect();
        let mut j_next = j_now;
        fixed_point::update_jacobian(&mut j_next, &s, &y);
        jac = Some(j_next);
        x = xt;
        r = rt;
    }
    Err(FlowError::new(format!(
        "the design specs did not converge in {} iterations",
        w.opt.spec_max_iter
    ))
    .at(specs[0].span, "first of the specs"))
}
