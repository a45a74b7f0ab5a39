//! The reports of the flexible car body (SPEC §9 "Outputs", issue 9): the `body_flex` object of
//! `analyze` and of the optimisation summary (against SPEC §9's reference values), the body-end
//! points, the car body in the scenario lines; and that a rigid body's reports say so (through
//! the real binary).

use crate::util::{rideopt, stderr};
use rideopt::config::Train;
use rideopt::evaluate::{evaluate, Scenario, ScenarioSpec};
use rideopt::model::BodyFlex;
use rideopt::optimize::*;
use rideopt::report::analysis::{analysis_json, analysis_text};
use rideopt::report::optimize::{summary_json, summary_text, Run};
use serde_json::Value;

/// SPEC §9 reference case: Thalys, L 25.5 m, f_b 10 Hz, ζ_b 0.02.
fn thalys_flex() -> Train {
    let mut t = Train::builtin("thalys").unwrap();
    t.vehicle = t.vehicle.with_flex(Some(BodyFlex { length_m: 25.5, bending_hz: 10.0, damping_ratio: 0.02 }));
    t
}

fn rel(v: &Value, want: f64) -> f64 {
    let g = v.as_f64().unwrap_or_else(|| panic!("not a number: {v}"));
    (g / want - 1.0).abs()
}

/// SPEC §9 (tolerance 0.2 %): EI 3.4944e9 N m², φ_c −0.63528, damped bending entry 10.0765 Hz
/// with ζ 0.0397; L, f_b, ζ_b as given.
fn check_body_flex(b: &Value) {
    assert_eq!(b["length_m"].as_f64(), Some(25.5), "{b}");
    assert_eq!(b["bending_hz"].as_f64(), Some(10.0));
    assert_eq!(b["damping_ratio"].as_f64(), Some(0.02));
    assert!(rel(&b["ei_nm2"], 3.4944e9) < 2e-3, "{b}");
    assert!(rel(&b["phi_pivot"], -0.63528) < 1e-5, "{b}");
    assert!(rel(&b["modal_mass_kg"], 0.676685 * 26721.0) < 1e-5, "{b}");
    assert!(rel(&b["coupled_freq_hz"], 10.0765) < 2e-3, "{b}");
    assert!(rel(&b["coupled_damping_ratio"], 0.0397) < 2e-3, "{b}");
}

#[test]
fn analyze_of_a_flexible_body_reports_its_bending_data() {
    let t = thalys_flex();
    let sc = Scenario::prepare(&t.vehicle, &ScenarioSpec::default_at(t.service_speed)).unwrap();
    let design = t.baseline();
    let e = evaluate(&design, &sc);
    let m = rideopt::model::modal::modes(&t.vehicle);
    let j = analysis_json(&t, &sc, &design, &e, &m);
    check_body_flex(&j["body_flex"]);
    assert_eq!(j["modes"]["undamped"].as_array().unwrap().len(), 7);
    // A flexible body's evaluation holds its ends, listed at x = ±L/2 beside the three points.
    assert!(e.ends.is_some());
    let pts = j["points"].as_object().unwrap();
    assert_eq!(pts.len(), 5);
    assert_eq!(pts["front_end"]["x_m"].as_f64(), Some(12.75));
    assert_eq!(pts["rear_end"]["x_m"].as_f64(), Some(-12.75));
    let text = analysis_text(&t, &sc, &design, &e, &m);
    let scenario = text.lines().find(|l| l.starts_with("Scenario:")).unwrap();
    assert!(
        scenario.contains("flexible body: f_b 10 Hz (coupled 10.08 Hz, zeta 0.040), zeta_b 0.02, L 25.5 m"),
        "{scenario}"
    );
    assert!(text.contains("body bending"));
}

