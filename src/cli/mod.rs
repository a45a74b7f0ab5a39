//! The command line: the only place that touches files, the terminal, clap, indicatif and exit
//! codes. Each subcommand lives in its own file; this one holds the argument types they share
//! (train selection, scenario flags), the progress-bar factory and the exit codes; `output`
//! holds the one way every command writes files, folders, stdout and stderr, `budget` the
//! resource limits.

pub mod analyze;
pub mod args;
pub mod budget;
pub mod check;
pub mod merge;
pub mod optimize;
pub mod output;
pub mod simulate;
pub mod sweep;
mod sweep_parquet;
pub mod table;

use output::errln;

use anyhow::{bail, Context};
use clap::{Args, Parser, Subcommand};
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use rideopt::config::{builtin_keys, FlexOverrides, Train};
use rideopt::excitation::spectrum::{TrackSpectrum, WavelengthBand};
use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

/// rideopt: vertical ride comfort and suspension optimisation for railway vehicles.
#[derive(Debug, Parser)]
#[command(name = "rideopt", version, about, args_conflicts_with_subcommands = true)]
pub struct Cli {
    #[command(subcommand)]
    command: Option<Command>,
    /// Without a subcommand: the optimisation (same as `rideopt optimize ...`).
    #[command(flatten)]
    optimize: optimize::OptimizeArgs,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Frequency-domain analysis of one train: modes, comfort indices, strokes, wheel loads.
    Analyze(analyze::AnalyzeArgs),
    /// List the compiled-in trains with their key figures.
    Trains,
    /// Time-domain simulation of one train on a seed input, a synthetic or a measured track.
    Simulate(simulate::SimulateArgs),
    /// Rerun the seed paper's experiment and compare with its published values.
    Reproduce(simulate::ReproduceArgs),
    /// Optimise the suspension of one or more trains for ride comfort (the default command).
    Optimize(optimize::OptimizeArgs),
    /// Run a design sweep from a plan file (grid, Latin hypercube, Sobol, Saltelli sensitivity), resumable and shardable.
    Sweep(sweep::SweepArgs),
    /// Join the results folders of a sharded sweep into one (cases.csv, or the Parquet dataset cases/).
    Merge(merge::MergeArgs),
    /// Tables of optimal damping per train, speed and track.
    Table(table::TableArgs),
    /// Check vehicle files, sweep plans and track CSVs without running them: what they hold,
    /// what a sweep would cost, and plausibility warnings.
    Check(check::CheckArgs),
}

/// The compiled-in train keys, for `--train`'s possible values; with `all` when `with_all`.
fn train_keys(with_all: bool) -> clap::builder::PossibleValuesParser {
    let mut keys = builtin_keys();
    if with_all {
        keys.push("all");
    }
    clap::builder::PossibleValuesParser::new(keys)
}

/// Which trains: a compiled-in key, `all`, or a TOML file (the optimiser).
#[derive(Debug, Clone, Args)]
pub struct TrainArgs {
    /// Train key, or `all` for every compiled-in train.
    #[arg(long, conflicts_with = "config", value_parser = train_keys(true), ignore_case = true)]
    pub train: Option<String>,
    /// A vehicle file in the format of configs/*.toml.
    #[arg(long, value_name = "FILE")]
    pub config: Option<PathBuf>,
}

impl TrainArgs {
    /// Loads the selected trains (in the order of the compiled-in list for `all`).
    pub fn load(&self) -> anyhow::Result<Vec<Train>> {
        load_trains(self.train.as_deref(), self.config.as_deref(), true)
    }
}

/// Which train: a compiled-in key or a TOML file (commands that take one train).
#[derive(Debug, Clone, Args)]
pub struct OneTrainArgs {
    /// Train key.
    #[arg(long, conflicts_with = "config", value_parser = train_keys(false), ignore_case = true)]
    pub train: Option<String>,
    /// A vehicle file in the format of configs/*.toml.
    #[arg(long, value_name = "FILE")]
    pub config: Option<PathBuf>,
}

impl OneTrainArgs {
    /// Loads the train.
    pub fn load_one(&self) -> anyhow::Result<Train> {
        Ok(load_trains(self.train.as_deref(), self.config.as_deref(), false)?.remove(0))
    }
}

