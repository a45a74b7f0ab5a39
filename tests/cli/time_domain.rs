//! Integration tests of the time domain (issue 5): the seed experiment against SPEC §7, the
//! solver against the frequency domain, a synthetic track against `evaluate`, determinism, and
//! the `simulate` / `reproduce` commands driven through the real binary (errors: exit code 2),
//! and the SIMD kernel variants against each other (`RIDEOPT_KERNEL`).

use crate::util::{read, rel, rideopt, run, tempdir, without_wall_time};
use num_complex::Complex64;
use rideopt::comfort::time_domain::{step_metrics, TimeIndexer};
use rideopt::config::Train;
use rideopt::evaluate::{evaluate, Scenario, ScenarioSpec};
use rideopt::excitation::inputs::{SeedSignal, WheelInput};
use rideopt::excitation::spectrum::{TrackSpectrum, WavelengthBand};
use rideopt::response::freq::harmonic_response;
use rideopt::response::history::History;
use rideopt::response::runs::{seed_run, track_run, TrackRun};
use rideopt::response::step::{simulate, Start};
use std::f64::consts::PI;
use std::process::Command;

#[test]
fn thalys_seed_experiment_matches_spec_section_7() {
    // SPEC §7 "Seed experiment, Thalys" (two independent implementations), tolerance 0.5 %.
    let v = Train::builtin("thalys").unwrap().vehicle;
    let ix = TimeIndexer::new(1e-3).unwrap();
    let cases: [(SeedSignal, [f64; 5]); 3] = [
        (SeedSignal::Step, [9.02e-3, 0.94e-3, 0.770, 0.0707, 1.997]),
        (SeedSignal::Sine, [10.11e-3, 0.80e-3, 0.567, 0.2262, 2.830]),
        (SeedSignal::Random { seed: 0 }, [16.72e-3, 1.48e-3, 2.537, 0.6938, 3.961]),
    ];
    for (signal, want) in cases {
        let h = seed_run(&v, signal, 1e-3, 20.0).unwrap();
        assert_eq!(h.len(), 20_001);
        let t = ix.indices(&h).unwrap();
        let c = &t.points[0];
        let got = [t.zc_peak_m, t.thc_peak_rad, c.acc_peak, c.a_rms, c.wz_seed];
        for (name, (g, w)) in ["zc_peak", "thc_peak", "acc_peak", "acc_rms", "wz_seed"].iter().zip(got.iter().zip(want))
        {
            assert!(rel(*g, w) < 0.005, "{}: {name} = {g} vs SPEC {w}", signal.name());
        }
        if signal == SeedSignal::Step {
            let m = step_metrics(&h.zc, h.dt, 0.005);
            assert!(rel(m.overshoot_m, 4.02e-3) < 0.005, "overshoot {}", m.overshoot_m);
            assert!(rel(m.overshoot_pct, 80.3) < 0.005, "overshoot % {}", m.overshoot_pct);
            assert!(rel(m.settling_s.unwrap(), 3.92) < 0.005, "settling {:?}", m.settling_s);
        }
    }
}

/// Complex amplitude `c` of `y = Re(c e^{jωt})` by a single-bin DFT over `len` samples from `k0`.
fn bin(y: &[f64], f: f64, dt: f64, k0: usize, len: usize) -> Complex64 {
    let mut acc = Complex64::new(0.0, 0.0);
    for (k, v) in y.iter().enumerate().skip(k0).take(len) {
        acc += v * Complex64::from_polar(1.0, -2.0 * PI * f * k as f64 * dt);
    }
    acc * (2.0 / len as f64)
}

