//! REPRODUCTION.md's chapter-4 tables, generated from the run they describe: the test runs
//! `aro run models/acid.aro --json --out DIR`, builds each table from the JSON the run writes,
//! and compares it with the block of REPRODUCTION.md between `<!-- acid:NAME -->` and
//! `<!-- /acid:NAME -->`. The thesis's figures, and the readings of its normalised data, are
//! the constants below (with the table or section they come from).
//!
//! Regenerate the blocks with `UPDATE_REPRODUCTION=1 cargo test --release --test reproduction`.
//! The tables are those of one build (COBYLA's path, and so the solve counts and last digits
//! of its optima, moves with the last bits of the thermodynamics): a build for another
//! platform or by another compiler regenerates them.
//!
//! It also checks that the operating points the model writes as numbers (the cases of
//! `profit_spread` and `figures_15_16`) are the optima the searches of the same run find, to
//! the digits written, and that pattern search reaches COBYLA's optimum to 0.1 % on each
//! problem the model solves by both.

use serde_json::Value;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::process::Command;

const DAY: f64 = 86400.0;
/// Table 5's temperatures are read as degrees Celsius over this (the model's header).
const SCALE_DEGC: f64 = 1022.9;

/// Builds one table from a run.
type Table = fn(&Run) -> String;

struct Run {
    dir: PathBuf,
}

impl Run {
    fn json(&self, name: &str) -> Value {
        let path = self.dir.join(format!("{name}.json"));
        let text =
            std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
        serde_json::from_str(&text).unwrap()
    }
}

fn num(v: &Value) -> f64 {
    v.as_f64().unwrap_or_else(|| panic!("a number: {v}"))
}

/// The index of `name` in a study's `report`.
fn column(study: &Value, name: &str) -> usize {
    study["report"]
        .as_array()
        .unwrap()
        .iter()
        .position(|r| r == name)
        .unwrap_or_else(|| panic!("{} reports no {name}", study["study"]))
}

/// The statistic `stat` (mean, std, ...) of report `name` at point `k`.
fn stat(study: &Value, k: usize, name: &str, stat: &str) -> f64 {
    num(&study["points"][k]["report"][column(study, name)][stat])
}

fn mean(study: &Value, k: usize, name: &str) -> f64 {
    stat(study, k, name, "mean")
}

/// The point a study names `name`.
fn named(study: &Value, name: &str) -> usize {
    study["points"]
        .as_array()
        .unwrap()
        .iter()
        .position(|p| p["name"] == name)
        .unwrap_or_else(|| panic!("{} has no point {name}", study["study"]))
}

/// Thousands separated, rounded to `decimals`.
fn grouped(x: f64, decimals: usize) -> String {
    let s = format!("{:.*}", decimals, x.abs());
    let (int, frac) = s.split_once('.').map_or((s.as_str(), ""), |(a, b)| (a, b));
    let mut out = String::new();
    for (i, c) in int.chars().enumerate() {
        if i > 0 && (int.len() - i) % 3 == 0 {
            out.push(',');
        }
        out.push(c);
    }
    if !frac.is_empty() {
        out.push('.');
        out.push_str(frac);
    }
    if x < 0.0 && out.chars().any(|c| c.is_ascii_digit() && c != '0') {
        out.insert(0, '-');
    }
    out
}

/// A signed percentage, one decimal.
fn pct(x: f64) -> String {
    format!("{:+.1} %", 100.0 * x)
}

fn kgh(x: f64) -> String {
    grouped(x * 3600.0, 0)
}

fn degc(kelvin: f64) -> String {
    format!("{:.1} degC", kelvin - 273.15)
}

/// A search's optimum: the point and its inputs.
fn optimum(study: &Value) -> (usize, Vec<f64>) {
    let s = &study["search"];
    assert!(
        s["found"] == true && s["finished"] == true,
        "{}: {}",
        study["study"],
        s["status"]
    );
    let k = s["optimum"].as_u64().unwrap() as usize;
    let x = study["points"][k]["x"]
        .as_array()
        .unwrap()
        .iter()
        .map(num)
        .collect();
    (k, x)
}

fn active(study: &Value) -> String {
    let a: Vec<String> = study["search"]["active"]
        .as_array()
        .unwrap()
        .iter()
        .map(|c| {
            let c = c.as_str().unwrap();
            if c.starts_with("cooling_duty") {
                "E-110".to_string()
            } else {
                c.to_string()
            }
        })
        .collect();
    if a.is_empty() {
        "none".into()
    } else {
        a.join(", ")
    }
}

