//! Unit conversion against independent reference values: the exact SI definitions (BIPM SI
//! Brochure, 9th ed.; NIST SP 811, appendix B).

mod common;

use std::path::Path;

fn constant(src: &str, name: &str) -> (f64, String, bool) {
    let (model, sources, errors) = common::check_text(Path::new("units_test.aro"), src);
    assert!(
        errors.is_empty(),
        "{}",
        aro::diagnostics::render(&sources, &errors, false)
    );
    let c = model
        .constants
        .iter()
        .find(|c| c.name == name)
        .expect("constant present");
    (c.value.data[0], c.unit.clone(), c.absolute)
}

fn close(a: f64, b: f64) -> bool {
    (a - b).abs() <= 1e-12 * b.abs().max(1.0)
}

#[test]
fn temperatures_convert_affinely_and_keep_their_kind() {
    let cases = [
        ("25 degC", 298.15, true),
        ("-40 degC", 233.15, true),
        ("-40 degF", 233.15, true),
        ("212 degF", 373.15, true),
        ("0 degR", 0.0, true),
        ("300 K", 300.0, true),
        ("10 delta_degC", 10.0, false),
        ("9 delta_degF", 5.0, false),
        ("30 degC - 20 degC", 10.0, false),
        ("20 degC + 5 delta_K", 298.15, true),
    ];
    for (expr, want, absolute) in cases {
        let (v, unit, abs) = constant(&format!("const t = {expr}\n"), "t");
        assert!(close(v, want), "{expr}: {v} K, want {want} K");
        assert_eq!(unit, "K", "{expr}");
        assert_eq!(abs, absolute, "{expr}: absolute flag");
    }
}

#[test]
fn compound_units_use_exact_factors() {
    let cases = [
        ("1 atm", 101_325.0, "Pa"),
        ("125.49 kPa", 125_490.0, "Pa"),
        ("1 bar", 1e5, "Pa"),
        ("1 psi", 6_894.757_293_168, "Pa"),
        ("3.6 kmol/h", 1.0, "mol/s"),
        ("3600 kg/h", 1.0, "kg/s"),
        ("1 Btu/(lb degF)", 4186.8, "J/(kg K)"),
        ("1 kcal/(kg K)", 4184.0, "J/(kg K)"),
        ("4.61 MW", 4.61e6, "W"),
        ("1 kWh", 3.6e6, "J"),
        ("1000 L", 1.0, "m^3"),
        ("11.5 %", 0.115, "1"),
        ("37 ppm", 37e-6, "1"),
        ("1 m^(3/2)/h", 1.0 / 3600.0, "m^(3/2)/s"),
        ("2 t/day", 2000.0 / 86400.0, "kg/s"),
        ("0.16 USD/kg", 0.16, "USD/kg"),
        ("1 W/(m^2 K)", 1.0, "W/(m^2 K)"),
    ];
    for (expr, want, unit) in cases {
        let (v, u, _) = constant(&format!("const q = {expr}\n"), "q");
        assert!(close(v, want), "{expr}: {v}, want {want}");
        assert_eq!(u, unit, "{expr}");
    }
}

#[test]
fn arithmetic_combines_dimensions() {
    let (v, u, _) = constant(
        "const flow = 2 kg/s\nconst price = 0.5 USD/kg\nconst rate = flow * price\n",
        "rate",
    );
    assert!(close(v, 1.0));
    assert_eq!(u, "USD/s");
    let (v, u, _) = constant("const v = sqrt(9 m^2) / 3 s\n", "v");
    assert!(close(v, 1.0));
    assert_eq!(u, "m/s");
    let (v, _, _) = constant("const s = sum(i in 1..10, i^2)\n", "s");
    assert_eq!(v, 385.0);
}

/// The rule for temperatures in products reads what a name stands for where it is used, and a
/// constant is judged on its own wherever it is first used.
#[test]
fn temperature_products_follow_the_name_in_scope() {
    let check = |src: &str| {
        let c = aro::driver::check(
            &[(std::path::PathBuf::from("t.aro"), src.to_string())],
            std::path::Path::new("stdlib"),
            &aro::driver::RealFs,
        );
        (c.errors.len(), c.warnings.len())
    };
    // A problem variable `T` in kelvin shadows the global constant `T` written in degC: the
    // product is the kelvin warning, not the degC error.
    let shadow = "const T = 20 degC\nconst cp = 2 J/K\nuncertainty u = box(lower: -1 J, upper: 1 J, size: 1)\n\
                  problem p {\n  uncertain d[1]: J in u\n  var T[2]: K\n  c: cp * T[1] >= d[1]\n  minimize T[1] - T[2]\n}\n";
    assert_eq!(check(shadow), (0, 1));
    // Without the shadow, the global is the factor: an error.
    let global = "const T = 20 degC\nconst cp = 2 J/K\nconst Q = cp * T\n";
    assert_eq!(check(global).0, 1);
    // `Q` first evaluated inside a divisor still warns about its own product.
    let divisor = "const r = 1 J / Q\nconst cp = 2 J/K\nconst T = 300 K\nconst Q = cp * T\n";
    assert_eq!(check(divisor), (0, 1));
}
