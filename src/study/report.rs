//! A study's result as Markdown tables and deterministic SVG figures.

use super::StudyResult;
use crate::base::fmt::fmt_number;

fn num(x: f64) -> String {
    if x.is_finite() {
        fmt_number(x)
    } else {
        "-".into()
    }
}

/// A value in the unit it was written in, and the unit for a heading.
fn shown(x: f64, u: Option<&crate::ir::DisplayUnit>) -> String {
    match u {
        Some(u) => num((x - u.offset) / u.scale),
        None => num(x),
    }
}

/// A value in a unit, as a number (for figures).
fn in_unit(x: f64, u: Option<&crate::ir::DisplayUnit>) -> f64 {
    match u {
        Some(u) => (x - u.offset) / u.scale,
        None => x,
    }
}

/// A spread (a standard deviation or error) in a unit: scaled, without the unit's offset.
fn spread(x: f64, u: Option<&crate::ir::DisplayUnit>) -> String {
    match u {
        Some(u) => num(x / u.scale),
        None => num(x),
    }
}

fn heading(name: &str, u: Option<&crate::ir::DisplayUnit>) -> String {
    match u {
        Some(u) => format!("{name} ({})", u.unit),
        None => name.to_string(),
    }
}

/// The result as Markdown: inputs in the units the study wrote them in, other quantities in SI.
pub fn markdown(r: &StudyResult) -> String {
    let mut s = format!("# study {} on {} ({})\n\n", r.study, r.flowsheet, r.method);
    if !r.complete {
        s.push_str("One shard of the study: merge the shards for its statistics.\n\n");
    }
    if r.runs > 0 {
        s.push_str(&format!(
            "{} samples per point of {} (seed {}).\n\n",
            r.runs,
            r.sampled.join(", "),
            r.seed.unwrap_or(1)
        ));
    }
    if let Some(sr) = &r.search {
        search_summary(r, sr, &mut s);
    }
    points_table(r, &mut s);
    if r.runs > 0 {
        statistics_table(r, &mut s);
    }
    if !r.failures.is_empty() {
        failures_table(r, &mut s);
    }
    s
}

/// The search's outcome: the optimum, the objective there, the counts and the active
/// constraints.
fn search_summary(r: &StudyResult, sr: &super::search::SearchReport, s: &mut String) {
    s.push_str(&format!(
        "## {}\n\n{}: {}\n\n",
        r.objective.clone().unwrap_or_default(),
        sr.method,
        sr.status
    ));
    if sr.found {
        s.push_str("| input | optimum |\n|---|---|\n");
        for (i, x) in r.inputs.iter().zip(&sr.x) {
            s.push_str(&format!(
                "| {} | {} |\n",
                heading(&i.name, i.unit.as_ref()),
                shown(*x, i.unit.as_ref())
            ));
        }
        s.push_str(&format!(
            "\nobjective {}{}\n\n",
            shown(sr.objective, r.objective_unit.as_ref()),
            r.objective_unit
                .as_ref()
                .map_or(String::new(), |u| format!(" {}", u.unit))
        ));
    } else {
        s.push_str("**No feasible point was found.**\n\n");
    }
    s.push_str(&format!(
        "{} points ({} flowsheet solves): {} infeasible, {} with a failed solve.\n\n",
        sr.points, sr.flowsheet_solves, sr.infeasible, sr.unconverged
    ));
    if sr.active.is_empty() {
        s.push_str("No constraint is active at the optimum.\n\n");
    } else {
        s.push_str(&format!(
            "Active constraints: {}.\n\n",
            sr.active.join("; ")
        ));
    }
}

