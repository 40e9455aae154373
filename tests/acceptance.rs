//! "Converged" means physical and balanced: flowsheets written as a new user might (a loop
//! whose material cannot leave, negative, enormous and zero feeds, units that make or change
//! matter) are never reported converged, whatever the residual says; the report names the
//! test the state failed. Legitimate zero flows (a bypass at 0) still converge.

mod common;

use aro::flowsheet::{self, thermo::Thermo, Options, Solution};
use std::path::Path;

fn solve(text: &str) -> Solution {
    let (m, sources, errors) = common::check_text(Path::new("accept.aro"), text);
    assert!(
        errors.is_empty(),
        "{}",
        aro::diagnostics::render(&sources, &errors, false)
    );
    let fs = &m.flowsheets[0];
    let th = Thermo::new(&m.components);
    flowsheet::solve(&m, fs, &th, &Options::for_flowsheet(fs), None).expect("runs")
}

/// The flowsheet is not converged, and its error says `what`.
fn refused(text: &str, what: &str) -> Solution {
    let s = solve(text);
    assert!(!s.converged, "reported converged: {text}");
    let e = s.error.as_ref().expect("an error");
    assert!(e.message.contains(what), "{}", e.message);
    s
}

const HEAD: &str = "use stdlib::components\nuse stdlib::units\n";

#[test]
fn a_loop_whose_material_cannot_leave_is_not_converged() {
    // The exchanger's hot side returns everything to the mixer. With a loose tolerance direct
    // substitution meets it (each pass adds the feed to a recycle that keeps growing); the
    // balance shows that nothing leaves.
    let text = format!(
        "{HEAD}flowsheet trapped {{
  stream feed = feed(T: 400 K, P: 2 bar, molar_flow: 10 mol/s, mole_frac: {{N2: 0.79, O2: 0.21}})
  stream water = feed(T: 290 K, P: 2 bar, molar_flow: 10 mol/s, mole_frac: {{N2: 1}})
  stream mixed, cooled, warm
  block M = Mixer(feeds: [feed, cooled], product: mixed)
  block X = HeatExchanger(hot_in: mixed, cold_in: water, hot_out: cooled, cold_out: warm, hot_T_out: 350 K)
  solver.tolerance = 0.01
  solver.accelerator = direct
  solver.max_iterations = 1000
}}"
    );
    let s = refused(&text, "not balanced");
    let e = s.error.unwrap();
    assert!(e.message.contains("enters by the feeds"), "{}", e.message);
    assert!(
        e.notes.iter().any(|n| n.contains("accumulates")),
        "{:?}",
        e.notes
    );
    // The loop itself met its (loose) tolerance: the balance is what refuses it.
    assert!(s.loops.iter().all(|l| l.converged));
}

