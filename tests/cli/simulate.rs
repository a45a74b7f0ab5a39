//! `rideopt simulate --input profile=FILE` through the real binary on a measured profile the
//! test writes itself: a single harmonic of wavelength λ at speed v is a sine input of
//! f = v/λ on every wheelset, delayed by d_j/v, so after the run-in the body accelerations are
//! the harmonic response of the M-C-K model (`response::freq::harmonic_response`).

use crate::util::{read_json, rel, rideopt, stderr, tempdir, write_file};
use num_complex::Complex64;
use rideopt::config::Train;
use rideopt::response::freq::harmonic_response;
use serde_json::Value;
use std::f64::consts::PI;
use std::fmt::Write as _;

/// Every number in a JSON value.
fn numbers(v: &Value, out: &mut Vec<f64>) {
    match v {
        Value::Number(n) => out.push(n.as_f64().unwrap()),
        Value::Array(a) => a.iter().for_each(|x| numbers(x, out)),
        Value::Object(m) => m.values().for_each(|x| numbers(x, out)),
        _ => {}
    }
}

#[test]
fn measured_single_harmonic_profile_gives_the_frequency_domain_rms() {
    // Thalys at 108 km/h = 30 m/s over z(x) = A sin(2πx/λ), λ = 30 m: f = v/λ = 1 Hz. The
    // profile is sampled every 0.1 m and read linearly between points, which lowers the
    // fundamental by 1 − sinc²(πΔ/λ) ≈ 4e-5; 20 s are whole periods, and the transient has
    // decayed after the run-in (≥ 10 s, body bounce decay time ≈ 1 s). Tolerance 1e-3.
    let (amp, lambda, speed_kmh, duration) = (0.005, 30.0, 108.0, 20.0);
    let dir = tempdir();
    let mut csv = String::from("distance_m,elevation_m\n");
    for i in 0..=30_000 {
        let x = i as f64 * 0.1;
        let _ = writeln!(csv, "{x},{}", amp * (2.0 * PI * x / lambda).sin());
    }
    let profile = write_file(dir.path(), "sine.csv", &csv);
    let out = dir.path().join("run");
    let o = rideopt(&[
        "simulate",
        "--train",
        "thalys",
        "--input",
        &format!("profile={}", profile.display()),
        "--speed-kmh",
        &speed_kmh.to_string(),
        "--duration",
        &duration.to_string(),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let j = read_json(&out.join("indices.json"));
    assert_eq!(j["start"], "static equilibrium");
    assert!(j["run_in_s"].as_f64().unwrap() >= 10.0, "{}", j["run_in_s"]);
    let mut all = Vec::new();
    numbers(&j["indices"], &mut all);
    assert!(!all.is_empty() && all.iter().all(|x| x.is_finite()), "{}", j["indices"]);

    let v = Train::builtin("thalys").unwrap().vehicle;
    let (speed, f) = (speed_kmh / 3.6, speed_kmh / 3.6 / lambda);
    // Wheelset j is d_j behind wheelset 1: z_j(t) = A sin(ω(t − d_j/v) + φ), the common
    // phase φ does not change an rms.
    let inputs =
        v.wheelset_lags().map(|d| Complex64::new(0.0, -amp) * Complex64::from_polar(1.0, -2.0 * PI * f * d / speed));
    let r = harmonic_response(&v, f, inputs);
    for (p, name) in ["centre", "front", "rear"].iter().enumerate() {
        let want = r.accel[p].norm() / 2f64.sqrt();
        let got = j["indices"]["points"][p]["a_rms"].as_f64().unwrap();
        assert!(rel(got, want) < 1e-3, "{name}: a_rms {got} vs harmonic {want}");
    }
}
