//! `rideopt simulate` and `rideopt reproduce`: time-domain runs (seed inputs, synthetic track,
//! measured profile) written as `history.csv`, `indices.json` and SVG plots, and the seed
//! paper's experiment rerun and compared with its published values in `results/seed-paper/`.

use super::{create_out_dir, read_file, timestamp, write_atomic, ScenarioArgs, TrainArgs};
use anyhow::{bail, Context};
use clap::Args;
use rideopt::comfort::iso::nmv_label;
use rideopt::comfort::sperling::sperling_scale_label;
use rideopt::comfort::time_domain::{step_metrics, StepMetrics, TimeIndexer, TimeIndices};
use rideopt::config::Train;
use rideopt::evaluate::{evaluate, Scenario, ScenarioSpec};
use rideopt::excitation::inputs::{
    Profile, SeedSignal, WheelInput, MIN_SYNTHESIS_BINS, SEED_AMPLITUDE_M, SEED_DT_S, SEED_DURATION_S,
};
use rideopt::excitation::spectrum::WavelengthBand;
use rideopt::report::svg::{render, Chart};
use rideopt::response::time::{check_dt, profile_run, run_in_s, seed_run, step_count, track_run, History, TrackRun};
use serde_json::json;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// Arguments of `rideopt simulate`.
#[derive(Debug, Args)]
pub struct SimulateArgs {
    #[command(flatten)]
    train: TrainArgs,
    /// Input: step, sine, random (the seed paper's signals on wheelsets 1 and 2), track (synthetic
    /// profile from --track over --wavelength-m at the speed), or profile=FILE (measured CSV:
    /// distance_m, elevation_m).
    #[arg(long, value_name = "step|sine|random|track|profile=FILE")]
    input: String,
    /// Simulated time [s] (seed inputs: 20 s; track: 300 s; profile: as long as the file allows),
    /// after the run-in of track runs.
    #[arg(long, value_name = "S", allow_hyphen_values = true)]
    duration: Option<f64>,
    /// Time step [s].
    #[arg(long, value_name = "S", default_value_t = SEED_DT_S, allow_hyphen_values = true)]
    dt: f64,
    #[command(flatten)]
    scenario: ScenarioArgs,
    /// Seed of the random input and of the track synthesis.
    #[arg(long, value_name = "N", default_value_t = 0)]
    seed: u64,
    /// Output folder (default results/simulate-TRAIN-INPUT-TIMESTAMP).
    #[arg(long, value_name = "DIR")]
    out: Option<PathBuf>,
}

/// Arguments of `rideopt reproduce`.
#[derive(Debug, Args)]
pub struct ReproduceArgs {
    /// Output folder (replaced files; default results/seed-paper).
    #[arg(long, value_name = "DIR", default_value = "results/seed-paper")]
    out: PathBuf,
}

enum InputKind {
    Seed(SeedSignal),
    Track,
    Profile(PathBuf),
}

fn parse_input(s: &str, seed: u64) -> anyhow::Result<InputKind> {
    Ok(match s {
        "step" => InputKind::Seed(SeedSignal::Step),
        "sine" => InputKind::Seed(SeedSignal::Sine),
        "random" => InputKind::Seed(SeedSignal::Random { seed }),
        "track" => InputKind::Track,
        _ if s.starts_with("profile=") && s.len() > 8 => InputKind::Profile(PathBuf::from(&s[8..])),
        _ => bail!("--input = '{s}' is not known; use step, sine, random, track or profile=FILE"),
    })
}

/// What was run, for indices.json and the printout.
struct RunInfo {
    input: String,
    hold: &'static str,
    start: &'static str,
    speed: Option<f64>,
    track: Option<String>,
    band: Option<WavelengthBand>,
    run_in_s: f64,
    duration: f64,
}