fn calibration(run: &Run) -> String {
    let c = run.json("calibration");
    let specs = c["specs"].as_array().unwrap();
    let spec = |vary: &str| {
        specs
            .iter()
            .find(|s| s["vary"] == vary)
            .unwrap_or_else(|| panic!("a spec varying {vary}"))
    };
    let mut t = String::from(
        "| fitted | from (Table 3) | target at OP1 | reached | fitted value |\n|---|---|---|---|---|\n",
    );
    let rows = [
        ("a1", "2", "bed 1 outlet, data 0.59", true),
        ("a2", "2.2", "bed 2 outlet, data 0.51", true),
        ("a3", "8", "bed 3 outlet, data 0.47", true),
        (
            "a4",
            "0.16",
            "bed 4 outlet, thesis's model 0.47 x 1.04",
            true,
        ),
        ("quench", "0.05", "bed 4 inlet, 0.44 x 1.065 (header)", true),
        ("HTU", "1.5 m", "stack SO2, 37 ppm (section 4.2.2)", false),
    ];
    for (vary, from, what, temperature) in rows {
        let s = spec(vary);
        assert!(s["converged"] == true, "{vary}: {s}");
        let (target, reached) = (num(&s["target"]), num(&s["value"]));
        let (target, reached) = if temperature {
            (degc(target), degc(reached))
        } else {
            (
                format!("{:.2} ppm", target * 1e6),
                format!("{:.2} ppm", reached * 1e6),
            )
        };
        let value = num(&s["vary_value"]);
        let value = match vary {
            "quench" => format!("{:.4} % of the dried air", 100.0 * value),
            "HTU" => format!("{value:.4} m"),
            _ => format!("{value:.5}"),
        };
        writeln!(
            t,
            "| {vary} | {from} | {what}: {target} | {reached} | {value} |"
        )
        .unwrap();
    }
    write!(
        t,
        "\n{} unit evaluations.\n",
        grouped(num(&c["unit_evaluations"]), 0)
    )
    .unwrap();
    t
}

fn op1(run: &Run) -> String {
    let plant = run.json("acid");
    let out = |name: &str| num(&plant["outputs"][name]);
    let makeup = plant["specs"]
        .as_array()
        .unwrap()
        .iter()
        .find(|s| s["vary"] == "makeup.mass_flow")
        .map(|s| num(&s["vary_value"]))
        .unwrap();
    let v = run.json("validation");
    let op2 = named(&v, "OP2");
    let mut t = String::from("| at OP1 | this model | thesis | difference |\n|---|---|---|---|\n");
    let mut row = |what: &str, model: f64, shown: String, thesis: f64, thesis_shown: &str| {
        writeln!(
            t,
            "| {what} | {shown} | {thesis_shown} | {} |",
            pct(model / thesis - 1.0)
        )
        .unwrap();
    };
    let h2so4 = out("h2so4") * DAY / 1e3;
    row(
        "H2SO4 (section 4.2.4)",
        h2so4,
        format!("{h2so4:.1} t/day"),
        200.0,
        "about 200 t/day",
    );
    let profit = out("profit") * DAY;
    row(
        "daily profit, eq. (29)",
        profit,
        format!("${}", grouped(profit, 0)),
        28_989.0,
        "$28,989",
    );
    let blower = out("blower_work") / 1e6;
    row(
        "blower B-101 net work",
        blower,
        format!("{blower:.4} MW"),
        0.208,
        "0.208 MW",
    );
    row(
        "boiler make-up water (section 4.1.4)",
        makeup,
        format!("{} kg/h", kgh(makeup)),
        9105.0 / 3600.0,
        "9,105 kg/h",
    );
    let vent = out("vent_SO2") * 1e6;
    row(
        "stack SO2 (fitted)",
        vent,
        format!("{vent:.1} ppm"),
        37.0,
        "37 ppm",
    );
    let vent2 = mean(&v, op2, "vent_SO2") * 1e6;
    row(
        "stack SO2 at OP2 (predicted)",
        vent2,
        format!("{vent2:.1} ppm"),
        29.0,
        "29 ppm",
    );
    let cooling = out("cooling_duty") / 1e6;
    writeln!(
        t,
        "| constraint (32), E-110 duty | {cooling:.3} MW | < 4.61 MW (section 4.1.5's design maximum: 4.39 MW) | {} |",
        if cooling <= 4.39 { "met, both" } else if cooling <= 4.61 { "met; above 4.39 MW" } else { "broken" }
    )
    .unwrap();
    writeln!(
        t,
        "| constraints (31), (33): stack, blower | {vent:.1} ppm, {blower:.3} MW | < 100 ppm, < 0.261 MW | {} |",
        if vent < 100.0 && blower < 0.261 { "met" } else { "broken" }
    )
    .unwrap();
    writeln!(
        t,
        "| E-24's liquor (the SBS sold): pH | {:.2} | not given (Table 6 varies it) | - |",
        out("e24_pH")
    )
    .unwrap();
    t
}

