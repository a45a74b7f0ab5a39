//! `rideopt table`: tables of optimal damping (or any design variables) per train, speed and
//! track. This file reads and checks the flags, lets the library build every case
//! ([`rideopt::optimize::table`]: scenarios and constraints prepared once, bad input refused
//! before any results folder exists), runs the optimisations on a rayon pool of `--jobs`
//! threads with a progress bar, and writes table.csv, table.md, table.json and one SVG per
//! train.

use super::args::{self, ObjectiveArg, PointArg, VarArg, WeightingArg};
use super::budget::BudgetArgs;
use super::output::{errln, out, OutDir};
use super::{progress_bar, read_file, refuse_repeats, track_spectrum, FlexArgs};
use anyhow::{bail, Context};
use clap::Args;
use rideopt::config::Train;
use rideopt::excitation::spectrum::TrackSpectrum;
use rideopt::optimize::{TableError, TableSpec, TableStage, Var};
use rideopt::report::table::{table_md, table_svg, write_table_csv, TableReport};
use std::path::{Path, PathBuf};

/// Arguments of `rideopt table`.
#[derive(Debug, Args)]
pub struct TableArgs {
    /// Trains: `all` or a comma-separated list of keys (or vehicle TOML files).
    #[arg(long, default_value = "all", value_name = "all|K1,K2,..")]
    pub trains: String,
    #[command(flatten)]
    pub flex: FlexArgs,
    /// Design variables, any subset of k1z,c1z,k2z,c2z (and c2r with an air spring, SPEC §10).
    #[arg(long, value_enum, value_delimiter = ',', default_value = "c1z,c2z", ignore_case = true)]
    pub vars: Vec<VarArg>,
    /// Speeds [km/h].
    #[arg(
        long,
        value_name = "V1,V2,..",
        value_delimiter = ',',
        default_value = "200,250,300,350",
        allow_hyphen_values = true
    )]
    pub speeds_kmh: Vec<f64>,
    /// Tracks: names or CSV files.
    #[arg(long, value_name = "T1,T2,..", value_delimiter = ',', default_value = "german-low,german-high")]
    pub tracks: Vec<String>,
    /// Wavelength band [m] as LO,HI.
    #[arg(long, value_name = "LO,HI", value_delimiter = ',', allow_hyphen_values = true, default_value = "1,150")]
    pub wavelength_m: Vec<f64>,
    /// Objective: Sperling W_z (PSD form), its seed form, ISO 2631 (see --weighting) or the
    /// unweighted rms.
    #[arg(long, value_enum, default_value = "wz", ignore_case = true)]
    pub objective: ObjectiveArg,
    /// Weighting of --objective iso2631 (default wk: ISO 2631-1; wb: EN 12299).
    #[arg(long, value_enum, ignore_case = true)]
    pub weighting: Option<WeightingArg>,
    /// Where the objective is taken (max: the largest of the three points).
    #[arg(long, value_enum, default_value = "centre", ignore_case = true)]
    pub point: PointArg,
    /// Box as multiples of the baseline, LO,HI (default: a config's [bounds], else 0.5,2).
    #[arg(long, value_name = "LO,HI", value_delimiter = ',', allow_hyphen_values = true)]
    pub bounds: Option<Vec<f64>>,
    /// The default constraint set of SPEC §6 (strokes and wheel load no worse than the
    /// baseline, body bounce at least 0.5 Hz).
    #[arg(long)]
    pub constrained: bool,
    /// A constraint, e.g. secondary_stroke_rms<=baseline*1.2 (repeatable).
    #[arg(long = "constrain", value_name = "EXPR")]
    pub constrain: Vec<String>,
    /// Starts per optimisation.
    #[arg(long, value_name = "N", default_value_t = 8, allow_negative_numbers = true)]
    pub starts: usize,
    /// Seed of the start points.
    #[arg(long = "start-seed", alias = "seed", value_name = "N", default_value_t = 0, allow_negative_numbers = true)]
    pub seed: u64,
    /// Worker threads (default: all cores); the table does not depend on it.
    #[arg(long, value_name = "N", allow_negative_numbers = true)]
    pub jobs: Option<usize>,
    /// Results folder (default results/table-<objective>-<timestamp>/); never overwritten.
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
    /// No progress bar.
    #[arg(long)]
    pub quiet: bool,
    #[command(flatten)]
    pub budget: BudgetArgs,
}

/// The CLI's words for a case that could not be built.
fn case_error(spec: &TableSpec, e: TableError) -> anyhow::Error {
    let case = e.case;
    let err = anyhow::Error::new(e.error);
    match e.stage {
        TableStage::Scenario => err.context(format!(
            "train {} at {} km/h on {}",
            spec.trains[case.train].0.key, case.speed_kmh, spec.tracks[case.track].0
        )),
        TableStage::Problem => err,
        TableStage::Constraints => err.context("--constrained/--constrain"),
    }
}