#[test]
fn broyden_on_a_loop_that_keeps_or_multiplies_its_material_says_why_and_stays_bounded() {
    // Everything the exchanger's hot side gives returns to the mixer: the loop's gain is one.
    // Broyden's secant sees a residual that does not change with the tears (the feed added on
    // every pass) and would jump its flows to 1e18 mol/s; its steps are limited to ten times
    // the larger of the direct step and the feeds, so the flows grow at most linearly.
    let trapped = format!(
        "{HEAD}flowsheet trapped {{
  stream feed = feed(T: 400 K, P: 2 bar, molar_flow: 10 mol/s, mole_frac: {{N2: 0.79, O2: 0.21}})
  stream water = feed(T: 290 K, P: 2 bar, molar_flow: 10 mol/s, mole_frac: {{N2: 1}})
  stream mixed, cooled, warm
  block M = Mixer(feeds: [feed, cooled], product: mixed)
  block X = HeatExchanger(hot_in: mixed, cold_in: water, hot_out: cooled, cold_out: warm, hot_T_out: 350 K)
  solver.accelerator = broyden
}}"
    );
    let s = refused(&trapped, "did not converge");
    let e = s.error.as_ref().unwrap();
    assert!(
        e.notes
            .iter()
            .any(|n| n.contains("cannot leave it accumulates")),
        "{:?}",
        e.notes
    );
    let lr = &s.loops[0];
    // 200 passes from feeds of 20 mol/s: at most 200 steps of 10 x 20 mol/s, and more than
    // the 10 mol/s per pass of direct substitution.
    let total: f64 = s.streams[2].flows.iter().sum();
    assert!(
        total < 200.0 * 10.0 * 20.0 + 20.0 && total > 2000.0,
        "the tear carries {total} mol/s after {} passes",
        lr.iterations
    );
    assert!(lr.total_iterations >= lr.iterations);
    // A unit that doubles its flow inside a loop that returns 80 % of it: each pass returns
    // 2 x 0.8 = 1.6 times what it is given, and the only fixed point, -16.7 mol/s, is not
    // physical. The secant step aims at it; the solver falls back to direct substitution
    // rather than cycling between a clamped point and its image (each pass evaluates the
    // units), and the diagnosis gives the gain and the block that makes matter.
    let gain = format!(
        "{HEAD}unit Doubler {{
  inlet feed
  outlet product
  product.molar_flow = 2 * feed.molar_flow
}}
flowsheet gain {{
  stream feed = feed(T: 300 K, P: 2 bar, molar_flow: 10 mol/s, mole_frac: {{N2: 0.79, O2: 0.21}})
  stream mixed, doubled, rec, product
  block M = Mixer(feeds: [feed, rec], product: mixed)
  block D = Doubler(feed: mixed, product: doubled)
  block S = Splitter(feed: doubled, a: rec, b: product, fraction_a: 0.8)
  solver.accelerator = broyden
}}"
    );
    let s = refused(&gain, "did not converge");
    let e = s.error.as_ref().unwrap();
    assert!(
        e.notes
            .iter()
            .any(|n| n.contains("a pass returns 1.6 times the change") && n.contains("`mixed`")),
        "{:?}",
        e.notes
    );
    assert!(
        e.notes
            .iter()
            .any(|n| n.contains("block `D` gives") && n.contains("makes matter")),
        "{:?}",
        e.notes
    );
    let lr = &s.loops[0];
    assert!(
        s.unit_evaluations >= lr.iterations,
        "{} passes on {} unit evaluations",
        lr.iterations,
        s.unit_evaluations
    );
}

#[test]
fn negative_enormous_and_empty_feeds_are_not_converged() {
    let heater = |feed: &str| {
        format!(
            "{HEAD}flowsheet f {{
  stream feed = feed(T: 300 K, P: 2 bar, {feed}, mole_frac: {{N2: 0.79, O2: 0.21}})
  stream hot
  block H = Heater(feed: feed, product: hot, T_out: 500 K)
  per_mol = H.duty / feed.molar_flow
}}"
        )
    };
    // A negative flow written in a feed is refused where it is written.
    let (_, _, errors) =
        common::check_text(Path::new("accept.aro"), &heater("mass_flow: -100 kg/h"));
    assert!(
        errors
            .iter()
            .any(|e| e.code == "E0502" && e.message.contains("cannot be negative")),
        "{errors:?}"
    );
    // One a calculator computes is refused when it is computed.
    let calc = heater("mass_flow: 100 kg/h").replace(
        "  per_mol",
        "  param cut: kg/h = 200 kg/h\n  calc feed.mass_flow = 100 kg/h - cut\n  per_mol",
    );
    refused(&calc, "carries -");
    refused(&heater("mass_flow: 1e307 kg/h"), "is inf");
    refused(&heater("molar_flow: 0 mol/s"), "not a finite number");
}

#[test]
fn a_converter_without_feed_has_no_conversion() {
    let text = std::fs::read_to_string("models/converter.aro").expect("shipped model");
    let empty = text.replacen("molar_flow: 822 kmol/h", "molar_flow: 0 kmol/h", 1);
    assert_ne!(empty, text, "the converter's feed flow as written");
    refused(&empty, "conversion_1` is NaN");
}

