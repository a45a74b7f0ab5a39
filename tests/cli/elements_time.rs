//! Integration tests of the time domain with SPEC §10's suspension elements (damper end
//! stiffnesses k1s, k2s; air-spring reservoir k2r with orifice damping c2r): the stepped
//! first-order system with the branch states against the frequency domain (the complex element
//! stiffnesses of `harmonic_response`, a different formulation), the damper impulse at a jump,
//! the static equilibrium, the vanishing reservoir against the ideal paths, and every prepared
//! run and the time-domain objective with elements.

use num_complex::Complex64 as C;
use rideopt::config::Train;
use rideopt::evaluate::time::{time_evaluate, TimeInput, TimeScenario, TimeStatus};
use rideopt::excitation::inputs::{Profile, SeedSignal, WheelInput};
use rideopt::excitation::spectrum::{TrackSpectrum, WavelengthBand};
use rideopt::model::modal::modes;
use rideopt::model::{BodyFlex, ElementOptions, Vehicle};
use rideopt::response::discretise::dt_max;
use rideopt::response::freq::harmonic_response;
use rideopt::response::history::History;
use rideopt::response::runs::{profile_run, seed_run, track_run, TrackRun};
use rideopt::response::step::{simulate, Start};
use std::f64::consts::PI;

/// Every element present (stiff enough bushes that no warning is due for any train).
const ALL: ElementOptions = ElementOptions { k1s: Some(3e7), k2s: Some(5e6), k2r: Some(1.5e6), c2r: Some(60e3) };

fn vehicle(key: &str, elements: ElementOptions, flex: bool) -> Vehicle {
    let mut v = Train::builtin(key).unwrap().vehicle;
    v.elements = elements;
    if flex {
        v.flex = Some(BodyFlex { length_m: 2.0 * v.l_c + 6.8, bending_hz: 9.0, damping_ratio: 0.02 });
    }
    v.validated().unwrap()
}

/// Least-squares amplitude of `y ≈ α cos ωt + β sin ωt + γ` over `n` samples from `k0` that
/// span whole periods (the normal equations are then diagonal: α = 2/n Σ y cos, β = 2/n Σ y sin),
/// as the phasor `α − jβ` of `y = Re(Y e^{jωt})`.
fn phasor(y: &[f64], k0: usize, n: usize, omega: f64, dt: f64) -> C {
    let (mut a, mut b) = (0.0, 0.0);
    for (k, yk) in y.iter().enumerate().skip(k0).take(n) {
        let (s, c) = (omega * k as f64 * dt).sin_cos();
        a += yk * c;
        b += yk * s;
    }
    C::new(2.0 * a / n as f64, -2.0 * b / n as f64)
}

#[test]
fn sine_inputs_reach_the_frequency_domain_steady_state() {
    // Issue 10: the time domain matches the frequency domain for sines at 2, 8 and 12 Hz with
    // every element present, rigid and flexible body, all four compiled-in trains; also with
    // ideal dampers beside branches (their impulse term E z_w and the c_1z ż_w wheel load) on an
    // asymmetric vehicle and on a symmetric one.
    for t in Train::all_builtin() {
        for flex in [false, true] {
            steady_state_matches(&vehicle(&t.key, ALL, flex), &format!("{} flex={flex}", t.key));
        }
    }
    let reservoir = ElementOptions { k2s: Some(5e6), k2r: Some(1.5e6), c2r: Some(60e3), ..Default::default() };
    let mut v = vehicle("thalys", reservoir, true);
    v.factors.k1z[0] = 1.3;
    v.factors.c1z[3] = 0.6;
    v.factors.k2z[1] = 0.8;
    v.factors.c2z[0] = 1.4;
    steady_state_matches(&v.validated().unwrap(), "asymmetric thalys, ideal primary dampers");
    let primary = ElementOptions { k1s: Some(2e7), ..Default::default() };
    steady_state_matches(&vehicle("ice3", primary, false), "ice3, ideal secondary dampers");
}

