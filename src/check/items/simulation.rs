//! Scenarios (`nominal`, `constant`, `switching`, `random`, `setpoints`) and closed-loop
//! simulations.

use super::constructor;
use crate::check::eval::plural;
use crate::check::{Checker, Signature};
use crate::error::{codes, Error};
use crate::ir::{
    Controller, Id, Matrix, OperatingPoint, Plant, PlantKind, Scenario, ScenarioKind, Simulation,
    SimulationKind,
};
use crate::syntax::ast::{Decl, DeclKind, Expr, ExprKind, Span};
use crate::units::Dim;

const CONSTANT: Signature = &[("value", true)];
const SWITCHING: Signature = &[("period", true)];
const RANDOM: Signature = &[("count", true), ("seed", true)];
const SETPOINTS: Signature = &[("times", true), ("values", true)];
const CLOSED_LOOP: Signature = &[
    ("controllers", true),
    ("plant", true),
    ("steps", true),
    ("scenarios", true),
    ("operating_state", false),
    ("operating_input", false),
    ("operating_disturbance", false),
];
const HORIZON_SWEEP: Signature = &[
    ("controllers", true),
    ("plant", true),
    ("steps", true),
    ("scenario", true),
    ("horizons", true),
    ("operating_state", false),
    ("operating_input", false),
    ("operating_disturbance", false),
];

pub(super) fn check_scenario(c: &mut Checker, d: &Decl) -> Option<Scenario> {
    let (f, args, span) = constructor(
        c,
        d,
        &["nominal", "constant", "switching", "random", "setpoints"],
    )?;
    let mut dim = Dim::NONE;
    let scenario = match f.name.as_str() {
        "nominal" => {
            c.bind(f, args, &[], span)?;
            ScenarioKind::Nominal
        }
        "constant" => {
            let b = c.bind(f, args, CONSTANT, span)?;
            // In the unit of the plant's disturbances, checked by the simulations that use it.
            let (value, d) = b.get("value").and_then(|e| {
                let n = c.num(e)?;
                let d = n.dim;
                c.vector_from(n, e.span, "`value`", None, &d, true, None)
                    .map(|v| (v, d))
            })?;
            dim = d;
            ScenarioKind::Constant { value }
        }
        "switching" => {
            let b = c.bind(f, args, SWITCHING, span)?;
            let period = b.get("period").and_then(|e| c.count_of(e, "`period`", 1))?;
            ScenarioKind::Switching { period }
        }
        "random" => {
            let b = c.bind(f, args, RANDOM, span)?;
            let count = b.get("count").and_then(|e| c.count_of(e, "`count`", 1));
            let seed = b.get("seed").and_then(|e| c.count_of(e, "`seed`", 0));
            let (Some(count), Some(seed)) = (count, seed) else {
                return None;
            };
            ScenarioKind::Random {
                count,
                seed: seed as u64,
            }
        }
        _ => {
            let b = c.bind(f, args, SETPOINTS, span)?;
            let te = b.get("times");
            let times = te.and_then(|e| c.vector_of(e, "`times`", None, &Dim::NONE, false, None));
            let values = b.get("values").and_then(|e| c.num(e));
            if let Some(v) = &values {
                dim = v.dim;
            }
            let (Some(times), Some(values), Some(te)) = (times, values, te) else {
                return None;
            };
            if times.iter().any(|t| t.fract() != 0.0 || *t < 0.0)
                || times.windows(2).any(|w| w[1] <= w[0])
            {
                c.error(
                    Error::new(
                        codes::NOT_INCREASING,
                        "set-point times must be increasing whole sampling intervals",
                        te.span,
                    )
                    .label("not increasing whole numbers"),
                );
                return None;
            }
            let rows = if values.m.cols == 1 {
                values.m.rows
            } else {
                values.m.cols
            };
            if rows != times.len() {
                c.error(
                    Error::new(
                        codes::PLANT_MISMATCH,
                        format!("{} set-point times but {} set-points", times.len(), rows),
                        span,
                    )
                    .label("one set-point per time"),
                );
                return None;
            }
            // One row per change.
            let values = if values.m.cols == 1 {
                values.m
            } else if values.m.rows == 1 {
                Matrix::column(values.m.data)
            } else {
                crate::check::value::transpose(&values.m)
            };
            ScenarioKind::Setpoints {
                times: times.iter().map(|t| *t as usize).collect(),
                values,
            }
        }
    };
    Some(Scenario {
        name: d.name.name.clone(),
        scenario,
        dim,
        span: d.name.span,
    })
}

