//! Flowsheets converged and reported: the convergence report, the stream table, the unit
//! summaries and a diagram, as Markdown, JSON and Graphviz DOT text.

use crate::error::{codes, Error};
use crate::flowsheet::thermo::Thermo;
use crate::flowsheet::{self, FlowError, Options, Phase, Solution, StreamState};
use crate::ir::{Flowsheet, Model};
use serde_json::{json, Value};

/// One flowsheet's run: its solution (also when it did not converge: the last iterate) and
/// the errors that make it a failure.
pub struct FlowsheetRun {
    pub name: String,
    pub solution: Option<Solution>,
    pub errors: Vec<Error>,
    pub markdown: String,
    pub json: Value,
    pub dot: String,
    /// The diagram laid out as SVG (layout-rs), when the layout succeeds.
    pub svg: Option<String>,
}

impl FlowsheetRun {
    pub fn converged(&self) -> bool {
        self.errors.is_empty() && self.solution.as_ref().is_some_and(|s| s.converged)
    }
}

fn to_error(fs: &Flowsheet, e: &FlowError) -> Error {
    let mut err = Error::new(
        codes::FLOWSHEET,
        format!("flowsheet `{}`: {}", fs.name, e.message),
        e.span.unwrap_or(fs.span),
    )
    .label(
        e.label
            .clone()
            .unwrap_or_else(|| "in this flowsheet".into()),
    );
    for n in &e.notes {
        err = err.note(n.clone());
    }
    err
}

/// Converges every flowsheet of the model, each with its own solver settings.
pub fn run_flowsheets(m: &Model) -> Vec<FlowsheetRun> {
    let th = Thermo::new(&m.components);
    m.flowsheets
        .iter()
        .filter(|fs| !fs.is_template())
        .map(
            |fs| match flowsheet::solve(m, fs, &th, &Options::for_flowsheet(fs), None) {
                Ok(sol) => {
                    let errors = sol.error.iter().map(|e| to_error(fs, e)).collect();
                    let diagram = dot(m, fs, Some(&sol));
                    FlowsheetRun {
                        name: fs.name.clone(),
                        markdown: markdown(m, fs, &sol),
                        json: to_json(m, fs, &sol),
                        svg: svg(&diagram),
                        dot: diagram,
                        solution: Some(sol),
                        errors,
                    }
                }
                Err(e) => {
                    let diagram = dot(m, fs, None);
                    FlowsheetRun {
                        name: fs.name.clone(),
                        markdown: format!("# flowsheet {}\n\nnot solved: {}\n", fs.name, e.message),
                        json: json!({"flowsheet": fs.name, "converged": false, "error": e.message}),
                        svg: svg(&diagram),
                        dot: diagram,
                        solution: None,
                        errors: vec![to_error(fs, &e)],
                    }
                }
            },
        )
        .collect()
}

/// Six significant digits, deterministic.
fn num(x: f64) -> String {
    if x == 0.0 {
        return "0".into();
    }
    if !x.is_finite() {
        return format!("{x}");
    }
    let mag = x.abs().log10().floor() as i32;
    if (-3..6).contains(&mag) {
        let decimals = (5 - mag).max(0) as usize;
        let s = format!("{x:.decimals$}");
        if s.contains('.') {
            s.trim_end_matches('0').trim_end_matches('.').to_string()
        } else {
            s
        }
    } else {
        format!("{x:.5e}")
    }
}

/// The components with a flow somewhere in the flowsheet, in model order.
fn present(sol: &Solution) -> Vec<usize> {
    let n = sol.streams.first().map_or(0, |s| s.flows.len());
    (0..n)
        .filter(|&i| sol.streams.iter().any(|s| s.flows[i] > 0.0))
        .collect()
}