/// The steady state of sine inputs against `harmonic_response` (see the test above). Input
/// z_j = a sin(ω(t − τ_j)) = Re(Z_j e^{jωt}), Z_j = −j a e^{−jωτ_j} (τ_j = d_j / 70 m/s), from
/// static equilibrium; after 15 slowest decay times (transient ≤ e^{-15} ≈ 3e-7) the amplitude
/// and phase are fitted over the next second (whole periods).
/// Tolerance from dt: the first-order hold of the sampled sine is exact for the piecewise-linear
/// input through the samples, whose spectrum is the sine's at ω with weight sinc²(ωh/2) and its
/// images at ω + kω_s (same phasors Z_j) with weights sin²(ωh/2)/(ωh/2 + kπ)²; the weights sum
/// to 1, those of the images to 1 − sinc²(ωh/2) ≈ (ωh)²/12. So each sampled output is off by at
/// most (ωh)²/12 · (|H(ω)| + max_k |H(ω + kω_s)|), the images far above every mode (ω_s ≥ 2π ·
/// 10 kHz), where |H| is its level at ω_s ± ω (e.g. the wheel load's k_1z + k_1s, the body
/// accelerations' → 0). Limit: 1.5 × that bound (+ 1e-6 of the group's largest amplitude for the
/// fit and the transient's remainder). h = 0.1 ms: (ωh)²/12 = 4.7e-6 at 12 Hz. (The Manchester
/// coach's soft primary dampers, c_1z = 8 kN s/m, put the bush relaxation at k_1s/c_1z ≈
/// 3750 rad/s: dt_max < 0.1 ms, so it runs at h = 0.05 ms.)
fn steady_state_matches(v: &Vehicle, what: &str) {
    let speed = 70.0;
    let a = 0.005;
    let flex = v.flex.is_some();
    let dt = if dt_max(v, None) >= 1e-4 { 1e-4 } else { 5e-5 };
    assert!(v.m_w.is_none(), "the time domain has no m_w term (SPEC §1)");
    let decay = -1.0 / modes(v).max_real_part();
    let k0 = (15.0 * decay / dt).ceil() as usize;
    let n = (1.0 / dt).round() as usize;
    let tau = v.wheelset_lags().map(|d| d / speed);
    for f in [2.0, 8.0, 12.0] {
        let omega = 2.0 * PI * f;
        let input = WheelInput::Sine { amplitude_m: [a; 4], freq_hz: f, delay_s: tau };
        let h = simulate(v, &input, dt, k0 + n, Start::Equilibrium).unwrap();
        let z = tau.map(|tj| C::new(0.0, -a) * C::from_polar(1.0, -omega * tj));
        let r = harmonic_response(v, f, z);
        // The first images: ω_s + ω with Z, and ω − ω_s (< 0) as the conjugate of the response
        // at ω_s − ω to conj(Z).
        let fs = 1.0 / dt;
        let (mut up, mut down) = (harmonic_response(v, fs + f, z), harmonic_response(v, fs - f, z.map(|x| x.conj())));
        // An ideal primary damper's force takes the analytic ż_w (SPEC §1), not the held input:
        // its images are not in the samples, so that term, jν c_1z Z_j, leaves the image level.
        if v.elements.k1s.is_none() {
            let c1 = v.element_values().c1;
            for j in 0..4 {
                up.primary_force[j] -= C::new(0.0, 2.0 * PI * (fs + f) * c1[j]) * z[j];
                down.primary_force[j] -= C::new(0.0, 2.0 * PI * (fs - f) * c1[j]) * z[j].conj();
            }
        }
        let outputs = |r: &rideopt::response::freq::Harmonic| {
            let mut g = vec![r.accel.to_vec(), r.secondary_stroke.to_vec(), r.primary_stroke.to_vec()];
            g.push(r.primary_force.to_vec());
            if flex {
                g.push(r.accel_ends.to_vec());
            }
            g
        };
        let mut cols: Vec<Vec<&Vec<f64>>> = vec![
            h.acc.iter().collect(),
            h.secondary_stroke.iter().collect(),
            h.primary_stroke.iter().collect(),
            h.primary_force.iter().collect(),
        ];
        if flex {
            cols.push(h.acc_ends.iter().collect());
        }
        let names = ["body acceleration", "secondary stroke", "primary stroke", "wheel load", "body-end acceleration"];
        let (want, up, down) = (outputs(&r), outputs(&up), outputs(&down));
        let hold = (omega * dt).powi(2) / 12.0;
        for (g, cols) in cols.iter().enumerate() {
            let scale = want[g].iter().map(|w| w.norm()).fold(0.0, f64::max);
            assert!(scale > 0.0);
            for (i, col) in cols.iter().enumerate() {
                let got = phasor(col, k0, n, omega, dt);
                let w = want[g][i];
                let image = up[g][i].norm().max(down[g][i].norm());
                let limit = 1.5 * hold * (w.norm() + image) + 1e-6 * scale;
                let err = (got - w).norm();
                assert!(err <= limit, "{what} {f} Hz {} {i}: {got} vs {w} ({err:e} > {limit:e})", names[g]);
            }
        }
    }
}

