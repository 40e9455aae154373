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
    // Section 4.1.4: about 9,105 kg/h of boiler make-up water. The calibrated bed 1 leaves
    // 40 K cooler than its equilibrium, so E-103 gives less heat to its air and the boilers
    // more (REPRODUCTION.md): within a tenth.
    let makeup = s.specs[1].vary_value * 3600.0;
    within(makeup, 9105.0, 0.10, "boiler make-up, kg/h");
    // Constraints (31)-(33) hold.
    assert!(output(&s, "vent_SO2") < 100e-6);
    assert!(output(&s, "cooling_duty") < 4.61e6);
    // Section 4.1.5: inside the cooling tower's design maximum of 4.39 MW at OP1.
    assert!(
        output(&s, "cooling_duty") < 4.39e6,
        "E-110: {} W",
        output(&s, "cooling_duty")
    );
    assert!(output(&s, "blower_work") < 0.261e6);
    // The calculators hold the circuits' strengths: 93 % sales acid.
    within(output(&s, "sales_strength"), 0.93, 1e-6, "sales acid");
    // Table 5's shape: beds 1-3 each leave cooler than the one before; bed 4, fed 1.4 K under
    // bed 3's outlet, still converts (the thesis's model: 0.47 x 1.04 against 0.47).
    let beds: Vec<f64> = (1..=4)
        .map(|k| output(&s, &format!("bed{k}_out")))
        .collect();
    assert!(beds[..3].windows(2).all(|w| w[1] < w[0]), "{beds:?}");
    assert!(
        output(&s, "bed4_out") > output(&s, "bed4_in") + 10.0,
        "{beds:?}"
    );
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
    for name in ["a1", "a2", "a3", "a4", "quench", "HTU"] {
        within(written(name), fitted(name), 1e-4, name);
    }
    assert!(c.specs.iter().all(|r| r.converged), "{:?}", c.specs);
    // Table 5's bed temperatures read as degrees Celsius over 1,022.9 degC (the model's header).
    for (name, degc) in [
        ("bed1_out", 603.51),
        ("bed2_out", 521.68),
        ("bed3_out", 480.76),
        ("bed4_in", 479.33),
        ("bed4_out", 500.0),
    ] {
        let got = output(&s, name) - 273.15;
        assert!(
            (got - degc).abs() < 0.05,
            "{name}: {got} degC against {degc}"
        );
    }
    within(output(&s, "vent_SO2"), 37e-6, 1e-3, "stack SO2 at OP1");
}

#[test]
fn op2_predicts_a_cleaner_stack_and_less_acid() {
    // Section 4.2.2: 29 ppm at OP2 against 37 at OP1, a prediction of the calibration at OP1.
    // Bed 1 reaches its equilibrium with OP2's longer contact time and the scrubber takes up
    // the same share of less SO2, so the stack is cleaner than the thesis's (REPRODUCTION.md):
    // below OP1's, within 30 % of 29 ppm. The production falls with the air, to 0.80 of OP1's
    // (the data: 0.84, the thesis's model 0.81).
    let t = text().replace("mass_flow: 23730 kg/h,", "mass_flow: 18290 kg/h,");
    let m = load(&t);
    let s = solve(&m, "acid");
    common::assert_balances(&m, "acid", &s);
    let vent = output(&s, "vent_SO2");
    assert!(vent < 37e-6, "stack SO2 at OP2: {vent}");
    within(vent, 29e-6, 0.30, "stack SO2 at OP2");
    let h2so4 = output(&s, "h2so4") * DAY / 1e3;
    assert!(
        (0.78 * 200.0..0.84 * 200.0).contains(&h2so4),
        "{h2so4} t/day"
    );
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
    // Both optima beat the grid (pattern search's model step follows the cooling tower's
    // limit, which runs across its coordinate directions), and are feasible.
    for name in ["economics_cobyla", "economics"] {
        let r = run(&m, name);
        let s = r.search.as_ref().unwrap();
        assert!(s.found && s.finished, "{name}: {}", s.status);
        assert!(
            s.objective >= best_grid,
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
  sample a1 ~ normal(mean: 0.40173, rsd: 15 %)
  sample a2 ~ normal(mean: 0.72324, rsd: 15 %)
  sample a3 ~ normal(mean: 0.64101, rsd: 15 %)
  sample a4 ~ normal(mean: 0.32929, rsd: 15 %)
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

/// A bed fed at its equilibrium changes nothing: with bed 3 active enough to reach its
/// equilibrium and no quench air (or a trace of it), bed 4 is fed the product of bed 3, whose
/// rate, a difference of two terms equal to rounding, once kept the integration from finishing
/// in a million steps.
#[test]
fn a_bed_fed_at_equilibrium_changes_nothing() {
    for quench in ["0", "1e-12"] {
        // The plant's values, in `acid` (the sub-flowsheets' defaults come first in the file).
        let fitted =
            "  // Fitted by `calibration`.\n  param a1 = 0.40173\n  param a2 = 0.72324\n  \
                      param a3 = 0.64101\n  param a4 = 0.32929\n  param quench = 0.0036373\n";
        assert_eq!(
            text().matches(fitted).count(),
            1,
            "the plant's values as written"
        );
        let changed = text().replace(
            fitted,
            &fitted
                .replace("a3 = 0.64101", "a3 = 50")
                .replace("quench = 0.0036373", &format!("quench = {quench}")),
        );
        let m = load(&changed);
        let s = solve(&m, "acid");
        assert!(s.converged, "quench {quench}: {:?}", s.error);
        let fs = m.flowsheets.iter().find(|f| f.name == "acid").unwrap();
        let result = |name: &str| {
            let bed = fs
                .blocks
                .iter()
                .position(|b| b.name == name)
                .expect("a bed");
            &s.results[bed]
        };
        assert!(
            result("gas.R101_3")["approach"] > 0.999,
            "bed 3 at equilibrium"
        );
        let conversion = result("gas.R101_4")["conversion"];
        assert!(
            conversion.abs() < 1e-6,
            "quench {quench}: bed 4 converts {conversion}"
        );
    }
}