#[test]
fn sine_track_matches_the_frequency_domain() {
    // Issue 5: a sine track at 1 Hz and 4 Hz on all four wheelsets with the delays at the
    // service speed, dt = 1 ms, single-bin DFT over whole periods after 30 s; every output to
    // 1e-4 (1 Hz) and 3e-4 (4 Hz) relative to the harmonic solution of the M-C-K model.
    let dt = 1e-3;
    for key in ["thalys", "ice3", "crh2"] {
        let train = Train::builtin(key).unwrap();
        let v = &train.vehicle;
        let delays = v.wheelset_lags().map(|d| d / train.service_speed);
        for (f, tol) in [(1.0, 1e-4), (4.0, 3e-4)] {
            let amp = 0.005;
            let input = WheelInput::Sine { amplitude_m: [amp; 4], freq_hz: f, delay_s: delays };
            let n = 40_000;
            let h = simulate(v, &input, dt, n, Start::Equilibrium).unwrap();
            // z_wj = amp sin(ω(t − τ_j)) = Re(−j amp e^{−jωτ_j} e^{jωt}).
            let inputs = delays.map(|tau| Complex64::new(0.0, -amp) * Complex64::from_polar(1.0, -2.0 * PI * f * tau));
            let r = harmonic_response(v, f, inputs);
            let k0 = 30_000;
            let len = (10.0 / dt) as usize; // 10 s = whole periods at 1 and 4 Hz
            let mut pairs: Vec<(&str, &[f64], Complex64)> = vec![("zc", &h.zc, r.q[0]), ("thc", &h.thc, r.q[1])];
            for p in 0..3 {
                pairs.push(("acc", &h.acc[p], r.accel[p]));
            }
            for i in 0..2 {
                pairs.push(("secondary", &h.secondary_stroke[i], r.secondary_stroke[i]));
            }
            for j in 0..4 {
                pairs.push(("primary", &h.primary_stroke[j], r.primary_stroke[j]));
                pairs.push(("force", &h.primary_force[j], r.primary_force[j]));
            }
            for (name, y, want) in pairs {
                let got = bin(y, f, dt, k0, len);
                let e = (got - want).norm() / want.norm();
                assert!(e < tol, "{key} {f} Hz {name}: {got} vs {want} (rel {e:.2e})");
            }
        }
    }
}

#[test]
fn synthetic_german_low_matches_the_frequency_domain_within_3_percent() {
    // Issue 5: ≥ 10 minutes of synthetic german-low: wz and the strokes' rms within 3 % of
    // the frequency domain (`evaluate`, default scenario at the service speed).
    let train = Train::builtin("thalys").unwrap();
    let v = &train.vehicle;
    let speed = train.service_speed;
    let band = WavelengthBand::new(1.0, 150.0).unwrap();
    let spectrum = TrackSpectrum::named("german-low").unwrap();
    let run = TrackRun { speed, spectrum: spectrum.clone(), band, dt: 1e-3, duration: 600.0, seed: 1, bins: 4096 };
    let h = track_run(v, &run).unwrap();
    let t = TimeIndexer::new(1e-3).unwrap().indices(&h).unwrap();
    let sc = Scenario::prepare(
        v,
        &ScenarioSpec { speed, spectrum, band, box_lo: 0.5, box_hi: 2.0, param_box: None, bending_hz_range: None },
    )
    .unwrap();
    let ev = evaluate(&v.suspension, &sc);
    for p in 0..3 {
        assert!(rel(t.points[p].wz, ev.points[p].wz) < 0.03, "point {p}: wz {} vs {}", t.points[p].wz, ev.points[p].wz);
    }
    for i in 0..2 {
        assert!(rel(t.secondary_stroke_sigma[i], ev.secondary_stroke_rms[i]) < 0.03, "secondary {i}");
    }
    for j in 0..4 {
        assert!(rel(t.primary_stroke_sigma[j], ev.primary_stroke_rms[j]) < 0.03, "primary {j}");
    }
}

#[test]
fn same_seed_gives_identical_files_in_separate_processes() {
    // STYLE.md habit 9: the same inputs give the same bytes. Two processes (so no state can be
    // shared between the runs), the seed random input and a synthetic track; another seed
    // gives another history.
    let dir = tempdir();
    let sim = |name: &str, extra: &[&str]| {
        let out = dir.path().join(name);
        let mut args = vec!["simulate", "--train", "crh2", "--out", out.to_str().unwrap()];
        args.extend_from_slice(extra);
        let o = rideopt(&args);
        assert_eq!(o.status.code(), Some(0), "{args:?}: {}", String::from_utf8_lossy(&o.stderr));
        (read(&out.join("history.csv")), read(&out.join("indices.json")))
    };
    let random = ["--input", "random", "--input-seed", "42", "--duration", "5"];
    let a = sim("a", &random);
    assert_eq!(a, sim("b", &random));
    assert_ne!(a.0, sim("c", &["--input", "random", "--input-seed", "43", "--duration", "5"]).0);
    let track = ["--input", "track", "--input-seed", "5", "--duration", "2", "--speed-kmh", "216"];
    assert_eq!(sim("x", &track), sim("y", &track));
}

