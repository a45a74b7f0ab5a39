//! `rideopt [optimize] --train TRAIN --objective OBJ`: the main job. Reads and checks every flag
//! (and the output folder) before any computing, prepares each operating condition's scenario
//! once per train for the optimisation box, runs the library's multi-start optimisation inside
//! a rayon pool of `--jobs` threads, prints the report (or `--json`) and writes the results
//! folder atomically.

use super::{create_out_dir, progress_bar, timestamp, track_spectrum, write_atomic, FlexArgs, ScenarioArgs, TrainArgs};
use anyhow::{bail, Context};
use clap::Args;
use rayon::prelude::*;
use rideopt::config::Train;
use rideopt::evaluate::time::{TimeInput, TimeScenario};
use rideopt::evaluate::{Scenario, ScenarioSpec};
use rideopt::excitation::spectrum::TrackSpectrum;
use rideopt::optimize::{
    self, optimizer_settings, Aggregate, DesignSpace, Objective, OptimizeOptions, OptimizeResult, Point, Problem, Var,
};
use rideopt::report::optimize as rep;
use std::path::{Path, PathBuf};

/// Arguments of the optimisation (also accepted without a subcommand).
#[derive(Debug, Args)]
pub struct OptimizeArgs {
    #[command(flatten)]
    train: TrainArgs,
    #[command(flatten)]
    scenario: ScenarioArgs,
    #[command(flatten)]
    flex: FlexArgs,
    /// Objective: wz (Sperling, PSD form), wz-seed, iso2631 (Wk; see --weighting) or a-rms.
    #[arg(long, default_value = "wz")]
    objective: String,
    /// Weighting of --objective iso2631: wk (ISO 2631-1, default) or wb (EN 12299).
    #[arg(long, value_name = "wk|wb")]
    weighting: Option<String>,
    /// Design variables, any subset of k1z,c1z,k2z,c2z.
    #[arg(long, default_value = "k1z,c1z,k2z,c2z")]
    vars: String,
    /// Box as multiples of the baseline, LO,HI (default 0.5,2; overrides a config's [bounds]).
    #[arg(long, value_name = "LO,HI", value_delimiter = ',', allow_hyphen_values = true)]
    bounds: Option<Vec<f64>>,
    /// Where the objective is taken: centre, front, rear or max (of the three).
    #[arg(long, default_value = "centre")]
    point: String,
    /// Several speeds [km/h] optimised with one design (instead of --speed-kmh).
    #[arg(
        long,
        value_name = "V1,V2,..",
        value_delimiter = ',',
        conflicts_with = "speed_kmh",
        allow_hyphen_values = true
    )]
    speeds_kmh: Option<Vec<f64>>,
    /// Several tracks optimised with one design (instead of --track).
    #[arg(long, value_name = "T1,T2,..", value_delimiter = ',')]
    tracks: Option<Vec<String>>,
    /// How the conditions of --speeds-kmh/--tracks are combined: max or mean.
    #[arg(long, default_value = "max")]
    aggregate: String,
    /// Number of starts (the baseline plus seeded points).
    #[arg(long, default_value_t = 8)]
    starts: usize,
    /// Seed of the start points.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Worker threads (default: all cores); the result does not depend on it.
    #[arg(long)]
    jobs: Option<usize>,
    /// Results folder (default results/<train>-<objective>-<timestamp>/); never overwritten.
    #[arg(long, value_name = "DIR")]
    out: Option<PathBuf>,
    /// Print summary.json to stdout (an array with --train all) instead of the tables.
    #[arg(long)]
    json: bool,
    /// No progress bar.
    #[arg(long)]
    quiet: bool,
    /// A constraint, e.g. sec-stroke<=baseline or bounce-hz>=0.8 (repeatable).
    #[arg(long = "constrain", value_name = "EXPR")]
    constrain: Vec<String>,
    /// The default constraint set of SPEC §6 (strokes and wheel load no worse than the
    /// baseline, body bounce at least 0.5 Hz).
    #[arg(long)]
    constrained: bool,
    /// Take the objective from a time-domain run instead of the frequency domain: the seed
    /// sine or random input (wheelsets 1-2, from rest) or a synthetic track of --track at the
    /// speed (after a run-in). Deterministic: fixed --input-seed.
    #[arg(long, value_name = "sine|random|track")]
    input: Option<String>,
    /// Duration of the time-domain run [s] (default 20 for sine/random, 60 for track).
    #[arg(long, value_name = "S", requires = "input", allow_hyphen_values = true)]
    duration: Option<f64>,
    /// Time step of the time-domain run [s].
    #[arg(long, value_name = "S", default_value_t = 0.001, allow_hyphen_values = true)]
    dt: f64,
    /// Seed of the time-domain input (random input, synthetic track).
    #[arg(long, default_value_t = 0)]
    input_seed: u64,
}