/// The points table: inputs, objective, report quantities, constraints and status per point.
fn points_table(r: &StudyResult, s: &mut String) {
    let mut head = vec!["point".to_string()];
    head.extend(r.inputs.iter().map(|i| heading(&i.name, i.unit.as_ref())));
    if r.objective.is_some() {
        head.push(heading("objective", r.objective_unit.as_ref()));
    }
    let sampled = r.runs > 0;
    for (name, u) in r.report.iter().zip(&r.report_units) {
        if sampled {
            head.push(heading(&format!("{name} mean"), u.as_ref()));
            head.push(heading(&format!("{name} std"), u.as_ref()));
        } else {
            head.push(heading(name, u.as_ref()));
        }
    }
    for (k, c) in r.constraints.iter().enumerate() {
        head.push(if sampled && r.per_sample[k] {
            format!("P[{c} broken]")
        } else {
            format!("{c} (lhs - rhs)")
        });
    }
    head.push("status".into());
    s.push_str(
        "## points\n\nInputs in the units the study gives them, outputs in the units the flowsheet shows them in; other quantities in SI units.\n\n",
    );
    s.push_str(&format!("| {} |\n", head.join(" | ")));
    s.push_str(&format!("|{}\n", "---|".repeat(head.len())));
    for p in &r.points {
        let mut row = vec![match &p.name {
            Some(n) => format!("{} ({n})", p.point),
            None => p.point.to_string(),
        }];
        row.extend(
            p.x.iter()
                .zip(&r.inputs)
                .map(|(x, i)| shown(*x, i.unit.as_ref())),
        );
        if r.objective.is_some() {
            row.push(shown(p.objective, r.objective_unit.as_ref()));
        }
        for (sm, u) in p.report.iter().zip(&r.report_units) {
            row.push(shown(sm.mean, u.as_ref()));
            if sampled {
                row.push(spread(sm.std, u.as_ref()));
            }
        }
        for (k, c) in p.constraints.iter().enumerate() {
            row.push(if sampled && r.per_sample[k] {
                num(p.broken[k])
            } else {
                num(*c)
            });
        }
        row.push(if !p.failed.is_empty() {
            format!("{} of {} failed", p.failed.len(), p.evaluated)
        } else if p.feasible || r.constraints.is_empty() {
            "ok".into()
        } else {
            "infeasible".into()
        });
        s.push_str(&format!("| {} |\n", row.join(" | ")));
    }
}

/// The statistics of each report quantity at each point.
fn statistics_table(r: &StudyResult, s: &mut String) {
    s.push_str("\n## statistics\n\n| point | quantity | mean | std | sem | p05 | p50 | p95 | CVaR low 5 % | CVaR high 5 % |\n|---|---|---|---|---|---|---|---|---|---|\n");
    for p in &r.points {
        for ((name, sm), u) in r.report.iter().zip(&p.report).zip(&r.report_units) {
            let u = u.as_ref();
            s.push_str(&format!(
                "| {} | {} | {} | {} | {} | {} | {} | {} | {} | {} |\n",
                p.point,
                heading(name, u),
                shown(sm.mean, u),
                spread(sm.std, u),
                spread(sm.sem, u),
                shown(sm.p05, u),
                shown(sm.p50, u),
                shown(sm.p95, u),
                shown(sm.cvar05_low, u),
                shown(sm.cvar95_high, u)
            ));
        }
    }
}

/// Every failed sample and point, with its inputs and error.
fn failures_table(r: &StudyResult, s: &mut String) {
    s.push_str(&format!(
        "\n## failed ({})\n\n| point | sample | inputs | error |\n|---|---|---|---|\n",
        r.failures.len()
    ));
    for f in &r.failures {
        let units = r
            .inputs
            .iter()
            .map(|i| i.unit.as_ref())
            .chain(r.sample_units.iter().map(|u| u.as_ref()));
        let inputs: Vec<String> = f
            .inputs
            .iter()
            .zip(units)
            .map(|(x, u)| match u {
                Some(u) => format!("{} {}", shown(*x, Some(u)), u.unit),
                None => num(*x),
            })
            .collect();
        s.push_str(&format!(
            "| {} | {} | {} | {} |\n",
            f.point,
            f.sample.map_or("-".into(), |k| k.to_string()),
            inputs.join(", "),
            f.error.replace('|', "/")
        ));
    }
}

/// The result as JSON (non-finite numbers as `null`).
pub fn json(r: &StudyResult) -> serde_json::Value {
    serde_json::to_value(r).unwrap_or(serde_json::Value::Null)
}

use plotters::prelude::*;

const PALETTE: [RGBColor; 6] = [
    RGBColor(0x1f, 0x77, 0xb4),
    RGBColor(0xd6, 0x27, 0x28),
    RGBColor(0x2c, 0xa0, 0x2c),
    RGBColor(0xff, 0x7f, 0x0e),
    RGBColor(0x94, 0x67, 0xbd),
    RGBColor(0x8c, 0x56, 0x4b),
];