#[test]
fn bad_input_gives_clear_errors_and_exit_code_2() {
    let dir = tempfile::tempdir().unwrap();
    let out = |name: &str| dir.path().join(name).display().to_string();
    let short = dir.path().join("short.csv");
    std::fs::write(&short, "distance_m,elevation_m\n0,0\n10,0.001\n100,0\n").unwrap();
    let unsorted = dir.path().join("unsorted.csv");
    std::fs::write(&unsorted, "0,0\n10,0.001\n5,0\n").unwrap();
    let cases: Vec<(Vec<String>, Vec<&str>)> = vec![
        (vec!["--input".into(), "step".into(), "--dt".into(), "0".into()], vec!["dt", "dt_max"]),
        (vec!["--input".into(), "step".into(), "--dt".into(), "-0.001".into()], vec!["dt", "dt_max"]),
        (vec!["--input".into(), "step".into(), "--dt".into(), "0.05".into()], vec!["dt_max"]),
        (vec!["--input".into(), "random".into(), "--dt".into(), "0.0015".into()], vec!["dt", "0.1"]),
        (vec!["--input".into(), "sine".into(), "--duration".into(), "0".into()], vec!["duration"]),
        (vec!["--input".into(), "sine".into(), "--duration".into(), "-3".into()], vec!["duration"]),
        (vec!["--input".into(), format!("profile={}", short.display())], vec!["shortfall", "m"]),
        (vec!["--input".into(), format!("profile={}", unsorted.display())], vec!["unsorted.csv", "line 3", "increase"]),
        (vec!["--input".into(), "profile=/nonexistent/track.csv".into()], vec!["/nonexistent/track.csv"]),
        (vec!["--input".into(), "bump".into()], vec!["bump"]),
        // The scenario flags are checked when the input does not use them (they were ignored).
        (vec!["--input".into(), "sine".into(), "--speed-kmh".into(), "nan".into()], vec!["--speed-kmh", "NaN"]),
        (vec!["--input".into(), "step".into(), "--track".into(), "/nonexistent.csv".into()], vec!["/nonexistent.csv"]),
        (vec!["--input".into(), "random".into(), "--wavelength-m".into(), "150,1".into()], vec!["--wavelength-m"]),
    ];
    for (i, (extra, needles)) in cases.iter().enumerate() {
        let o = out(&format!("run{i}"));
        let mut args: Vec<&str> = vec!["simulate", "--train", "thalys", "--out", &o];
        args.extend(extra.iter().map(String::as_str));
        let r = rideopt(&args);
        let err = String::from_utf8_lossy(&r.stderr);
        assert_eq!(r.status.code(), Some(2), "{args:?}: {err}");
        assert!(err.starts_with("error:"), "{err}");
        for n in needles {
            assert!(err.contains(n), "{args:?}: '{n}' not in {err}");
        }
    }
}

#[test]
fn a_window_shorter_than_two_seconds_is_said_to_be_no_comfort_value() {
    // One period of 0.5 Hz, the lowest frequency the weightings count: a 1 ms window gave W_z
    // 2.40 from two samples without a word.
    let dir = tempfile::tempdir().unwrap();
    let o = dir.path().join("s");
    let r =
        rideopt(&["simulate", "--train", "thalys", "--input", "sine", "--duration", "1", "--out", o.to_str().unwrap()]);
    let err = String::from_utf8_lossy(&r.stderr).to_string();
    assert!(r.status.success(), "{err}");
    let warning = "the evaluation window of 1 s is shorter than 2 s";
    assert!(err.contains(&format!("warning: {warning}")), "{err}");
    assert!(String::from_utf8_lossy(&r.stdout).contains(warning));
    let j: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(o.join("indices.json")).unwrap()).unwrap();
    assert!(j["notes"].as_array().unwrap().iter().any(|n| n.as_str().unwrap().starts_with(warning)), "{}", j["notes"]);
    let r = rideopt(&[
        "simulate",
        "--train",
        "thalys",
        "--input",
        "sine",
        "--duration",
        "2",
        "--out",
        dir.path().join("t").to_str().unwrap(),
    ]);
    assert!(r.status.success() && !String::from_utf8_lossy(&r.stderr).contains("evaluation window"));
}

