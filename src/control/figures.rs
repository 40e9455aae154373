//! SVG figures of simulations: closed-loop trajectories (states, inputs and, for set-point
//! changes, the realised factors) per scenario, and performance and offline CPU against the
//! control horizon for sweeps. Text is written as SVG text elements, so no font files are needed
//! and the output depends only on the numbers.

use super::simulate::{Outcome, Row, Trace};
use super::ControlError;
use plotters::prelude::*;

const PALETTE: [RGBColor; 6] = [
    RGBColor(0x1f, 0x77, 0xb4),
    RGBColor(0xd6, 0x27, 0x28),
    RGBColor(0x2c, 0xa0, 0x2c),
    RGBColor(0xff, 0x7f, 0x0e),
    RGBColor(0x94, 0x67, 0xbd),
    RGBColor(0x8c, 0x56, 0x4b),
];

fn err<E: std::fmt::Debug>(e: E) -> ControlError {
    ControlError::Figure(format!("figure: {e:?}"))
}

/// The range of `values` with a margin, never empty.
fn span(values: impl Iterator<Item = f64>) -> (f64, f64) {
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for v in values.filter(|v| v.is_finite()) {
        lo = lo.min(v);
        hi = hi.max(v);
    }
    if !lo.is_finite() {
        return (-1.0, 1.0);
    }
    let pad = ((hi - lo) * 0.08).max(1e-6 * (1.0 + hi.abs()));
    (lo - pad, hi + pad)
}

/// A labelled line: (legend label, colour index, points).
type Line = (String, usize, Vec<(f64, f64)>);

struct Panel<'a> {
    title: String,
    /// (label, colour index, points) per line; a label is shown once per colour.
    lines: Vec<Line>,
    /// Horizontal bound lines.
    bounds: Vec<f64>,
    /// The set-point, drawn dotted.
    reference: Option<Vec<(f64, f64)>>,
    x_desc: &'a str,
    log_y: bool,
}

/// The y range a panel needs (in its plotted scale).
fn y_span(p: &Panel) -> (f64, f64) {
    let mut ys: Vec<f64> = p
        .lines
        .iter()
        .flat_map(|l| l.2.iter().map(|q| q.1))
        .chain(p.bounds.iter().copied())
        .collect();
    if let Some(r) = &p.reference {
        ys.extend(r.iter().map(|q| q.1));
    }
    let tf = |v: f64| if p.log_y { v.max(1e-6).log10() } else { v };
    span(ys.into_iter().map(tf))
}

/// Ticks of an axis of whole numbers (sampling intervals, horizons): multiples of 1, 2 or 5
/// times a power of ten, at most about ten of them, never a fraction.
fn integer_ticks(x0: f64, x1: f64) -> Vec<f64> {
    let width = (x1 - x0).max(1.0);
    let mut step = 1.0;
    'find: for k in 0..12 {
        for m in [1.0, 2.0, 5.0] {
            step = m * 10f64.powi(k);
            if width / step <= 10.0 {
                break 'find;
            }
        }
    }
    let first = (x0 / step).ceil() as i64;
    let last = (x1 / step).floor() as i64;
    (first..=last).map(|i| i as f64 * step).collect()
}

/// Ticks of a log axis (values are log10 of the data): 1, 2 and 5 times each power of ten in
/// range; 1 alone over many decades, every other decade over very many.
fn log_ticks(y0: f64, y1: f64) -> Vec<f64> {
    let (k0, k1) = (y0.floor() as i32, y1.ceil() as i32);
    let pick = |mantissas: &[f64], every: i32| -> Vec<f64> {
        (k0..=k1)
            .filter(|k| k.rem_euclid(every) == 0)
            .flat_map(|k| mantissas.iter().map(move |m| (m * 10f64.powi(k)).log10()))
            .filter(|t| *t >= y0 && *t <= y1)
            .collect()
    };
    let t = pick(&[1.0, 2.0, 5.0], 1);
    if t.len() < 2 {
        // Within one stretch between 1, 2 and 5: even steps of the values themselves.
        let (a, b) = (10f64.powf(y0), 10f64.powf(y1));
        let step = nice_step((b - a) / 4.0);
        let first = (a / step).ceil() as i64;
        let last = (b / step).floor() as i64;
        return (first..=last)
            .map(|i| i as f64 * step)
            .filter(|v| *v > 0.0)
            .map(f64::log10)
            .collect();
    }
    for (mantissas, every) in [(&[1.0, 2.0, 5.0][..], 1), (&[1.0][..], 1), (&[1.0][..], 2)] {
        let t = pick(mantissas, every);
        if t.len() <= 12 {
            return t;
        }
    }
    pick(&[1.0], 3)
}