#[test]
fn units_that_make_or_change_matter_are_not_balanced() {
    // Written in aro: one doubles its flow, one turns nitrogen into oxygen of the same mass.
    let text = format!(
        "{HEAD}unit Doubler {{
  inlet feed
  outlet product
  product.molar_flow = 2 * feed.molar_flow
}}
unit Alchemy {{
  inlet feed
  outlet product
  product.N2 = 0 mol/s
  product.O2 = feed.O2 + feed.N2 * 28.014 / 31.998
}}
flowsheet f {{
  stream feed = feed(T: 300 K, P: 2 bar, molar_flow: 10 mol/s, mole_frac: {{N2: 0.79, O2: 0.21}})
  stream out
  block D = Doubler(feed: feed, product: out)
}}
flowsheet g {{
  stream feed = feed(T: 300 K, P: 2 bar, molar_flow: 10 mol/s, mole_frac: {{N2: 0.79, O2: 0.21}})
  stream out
  block A = Alchemy(feed: feed, product: out)
}}"
    );
    let s = refused(&text, "not balanced");
    assert!(s.error.unwrap().message.contains("enters by the feeds"));
    let (m, _, errors) = common::check_text(Path::new("accept.aro"), &text);
    assert!(errors.is_empty());
    let th = Thermo::new(&m.components);
    let g = &m.flowsheets[1];
    let s = flowsheet::solve(&m, g, &th, &Options::for_flowsheet(g), None).expect("runs");
    assert!(!s.converged);
    let e = s.error.unwrap();
    assert!(
        e.message.contains("block `A` takes") && e.message.contains("of N atoms"),
        "{}",
        e.message
    );
}

#[test]
fn a_bypass_at_zero_flow_converges() {
    let text = format!(
        "{HEAD}flowsheet f {{
  stream feed = feed(T: 300 K, P: 2 bar, molar_flow: 10 mol/s, mole_frac: {{N2: 0.79, O2: 0.21}})
  stream a, b, hot, out
  block S = Splitter(feed: feed, a: a, b: b, fraction_a: 0)
  block H = Heater(feed: a, product: hot, T_out: 500 K)
  block M = Mixer(feeds: [hot, b], product: out)
  heat = H.duty
}}"
    );
    let s = solve(&text);
    assert!(s.converged, "{:?}", s.error);
    assert_eq!(s.outputs[0].1, 0.0);
}

/// Every shipped flowsheet converges to an accepted state, and its loops count their passes
/// consistently: the passes of every convergence are at least those of the last, and every
/// pass with a residual is one of them.
#[test]
fn shipped_flowsheets_are_accepted_and_count_their_passes() {
    for path in ["models/acid.aro", "models/converter.aro"] {
        let (m, _, errors) = common::check_file(Path::new(path));
        assert!(errors.is_empty(), "{path}");
        let th = Thermo::new(&m.components);
        for fs in m.flowsheets.iter().filter(|f| !f.is_template()) {
            let s = flowsheet::solve(&m, fs, &th, &Options::for_flowsheet(fs), None).expect("runs");
            assert!(s.converged, "{path} {}: {:?}", fs.name, s.error);
            for l in &s.loops {
                assert!(
                    l.total_iterations >= l.iterations && l.history.len() <= l.iterations,
                    "{path} {}: {l:?}",
                    fs.name
                );
            }
        }
    }
}

#[test]
fn a_calculator_that_sets_a_param_moves_the_feeds_written_over_it_before_they_are_used() {
    // The heater is declared first and reads the feed; the calculator sets the flowsheet's
    // `F`, over which the feed's flow is written: the calculator runs before the heater.
    let text = format!(
        "{HEAD}flowsheet f {{
  param F: mol/s = 10 mol/s
  stream fresh = feed(T: 300 K, P: 2 bar, molar_flow: F, mole_frac: {{N2: 0.79, O2: 0.21}})
  stream hot
  block H = Heater(feed: fresh, product: hot, T_out: 500 K)
  calc F = 25 mol/s
  n = hot.molar_flow
}}"
    );
    let s = solve(&text);
    assert!(s.converged, "{:?}", s.error);
    let n = s.outputs.iter().find(|o| o.0 == "n").unwrap().1;
    assert!((n - 25.0).abs() < 1e-12, "{n}");
}

