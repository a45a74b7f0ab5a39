//! The prepared runs of SPEC §2.3 that the `simulate` and `reproduce` commands make: the seed
//! experiment (a seed signal on wheelsets 1 and 2 from rest) and runs over a synthetic or
//! measured track profile (from static equilibrium, after the run-in of [`run_in_s`]). A
//! flexible body (SPEC §9) runs on the 7-DOF model: its run-in and dt_max come from the modal
//! analysis with the bending entry, and its histories carry the bending columns. With SPEC §10's
//! suspension elements the runs step the first-order system with the branch states (run-in and
//! dt_max from its eigenvalues; a track run starts with every branch relaxed).

use crate::error::Result;
use crate::excitation::inputs::WheelInput;
use crate::model::Vehicle;
use crate::response::discretise::{check_dt, eigen_limits, step_count};
use crate::response::history::History;
use crate::response::step::{simulate, Start};

/// Run-in discarded before the evaluation window of a track run [s] (SPEC §2.3): 10 s or five
/// times the slowest mode's decay time, whichever is longer.
pub fn run_in_s(vehicle: &Vehicle) -> f64 {
    let (_, decay) = eigen_limits(vehicle);
    (5.0 * decay).max(10.0)
}

/// The seed experiment (SPEC §2.3): `signal` on wheelsets 1 and 2 from rest, `duration` [s]
/// at `dt` [s] (the paper: 20 s at 1 ms).
pub fn seed_run(
    vehicle: &Vehicle,
    signal: crate::excitation::inputs::SeedSignal,
    dt: f64,
    duration: f64,
) -> Result<History> {
    let n = step_count(duration, dt)?;
    check_dt(vehicle, dt, None)?;
    simulate(vehicle, &WheelInput::seed(signal), dt, n, Start::Rest)
}

/// A run over a synthetic track (SPEC §2.3).
#[derive(Debug, Clone, PartialEq)]
pub struct TrackRun {
    /// Speed [m/s].
    pub speed: f64,
    /// Track spectrum.
    pub spectrum: crate::excitation::spectrum::TrackSpectrum,
    /// Wavelength band (the spectrum is zero outside).
    pub band: crate::excitation::spectrum::WavelengthBand,
    /// Time step [s].
    pub dt: f64,
    /// Evaluation window [s] (the run-in of [`run_in_s`] comes first).
    pub duration: f64,
    /// Generator seed.
    pub seed: u64,
    /// Number of synthesis bins (≥ 4096).
    pub bins: usize,
}

/// Synthesises the profile of a [`TrackRun`]: grid spacing λ_min/20, long enough for the
/// wheelbase, the run-in and the evaluation window.
pub fn synthesize_track(vehicle: &Vehicle, run: &TrackRun) -> Result<crate::excitation::inputs::Profile> {
    let (lo, hi) = run.band.omega_range();
    let dx = run.band.min_m / 20.0;
    let total = run_in_s(vehicle) + run.duration;
    let length = vehicle.wheelset_lags()[3] + run.speed * total + 4.0 * dx;
    let spectrum = &run.spectrum;
    crate::excitation::inputs::synthesize_profile(&|w| spectrum.spatial_psd(w), lo, hi, run.bins, length, dx, run.seed)
}

/// The longest duration [s] (whole steps of `dt`) a profile allows at `speed` [m/s] after the
/// run-in of [`run_in_s`]: the last wheelset must stay on the profile. An error names the
/// shortfall in metres when not even one step fits.
pub fn profile_duration(
    vehicle: &Vehicle,
    profile: &crate::excitation::inputs::Profile,
    speed: f64,
    dt: f64,
) -> Result<f64> {
    let run_in = (run_in_s(vehicle) / dt).ceil() * dt;
    let (x0, x1) = profile.range();
    let avail = (x1 - x0 - vehicle.wheelset_lags()[3]) / speed - run_in;
    let d = (avail / dt).floor() * dt;
    if d < dt {
        return Err(crate::error::Error::Unsupported(format!(
            "the profile is too short for the run-in of {run_in:.2} s at {:.1} km/h: shortfall {:.3} m",
            speed * 3.6,
            (dt - avail) * speed
        )));
    }
    Ok(d)
}

/// Runs the vehicle over a profile at `speed` [m/s] from static equilibrium: a run-in of
/// [`run_in_s`] (rounded up to whole steps) then `duration` [s]; `lambda_min` [m] sets the
/// track limit of dt_max. The history holds the run-in (`eval_start`, `t0 < 0`).
pub fn profile_run(
    vehicle: &Vehicle,
    profile: &crate::excitation::inputs::Profile,
    speed: f64,
    lambda_min: f64,
    dt: f64,
    duration: f64,
) -> Result<History> {
    crate::error::require_positive("speed", speed)?;
    let n_eval = step_count(duration, dt)?;
    check_dt(vehicle, dt, Some((lambda_min, speed)))?;
    let n_run = (run_in_s(vehicle) / dt).ceil() as usize;
    let n = n_run + n_eval;
    let z = profile.sample_wheelsets(speed, vehicle.wheelset_lags(), dt, n)?;
    let mut h = simulate(vehicle, &WheelInput::Sampled { z }, dt, n, Start::Equilibrium)?;
    h.eval_start = n_run;
    h.t0 = -(n_run as f64) * dt;
    Ok(h)
}

/// Synthesises the track of `run` and runs the vehicle over it ([`profile_run`]).
pub fn track_run(vehicle: &Vehicle, run: &TrackRun) -> Result<History> {
    step_count(run.duration, run.dt)?;
    check_dt(vehicle, run.dt, Some((run.band.min_m, run.speed)))?;
    let p = synthesize_track(vehicle, run)?;
    profile_run(vehicle, &p, run.speed, run.band.min_m, run.dt, run.duration)
}