/// The figure backend failed (with its message).
#[derive(Debug)]
struct FigureError(#[allow(dead_code)] String);

fn err<E: std::fmt::Debug>(e: E) -> FigureError {
    FigureError(format!("figure: {e:?}"))
}

fn range(v: impl Iterator<Item = f64>) -> (f64, f64) {
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for x in v.filter(|x| x.is_finite()) {
        lo = lo.min(x);
        hi = hi.max(x);
    }
    if !lo.is_finite() {
        return (-1.0, 1.0);
    }
    let pad = ((hi - lo) * 0.08).max(1e-9 * (1.0 + hi.abs()));
    (lo - pad, hi + pad)
}

fn label_fmt(v: &f64, scale: f64) -> String {
    if scale > 0.0 && !(1e-2..1e5).contains(&scale) {
        format!("{v:.2e}")
    } else {
        let s = format!("{v:.3}");
        let s = s.trim_end_matches('0').trim_end_matches('.');
        if s == "-0" {
            "0".into()
        } else {
            s.to_string()
        }
    }
}

/// One chart: lines (label, points), dots, vertical marks (label, x), in an SVG.
struct Chart<'a> {
    title: String,
    x_desc: &'a str,
    y_desc: String,
    lines: Vec<(String, Vec<(f64, f64)>)>,
    dots: Vec<(f64, f64)>,
    marks: Vec<(String, f64)>,
    /// Mark the lines' points (not for histogram outlines).
    markers: bool,
}

fn draw(c: &Chart) -> Result<String, FigureError> {
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (720, 440)).into_drawing_area();
        root.fill(&WHITE).map_err(err)?;
        let xs = c
            .lines
            .iter()
            .flat_map(|l| l.1.iter().map(|p| p.0))
            .chain(c.dots.iter().map(|p| p.0))
            .chain(c.marks.iter().map(|m| m.1));
        let ys = c
            .lines
            .iter()
            .flat_map(|l| l.1.iter().map(|p| p.1))
            .chain(c.dots.iter().map(|p| p.1));
        let (x0, x1) = range(xs);
        let (y0, y1) = range(ys);
        let mut chart = ChartBuilder::on(&root)
            .caption(&c.title, ("sans-serif", 16))
            .margin(10)
            .x_label_area_size(40)
            .y_label_area_size(70)
            .build_cartesian_2d(x0..x1, y0..y1)
            .map_err(err)?;
        let (xs, ys) = (x0.abs().max(x1.abs()), y0.abs().max(y1.abs()));
        chart
            .configure_mesh()
            .x_desc(c.x_desc)
            .y_desc(c.y_desc.as_str())
            .x_label_formatter(&|v| label_fmt(v, xs))
            .y_label_formatter(&|v| label_fmt(v, ys))
            .light_line_style(WHITE)
            .draw()
            .map_err(err)?;
        for (k, (name, x)) in c.marks.iter().enumerate() {
            let s = chart
                .draw_series(DashedLineSeries::new(
                    vec![(*x, y0), (*x, y1)],
                    6,
                    4,
                    BLACK.stroke_width(1),
                ))
                .map_err(err)?;
            if k == 0 {
                s.label(name.as_str())
                    .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], BLACK));
            }
        }
        if !c.dots.is_empty() {
            chart
                .draw_series(
                    c.dots
                        .iter()
                        .map(|p| Circle::new(*p, 3, RGBColor(0x88, 0x88, 0x88).filled())),
                )
                .map_err(err)?
                .label("evaluated")
                .legend(|(x, y)| Circle::new((x + 9, y), 3, RGBColor(0x88, 0x88, 0x88).filled()));
        }
        for (k, (name, pts)) in c.lines.iter().enumerate() {
            let colour = PALETTE[k % PALETTE.len()];
            chart
                .draw_series(LineSeries::new(pts.iter().copied(), colour.stroke_width(2)))
                .map_err(err)?
                .label(name.as_str())
                .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], colour));
            if c.markers {
                chart
                    .draw_series(pts.iter().map(|p| Circle::new(*p, 2, colour.filled())))
                    .map_err(err)?;
            }
        }
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::UpperRight)
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .draw()
            .map_err(err)?;
        root.present().map_err(err)?;
    }
    Ok(svg)
}

/// A histogram as a step outline: (x, y) corners.
fn steps(x: &[f64], bins: usize, lo: f64, hi: f64) -> Vec<(f64, f64)> {
    let width = ((hi - lo) / bins as f64).max(1e-300);
    let mut counts = vec![0usize; bins];
    for v in x {
        let k = (((v - lo) / width).floor().max(0.0) as usize).min(bins - 1);
        counts[k] += 1;
    }
    let mut pts = vec![(lo, 0.0)];
    for (k, &c) in counts.iter().enumerate() {
        let (a, b) = (lo + k as f64 * width, lo + (k + 1) as f64 * width);
        pts.push((a, c as f64));
        pts.push((b, c as f64));
    }
    pts.push((hi, 0.0));
    pts
}