/// One row of Table 5: the name, the report, the data at OP1 and OP2 (normalised) and the
/// thesis's model's errors; a temperature's data is read over `SCALE_DEGC`, the production's
/// over `H2SO4_DATA`.
struct Row {
    what: &'static str,
    report: &'static str,
    data: [f64; 2],
    thesis: [f64; 2],
}

const TABLE5: [Row; 13] = [
    Row {
        what: "stage 1 inlet",
        report: "bed1_in",
        data: [0.44, 0.44],
        thesis: [-0.04, -0.06],
    },
    Row {
        what: "stage 1 outlet",
        report: "bed1_out",
        data: [0.59, 0.59],
        thesis: [0.0, 0.0],
    },
    Row {
        what: "stage 2 inlet",
        report: "bed2_in",
        data: [0.43, 0.43],
        thesis: [0.0, 0.01],
    },
    Row {
        what: "stage 2 outlet",
        report: "bed2_out",
        data: [0.51, 0.51],
        thesis: [0.0, 0.0],
    },
    Row {
        what: "stage 3 inlet",
        report: "bed3_in",
        data: [0.43, 0.43],
        thesis: [0.0, 0.0],
    },
    Row {
        what: "stage 3 outlet",
        report: "bed3_out",
        data: [0.47, 0.47],
        thesis: [0.0, 0.01],
    },
    Row {
        what: "stage 4 inlet",
        report: "bed4_in",
        data: [0.44, 0.45],
        thesis: [0.08, 0.04],
    },
    Row {
        what: "stage 4 outlet",
        report: "bed4_out",
        data: [0.47, 0.47],
        thesis: [0.04, 0.02],
    },
    Row {
        what: "stream 19",
        report: "s19_T",
        data: [0.07, 0.07],
        thesis: [0.02, 0.06],
    },
    Row {
        what: "gas leaving E-24",
        report: "e24_gas_T",
        data: [0.04, 0.04],
        thesis: [0.16, 0.15],
    },
    Row {
        what: "gas leaving E-25",
        report: "e25_gas_T",
        data: [0.04, 0.04],
        thesis: [0.21, 0.11],
    },
    Row {
        what: "E-104 steam",
        report: "steam_T",
        data: [0.28, 0.28],
        thesis: [0.10, 0.10],
    },
    Row {
        what: "H2SO4",
        report: "h2so4",
        data: [1.00, 0.84],
        thesis: [-0.03, -0.06],
    },
];

/// Section 4.2.4's 200 t/day is the thesis's model at OP1, 3 % under the data: the data's
/// 1.00 is read as 200 / 0.97 t/day.
const H2SO4_DATA: f64 = 200.0 / 0.97;

fn table5(run: &Run) -> String {
    let v = run.json("validation");
    let points = [named(&v, "OP1"), named(&v, "OP2")];
    let mut t = String::from(
        "| Table 5 row | OP1 data | this model | error | thesis's error | OP2 data | this model | error | thesis's error | within 2 points |\n\
         |---|---|---|---|---|---|---|---|---|---|\n",
    );
    for row in &TABLE5 {
        let mut cells = Vec::new();
        let mut ok = Vec::new();
        for (i, &k) in points.iter().enumerate() {
            let model = mean(&v, k, row.report);
            let (data, model_norm, data_shown, model_shown) = if row.report == "h2so4" {
                let tpd = model * DAY / 1e3;
                let data = row.data[i] * H2SO4_DATA;
                (
                    row.data[i],
                    tpd / H2SO4_DATA,
                    format!("{:.2} ({data:.1} t/day)", row.data[i]),
                    format!("{tpd:.1} t/day"),
                )
            } else {
                let c = model - 273.15;
                (
                    row.data[i],
                    c / SCALE_DEGC,
                    format!("{:.2} ({:.1} degC)", row.data[i], row.data[i] * SCALE_DEGC),
                    format!("{c:.1} degC"),
                )
            };
            let err = model_norm / data - 1.0;
            ok.push((err - row.thesis[i]).abs() <= 0.02);
            cells.push(format!(
                "{data_shown} | {model_shown} | {} | {:+.0} %",
                pct(err),
                100.0 * row.thesis[i]
            ));
        }
        let verdict = match (ok[0], ok[1]) {
            (true, true) => "yes",
            (true, false) => "OP1 only",
            (false, true) => "OP2 only",
            (false, false) => "no",
        };
        writeln!(
            t,
            "| {} | {} | {} | {verdict} |",
            row.what, cells[0], cells[1]
        )
        .unwrap();
    }
    let ratio = mean(&v, points[1], "h2so4") / mean(&v, points[0], "h2so4");
    write!(
        t,
        "\nOP2's production is {ratio:.3} of OP1's (the data: 0.84; the thesis's model: 0.84 x 0.94 / 0.97 = {:.3}).\n",
        0.84 * 0.94 / 0.97
    )
    .unwrap();
    t
}

