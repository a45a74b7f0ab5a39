//! Integration tests of the time domain of the flexible car body (SPEC §9 with SPEC §2.3): a
//! sine track near the coupled bending frequency against the harmonic response of the 7-DOF
//! model (a 7×7 complex solve from `Vehicle::mck7`, independent of the stepper), the time-step
//! limit covering the bending mode, and the prepared runs and the time-domain objective on the
//! flexible model.

use nalgebra::{Complex, SMatrix, SVector};
use rideopt::comfort::time_domain::TimeIndexer;
use rideopt::config::Train;
use rideopt::evaluate::time::{time_evaluate, TimeInput, TimeScenario, TimeStatus};
use rideopt::excitation::inputs::{SeedSignal, WheelInput};
use rideopt::excitation::spectrum::{TrackSpectrum, WavelengthBand};
use rideopt::model::{BodyFlex, Vehicle};
use rideopt::response::discretise::dt_max;
use rideopt::response::runs::{run_in_s, seed_run, track_run, TrackRun};
use rideopt::response::step::{simulate, Start};
use std::f64::consts::PI;

type C = Complex<f64>;

/// Thalys with the SPEC §9 reference body: L = 25.5 m, f_b = 10 Hz, ζ_b = 0.02.
fn thalys_flex() -> Vehicle {
    let v = Train::builtin("thalys").unwrap().vehicle;
    v.with_flex(Some(BodyFlex { length_m: 25.5, bending_hz: 10.0, damping_ratio: 0.02 })).validated().unwrap()
}

fn rms(x: &[f64]) -> f64 {
    (x.iter().map(|v| v * v).sum::<f64>() / x.len() as f64).sqrt()
}

#[test]
fn sine_track_near_the_coupled_bending_frequency_matches_the_7x7_harmonic_response() {
    // SPEC §9: coupled damped bending ≈ 10.08 Hz for Thalys (L 25.5 m, f_b 10 Hz, ζ 0.02).
    // A sine track of wavelength λ at speed v (v/λ = 10.08 Hz) on all four wheelsets with their
    // delays τ_j = d_j / v (SPEC §2.1). Reference: the steady harmonic response of
    // M q̈ + C q̇ + K q = K_w z_w + C_w ż_w, i.e. D(ω) Q = R(ω) Z with D = K − ω²M + jωC,
    // R = K_w + jωC_w, Z_j = a e^{−jωτ_j} (z_j = Im(Z_j e^{jωt})), evaluated at the same sample
    // times as the run. Tolerance 1e-3 on the steady-state rms (the first-order hold of the
    // sampled sine changes its fundamental by ≈ (ωh)²/12 = 8e-5 at h = 0.5 ms).
    let v = thalys_flex();
    let f = 10.08;
    let speed = 300.0 / 3.6;
    let lambda = speed / f;
    let omega = 2.0 * PI * f;
    let a = 0.003;
    let delays = v.wheelset_lags().map(|d| d / speed);
    assert!((lambda - 8.2672).abs() < 1e-3);
    let (m, k, c, kw, cw) = v.mck7().unwrap();
    let to_c = |x: &SMatrix<f64, 7, 7>| x.map(|e| C::new(e, 0.0));
    let d = to_c(&k) - to_c(&m) * C::new(omega * omega, 0.0) + to_c(&c) * C::new(0.0, omega);
    let r = kw.map(|e| C::new(e, 0.0)) + cw.map(|e| C::new(0.0, omega * e));
    let z = SVector::<C, 4>::from(delays.map(|t| C::from_polar(a, -omega * t)));
    let q = d.lu().solve(&(r * z)).expect("D(ω) is regular for a damped model");
    let (lc, phi_c) = (v.l_c, v.bending_phi(v.l_c));
    let acc_c = -(q[0] + q[6]) * (omega * omega); // φ(0) = 1
    let stroke_f = q[2] - q[0] - q[1] * lc - q[6] * phi_c;
    let stroke_r = q[4] - q[0] + q[1] * lc - q[6] * phi_c;

    let dt = 5e-4;
    let (n_run, n_eval) = (40_000, 20_000); // 20 s run-in (≫ 5 slowest decay times), 10 s window
    assert!(run_in_s(&v) < 20.0);
    let input = WheelInput::Sine { amplitude_m: [a; 4], freq_hz: f, delay_s: delays };
    let h = simulate(&v, &input, dt, n_run + n_eval, Start::Equilibrium).unwrap();
    let reference = |y: C| -> f64 {
        let s: Vec<f64> =
            (n_run..=n_run + n_eval).map(|kk| (y * C::from_polar(1.0, omega * kk as f64 * dt)).im).collect();
        rms(&s)
    };
    for (name, col, y) in [
        ("centre acceleration", &h.acc[0], acc_c),
        ("front secondary stroke", &h.secondary_stroke[0], stroke_f),
        ("rear secondary stroke", &h.secondary_stroke[1], stroke_r),
    ] {
        let got = rms(&col[n_run..]);
        let want = reference(y);
        assert!((got / want - 1.0).abs() < 1e-3, "{name}: {got} vs harmonic {want}");
    }
    // The time-domain comfort indices at the centre weight the centre's own signal: for one
    // harmonic the weighted rms is |W(f)| times the rms (B_v of SPEC §3.1, Wb of §3.2). On a
    // flexible body the centre is not the mean of front and rear (φ(0) = 1, φ(±l_c) = φ_c), so
    // weighting that mean would give a value far off. Tolerance 2e-3 (filter discretisation at
    // dt = 0.5 ms, start-up of the filters inside the 20 s run-in).
    let mut hw = h.clone();
    hw.eval_start = n_run;
    let ix = TimeIndexer::new(dt).unwrap().indices(&hw).unwrap();
    let centre_rms = rms(&h.acc[0][n_run..]);
    let c = &ix.points[0];
    let bv = rideopt::comfort::sperling::bv(f);
    let wb = rideopt::comfort::iso::Weighting::Wb.magnitude(f);
    assert!((c.aw_sperling / (bv * centre_rms) - 1.0).abs() < 2e-3, "B_v: {} vs {}", c.aw_sperling, bv * centre_rms);
    assert!((c.aw_wb / (wb * centre_rms) - 1.0).abs() < 2e-3, "Wb: {} vs {}", c.aw_wb, wb * centre_rms);
    // The bending matters here: the rigid body's centre acceleration at this frequency is
    // far smaller (the coupled resonance is sharp), so this test would fail if q_b were lost.
    let rigid = simulate(&v.with_flex(None), &input, dt, n_run + n_eval, Start::Equilibrium).unwrap();
    assert!(rms(&rigid.acc[0][n_run..]) < 0.5 * rms(&h.acc[0][n_run..]));
}