#[test]
fn optimisation_summary_of_a_flexible_body_reports_its_bending_data() {
    let t = thalys_flex();
    let space = DesignSpace::relative(t.baseline(), vec![Var::C2z], 0.5, 2.0).unwrap();
    let (blo, bhi) = space.box_factors();
    let spec = ScenarioSpec { box_lo: blo, box_hi: bhi, ..ScenarioSpec::default_at(t.service_speed) };
    let sc = Scenario::prepare(&t.vehicle, &spec).unwrap();
    let p = Problem::new(space, Objective::Wz, Point::Centre, vec![sc], Aggregate::Max).unwrap();
    let opts = OptimizeOptions { starts: 1, ..OptimizeOptions::default() };
    let r = optimize(&p, &opts, &|_, _| {});
    let run = Run { train: &t, problem: &p, result: &r, options: &opts };
    let j = summary_json(&run);
    // The baseline's coupled mode is SPEC §9's; every body_flex object has the same 8 keys.
    check_body_flex(&j["baseline"]["body_flex"]);
    for b in [&j["body_flex"], &j["optimum"]["body_flex"]] {
        assert_eq!(b.as_object().unwrap().len(), 8, "{b}");
        assert_eq!(b["bending_hz"].as_f64(), Some(10.0));
    }
    let text = summary_text(&run);
    assert!(text.lines().any(|l| l.starts_with("Scenario:") && l.contains("flexible body: f_b 10 Hz")), "{text}");
}

#[test]
fn a_rigid_body_says_so_in_the_binary_reports() {
    let o = rideopt(&["analyze", "--train", "thalys", "--json"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: Value = serde_json::from_slice(&o.stdout).unwrap();
    assert!(v["body_flex"].is_null(), "{}", v["body_flex"]);
    let pts = v["points"].as_object().unwrap();
    assert_eq!(pts.keys().collect::<Vec<_>>(), ["centre", "front", "rear"]);
    assert!(v["modes"].get("coupled_bending").is_none());
    assert!(v["limitations"].as_str().unwrap().contains("Without [body_flex] the car body is rigid"));
    let o = rideopt(&["analyze", "--train", "thalys"]);
    let text = String::from_utf8_lossy(&o.stdout);
    let scenario = text.lines().find(|l| l.starts_with("Scenario:")).unwrap();
    assert!(scenario.ends_with(", rigid body, ideal dampers"), "{scenario}");
    assert!(text.contains("lower bound"));
}

#[test]
fn spec_section_9_reference_values_through_the_binary() {
    // SPEC §9 reference values (independent implementation, tolerance 0.2 %): Thalys, default
    // scenario, L 25.5 m (the default 2 l_c + 6.8 m), f_b 10 Hz, ζ_b 0.02 (the default).
    let o = crate::util::rideopt(&["analyze", "--train", "thalys", "--bending-hz", "10", "--json"]);
    let err = crate::util::ok(&o);
    assert!(err.contains("body length 25.5 m"), "{err}");
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let near = |got: &serde_json::Value, want: f64, what: &str| {
        let g = got.as_f64().unwrap_or_else(|| panic!("{what}: {got}"));
        assert!((g / want - 1.0).abs() < 2e-3, "{what}: {g} vs SPEC §9 {want}");
    };
    let p = &v["points"];
    near(&p["centre"]["wz"], 2.7150, "W_z centre");
    near(&p["front"]["wz"], 3.6330, "W_z front");
    near(&p["rear"]["wz"], 3.6706, "W_z rear");
    near(&p["centre"]["aw_wb"], 0.23056, "aw_wb centre");
    near(&v["secondary_stroke_rms_m"][0], 2.3161e-3, "secondary stroke front");
    near(&v["secondary_stroke_rms_m"][1], 2.5464e-3, "secondary stroke rear");
    let want_hz = [1.6680, 2.3515, 7.2190, 7.4435, 9.1108, 9.1108, 10.1990];
    let hz = v["modes"]["undamped_hz"].as_array().unwrap();
    assert_eq!(hz.len(), 7);
    for (g, w) in hz.iter().zip(want_hz) {
        near(g, w, "undamped frequency");
    }
    let bf = &v["body_flex"];
    near(&bf["coupled_freq_hz"], 10.0765, "coupled bending |λ|/2π");
    near(&bf["coupled_damping_ratio"], 0.0397, "coupled bending ζ");
    near(&bf["ei_nm2"], 3.4944e9, "EI");
    near(&bf["phi_pivot"], -0.63528, "φ_c");
    assert!(p["front_end"]["x_m"].as_f64() == Some(12.75) && p["rear_end"]["x_m"].as_f64() == Some(-12.75), "{p}");
}
