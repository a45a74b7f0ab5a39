//! Up-front resource estimates: what a run will hold in memory and write to disk, computed from
//! its inputs alone (samples × columns, designs × variables, starts × history), before any
//! work. The library only estimates; the command line compares an [`Estimate`] with its limits
//! (`--max-memory`, `--max-disk`) and refuses a run beyond them with the estimate in the message.
//!
//! The estimates are upper bounds of the input-sized allocations and files (a constant per
//! element times the element count); the fixed costs (the model, a scenario's grid, reports of
//! a few kilobytes) are left out. Text sizes assume the longest numbers the writers produce.

use crate::evaluate::time::TimeInput;
use crate::model::Vehicle;
use crate::optimize::OptimizeOptions;
use crate::response::history::{HISTORY_COLUMNS, HISTORY_FLEX_COLUMNS};
use crate::response::runs::{run_in_s, TrackRun};

/// Bytes of one number in a CSV row (`-1.2345678901234567e-3,`).
const CSV_NUMBER: f64 = 24.0;
/// Bytes of one plotted point in an SVG polyline.
const SVG_POINT: f64 = 20.0;
/// Points per series after the plots' thinning ([`crate::report::svg::Chart::new`]).
const PLOT_POINTS: f64 = 4000.0;
/// Series in the plots of a time history (report::simulate::plots), and the columns they copy.
const HISTORY_PLOT_SERIES: f64 = 16.0;
/// Bytes per sample of the 5 s comfort window of [`crate::comfort::time_domain::TimeIndexer`]
/// (Hann weights, FFT twiddles and work buffers).
const WINDOW_SAMPLE: f64 = 64.0;

/// Memory and disk of a run, and what they were counted from.
#[derive(Debug, Clone, PartialEq)]
pub struct Estimate {
    /// Peak memory of the input-sized allocations [bytes].
    pub memory: u64,
    /// Bytes written to files [bytes].
    pub disk: u64,
    /// What the estimate counts, in words (`1e15 samples x 15 columns`).
    pub basis: String,
}

impl Estimate {
    fn new(memory: f64, disk: f64, basis: String) -> Estimate {
        // Float-to-integer casts saturate: an estimate beyond u64 reads as u64::MAX.
        Estimate { memory: memory.max(0.0) as u64, disk: disk.max(0.0) as u64, basis }
    }
}

/// A count for the basis words: `20001`, `1e15`.
fn count(x: f64) -> String {
    if x < 1e7 {
        format!("{x:.0}")
    } else {
        format!("{x:.3e}")
    }
}

/// Columns of a vehicle's time history (15, or 18 for a flexible body).
pub fn history_columns(vehicle: &Vehicle) -> usize {
    HISTORY_COLUMNS.len() + if vehicle.flex.is_some() { HISTORY_FLEX_COLUMNS.len() } else { 0 }
}

/// A recorded run of `samples` samples of which `eval` are written (history.csv, plots), over
/// `profile_points` synthesised or read profile points: the history, the four sampled wheelset
/// inputs, the CSV text and the plots' copies.
fn time_history(vehicle: &Vehicle, dt: f64, samples: f64, eval: f64, profile_points: f64) -> Estimate {
    let cols = history_columns(vehicle) as f64;
    let csv = eval * (cols + 1.0) * CSV_NUMBER;
    let plots = HISTORY_PLOT_SERIES * (eval * 8.0 + PLOT_POINTS * SVG_POINT);
    let memory = samples * (cols + 4.0) * 8.0 + profile_points * 8.0 + csv + plots + comfort_window(dt);
    let disk = csv + HISTORY_PLOT_SERIES * PLOT_POINTS * SVG_POINT;
    Estimate::new(memory, disk, format!("{} samples x {cols} columns", count(samples)))
}

/// The comfort indexer's 5 s window at step `dt` [s].
fn comfort_window(dt: f64) -> f64 {
    5.0 / dt * WINDOW_SAMPLE
}

/// Samples of `duration` [s] at `dt` [s], plus the initial one.
fn samples_of(duration: f64, dt: f64) -> f64 {
    (duration / dt).round() + 1.0
}

/// `rideopt simulate` with a seed input (SPEC §2.3): `duration` [s] at `dt` [s].
pub fn seed_run(vehicle: &Vehicle, dt: f64, duration: f64) -> Estimate {
    let n = samples_of(duration, dt);
    time_history(vehicle, dt, n, n, 0.0)
}

/// `rideopt simulate` on a synthetic track: the profile (spacing λ_min/20 over the run-in and
/// the window), the run-in and the evaluation window.
pub fn track_run(vehicle: &Vehicle, run: &TrackRun) -> Estimate {
    let run_in = run_in_s(vehicle);
    let length = vehicle.wheelset_lags()[3] + run.speed * (run_in + run.duration);
    let points = length / (run.band.min_m / 20.0);
    let eval = samples_of(run.duration, run.dt);
    time_history(vehicle, run.dt, eval + (run_in / run.dt).ceil(), eval, points)
}

/// `rideopt simulate` on a measured profile of `profile_points` points at `speed` [m/s].
pub fn profile_run(vehicle: &Vehicle, dt: f64, duration: f64, profile_points: usize) -> Estimate {
    let eval = samples_of(duration, dt);
    time_history(vehicle, dt, eval + (run_in_s(vehicle) / dt).ceil(), eval, profile_points as f64)
}

