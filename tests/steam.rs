//! Water and steam against the verification tables of the IAPWS-IF97 release (IAPWS, "Revised
//! Release on the IAPWS Industrial Formulation 1997 for the Thermodynamic Properties of Water
//! and Steam", 2007): Table 5 (region 1), Table 15 (region 2), Table 33 (region 3, at the
//! pressures it gives), Tables 35-36 (saturation), Table 42 (region 5), and Tables 7 and 24
//! (the backward T(p, h) of regions 1 and 2), all in SI through the wrapper.

use aro::flowsheet::steam;

fn close(got: f64, want: f64, rel: f64, what: &str) {
    assert!(
        (got - want).abs() <= rel * want.abs(),
        "{what}: {got} against {want}"
    );
}

#[test]
fn region_1_table_5() {
    for (t, p, v, h, s) in [
        (300.0, 3e6, 0.100215168e-2, 0.115331273e3, 0.392294792),
        (300.0, 80e6, 0.971180894e-3, 0.184142828e3, 0.368563852),
        (500.0, 3e6, 0.120241800e-2, 0.975542239e3, 0.258041912e1),
    ] {
        close(steam::v_pt(p, t).unwrap(), v, 1e-8, "v");
        close(steam::h_pt(p, t).unwrap(), h * 1e3, 1e-8, "h");
        close(steam::s_pt(p, t).unwrap(), s * 1e3, 1e-8, "s");
    }
}

#[test]
fn region_2_table_15() {
    for (t, p, v, h, s) in [
        (300.0, 0.0035e6, 0.394913866e2, 0.254991145e4, 0.852238967e1),
        (700.0, 0.0035e6, 0.923015898e2, 0.333568375e4, 0.101749996e2),
        (700.0, 30e6, 0.542946619e-2, 0.263149474e4, 0.517540298e1),
    ] {
        close(steam::v_pt(p, t).unwrap(), v, 1e-8, "v");
        close(steam::h_pt(p, t).unwrap(), h * 1e3, 1e-8, "h");
        close(steam::s_pt(p, t).unwrap(), s * 1e3, 1e-8, "s");
    }
}

#[test]
fn region_3_table_33_at_its_pressures() {
    // Table 33 gives p and h at (rho, T); at that p and T the enthalpy must be the same. The
    // crate finds region 3's density from (p, T) by iteration, to about 5e-6 relative (near
    // the critical point a tiny error in density is a visible one in enthalpy).
    for (t, rho, p, h) in [
        (650.0, 500.0, 0.255837018e2, 0.186343019e4),
        (650.0, 200.0, 0.222930643e2, 0.237512401e4),
        (750.0, 500.0, 0.783095639e2, 0.225868845e4),
    ] {
        close(steam::h_pt(p * 1e6, t).unwrap(), h * 1e3, 3e-6, "h");
        close(1.0 / steam::v_pt(p * 1e6, t).unwrap(), rho, 1e-5, "rho");
    }
}

#[test]
fn saturation_tables_35_and_36() {
    for (t, p) in [
        (300.0, 0.353658941e-2),
        (500.0, 0.263889776e1),
        (600.0, 0.123443146e2),
    ] {
        close(steam::p_sat(t).unwrap(), p * 1e6, 1e-8, "p_sat");
    }
    for (p, t) in [
        (0.1, 0.372755919e3),
        (1.0, 0.453035632e3),
        (10.0, 0.584149488e3),
    ] {
        close(steam::t_sat(p * 1e6).unwrap(), t, 1e-8, "T_sat");
    }
}

#[test]
fn region_5_table_42() {
    for (t, p, h) in [
        (1500.0, 0.5e6, 0.521976855e4),
        (1500.0, 30e6, 0.516723514e4),
        (2000.0, 30e6, 0.657122604e4),
    ] {
        close(steam::h_pt(p, t).unwrap(), h * 1e3, 1e-8, "h");
    }
}

#[test]
fn temperature_from_enthalpy_tables_7_and_24_and_the_forward_equations() {
    // The backward equations, polished by the forward ones: the table's temperature to its
    // stated accuracy, and the forward enthalpy at the result to 1e-9.
    for (p, h, t) in [
        (3e6, 500.0, 0.391798509e3),
        (80e6, 500.0, 0.378108626e3),
        (80e6, 1500.0, 0.611041229e3),
        (0.001e6, 3000.0, 0.534433241e3),
        (3e6, 3000.0, 0.575373370e3),
        (3e6, 4000.0, 0.101077577e4),
    ] {
        let got = steam::t_ph(p, h * 1e3).unwrap();
        assert!(
            (got - t).abs() < 0.03,
            "T({p} Pa, {h} kJ/kg): {got} against {t}"
        );
        close(steam::h_pt(p, got).unwrap(), h * 1e3, 1e-9, "h at T(p, h)");
    }
    // Wet steam: the saturation temperature.
    let p = 1e6;
    let h = 0.5 * (steam::h_px(p, 0.0).unwrap() + steam::h_px(p, 1.0).unwrap());
    close(
        steam::t_ph(p, h).unwrap(),
        0.453035632e3,
        1e-8,
        "T of wet steam",
    );
}

#[test]
fn outside_if97_is_an_error() {
    assert!(steam::h_pt(1e6, 250.0).is_err());
    assert!(steam::h_pt(120e6, 500.0).is_err());
    assert!(steam::h_pt(60e6, 1500.0).is_err());
    assert!(steam::t_sat(30e6).is_err());
    assert!(steam::h_px(1e6, 1.5).is_err());
}

#[test]
fn temperature_from_enthalpy_just_off_the_saturation_line() {
    // Just superheated or just subcooled, where the forward equations of the other phase
    // answer a step that crosses the line: the temperature is on the right side and gives
    // the enthalpy back.
    for p in [0.1e6, 1.49547e6, 10e6] {
        let ts = steam::t_sat(p).unwrap();
        let hv = steam::h_px(p, 1.0).unwrap();
        let hl = steam::h_px(p, 0.0).unwrap();
        for (h, above) in [
            (hv + 1.0, true),
            (hv + 50.0, true),
            (hl - 1.0, false),
            (hl - 50.0, false),
        ] {
            let t = steam::t_ph(p, h).unwrap();
            assert!(
                if above { t > ts } else { t < ts },
                "{p} Pa, {h} J/kg: {t} K against {ts} K"
            );
            let back = steam::h_pt(p, t).unwrap();
            assert!((back - h).abs() < 1e-3, "{p} Pa: {back} against {h}");
        }
    }
}