/// A quantity to histogram: its name, its value in a record, the limit to mark.
type Series = (String, Box<dyn Fn(&super::Record) -> f64>, Option<f64>);

/// The figures of a study, as (file name, SVG).
pub fn figures(r: &StudyResult) -> Vec<(String, String)> {
    let mut out = Vec::new();
    let sampled = r.runs > 0;
    if !sampled && r.search.is_none() && r.method == "one_at_a_time" {
        sensitivity_figures(r, &mut out);
    }
    if !sampled && r.search.is_none() && r.method == "grid" && r.inputs.len() == 2 {
        grid_figures(r, &mut out);
    }
    if let Some(sr) = &r.search {
        search_figure(r, sr, &mut out);
    }
    if sampled {
        distribution_figures(r, &mut out);
    }
    out
}

/// Sensitivity: each report quantity against the change of each input from the base point.
fn sensitivity_figures(r: &StudyResult, out: &mut Vec<(String, String)>) {
    if let Some(b) = r.points.first() {
        for (k, name) in r.report.iter().enumerate() {
            let mut lines = Vec::new();
            for (i, inp) in r.inputs.iter().enumerate() {
                let mut pts: Vec<(f64, f64)> = r
                    .points
                    .iter()
                    .filter(|p| {
                        (p.point == 0 || p.name.is_none())
                            && p.failed.is_empty()
                            && p.x.iter().enumerate().all(|(j, v)| j == i || *v == b.x[j])
                    })
                    .map(|p| {
                        // The change in the unit the study wrote the input in (a
                        // temperature in degC changes by its degrees Celsius).
                        let (x, x0) = (
                            in_unit(p.x[i], inp.unit.as_ref()),
                            in_unit(b.x[i], inp.unit.as_ref()),
                        );
                        let pct = if x0 != 0.0 {
                            100.0 * (x - x0) / x0.abs()
                        } else {
                            x
                        };
                        (pct, in_unit(p.report[k].mean, r.report_units[k].as_ref()))
                    })
                    .collect();
                pts.sort_by(|a, b| a.0.total_cmp(&b.0));
                pts.dedup_by(|a, b| a.0 == b.0);
                lines.push((inp.name.clone(), pts));
            }
            let c = Chart {
                title: format!("{}: {name}", r.study),
                x_desc: "change of the input from the base point, %",
                y_desc: heading(name, r.report_units[k].as_ref()),
                lines,
                dots: vec![],
                marks: vec![],
                markers: true,
            };
            if let Ok(svg) = draw(&c) {
                out.push((format!("{}.sensitivity-{}.svg", r.study, k + 1), svg));
            }
        }
    }
}

/// A grid over two inputs: each report quantity against the first input, one line per
/// level of the second (Figures 15-16 of the thesis: the profit against HX34T, a line per
/// gas strength).
fn grid_figures(r: &StudyResult, out: &mut Vec<(String, String)>) {
    let (u0, u1) = (r.inputs[0].unit.as_ref(), r.inputs[1].unit.as_ref());
    let grid: Vec<&super::PointSummary> = r
        .points
        .iter()
        .filter(|p| p.point != 0 && p.name.is_none() && p.failed.is_empty())
        .collect();
    let mut levels: Vec<f64> = grid.iter().map(|p| p.x[1]).collect();
    levels.sort_by(f64::total_cmp);
    levels.dedup();
    for (k, name) in r.report.iter().enumerate() {
        let lines = levels
            .iter()
            .map(|&l| {
                let mut pts: Vec<(f64, f64)> = grid
                    .iter()
                    .filter(|p| p.x[1] == l)
                    .map(|p| {
                        (
                            in_unit(p.x[0], u0),
                            in_unit(p.report[k].mean, r.report_units[k].as_ref()),
                        )
                    })
                    .collect();
                pts.sort_by(|a, b| a.0.total_cmp(&b.0));
                (
                    format!("{} = {}", r.inputs[1].name, fmt_number(in_unit(l, u1))),
                    pts,
                )
            })
            .collect();
        let x_desc = heading(&r.inputs[0].name, u0);
        let c = Chart {
            title: format!("{}: {name}", r.study),
            x_desc: &x_desc,
            y_desc: heading(name, r.report_units[k].as_ref()),
            lines,
            dots: vec![],
            marks: vec![],
            markers: true,
        };
        if let Ok(svg) = draw(&c) {
            out.push((format!("{}.grid-{}.svg", r.study, k + 1), svg));
        }
    }
}