#[test]
fn a_jump_passes_an_impulse_only_through_an_ideal_damper() {
    // SPEC §2.3: a jump of the wheelset inputs gives the ideal dampers an impulse; the body
    // acceleration at 0⁺ is the secondary damper's c_2z times the bogie's velocity jump over
    // m_c (SPEC §2.3: Thalys 0.367 m/s²). A damper on bushes (SPEC §10) passes no impulse: its
    // force k_s (d − y) starts at 0 (d and y are continuous), so with k1s (no bogie velocity
    // jump) or k2s (no force from it) the body starts with zero acceleration; the reservoir
    // branch (force 0 at t = 0) leaves the 0.367 m/s² unchanged (closed forms).
    let step = |e: ElementOptions| seed_run(&vehicle("thalys", e, false), SeedSignal::Step, 2e-4, 1.0).unwrap();
    let ideal = step(ElementOptions::default());
    assert!((ideal.acc[0][0] - 0.367).abs() < 6e-4, "{}", ideal.acc[0][0]);
    for e in [
        ElementOptions { k1s: Some(3e7), ..Default::default() },
        ElementOptions { k2s: Some(5e6), ..Default::default() },
        ALL,
    ] {
        let h = step(e);
        assert!(h.acc[0][0].abs() < 1e-12, "{e:?}: {}", h.acc[0][0]);
        assert!(h.acc[0][1].abs() > 1e-6, "{e:?}: the body moves after the jump");
    }
    let reservoir = step(ElementOptions { k2r: Some(1.5e6), c2r: Some(60e3), ..Default::default() });
    assert!((reservoir.acc[0][0] - ideal.acc[0][0]).abs() < 1e-12 * ideal.acc[0][0].abs());
    // With bushes on the primary dampers the wheel load at 0⁺ is the springs' k_1z d + k_1s d
    // (d = h = 0.01 m on wheelset 1, the damper not yet moved: y = 0).
    let h = step(ElementOptions { k1s: Some(3e7), ..Default::default() });
    let k1z = Train::builtin("thalys").unwrap().vehicle.suspension.k1z;
    assert!((h.primary_force[0][0] / ((k1z + 3e7) * 0.01) - 1.0).abs() < 1e-12, "{}", h.primary_force[0][0]);
}

#[test]
fn every_simulate_input_runs_with_elements_and_settles_where_the_static_stiffnesses_say() {
    // Every input of `simulate` (seed step, sine, random; synthetic track; measured profile) on
    // the rigid and flexible model with all elements: finite histories of the expected length.
    // The step settles at the mean of the four inputs (SPEC §5; the relaxed branches carry no
    // static force, so the static solution is the ideal model's rigid lift h/2), and a track
    // run starts in static equilibrium (no body acceleration at t = 0: closed form).
    for flex in [false, true] {
        let v = vehicle("thalys", ALL, flex);
        let step = seed_run(&v, SeedSignal::Step, 1e-4, 30.0).unwrap();
        assert!((step.zc.last().unwrap() - 0.005).abs() < 1e-9, "{}", step.zc.last().unwrap());
        for signal in [SeedSignal::Sine, SeedSignal::Random { seed: 2 }] {
            let h = seed_run(&v, signal, 2e-4, 20.0).unwrap();
            assert_finite(&h, 100_001);
        }
        let t = Train::builtin("thalys").unwrap();
        let run = TrackRun {
            speed: t.service_speed,
            spectrum: TrackSpectrum::named("german-low").unwrap(),
            band: WavelengthBand::new(1.0, 150.0).unwrap(),
            dt: 2e-4,
            duration: 5.0,
            seed: 3,
            bins: 4096,
        };
        let h = track_run(&v, &run).unwrap();
        assert_finite(&h, h.eval_start + 25_001);
        for c in &h.acc {
            assert!(c[0].abs() < 1e-9, "flex={flex}: {}", c[0]);
        }
        let x: Vec<String> =
            (0..=4000).map(|i| format!("{},{}", 0.25 * i as f64, 0.004 * (0.05 * i as f64).sin())).collect();
        let profile = Profile::from_csv_str(&x.join("\n"), "test profile").unwrap();
        let h = profile_run(&v, &profile, 50.0, 1.0, 2e-4, 2.0).unwrap();
        assert_finite(&h, h.eval_start + 10_001);
    }
}