/// A time-domain objective (`optimize --input`): the input samples (and the synthesised track)
/// held once, and one history per worker thread (`threads`) evaluating designs.
pub fn time_objective(vehicle: &Vehicle, input: &TimeInput, duration: f64, dt: f64, threads: usize) -> Estimate {
    let eval = samples_of(duration, dt);
    let (samples, points) = match input {
        TimeInput::Sine | TimeInput::Random => (eval, 0.0),
        TimeInput::Track { speed, band, .. } => {
            let run_in = (2.0 * run_in_s(vehicle)).max(20.0);
            let length = vehicle.wheelset_lags()[3] + speed * (run_in + duration);
            (eval + (run_in / dt).ceil(), length / (band.min_m / 20.0))
        }
    };
    let cols = history_columns(vehicle) as f64;
    let memory = samples * 4.0 * 8.0 + points * 8.0 + threads as f64 * samples * cols * 8.0 + comfort_window(dt);
    Estimate::new(memory, 0.0, format!("{} samples x {cols} columns x {threads} threads", count(samples)))
}

/// Cost evaluations one start can record at most with `dims` variables: every Nelder–Mead
/// iteration costs at most `dims + 2` (reflection, expansion or contraction, a shrink of
/// `dims`), and each of the at most 5 runs (restarts) builds a simplex of `dims + 1`; a
/// constrained search explores and then polishes (twice that).
pub fn evaluations_per_start(dims: usize, opts: &OptimizeOptions, constrained: bool) -> f64 {
    let d = dims as f64;
    let one = 5.0 * (d + 1.0) + opts.max_iters as f64 * (d + 2.0);
    if constrained {
        2.0 * one
    } else {
        one
    }
}

/// `runs` optimisations (trains, or table cases) of `opts.starts` starts over `dims`
/// variables: every start's history of best costs, and with `files` (optimize) its rows in
/// convergence.csv and its line in convergence.svg.
pub fn optimisation(runs: usize, dims: usize, opts: &OptimizeOptions, constrained: bool, files: bool) -> Estimate {
    let evals = evaluations_per_start(dims, opts, constrained);
    let starts = runs as f64 * opts.starts as f64;
    let csv = if files { starts * evals * CSV_NUMBER } else { 0.0 };
    let svg = if files { starts * (evals.min(PLOT_POINTS) * SVG_POINT + 200.0) } else { 0.0 };
    // The history (8 bytes each), and the plot's x and y copies of it.
    let memory = starts * evals * 8.0 * if files { 3.0 } else { 1.0 } + csv + svg;
    Estimate::new(memory, csv + svg, format!("{} starts x up to {} evaluations each", count(starts), count(evals)))
}

/// Bytes of one value of a Parquet part on disk, at most (a double uncompressed; zstd and
/// BYTE_STREAM_SPLIT only make it smaller).
const PARQUET_VALUE: f64 = 8.0;

/// A sweep of `cases` cases of `plan` in batches of `batch_rows`, writing the `columns` columns
/// as CSV text or (`parquet`) Parquet parts: the Latin hypercube's permutations (4 bytes per
/// point and variable), three batches of rows in flight, and the rows on disk.
pub fn sweep(plan: &crate::sweep::Plan, columns: usize, cases: u64, batch_rows: u64, parquet: bool) -> Estimate {
    let value = if parquet { PARQUET_VALUE } else { CSV_NUMBER };
    let row = columns as f64 * value;
    let perms = match plan.file.method {
        crate::sweep::Method::Lhs => plan.designs as f64 * plan.vars.len() as f64 * 4.0,
        // One scenario's five sensitivity outputs per design, kept until its last case, and the
        // centred copy the estimate makes.
        crate::sweep::Method::Saltelli => plan.designs as f64 * 5.0 * 8.0 * 2.0,
        _ => 0.0,
    };
    let batches = 3.0 * (batch_rows.min(cases.max(1)) as f64) * row;
    let disk = cases as f64 * row;
    Estimate::new(
        perms + batches,
        disk,
        format!("{} cases x {} columns, {} designs", count(cases as f64), columns, count(plan.designs as f64)),
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    fn thalys() -> Vehicle {
        crate::config::Train::builtin("thalys").unwrap().vehicle
    }

    #[test]
    fn a_time_history_grows_with_samples_times_columns() {
        // 20 001 samples of 15 columns: at least the history itself, 20 001 x 15 x 8 bytes.
        let e = seed_run(&thalys(), 1e-3, 20.0);
        assert!(e.memory >= 20_001 * 15 * 8 && e.memory < 100_000_000, "{e:?}");
        assert!(e.basis.starts_with("20001 samples x 15 columns"), "{}", e.basis);
        // The 1e15 steps: far beyond any memory (and never an overflow).
        let huge = seed_run(&thalys(), 1e-9, 1e6);
        assert!(huge.memory > 1u64 << 50, "{huge:?}");
    }

    #[test]
    fn optimisation_estimates_scale_with_starts() {
        let o = OptimizeOptions::default();
        let a = optimisation(1, 4, &o, false, true);
        let b = optimisation(1, 4, &OptimizeOptions { starts: 16, ..o }, false, true);
        assert!((b.memory as f64 / a.memory as f64 - 2.0).abs() < 1e-9);
        // One start of 4 variables: at most 5 x 5 + 2000 x 6 = 12 025 evaluations.
        assert!((evaluations_per_start(4, &o, false) - 12_025.0).abs() < 1e-9);
    }
}