fn sensitivity(run: &Run) -> String {
    let s = run.json("sensitivity");
    let inputs = s["inputs"].as_array().unwrap();
    let mid = named(&s, "MID");
    // The points of input `i` at its seven levels: one-at-a-time points follow the base, seven
    // per input in the order the study varies them.
    let level = |i: usize, l: usize| 1 + 7 * i + l;
    let input = |name: &str| {
        inputs
            .iter()
            .position(|x| x["name"] == name)
            .unwrap_or_else(|| panic!("no input {name}"))
    };
    let change = |l: usize| format!("{:+} %", -15 + 5 * l as i32);
    let mut t =
        String::from("| statement (Figure 14) | this model | the thesis |\n|---|---|---|\n");
    let vent0 = mean(&s, mid, "vent_SO2") * 1e6;
    writeln!(t, "| stack SO2 at the midpoint | {vent0:.1} ppm | 18 ppm |").unwrap();
    // The largest rise of the stack over every input and level.
    let mut best = (f64::NEG_INFINITY, 0, 0);
    for i in 0..inputs.len() {
        for l in 0..7 {
            let rise = mean(&s, level(i, l), "vent_SO2") * 1e6 - vent0;
            if rise > best.0 {
                best = (rise, i, l);
            }
        }
    }
    writeln!(
        t,
        "| the largest rise of the stack SO2 | {:+.1} ppm, {} {} | +5 ppm, GS -5 % |",
        best.0,
        inputs[best.1]["name"]
            .as_str()
            .unwrap()
            .replace("s1.mass_flow", "AF"),
        change(best.2)
    )
    .unwrap();
    let hx = input("HX34T");
    let argmax = |i: usize, name: &str, sign: f64| {
        (0..7)
            .max_by(|&a, &b| {
                (sign * mean(&s, level(i, a), name))
                    .total_cmp(&(sign * mean(&s, level(i, b), name)))
            })
            .unwrap()
    };
    let (lh, ls) = (argmax(hx, "h2so4", 1.0), argmax(hx, "sbs_made", -1.0));
    writeln!(
        t,
        "| HX34T: the most H2SO4, the least SBS | {} ({:.1} t/day), {} | -5 %, -5 % |",
        change(lh),
        mean(&s, level(hx, lh), "h2so4") * DAY / 1e3,
        change(ls)
    )
    .unwrap();
    let gs = input("GS");
    let sbs = |l: usize| mean(&s, level(gs, l), "sbs_made") * DAY / 1e3;
    let acid = |l: usize| mean(&s, level(gs, l), "h2so4") * DAY / 1e3;
    writeln!(
        t,
        "| GS above +10 %: SBS, H2SO4 | SBS {:.1} to {:.1} t/day, H2SO4 {:.1} to {:.1} t/day (+10 % to +15 %) | SBS rises exponentially, no more H2SO4 |",
        sbs(5), sbs(6), acid(5), acid(6)
    )
    .unwrap();
    for pk in ["PK24", "PK25"] {
        let p = input(pk);
        writeln!(
            t,
            "| {pk}: stack SO2 at -15 %, +15 % | {:.1}, {:.1} ppm | {} |",
            mean(&s, level(p, 0), "vent_SO2") * 1e6,
            mean(&s, level(p, 6), "vent_SO2") * 1e6,
            if pk == "PK25" {
                "rises at -15 %, flat -10 % to +5 %"
            } else {
                "no effect"
            }
        )
        .unwrap();
    }
    // Inputs with no effect: every response within 0.1 % over the seven levels.
    let responses = [
        "water_used",
        "sulfur_used",
        "h2so4",
        "sbs_made",
        "steam_sold",
        "vent_SO2",
    ];
    let inert: Vec<String> = (0..inputs.len())
        .filter(|&i| {
            responses.iter().all(|r| {
                let m0 = mean(&s, mid, r);
                (0..7).all(|l| (mean(&s, level(i, l), r) - m0).abs() <= 1e-3 * m0.abs())
            })
        })
        .map(|i| inputs[i]["name"].as_str().unwrap().to_string())
        .collect();
    writeln!(
        t,
        "| inputs with no effect (every response within 0.1 %) | {} | PK101-PK103, PK24, pH, HX7T, HX8T |",
        inert.join(", ")
    )
    .unwrap();
    t
}