/// `v` with three significant digits at most, without trailing zeros.
fn significant(v: f64) -> String {
    let decimals = usize::try_from(2 - v.abs().log10().floor() as i64).unwrap_or(0);
    let s = format!("{v:.decimals$}");
    if s.contains('.') {
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    } else {
        s
    }
}

/// A value on a log axis as written: `0.02`, `500`, `2·10⁻⁵`.
fn log_label(v: f64) -> String {
    // Nudged so that 0.3 (0.29999..) is read in its own decade.
    let k = (v.log10() + 1e-9).floor() as i32;
    let m = v / 10f64.powi(k);
    if (-3..4).contains(&k) {
        significant(v)
    } else {
        let sup: String = k
            .to_string()
            .chars()
            .map(|c| match c {
                '-' => '⁻',
                d => ['⁰', '¹', '²', '³', '⁴', '⁵', '⁶', '⁷', '⁸', '⁹'][d as usize - '0' as usize],
            })
            .collect();
        if (m - 1.0).abs() < 1e-9 {
            format!("10{sup}")
        } else {
            format!("{}·10{sup}", significant(m))
        }
    }
}

/// Height of the strip above each plot that holds its legend, so the legend never covers data.
const LEGEND_HEIGHT: u32 = 18;

/// The legend entries of a panel: (label, colour, dashed), a label once per colour.
fn legend_entries(p: &Panel) -> Vec<(String, RGBColor, bool)> {
    let mut out = Vec::new();
    let mut labelled = vec![false; PALETTE.len()];
    for (label, c, _) in &p.lines {
        if !std::mem::replace(&mut labelled[c % PALETTE.len()], true) {
            out.push((label.clone(), PALETTE[c % PALETTE.len()], false));
        }
    }
    if p.reference.is_some() {
        out.push(("set-point".into(), RGBColor(0x55, 0x55, 0x55), true));
    }
    if !p.bounds.is_empty() {
        out.push(("bound".into(), BLACK, true));
    }
    out
}

fn draw_legend(
    area: &DrawingArea<SVGBackend, plotters::coord::Shift>,
    entries: &[(String, RGBColor, bool)],
    left: i32,
) -> Result<(), ControlError> {
    let font = ("sans-serif", 12).into_font();
    let mut x = left;
    let y = LEGEND_HEIGHT as i32 / 2;
    for (label, colour, dashed) in entries {
        if *dashed {
            for k in 0..3 {
                area.draw(&PathElement::new(
                    vec![(x + 7 * k, y), (x + 7 * k + 4, y)],
                    colour.stroke_width(2),
                ))
                .map_err(err)?;
            }
        } else {
            area.draw(&PathElement::new(
                vec![(x, y), (x + 18, y)],
                colour.stroke_width(2),
            ))
            .map_err(err)?;
        }
        area.draw(&Text::new(
            label.clone(),
            (x + 23, y - 6),
            font.clone().color(&BLACK),
        ))
        .map_err(err)?;
        // About 0.6 of the font size per character.
        x += 23 + (label.chars().count() as i32 * 36) / 5 + 16;
    }
    Ok(())
}