/// Everything checked from the flags before any computing.
struct Plan {
    trains: Vec<Train>,
    objective: Objective,
    point: Point,
    aggregate: Aggregate,
    vars: Vec<Var>,
    options: OptimizeOptions,
    speeds_kmh: Option<Vec<f64>>,
    tracks: Vec<TrackSpectrum>,
    constraints: Vec<optimize::constraints::Constraint>,
    /// Time-domain input kind and duration [s], when the objective comes from a time run.
    time: Option<(String, f64)>,
}

fn plan(args: &OptimizeArgs) -> anyhow::Result<Plan> {
    let objective = Objective::parse(&args.objective, args.weighting.as_deref())?;
    let point = Point::parse(&args.point)?;
    let aggregate = Aggregate::parse(&args.aggregate)?;
    let vars = Var::parse_list(&args.vars)?;
    let (options, constraints) = optimizer_settings(
        args.bounds.as_deref(),
        args.starts,
        args.seed,
        args.jobs,
        &args.constrain,
        args.constrained,
    )?;
    let trains = args.flex.apply(args.train.load()?)?;
    let band = args.scenario.band()?;
    let tracks = match &args.tracks {
        Some(list) => list.iter().map(|t| track_spectrum(t.trim())).collect::<anyhow::Result<Vec<_>>>()?,
        None => vec![args.scenario.spectrum()?],
    };
    for t in &tracks {
        t.check_band(&band).with_context(|| format!("track {}", t.name()))?;
    }
    if let Some(list) = &args.speeds_kmh {
        for v in list {
            if !(v.is_finite() && *v > 0.0) {
                bail!("--speeds-kmh contains {v}: every speed must be a finite number > 0 km/h");
            }
        }
    }
    // The excited band must reach the objective's band at every condition.
    for t in &trains {
        for speed in speeds_of(t, &args.scenario, args.speeds_kmh.as_deref())? {
            objective.check_excited(speed, &band).with_context(|| format!("train {}", t.key))?;
        }
    }
    let time = match &args.input {
        None => None,
        Some(kind) => {
            let default = match kind.as_str() {
                "sine" | "random" => 20.0,
                "track" => 60.0,
                other => bail!("--input = {other} is not allowed: sine, random or track"),
            };
            if args.speeds_kmh.as_ref().is_some_and(|l| l.len() > 1) || tracks.len() > 1 {
                bail!("--input takes one operating condition: give --speed-kmh and --track, not lists");
            }
            let duration = args.duration.unwrap_or(default);
            if !(duration.is_finite() && duration > 0.0) {
                bail!("--duration = {duration} is not allowed: a finite duration > 0 s");
            }
            Some((kind.clone(), duration))
        }
    };
    Ok(Plan {
        trains,
        objective,
        point,
        aggregate,
        vars,
        options,
        speeds_kmh: args.speeds_kmh.clone(),
        tracks,
        constraints,
        time,
    })
}

/// The speeds [m/s] of the conditions for one train.
fn speeds_of(train: &Train, sc: &ScenarioArgs, list: Option<&[f64]>) -> anyhow::Result<Vec<f64>> {
    Ok(match list {
        Some(l) => l.iter().map(|v| v / 3.6).collect(),
        None => vec![sc.speed(train)?],
    })
}

/// The design space of one train (`--bounds` factors, else the config's `[bounds]`, else 0.5x-2x).
pub fn space_for(train: &Train, vars: &[Var], bounds: Option<&[f64]>) -> anyhow::Result<DesignSpace> {
    match bounds {
        Some(b) => Ok(DesignSpace::for_train(train, vars, Some((b[0], b[1])))?),
        None => DesignSpace::for_train(train, vars, None).with_context(|| format!("bounds of train {}", train.key)),
    }
}

/// A folder name that does not exist yet: `base`, else `base-2`, `base-3`, …
fn fresh_dir(base: PathBuf) -> PathBuf {
    if !base.exists() {
        return base;
    }
    (2..).map(|i| PathBuf::from(format!("{}-{i}", base.display()))).find(|p| !p.exists()).expect("an unused name")
}

/// Runs the optimisation.
pub fn run(args: &OptimizeArgs) -> anyhow::Result<()> {
    let plan = plan(args)?;
    let multi = plan.trains.len() > 1;
    // The results folder is created and checked writable before any computing.
    let out_dir = match &args.out {
        Some(d) => d.clone(),
        None => {
            let who = if multi { "all".to_string() } else { plan.trains[0].key.clone() };
            fresh_dir(Path::new("results").join(format!("{who}-{}-{}", plan.objective.label(), timestamp())))
        }
    };
    let out_dir = create_out_dir(&out_dir)?;
    let outcome = compute_and_write(args, &plan, &out_dir);
    if outcome.is_err() {
        // Leave no empty results folder behind for a run that failed (remove_dir only removes
        // an empty folder, so nothing written is ever deleted).
        let _ = std::fs::remove_dir(&out_dir);
    }
    outcome
}