fn economics(run: &Run) -> String {
    let mut t = String::from(
        "| | AF, kg/h | GS, % | HX34T | profit, USD/day | H2SO4, t/day | solves | active |\n|---|---|---|---|---|---|---|---|\n",
    );
    let plant = run.json("acid");
    let p0 = num(&plant["outputs"]["profit"]) * DAY;
    let h0 = num(&plant["outputs"]["h2so4"]) * DAY / 1e3;
    writeln!(
        t,
        "| OP1 | 23,730 (2,373) | 11.5 (11.5) | 713 K (713 K) | {} (28,989) | {h0:.1} | - | - |",
        grouped(p0, 0)
    )
    .unwrap();
    for (name, label) in [
        ("economics_cobyla", "max profit, COBYLA"),
        ("economics", "max profit, pattern search"),
        ("max_production", "max H2SO4, pattern search"),
        ("max_production_cobyla", "max H2SO4, COBYLA"),
    ] {
        let st = run.json(name);
        let (k, x) = optimum(&st);
        let profit = mean(&st, k, "profit") * DAY;
        let h2so4 = mean(&st, k, "h2so4") * DAY / 1e3;
        writeln!(
            t,
            "| {label} (`{name}`) | {} | {:.2} | {:.1} K | {} ({}) | {h2so4:.1} ({}) | {} | {} |",
            kgh(x[0]),
            100.0 * x[1],
            x[2],
            grouped(profit, 0),
            pct(profit / p0 - 1.0),
            pct(h2so4 / h0 - 1.0),
            st["search"]["flowsheet_solves"],
            active(&st)
        )
        .unwrap();
    }
    t.push_str(
        "| OBJ1, the thesis | (24,160) | (12.075) | (700 K) | (29,985, +3.3 %) | | | none |\n",
    );
    t.push_str(
        "| OBJ2, the thesis | (24,160) | (12.65) | (705 K) | (+2.3 %) | (+4.3 %) | | none |\n",
    );
    t
}

/// The thesis's OBJ1 and OBJ2 on this model: their outcomes and constraints (31)-(33).
fn thesis_optima(run: &Run) -> String {
    let st = run.json("thesis_optima");
    let base = 0;
    let p0 = mean(&st, base, "profit");
    let h0 = mean(&st, base, "h2so4");
    let mut t = String::from(
        "| point (section 4.2.4) | profit, USD/day | H2SO4, t/day | stack SO2 (< 100 ppm) | E-110 (< 4.61 MW) | blower (< 0.261 MW) | at a limit |\n|---|---|---|---|---|---|---|\n",
    );
    for (name, thesis) in [("OBJ1", "+3.3 %"), ("OBJ2", "+2.3 %, H2SO4 +4.3 %")] {
        let k = named(&st, name);
        let (vent, duty, blower) = (
            mean(&st, k, "vent_SO2") * 1e6,
            mean(&st, k, "cooling_duty") / 1e6,
            mean(&st, k, "blower_work") / 1e6,
        );
        // Within 1 % of a limit counts as at it.
        let mut at = Vec::new();
        for (what, v, limit) in [
            ("stack", vent, 100.0),
            ("E-110", duty, 4.61),
            ("blower", blower, 0.261),
        ] {
            if v > 0.99 * limit {
                at.push(what);
            }
        }
        writeln!(
            t,
            "| {name} (the thesis: {thesis} over OP1, no limit) | {} ({}) | {:.1} ({}) | {vent:.1} ppm | {duty:.3} MW | {blower:.3} MW | {} |",
            grouped(mean(&st, k, "profit") * DAY, 0),
            pct(mean(&st, k, "profit") / p0 - 1.0),
            mean(&st, k, "h2so4") * DAY / 1e3,
            pct(mean(&st, k, "h2so4") / h0 - 1.0),
            if at.is_empty() { "none".to_string() } else { at.join(", ") }
        )
        .unwrap();
    }
    t
}