fn draw_panel(
    area: &DrawingArea<SVGBackend, plotters::coord::Shift>,
    p: &Panel,
    (y0, y1): (f64, f64),
) -> Result<(), ControlError> {
    let xs = p.lines.iter().flat_map(|l| l.2.iter().map(|q| q.0));
    let (x0, x1) = span(xs);
    let tf = |v: f64| if p.log_y { v.max(1e-6).log10() } else { v };
    const MARGIN: u32 = 8;
    const Y_LABELS: u32 = 56;
    let inner = area.titled(&p.title, ("sans-serif", 15)).map_err(err)?;
    let (strip, plot) = inner.split_vertically(LEGEND_HEIGHT);
    draw_legend(&strip, &legend_entries(p), (MARGIN + Y_LABELS) as i32)?;
    let nice = nice_step((y1 - y0) / 8.0);
    let y_ticks = if p.log_y {
        log_ticks(y0, y1)
    } else {
        let first = (y0 / nice).ceil() as i64;
        let last = (y1 / nice).floor() as i64;
        (first..=last).map(|i| i as f64 * nice).collect()
    };
    // As many decimals as the step needs.
    let decimals = usize::try_from(-(nice.log10().floor() as i64)).unwrap_or(0);
    let mut chart = ChartBuilder::on(&plot)
        .margin(MARGIN)
        .x_label_area_size(32)
        .y_label_area_size(Y_LABELS)
        .build_cartesian_2d(
            Ticked {
                lo: x0,
                hi: x1,
                ticks: integer_ticks(x0, x1),
            },
            Ticked {
                lo: y0,
                hi: y1,
                ticks: y_ticks,
            },
        )
        .map_err(err)?;
    // Small or large magnitudes (flows in m^3/s, say) in scientific notation.
    let scale = y0.abs().max(y1.abs());
    let y_fmt = |v: &f64| {
        if p.log_y {
            log_label(10f64.powf(*v))
        } else if scale > 0.0 && !(1e-2..1e4).contains(&scale) {
            format!("{v:.2e}")
        } else {
            format!("{v:.decimals$}")
        }
    };
    let x_fmt = |v: &f64| format!("{v:.0}");
    chart
        .configure_mesh()
        .x_desc(p.x_desc)
        .x_label_formatter(&x_fmt)
        .y_label_formatter(&y_fmt)
        .light_line_style(WHITE)
        .draw()
        .map_err(err)?;
    for b in &p.bounds {
        chart
            .draw_series(DashedLineSeries::new(
                vec![(x0, tf(*b)), (x1, tf(*b))],
                6,
                4,
                BLACK.stroke_width(1),
            ))
            .map_err(err)?;
    }
    if let Some(r) = &p.reference {
        chart
            .draw_series(DashedLineSeries::new(
                r.iter().map(|q| (q.0, tf(q.1))),
                2,
                3,
                RGBColor(0x55, 0x55, 0x55).stroke_width(2),
            ))
            .map_err(err)?;
    }
    for (_, c, pts) in &p.lines {
        let colour = PALETTE[c % PALETTE.len()];
        chart
            .draw_series(LineSeries::new(
                pts.iter().map(|q| (q.0, tf(q.1))),
                colour.stroke_width(1),
            ))
            .map_err(err)?;
    }
    Ok(())
}

/// A linear axis with the ticks given.
struct Ticked {
    lo: f64,
    hi: f64,
    ticks: Vec<f64>,
}

impl Ranged for Ticked {
    type FormatOption = plotters::coord::ranged1d::DefaultFormatting;
    type ValueType = f64;

    fn map(&self, v: &f64, limit: (i32, i32)) -> i32 {
        if self.hi == self.lo {
            return (limit.1 - limit.0) / 2;
        }
        let t = (v - self.lo) / (self.hi - self.lo);
        let length = f64::from(limit.1 - limit.0);
        if !t.is_finite() {
            return if t > 0.0 { limit.1 } else { limit.0 };
        }
        if length > 0.0 {
            limit.0 + (length * t + 1e-3).floor() as i32
        } else {
            limit.0 + (length * t - 1e-3).ceil() as i32
        }
    }

    fn key_points<H: plotters::coord::ranged1d::KeyPointHint>(&self, hint: H) -> Vec<f64> {
        if hint.weight().allow_light_points() {
            vec![]
        } else {
            self.ticks.clone()
        }
    }

    fn range(&self) -> std::ops::Range<f64> {
        self.lo..self.hi
    }
}