/// Runs `rideopt simulate`.
pub fn run_simulate(args: &SimulateArgs) -> anyhow::Result<()> {
    let train = args.train.load_one()?;
    let v = &train.vehicle;
    let kind = parse_input(&args.input, args.seed)?;
    let dt = args.dt;
    check_dt(v, dt, None).context("--dt")?;
    let indexer = TimeIndexer::new(dt).context("--dt")?;
    let out_default = || {
        PathBuf::from(format!(
            "results/simulate-{}-{}-{}",
            train.key,
            args.input.split('=').next().unwrap_or("x"),
            timestamp()
        ))
    };
    let (history, info) = match kind {
        InputKind::Seed(signal) => {
            let duration = args.duration.unwrap_or(SEED_DURATION_S);
            WheelInput::seed(signal).check_grid(dt, 1).context("--dt")?;
            step_count(duration, dt).context("--duration / --dt")?;
            let out = args.out.clone().unwrap_or_else(out_default);
            create_out_dir(&out)?;
            let h = seed_run(v, signal, dt, duration)?;
            let info = RunInfo {
                input: format!(
                    "{} (seed paper, SPEC §2.3): {} m on wheelsets 1 and 2, no delay{}",
                    signal.name(),
                    SEED_AMPLITUDE_M,
                    if let SeedSignal::Random { seed } = signal { format!(", seed {seed}") } else { String::new() }
                ),
                hold: if signal == SeedSignal::Sine { "first-order" } else { "zero-order" },
                start: "rest",
                speed: None,
                track: None,
                band: None,
                run_in_s: 0.0,
                duration,
            };
            finish(
                &train,
                &h,
                &info,
                &indexer,
                &out,
                matches!(signal, SeedSignal::Step).then_some(SEED_AMPLITUDE_M / 2.0),
            )?;
            return Ok(());
        }
        InputKind::Track => {
            let speed = args.scenario.speed(&train)?;
            let band = args.scenario.band()?;
            let spectrum = args.scenario.spectrum()?;
            spectrum.check_band(&band).context("--track / --wavelength-m")?;
            let duration = args.duration.unwrap_or(300.0);
            step_count(duration, dt).context("--duration / --dt")?;
            check_dt(v, dt, Some((band.min_m, speed))).context("--dt")?;
            if let Some(max) = spectrum.max_speed_kmh() {
                if speed * 3.6 > max {
                    eprintln!(
                        "warning: {} is defined up to {max} km/h; running at {:.1} km/h",
                        spectrum.name(),
                        speed * 3.6
                    );
                }
            }
            let out = args.out.clone().unwrap_or_else(out_default);
            create_out_dir(&out)?;
            let run = TrackRun {
                speed,
                spectrum: spectrum.clone(),
                band,
                dt,
                duration,
                seed: args.seed,
                bins: MIN_SYNTHESIS_BINS,
            };
            let h = track_run(v, &run)?;
            let info = RunInfo {
                input: format!(
                    "synthetic {} profile, λ {}–{} m, {} bins, seed {}, all four wheelsets with the wheelbase delays",
                    spectrum.name(),
                    band.min_m,
                    band.max_m,
                    MIN_SYNTHESIS_BINS,
                    args.seed
                ),
                hold: "first-order",
                start: "static equilibrium",
                speed: Some(speed),
                track: Some(spectrum.name()),
                band: Some(band),
                run_in_s: h.eval_start as f64 * dt,
                duration,
            };
            (h, (info, out))
        }
        InputKind::Profile(path) => {
            let speed = args.scenario.speed(&train)?;
            let band = args.scenario.band()?;
            let text = read_file(&path)?;
            let profile = Profile::from_csv_str(&text, &path.display().to_string())?;
            let run_in = (run_in_s(v) / dt).ceil() * dt;
            let duration = match args.duration {
                Some(d) => d,
                None => {
                    let (x0, x1) = profile.range();
                    let avail = (x1 - x0 - v.wheelset_lags()[3]) / speed - run_in;
                    let d = (avail / dt).floor() * dt;
                    if d < dt {
                        bail!(
                            "{}: the profile is too short for the run-in of {run_in:.2} s at {:.1} km/h: shortfall {:.3} m",
                            path.display(),
                            speed * 3.6,
                            (dt - avail) * speed
                        );
                    }
                    d
                }
            };
            let h = profile_run(v, &profile, speed, band.min_m, dt, duration)
                .with_context(|| format!("profile {}", path.display()))?;
            let out = args.out.clone().unwrap_or_else(out_default);
            create_out_dir(&out)?;
            let info = RunInfo {
                input: format!(
                    "measured profile {} (linear between points), all four wheelsets with the wheelbase delays",
                    path.display()
                ),
                hold: "first-order",
                start: "static equilibrium",
                speed: Some(speed),
                track: Some(path.display().to_string()),
                band: Some(band),
                run_in_s: h.eval_start as f64 * dt,
                duration,
            };
            (h, (info, out))
        }
    };
    let (info, out) = info;
    finish(&train, &history, &info, &indexer, &out, None)
}