/// Each problem by pattern search (the thesis's method) and by COBYLA: their optima, which
/// must agree to 0.1 % of the objective.
fn searches(run: &Run) -> String {
    let mut t = String::from(
        "| problem | pattern search | solves | COBYLA | solves | pattern search against COBYLA |\n|---|---|---|---|---|---|\n",
    );
    for (pattern, cobyla, what, scale, unit) in [
        (
            "economics",
            "economics_cobyla",
            "max profit, eq. (29)",
            DAY,
            "USD/day",
        ),
        (
            "max_production",
            "max_production_cobyla",
            "max H2SO4, eq. (35)",
            DAY / 1e3,
            "t/day",
        ),
        (
            "expected_profit",
            "expected_profit_cobyla",
            "max mean profit, 100 samples",
            DAY,
            "USD/day",
        ),
    ] {
        let (p, c) = (run.json(pattern), run.json(cobyla));
        // Both found a point and finished.
        optimum(&p);
        optimum(&c);
        let (fp, fc) = (
            num(&p["search"]["objective"]),
            num(&c["search"]["objective"]),
        );
        assert!(
            fp >= fc * (1.0 - 1e-3),
            "`{pattern}` stops more than 0.1 % short of `{cobyla}`: {} against {} {unit}",
            fp * scale,
            fc * scale
        );
        let shown = |v: f64| {
            if unit == "t/day" {
                format!("{:.2} {unit}", v * scale)
            } else {
                format!("{} {unit}", grouped(v * scale, 0))
            }
        };
        writeln!(
            t,
            "| {what} | {} | {} | {} | {} | {:+.3} % |",
            shown(fp),
            p["search"]["flowsheet_solves"],
            shown(fc),
            c["search"]["flowsheet_solves"],
            100.0 * (fp / fc - 1.0)
        )
        .unwrap();
    }
    t
}

fn figures_15_16(run: &Run) -> String {
    let g = run.json("figures_15_16");
    let inputs = g["inputs"].as_array().unwrap();
    assert_eq!(inputs[0]["name"], "HX34T");
    let (hx, gs): (Vec<f64>, Vec<f64>) = (
        inputs[0]["levels"]
            .as_array()
            .unwrap()
            .iter()
            .map(num)
            .collect(),
        inputs[1]["levels"]
            .as_array()
            .unwrap()
            .iter()
            .map(num)
            .collect(),
    );
    let points = g["points"].as_array().unwrap();
    let at = |h: f64, s: f64| {
        points
            .iter()
            .position(|p| {
                let x = p["x"].as_array().unwrap();
                (num(&x[0]) - h).abs() < 1e-9 && (num(&x[1]) - s).abs() < 1e-12
            })
            .unwrap()
    };
    let mut t = String::from(
        "| GS, % | profit peaks at HX34T | its profit, USD/day | E-110 there, MW | best within E-110's limit |\n|---|---|---|---|---|\n",
    );
    for &s in &gs {
        let line: Vec<usize> = hx.iter().map(|&h| at(h, s)).collect();
        let peak = *line
            .iter()
            .max_by(|&&a, &&b| mean(&g, a, "profit").total_cmp(&mean(&g, b, "profit")))
            .unwrap();
        let feasible = line
            .iter()
            .copied()
            .filter(|&k| mean(&g, k, "cooling_duty") <= 4.61e6 && mean(&g, k, "vent_SO2") <= 100e-6)
            .max_by(|&a, &b| mean(&g, a, "profit").total_cmp(&mean(&g, b, "profit")));
        let x = |k: usize| num(&points[k]["x"][0]);
        writeln!(
            t,
            "| {:.3} | {} | {} | {:.3} | {} |",
            100.0 * s,
            degc(x(peak)),
            grouped(mean(&g, peak, "profit") * DAY, 0),
            mean(&g, peak, "cooling_duty") / 1e6,
            feasible.map_or("none".into(), |k| format!(
                "{}, ${}",
                degc(x(k)),
                grouped(mean(&g, k, "profit") * DAY, 0)
            ))
        )
        .unwrap();
    }
    t
}