/// The report: convergence, streams, units and outputs, in Markdown.
pub fn markdown(m: &Model, fs: &Flowsheet, sol: &Solution) -> String {
    let mut s = String::new();
    let status = if sol.converged {
        "converged"
    } else {
        "NOT CONVERGED"
    };
    s += &format!(
        "# flowsheet {}: {status}\n\n{} unit evaluations\n\n",
        fs.name, sol.unit_evaluations
    );
    if let Some(e) = &sol.error {
        s += &format!("**error:** {}\n\n", e.message);
        for n in &e.notes {
            s += &format!("- {n}\n");
        }
        if !e.notes.is_empty() {
            s.push('\n');
        }
    }
    if !sol.loops.is_empty() {
        s += "## Recycle loops\n\n| blocks | tears | cycles | converged | iterations (last, all) | last residual |\n|---|---|---|---|---|---|\n";
        for l in &sol.loops {
            s += &format!(
                "| {} | {}{} | {} | {} | {}, {} | {} |\n",
                l.blocks.join(", "),
                l.tears.join(", "),
                if l.minimal_tears { "" } else { " (greedy)" },
                l.cycles,
                if l.converged { "yes" } else { "**no**" },
                l.iterations,
                l.total_iterations,
                l.history.last().map_or("-".into(), |r| format!("{r:.2e}"))
            );
        }
        s.push('\n');
    }
    if !sol.specs.is_empty() {
        s += "## Design specs\n\n| varies | to | value | target | error | met |\n|---|---|---|---|---|---|\n";
        for p in &sol.specs {
            s += &format!(
                "| {} | {} | {} | {} | {:.2e} | {} |\n",
                p.vary,
                num(p.vary_value),
                num(p.value),
                num(p.target),
                p.error,
                if p.converged { "yes" } else { "**no**" }
            );
        }
        s.push('\n');
    }
    let comps = present(sol);
    // Each column in the unit the flowsheet asks for (`table.T = degC`), else the default.
    let col = |name: &str, unit: &str, scale: f64| -> (String, f64, f64) {
        fs.table
            .iter()
            .find(|t| !t.output && t.column == name)
            .map_or((unit.to_string(), scale, 0.0), |t| {
                (t.unit.clone(), t.scale, t.offset)
            })
    };
    let (tu, ts, to) = col("T", "K", 1.0);
    let (pu, ps, po) = col("P", "kPa", 1e3);
    let (nu, ns, no) = col("molar_flow", "kmol/h", 1.0 / 3.6);
    let (mu, ms, mo) = col("mass_flow", "kg/h", 1.0 / 3600.0);
    s += &format!(
        "## Streams\n\nT in {tu}, P in {pu}, molar flow in {nu}, mass flow in {mu}; mole fractions.\n\n| stream | phase | T | P | molar flow | mass flow |"
    );
    for &c in &comps {
        s += &format!(" {} |", m.components[c].name);
    }
    s += "\n|---|---|---|---|---|---|";
    for _ in &comps {
        s += "---|";
    }
    s.push('\n');
    for (st, decl) in sol.streams.iter().zip(&fs.streams) {
        if decl.energy {
            continue;
        }
        let total = st.total();
        s += &format!(
            "| {} | {} | {} | {} | {} | {} |",
            decl.name,
            phase_label(st),
            num(st.t / ts - to),
            num(st.p / ps - po),
            num(total / ns - no),
            num(st.mass_flow(m) / ms - mo)
        );
        for &c in &comps {
            let x = if total > 0.0 {
                st.flows[c] / total
            } else {
                0.0
            };
            s += &format!(" {} |", num(x));
        }
        s.push('\n');
    }
    s.push('\n');
    if fs.streams.iter().any(|x| x.energy) {
        s += "## Energy streams\n\nThe power each delivers, in the unit it is declared in.\n\n| stream | power | unit |\n|---|---|---|\n";
        for (k, decl) in fs.streams.iter().enumerate() {
            if decl.energy {
                let (u, scale) = decl.unit.clone().unwrap_or(("W".into(), 1.0));
                s += &format!("| {} | {} | {u} |\n", decl.name, num(sol.power[k] / scale));
            }
        }
        s.push('\n');
    }
    let with_results: Vec<usize> = (0..fs.blocks.len())
        .filter(|&b| !sol.results[b].is_empty())
        .collect();
    if !with_results.is_empty() {
        s += "## Units\n\n| block | unit | results (SI) |\n|---|---|---|\n";
        for b in with_results {
            let r: Vec<String> = sol.results[b]
                .iter()
                .map(|(k, v)| format!("{k} = {}", num(*v)))
                .collect();
            s += &format!(
                "| {} | {} | {} |\n",
                fs.blocks[b].name,
                fs.blocks[b].unit.name,
                r.join(", ")
            );
        }
        s.push('\n');
    }
    if !sol.outputs.is_empty() {
        s += "## Outputs\n\n| output | value | unit |\n|---|---|---|\n";
        for (n, v) in &sol.outputs {
            // In the unit the flowsheet shows it in (`table.profit = USD/day`), else in SI.
            match fs.table.iter().find(|t| t.output && &t.column == n) {
                Some(t) => {
                    s += &format!(
                        "| {n} | {} | {} |\n",
                        num((*v - t.offset) / t.scale),
                        t.unit
                    )
                }
                None => s += &format!("| {n} | {} | SI |\n", num(*v)),
            }
        }
        s.push('\n');
    }
    s
}