/// A list of references: `[a, b]` or a single name.
fn refs(c: &mut Checker, e: &Expr, kind: DeclKind) -> Option<Vec<String>> {
    match &e.kind {
        ExprKind::Matrix(rows) => {
            let names = rows
                .iter()
                .flatten()
                .map(|el| c.expect_ref(el, kind))
                .collect();
            crate::check::all(names)
        }
        _ => c.expect_ref(e, kind).map(|n| vec![n]),
    }
}

pub(super) fn check_simulation(c: &mut Checker, d: &Decl) -> Option<Simulation> {
    let (f, args, span) = constructor(c, d, &["closed_loop", "horizon_sweep"])?;
    let sweep = f.name == "horizon_sweep";
    let b = c.bind(
        f,
        args,
        if sweep { HORIZON_SWEEP } else { CLOSED_LOOP },
        span,
    )?;
    let controllers = b
        .get("controllers")
        .and_then(|e| refs(c, e, DeclKind::Controller));
    let plant = b
        .get("plant")
        .and_then(|e| c.expect_ref(e, DeclKind::Plant));
    let steps = b.get("steps").and_then(|e| c.count_of(e, "`steps`", 1));
    let scenario_arg = if sweep { "scenario" } else { "scenarios" };
    let scenarios = b
        .get(scenario_arg)
        .and_then(|e| refs(c, e, DeclKind::Scenario));
    let kind = if sweep {
        let h = b.get("horizons").and_then(|e| horizons(c, e))?;
        SimulationKind::HorizonSweep { horizons: h }
    } else {
        SimulationKind::ClosedLoop
    };
    let (Some(controllers), Some(plant), Some(steps), Some(scenarios)) =
        (controllers, plant, steps, scenarios)
    else {
        return None;
    };
    // A referenced item that failed its own check is already reported.
    let plant_id = c.model.find::<Plant>(&plant)?;
    let controller_ids = controllers
        .iter()
        .map(|n| c.model.find::<Controller>(n))
        .collect::<Option<Vec<_>>>()?;
    let scenario_ids = scenarios
        .iter()
        .map(|n| c.model.find::<crate::ir::Scenario>(n))
        .collect::<Option<Vec<_>>>()?;
    let p = c.model[plant_id].clone();
    let sizes = match &p.plant {
        PlantKind::Linear { system, d, .. } => {
            let s = &c.model[*system];
            (s.states.size, s.inputs.size, d.cols)
        }
        PlantKind::Ode(o) => (o.states.len(), o.inputs.len(), o.disturbances.len()),
    };
    let target = SimTarget {
        plant: &p,
        plant_name: &plant,
        controllers: &controller_ids,
        sizes,
    };
    let mut problems: Vec<Error> = Vec::new();
    let ctrl_span = b.get("controllers").map_or(span, |e| e.span);
    for id in &controller_ids {
        controller_problems(c, &target, id, ctrl_span, &mut problems);
    }
    let sc_span = b.get(scenario_arg).map_or(span, |e| e.span);
    for id in &scenario_ids {
        scenario_problems(c, &target, id, sc_span, &mut problems);
    }
    c.report_all(problems)?;
    let operating_point = match operating_point(c, &b, &p, span) {
        Ok(op) => op,
        Err(()) => return None,
    };
    Some(Simulation {
        name: d.name.name.clone(),
        kind,
        controllers: controller_ids,
        plant: plant_id,
        steps,
        scenarios: scenario_ids,
        operating_point,
        span: d.name.span,
    })
}

/// What a simulation's controllers and scenarios must fit: its plant, as named in the
/// simulation, and its controllers.
struct SimTarget<'a> {
    plant: &'a Plant,
    plant_name: &'a str,
    controllers: &'a [Id<Controller>],
    /// The plant's numbers of states, inputs and disturbances.
    sizes: (usize, usize, usize),
}