fn load_trains(key: Option<&str>, config: Option<&Path>, with_all: bool) -> anyhow::Result<Vec<Train>> {
    match (key, config) {
        (_, Some(path)) => {
            let text = read_file(path)?;
            Ok(vec![Train::from_toml_str(&text, &path.display().to_string())?])
        }
        (Some(key), None) if key.eq_ignore_ascii_case("all") => Ok(Train::all_builtin()),
        (Some(key), None) => Ok(vec![Train::builtin(&key.to_ascii_lowercase())?]),
        (None, None) => bail!(
            "no train given: use --train KEY (one of {}{}) or --config FILE",
            builtin_keys().join(", "),
            if with_all { ", all" } else { "" }
        ),
    }
}

/// Scenario flags shared by analyze, optimize and simulate.
#[derive(Debug, Clone, Args)]
pub struct ScenarioArgs {
    /// Speed [km/h] (default: the train's service speed).
    #[arg(long, value_name = "V", allow_hyphen_values = true)]
    pub speed_kmh: Option<f64>,
    /// Track spectrum: german-low, german-high, fra-1 … fra-6, or a CSV file (SPEC §2.2 format).
    #[arg(long, value_name = "NAME|FILE", default_value = "german-low")]
    pub track: String,
    /// Wavelength band [m] as LO,HI.
    #[arg(long, value_name = "LO,HI", value_delimiter = ',', allow_hyphen_values = true, default_value = "1,150")]
    pub wavelength_m: Vec<f64>,
}

impl ScenarioArgs {
    /// The speed [m/s] for `train`, checked > 0.
    pub fn speed(&self, train: &Train) -> anyhow::Result<f64> {
        match self.speed_kmh {
            None => Ok(train.service_speed),
            Some(v) if v.is_finite() && v > 0.0 => Ok(rideopt::limits::speed_kmh("--speed-kmh", v)? / 3.6),
            Some(v) => bail!("--speed-kmh = {} is not allowed: a finite speed > 0 km/h", rideopt::limits::num(v)),
        }
    }

    /// The wavelength band.
    pub fn band(&self) -> anyhow::Result<WavelengthBand> {
        wavelength_band(&self.wavelength_m)
    }

    /// The track spectrum (a known name, or a CSV file).
    pub fn spectrum(&self) -> anyhow::Result<TrackSpectrum> {
        track_spectrum(&self.track)
    }
}

/// The band of `--wavelength-m LO,HI`.
pub fn wavelength_band(values: &[f64]) -> anyhow::Result<WavelengthBand> {
    let (lo, hi) = args::pair("--wavelength-m", values)?;
    WavelengthBand::new(lo, hi).context("--wavelength-m")
}

/// The flexible-body flags shared by analyze, optimize, table and simulate (SPEC §9); they add a
/// `[body_flex]` to every train of the run or override its keys.
#[derive(Debug, Clone, Args)]
pub struct FlexArgs {
    /// First vertical bending frequency of the car body alone [Hz] (inf: rigid); adds a
    /// flexible body (SPEC §9) to every train.
    #[arg(long, value_name = "F", allow_hyphen_values = true)]
    pub bending_hz: Option<f64>,
    /// Modal damping ratio of the bending mode [-] (default 0.02); needs a bending frequency.
    #[arg(long, value_name = "Z", allow_hyphen_values = true)]
    pub bending_zeta: Option<f64>,
    /// Body length [m] (default 2 l_c + 6.8 m); needs a bending frequency.
    #[arg(long, value_name = "L", allow_hyphen_values = true)]
    pub body_length_m: Option<f64>,
    /// Set a [vehicle] or [body_flex] key of every train, e.g. `--set k2s=5e6` (damper end
    /// stiffness, SPEC §10) or `--set body_flex.bending_hz=10`; repeatable.
    #[arg(long = "set", value_name = "KEY=VALUE", allow_hyphen_values = true)]
    pub set: Vec<String>,
}

impl FlexArgs {
    /// The flags as the library's overrides.
    pub fn overrides(&self) -> FlexOverrides {
        FlexOverrides { bending_hz: self.bending_hz, damping_ratio: self.bending_zeta, length_m: self.body_length_m }
    }

