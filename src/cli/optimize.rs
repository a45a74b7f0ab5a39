//! `rideopt [optimize] --train TRAIN --objective OBJ`: the main job. Reads and checks every flag
//! (and the output folder) before any computing, prepares each operating condition's scenario
//! once per train for the optimisation box, runs the library's multi-start optimisation inside
//! a rayon pool of `--jobs` threads, prints the report (or `--json`) and writes the results
//! folder atomically.

use super::args::{self, AggregateArg, ObjectiveArg, PointArg, TimeInputArg, VarArg, WeightingArg};
use super::budget::BudgetArgs;
use super::output::{out, OutDir};
use super::{progress_bar, refuse_repeats, timestamp, track_spectrum, FlexArgs, ScenarioArgs, TrainArgs};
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
    /// Objective: Sperling W_z (PSD form), its seed form, ISO 2631 (see --weighting) or the
    /// unweighted rms.
    #[arg(long, value_enum, default_value = "wz", ignore_case = true)]
    objective: ObjectiveArg,
    /// Weighting of --objective iso2631 (default wk: ISO 2631-1; wb: EN 12299).
    #[arg(long, value_enum, ignore_case = true)]
    weighting: Option<WeightingArg>,
    /// Design variables, any subset of k1z,c1z,k2z,c2z (and c2r with an air spring, SPEC §10).
    #[arg(long, value_enum, value_delimiter = ',', default_value = "k1z,c1z,k2z,c2z", ignore_case = true)]
    vars: Vec<VarArg>,
    /// Box as multiples of the baseline, LO,HI (default 0.5,2; overrides a config's [bounds]).
    #[arg(long, value_name = "LO,HI", value_delimiter = ',', allow_hyphen_values = true)]
    bounds: Option<Vec<f64>>,
    /// Where the objective is taken (max: the largest of the three points).
    #[arg(long, value_enum, default_value = "centre", ignore_case = true)]
    point: PointArg,
    /// Several speeds [km/h] optimised with one design (instead of --speed-kmh).
    #[arg(
        long,
        value_name = "V1,V2,..",
        value_delimiter = ',',
        conflicts_with = "speed_kmh",
        allow_hyphen_values = true
    )]
    speeds_kmh: Option<Vec<f64>>,
    /// Several tracks optimised with one design (instead of --track): names or CSV files.
    #[arg(long, value_name = "T1,T2,..", value_delimiter = ',', conflicts_with = "track")]
    tracks: Option<Vec<String>>,
    /// How the conditions of --speeds-kmh/--tracks are combined.
    #[arg(long, value_enum, default_value = "max", ignore_case = true)]
    aggregate: AggregateArg,
    /// Number of starts (the baseline plus seeded points).
    #[arg(long, value_name = "N", default_value_t = 8, allow_negative_numbers = true)]
    starts: usize,
    /// Seed of the start points.
    #[arg(long = "start-seed", alias = "seed", value_name = "N", default_value_t = 0, allow_negative_numbers = true)]
    seed: u64,
    /// Worker threads (default: all cores); the result does not depend on it.
    #[arg(long, value_name = "N", allow_negative_numbers = true)]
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
    /// A constraint, e.g. secondary_stroke_rms<=baseline or body_bounce_hz>=0.8 (repeatable).
    #[arg(long = "constrain", value_name = "EXPR")]
    constrain: Vec<String>,
    /// The default constraint set of SPEC §6 (strokes and wheel load no worse than the
    /// baseline, body bounce at least 0.5 Hz).
    #[arg(long)]
    constrained: bool,
    /// Take the objective from a time-domain run instead of the frequency domain: the seed
    /// sine or random input (wheelsets 1-2, from rest) or a synthetic track of --track at the
    /// speed (after a run-in). Deterministic: fixed --input-seed.
    #[arg(long, value_enum, ignore_case = true)]
    input: Option<TimeInputArg>,
    /// Duration of the time-domain run [s] (default 20 for sine/random, 60 for track).
    #[arg(long, value_name = "S", requires = "input", allow_hyphen_values = true)]
    duration: Option<f64>,
    /// Time step of the time-domain run [s].
    #[arg(long, value_name = "S", default_value_t = 0.001, requires = "input", allow_hyphen_values = true)]
    dt: f64,
    /// Seed of the time-domain input (random input, synthetic track).
    #[arg(long, value_name = "N", default_value_t = 0, requires = "input", allow_negative_numbers = true)]
    input_seed: u64,
    #[command(flatten)]
    budget: BudgetArgs,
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
    time: Option<(TimeInputArg, f64)>,
}