/// A step of 1, 2 or 5 times a power of ten, the nearest at or above `raw`.
fn nice_step(raw: f64) -> f64 {
    if !(raw.is_finite() && raw > 0.0) {
        return 1.0;
    }
    let k = raw.log10().floor();
    let base = 10f64.powf(k);
    [1.0, 2.0, 5.0, 10.0]
        .into_iter()
        .map(|m| m * base)
        .find(|s| *s >= raw * (1.0 - 1e-12))
        .unwrap_or(10.0 * base)
}

/// Panels in rows; the panels of a row share their y range, so they compare at a glance.
fn render(title: &str, rows: &[Vec<Panel>], width: u32) -> Result<String, ControlError> {
    let mut svg = String::new();
    {
        let height = 40 + 230 * rows.len() as u32;
        let root = SVGBackend::with_string(&mut svg, (width, height)).into_drawing_area();
        root.fill(&WHITE).map_err(err)?;
        let (top, rest) = root.split_vertically(36);
        top.titled(title, ("sans-serif", 18)).map_err(err)?;
        for (area, row) in rest.split_evenly((rows.len(), 1)).iter().zip(rows) {
            let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
            for p in row {
                let (a, b) = y_span(p);
                lo = lo.min(a);
                hi = hi.max(b);
            }
            for (cell, p) in area.split_evenly((1, row.len().max(1))).iter().zip(row) {
                draw_panel(cell, p, (lo, hi))?;
            }
        }
        root.present().map_err(err)?;
    }
    Ok(svg)
}

fn finite(b: f64) -> Option<f64> {
    b.is_finite().then_some(b)
}

/// The signal a panel shows.
#[derive(Clone, Copy)]
enum Signal {
    State(usize),
    Input(usize),
    Factor(usize),
}

fn signal_panel(out: &Outcome, traces: &[(usize, &Trace)], sig: Signal) -> Panel<'static> {
    let label = |t: &Trace| match t.horizon {
        Some(h) => format!("{} (M = {h})", t.controller),
        None => t.controller.clone(),
    };
    // Values in the unit the signal was declared in.
    let shown = match sig {
        Signal::State(n) => out.state_units.get(n).cloned().unwrap_or_default(),
        Signal::Input(m) => out.input_units.get(m).cloned().unwrap_or_default(),
        Signal::Factor(_) => Default::default(),
    };
    let series = |r: &super::closed_loop::Trajectory| -> Vec<(f64, f64)> {
        let pick = |v: &[Vec<f64>], n: usize| -> Vec<(f64, f64)> {
            v.iter()
                .enumerate()
                .map(|(k, x)| (k as f64, shown.of(x[n])))
                .collect()
        };
        match sig {
            Signal::State(n) => pick(&r.x, n),
            Signal::Input(m) => pick(&r.u, m),
            Signal::Factor(f) => pick(&r.xi, f),
        }
    };
    let lines = traces
        .iter()
        .filter(|(_, t)| {
            !matches!(sig, Signal::Factor(_)) || t.runs.iter().any(|r| !r.xi.is_empty())
        })
        .flat_map(|(c, t)| t.runs.iter().map(move |r| (label(t), *c, series(r))))
        .collect();
    let (title, bounds, reference) = match sig {
        Signal::State(n) => (
            format!("state {}", out.state_names[n]),
            vec![
                shown.of(out.state_bounds.lower[n]),
                shown.of(out.state_bounds.upper[n]),
            ],
            traces.first().map(|(_, t)| {
                t.reference
                    .iter()
                    .enumerate()
                    .map(|(k, r)| (k as f64, shown.of(r[n])))
                    .collect()
            }),
        ),
        Signal::Input(m) => (
            format!("input {}", out.input_names[m]),
            vec![
                shown.of(out.input_bounds.lower[m]),
                shown.of(out.input_bounds.upper[m]),
            ],
            None,
        ),
        Signal::Factor(f) => (
            format!("realised factor xi[{}]", f + 1),
            vec![-1.0, 1.0],
            None,
        ),
    };
    let title = if traces.len() == 1 {
        format!("{}: {title}", label(traces[0].1))
    } else {
        title
    };
    Panel {
        title,
        lines,
        bounds: bounds.into_iter().filter_map(finite).collect(),
        reference,
        x_desc: "sampling interval",
        log_y: false,
    }
}