fn uncertainty(run: &Run) -> String {
    let spread = run.json("profit_spread");
    let mut t = String::from(
        "| point | AF, kg/h | GS, % | HX34T | mean profit, USD/day | std, USD/day | mean H2SO4, t/day | stack > 100 ppm |\n|---|---|---|---|---|---|---|---|\n",
    );
    // Its cells from the mean profit on: the thesis's mean and std beside the model's.
    let row5000 = |k: usize, thesis: (&str, &str)| {
        format!(
            "{} ({}) | {} ({}) | {:.1} | {:.2} %",
            grouped(mean(&spread, k, "profit") * DAY, 0),
            thesis.0,
            grouped(stat(&spread, k, "profit", "std") * DAY, 0),
            thesis.1,
            mean(&spread, k, "h2so4") * DAY / 1e3,
            100.0 * num(&spread["points"][k]["broken"][0])
        )
    };
    writeln!(
        t,
        "| OP1, 5,000 samples | 23,730 | 11.5 | 713 K | {} |",
        row5000(0, ("28,989", "4,950"))
    )
    .unwrap();
    for (name, case, label, thesis) in [
        (
            "expected_profit",
            "MAX_MEAN",
            "maximum expected profit",
            ("29,985", "5,218"),
        ),
        (
            "min_spread",
            "MIN_STD",
            "minimum spread",
            ("18,510", "3,359"),
        ),
    ] {
        let st = run.json(name);
        let (k, x) = optimum(&st);
        writeln!(
            t,
            "| {label} (`{name}`), its 100 samples | {} | {:.3} | {:.1} K | {} | {} | | |",
            kgh(x[0]),
            100.0 * x[1],
            x[2],
            grouped(mean(&st, k, "profit") * DAY, 0),
            grouped(stat(&st, k, "profit", "std") * DAY, 0),
        )
        .unwrap();
        writeln!(
            t,
            "| the same point, 5,000 samples (`profit_spread`, {case}) | | | | {} |",
            row5000(named(&spread, case), thesis)
        )
        .unwrap();
    }
    let (e, m) = (run.json("expected_profit"), run.json("min_spread"));
    let (ke, _) = optimum(&e);
    let (km, _) = optimum(&m);
    let dmean = (mean(&e, ke, "profit") - mean(&m, km, "profit")) * DAY;
    let dstd = (stat(&e, ke, "profit", "std") - stat(&m, km, "profit", "std")) * DAY;
    write!(
        t,
        "\nThe price of robustness (same 100 samples): ${} of expected profit for ${} less spread (the thesis: 29,985 - 18,510 = $11,475, printed as $11,461, for $1,859).\n",
        grouped(dmean, 0),
        grouped(dstd, 0)
    )
    .unwrap();
    t
}

fn beyond(run: &Run) -> String {
    let mut t = String::from(
        "| study | objective | AF, kg/h | GS, % | HX34T | mean profit, USD/day | std, USD/day | solves |\n|---|---|---|---|---|---|---|---|\n",
    );
    for (name, objective) in [
        ("mean_minus_std", "mean - std"),
        ("mean_minus_2std", "mean - 2 std"),
        ("vent_chance", "mean, P[stack > 100 ppm] <= 1 %"),
    ] {
        let st = run.json(name);
        let (k, x) = optimum(&st);
        writeln!(
            t,
            "| `{name}` | {objective} | {} | {:.3} | {:.1} K | {} | {} | {} |",
            kgh(x[0]),
            100.0 * x[1],
            x[2],
            grouped(mean(&st, k, "profit") * DAY, 0),
            grouped(stat(&st, k, "profit", "std") * DAY, 0),
            st["search"]["flowsheet_solves"]
        )
        .unwrap();
    }
    t
}

fn activities(run: &Run) -> String {
    let a = run.json("activities");
    let base = 0;
    let h0 = mean(&a, base, "h2so4");
    let p0 = mean(&a, base, "profit");
    let mut t = String::from(
        "| activity, -15 % / +15 % | H2SO4, t/day | profit, USD/day | stack SO2, ppm |\n|---|---|---|---|\n",
    );
    for (i, name) in ["a1", "a2", "a3", "a4"].iter().enumerate() {
        let (lo, hi) = (1 + 3 * i, 3 + 3 * i);
        let d = |k: usize, r: &str, f: f64| (mean(&a, k, r) - mean(&a, base, r)) * f;
        writeln!(
            t,
            "| {name} | {:+.2} / {:+.2} | {:+.0} / {:+.0} | {:+.2} / {:+.2} |",
            d(lo, "h2so4", DAY / 1e3),
            d(hi, "h2so4", DAY / 1e3),
            d(lo, "profit", DAY),
            d(hi, "profit", DAY),
            d(lo, "vent_SO2", 1e6),
            d(hi, "vent_SO2", 1e6),
        )
        .unwrap();
    }
    write!(
        t,
        "\nAt OP1: {:.1} t/day, ${}/day; the acid price's 15 % moves the profit by ${}/day.\n",
        h0 * DAY / 1e3,
        grouped(p0 * DAY, 0),
        grouped(0.15 * 0.16 * h0 * DAY, 0)
    )
    .unwrap();
    t
}