fn compute_and_write(args: &OptimizeArgs, plan: &Plan, out_dir: &Path) -> anyhow::Result<()> {
    let multi = plan.trains.len() > 1;
    let out_dir = out_dir.to_path_buf();
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(args.jobs.unwrap_or(0))
        .build()
        .context("cannot start the worker threads")?;
    let mut problems = Vec::new();
    let mut results: Vec<OptimizeResult> = Vec::new();
    for train in &plan.trains {
        let space = space_for(train, &plan.vars, args.bounds.as_deref())?;
        let (box_lo, box_hi) = space.box_factors();
        let band = args.scenario.band()?;
        let mut specs = Vec::new();
        for speed in speeds_of(train, &args.scenario, plan.speeds_kmh.as_deref())? {
            for track in &plan.tracks {
                specs.push(ScenarioSpec {
                    speed,
                    spectrum: track.clone(),
                    band,
                    box_lo,
                    box_hi,
                    bending_hz_range: None,
                });
            }
        }
        let scenarios = pool
            .install(|| {
                specs.par_iter().map(|s| Scenario::prepare(&train.vehicle, s)).collect::<rideopt::Result<Vec<_>>>()
            })
            .with_context(|| format!("preparing the scenarios of train {}", train.key))?;
        let mut problem = Problem::new(space, plan.objective, plan.point, scenarios, plan.aggregate)
            .with_context(|| format!("train {}", train.key))?;
        if let Some((kind, duration)) = &plan.time {
            let input = match kind.as_str() {
                "sine" => TimeInput::Sine,
                "random" => TimeInput::Random,
                _ => TimeInput::Track { speed: specs[0].speed, spectrum: specs[0].spectrum.clone(), band, bins: 4096 },
            };
            let ts = TimeScenario::prepare(&train.vehicle, input, *duration, args.dt, args.input_seed)
                .with_context(|| format!("time-domain scenario of train {}", train.key))?;
            problem = problem.with_time_domain(ts).with_context(|| format!("train {}", train.key))?;
        }
        // The constraints are prepared once, here; bad input (e.g. a tabulated track that does
        // not reach the extended 300 m band of the stroke and wheel-load constraints) is refused.
        let problem = problem
            .with_constraints(plan.constraints.clone())
            .with_context(|| format!("constraints of train {}", train.key))?;
        let pb = progress_bar(plan.options.starts as u64, args.quiet || args.json, &train.key);
        let result =
            pool.install(|| optimize::optimize(&problem, &plan.options, &|done, _| pb.set_position(done as u64)));
        pb.finish_and_clear();
        problems.push(problem);
        results.push(result);
    }
    let runs: Vec<rep::Run> = plan
        .trains
        .iter()
        .zip(problems.iter().zip(&results))
        .map(|(train, (problem, result))| rep::Run { train, problem, result, options: &plan.options })
        .collect();
    // Files.
    let mut summaries = Vec::new();
    for run in &runs {
        let dir = if multi { out_dir.join(&run.train.key) } else { out_dir.clone() };
        std::fs::create_dir_all(&dir).with_context(|| format!("cannot create {}", dir.display()))?;
        let summary = rep::summary_json(run);
        write_atomic(&dir.join("summary.json"), serde_json::to_string_pretty(&summary)?.as_bytes())?;
        write_atomic(&dir.join("summary.md"), rep::summary_md(run).as_bytes())?;
        let mut csv = Vec::new();
        rep::write_convergence_csv(&mut csv, run.result).context("formatting convergence.csv")?;
        write_atomic(&dir.join("convergence.csv"), &csv)?;
        write_atomic(&dir.join("resolved-config.toml"), rep::resolved_config_toml(run)?.as_bytes())?;
        write_atomic(&dir.join("psd.svg"), rep::psd_svg(run.problem, run.result)?.as_bytes())?;
        write_atomic(&dir.join("convergence.svg"), rep::convergence_svg(run.problem, run.result)?.as_bytes())?;
        summaries.push(summary);
    }
    if multi {
        write_atomic(&out_dir.join("summary.json"), serde_json::to_string_pretty(&summaries)?.as_bytes())?;
        write_atomic(&out_dir.join("summary.md"), rep::comparison_md(&runs).as_bytes())?;
    }
    // Terminal.
    if args.json {
        let v = if multi { serde_json::Value::Array(summaries) } else { summaries.remove(0) };
        println!("{}", serde_json::to_string_pretty(&v)?);
    } else {
        for run in &runs {
            println!("{}", rep::summary_text(run));
        }
        if multi {
            println!("{}", rep::comparison_text(&runs));
        }
        println!("Results written to {}", out_dir.display());
    }
    Ok(())
}