/// The state and interval where any run of any trace comes closest to (or furthest past) a
/// finite state bound.
fn closest_approach(out: &Outcome, traces: &[(usize, &Trace)]) -> Option<(usize, usize)> {
    let mut best: Option<(f64, usize, usize)> = None;
    for (_, t) in traces {
        for r in &t.runs {
            for (k, x) in r.x.iter().enumerate() {
                for (n, v) in x.iter().enumerate() {
                    let margin = (v - out.state_bounds.lower[n]).min(out.state_bounds.upper[n] - v);
                    if margin.is_finite() && best.is_none_or(|b| margin < b.0) {
                        best = Some((margin, n, k));
                    }
                }
            }
        }
    }
    best.map(|b| (b.1, b.2))
}

/// One figure per scenario of a closed-loop simulation: `(file stem, SVG)`. With several runs
/// per controller each controller gets its own column (as the thesis's Figures 5 and 7 do);
/// with one run the controllers share each panel.
pub fn trajectories(sim: &str, out: &Outcome) -> Result<Vec<(String, String)>, ControlError> {
    let mut figures = Vec::new();
    let mut scenarios: Vec<&str> = Vec::new();
    for t in &out.traces {
        if !scenarios.contains(&t.scenario.as_str()) {
            scenarios.push(&t.scenario);
        }
    }
    for sc in scenarios {
        let traces: Vec<(usize, &Trace)> = out
            .traces
            .iter()
            .filter(|t| t.scenario == sc)
            .enumerate()
            .collect();
        let runs = traces.first().map_or(0, |t| t.1.runs.len());
        let columns: Vec<Vec<(usize, &Trace)>> = if runs > 1 {
            traces.iter().map(|t| vec![*t]).collect()
        } else {
            vec![traces.clone()]
        };
        let tracking = traces
            .first()
            .is_some_and(|t| t.1.reference.windows(2).any(|w| w[0] != w[1]));
        let mut signals: Vec<Signal> = (0..out.state_names.len()).map(Signal::State).collect();
        signals.extend((0..out.input_names.len()).map(Signal::Input));
        // The realised factors, where a set-point changes (the thesis's Figure 8).
        if tracking {
            let nf = traces
                .iter()
                .find_map(|t| t.1.runs.first().and_then(|r| r.xi.first()).map(Vec::len))
                .unwrap_or(0);
            signals.extend((0..nf).map(Signal::Factor));
        }
        let mut rows: Vec<Vec<Panel>> = signals
            .iter()
            .map(|sig| {
                columns
                    .iter()
                    .map(|col| signal_panel(out, col, *sig))
                    .filter(|p| !p.lines.is_empty())
                    .collect()
            })
            .collect();
        // With several runs, a close-up of the closest approach of any state to its bound (the
        // thesis's Figure 5a enlarges intervals 3 to 10 for the same reason).
        if let Some((n, k)) = closest_approach(out, &traces).filter(|_| runs > 1) {
            let (lo, hi) = (k.saturating_sub(4), k + 4);
            rows.push(
                columns
                    .iter()
                    .map(|col| {
                        let mut p = signal_panel(out, col, Signal::State(n));
                        p.title = format!(
                            "{}, intervals {lo} to {hi} (closest approach to a bound)",
                            p.title
                        );
                        let keep = |q: &(f64, f64)| q.0 >= lo as f64 && q.0 <= hi as f64;
                        for l in &mut p.lines {
                            l.2.retain(keep);
                        }
                        // The set-point would set the scale; the bound is what matters here.
                        p.reference = None;
                        p
                    })
                    .collect(),
            );
        }
        let title = format!(
            "{sim}: scenario {sc} ({runs} run{})",
            if runs == 1 { "" } else { "s" }
        );
        let width = 900 * columns.len().min(2) as u32;
        figures.push((format!("{sim}_{sc}"), render(&title, &rows, width)?));
    }
    Ok(figures)
}

