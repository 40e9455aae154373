//! Sequential-modular convergence: the flowsheet's components in calculation order, tears
//! converged by direct substitution, bounded Wegstein or Broyden, calculators run in
//! dependency order on every pass, design specs solved around the whole flowsheet (Brent's
//! method for one, a bounded Newton iteration on finite differences for several), and a
//! warm start from a previous solution.
//!
//! `work` holds the state of a solve and reads and sets its quantities; `accept` tests that
//! a converged state is finite, physical and balanced before it is called converged; `node` runs one block
//! or calculator; `topology` makes the graph the calculation order comes from; `tear`
//! converges a component's tears; `specs`, `brent` and `with_tears` solve the design specs;
//! `solution` is what a solve returns.

mod accept;
mod brent;
mod node;
mod params;
mod solution;
mod specs;
mod tear;
mod topology;
mod with_tears;
mod work;

pub use params::ParamValues;
pub use solution::{LoopReport, Solution, SpecReport};
pub use topology::graph;

use crate::base::fmt::fmt_number;
use crate::flowsheet::thermo::Thermo;
use crate::flowsheet::units;
use crate::flowsheet::FlowError;
use crate::ir::{self, Flowsheet, Model, Quantity};
use serde::Serialize;
use solution::{named_params, named_results};
use specs::{check_specs, solve_specs};
use work::{describe, Work};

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
            preferred_tears: s.tears.iter().map(|t| t.name.to_string()).collect(),
            specs_with_tears: s.specs_with_tears.unwrap_or(d.specs_with_tears),
        }
    }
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
                w.set(&spec.vary, rep.vary_value)?;
            }
        }
        w.spec_jacobian.clone_from(&prev.spec_jacobian);
    }
    for (q, v) in inputs {
        w.set(q, *v)?;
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
            let splitter = m[fs.blocks[b].unit].implementation == ir::Implementation::Splitter;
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
    let mut converged =
        error.is_none() && w.loops.iter().all(|l| l.converged) && specs.iter().all(|s| s.converged);
    // Converged means physical and balanced, whatever the residuals say.
    if converged {
        if let Some(e) = accept::accept(&w, &outputs) {
            error = Some(e);
            converged = false;
        }
    }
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
            .map(|((r, l), b)| named_results(r, l, m[b.unit].equations.is_some()))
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