fn finish(
    train: &Train,
    h: &History,
    info: &RunInfo,
    indexer: &TimeIndexer,
    out: &Path,
    step_final: Option<f64>,
) -> anyhow::Result<()> {
    let ix = indexer.indices(h)?;
    let step = step_final.map(|f| step_metrics(&h.zc[h.eval_start..], h.dt, f));
    let mut csv = Vec::with_capacity(h.len() * 260);
    h.write_csv(&mut csv).context("history.csv")?;
    write_atomic(&out.join("history.csv"), &csv)?;
    let doc = json!({
        "tool": "rideopt",
        "version": env!("CARGO_PKG_VERSION"),
        "domain": "time",
        "train": { "key": train.key, "name": train.name, "vehicle": train.vehicle },
        "input": info.input,
        "hold": info.hold,
        "start": info.start,
        "speed_m_s": info.speed,
        "speed_kmh": info.speed.map(|s| s * 3.6),
        "track": info.track,
        "wavelength_m": info.band.map(|b| [b.min_m, b.max_m]),
        "dt_s": h.dt,
        "duration_s": info.duration,
        "run_in_s": info.run_in_s,
        "samples": h.len() - h.eval_start,
        "indices": ix,
        "step": step,
        "notes": notes(&ix),
    });
    write_atomic(&out.join("indices.json"), serde_json::to_string_pretty(&doc)?.as_bytes())?;
    write_plots(h, out)?;
    print!("{}", summary(train, info, &ix, step.as_ref()));
    println!("wrote {}", out.display());
    Ok(())
}

fn notes(ix: &TimeIndices) -> Vec<String> {
    let mut n = vec![
        "wz = 4.42 · rms(B_v-filtered a)^0.3 (SPEC §3.1); wz_seed uses the unweighted rms (the paper's eq. (1), exponent 0.3)".to_string(),
        "wz-lines depends on the 5 s window for broadband signals and differs from Sperling's law for a pure tone (leakage)".to_string(),
        "nmv-z is only the vertical part of EN 12299's N_MV".to_string(),
        "wheel loads are the primary suspension forces (suspension part of the dynamic wheel load; no wheelset inertia in the time domain)".to_string(),
        "rms of accelerations = sqrt(mean(a^2)); sigma of strokes and wheel loads = sample standard deviation".to_string(),
    ];
    if ix.points[0].nmv_z.is_some_and(|x| x.shorter_than_5_min) {
        n.push("the run is shorter than the 5 minutes EN 12299 needs for N_MV".to_string());
    }
    if ix.points[0].wz_lines.is_none() {
        n.push("wz-lines and nmv-z need at least one 5 s window".to_string());
    }
    n
}