/// A controller whose system does not fit the plant: other sizes, or no sampling time for an
/// ODE plant.
fn controller_problems(
    c: &Checker,
    t: &SimTarget<'_>,
    id: &Id<Controller>,
    ctrl_span: Span,
    problems: &mut Vec<Error>,
) {
    let (p, plant) = (t.plant, t.plant_name);
    let (pn, pm, _) = t.sizes;
    let name = &id.name;
    let ctl = c.model[*id].clone();
    let sys = c.model[ctl.system].clone();
    if sys.states.size != pn || sys.inputs.size != pm {
        problems.push(
            Error::new(codes::PLANT_MISMATCH, format!("controller `{name}` is for {} states and {} inputs, but plant `{plant}` has {pn} and {pm}", sys.states.size, sys.inputs.size), ctrl_span)
                .label("sizes differ")
                .secondary(p.span, format!("{pn} states, {pm} inputs")),
        );
    }
    if matches!(p.plant, PlantKind::Ode(_)) && sys.sample_time.is_none() {
        problems.push(
            Error::new(
                codes::SAMPLE_TIME,
                format!("controller `{name}` runs an ODE plant, so its system `{}` needs a `sample_time`", sys.name),
                ctrl_span,
            )
            .label("no sampling time")
            .secondary(sys.span, "add `sample_time = ...` here"),
        );
    }
}

/// A scenario that does not fit the plant or the controllers: its unit, the size of its
/// set-points or of its constant disturbance; and a warning for a constant disturbance outside
/// the plant's bounds.
fn scenario_problems(
    c: &mut Checker,
    t: &SimTarget<'_>,
    id: &Id<crate::ir::Scenario>,
    sc_span: Span,
    problems: &mut Vec<Error>,
) {
    let (p, plant) = (t.plant, t.plant_name);
    let (pn, _, pd) = t.sizes;
    let name = &id.name;
    let sc = c.model[*id].clone();
    // Units: a constant disturbance in the plant's, set-points in the controllers' states'.
    let wanted = match &sc.scenario {
        ScenarioKind::Constant { .. } => Some((
            match &p.plant {
                PlantKind::Ode(o) => o.disturbances.first().map_or(Dim::NONE, |s| s.dim),
                PlantKind::Linear {
                    disturbance_dim, ..
                } => *disturbance_dim,
            },
            format!("the disturbances of plant `{plant}`"),
        )),
        ScenarioKind::Setpoints { .. } => t
            .controllers
            .first()
            .map(|k| &c.model[c.model[*k].system])
            .map(|s| (s.states.dim, format!("the states of system `{}`", s.name))),
        _ => None,
    };
    if let Some((want, what)) = wanted {
        if want != sc.dim {
            problems.push(
                Error::new(
                    codes::DECLARED_UNIT,
                    format!(
                        "scenario `{name}` is in {} but {what} are in {}",
                        sc.dim, want
                    ),
                    sc_span,
                )
                .label("units differ")
                .secondary(sc.span, format!("in {}", sc.dim)),
            );
        }
    }
    if let ScenarioKind::Setpoints { values, .. } = &sc.scenario {
        if values.cols != pn {
            problems.push(
                Error::new(
                    codes::PLANT_MISMATCH,
                    format!(
                        "scenario `{name}` gives set-points of {} but plant `{plant}` has {}",
                        plural(values.cols, "state"),
                        plural(pn, "state")
                    ),
                    sc_span,
                )
                .label("sizes differ")
                .secondary(
                    sc.span,
                    format!("{} per set-point", plural(values.cols, "value")),
                ),
            );
        }
    }
    if let ScenarioKind::Constant { value } = &sc.scenario {
        if value.len() != pd && value.len() != 1 {
            problems.push(
                Error::new(
                    codes::PLANT_MISMATCH,
                    format!(
                        "scenario `{name}` gives {} disturbances but plant `{plant}` has {pd}",
                        value.len()
                    ),
                    sc_span,
                )
                .label("sizes differ")
                .secondary(sc.span, format!("{} values", value.len())),
            );
        } else {
            warn_outside_bounds(c, t, &sc, name, value);
        }
    }
}