fn assert_finite(h: &History, len: usize) {
    assert_eq!(h.len(), len);
    for c in h.columns().iter().chain(&h.extra_columns()) {
        assert_eq!(c.len(), len);
        assert!(c.iter().all(|x| x.is_finite()));
    }
}

#[test]
fn a_vanishing_reservoir_is_the_ideal_model_on_its_own_paths() {
    // c2r → 0 or k2r → 0 removes the branch (SPEC §10): with k2r = 1e-3 N/m the branch force
    // is at most 1e-3 N/m × the stroke, 1e-9 of the air spring's k_2z. The stepped first-order
    // system with that branch state must then give the histories of the ideal model's own paths
    // (the block kernels, an independent implementation) for held (ZOH) and sampled (FOH)
    // inputs, the damper impulses included; limit 1e-7 of each column's largest value.
    for flex in [false, true] {
        let ideal = vehicle("ice3", ElementOptions::default(), flex);
        let faint = vehicle("ice3", ElementOptions { k2r: Some(1e-3), c2r: Some(60e3), ..Default::default() }, flex);
        let z: [Vec<f64>; 4] =
            [0.0, 0.4, 1.3, 2.1].map(|p| (0..=5000).map(|k| 0.004 * (0.013 * k as f64 + p).sin()).collect());
        for (input, start) in [
            (WheelInput::seed(SeedSignal::Step), Start::Rest),
            (WheelInput::seed(SeedSignal::Random { seed: 1 }), Start::Rest),
            (WheelInput::seed(SeedSignal::Sine), Start::Rest),
            (WheelInput::Sampled { z }, Start::Equilibrium),
        ] {
            let a = simulate(&ideal, &input, 1e-3, 5000, start).unwrap();
            let b = simulate(&faint, &input, 1e-3, 5000, start).unwrap();
            let cols =
                |h: &History| h.columns().into_iter().chain(h.extra_columns()).map(<[f64]>::to_vec).collect::<Vec<_>>();
            for (i, (ca, cb)) in cols(&a).iter().zip(cols(&b)).enumerate() {
                let scale = ca.iter().fold(0.0f64, |m, x| m.max(x.abs()));
                let diff = ca.iter().zip(&cb).fold(0.0f64, |m, (x, y)| m.max((x - y).abs()));
                assert!(diff <= 1e-7 * scale, "flex={flex} {input:?} column {i}: {diff:e} vs {scale:e}");
            }
        }
    }
}

#[test]
fn the_time_domain_objective_runs_with_elements() {
    // The objective (TimeScenario / time_evaluate) on a vehicle with elements is the direct run
    // (same bits) and differs from the ideal vehicle's; dt_max counts the branch roots: the
    // primary bushes' relaxation roots near k_1s/c_1z = 750 rad/s (Thalys, about 115 Hz:
    // dt_max ≈ 1/(20 · 115 Hz) = 0.43 ms) allow no 1 ms step.
    let v = vehicle(
        "thalys",
        ElementOptions { k2s: Some(5e6), k2r: Some(1.5e6), c2r: Some(60e3), ..Default::default() },
        false,
    );
    let ts = TimeScenario::prepare(&v, TimeInput::Random, 20.0, 1e-3, 4).unwrap();
    let e = time_evaluate(&v.suspension, &ts);
    assert_eq!(e.status, TimeStatus::Ok);
    let h = seed_run(&v, SeedSignal::Random { seed: 4 }, 1e-3, 20.0).unwrap();
    let t = rideopt::comfort::time_domain::TimeIndexer::new(1e-3).unwrap().objective_indices(&h).unwrap();
    for p in 0..3 {
        assert_eq!(e.wz[p].to_bits(), t.points[p].wz.to_bits());
    }
    let ideal = vehicle("thalys", ElementOptions::default(), false);
    let ei =
        time_evaluate(&ideal.suspension, &TimeScenario::prepare(&ideal, TimeInput::Random, 20.0, 1e-3, 4).unwrap());
    assert!((e.a_rms[0] / ei.a_rms[0] - 1.0).abs() > 1e-3, "{} vs {}", e.a_rms[0], ei.a_rms[0]);
    let stiff_primary = vehicle("thalys", ALL, false);
    let err = TimeScenario::prepare(&stiff_primary, TimeInput::Random, 20.0, 1e-3, 4).unwrap_err().to_string();
    assert!(err.contains("dt_max"), "{err}");
}