    /// Applies the flags to every train and prints each train's notes and warnings on stderr.
    pub fn apply(&self, trains: Vec<Train>) -> anyhow::Result<Vec<Train>> {
        let o = self.overrides();
        let sets = rideopt::settings::parse_all(&self.set)?;
        // A key given both as a flag and as --set: refused, not one of them silently dropped.
        for (flag, given, key) in [
            ("--bending-hz", o.bending_hz.is_some(), "bending_hz"),
            ("--bending-zeta", o.damping_ratio.is_some(), "damping_ratio"),
            ("--body-length-m", o.length_m.is_some(), "length_m"),
        ] {
            if !given {
                continue;
            }
            if let Some(s) = sets.iter().find(|s| s.table == "body_flex" && s.key == key) {
                anyhow::bail!("{flag} and --set {} give body_flex.{key} twice: give it once", s.given);
            }
        }
        // The bending stiffness and the frequency are one quantity (SPEC §9: exactly one of the
        // two); the flag silently replaced the --set EI.
        if o.bending_hz.is_some() {
            if let Some(s) = sets.iter().find(|s| s.table == "body_flex" && s.key == "ei_nm2") {
                anyhow::bail!(
                    "--bending-hz and --set {} both give the body's bending (SPEC 9: exactly one of bending_hz and ei_nm2): give one of the two",
                    s.given
                );
            }
        }
        let trains =
            trains.iter().map(|t| o.apply(&t.with_settings(&sets)?)).collect::<rideopt::error::Result<Vec<_>>>()?;
        for t in &trains {
            for n in &t.notes {
                errln!("{n}");
            }
        }
        Ok(trains)
    }

    /// [`FlexArgs::apply`] to one train.
    pub fn apply_one(&self, train: Train) -> anyhow::Result<Train> {
        Ok(self.apply(vec![train])?.remove(0))
    }
}

/// A track spectrum by name, or read from a CSV file when the name is a path to one.
pub fn track_spectrum(name: &str) -> anyhow::Result<TrackSpectrum> {
    if TrackSpectrum::KNOWN.contains(&name) {
        return Ok(TrackSpectrum::named(name)?);
    }
    let path = Path::new(name);
    if name.ends_with(".csv") || path.exists() {
        let text = read_file(path)?;
        return Ok(TrackSpectrum::from_csv_str(&text, &path.display().to_string())?);
    }
    Ok(TrackSpectrum::named(name)?)
}

/// Reads a text file with the file name in the error; a leading byte-order mark is dropped.
pub fn read_file(path: &Path) -> anyhow::Result<String> {
    let text = std::fs::read_to_string(path).with_context(|| format!("cannot read {}", path.display()))?;
    Ok(match text.strip_prefix('\u{feff}') {
        Some(rest) => rest.to_string(),
        None => text,
    })
}

/// A `--tracks` entry as compared for repeats: a compiled-in spectrum's name in lower case
/// (names are case-insensitive: `german-low` and `GERMAN-LOW` are one track), a file as given.
pub fn track_key(entry: &str) -> String {
    let t = entry.trim();
    let lower = t.to_ascii_lowercase();
    if rideopt::excitation::spectrum::TrackSpectrum::KNOWN.contains(&lower.as_str()) {
        lower
    } else {
        t.to_string()
    }
}

/// Refuses a repeated entry in a list flag (`--speeds-kmh 200,200`, `--trains thalys,thalys`).
pub fn refuse_repeats<T: PartialEq + std::fmt::Display>(flag: &str, list: &[T]) -> anyhow::Result<()> {
    for (i, x) in list.iter().enumerate() {
        if list[..i].contains(x) {
            bail!("{flag} lists {x} twice: each entry once");
        }
    }
    Ok(())
}

/// A progress spinner for a long single run without countable steps (a simulation): the phase
/// and the elapsed time, hidden like [`progress_bar`].
pub fn spinner(quiet: bool, what: &str) -> ProgressBar {
    let pb = ProgressBar::new_spinner();
    if quiet || !std::io::stderr().is_terminal() {
        pb.set_draw_target(ProgressDrawTarget::hidden());
    }
    pb.set_style(ProgressStyle::with_template("{spinner} {msg} {elapsed}").expect("static template"));
    pb.set_message(what.to_string());
    pb.enable_steady_tick(std::time::Duration::from_millis(200));
    pb
}

/// The one progress-bar factory: hidden when stderr is not a terminal or with `--quiet`.
pub fn progress_bar(len: u64, quiet: bool, what: &str) -> ProgressBar {
    styled(ProgressBar::new(len), quiet, what, "{msg:>12} [{bar:40}] {pos}/{len} {rate} ETA {eta}")
}

