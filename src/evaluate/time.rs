//! The time-domain objective (issue 5), beside the frequency-domain `evaluate` of its parent:
//! a [`TimeScenario`] prepared once (input samples, run-in, comfort filters and window FFT) and
//! [`time_evaluate`], which simulates one design on it and returns its time-domain indices over
//! the evaluation window, with a [`TimeStatus`] instead of an error for designs that cannot be
//! evaluated. A vehicle with a flexible body (SPEC §9) is evaluated on the 7-DOF model (the
//! indices at the centre and ±l_c include the bending, dt_max covers the bending mode); one with
//! SPEC §10's suspension elements on the first-order system with the branch states (dt_max and
//! the run-in from its eigenvalues, the branch roots included; wheel loads with the primary
//! branch forces).

use crate::comfort::time_domain::TimeIndexer;
use crate::error::Result;
use crate::excitation::inputs::WheelInput;
use crate::model::{Suspension, Vehicle};
use crate::response::discretise::{check_dt, dt_max, step_count};
use crate::response::runs::{run_in_s, TrackRun};
use crate::response::step::{simulate, Start};

/// The input of a time-domain objective scenario ([`TimeScenario`]).
#[derive(Debug, Clone, PartialEq)]
pub enum TimeInput {
    /// The seed sine (SPEC §2.3) on wheelsets 1 and 2, from rest, no run-in.
    Sine,
    /// The seed random input (SPEC §2.3, the scenario's seed) on wheelsets 1 and 2, from rest,
    /// no run-in.
    Random,
    /// A synthetic track (SPEC §2.3, the scenario's seed) at `speed`, from static equilibrium,
    /// after a run-in.
    Track {
        /// Speed [m/s].
        speed: f64,
        /// Track spectrum.
        spectrum: crate::excitation::spectrum::TrackSpectrum,
        /// Wavelength band (the spectrum is zero outside).
        band: crate::excitation::spectrum::WavelengthBand,
        /// Number of synthesis bins (≥ 4096).
        bins: usize,
    },
}

impl TimeInput {
    /// Name as on the command line (`sine`, `random`, `track`).
    pub fn name(&self) -> &'static str {
        match self {
            TimeInput::Sine => "sine",
            TimeInput::Random => "random",
            TimeInput::Track { .. } => "track",
        }
    }
}

/// A time-domain scenario prepared once for many [`time_evaluate`] calls: the vehicle geometry
/// (each design replaces its suspension), the input, duration, step and seed, the wheelset
/// input samples (a synthetic track is synthesised and sampled here, once) and the comfort
/// filters and window FFT (they depend on dt only). The discretised vehicle depends on the
/// design and is computed per evaluation.
///
/// Determinism: the same scenario and design give the same bits. For track inputs the run-in
/// is fixed when the scenario is prepared (twice the baseline's SPEC §2.3 run-in, at least
/// 20 s), so every design sees the same stretch of track in its evaluation window and the
/// objective does not jump when a design's own run-in would change by a step; a design whose
/// own run-in (10 s or five slowest decay times) is longer is flagged
/// ([`TimeEvaluation::run_in_sufficient`]).
#[derive(Debug, Clone)]
pub struct TimeScenario {
    vehicle: Vehicle,
    input: TimeInput,
    duration: f64,
    dt: f64,
    seed: u64,
    wheel_input: WheelInput,
    start: Start,
    n_run: usize,
    n_eval: usize,
    indexer: TimeIndexer,
}