#[test]
fn a_feed_written_over_a_param_inside_a_flowsheet_used_as_a_block_follows_the_value_it_is_given() {
    // The section's own feed (its steam) is written over its parameter; the parent gives the
    // parameter 4 mol/s, and a study of the parent's `S1.F` would move it the same way.
    let text = format!(
        "{HEAD}flowsheet section {{
  inlet feed
  outlet product
  param F: mol/s = 1 mol/s
  stream extra = feed(T: 300 K, P: 1 bar, molar_flow: F, mole_frac: {{N2: 1}})
  block M = Mixer(feeds: [feed, extra], product: product)
}}
flowsheet top {{
  stream air = feed(T: 300 K, P: 1 bar, molar_flow: 10 mol/s, mole_frac: {{N2: 0.79, O2: 0.21}})
  stream out
  block S1 = section(feed: air, product: out, F: 4 mol/s)
  n = out.molar_flow
  n2 = out.N2
}}"
    );
    let (m, sources, errors) = common::check_text(Path::new("accept.aro"), &text);
    assert!(
        errors.is_empty(),
        "{}",
        aro::diagnostics::render(&sources, &errors, false)
    );
    let fs = m.flowsheets.iter().find(|f| f.name == "top").unwrap();
    let th = Thermo::new(&m.components);
    let s = flowsheet::solve(&m, fs, &th, &Options::for_flowsheet(fs), None).expect("runs");
    assert!(s.converged, "{:?}", s.error);
    let out = |n: &str| s.outputs.iter().find(|o| o.0 == n).unwrap().1;
    assert!((out("n") - 14.0).abs() < 1e-12, "{}", out("n"));
    assert!((out("n2") - (7.9 + 4.0)).abs() < 1e-12, "{}", out("n2"));
}

#[test]
fn a_fraction_set_to_one_and_back_takes_the_declared_proportions_and_outside_zero_one_is_refused() {
    let text = format!(
        "{HEAD}flowsheet f {{
  stream fresh = feed(T: 300 K, P: 2 bar, molar_flow: 10 mol/s, mole_frac: {{N2: 0.6, O2: 0.3, SO2: 0.1}})
  stream hot
  block H = Heater(feed: fresh, product: hot, T_out: 500 K)
}}"
    );
    let (m, _, errors) = common::check_text(Path::new("accept.aro"), &text);
    assert!(errors.is_empty());
    let spec = m.flowsheets[0].streams[0].feed.as_ref().unwrap();
    let id = |n: &str| m.find::<aro::ir::Component>(n).unwrap();
    let mut f = flowsheet::Feed::new(spec, &m);
    let x = |f: &flowsheet::Feed, n: &str| {
        f.get(&aro::ir::StreamAttr::MoleFraction(id(n)), &m)
            .unwrap()
    };
    let o2 = aro::ir::StreamAttr::MoleFraction(id("O2"));
    f.set(&o2, 1.0, &m).unwrap();
    f.set(&o2, 1.0, &m).unwrap();
    assert_eq!(x(&f, "O2"), 1.0);
    assert!(x(&f, "N2") == 0.0 && x(&f, "SO2") == 0.0);
    // Back to 0.3: N2 and SO2 in their declared ratio 6 : 1.
    f.set(&o2, 0.3, &m).unwrap();
    assert!((x(&f, "N2") - 0.6).abs() < 1e-12 && (x(&f, "SO2") - 0.1).abs() < 1e-12);
    assert_eq!(f.set(&o2, 1.2, &m), Err(flowsheet::NoRest::OutOfRange));
    assert_eq!(f.set(&o2, f64::NAN, &m), Err(flowsheet::NoRest::OutOfRange));
}

#[test]
fn a_spec_may_vary_a_param_that_feeds_are_written_over() {
    // tests/models/param_feeds.aro: fresh F and make-up 0.1 F into a loop that purges 20 %;
    // at steady state the product is 1.1 F, so 120 mol/s needs F = 120 / 1.1.
    let text = std::fs::read_to_string("tests/models/param_feeds.aro").expect("test model");
    let s = solve(&text);
    assert!(s.converged, "{:?}", s.error);
    let f = s.specs[0].vary_value;
    assert!((f - 120.0 / 1.1).abs() < 1e-6, "F = {f}");
}