/// The search path: every evaluated point and the incumbent.
fn search_figure(
    r: &StudyResult,
    sr: &super::search::SearchReport,
    out: &mut Vec<(String, String)>,
) {
    // The candidates: the cases evaluated after the search are not among them.
    let candidates: Vec<&super::PointSummary> = r
        .points
        .iter()
        .filter(|p| p.point == 0 || p.name.is_none())
        .collect();
    let ou = r.objective_unit.as_ref();
    let dots: Vec<(f64, f64)> = candidates
        .iter()
        .filter(|p| p.feasible)
        .map(|p| (p.point as f64, in_unit(p.objective, ou)))
        .collect();
    let mut path = Vec::new();
    let mut best: Option<f64> = None;
    let maximise = r.objective_sense == Some(crate::base::Sense::Maximize);
    for p in candidates.iter().filter(|p| p.feasible) {
        let better = best.is_none_or(|b| {
            if maximise {
                p.objective > b
            } else {
                p.objective < b
            }
        });
        if better {
            best = Some(p.objective);
        }
        path.push((p.point as f64, in_unit(best.unwrap_or(f64::NAN), ou)));
    }
    let c = Chart {
        title: format!(
            "{}: {} ({})",
            r.study,
            r.objective.clone().unwrap_or_default(),
            sr.method
        ),
        x_desc: "point evaluated",
        y_desc: heading("objective", ou),
        lines: vec![("best so far".into(), path)],
        dots,
        marks: vec![],
        markers: true,
    };
    if let Ok(svg) = draw(&c) {
        out.push((format!("{}.search.svg", r.study), svg));
    }
}

/// Distributions: at each point of a Monte-Carlo (or at the start and the optimum of a
/// search), with constraint limits marked.
fn distribution_figures(r: &StudyResult, out: &mut Vec<(String, String)>) {
    let shown: Vec<usize> = match &r.search {
        Some(sr) => {
            let mut v = vec![0];
            if let Some(k) = sr.optimum.filter(|&k| k != 0) {
                v.push(k);
            }
            v
        }
        None => r
            .points
            .iter()
            .map(|p| p.point)
            .take(PALETTE.len())
            .collect(),
    };
    let values = |pt: usize, f: &dyn Fn(&super::Record) -> f64| -> Vec<f64> {
        r.records
            .iter()
            .filter(|x| x.point == pt && x.converged)
            .map(f)
            .filter(|v| v.is_finite())
            .collect()
    };
    let mut series: Vec<Series> = Vec::new();
    let mut units: Vec<Option<&crate::ir::DisplayUnit>> = Vec::new();
    for (k, name) in r.report.iter().enumerate() {
        let u = r.report_units[k].clone();
        units.push(r.report_units[k].as_ref());
        series.push((
            name.clone(),
            Box::new(move |x: &super::Record| in_unit(x.report[k], u.as_ref())),
            None,
        ));
    }
    for (k, name) in r.statistics.iter().enumerate() {
        series.push((
            name.clone(),
            Box::new(move |x: &super::Record| x.statistics[k]),
            // A probability's margin is plotted against zero, where the event begins.
            matches!(r.statistic_kinds.get(k), Some(crate::ir::StatKind::Prob)).then_some(0.0),
        ));
    }
    for (k, name) in r.constraints.iter().enumerate() {
        let limit = r
            .records
            .iter()
            .find(|x| x.converged && x.limits.get(k).is_some_and(|v| v.is_finite()))
            .map(|x| x.limits[k]);
        if let Some(l) = limit {
            series.push((
                name.clone(),
                Box::new(move |x: &super::Record| x.constraints[k] + x.limits[k]),
                Some(l),
            ));
        }
    }
    for (k, (name, f, limit)) in series.iter().enumerate() {
        let all: Vec<Vec<f64>> = shown.iter().map(|&p| values(p, f.as_ref())).collect();
        let (lo, hi) = range(all.iter().flatten().copied().chain(limit.iter().copied()));
        let lines = shown
            .iter()
            .zip(&all)
            .filter(|(_, v)| !v.is_empty())
            .map(|(p, v)| {
                let what = match &r.search {
                    Some(sr) if Some(*p) == sr.optimum => "optimum".to_string(),
                    Some(_) => "start".to_string(),
                    None => format!("point {p}"),
                };
                (what, steps(v, 40, lo, hi))
            })
            .collect();
        let x_desc = match units.get(k).copied().flatten() {
            Some(u) => format!("value ({})", u.unit),
            None => "value (SI units)".to_string(),
        };
        let c = Chart {
            title: format!("{}: {name}", r.study),
            x_desc: &x_desc,
            y_desc: "samples per bin".into(),
            lines,
            dots: vec![],
            marks: limit.iter().map(|l| ("limit".to_string(), *l)).collect(),
            markers: false,
        };
        if let Ok(svg) = draw(&c) {
            out.push((format!("{}.distribution-{}.svg", r.study, k + 1), svg));
        }
    }
}