/// Warns when a constant disturbance scenario holds a disturbance outside the plant's bounds.
fn warn_outside_bounds(
    c: &mut Checker,
    t: &SimTarget<'_>,
    sc: &Scenario,
    name: &str,
    value: &[f64],
) {
    let (p, plant) = (t.plant, t.plant_name);
    let (_, _, pd) = t.sizes;
    let bounds = match &p.plant {
        PlantKind::Linear { disturbance, .. } => disturbance,
        PlantKind::Ode(o) => &o.disturbance_bounds,
    };
    let outside: Vec<usize> = (0..pd.min(bounds.lower.len()))
        .filter(|&i| {
            let v = value[if value.len() == 1 { 0 } else { i }];
            v < bounds.lower[i] || v > bounds.upper[i]
        })
        .collect();
    if !outside.is_empty() {
        let which: Vec<String> = outside.iter().map(|i| format!("{}", i + 1)).collect();
        c.warn(
            Error::warning(
                codes::OUTSIDE_BOUNDS,
                format!(
                    "scenario `{name}` holds {} outside the bounds of plant `{plant}`",
                    if outside.len() == 1 && pd == 1 {
                        "the disturbance".to_string()
                    } else {
                        format!("disturbance {}", which.join(", "))
                    }
                ),
                sc.span,
            )
            .label("outside the plant's disturbance bounds")
            .secondary(p.span, "bounds declared with this plant")
            .note("a robust controller's guarantee holds only for disturbances in its set; the simulation will report the intervals where it did not apply"),
        );
    }
}

/// Control horizons: a range `2..50` or a vector of whole numbers, each at least 1.
fn horizons(c: &mut Checker, e: &Expr) -> Option<Vec<usize>> {
    let list: Vec<f64> = if let ExprKind::Range(..) = &e.kind {
        let (lo, hi) = c.eval_range(e, &mut Default::default())?;
        (lo..=hi).map(|v| v as f64).collect()
    } else {
        c.vector_of(e, "`horizons`", None, &Dim::NONE, false, None)?
    };
    if list.is_empty()
        || list
            .iter()
            .any(|h| h.fract() != 0.0 || *h < 1.0 || *h > 10_000.0)
    {
        c.error(
            Error::new(
                codes::HORIZON,
                "control horizons must be whole numbers of intervals, at least 1",
                e.span,
            )
            .label("not a list of horizons"),
        );
        return None;
    }
    Some(list.iter().map(|h| *h as usize).collect())
}

/// The optional operating point: each part one value per plant signal, in the plant's units.
fn operating_point(
    c: &mut Checker,
    b: &crate::check::Bound<'_>,
    p: &crate::ir::Plant,
    span: crate::syntax::ast::Span,
) -> Result<Option<OperatingPoint>, ()> {
    let names = [
        "operating_state",
        "operating_input",
        "operating_disturbance",
    ];
    if names.iter().all(|n| b.get(n).is_none()) {
        return Ok(None);
    }
    let PlantKind::Ode(o) = &p.plant else {
        c.error(
            Error::new(
                codes::LINEARISATION,
                format!(
                    "an operating point is given, but plant `{}` is linear and shares the controllers' coordinates",
                    p.name
                ),
                b.get(names[0])
                    .or(b.get(names[1]))
                    .or(b.get(names[2]))
                    .map_or(span, |e| e.span),
            )
            .label("only ODE plants have an operating point"),
        );
        return Err(());
    };
    let mut parts = Vec::new();
    for (name, signals) in names.iter().zip([&o.states, &o.inputs, &o.disturbances]) {
        let Some(e) = b.get(name) else {
            parts.push(vec![0.0; signals.len()]);
            continue;
        };
        let what = format!("`{name}`");
        let v = super::signal_values(c, e, &what, signals).ok_or(())?;
        parts.push(v);
    }
    let disturbance = parts.pop().unwrap_or_default();
    let input = parts.pop().unwrap_or_default();
    let state = parts.pop().unwrap_or_default();
    Ok(Some(OperatingPoint {
        state,
        input,
        disturbance,
    }))
}
