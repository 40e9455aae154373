//! The sulfuric acid plant of `models/acid.aro` against the chapter's published outcomes: the
//! calibration targets at OP1, the prediction at OP2, the economic optimum against a grid of
//! the search box, the Monte-Carlo statistics against a second seed, and the stack's SO2 at
//! every optimum.

mod common;

use aro::driver::study::{self, RunOptions};
use aro::flowsheet::{self, thermo::Thermo, Options, Solution};
use aro::ir::Model;
use aro::study::{Shard, StudyResult};
use std::path::Path;

fn text() -> String {
    std::fs::read_to_string("models/acid.aro").expect("shipped model")
}

fn load(text: &str) -> Model {
    let (m, sources, errors) = common::check_text(Path::new("models/acid.aro"), text);
    assert!(
        errors.is_empty(),
        "{}",
        aro::diagnostics::render(&sources, &errors, false)
    );
    m
}

fn solve(m: &Model, name: &str) -> Solution {
    let fs = m.flowsheets.iter().find(|f| f.name == name).unwrap();
    let th = Thermo::new(&m.components);
    let s = flowsheet::solve(m, fs, &th, &Options::for_flowsheet(fs), None).unwrap();
    assert!(s.converged, "{name}: {:?}", s.error);
    s
}

fn output(s: &Solution, name: &str) -> f64 {
    s.outputs.iter().find(|(n, _)| n == name).unwrap().1
}

fn run(m: &Model, name: &str) -> StudyResult {
    let st = m.studies.iter().find(|s| s.name == name).expect("study");
    study::run_study(
        m,
        st,
        &RunOptions {
            shard: Shard::ALL,
            records: None,
            progress: false,
            stop: None,
        },
    )
    .unwrap_or_else(|e| panic!("{}", e.message))
}

fn within(got: f64, want: f64, rel: f64, what: &str) {
    assert!(
        (got - want).abs() <= rel * want.abs(),
        "{what}: {got} against {want} (more than {} % off)",
        100.0 * rel
    );
}

const DAY: f64 = 86400.0;

#[test]
fn op1_meets_the_published_outcomes_and_the_calibration_agrees_with_the_plant() {
    let m = load(&text());
    let s = solve(&m, "acid");
    common::assert_balances(&m, "acid", &s);
    // Section 4.2.4: 200 t/day of H2SO4 and $28,989 a day at OP1; the blower's 0.208 MW.
    within(output(&s, "h2so4") * DAY / 1e3, 200.0, 0.05, "H2SO4, t/day");
    within(
        output(&s, "profit") * DAY,
        28_989.0,
        0.05,
        "profit, USD/day",
    );
    within(output(&s, "blower_work"), 0.208e6, 0.05, "blower, W");
    // Section 4.1.4: about 9,105 kg/h of boiler make-up water.
    let makeup = s.specs[1].vary_value * 3600.0;
    within(makeup, 9105.0, 0.05, "boiler make-up, kg/h");
    // Constraints (31)-(33) hold.
    assert!(output(&s, "vent_SO2") < 100e-6);
    assert!(output(&s, "cooling_duty") < 4.61e6);
    assert!(output(&s, "blower_work") < 0.261e6);
    // The calculators hold the circuits' strengths: 93 % sales acid.
    within(output(&s, "sales_strength"), 0.93, 1e-6, "sales acid");
    // Table 5's shape: each bed's outlet cooler than the one before.
    let beds: Vec<f64> = (1..=4)
        .map(|k| output(&s, &format!("bed{k}_out")))
        .collect();
    assert!(beds.windows(2).all(|w| w[1] < w[0]), "{beds:?}");
    // The calibration meets its targets, and the plant carries what it found.
    let c = solve(&m, "calibration");
    let fitted = |name: &str| {
        c.specs
            .iter()
            .find(|r| r.vary == name)
            .unwrap_or_else(|| panic!("a spec varying {name}"))
            .vary_value
    };
    let plant = m.flowsheets.iter().find(|f| f.name == "acid").unwrap();
    let written = |name: &str| {
        plant
            .params
            .iter()
            .find(|p| p.name == name)
            .unwrap()
            .value
            .data[0]
    };
    within(written("quench"), fitted("quench"), 1e-3, "quench share");
    within(written("HTU"), fitted("HTU"), 1e-3, "scrubber HTU");
    within(output(&s, "vent_SO2"), 37e-6, 1e-3, "stack SO2 at OP1");
    within(output(&s, "bed4_in"), 723.2, 1e-3, "bed 4 inlet");
}

#[test]
fn op2_predicts_the_stack_within_a_tenth_of_the_thesis() {
    // Section 4.2.2: 29 ppm at OP2, a prediction of the calibration at OP1.
    let t = text().replace("mass_flow: 23730 kg/h,", "mass_flow: 18290 kg/h,");
    let m = load(&t);
    let s = solve(&m, "acid");
    common::assert_balances(&m, "acid", &s);
    within(output(&s, "vent_SO2"), 29e-6, 0.10, "stack SO2 at OP2");
    assert!(output(&s, "h2so4") < 0.8 * 200e3 / DAY);
}

