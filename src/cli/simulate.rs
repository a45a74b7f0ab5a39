//! `rideopt simulate` and `rideopt reproduce`: the arguments, the runs through library calls and
//! the files: `history.csv`, `indices.json` and SVG plots of one time-domain run (seed inputs,
//! synthetic track, measured profile), and the seed paper's experiment in `results/seed-paper/`.
//! The texts, JSON values and plots come from `report::simulate` and `report::reproduce`.

use super::budget::BudgetArgs;
use super::output::{errln, out, outln, OutDir};
use super::{read_file, spinner, timestamp, FlexArgs, OneTrainArgs, ScenarioArgs};
use anyhow::{bail, Context};
use clap::{Args, ValueEnum};
use rideopt::comfort::time_domain::{step_metrics, TimeIndexer};
use rideopt::config::Train;
use rideopt::excitation::inputs::{
    Profile, SeedSignal, WheelInput, MIN_SYNTHESIS_BINS, SEED_AMPLITUDE_M, SEED_DT_S, SEED_DURATION_S,
};
use rideopt::report::reproduce::{figures, frequency_json, records_json, report_markdown};
use rideopt::report::simulate::{indices_json, plots, summary, RunInfo};
use rideopt::response::discretise::{check_dt, step_count};
use rideopt::response::history::History;
use rideopt::response::runs::{profile_duration, profile_run, seed_run, track_run, TrackRun};
use std::path::PathBuf;

/// Arguments of `rideopt simulate`.
#[derive(Debug, Args)]
pub struct SimulateArgs {
    #[command(flatten)]
    train: OneTrainArgs,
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
    #[command(flatten)]
    flex: FlexArgs,
    /// Seed of the random input and of the track synthesis.
    #[arg(long = "input-seed", alias = "seed", value_name = "N", default_value_t = 0, allow_negative_numbers = true)]
    seed: u64,
    /// Output folder (default results/simulate-TRAIN-INPUT-TIMESTAMP).
    #[arg(long, value_name = "DIR")]
    out: Option<PathBuf>,
    #[command(flatten)]
    budget: BudgetArgs,
}

/// Arguments of `rideopt reproduce`.
#[derive(Debug, Args)]
pub struct ReproduceArgs {
    /// Output folder (replaced files; default results/seed-paper).
    #[arg(long, value_name = "DIR", default_value = "results/seed-paper")]
    out: PathBuf,
}

/// The closed part of `--input` (besides `profile=FILE`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
enum InputName {
    Step,
    Sine,
    Random,
    Track,
}

enum InputKind {
    Seed(SeedSignal),
    Track,
    Profile(PathBuf),
}

/// `--input` stays a string for clap and is parsed here, after the train is loaded: a clap value
/// parser would change the order of the checks and the wording of the error (`error: --input =
/// '…' is not known; …`), which scripts and tests read.
fn parse_input(s: &str, seed: u64) -> anyhow::Result<InputKind> {
    if let Some(file) = s.strip_prefix("profile=").filter(|f| !f.is_empty()) {
        return Ok(InputKind::Profile(PathBuf::from(file)));
    }
    Ok(match InputName::from_str(s, false) {
        Ok(InputName::Step) => InputKind::Seed(SeedSignal::Step),
        Ok(InputName::Sine) => InputKind::Seed(SeedSignal::Sine),
        Ok(InputName::Random) => InputKind::Seed(SeedSignal::Random { seed }),
        Ok(InputName::Track) => InputKind::Track,
        Err(_) => bail!("--input = '{s}' is not known; use step, sine, random, track or profile=FILE"),
    })
}

/// Runs `rideopt simulate`.
pub fn run_simulate(args: &SimulateArgs) -> anyhow::Result<()> {
    let train = args.flex.apply_one(args.train.load_one()?)?;
    let v = &train.vehicle;
    let kind = parse_input(&args.input, args.seed)?;
    let dt = args.dt;
    check_dt(v, dt, None).context("--dt")?;
    let out_default = || {
        PathBuf::from(format!(
            "results/simulate-{}-{}-{}",
            train.key,
            args.input.split('=').next().unwrap_or("x"),
            timestamp()
        ))
    };
    // Every flag is checked and the run estimated before the folder: a run that would not
    // fit is refused.
    // The scenario flags are checked whatever the input: a seed input uses none of them and a
    // profile not --track, but nonsense (--speed-kmh nan, a missing track file) is refused,
    // not ignored.
    let speed = args.scenario.speed(&train)?;
    let band = args.scenario.band()?;
    let spectrum = args.scenario.spectrum()?;
    let run = match kind {
        InputKind::Seed(signal) => {
            if args.scenario.speed_kmh.is_some() {
                errln!("note: --speed-kmh has no effect on the seed inputs (signals in time on wheelsets 1 and 2)");
            }
            let duration = args.duration.unwrap_or(SEED_DURATION_S);
            WheelInput::seed(signal).check_grid(dt, 1).context("--dt")?;
            step_count(duration, dt).context("--duration / --dt")?;
            Run::Seed(signal, duration)
        }
        InputKind::Track => {
            spectrum.check_band(&band).context("--track / --wavelength-m")?;
            let duration = args.duration.unwrap_or(300.0);
            step_count(duration, dt).context("--duration / --dt")?;
            check_dt(v, dt, Some((band.min_m, speed))).context("--dt")?;
            if let Some(max) = spectrum.max_speed_kmh() {
                if speed * 3.6 > max {
                    errln!(
                        "warning: {} is defined up to {max} km/h; running at {:.1} km/h",
                        spectrum.name(),
                        speed * 3.6
                    );
                }
            }
            let bins = MIN_SYNTHESIS_BINS;
            Run::Track(TrackRun { speed, spectrum, band, dt, duration, seed: args.seed, bins })
        }
        InputKind::Profile(path) => {
            let text = read_file(&path)?;
            let profile = Profile::from_csv_str(&text, &path.display().to_string())?;
            let duration = match args.duration {
                Some(d) => d,
                None => profile_duration(v, &profile, speed, dt).with_context(|| path.display().to_string())?,
            };
            step_count(duration, dt).context("--duration / --dt")?;
            Run::Profile { path, profile, speed, band, duration }
        }
    };
    let window = match &run {
        Run::Seed(_, duration) | Run::Profile { duration, .. } => *duration,
        Run::Track(r) => r.duration,
    };
    if let Some(w) = rideopt::report::simulate::short_window(window) {
        errln!("warning: {w}");
    }
    let estimate = match &run {
        Run::Seed(_, duration) => rideopt::budget::seed_run(v, dt, *duration),
        Run::Track(r) => rideopt::budget::track_run(v, r),
        Run::Profile { profile, duration, .. } => rideopt::budget::profile_run(v, dt, *duration, profile.points()),
    };
    args.budget.check(&estimate, "this simulation")?;
    let indexer = TimeIndexer::new(dt).context("--dt")?;
    let out = OutDir::open(args.out.as_deref(), out_default)?;
    let pb = spinner(false, &format!("simulating {}", estimate.basis));
    let written = run.history(v, dt).and_then(|(h, info, step_final)| {
        pb.set_message("writing history.csv, indices.json and plots");
        finish(&train, &h, &info, &indexer, &out, step_final)
    });
    pb.finish_and_clear();
    match written {
        Ok(text) => {
            let dir = out.path().display().to_string();
            out.finish()?;
            out!("{text}")?;
            outln!("wrote {dir}")
        }
        Err(e) => {
            out.abandon();
            Err(e)
        }
    }
}