#[test]
fn simulate_writes_history_indices_and_plots() {
    let dir = tempfile::tempdir().unwrap();
    let o = dir.path().join("sim");
    let r =
        rideopt(&["simulate", "--train", "ice3", "--input", "sine", "--duration", "6", "--out", o.to_str().unwrap()]);
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    let csv = std::fs::read_to_string(o.join("history.csv")).unwrap();
    let mut lines = csv.lines();
    let header = lines.next().unwrap();
    assert!(header.starts_with("t_s,zc_m,thc_rad,acc_centre_m_s2"), "{header}");
    assert_eq!(lines.count(), 6001);
    let j: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(o.join("indices.json")).unwrap()).unwrap();
    assert!(j["indices"]["points"][0]["wz"].as_f64().unwrap() > 0.0, "{j}");
    assert!(std::fs::read_to_string(o.join("acceleration.svg")).unwrap().contains("<svg"));
    let stdout = String::from_utf8_lossy(&r.stdout);
    assert!(stdout.contains("wz"), "{stdout}");
}

#[test]
fn time_objective_matches_the_seed_run() {
    // Issue 5: the optimiser's time-domain objective is deterministic (fixed seed; checked
    // across processes and thread counts below); on the seed sine it is the seed experiment itself, so the baseline Thalys matches SPEC §7
    // (wz_seed 2.830 at the centre, acc_rms 0.2262 m/s², to 0.5 %).
    use rideopt::evaluate::time::{time_evaluate, TimeInput, TimeScenario, TimeStatus};
    let v = Train::builtin("thalys").unwrap().vehicle;
    let ts = TimeScenario::prepare(&v, TimeInput::Sine, 20.0, 1e-3, 0).unwrap();
    let a = time_evaluate(&v.suspension, &ts);
    assert_eq!(a.status, TimeStatus::Ok);
    assert!(rel(a.wz_seed[0], 2.830) < 0.005, "wz_seed {}", a.wz_seed[0]);
    assert!(rel(a.a_rms[0], 0.2262) < 0.005, "a_rms {}", a.a_rms[0]);
    let h = seed_run(&v, SeedSignal::Sine, 1e-3, 20.0).unwrap();
    let t = TimeIndexer::new(1e-3).unwrap().indices(&h).unwrap();
    for p in 0..3 {
        assert_eq!(a.wz[p], t.points[p].wz);
        assert_eq!(a.aw_wk[p], t.points[p].aw_wk);
    }
    assert_eq!(a.primary_stroke_sigma, t.primary_stroke_sigma);
    assert!(ts.describe().starts_with("time domain"));
    // A softer secondary damper changes the objective; bad designs are statuses, not errors.
    let mut soft = v.suspension;
    soft.c2z *= 0.5;
    assert!(time_evaluate(&soft, &ts).wz[0] != a.wz[0]);
    soft.k1z = -1.0;
    let bad = time_evaluate(&soft, &ts);
    assert_eq!(bad.status, TimeStatus::InvalidDesign);
    assert!(!bad.is_finite());
    let mut stiff = v.suspension;
    stiff.k1z *= 1e4;
    assert!(matches!(time_evaluate(&stiff, &ts).status, TimeStatus::StepTooLarge { .. }));
    // Random input: the scenario's seed is the seed run's (the same bits as the simulate
    // path); another seed, another value.
    let r0 = TimeScenario::prepare(&v, TimeInput::Random, 10.0, 1e-3, 3).unwrap();
    let r1 = TimeScenario::prepare(&v, TimeInput::Random, 10.0, 1e-3, 4).unwrap();
    let h3 = seed_run(&v, SeedSignal::Random { seed: 3 }, 1e-3, 10.0).unwrap();
    let t3 = TimeIndexer::new(1e-3).unwrap().indices(&h3).unwrap();
    let e0 = time_evaluate(&v.suspension, &r0);
    for p in 0..3 {
        assert_eq!(e0.wz[p], t3.points[p].wz);
        assert_eq!(e0.wz_seed[p], t3.points[p].wz_seed);
    }
    assert!(e0.wz[0] != time_evaluate(&v.suspension, &r1).wz[0]);
    assert!(TimeScenario::prepare(&v, TimeInput::Random, 10.0, 1.5e-3, 3).is_err());
    assert!(TimeScenario::prepare(&v, TimeInput::Sine, 0.0, 1e-3, 3).is_err());
}

