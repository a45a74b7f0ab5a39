//! `rideopt reproduce` through the real binary: it runs, writes `report.md`, `reproduce.json`,
//! `frequency_domain.json` and the paper's figures 5–13, and its numbers for the Thalys are the
//! reference values of SPEC.md §7 (seed experiment and default scenario), within SPEC's
//! tolerance.

use crate::util::{read_json, rideopt, stderr, tempdir};
use serde_json::Value;

/// SPEC.md §7's tolerance is 0.2 %; a value printed there with fewer digits than that can only
/// be held to half a unit of its last printed digit (e.g. θ_c peak "0.94 mrad": ±0.005 mrad).
fn spec_close(got: f64, want: f64, decimals: i32) -> bool {
    let tol = (0.002 * want.abs()).max(0.5 * 10f64.powi(-decimals));
    (got - want).abs() <= tol
}

fn record<'a>(records: &'a [Value], train: &str, input: &str) -> &'a Value {
    records
        .iter()
        .find(|r| r["train"] == train && r["input"] == input)
        .unwrap_or_else(|| panic!("no record for {train} {input}"))
}

#[test]
fn reproduce_writes_the_report_and_holds_the_seed_values_of_spec_section_7() {
    let dir = tempdir();
    let out = dir.path().join("seed-paper");
    let o = rideopt(&["reproduce", "--out", out.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(stdout.contains("## Table 4: paper vs this project"), "{stdout}");

    let report = std::fs::read_to_string(out.join("report.md")).unwrap();
    assert!(report.starts_with("# The seed paper's experiment, rerun"), "{report}");
    // The paper's Table 4 (sine, Thalys: acc rms 0.058, Wz 1.883) is quoted in the report.
    assert!(report.contains("| sine | French Thalys (PBKA) | 0.058 |"), "{report}");
    for (fig, name) in [
        (5, "step-body-displacement"),
        (6, "step-body-pitch"),
        (7, "step-body-acceleration"),
        (8, "sine-body-displacement"),
        (9, "sine-body-pitch"),
        (10, "sine-body-acceleration"),
        (11, "random-body-displacement"),
        (12, "random-body-pitch"),
        (13, "random-body-acceleration"),
    ] {
        let svg = std::fs::read_to_string(out.join(format!("fig{fig:02}-{name}.svg"))).unwrap();
        assert!(svg.contains("<svg") && svg.contains(&format!("Figure {fig}:")), "fig {fig}");
    }

    // SPEC.md §7, "Seed experiment, Thalys (§2.3)": (input, key, factor to SPEC's unit, value,
    // decimals as printed there).
    let records = read_json(&out.join("reproduce.json"));
    let records = records.as_array().expect("an array of records");
    assert_eq!(records.len(), 9, "three trains × three inputs");
    let spec: [(&str, &str, f64, f64, i32); 18] = [
        ("step", "zc_peak_m", 1e3, 9.02, 2),
        ("step", "thc_peak_rad", 1e3, 0.94, 2),
        ("step", "overshoot_m", 1e3, 4.02, 2),
        ("step", "overshoot_pct", 1.0, 80.3, 1),
        ("step", "settling_s", 1.0, 3.92, 2),
        ("step", "acc_peak", 1.0, 0.770, 3),
        ("step", "acc_rms", 1.0, 0.0707, 4),
        ("step", "wz_seed", 1.0, 1.997, 3),
        ("sine", "zc_peak_m", 1e3, 10.11, 2),
        ("sine", "thc_peak_rad", 1e3, 0.80, 2),
        ("sine", "acc_peak", 1.0, 0.567, 3),
        ("sine", "acc_rms", 1.0, 0.2262, 4),
        ("sine", "wz_seed", 1.0, 2.830, 3),
        ("random", "zc_peak_m", 1e3, 16.72, 2),
        ("random", "thc_peak_rad", 1e3, 1.48, 2),
        ("random", "acc_peak", 1.0, 2.537, 3),
        ("random", "acc_rms", 1.0, 0.6938, 4),
        ("random", "wz_seed", 1.0, 3.961, 3),
    ];
    for (input, key, factor, want, decimals) in spec {
        let got = record(records, "thalys", input)[key].as_f64().unwrap_or_else(|| panic!("{input} {key}")) * factor;
        assert!(spec_close(got, want, decimals), "thalys {input} {key}: {got} vs SPEC §7 {want}");
    }
    // Step metrics belong to the step run only.
    assert!(record(records, "thalys", "sine")["overshoot_m"].is_null());

    // SPEC.md §7's table (Thalys, default scenario: service speed, german-low, λ 1–150 m).
    let freq = read_json(&out.join("frequency_domain.json"));
    let thalys = freq["default_scenario"]
        .as_array()
        .unwrap()
        .iter()
        .find(|s| s["train"] == "thalys")
        .expect("thalys in the default scenario");
    assert_eq!(thalys["track"], "german-low");
    let table: [[f64; 6]; 3] = [
        [2.5573, 2.9442, 0.25813, 0.16139, 0.17162, 0.14770],
        [3.6373, 4.1269, 0.79554, 0.52224, 0.53276, 0.44340],
        [3.6749, 4.1971, 0.84155, 0.54044, 0.53772, 0.44893],
    ];
    for (p, row) in table.iter().enumerate() {
        let point = &thalys["evaluation"]["points"][p];
        for (name, want) in ["wz", "wz_seed", "a_rms", "aw_sperling", "aw_wk", "aw_wb"].iter().zip(row) {
            let got = point[name].as_f64().unwrap();
            assert!((got / want - 1.0).abs() <= 0.002, "point {p} {name}: {got} vs SPEC §7 {want}");
        }
    }
}