#[test]
fn dt_max_covers_the_bending_mode_and_refuses_a_step_the_rigid_body_allows() {
    // SPEC §9 "Numerics" with SPEC §2.3: dt_max = 1/(20 · max|λ|/2π). A stiff body (f_b = 25 Hz)
    // puts the largest |λ| near the coupled bending frequency (> f_b: the secondary springs add
    // stiffness), so dt_max < 1/(20 · 25 Hz) = 2 ms, while the rigid Thalys allows 2.5 ms
    // (largest rigid mode 9.11 Hz, SPEC §9 undamped list: dt_max ≈ 5.5 ms).
    let rigid = Train::builtin("thalys").unwrap().vehicle;
    let v = rigid.with_flex(Some(BodyFlex { length_m: 25.5, bending_hz: 25.0, damping_ratio: 0.02 }));
    assert!(dt_max(&v, None) < 2e-3, "{}", dt_max(&v, None));
    assert!(dt_max(&rigid, None) > 2.5e-3);
    assert!(TimeScenario::prepare(&rigid, TimeInput::Sine, 20.0, 2.5e-3, 0).is_ok());
    let e = TimeScenario::prepare(&v, TimeInput::Sine, 20.0, 2.5e-3, 0).unwrap_err().to_string();
    assert!(e.contains("dt_max"), "{e}");
    assert!(seed_run(&v, SeedSignal::Sine, 2.5e-3, 20.0).is_err());
}