#[test]
fn time_objective_on_a_track_agrees_with_the_frequency_domain() {
    // Issue 5's 3 % agreement of wz on a synthetic german-low track, here through the
    // objective's path (fixed run-in, track synthesised once): 600 s, seed 1.
    use rideopt::evaluate::time::{time_evaluate, TimeInput, TimeScenario};
    let train = Train::builtin("thalys").unwrap();
    let v = &train.vehicle;
    let speed = train.service_speed;
    let band = WavelengthBand::new(1.0, 150.0).unwrap();
    let spectrum = TrackSpectrum::named("german-low").unwrap();
    let input = TimeInput::Track { speed, spectrum: spectrum.clone(), band, bins: 4096 };
    let ts = TimeScenario::prepare(v, input, 600.0, 1e-3, 1).unwrap();
    assert!(ts.run_in_s() >= 20.0);
    let e = time_evaluate(&v.suspension, &ts);
    assert!(e.run_in_sufficient && e.is_finite());
    let sc = Scenario::prepare(
        v,
        &ScenarioSpec { speed, spectrum, band, box_lo: 0.5, box_hi: 2.0, param_box: None, bending_hz_range: None },
    )
    .unwrap();
    let ev = evaluate(&v.suspension, &sc);
    for p in 0..3 {
        assert!(rel(e.wz[p], ev.points[p].wz) < 0.03, "point {p}: wz {} vs {}", e.wz[p], ev.points[p].wz);
    }
    for i in 0..2 {
        assert!(rel(e.secondary_stroke_sigma[i], ev.secondary_stroke_rms[i]) < 0.03, "secondary {i}");
    }
}

#[test]
fn time_domain_optimum_does_not_depend_on_the_thread_count() {
    // STYLE.md habit 9 for the time-domain objective (fixed run-in, track synthesised once):
    // `--jobs 1` and `--jobs 2`, each in its own process, give the same summary.
    let d = tempdir();
    let summary = |jobs: &str| {
        let out = format!("j{jobs}");
        let o = run(
            &[
                "optimize",
                "--train",
                "crh2",
                "--input",
                "track",
                "--duration",
                "10",
                "--input-seed",
                "2",
                "--vars",
                "c1z,c2z",
                "--starts",
                "3",
                "--jobs",
                jobs,
                "--json",
                "--quiet",
                "--out",
                &out,
            ],
            d.path(),
        );
        assert_eq!(o.status.code(), Some(0), "{}", String::from_utf8_lossy(&o.stderr));
        without_wall_time(serde_json::from_slice(&o.stdout).unwrap())
    };
    let one = summary("1");
    assert_eq!(one["domain"].as_str().map(|s| s.starts_with("time domain")), Some(true), "{}", one["domain"]);
    assert_eq!(one, summary("2"));
}

/// Same length and every column equal bit for bit.
fn same_bits(a: &History, b: &History) -> bool {
    a.len() == b.len()
        && a.columns()
            .iter()
            .zip(b.columns())
            .all(|(x, y)| x.len() == y.len() && x.iter().zip(y).all(|(p, q)| p.to_bits() == q.to_bits()))
}