fn plan(args: &OptimizeArgs) -> anyhow::Result<Plan> {
    let objective = args::objective(args.objective, args.weighting)?;
    let point = args.point.point();
    let aggregate = args.aggregate.aggregate();
    let vars = args::vars(&args.vars)?;
    refuse_repeats("--constrain", &args.constrain)?;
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
        Some(list) => {
            refuse_repeats("--tracks", &list.iter().map(|t| super::track_key(t)).collect::<Vec<_>>())?;
            list.iter().map(|t| track_spectrum(t.trim())).collect::<anyhow::Result<Vec<_>>>()?
        }
        None => vec![args.scenario.spectrum()?],
    };
    for t in &tracks {
        t.check_band(&band).with_context(|| format!("track {}", t.name()))?;
    }
    if let Some(list) = &args.speeds_kmh {
        check_speeds(list)?;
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
            let default = match kind {
                TimeInputArg::Sine | TimeInputArg::Random => 20.0,
                TimeInputArg::Track => 60.0,
            };
            if args.speeds_kmh.as_ref().is_some_and(|l| l.len() > 1) || tracks.len() > 1 {
                bail!("--input takes one operating condition: give --speed-kmh and --track, not lists");
            }
            let duration = args.duration.unwrap_or(default);
            if !(duration.is_finite() && duration > 0.0) {
                bail!("--duration = {duration} is not allowed: a finite duration > 0 s");
            }
            let min = rideopt::limits::MIN_WINDOW_S;
            if duration < min {
                bail!(
                    "--duration = {} s is not allowed: at least {min} s (one period of 0.5 Hz, the lowest frequency the comfort weightings count; the indices of a shorter window do not stand for the ride)",
                    rideopt::limits::num(duration)
                );
            }
            Some((*kind, duration))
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

/// Checks a `--speeds-kmh` list: each speed finite, > 0, in the documented range, once.
pub fn check_speeds(list: &[f64]) -> anyhow::Result<()> {
    for &v in list {
        if !(v.is_finite() && v > 0.0) {
            bail!("--speeds-kmh contains {}: every speed must be a finite number > 0 km/h", rideopt::limits::num(v));
        }
        rideopt::limits::speed_kmh("--speeds-kmh", v)?;
    }
    refuse_repeats("--speeds-kmh", list)
}

/// The up-front estimate of the whole run (every train's starts, histories and files; the
/// time-domain inputs and one history per worker thread), checked against the limits.
fn check_budget(args: &OptimizeArgs, plan: &Plan) -> anyhow::Result<()> {
    let dims = plan.vars.len();
    let constrained = !plan.constraints.is_empty();
    let mut e = rideopt::budget::optimisation(plan.trains.len(), dims, &plan.options, constrained, true);
    if let Some((kind, duration)) = &plan.time {
        let threads = args.jobs.unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()));
        // The step first: a zero or tiny dt is its own error, not an estimate of exabytes.
        rideopt::response::discretise::step_count(*duration, args.dt).context("--duration / --dt")?;
        for train in &plan.trains {
            let input = time_input(kind, train, args, plan)?;
            let t = rideopt::budget::time_objective(&train.vehicle, &input, *duration, args.dt, threads);
            e.memory = e.memory.saturating_add(t.memory);
            e.basis = format!("{}; {}", e.basis, t.basis);
        }
    }
    args.budget.check(&e, "this optimisation")
}