/// [`progress_bar`] counting bytes (a file read back), hidden the same way.
pub fn progress_bytes(len: u64, quiet: bool, what: &str) -> ProgressBar {
    styled(ProgressBar::new(len), quiet, what, "{msg:>12} [{bar:40}] {bytes}/{total_bytes} {bytes_per_sec} ETA {eta}")
}

fn styled(pb: ProgressBar, quiet: bool, what: &str, template: &str) -> ProgressBar {
    if quiet || !std::io::stderr().is_terminal() {
        pb.set_draw_target(ProgressDrawTarget::hidden());
    }
    pb.set_style(
        ProgressStyle::with_template(template)
            .expect("static template")
            .with_key("rate", |state: &indicatif::ProgressState, w: &mut dyn std::fmt::Write| {
                let _ = write!(w, "{:.0}/s", state.per_sec());
            })
            .progress_chars("=> "),
    );
    pb.set_message(what.to_string());
    pb
}

/// A timestamp for folder names, `YYYYmmdd-HHMMSS` (UTC, now).
pub fn timestamp() -> String {
    let secs = std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).map(|d| d.as_secs()).unwrap_or(0);
    rideopt::util::utc_stamp(secs)
}

/// Exit code of a sweep stopped by Ctrl-C (128 + SIGINT).
pub const EXIT_INTERRUPTED: u8 = 130;

/// Ends the process at once with [`EXIT_INTERRUPTED`] (a second Ctrl-C during a sweep).
pub fn exit_interrupted() -> ! {
    std::process::exit(EXIT_INTERRUPTED.into())
}

fn run(cli: Cli) -> anyhow::Result<ExitCode> {
    let done = |r: anyhow::Result<()>| r.map(|()| ExitCode::SUCCESS);
    match cli.command {
        Some(Command::Analyze(a)) => done(analyze::run(&a)),
        Some(Command::Trains) => done(analyze::run_trains()),
        Some(Command::Simulate(a)) => done(simulate::run_simulate(&a)),
        Some(Command::Reproduce(a)) => done(simulate::run_reproduce(&a)),
        Some(Command::Optimize(a)) => done(optimize::run(&a)),
        Some(Command::Sweep(a)) => Ok(match sweep::run_sweep(&a)? {
            sweep::SweepOutcome::Complete => ExitCode::SUCCESS,
            sweep::SweepOutcome::Interrupted => ExitCode::from(EXIT_INTERRUPTED),
        }),
        Some(Command::Merge(a)) => done(merge::run_merge(&a)),
        Some(Command::Table(a)) => done(table::run_table(&a)),
        Some(Command::Check(a)) => done(check::run_check(&a)),
        None => done(optimize::run(&cli.optimize)),
    }
}

/// Entry point used by `main`: parse, run, print errors as one chain, exit code 2 on error
/// (141, quietly, when stdout is a closed pipe).
pub fn main() -> ExitCode {
    output::ignore_file_size_signal();
    // A sweep evaluates a chunk of cases under one guard and, if a case panics, again case by
    // case: the panic of the first pass is not printed, the second one is.
    let print_panic = std::panic::take_hook();
    std::panic::set_hook(Box::new(move |info| {
        if !rideopt::sweep::rows::panic_will_be_retried() {
            print_panic(info)
        }
    }));
    let cli = match Cli::try_parse() {
        Ok(cli) => cli,
        // --help and --version: stdout as for any report.
        Err(e) if !e.use_stderr() => {
            return match output::print_clap(&e) {
                Ok(()) => ExitCode::SUCCESS,
                Err(err) => output::exit_code(&err),
            }
        }
        Err(e) => e.exit(),
    };
    // RIDEOPT_KERNEL forces a SIMD kernel variant (rideopt::response::simd).
    if let Ok(v) = std::env::var(rideopt::response::simd::KERNEL_ENV) {
        match v.parse::<rideopt::response::simd::Kernel>() {
            Ok(k) => {
                let ran = rideopt::response::simd::set_kernel(k);
                if !k.is_supported() {
                    errln!("warning: RIDEOPT_KERNEL={v} is not supported by this CPU; using {}", ran.name());
                }
            }
            Err(e) => {
                errln!("error: RIDEOPT_KERNEL: {e}");
                return ExitCode::from(2);
            }
        }
    }
    match run(cli).and_then(|code| output::flush_stdout().map(|()| code)) {
        Ok(code) => code,
        Err(e) => output::exit_code(&e),
    }
}