#[test]
fn the_time_domain_objective_and_the_runs_use_the_flexible_model() {
    // The objective (TimeScenario/time_evaluate) must be the same path as a direct run and its
    // indices on the flexible model (bit for bit, SPEC §2.3 determinism); seed and track runs
    // carry the bending columns.
    let v = thalys_flex();
    let ts = TimeScenario::prepare(&v, TimeInput::Random, 20.0, 1e-3, 4).unwrap();
    let e = time_evaluate(&v.suspension, &ts);
    assert_eq!(e.status, TimeStatus::Ok);
    let h = seed_run(&v, SeedSignal::Random { seed: 4 }, 1e-3, 20.0).unwrap();
    assert!(h.is_flexible() && h.extra_columns().len() == 3 && h.len() == 20_001);
    let t = TimeIndexer::new(1e-3).unwrap().objective_indices(&h).unwrap();
    for p in 0..3 {
        assert_eq!(e.wz[p].to_bits(), t.points[p].wz.to_bits());
        assert_eq!(e.a_rms[p].to_bits(), t.points[p].a_rms.to_bits());
    }
    assert_eq!(e.secondary_stroke_sigma.map(f64::to_bits), t.secondary_stroke_sigma.map(f64::to_bits));
    // The rigid body gives other figures on the same input (the bending is in the objective).
    let er = time_evaluate(
        &v.suspension,
        &TimeScenario::prepare(&v.with_flex(None), TimeInput::Random, 20.0, 1e-3, 4).unwrap(),
    );
    assert!((e.a_rms[0] / er.a_rms[0] - 1.0).abs() > 1e-3, "{} vs {}", e.a_rms[0], er.a_rms[0]);

    let t = Train::builtin("thalys").unwrap();
    let run = TrackRun {
        speed: t.service_speed,
        spectrum: TrackSpectrum::named("german-low").unwrap(),
        band: WavelengthBand::new(1.0, 150.0).unwrap(),
        dt: 1e-3,
        duration: 5.0,
        seed: 1,
        bins: 4096,
    };
    let h = track_run(&v, &run).unwrap();
    assert!(h.is_flexible() && h.eval_start > 0 && h.qb.len() == h.len());
    // Static equilibrium start: the body does not bend (pivot forces cancel) and has no
    // acceleration at t = 0 (no C_w term in the body rows): closed forms.
    assert!(h.qb[0].abs() < 1e-12 && h.acc[0][0].abs() < 1e-9 && h.acc_ends[0][0].abs() < 1e-9);
    let ts = TimeScenario::prepare(
        &v,
        TimeInput::Track { speed: run.speed, spectrum: run.spectrum.clone(), band: run.band, bins: 4096 },
        5.0,
        1e-3,
        1,
    )
    .unwrap();
    let e = time_evaluate(&v.suspension, &ts);
    assert!(e.is_finite() && e.run_in_sufficient);
}

#[test]
fn simulate_reports_the_body_ends_of_a_flexible_body() {
    // SPEC §9 "Outputs": with a length, reports add the body ends ±L/2 (front_end, rear_end);
    // history.csv held their accelerations but indices.json and the summary had no index for
    // them. Their unweighted rms and peak follow from the history's own columns; their W_z
    // agrees with the frequency domain's (analyze) within the scatter of a 60 s record (5 %;
    // the front and rear points are 9 % below the ends, so a wrong signal is caught).
    let d = crate::util::tempdir();
    let args = ["simulate", "--train", "thalys", "--input", "track", "--duration", "60", "--bending-hz", "10"];
    let mut a = args.to_vec();
    a.extend(["--out", "s"]);
    let o = crate::util::run(&a, d.path());
    assert_eq!(o.status.code(), Some(0), "{}", crate::util::stderr(&o));
    let ix = crate::util::read_json(&d.path().join("s").join("indices.json"))["indices"].clone();
    let csv = String::from_utf8(crate::util::read(&d.path().join("s").join("history.csv"))).unwrap();
    let mut lines = csv.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let rows: Vec<Vec<f64>> = lines.map(|l| l.split(',').map(|x| x.parse().unwrap()).collect()).collect();
    let column = |name: &str| {
        let k = header.iter().position(|h| *h == name).unwrap_or_else(|| panic!("{name} in {header:?}"));
        rows.iter().map(|r| r[k]).collect::<Vec<f64>>()
    };
    let f = crate::util::rideopt(&["analyze", "--train", "thalys", "--bending-hz", "10", "--json"]);
    crate::util::ok(&f);
    let freq: serde_json::Value = serde_json::from_slice(&f.stdout).unwrap();
    for (i, (name, x)) in [("front_end", 12.75), ("rear_end", -12.75)].iter().enumerate() {
        let e = &ix["ends"][i];
        assert_eq!(e["x_m"].as_f64(), Some(*x), "{e}");
        let acc = column(&format!("acc_{name}_m_s2"));
        let a_rms = e["a_rms"].as_f64().unwrap();
        assert!(crate::util::rel(a_rms, rms(&acc)) < 1e-12, "{name}: {a_rms} vs {}", rms(&acc));
        let peak = acc.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        assert_eq!(e["acc_peak"].as_f64(), Some(peak), "{name}");
        assert!(crate::util::rel(e["wz_seed"].as_f64().unwrap(), 4.42 * a_rms.powf(0.3)) < 1e-12);
        let wz_f = freq["points"][name]["wz"].as_f64().unwrap();
        let wz_t = e["wz"].as_f64().unwrap();
        assert!(crate::util::rel(wz_t, wz_f) < 0.05, "{name}: time {wz_t} frequency {wz_f}");
    }
    // A rigid body has no ends.
    let d = crate::util::tempdir();
    let o = crate::util::run(
        &["simulate", "--train", "thalys", "--input", "track", "--duration", "6", "--out", "s"],
        d.path(),
    );
    assert_eq!(o.status.code(), Some(0), "{}", crate::util::stderr(&o));
    let ix = crate::util::read_json(&d.path().join("s").join("indices.json"))["indices"].clone();
    assert!(ix.get("ends").is_none(), "{ix}");
}