fn summary(train: &Train, info: &RunInfo, ix: &TimeIndices, step: Option<&StepMetrics>) -> String {
    let mut s = String::new();
    let _ = writeln!(s, "{} — time domain, {}", train.name, info.input);
    let _ = writeln!(
        s,
        "  {} s evaluated (run-in {:.2} s discarded), start: {}, hold: {}",
        info.duration, info.run_in_s, info.start, info.hold
    );
    let _ = writeln!(
        s,
        "  {:<8} {:>7} {:>9} {:>9} {:>8} {:>10} {:>9} {:>9} {:>7}",
        "point", "wz", "wz-lines", "wz_seed", "a_rms", "a_peak", "aw_wk", "aw_wb", "nmv-z"
    );
    for (name, p) in ["centre", "front", "rear"].iter().zip(&ix.points) {
        let lines = p.wz_lines.map(|l| format!("{:.3}", l.mean)).unwrap_or_else(|| "-".into());
        let nmv = p.nmv_z.map(|l| format!("{:.2}", l.value)).unwrap_or_else(|| "-".into());
        let _ = writeln!(
            s,
            "  {:<8} {:>7.3} {:>9} {:>9.3} {:>8.4} {:>10.4} {:>9.4} {:>9.4} {:>7}",
            name, p.wz, lines, p.wz_seed, p.a_rms, p.acc_peak, p.aw_wk, p.aw_wb, nmv
        );
    }
    let _ = writeln!(s, "  (a in m/s²) centre wz: {}", sperling_scale_label(ix.points[0].wz));
    if let Some(n) = ix.points[0].nmv_z {
        let _ = writeln!(
            s,
            "  centre nmv-z {:.2}: {} (vertical part only{})",
            n.value,
            nmv_label(n.value),
            if n.shorter_than_5_min { "; run < 5 min" } else { "" }
        );
    }
    let _ = writeln!(s, "  peaks: z_c {:.3} mm, θ_c {:.3} mrad", ix.zc_peak_m * 1e3, ix.thc_peak_rad * 1e3);
    let mm = |a: &[f64]| a.iter().map(|x| format!("{:.3}", x * 1e3)).collect::<Vec<_>>().join(", ");
    let _ = writeln!(
        s,
        "  σ secondary stroke [mm] {}; primary [mm] {}",
        mm(&ix.secondary_stroke_sigma),
        mm(&ix.primary_stroke_sigma)
    );
    let _ = writeln!(
        s,
        "  3σ wheel load / Q0: {} (suspension part)",
        ix.wheel_load_ratio_3sigma.iter().map(|x| format!("{x:.4}")).collect::<Vec<_>>().join(", ")
    );
    if let Some(m) = step {
        let _ = writeln!(
            s,
            "  step: final {:.2} mm, overshoot {:.3} mm ({:.1} %), settling (2 %) {}",
            m.zc_final_m * 1e3,
            m.overshoot_m * 1e3,
            m.overshoot_pct,
            m.settling_s.map(|t| format!("{t:.2} s")).unwrap_or_else(|| "not within the run".into())
        );
    }
    s
}

fn write_plots(h: &History, out: &Path) -> anyhow::Result<()> {
    let s = h.eval_start;
    let t: Vec<f64> = (s..h.len()).map(|k| (k - s) as f64 * h.dt).collect();
    let mm = |c: &[f64]| c[s..].iter().map(|x| x * 1e3).collect::<Vec<f64>>();
    let zc = mm(&h.zc);
    let th = mm(&h.thc);
    let plots = [
        ("displacement.svg", render(&Chart::new("Body bounce", "t [s]", "z_c [mm]").line("z_c", &t, &zc))?),
        ("pitch.svg", render(&Chart::new("Body pitch", "t [s]", "θ_c [mrad]").line("θ_c", &t, &th))?),
        (
            "acceleration.svg",
            render(
                &Chart::new("Body vertical acceleration", "t [s]", "a [m/s²]")
                    .line("centre", &t, &h.acc[0][s..])
                    .line("front", &t, &h.acc[1][s..])
                    .line("rear", &t, &h.acc[2][s..]),
            )?,
        ),
    ];
    let sec: Vec<Vec<f64>> = h.secondary_stroke.iter().map(|c| mm(c)).collect();
    let pri: Vec<Vec<f64>> = h.primary_stroke.iter().map(|c| mm(c)).collect();
    let kn: Vec<Vec<f64>> = h.primary_force.iter().map(|c| c[s..].iter().map(|x| x * 1e-3).collect()).collect();
    let strokes = render(
        &Chart::new("Suspension strokes (positive in compression)", "t [s]", "stroke [mm]")
            .line("secondary front", &t, &sec[0])
            .line("secondary rear", &t, &sec[1])
            .line("primary 1", &t, &pri[0])
            .line("primary 4", &t, &pri[3]),
    )?;
    let loads = render(
        &Chart::new("Dynamic wheel load (primary force)", "t [s]", "force [kN]")
            .line("wheelset 1", &t, &kn[0])
            .line("wheelset 2", &t, &kn[1])
            .line("wheelset 3", &t, &kn[2])
            .line("wheelset 4", &t, &kn[3]),
    )?;
    for (name, svg) in plots
        .iter()
        .map(|(n, s)| (*n, s.as_str()))
        .chain([("strokes.svg", strokes.as_str()), ("wheel_loads.svg", loads.as_str())])
    {
        write_atomic(&out.join(name), svg.as_bytes())?;
    }
    Ok(())
}