/// The operating points `models/acid.aro` writes as numbers are the run's optima, to the
/// digits written.
fn check_written_points(run: &Run) {
    let text = std::fs::read_to_string("models/acid.aro").unwrap();
    let case = |name: &str| -> Vec<f64> {
        let line = text
            .lines()
            .find(|l| l.trim_start().starts_with(&format!("case {name} {{")))
            .unwrap_or_else(|| panic!("case {name}"));
        line.split(['=', ';', '}'])
            .skip(1)
            .filter_map(|part| {
                let mut words = part.split_whitespace();
                let value = words.next()?.parse::<f64>().ok()?;
                Some(match words.next() {
                    Some("kg/h") => value / 3600.0,
                    Some("%") => value / 100.0,
                    Some("degC") => value + 273.15,
                    _ => value,
                })
            })
            .collect()
    };
    for (study, name) in [("expected_profit", "MAX_MEAN"), ("min_spread", "MIN_STD")] {
        let (_, x) = optimum(&run.json(study));
        let written = case(name);
        assert_eq!(written.len(), 3, "case {name}: {written:?}");
        for (w, o) in written.iter().zip(&x) {
            assert!(
                (w - o).abs() <= 5e-5 * o.abs(),
                "profit_spread's case {name} is not `{study}`'s optimum: {written:?} against {x:?}"
            );
        }
    }
    let (_, x) = optimum(&run.json("economics_cobyla"));
    let opt = case("OPT");
    assert!(
        (opt[0] - x[0]).abs() <= 1e-3 * x[0],
        "figures_15_16's air flow is not COBYLA's: {} against {} kg/h",
        opt[0] * 3600.0,
        x[0] * 3600.0
    );
}

fn replace_block(doc: &str, name: &str, body: &str) -> String {
    let open = format!("<!-- acid:{name} -->\n");
    let close = format!("<!-- /acid:{name} -->");
    let a = doc
        .find(&open)
        .unwrap_or_else(|| panic!("REPRODUCTION.md has no block {open}"))
        + open.len();
    let b = a + doc[a..]
        .find(&close)
        .unwrap_or_else(|| panic!("REPRODUCTION.md's block {name} is not closed"));
    format!("{}{body}{}", &doc[..a], &doc[b..])
}

#[test]
fn reproduction_chapter_4_tables_are_the_runs() {
    let dir = std::env::temp_dir().join(format!("aro-reproduction-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let out = Command::new(env!("CARGO_BIN_EXE_aro"))
        .args(["run", "models/acid.aro", "--json", "--out"])
        .arg(&dir)
        .output()
        .expect("aro runs");
    assert!(
        out.status.success(),
        "aro run models/acid.aro: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    let run = Run { dir: dir.clone() };
    check_written_points(&run);
    let blocks: [(&str, Table); 11] = [
        ("calibration", calibration),
        ("op1", op1),
        ("table5", table5),
        ("sensitivity", sensitivity),
        ("economics", economics),
        ("searches", searches),
        ("thesis_optima", thesis_optima),
        ("figures_15_16", figures_15_16),
        ("uncertainty", uncertainty),
        ("beyond", beyond),
        ("activities", activities),
    ];
    let path = Path::new("REPRODUCTION.md");
    let found = std::fs::read_to_string(path).unwrap();
    let mut doc = found.clone();
    for (name, build) in blocks {
        doc = replace_block(&doc, name, &build(&run));
    }
    let _ = std::fs::remove_dir_all(&dir);
    if std::env::var_os("UPDATE_REPRODUCTION").is_some_and(|v| v == "1") {
        std::fs::write(path, &doc).unwrap();
        return;
    }
    if doc != found {
        let line = found
            .lines()
            .zip(doc.lines())
            .position(|(a, b)| a != b)
            .unwrap_or(0);
        panic!(
            "REPRODUCTION.md's chapter-4 tables differ from the run from line {}:\n- {}\n+ {}\n\
             regenerate with `UPDATE_REPRODUCTION=1 cargo test --release --test reproduction`",
            line + 1,
            found.lines().nth(line).unwrap_or(""),
            doc.lines().nth(line).unwrap_or("")
        );
    }
}