#[test]
fn the_economic_optimum_beats_every_point_of_a_grid_of_its_box_and_keeps_the_stack_clean() {
    // A 7 x 7 x 7 grid over the box of section 4.2.4 (the sensitivity levels of each input),
    // under constraints (31)-(33).
    let grid = "
study box_grid on acid {
  method = grid
  vary s1.mass_flow from 17858.5 kg/h to 24161.5 kg/h steps 7
  vary GS from 9.775 % to 13.225 % steps 7
  vary HX34T from 373.8725 degC to 505.8275 degC steps 7
  report profit, vent_SO2, cooling_duty, blower_work
}
";
    let m = load(&(text() + grid));
    let g = run(&m, "box_grid");
    assert!(g.failures.is_empty(), "{:?}", g.failures);
    let best_grid = g
        .points
        .iter()
        .filter(|p| {
            p.report[1].mean <= 100e-6 && p.report[2].mean <= 4.61e6 && p.report[3].mean <= 0.261e6
        })
        .map(|p| p.report[0].mean)
        .fold(f64::NEG_INFINITY, f64::max);
    assert!(best_grid.is_finite());
    // COBYLA's optimum beats the grid. Pattern search stops short of it on the cooling
    // tower's limit, which runs across its coordinate directions (REPRODUCTION.md): within
    // 1 % of the grid's best, and feasible.
    for (name, slack) in [("economics_cobyla", 0.0), ("economics", 0.01)] {
        let r = run(&m, name);
        let s = r.search.as_ref().unwrap();
        assert!(s.found && s.finished, "{name}: {}", s.status);
        assert!(
            s.objective >= best_grid * (1.0 - slack),
            "{name}: {} USD/day against the grid's {} USD/day",
            s.objective * DAY,
            best_grid * DAY
        );
        let opt = &r.points[s.optimum.unwrap()];
        let vent = r.report.iter().position(|x| x == "vent_SO2").unwrap();
        assert!(
            opt.report[vent].mean <= 100e-6,
            "{name}: stack SO2 {}",
            opt.report[vent].mean
        );
        assert!(opt.feasible);
    }
    let r = run(&m, "max_production");
    let s = r.search.as_ref().unwrap();
    assert!(s.found && s.finished);
    let vent = r.report.iter().position(|x| x == "vent_SO2").unwrap();
    assert!(r.points[s.optimum.unwrap()].report[vent].mean <= 100e-6);
}

#[test]
fn the_monte_carlo_statistics_agree_between_two_seeds() {
    // Table 8's seven normal parameters at OP1 on 5,000 Latin-hypercube samples, seeds 1 and
    // 2: the mean and the standard deviation of the daily profit within 1 %.
    let mc = "
study seeds_a on acid {
  sample price_sulfur ~ normal(mean: 0.065 USD/kg, rsd: 15 %)
  sample price_naoh ~ normal(mean: 0.65 USD/kg, rsd: 15 %)
  sample price_acid ~ normal(mean: 0.16 USD/kg, rsd: 15 %)
  sample a1 ~ normal(mean: 2, rsd: 15 %)
  sample a2 ~ normal(mean: 2.2, rsd: 15 %)
  sample a3 ~ normal(mean: 8, rsd: 15 %)
  sample a4 ~ normal(mean: 0.16, rsd: 15 %)
  report profit, vent_SO2
  runs = 5000
  seed = 1
  sampling = latin_hypercube
}
";
    let both = format!(
        "{mc}{}",
        mc.replace("seeds_a", "seeds_b")
            .replace("seed = 1", "seed = 2")
    );
    let m = load(&(text() + &both));
    let a = run(&m, "seeds_a");
    let b = run(&m, "seeds_b");
    assert!(a.failures.is_empty() && b.failures.is_empty());
    let (pa, pb) = (&a.points[0].report[0], &b.points[0].report[0]);
    within(pa.mean, pb.mean, 0.01, "mean profit");
    within(pa.std, pb.std, 0.01, "std of the profit");
    // The thesis's $4,950 a day at OP1, within a tenth.
    within(pa.std * DAY, 4950.0, 0.10, "std of the profit, USD/day");
    // The stack stays below its limit in every sample.
    for r in [&a, &b] {
        assert!(r
            .records
            .iter()
            .all(|x| x.converged && x.report[1] <= 100e-6));
    }
}

/// Without quench air (or with a trace of it) bed 4 is fed the product of bed 3, which left
/// at its equilibrium: the bed is at equilibrium from its inlet and changes nothing, where its
/// rate, a difference of two terms equal to rounding, once kept the integration from
/// finishing in a million steps.
#[test]
fn a_bed_fed_at_equilibrium_changes_nothing() {
    for quench in ["0", "1e-12"] {
        let changed = text().replacen(
            "  param quench = 0.04797",
            &format!("  param quench = {quench}"),
            1,
        );
        assert_ne!(changed, text(), "the plant's quench as written");
        let m = load(&changed);
        let s = solve(&m, "acid");
        assert!(s.converged, "quench {quench}: {:?}", s.error);
        let fs = m.flowsheets.iter().find(|f| f.name == "acid").unwrap();
        let bed = fs
            .blocks
            .iter()
            .position(|b| b.name == "gas.R101_4")
            .expect("bed 4");
        let conversion = s.results[bed]["conversion"];
        assert!(
            conversion.abs() < 1e-6,
            "quench {quench}: bed 4 converts {conversion}"
        );
    }
}