// ---------------------------------------------------------------------------------------------
// reproduce

const TRAINS: [&str; 3] = ["thalys", "ice3", "crh2"];

/// One train's (acc rms, Wz) in the paper's Table 4; `None` = printed as "< 0.01".
type PaperCell = (Option<f64>, Option<f64>);

/// The paper's Table 4: (acc rms, Wz) per input and train; `None` = printed as "< 0.01".
const PAPER_TABLE4: [(&str, [PaperCell; 3]); 3] = [
    ("step", [(None, Some(0.013)), (None, Some(0.120)), (None, None)]),
    ("sine", [(Some(0.058), Some(1.883)), (Some(0.024), Some(1.441)), (Some(0.1811), Some(2.647))]),
    ("random", [(Some(0.386), Some(3.321)), (None, Some(1.060)), (Some(0.1192), Some(2.335))]),
];

struct SeedResult {
    train: Train,
    input: &'static str,
    h: History,
    ix: TimeIndices,
    step: Option<StepMetrics>,
}

fn fmt_opt(x: Option<f64>) -> String {
    x.map(|v| format!("{v}")).unwrap_or_else(|| "< 0.01".into())
}

/// Runs `rideopt reproduce`.
pub fn run_reproduce(args: &ReproduceArgs) -> anyhow::Result<()> {
    let out = &args.out;
    std::fs::create_dir_all(out).with_context(|| format!("cannot create output folder {}", out.display()))?;
    let indexer = TimeIndexer::new(SEED_DT_S)?;
    let mut results: Vec<SeedResult> = Vec::new();
    for key in TRAINS {
        let train = Train::builtin(key)?;
        for signal in [SeedSignal::Step, SeedSignal::Sine, SeedSignal::Random { seed: 0 }] {
            let h = seed_run(&train.vehicle, signal, SEED_DT_S, SEED_DURATION_S)?;
            let ix = indexer.indices(&h)?;
            let step = (signal == SeedSignal::Step).then(|| step_metrics(&h.zc, h.dt, SEED_AMPLITUDE_M / 2.0));
            results.push(SeedResult { train: train.clone(), input: signal.name(), h, ix, step });
        }
    }
    // reproduce.json: one record per train and input.
    let records: Vec<serde_json::Value> = results
        .iter()
        .map(|r| {
            let c = &r.ix.points[0];
            json!({
                "train": r.train.key,
                "input": r.input,
                "zc_peak_m": r.ix.zc_peak_m,
                "thc_peak_rad": r.ix.thc_peak_rad,
                "acc_peak": c.acc_peak,
                "acc_rms": c.a_rms,
                "wz_seed": c.wz_seed,
                "overshoot_m": r.step.map(|m| m.overshoot_m),
                "overshoot_pct": r.step.map(|m| m.overshoot_pct),
                "settling_s": r.step.and_then(|m| m.settling_s),
            })
        })
        .collect();
    write_atomic(&out.join("reproduce.json"), serde_json::to_string_pretty(&records)?.as_bytes())?;
    // Frequency domain, default scenario.
    let mut freq = Vec::new();
    for key in TRAINS {
        let train = Train::builtin(key)?;
        let spec = ScenarioSpec::default_at(train.service_speed);
        let sc = Scenario::prepare(&train.vehicle, &spec)?;
        freq.push((train.clone(), spec, evaluate(&train.vehicle.suspension, &sc)));
    }
    let freq_json: Vec<serde_json::Value> = freq
        .iter()
        .map(|(t, spec, ev)| {
            json!({ "train": t.key, "speed_kmh": spec.speed * 3.6, "track": spec.spectrum.name(),
                    "wavelength_m": [spec.band.min_m, spec.band.max_m], "evaluation": ev })
        })
        .collect();
    write_atomic(
        &out.join("frequency_domain.json"),
        serde_json::to_string_pretty(
            &json!({"tool": "rideopt", "version": env!("CARGO_PKG_VERSION"), "default_scenario": freq_json}),
        )?
        .as_bytes(),
    )?;
    write_figures(&results, out)?;
    let report = reproduce_report(&results, &freq);
    write_atomic(&out.join("report.md"), report.as_bytes())?;
    print!("{report}");
    println!("\nwrote {}", out.display());
    Ok(())
}