/// A stream's phase in words: for water and steam, whether it is liquid, vapour or wet.
fn phase_label(st: &StreamState) -> String {
    match st.phase {
        Phase::Vapour => "vapour".into(),
        Phase::Liquid => "liquid".into(),
        Phase::Water if st.vf <= 0.0 => "water".into(),
        Phase::Water if st.vf >= 1.0 => "steam".into(),
        Phase::Water => format!("wet steam, vf {}", num(st.vf)),
    }
}

/// The solution as JSON, streams by name with component flows by name (SI).
pub fn to_json(m: &Model, fs: &Flowsheet, sol: &Solution) -> Value {
    let streams: serde_json::Map<String, Value> = sol
        .streams
        .iter()
        .zip(&fs.streams)
        .enumerate()
        .map(|(k, (st, d))| {
            if d.energy {
                return (d.name.clone(), json!({"power": sol.power[k]}));
            }
            let flows: serde_json::Map<String, Value> = st
                .flows
                .iter()
                .zip(&m.components)
                .filter(|(f, _)| **f > 0.0)
                .map(|(f, c)| (c.name.clone(), json!(f)))
                .collect();
            (
                d.name.clone(),
                json!({"phase": st.phase, "vapor_fraction": st.vf, "T": st.t, "P": st.p, "molar_flow": st.total(), "mass_flow": st.mass_flow(m), "component_flows": flows}),
            )
        })
        .collect();
    let blocks: serde_json::Map<String, Value> = fs
        .blocks
        .iter()
        .enumerate()
        .map(|(b, d)| {
            (
                d.name.clone(),
                json!({"unit": d.unit.name, "params": sol.params[b], "results": sol.results[b]}),
            )
        })
        .collect();
    let outputs: serde_json::Map<String, Value> = sol
        .outputs
        .iter()
        .map(|(n, v)| (n.clone(), json!(v)))
        .collect();
    json!({
        "flowsheet": fs.name,
        "converged": sol.converged,
        "error": sol.error,
        "unit_evaluations": sol.unit_evaluations,
        "loops": sol.loops,
        "specs": sol.specs,
        "streams": streams,
        "blocks": blocks,
        "outputs": outputs,
    })
}

/// The DOT diagram laid out and drawn as SVG by layout-rs (deterministic: the same graph gives
/// the same picture). `None` if the layout fails, which never stops a run.
pub fn svg(dot: &str) -> Option<String> {
    use layout::backends::svg::SVGWriter;
    use layout::gv::{DotParser, GraphBuilder};
    let dot = dot.to_string();
    std::panic::catch_unwind(move || {
        let tree = DotParser::new(&dot).process().ok()?;
        let mut gb = GraphBuilder::new();
        gb.visit_graph(&tree);
        let mut graph = gb.get();
        let mut out = SVGWriter::new();
        graph.do_it(false, false, false, &mut out);
        Some(out.finalize())
    })
    .ok()
    .flatten()
}

/// The flowsheet as a Graphviz digraph: blocks as boxes, streams as edges (feeds and products
/// from and to points), torn streams dashed.
pub fn dot(m: &Model, fs: &Flowsheet, sol: Option<&Solution>) -> String {
    let torn: Vec<&str> = sol
        .map(|s| {
            s.loops
                .iter()
                .flat_map(|l| l.tears.iter().map(String::as_str))
                .collect()
        })
        .unwrap_or_default();
    let mut producer = vec![None; fs.streams.len()];
    let mut consumer = vec![None; fs.streams.len()];
    for b in &fs.blocks {
        let (_, outlets) = crate::flowsheet::units::ports(&m[b.unit]);
        for (port, streams) in &b.connections {
            for s in streams {
                if outlets.contains(&port.as_str()) {
                    producer[s.index] = Some(b.name.clone());
                } else {
                    consumer[s.index] = Some(b.name.clone());
                }
            }
        }
    }
    let mut s = format!(
        "digraph \"{}\" {{\n  rankdir=LR;\n  node [shape=box];\n",
        fs.name
    );
    for b in &fs.blocks {
        s += &format!(
            "  \"{}\" [label=\"{}\\n{}\"];\n",
            b.name, b.name, b.unit.name
        );
    }
    for (i, st) in fs.streams.iter().enumerate() {
        let from = producer[i].clone().unwrap_or_else(|| {
            s += &format!("  \"in:{}\" [shape=point];\n", st.name);
            format!("in:{}", st.name)
        });
        let to = consumer[i].clone().unwrap_or_else(|| {
            s += &format!("  \"out:{}\" [shape=point];\n", st.name);
            format!("out:{}", st.name)
        });
        let style = if torn.contains(&st.name.as_str()) {
            ", style=dashed"
        } else {
            ""
        };
        s += &format!("  \"{from}\" -> \"{to}\" [label=\"{}\"{style}];\n", st.name);
    }
    s += "}\n";
    s
}