impl TimeScenario {
    /// Prepares `input` on `vehicle` (geometry and baseline design) for `duration` [s] at
    /// `dt` [s] with generator `seed`. Errors for bad input: duration ≤ 0 or not a multiple of
    /// dt, dt ≤ 0 or above the baseline's dt_max, dt not dividing 0.1 s (random), a bad band
    /// or bin count (track).
    pub fn prepare(vehicle: &Vehicle, input: TimeInput, duration: f64, dt: f64, seed: u64) -> Result<TimeScenario> {
        let vehicle = vehicle.clone().validated()?;
        let n_eval = step_count(duration, dt)?;
        let indexer = TimeIndexer::new(dt)?;
        let (wheel_input, start, n_run) = match &input {
            TimeInput::Sine => (WheelInput::seed(crate::excitation::inputs::SeedSignal::Sine), Start::Rest, 0),
            TimeInput::Random => {
                (WheelInput::seed(crate::excitation::inputs::SeedSignal::Random { seed }), Start::Rest, 0)
            }
            TimeInput::Track { speed, spectrum, band, bins } => {
                crate::error::require_positive("speed", *speed)?;
                check_dt(&vehicle, dt, Some((band.min_m, *speed)))?;
                let run_in = (2.0 * run_in_s(&vehicle)).max(20.0);
                let n_run = (run_in / dt).ceil() as usize;
                let run = TrackRun {
                    speed: *speed,
                    spectrum: spectrum.clone(),
                    band: *band,
                    dt,
                    duration: n_run as f64 * dt + duration,
                    seed,
                    bins: *bins,
                };
                let (lo, hi) = band.omega_range();
                let dx = band.min_m / 20.0;
                let length = vehicle.wheelset_lags()[3] + speed * run.duration + 4.0 * dx;
                let profile = crate::excitation::inputs::synthesize_profile(
                    &|w| spectrum.spatial_psd(w),
                    lo,
                    hi,
                    *bins,
                    length,
                    dx,
                    seed,
                )?;
                let z = profile.sample_wheelsets(*speed, vehicle.wheelset_lags(), dt, n_run + n_eval)?;
                (WheelInput::Sampled { z }, Start::Equilibrium, n_run)
            }
        };
        wheel_input.check_grid(dt, n_run + n_eval)?;
        check_dt(&vehicle, dt, None)?;
        Ok(TimeScenario { vehicle, input, duration, dt, seed, wheel_input, start, n_run, n_eval, indexer })
    }

    /// The input.
    pub fn input(&self) -> &TimeInput {
        &self.input
    }

    /// Evaluation window [s].
    pub fn duration(&self) -> f64 {
        self.duration
    }

    /// Time step [s].
    pub fn dt(&self) -> f64 {
        self.dt
    }

    /// Generator seed (random input and track synthesis).
    pub fn seed(&self) -> u64 {
        self.seed
    }

    /// Run-in before the evaluation window [s] (0 for the seed inputs).
    pub fn run_in_s(&self) -> f64 {
        self.n_run as f64 * self.dt
    }

    /// One line for reports: the domain and the resolved time-domain scenario.
    pub fn describe(&self) -> String {
        let what = match &self.input {
            TimeInput::Sine => "seed sine 0.01 m at 1 Hz on wheelsets 1-2 from rest".to_string(),
            TimeInput::Random => {
                format!("seed random 0.01 m held 0.1 s on wheelsets 1-2 from rest, seed {}", self.seed)
            }
            TimeInput::Track { speed, spectrum, band, bins } => format!(
                "synthetic track {} (wavelengths {}-{} m, {bins} bins, seed {}) at {:.1} km/h, run-in {:.3} s",
                spectrum.name(),
                band.min_m,
                band.max_m,
                self.seed,
                speed * 3.6,
                self.run_in_s()
            ),
        };
        format!("time domain: {what}; {} s evaluated at dt = {} s", self.duration, self.dt)
    }
}

/// Why a time-domain evaluation has no finite result.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum TimeStatus {
    /// Evaluated.
    Ok,
    /// A design parameter is not finite and > 0.
    InvalidDesign,
    /// The scenario's dt exceeds this design's dt_max [s] (SPEC §2.3).
    StepTooLarge {
        /// dt_max of the design [s].
        dt_max: f64,
    },
}

/// The time-domain outputs of one design on a [`TimeScenario`] (NaN when `status` is not
/// [`TimeStatus::Ok`]).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct TimeEvaluation {
    /// Outcome.
    pub status: TimeStatus,
    /// W_z from the B_v-filtered rms (`wz`) at centre, front (+l_c), rear (−l_c) [-].
    pub wz: [f64; 3],
    /// Seed form 4.42 · a_rms^0.3 at the three points [-].
    pub wz_seed: [f64; 3],
    /// Unweighted rms acceleration at the three points [m/s²].
    pub a_rms: [f64; 3],
    /// ISO 2631-1 a_w (Wk) at the three points [m/s²].
    pub aw_wk: [f64; 3],
    /// σ of the secondary strokes front, rear [m].
    pub secondary_stroke_sigma: [f64; 2],
    /// σ of the primary strokes, wheelsets 1–4 [m].
    pub primary_stroke_sigma: [f64; 4],
    /// σ of the dynamic wheel loads (suspension part), wheelsets 1–4 [N].
    pub wheel_load_sigma: [f64; 4],
    /// 3σ dynamic wheel load / Q₀, wheelsets 1–4 [-].
    pub wheel_load_ratio_3sigma: [f64; 4],
    /// False when the design's own SPEC §2.3 run-in is longer than the scenario's (track only).
    pub run_in_sufficient: bool,
}