/// Performance and offline CPU against the control horizon, one line per controller and
/// scenario.
pub fn sweep(sim: &str, rows: &[Row]) -> Result<String, ControlError> {
    let mut keys: Vec<(String, String)> = Vec::new();
    for r in rows {
        let k = (r.controller.clone(), r.scenario.clone());
        if !keys.contains(&k) {
            keys.push(k);
        }
    }
    let line = |f: &dyn Fn(&Row) -> f64| -> Vec<Line> {
        keys.iter()
            .enumerate()
            .map(|(c, (ctl, sc))| {
                (
                    if keys.iter().all(|k| k.1 == *sc) {
                        ctl.clone()
                    } else {
                        format!("{ctl} on {sc}")
                    },
                    c,
                    rows.iter()
                        .filter(|r| {
                            r.controller == *ctl && r.scenario == *sc && r.failure.is_none()
                        })
                        .filter_map(|r| r.horizon.map(|h| (h as f64, f(r))))
                        .filter(|(_, y)| y.is_finite())
                        .collect(),
                )
            })
            .collect()
    };
    let panels = [
        Panel {
            title: "performance metric PM, eq. (15) (log scale)".into(),
            lines: line(&|r| r.pm),
            bounds: vec![],
            reference: None,
            x_desc: "control horizon M (= P)",
            log_y: true,
        },
        Panel {
            title: "offline CPU per counterpart solve (s, mean, log scale)".into(),
            lines: line(&|r| r.offline_seconds / r.offline_solves.max(1) as f64),
            bounds: vec![],
            reference: None,
            x_desc: "control horizon M (= P)",
            log_y: true,
        },
    ];
    let rows: Vec<Vec<Panel>> = panels.into_iter().map(|p| vec![p]).collect();
    render(&format!("{sim}: horizon sweep"), &rows, 900)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn integer_axes_tick_at_whole_numbers() {
        for (x0, x1) in [
            (-0.5, 3.5),
            (-8.0, 108.0),
            (1.6, 50.4),
            (0.0, 1.0),
            (-3.0, 2500.0),
        ] {
            let t = integer_ticks(x0, x1);
            assert!(!t.is_empty() && t.len() <= 11, "{x0}..{x1}: {t:?}");
            assert!(t.iter().all(|v| v.fract() == 0.0 && *v >= x0 && *v <= x1));
            let step = t.get(1).map_or(1.0, |b| b - t[0]);
            let m = step / 10f64.powf(step.log10().floor());
            assert!([1.0, 2.0, 5.0].contains(&m.round()), "step {step}");
        }
        assert_eq!(integer_ticks(-0.5, 3.5), [0.0, 1.0, 2.0, 3.0]);
        assert_eq!(
            integer_ticks(-8.0, 108.0),
            [0.0, 20.0, 40.0, 60.0, 80.0, 100.0]
        );
    }

    #[test]
    fn log_axes_tick_at_one_two_five() {
        let labels = |lo: f64, hi: f64| -> Vec<String> {
            log_ticks(lo.log10(), hi.log10())
                .into_iter()
                .map(|t| log_label(10f64.powf(t)))
                .collect()
        };
        assert_eq!(
            labels(3e-4, 0.15),
            [
                "5·10⁻⁴",
                "0.001",
                "0.002",
                "0.005",
                "0.01",
                "0.02",
                "0.05",
                "0.1"
            ]
        );
        assert_eq!(labels(12.0, 700.0), ["20", "50", "100", "200", "500"]);
        // Many decades: the powers of ten alone.
        assert_eq!(
            labels(1e-6, 10.0),
            ["10⁻⁶", "10⁻⁵", "10⁻⁴", "0.001", "0.01", "0.1", "1", "10"]
        );
    }

    #[test]
    fn steps_are_one_two_five() {
        assert_eq!(nice_step(0.13), 0.2);
        assert_eq!(nice_step(0.2), 0.2);
        assert_eq!(nice_step(3.0), 5.0);
        assert_eq!(nice_step(7.0), 10.0);
        assert_eq!(nice_step(f64::NAN), 1.0);
    }
}