#[test]
fn every_kernel_variant_gives_the_same_bits_in_evaluate_and_the_time_domain() {
    // The SIMD variants (response::simd) use the same operations in the same order (no FMA,
    // fixed lane sums), so every variant the CPU supports must reproduce the baseline variant
    // bit for bit: the frequency kernel (`evaluate`), the block stepper (`simulate`, a track
    // run) and the filter bank (the indices, `time_evaluate`).
    use rideopt::evaluate::time::{time_evaluate, TimeInput, TimeScenario};
    use rideopt::response::simd::{with_kernel, Kernel};
    let train = Train::builtin("ice3").unwrap();
    let v = &train.vehicle;
    let d = train.baseline().scaled([1.3, 0.7, 0.9, 1.6]);
    let sc = Scenario::prepare(v, &ScenarioSpec::default_at(train.service_speed)).unwrap();
    let ts = TimeScenario::prepare(v, TimeInput::Random, 20.0, 1e-3, 7).unwrap();
    let band = WavelengthBand::new(1.0, 150.0).unwrap();
    let spectrum = TrackSpectrum::named("german-low").unwrap();
    let run = TrackRun { speed: train.service_speed, spectrum, band, dt: 1e-3, duration: 6.0, seed: 2, bins: 4096 };
    let ix = TimeIndexer::new(1e-3).unwrap();
    let results = |k: Kernel| {
        with_kernel(k, || {
            let h = track_run(&v.with_suspension(d), &run).unwrap();
            let t = ix.indices(&h).unwrap();
            (format!("{:?}", evaluate(&d, &sc)), format!("{:?}", time_evaluate(&d, &ts)), format!("{t:?}"), h)
        })
    };
    let (ran, base) = results(Kernel::Baseline);
    assert_eq!(ran, Kernel::Baseline);
    let mut compared = 0;
    for k in Kernel::VARIANTS.into_iter().filter(|k| k.is_supported()) {
        let (ran, got) = results(k);
        assert_eq!(ran, k);
        assert_eq!((&got.0, &got.1, &got.2), (&base.0, &base.1, &base.2), "{k:?}");
        assert!(same_bits(&got.3, &base.3) && got.3.len() == base.3.len(), "{k:?}: track history");
        compared += 1;
    }
    assert!(compared >= 1);
    // RIDEOPT_KERNEL, when set, chooses the variant of the threads without an override.
    if let Some(k) = std::env::var("RIDEOPT_KERNEL").ok().and_then(|s| s.parse::<Kernel>().ok()) {
        assert_eq!(rideopt::response::simd::selected_kernel(), k.resolve());
    }
}

#[test]
fn rideopt_kernel_forces_a_variant_in_the_binary_and_refuses_unknown_names() {
    // Every supported variant gives the same bytes through the binary (history.csv holds every
    // value to 17 digits, analyze --json shortest round-trip floats); an unknown name is bad
    // input: exit code 2 and the allowed values.
    use rideopt::response::simd::Kernel;
    let dir = tempfile::tempdir().unwrap();
    let run = |kernel: &str, what: &str| {
        let o = dir.path().join(format!("{kernel}-{what}"));
        let args: Vec<&str> = match what {
            "simulate" => {
                vec![
                    "simulate",
                    "--train",
                    "crh2",
                    "--input",
                    "random",
                    "--duration",
                    "3",
                    "--out",
                    o.to_str().unwrap(),
                ]
            }
            _ => vec!["analyze", "--train", "thalys", "--json"],
        };
        let r = Command::new(env!("CARGO_BIN_EXE_rideopt")).args(&args).env("RIDEOPT_KERNEL", kernel).output().unwrap();
        assert!(r.status.success(), "{kernel}: {}", String::from_utf8_lossy(&r.stderr));
        match what {
            "simulate" => std::fs::read(o.join("history.csv")).unwrap(),
            _ => r.stdout,
        }
    };
    for what in ["simulate", "analyze"] {
        let base = run("baseline", what);
        for k in [Kernel::Avx2, Kernel::Avx512, Kernel::Auto].into_iter().filter(|k| k.is_supported()) {
            assert!(run(k.name(), what) == base, "{what}: {} differs from baseline", k.name());
        }
    }
    let r = Command::new(env!("CARGO_BIN_EXE_rideopt")).arg("trains").env("RIDEOPT_KERNEL", "sse4").output().unwrap();
    let err = String::from_utf8_lossy(&r.stderr);
    assert_eq!(r.status.code(), Some(2), "{err}");
    assert!(err.starts_with("error:") && err.contains("sse4") && err.contains("baseline, avx2, avx512"), "{err}");
}