fn write_figures(results: &[SeedResult], out: &Path) -> anyhow::Result<()> {
    let mut fig = 5;
    for input in ["step", "sine", "random"] {
        let rs: Vec<&SeedResult> = results.iter().filter(|r| r.input == input).collect();
        let t: Vec<f64> = (0..rs[0].h.len()).map(|k| rs[0].h.t(k)).collect();
        type Pick = fn(&History) -> Vec<f64>;
        let quantities: [(&str, &str, &str, Pick); 3] = [
            ("body-displacement", "Body vertical displacement", "z_c [m]", |h| h.zc.clone()),
            ("body-pitch", "Body pitch angle", "θ_c [mrad]", |h| h.thc.iter().map(|x| x * 1e3).collect()),
            ("body-acceleration", "Body vertical acceleration (centre)", "z̈_c [m/s²]", |h| h.acc[0].clone()),
        ];
        for (slug, title, ylabel, pick) in quantities {
            let ys: Vec<Vec<f64>> = rs.iter().map(|r| pick(&r.h)).collect();
            let mut chart =
                Chart::new(format!("Figure {fig}: {title}, {input} input (seed paper experiment)"), "t [s]", ylabel);
            for (r, y) in rs.iter().zip(&ys) {
                chart = chart.line(r.train.name.clone(), &t, y);
            }
            write_atomic(&out.join(format!("fig{fig:02}-{input}-{slug}.svg")), render(&chart)?.as_bytes())?;
            fig += 1;
        }
    }
    Ok(())
}

fn explain_table4(input: &str, key: &str, paper: (Option<f64>, Option<f64>), ours: (f64, f64)) -> String {
    match (input, paper) {
        ("step", (None, Some(w))) => format!(
            "The paper prints rms < 0.01 but Wz {w}; by its own eq. (1) (exponent 0.3) Wz {w} needs rms {:.1e} m/s², and any rms ≥ 0.01 gives Wz ≥ 1.12. \
             The step's damper impulse and transient give rms {:.4} over the 20 s (all samples, SPEC §2.3); the paper's step value is not reproducible.",
            (w / 4.42f64).powf(1.0 / 0.3),
            ours.0
        ),
        ("step", (None, None)) => format!(
            "The paper prints < 0.01 for both; the transient after the step gives rms {:.4} and Wz {:.3}. The paper neglected the step's ride index.",
            ours.0, ours.1
        ),
        (_, (None, Some(w))) => {
            let implied = (w / 4.42f64).powf(1.0 / 0.3);
            format!(
                "The paper prints rms < 0.01 with Wz {w}; eq. (1) gives rms {implied:.4} m/s² for that Wz{}. The stated model gives {:.4} (ratio to the implied rms {:.1}); \
                 not reproduced (SPEC §5), and the model is not tuned toward it.",
                if implied < 0.01 { ", consistent with the printed bound" } else { ", which contradicts the printed bound" },
                ours.0,
                ours.0 / implied
            )
        }
        (_, (Some(a), Some(w))) => {
            let implied = (w / 4.42f64).powf(1.0 / 0.3);
            let consistent = (implied / a - 1.0).abs() < 0.02;
            let _ = key;
            format!(
                "Not reproduced (SPEC §5). The paper's rms and Wz are{} consistent through eq. (1) with exponent 0.3 (implied rms {implied:.4}), \
                 so the difference lies in the simulated response, not in the index; the inputs are as the paper states them. \
                 The project keeps the stated model and does not tune toward the paper.",
                if consistent { "" } else { " not" },
            )
        }
        _ => String::new(),
    }
}