impl TimeEvaluation {
    fn nan(status: TimeStatus) -> TimeEvaluation {
        let n = f64::NAN;
        TimeEvaluation {
            status,
            wz: [n; 3],
            wz_seed: [n; 3],
            a_rms: [n; 3],
            aw_wk: [n; 3],
            secondary_stroke_sigma: [n; 2],
            primary_stroke_sigma: [n; 4],
            wheel_load_sigma: [n; 4],
            wheel_load_ratio_3sigma: [n; 4],
            run_in_sufficient: false,
        }
    }

    /// Largest secondary stroke σ [m].
    pub fn max_secondary_stroke_sigma(&self) -> f64 {
        self.secondary_stroke_sigma.iter().copied().fold(f64::NEG_INFINITY, f64::max)
    }

    /// Largest primary stroke σ [m].
    pub fn max_primary_stroke_sigma(&self) -> f64 {
        self.primary_stroke_sigma.iter().copied().fold(f64::NEG_INFINITY, f64::max)
    }

    /// Largest 3σ wheel-load ratio [-].
    pub fn max_wheel_load_ratio(&self) -> f64 {
        self.wheel_load_ratio_3sigma.iter().copied().fold(f64::NEG_INFINITY, f64::max)
    }

    /// True when evaluated and every output is finite.
    pub fn is_finite(&self) -> bool {
        self.status == TimeStatus::Ok
            && self
                .wz
                .iter()
                .chain(&self.wz_seed)
                .chain(&self.a_rms)
                .chain(&self.aw_wk)
                .chain(&self.secondary_stroke_sigma)
                .chain(&self.primary_stroke_sigma)
                .chain(&self.wheel_load_sigma)
                .all(|x| x.is_finite())
    }
}

/// Simulates `design` on the prepared scenario and returns its time-domain indices over the
/// evaluation window (deterministic: same scenario and design, same bits). Never an error: a
/// design that is not valid or whose dt_max is below the scenario's dt gives NaN outputs and a
/// [`TimeStatus`] saying why.
pub fn time_evaluate(design: &Suspension, ts: &TimeScenario) -> TimeEvaluation {
    // The design's c2r (SPEC §10, a design variable with an air spring) goes into the elements.
    let v = ts.vehicle.with_suspension(*design);
    if !design.is_valid() || v.elements.validated().is_err() {
        return TimeEvaluation::nan(TimeStatus::InvalidDesign);
    }
    let limit = match &ts.input {
        TimeInput::Track { speed, band, .. } => dt_max(&v, Some((band.min_m, *speed))),
        _ => dt_max(&v, None),
    };
    if limit.is_nan() || ts.dt > limit * (1.0 + 1e-12) {
        return TimeEvaluation::nan(TimeStatus::StepTooLarge { dt_max: limit });
    }
    let n = ts.n_run + ts.n_eval;
    let mut h = match simulate(&v, &ts.wheel_input, ts.dt, n, ts.start) {
        Ok(h) => h,
        Err(_) => return TimeEvaluation::nan(TimeStatus::StepTooLarge { dt_max: limit }),
    };
    h.eval_start = ts.n_run;
    h.t0 = -(ts.n_run as f64) * ts.dt;
    let Ok(t) = ts.indexer.objective_indices(&h) else {
        return TimeEvaluation::nan(TimeStatus::InvalidDesign);
    };
    let run_in_sufficient = match ts.input {
        TimeInput::Track { .. } => run_in_s(&v) <= ts.run_in_s() + 1e-12,
        _ => true,
    };
    TimeEvaluation {
        status: TimeStatus::Ok,
        wz: t.points.map(|p| p.wz),
        wz_seed: t.points.map(|p| p.wz_seed),
        a_rms: t.points.map(|p| p.a_rms),
        aw_wk: t.points.map(|p| p.aw_wk),
        secondary_stroke_sigma: t.secondary_stroke_sigma,
        primary_stroke_sigma: t.primary_stroke_sigma,
        wheel_load_sigma: t.wheel_load_sigma,
        wheel_load_ratio_3sigma: t.wheel_load_ratio_3sigma,
        run_in_sufficient,
    }
}