/// The time-domain input of `--input KIND` for one train (its first operating condition).
fn time_input(kind: &TimeInputArg, train: &Train, args: &OptimizeArgs, plan: &Plan) -> anyhow::Result<TimeInput> {
    Ok(match kind {
        TimeInputArg::Sine => TimeInput::Sine,
        TimeInputArg::Random => TimeInput::Random,
        TimeInputArg::Track => TimeInput::Track {
            speed: speeds_of(train, &args.scenario, plan.speeds_kmh.as_deref())?[0],
            spectrum: plan.tracks[0].clone(),
            band: args.scenario.band()?,
            bins: 4096,
        },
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

/// Runs the optimisation.
pub fn run(args: &OptimizeArgs) -> anyhow::Result<()> {
    let plan = plan(args)?;
    check_budget(args, &plan)?;
    let multi = plan.trains.len() > 1;
    // The results folder is created and locked before any computing.
    let out = OutDir::open(args.out.as_deref(), || {
        let who = if multi { "all".to_string() } else { plan.trains[0].key.clone() };
        Path::new("results").join(format!("{who}-{}-{}", plan.objective.label(), timestamp()))
    })?;
    match compute_and_write(args, &plan, &out) {
        Ok(terminal) => {
            out.finish()?;
            out!("{terminal}")
        }
        Err(e) => {
            // A run that failed leaves no empty results folder behind (nothing written is ever
            // deleted; a folder with files stays, marked incomplete).
            out.abandon();
            Err(e)
        }
    }
}

/// Computes every train, writes the results folder and returns what the terminal shows.
fn compute_and_write(args: &OptimizeArgs, plan: &Plan, out: &OutDir) -> anyhow::Result<String> {
    let multi = plan.trains.len() > 1;
    let out_dir = out.path().to_path_buf();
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
                    param_box: None,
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
            let input = time_input(kind, train, args, plan)?;
            let ts = TimeScenario::prepare(&train.vehicle, input, *duration, args.dt, args.input_seed)
                .with_context(|| format!("time-domain scenario of train {}", train.key))?;
            problem = problem.with_time_domain(ts).with_context(|| format!("train {}", train.key))?;
        }
        // The constraints are prepared once, here; bad input (e.g. a tabulated track that does
        // not reach the extended 300 m band of the stroke and wheel-load constraints) is refused.
        let problem = problem
            .with_constraints(plan.constraints.clone())
            .with_context(|| format!("constraints of train {}", train.key))?;
        problem.check_finite(&problem.space.baseline, "baseline").with_context(|| format!("train {}", train.key))?;
        let pb = progress_bar(plan.options.starts as u64, args.quiet || args.json, &train.key);
        let result =
            pool.install(|| optimize::optimize(&problem, &plan.options, &|done, _| pb.set_position(done as u64)));
        pb.finish_and_clear();
        problem.check_finite(&result.optimum, "optimum").with_context(|| format!("train {}", train.key))?;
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
        let dir = if multi { PathBuf::from(&run.train.key) } else { PathBuf::new() };
        let summary = rep::summary_json(run);
        out.write(dir.join("summary.json"), serde_json::to_string_pretty(&summary)?.as_bytes())?;
        out.write(dir.join("summary.md"), rep::summary_md(run).as_bytes())?;
        let mut csv = Vec::new();
        rep::write_convergence_csv(&mut csv, run.problem, run.result).context("formatting convergence.csv")?;
        out.write(dir.join("convergence.csv"), &csv)?;
        out.write(dir.join("resolved-config.toml"), rep::resolved_config_toml(run)?.as_bytes())?;
        for (name, svg) in rep::figures(run)? {
            out.write(dir.join(name), svg.as_bytes())?;
        }
        summaries.push(summary);
    }
    if multi {
        out.write("summary.json", serde_json::to_string_pretty(&summaries)?.as_bytes())?;
        out.write("summary.md", rep::comparison_md(&runs).as_bytes())?;
    }
    // Terminal.
    let mut terminal = String::new();
    if args.json {
        let v = if multi { serde_json::Value::Array(summaries) } else { summaries.remove(0) };
        terminal.push_str(&format!("{}\n", serde_json::to_string_pretty(&v)?));
    } else {
        for run in &runs {
            terminal.push_str(&format!("{}\n", rep::summary_text(run)));
        }
        if multi {
            terminal.push_str(&format!("{}\n", rep::comparison_text(&runs)));
        }
        terminal.push_str(&format!("Results written to {}\n", out_dir.display()));
    }
    Ok(terminal)
}