/// The price of robustness: searches over the same samples of the same flowsheet, side by side
/// at their optima, and how each report quantity's mean and standard deviation change from the
/// first of them to each other. One (file name, Markdown) per group of two or more.
pub fn compare(results: &[&StudyResult]) -> Vec<(String, String)> {
    let mut groups: Vec<Vec<&StudyResult>> = Vec::new();
    for r in results {
        let searched = r.search.as_ref().is_some_and(|s| s.found);
        if r.sampling.is_empty() || !searched {
            continue;
        }
        match groups.iter_mut().find(|g| g[0].sampling == r.sampling) {
            Some(g) => g.push(r),
            None => groups.push(vec![r]),
        }
    }
    let mut out = Vec::new();
    for g in groups.into_iter().filter(|g| g.len() > 1) {
        let first = g[0];
        let shared: Vec<String> = first
            .report
            .iter()
            .filter(|q| g.iter().all(|r| r.report.contains(q)))
            .cloned()
            .collect();
        // In the unit the flowsheet shows the quantity in.
        let at_optimum = |r: &StudyResult, q: &str| -> Option<(f64, f64)> {
            let k = r.report.iter().position(|x| x == q)?;
            let p = &r.points[r.search.as_ref()?.optimum?];
            let u = r.report_units[k].as_ref();
            Some((
                in_unit(p.report[k].mean, u),
                p.report[k].std / u.map_or(1.0, |u| u.scale),
            ))
        };
        let unit = |q: &str| -> String {
            let k = first.report.iter().position(|x| x == q);
            match k.and_then(|k| first.report_units[k].as_ref()) {
                Some(u) => format!(" ({})", u.unit),
                None => String::new(),
            }
        };
        let mut s = format!(
            "# robustness on {}\n\nSearches over the same {} samples of {} (seed {}), each at its optimum.\n\n",
            first.flowsheet,
            first.runs,
            first.sampled.join(", "),
            first.seed.unwrap_or(1)
        );
        let mut head = vec!["study".to_string(), "objective".into(), "optimum".into()];
        for q in &shared {
            head.push(format!("mean({q}){}", unit(q)));
            head.push(format!("std({q}){}", unit(q)));
        }
        s.push_str(&format!(
            "| {} |\n|{}\n",
            head.join(" | "),
            "---|".repeat(head.len())
        ));
        for r in &g {
            let sr = r.search.as_ref().expect("searched");
            let x: Vec<String> = r
                .inputs
                .iter()
                .zip(&sr.x)
                .map(|(i, v)| match &i.unit {
                    Some(u) => format!("{} = {} {}", i.name, shown(*v, Some(u)), u.unit),
                    None => format!("{} = {}", i.name, num(*v)),
                })
                .collect();
            let mut row = vec![
                r.study.clone(),
                r.objective.clone().unwrap_or_default(),
                x.join(", "),
            ];
            for q in &shared {
                let (m, sd) = at_optimum(r, q).unwrap_or((f64::NAN, f64::NAN));
                row.push(num(m));
                row.push(num(sd));
            }
            s.push_str(&format!("| {} |\n", row.join(" | ")));
        }
        s.push_str(&format!(
            "\nPrice of robustness, from `{}`:\n\n",
            first.study
        ));
        for r in &g[1..] {
            for q in &shared {
                if let (Some((m0, s0)), Some((m1, s1))) = (at_optimum(first, q), at_optimum(r, q)) {
                    let u = unit(q);
                    s.push_str(&format!(
                        "- `{}`: mean({q}){u} {} -> {} ({}), std({q}){u} {} -> {} ({})\n",
                        r.study,
                        num(m0),
                        num(m1),
                        num(m1 - m0),
                        num(s0),
                        num(s1),
                        num(s1 - s0)
                    ));
                }
            }
        }
        out.push((format!("{}.robustness.md", first.study), s));
    }
    out
}