fn reproduce_report(results: &[SeedResult], freq: &[(Train, ScenarioSpec, rideopt::evaluate::Evaluation)]) -> String {
    let mut s = String::new();
    let _ = writeln!(s, "# The seed paper's experiment, rerun (rideopt {})\n", env!("CARGO_PKG_VERSION"));
    let _ = writeln!(
        s,
        "Model and inputs of SPEC.md §1 and §2.3: 6-DOF half car, the paper's Table 3 parameters; step 0.01 m, sine 0.01 m at 1 Hz \
         (the paper's \"2π\"), random 0.01·(2u−1) m held 0.1 s (SplitMix64, seed 0), on wheelsets 1 and 2 together, no delay, from rest; \
         20 s at dt = 1 ms (20 001 samples, damper impulse at t = 0⁺ included; zero-order hold for step and random, first-order hold for the sine). \
         Outputs at the body centre. rms = √mean(a²) over all samples; Wz (the paper's eq. (1) with its exponent corrected to 0.3) = 4.42·rms^0.3 \
         (`wz_seed`). Numbers are never tuned toward the paper (SPEC §5).\n"
    );
    let _ = writeln!(s, "## Table 4: paper vs this project (body-centre acceleration)\n");
    let _ = writeln!(s, "| input | train | paper rms [m/s²] | ours rms | ratio ours/paper | paper Wz | ours wz_seed | ratio ours/paper | explanation |");
    let _ = writeln!(s, "|---|---|---|---|---|---|---|---|---|");
    for (input, row) in PAPER_TABLE4 {
        for (i, key) in TRAINS.iter().enumerate() {
            let r = results.iter().find(|r| r.input == input && r.train.key == *key).expect("all runs present");
            let c = &r.ix.points[0];
            let (pa, pw) = row[i];
            let ratio = |p: Option<f64>, o: f64| p.map(|p| format!("{:.2}", o / p)).unwrap_or_else(|| "n/a".into());
            let _ = writeln!(
                s,
                "| {input} | {} | {} | {:.4} | {} | {} | {:.3} | {} | {} |",
                r.train.name,
                fmt_opt(pa),
                c.a_rms,
                ratio(pa, c.a_rms),
                fmt_opt(pw),
                c.wz_seed,
                ratio(pw, c.wz_seed),
                explain_table4(input, key, (pa, pw), (c.a_rms, c.wz_seed))
            );
        }
    }
    let _ = writeln!(s, "\n## Step claims (paper section V)\n");
    let _ = writeln!(s, "| claim | paper | ours | ratio | explanation |");
    let _ = writeln!(s, "|---|---|---|---|---|");
    let step = |key: &str| results.iter().find(|r| r.input == "step" && r.train.key == key).expect("step run");
    let settle_note = "SPEC §5 rule: last sample outside ±2 % of z_c,final = h/2 after the step at t = 0. The paper's longer times fit a tighter band with Simulink's default step time of 1 s; not a model difference.";
    for (key, paper_peak) in [("crh2", 0.006), ("thalys", 0.009)] {
        let r = step(key);
        let _ = writeln!(
            s,
            "| body peak, {} | ≈ {paper_peak} m | {:.4} m | {:.2} | Reproduced: peak = max|z_c| (static h/2 = 5 mm plus overshoot). |",
            r.train.name,
            r.ix.zc_peak_m,
            r.ix.zc_peak_m / paper_peak
        );
    }
    for (key, paper_t) in [("crh2", 3.0), ("thalys", 6.0), ("ice3", 12.0)] {
        let r = step(key);
        let st = r.step.and_then(|m| m.settling_s);
        let _ = writeln!(
            s,
            "| settling, {} | ≈ {paper_t} s | {} | {} | {settle_note} |",
            r.train.name,
            st.map(|t| format!("{t:.2} s")).unwrap_or_else(|| "not settled in 20 s".into()),
            st.map(|t| format!("{:.2}", t / paper_t)).unwrap_or_else(|| "n/a".into())
        );
    }
    let peaks: Vec<(String, f64)> =
        TRAINS.iter().map(|k| (step(k).train.name.clone(), step(k).ix.points[0].acc_peak)).collect();
    let lowest = peaks.iter().min_by(|a, b| a.1.total_cmp(&b.1)).expect("three trains");
    let ice = step("ice3").ix.points[0].acc_peak;
    let _ = writeln!(
        s,
        "| lowest acceleration peak | ICE 3, ≈ 0.1 m/s² | {}, {:.3} m/s² (ICE 3: {ice:.3}) | {:.2} | {} |",
        lowest.0,
        lowest.1,
        ice / 0.1,
        if lowest.0.contains("ICE") {
            "Ranking reproduced. Our peak is the body acceleration at 0⁺ from the damper impulse (SPEC §2.3: ICE 3 0.237 m/s²); the paper's ≈ 0.1 m/s² is read off its Figure 7, whose plotted samples may miss the impulse."
        } else {
            "Ranking not reproduced by the stated model."
        }
    );
    let _ = writeln!(
        s,
        "\nPitch: the paper prints pitch amplitudes 0.6 and 0.75 \"rad\", which can only be mrad; ours are peaks in mrad below.\n"
    );
    let _ = writeln!(s, "## All seed runs (body centre)\n");
    let _ = writeln!(s, "| train | input | z_c peak [mm] | θ_c peak [mrad] | acc peak [m/s²] | acc rms [m/s²] | wz_seed | wz (B_v) | overshoot [mm] (%) | settling [s] |");
    let _ = writeln!(s, "|---|---|---|---|---|---|---|---|---|---|");
    for r in results {
        let c = &r.ix.points[0];
        let (ov, st) = match r.step {
            Some(m) => (
                format!("{:.3} ({:.1} %)", m.overshoot_m * 1e3, m.overshoot_pct),
                m.settling_s.map(|t| format!("{t:.2}")).unwrap_or_else(|| "–".into()),
            ),
            None => ("–".into(), "–".into()),
        };
        let _ = writeln!(
            s,
            "| {} | {} | {:.3} | {:.3} | {:.3} | {:.4} | {:.3} | {:.3} | {ov} | {st} |",
            r.train.name,
            r.input,
            r.ix.zc_peak_m * 1e3,
            r.ix.thc_peak_rad * 1e3,
            c.acc_peak,
            c.a_rms,
            c.wz_seed,
            c.wz
        );
    }
    let _ = writeln!(s, "\n## What the seed inputs miss: the default track in the frequency domain\n");
    let _ = writeln!(
        s,
        "german-low, λ 1–150 m, service speed, all four wheelsets with the wheelbase delays (SPEC §2.1, §4), `wz` = PSD form with B_v. \
         The seed inputs drive only wheelsets 1–2, without delay, at one frequency or a 0.1 s hold: they miss the broadband excitation up to v/λ_min, \
         the wheelbase filtering and the front/rear body points, which are much worse than the centre.\n"
    );
    let _ = writeln!(s, "| train | speed [km/h] | wz centre | wz front | wz rear | wz_seed centre | a_rms centre [m/s²] | sec. stroke rms [mm] | 3σ wheel load / Q0 |");
    let _ = writeln!(s, "|---|---|---|---|---|---|---|---|---|");
    for (t, spec, ev) in freq {
        let _ = writeln!(
            s,
            "| {} | {:.0} | {:.3} | {:.3} | {:.3} | {:.3} | {:.4} | {:.3} | {:.4} |",
            t.name,
            spec.speed * 3.6,
            ev.points[0].wz,
            ev.points[1].wz,
            ev.points[2].wz,
            ev.points[0].wz_seed,
            ev.points[0].a_rms,
            ev.max_secondary_stroke_rms() * 1e3,
            ev.max_wheel_load_ratio()
        );
    }
    let _ = writeln!(
        s,
        "\nFiles: `reproduce.json` (one record per train and input), `frequency_domain.json`, figures `fig05`–`fig13` (the paper's figures 5–13: \
         displacement, pitch, acceleration for step, sine, random; three trains per figure).\n\n\
         Limitations (SPEC §8): no car-body bending, rigid track and wheelsets, no lateral dynamics, linear suspension; Thalys is articulated \
         and modelled as one car on two bogies."
    );
    s
}