/// One checked simulation, before it runs.
enum Run {
    Seed(SeedSignal, f64),
    Track(TrackRun),
    Profile {
        path: PathBuf,
        profile: Profile,
        speed: f64,
        band: rideopt::excitation::spectrum::WavelengthBand,
        duration: f64,
    },
}

impl Run {
    /// Runs it: the history, the run's description and the step's final value (step input).
    fn history(&self, v: &rideopt::model::Vehicle, dt: f64) -> anyhow::Result<(History, RunInfo, Option<f64>)> {
        Ok(match self {
            Run::Seed(signal, duration) => {
                let h = seed_run(v, *signal, dt, *duration)?;
                let step_final = matches!(signal, SeedSignal::Step).then_some(SEED_AMPLITUDE_M / 2.0);
                (h, RunInfo::seed(*signal, *duration), step_final)
            }
            Run::Track(run) => {
                let h = track_run(v, run)?;
                let run_in = h.eval_start as f64 * dt;
                let info =
                    RunInfo::track(run.spectrum.name(), run.band, run.bins, run.seed, run.speed, run_in, run.duration);
                (h, info, None)
            }
            Run::Profile { path, profile, speed, band, duration } => {
                let h = profile_run(v, profile, *speed, band.min_m, dt, *duration)
                    .with_context(|| format!("profile {}", path.display()))?;
                let run_in = h.eval_start as f64 * dt;
                (h, RunInfo::profile(path.display().to_string(), *band, *speed, run_in, *duration), None)
            }
        })
    }
}

/// The indices (checked finite), the files of one run, and the summary to print.
fn finish(
    train: &Train,
    h: &History,
    info: &RunInfo,
    indexer: &TimeIndexer,
    out: &OutDir,
    step_final: Option<f64>,
) -> anyhow::Result<String> {
    let ix = indexer.indices(h)?;
    if let Some((name, x)) = ix.first_non_finite() {
        bail!(
            "the {name} of train {} is {x}: not finite; an input (vehicle parameter, speed or track spectrum) lies beyond the model's numerical range",
            train.key
        );
    }
    let step = step_final.map(|f| step_metrics(&h.zc[h.eval_start..], h.dt, f));
    let mut csv = Vec::new();
    let cap = h.len().saturating_mul(24 * (h.columns().len() + h.extra_column_names().len() + 1));
    csv.try_reserve(cap).map_err(|_| anyhow::anyhow!("cannot allocate {cap} bytes for history.csv"))?;
    h.write_csv(&mut csv).context("history.csv")?;
    out.write("history.csv", &csv)?;
    let doc = indices_json(train, h, info, &ix, step.as_ref());
    out.write("indices.json", serde_json::to_string_pretty(&doc)?.as_bytes())?;
    for (name, svg) in plots(train, info, h)? {
        out.write(name, svg.as_bytes())?;
    }
    Ok(summary(train, info, &ix, step.as_ref()))
}

/// Runs `rideopt reproduce`.
pub fn run_reproduce(args: &ReproduceArgs) -> anyhow::Result<()> {
    let own = |n: &str| {
        matches!(n, "report.md" | "reproduce.json" | "frequency_domain.json")
            || (n.starts_with("fig") && n.ends_with(".svg"))
    };
    let out = OutDir::reuse(&args.out, "--out", own)?;
    let (results, freq) = rideopt::report::reproduce::run()?;
    out.write("reproduce.json", serde_json::to_string_pretty(&records_json(&results))?.as_bytes())?;
    out.write("frequency_domain.json", serde_json::to_string_pretty(&frequency_json(&freq))?.as_bytes())?;
    for (name, svg) in figures(&results)? {
        out.write(name, svg.as_bytes())?;
    }
    let report = report_markdown(&results, &freq);
    out.write("report.md", report.as_bytes())?;
    out.finish()?;
    out!("{report}")?;
    outln!("\nwrote {}", args.out.display())
}