/// Runs `rideopt table`.
pub fn run_table(args: &TableArgs) -> anyhow::Result<()> {
    // Every flag is checked before any computing or folder.
    let trains: Vec<Train> = if args.trains.trim() == "all" {
        Train::all_builtin()
    } else {
        refuse_repeats("--trains", &args.trains.split(',').map(str::trim).collect::<Vec<_>>())?;
        args.trains
            .split(',')
            .map(|k| {
                let k = k.trim();
                if k.eq_ignore_ascii_case("all") {
                    bail!("--trains {}: 'all' stands alone (every compiled-in train); it cannot be combined with keys or files", args.trains);
                }
                if k.ends_with(".toml") {
                    Ok(Train::from_toml_str(&read_file(Path::new(k))?, k)?)
                } else {
                    // Keys are case-insensitive, as --train's.
                    Ok(Train::builtin(&k.to_ascii_lowercase())?)
                }
            })
            .collect::<anyhow::Result<Vec<_>>>()?
    };
    refuse_repeats("--trains", &trains.iter().map(|t| t.key.as_str()).collect::<Vec<_>>())?;
    let trains = args.flex.apply(trains)?;
    let vars = args::vars(&args.vars).context("--vars")?;
    let objective = args::objective(args.objective, args.weighting)?;
    let point = args.point.point();
    let band = super::wavelength_band(&args.wavelength_m)?;
    refuse_repeats("--tracks", &args.tracks.iter().map(|t| super::track_key(t)).collect::<Vec<_>>())?;
    let tracks: Vec<(String, TrackSpectrum)> = args
        .tracks
        .iter()
        .map(|t| Ok((t.trim().to_string(), track_spectrum(t.trim())?)))
        .collect::<anyhow::Result<_>>()?;
    for (n, t) in &tracks {
        t.check_band(&band).with_context(|| format!("track {n}"))?;
    }
    if args.speeds_kmh.is_empty() {
        bail!("--speeds-kmh: at least one speed");
    }
    super::optimize::check_speeds(&args.speeds_kmh)?;
    for &v in &args.speeds_kmh {
        objective.check_excited(v / 3.6, &band)?;
    }
    refuse_repeats("--constrain", &args.constrain)?;
    let (options, constraints) = rideopt::optimize::optimizer_settings(
        args.bounds.as_deref(),
        args.starts,
        args.seed,
        args.jobs,
        &args.constrain,
        args.constrained,
    )?;
    let spaces = trains
        .iter()
        .map(|t| super::optimize::space_for(t, &vars, args.bounds.as_deref()))
        .collect::<anyhow::Result<Vec<_>>>()?;
    let cases = trains.len() * args.speeds_kmh.len() * tracks.len();
    let e = rideopt::budget::optimisation(cases, vars.len(), &options, !constraints.is_empty(), false);
    args.budget.check(&e, "this table")?;
    let spec = TableSpec {
        trains: trains.into_iter().zip(spaces).collect(),
        speeds_kmh: args.speeds_kmh.clone(),
        tracks,
        band,
        objective,
        point,
        constraints,
        options,
    };
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(args.jobs.unwrap_or(0))
        .build()
        .context("cannot start the worker threads")?;
    let t0 = std::time::Instant::now();
    // Every case's scenario and constraints, prepared once; bad input (e.g. a tabulated track
    // that does not reach the extended band of the stroke constraints) is refused before any
    // results folder exists.
    let prepared = pool.install(|| spec.prepare()).map_err(|e| case_error(&spec, e))?;
    let out = OutDir::open(args.out.as_deref(), || {
        PathBuf::from("results").join(format!("table-{}-{}", objective.label(), super::timestamp()))
    })?;
    let pb = progress_bar(prepared.cases.len() as u64, args.quiet, "table");
    let table = pool.install(|| prepared.run(&|done, _| pb.set_position(done as u64)));
    pb.finish_and_clear();
    match write_table(args, &spec, &table, &vars, &out) {
        Ok((terminal, rows)) => {
            let dir = out.path().display().to_string();
            out.finish()?;
            out!("{terminal}")?;
            errln!(
                "{rows} optimisations in {:.1} s; table.md, table.csv, table.json and table-<train>.svg in {dir}",
                t0.elapsed().as_secs_f64()
            );
            Ok(())
        }
        Err(e) => {
            out.abandon();
            Err(e)
        }
    }
}

/// Checks every cell finite, writes the table's files and returns the text to print and the
/// number of rows.
fn write_table(
    args: &TableArgs,
    spec: &TableSpec,
    table: &rideopt::optimize::TableResult,
    vars: &[Var],
    out: &OutDir,
) -> anyhow::Result<(String, usize)> {
    for entry in &table.entries {
        entry
            .problem
            .check_finite(&entry.result.optimum, "optimum")
            .map_err(|error| case_error(spec, TableError { case: entry.case, stage: TableStage::Scenario, error }))?;
    }
    let report = TableReport::new(spec, table, vars, args.bounds.as_deref().map(|b| (b[0], b[1])));
    let (title, label, rows) = (&report.title, &report.label, &report.rows);
    let mut csv = Vec::new();
    write_table_csv(&mut csv, &report)?;
    out.write("table.csv", &csv)?;
    out.write("table.md", table_md(title, label, rows, &report.notes).as_bytes())?;
    for (t, _) in &spec.trains {
        out.write(format!("table-{}.svg", t.key), table_svg(t, &report)?.as_bytes())?;
    }
    out.write("table.json", serde_json::to_string_pretty(&report.json)?.as_bytes())?;
    // The terminal gets the notes too (the objective, box, body and elements the table
    // assumed), all but the limitations paragraph, which table.md keeps.
    let limitations = rideopt::report::analysis::LIMITATIONS;
    let notes: Vec<String> = report.notes.iter().filter(|n| n.as_str() != limitations).cloned().collect();
    Ok((table_md(title, label, rows, &notes), rows.len()))
}
