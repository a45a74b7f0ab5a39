//! Plausibility checks of the inputs, without running them (`rideopt check FILE...`,
//! `rideopt sweep --dry-run`): what kind of file a text is, what a vehicle, a sweep plan, a
//! tabulated track spectrum or a measured profile holds, and warnings where a value lies
//! outside the range railway vehicles and tracks have, most often because of a unit (a mass in
//! t typed for kg, a stiffness in kN/m for N/m). The checks are warnings, never errors: an
//! unusual vehicle may be meant. Nothing here reads a file or a clock; the caller passes the
//! texts and the measured costs of a few evaluations ([`Sample`]).
//!
//! The typical ranges (the [`RANGES`] table, [`BODY_BOUNCE_HZ`], [`BOGIE_MODE_HZ`]) bracket
//! passenger vehicles from light regional coaches to double-deck and high-speed cars with room
//! to spare (the compiled-in trains sit well inside them); the frequency bands are the ones
//! suspension design aims for: body bounce 0.4–2.5 Hz (below it motion sickness, above it the
//! ride hardens), bogie modes 3–20 Hz.

use crate::config::Train;
use crate::error::{Error, Result};
use crate::evaluate::{evaluate, Scenario, ScenarioSpec};
use crate::excitation::inputs::Profile;
use crate::excitation::spectrum::{TrackSpectrum, WavelengthBand};
use crate::model::modal::{kind, modes};
use crate::sweep::layout::Param;
use crate::sweep::Plan;

/// Typical undamped body-bounce frequency of a railway vehicle [Hz].
pub const BODY_BOUNCE_HZ: (f64, f64) = (0.4, 2.5);
/// Typical undamped bogie bounce and pitch frequencies [Hz].
pub const BOGIE_MODE_HZ: (f64, f64) = (3.0, 20.0);
/// Above this 3σ dynamic wheel load / static wheel load the wheel lifts off (for 0.1 % of the
/// time under Gaussian response) [-].
pub const WHEEL_LOAD_RATIO_MAX: f64 = 1.0;

/// A typical range of one input quantity, and the larger unit it is mistaken for.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Range {
    /// The key as in vehicle files (and plan `[vars]`).
    pub key: &'static str,
    /// What it is.
    pub what: &'static str,
    /// Lowest typical value [SI].
    pub lo: f64,
    /// Highest typical value [SI].
    pub hi: f64,
    /// The SI unit.
    pub unit: &'static str,
    /// The unit 1000 times larger that a value below the range was probably typed in.
    pub kilo_unit: &'static str,
}

/// The typical ranges of the vehicle parameters (per element for the suspension).
pub const RANGES: [Range; 8] = [
    Range { key: "m_c", what: "car-body mass", lo: 10e3, hi: 80e3, unit: "kg", kilo_unit: "t" },
    Range { key: "m_b", what: "bogie mass", lo: 1e3, hi: 10e3, unit: "kg", kilo_unit: "t" },
    Range { key: "m_w", what: "wheelset mass", lo: 500.0, hi: 3e3, unit: "kg", kilo_unit: "t" },
    Range { key: "k1z", what: "primary stiffness per wheelset", lo: 1e5, hi: 1e7, unit: "N/m", kilo_unit: "kN/m" },
    Range { key: "c1z", what: "primary damping per wheelset", lo: 1e3, hi: 2e5, unit: "N s/m", kilo_unit: "kN s/m" },
    Range { key: "k2z", what: "secondary stiffness per bogie", lo: 5e4, hi: 5e6, unit: "N/m", kilo_unit: "kN/m" },
    Range { key: "c2z", what: "secondary damping per bogie", lo: 1e3, hi: 2e5, unit: "N s/m", kilo_unit: "kN s/m" },
    Range { key: "bending_hz", what: "body bending frequency", lo: 5.0, hi: 25.0, unit: "Hz", kilo_unit: "" },
];

/// Typical radius of gyration √(I/m) of the car body in pitch [m] (about a third of its
/// length for a uniform body of 20–30 m).
const BODY_GYRATION_M: (f64, f64) = (3.0, 12.0);
/// Typical radius of gyration √(I/m) of a bogie in pitch [m] (about half its wheelbase).
const BOGIE_GYRATION_M: (f64, f64) = (0.4, 2.0);

/// The range of `key` in [`RANGES`].
pub fn range(key: &str) -> Option<&'static Range> {
    RANGES.iter().find(|r| r.key == key)
}

/// The warning for a value `[lo_v, hi_v]` (one value: `lo_v == hi_v`) of `name` outside the
/// typical range of `r`, or `None` when it overlaps the range.
fn range_warning(name: &str, lo_v: f64, hi_v: f64, r: &Range) -> Option<String> {
    if hi_v >= r.lo && lo_v <= r.hi {
        return None;
    }
    let shown = if lo_v.to_bits() == hi_v.to_bits() { fmt(lo_v) } else { format!("{}-{}", fmt(lo_v), fmt(hi_v)) };
    let typical = format!("typical {} {}-{} {}", r.what, fmt(r.lo), fmt(r.hi), r.unit);
    let kilo = !r.kilo_unit.is_empty() && hi_v < r.lo && hi_v * 1e3 >= r.lo && lo_v * 1e3 <= r.hi;
    Some(if kilo {
        format!(
            "{name} = {shown} {} looks like {} typed for {} ({shown} {} = {} {}; {typical})",
            r.unit,
            r.kilo_unit,
            r.unit,
            r.kilo_unit,
            if lo_v.to_bits() == hi_v.to_bits() {
                fmt(lo_v * 1e3)
            } else {
                format!("{}-{}", fmt(lo_v * 1e3), fmt(hi_v * 1e3))
            },
            r.unit
        )
    } else {
        format!("{name} = {shown} {} is outside the {typical}", r.unit)
    })
}

/// Four significant digits without trailing zeros (1.5e5 → "150000", 0.0001234 → "0.0001234").
fn fmt(x: f64) -> String {
    if x == 0.0 || !x.is_finite() {
        return format!("{x}");
    }
    let mag = x.abs().log10().floor() as i32;
    if !(-4..=7).contains(&mag) {
        return format!("{x:.3e}");
    }
    let d = (3 - mag).max(0) as usize;
    let s = format!("{x:.d$}");
    if s.contains('.') {
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    } else {
        s
    }
}

/// What a vehicle is and what looks wrong about it.
#[derive(Debug, Clone, PartialEq)]
pub struct VehicleCheck {
    /// The undamped body-bounce frequency [Hz].
    pub body_bounce_hz: f64,
    /// The lowest and highest undamped bogie bounce or pitch frequency [Hz].
    pub bogie_hz: (f64, f64),
    /// The largest 3σ dynamic wheel load / Q₀ on the default scenario [-].
    pub wheel_load_ratio: f64,
    /// W_z at the body centre on the default scenario [-].
    pub wz_centre: f64,
    /// The default scenario in words ("300 km/h, german-low, 1-150 m").
    pub scenario: String,
    /// The warnings (empty: nothing implausible).
    pub warnings: Vec<String>,
    /// The first computed figure that is not finite (an output of the default scenario's
    /// evaluation, else a mode frequency), named, with its value and unit ("inf Hz"); `None`
    /// when all are finite.
    pub non_finite: Option<(String, String)>,
}

/// What `check` says of a figure that is not finite: the input lies beyond the model's
/// numerical range (the wording of `analyze`).
const BEYOND: &str =
    "not finite; an input (vehicle parameter, speed or track spectrum) lies beyond the model's numerical range";

impl VehicleCheck {
    /// `Err` naming the first figure that is not finite (`who`: "train thalys"), since a
    /// check of such a vehicle would present inf or NaN as a result.
    pub fn require_finite(&self, who: &str) -> Result<()> {
        match &self.non_finite {
            None => Ok(()),
            Some((name, x)) => {
                Err(Error::Unsupported(format!("the {name} of {who} is {x} at {}: {BEYOND}", self.scenario)))
            }
        }
    }
}

/// The parameter warnings of a vehicle (masses, inertias, suspension values), with `prefix`
/// before each key (`vehicle.` in a vehicle file).
fn parameter_warnings(train: &Train, prefix: &str) -> Vec<String> {
    let v = &train.vehicle;
    let s = v.suspension;
    let mut values =
        vec![("m_c", v.m_c), ("m_b", v.m_b), ("k1z", s.k1z), ("c1z", s.c1z), ("k2z", s.k2z), ("c2z", s.c2z)];
    values.extend(v.m_w.map(|m| ("m_w", m)));
    let mut out: Vec<String> =
        values.iter().filter_map(|&(key, x)| range_warning(&format!("{prefix}{key}"), x, x, range(key)?)).collect();
    for (key, i, m, (lo, hi), what) in
        [("i_c", v.i_c, v.m_c, BODY_GYRATION_M, "car body"), ("i_b", v.i_b, v.m_b, BOGIE_GYRATION_M, "bogie")]
    {
        let r = (i / m).sqrt();
        if !(lo..=hi).contains(&r) {
            let hint = if r < lo && (i * 1e3 / m).sqrt() >= lo { " (I in t m^2 typed for kg m^2?)" } else { "" };
            out.push(format!(
                "{prefix}{key} = {} kg m^2 gives a {what} pitch radius of gyration sqrt(I/m) = {} m, outside the typical {}-{} m{hint}",
                fmt(i),
                fmt(r),
                lo,
                hi
            ));
        }
    }
    out
}

/// The frequency and wheel-load facts of a vehicle at its baseline suspension, evaluated on
/// the default scenario (SPEC §4: service speed, german-low, wavelengths 1–150 m), with the
/// warnings of `parameter_warnings` and the frequency and wheel-load ranges.
pub fn vehicle(train: &Train, prefix: &str) -> Result<VehicleCheck> {
    let v = &train.vehicle;
    let m = modes(v);
    let body_bounce_hz = m.body_bounce_hz();
    let bogie: Vec<f64> = m
        .undamped
        .iter()
        .filter(|u| {
            [
                kind::BOGIE_BOUNCE_IN_PHASE,
                kind::BOGIE_BOUNCE_ANTI_PHASE,
                kind::BOGIE_PITCH_FRONT,
                kind::BOGIE_PITCH_REAR,
            ]
            .contains(&u.kind)
        })
        .map(|u| u.freq_hz)
        .collect();
    let bogie_hz = (bogie.iter().copied().fold(f64::INFINITY, f64::min), bogie.iter().copied().fold(0.0, f64::max));
    let spec = ScenarioSpec {
        speed: train.service_speed,
        spectrum: TrackSpectrum::named("german-low")?,
        band: WavelengthBand::new(1.0, 150.0)?,
        box_lo: 0.5,
        box_hi: 2.0,
        param_box: None,
        bending_hz_range: None,
    };
    let sc = Scenario::prepare(v, &spec)?;
    let e = evaluate(&v.suspension, &sc);
    let wheel_load_ratio = e.max_wheel_load_ratio();
    let mut warnings = parameter_warnings(train, prefix);
    if !(BODY_BOUNCE_HZ.0..=BODY_BOUNCE_HZ.1).contains(&body_bounce_hz) {
        warnings.push(format!(
            "body bounce {} Hz is outside the typical {}-{} Hz (check m_c and k2z)",
            fmt(body_bounce_hz),
            BODY_BOUNCE_HZ.0,
            BODY_BOUNCE_HZ.1
        ));
    }
    for u in m.undamped.iter().filter(|u| bogie.contains(&u.freq_hz)) {
        if !(BOGIE_MODE_HZ.0..=BOGIE_MODE_HZ.1).contains(&u.freq_hz) {
            warnings.push(format!(
                "{} {} Hz is outside the typical {}-{} Hz of bogie modes (check m_b, i_b, k1z)",
                u.kind,
                fmt(u.freq_hz),
                BOGIE_MODE_HZ.0,
                BOGIE_MODE_HZ.1
            ));
        }
    }
    if wheel_load_ratio.is_nan() || wheel_load_ratio > WHEEL_LOAD_RATIO_MAX {
        warnings.push(format!(
            "3 sigma dynamic wheel load / static wheel load = {} > {WHEEL_LOAD_RATIO_MAX} on the default scenario: the wheels would lift off (check the masses)",
            fmt(wheel_load_ratio)
        ));
    }
    let frequencies = [("body bounce", body_bounce_hz)]
        .into_iter()
        .chain(m.undamped.iter().map(|u| (u.kind, u.freq_hz)))
        .chain([("lowest bogie mode", bogie_hz.0), ("highest bogie mode", bogie_hz.1)]);
    let non_finite = e.first_non_finite().map(|(name, x)| (name, format!("{x}"))).or_else(|| {
        frequencies
            .into_iter()
            .find(|(_, x)| !x.is_finite())
            .map(|(name, x)| (format!("{name} frequency"), format!("{x} Hz")))
    });
    Ok(VehicleCheck {
        body_bounce_hz,
        bogie_hz,
        wheel_load_ratio,
        wz_centre: e.points[0].wz,
        // A flexible body says which f_b it was checked at (a plan varying bending_hz checks
        // its trains at the range's lowest value); a vehicle with suspension elements (SPEC §10)
        // names them.
        scenario: format!(
            "{} km/h, german-low, 1-150 m{}{}",
            fmt(train.service_speed_kmh()),
            v.flex.map_or(String::new(), |f| format!(", flexible body f_b {} Hz", fmt(f.bending_hz))),
            if v.elements.is_ideal() { String::new() } else { format!(", {}", v.elements.describe()) }
        ),
        warnings,
        non_finite,
    })
}

/// What a sweep plan would run and what looks wrong about it.
#[derive(Debug, Clone, PartialEq)]
pub struct PlanCheck {
    /// The plan's name (its results folder under results/).
    pub name: String,
    /// Sampling method.
    pub method: &'static str,
    /// Trains, speeds and tracks of the plan (counts).
    pub trains: usize,
    /// Distinct speeds.
    pub speeds: usize,
    /// Tracks.
    pub tracks: usize,
    /// Scenarios (train × speed × track).
    pub scenarios: usize,
    /// Designs per scenario.
    pub designs: u64,
    /// Cases (scenarios × designs).
    pub cases: u64,
    /// Columns of cases.csv.
    pub columns: usize,
    /// The vehicle checks of the plan's trains (key, check).
    pub vehicles: Vec<(String, VehicleCheck)>,
    /// Warnings on the plan's own values (variable ranges).
    pub warnings: Vec<String>,
    /// How many of the plan's notes ([`Plan::notes`], its trains' included) are warnings
    /// ([`warning_notes`]); the caller prints the notes themselves.
    pub note_warnings: usize,
    /// The frequency nodes of the plan's first scenarios; `None` when none could be prepared.
    pub nodes: Option<NodeCount>,
}

/// How many of a plan's scenarios [`plan`] prepares to count their frequency nodes.
pub const NODE_SCENARIOS: usize = 16;

/// The frequency nodes per case of a plan's scenarios (SPEC §4: each scenario's grid is refined
/// for the designs the plan can produce), over the first [`NODE_SCENARIOS`] of them.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NodeCount {
    /// Fewest nodes of a scenario counted.
    pub min: usize,
    /// Most nodes of a scenario counted.
    pub max: usize,
    /// Scenarios counted (those prepared; at most [`NODE_SCENARIOS`]).
    pub counted: usize,
}

impl NodeCount {
    /// The node counts of the first [`NODE_SCENARIOS`] scenarios of `plan` that prepare.
    fn of(plan: &Plan) -> Option<NodeCount> {
        let counts: Vec<usize> = (0..plan.scenarios.len().min(NODE_SCENARIOS))
            .filter_map(|s| Scenario::prepare(&plan.train_of(s).vehicle, &plan.scenario_spec(s)).ok())
            .map(|sc| sc.node_count())
            .collect();
        Some(NodeCount { min: *counts.iter().min()?, max: *counts.iter().max()?, counted: counts.len() })
    }
}

/// How many of `notes` (`note: …` or `warning: …`, as [`Train::notes`] and [`Plan::notes`]) are
/// warnings: a summary counts these with the check's own warnings, never a `note:`.
pub fn warning_notes(notes: &[String]) -> usize {
    notes.iter().filter(|n| n.starts_with("warning:")).count()
}

/// Checks a plan: its size and the ranges of its variables (a range entirely outside the
/// typical one, e.g. `c1z` 10–100 N s/m typed in kN s/m), and each train as [`vehicle`].
pub fn plan(plan: &Plan) -> Result<PlanCheck> {
    let mut warnings = Vec::new();
    for v in &plan.vars {
        let key = v.var.name();
        let r = match v.var {
            Param::Suspension(_) => range(key),
            Param::BendingHz => range("bending_hz"),
        };
        if let Some(w) = r.and_then(|r| range_warning(&format!("vars.{key}"), v.min, v.max, r)) {
            warnings.push(w);
        }
    }
    let mut speeds: Vec<u64> = plan.scenarios.iter().map(|s| s.speed_kmh.to_bits()).collect();
    speeds.sort_unstable();
    speeds.dedup();
    let vehicles = plan.trains.iter().map(|t| Ok((t.key.clone(), vehicle(t, "")?))).collect::<Result<Vec<_>>>()?;
    Ok(PlanCheck {
        name: plan.file.name.clone(),
        method: plan.file.method.name(),
        trains: plan.trains.len(),
        speeds: speeds.len(),
        tracks: plan.tracks.len(),
        scenarios: plan.scenarios.len(),
        designs: plan.designs,
        cases: plan.total(),
        columns: plan.layout().len(),
        vehicles,
        warnings,
        note_warnings: warning_notes(&plan.notes),
        nodes: NodeCount::of(plan),
    })
}

impl PlanCheck {
    /// `Err` naming the first train with a figure that is not finite
    /// ([`VehicleCheck::require_finite`]).
    pub fn require_finite(&self) -> Result<()> {
        self.vehicles.iter().try_for_each(|(key, v)| v.require_finite(&format!("train {key}")))
    }
}

/// Costs measured on a few cases of a plan (by the caller, with a clock).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sample {
    /// Wall time to prepare one scenario [s].
    pub prepare_s: f64,
    /// Wall time per case on one thread, after the scenario is prepared [s].
    pub case_s: f64,
    /// Bytes of one row (a cases.csv line with its break, or a Parquet part's bytes per row).
    pub row_bytes: f64,
    /// Bytes of each file besides its rows (cases.csv's header, a part's footer and headers).
    pub file_bytes: f64,
}

/// What a sweep would cost.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Estimate {
    /// Wall time [s] on `threads` threads.
    pub seconds: f64,
    /// Size of the rows on disk [bytes].
    pub bytes: f64,
    /// Files the rows go to: `None` for cases.csv, the number of Parquet parts.
    pub parts: Option<u64>,
    /// Threads assumed.
    pub threads: usize,
    /// Cases estimated (a shard's, or the whole plan's).
    pub cases: u64,
    /// Columns of the rows written.
    pub columns: usize,
}

/// The cost of `cases` cases over `scenarios` scenarios on `threads` threads from a
/// [`Sample`]: every scenario prepared once, the cases shared by the threads (the pipeline
/// keeps them busy), one row of `columns` columns each plus each file's own bytes, into
/// cases.csv (`parts` `None`) or that many Parquet parts.
pub fn estimate(
    sample: &Sample,
    scenarios: usize,
    cases: u64,
    parts: Option<u64>,
    columns: usize,
    threads: usize,
) -> Estimate {
    let threads = threads.max(1);
    let cpu = sample.prepare_s * scenarios as f64 + sample.case_s * cases as f64;
    let files = parts.unwrap_or(1) as f64;
    Estimate {
        seconds: cpu / threads as f64,
        bytes: sample.file_bytes * files + sample.row_bytes * cases as f64,
        parts,
        threads,
        cases,
        columns,
    }
}

/// What a tabulated spectrum or a measured profile holds, and what looks wrong about it.
#[derive(Debug, Clone, PartialEq)]
pub struct TrackCheck {
    /// The facts, one line each.
    pub facts: Vec<String>,
    /// The warnings.
    pub warnings: Vec<String>,
}

/// Typical profile rms of a railway track over the wavelengths 1–150 m [m] (SPEC §2.2:
/// german-low 2.9 mm … FRA class 1 about 26 mm, with room on both sides).
const PROFILE_RMS_M: (f64, f64) = (0.5e-3, 50e-3);

/// `Err` when the figure `what` of a track file, `x` in `unit` (shown as `x * scale`), is
/// not finite: one of its values (`input`) lies beyond the model's numerical range.
fn require_finite(what: &str, x: f64, scale: f64, unit: &str, input: &str) -> Result<()> {
    if x.is_finite() {
        return Ok(());
    }
    Err(Error::Unsupported(format!(
        "the {what} is {} {unit}: not finite; {input} lies beyond the model's numerical range",
        x * scale
    )))
}

fn rms_warning(what: &str, rms: f64) -> Option<String> {
    if (PROFILE_RMS_M.0..=PROFILE_RMS_M.1).contains(&rms) {
        return None;
    }
    let hint = if rms > PROFILE_RMS_M.1 { " (values in mm typed for m?)" } else { "" };
    Some(format!(
        "{what} rms {} mm is outside the typical {}-{} mm of railway track{hint}",
        fmt(rms * 1e3),
        PROFILE_RMS_M.0 * 1e3,
        PROFILE_RMS_M.1 * 1e3
    ))
}

/// Checks a tabulated spectrum: its wavelength range, whether it covers the default band
/// 1–150 m, and the profile rms over the band it covers; `Err` when one of these is not finite
/// (a spatial frequency or a PSD value beyond the model's numerical range).
pub fn spectrum(ts: &TrackSpectrum) -> Result<TrackCheck> {
    let mut facts = Vec::new();
    let mut warnings = Vec::new();
    if let TrackSpectrum::Tabulated { omega, .. } = ts {
        let (lo, hi) = (omega[0], omega[omega.len() - 1]);
        let (l_min, l_max) = (2.0 * std::f64::consts::PI / hi, 2.0 * std::f64::consts::PI / lo);
        require_finite("longest wavelength", l_max, 1.0, "m", "the lowest spatial frequency")?;
        facts.push(format!(
            "{} rows, Omega {}-{} rad/m (wavelengths {}-{} m)",
            omega.len(),
            fmt(lo),
            fmt(hi),
            fmt(l_min),
            fmt(l_max)
        ));
        let default = WavelengthBand::new(1.0, 150.0).expect("a valid band");
        let band = if ts.covers(&default) {
            facts.push("covers the default wavelength band 1-150 m".into());
            // Refused as the run commands refuse it with the default band (a table in mm²).
            ts.check_band(&default)?;
            default
        } else {
            warnings.push(format!(
                "does not cover the default wavelength band 1-150 m: give --wavelength-m inside {}-{} m",
                fmt(l_min),
                fmt(l_max)
            ));
            match WavelengthBand::new(l_min * (1.0 + 1e-9), l_max * (1.0 - 1e-9)) {
                Ok(b) => b,
                Err(_) => return Ok(TrackCheck { facts, warnings }),
            }
        };
        let rms = ts.variance(&band).sqrt();
        require_finite(
            &format!("profile rms over {}-{} m", fmt(band.min_m), fmt(band.max_m)),
            rms,
            1e3,
            "mm",
            "a PSD value",
        )?;
        facts.push(format!("profile rms {} mm over {}-{} m", fmt(rms * 1e3), fmt(band.min_m), fmt(band.max_m)));
        warnings.extend(rms_warning("profile", rms));
        if rms > crate::limits::PROFILE_RMS_M {
            // Only a table that does not cover 1-150 m gets here: its whole range was measured.
            warnings.push(format!(
                "the run commands refuse a profile rms over {} m over the band they use: give a --wavelength-m \
                 band where the rms is at most that",
                crate::limits::PROFILE_RMS_M
            ));
        }
    }
    Ok(TrackCheck { facts, warnings })
}

/// Checks a measured profile: its length, spacing and elevation rms; `Err` when one of these
/// is not finite (a distance or an elevation beyond the model's numerical range).
pub fn profile(p: &Profile) -> Result<TrackCheck> {
    let (x0, x1) = p.range();
    let (n, z): (usize, &[f64]) = match p {
        Profile::Grid { z, .. } | Profile::Points { z, .. } => (z.len(), z),
    };
    let mean = z.iter().sum::<f64>() / n as f64;
    let rms = (z.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / n as f64).sqrt();
    let spacing = (x1 - x0) / (n - 1).max(1) as f64;
    require_finite("length of the profile", x1 - x0, 1.0, "m", "a distance")?;
    require_finite("elevation rms of the profile", rms, 1e3, "mm", "an elevation")?;
    let facts = vec![format!(
        "{n} points over {}-{} m ({} m, mean spacing {} m), elevation rms {} mm about the mean",
        fmt(x0),
        fmt(x1),
        fmt(x1 - x0),
        fmt(spacing),
        fmt(rms * 1e3)
    )];
    let mut warnings: Vec<String> = rms_warning("elevation", rms).into_iter().collect();
    if spacing > 0.5 {
        warnings.push(format!(
            "mean spacing {} m resolves wavelengths only down to about {} m (the default band starts at 1 m)",
            fmt(spacing),
            fmt(2.0 * spacing)
        ));
    }
    Ok(TrackCheck { facts, warnings })
}

/// The top-level keys only a sweep plan has.
const PLAN_KEYS: [&str; 3] = ["vars", "method", "trains"];

/// Whether a TOML line (read as text) sets or opens one of [`PLAN_KEYS`]: `method = …`,
/// `[vars.c1z]`, `vars.c1z.min = …`, `"trains" = …`.
fn names_plan_key(line: &str) -> bool {
    let l = line.trim_start().trim_start_matches('[').trim_start();
    let l = l.strip_prefix('"').unwrap_or(l);
    PLAN_KEYS.iter().any(|k| {
        l.strip_prefix(k)
            .is_some_and(|rest| !rest.starts_with(|c: char| c.is_ascii_alphanumeric() || c == '_' || c == '-'))
    })
}

/// What kind of input a file is.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FileKind {
    /// A vehicle file (TOML with a `[vehicle]` table; any TOML that is not a plan).
    Vehicle,
    /// A sweep plan (TOML with `[vars]`, `method` or `trains`; it may have a `[vehicle]` table).
    Plan,
    /// A tabulated track spectrum (CSV with the `# omega_unit` / `# sided` header).
    Spectrum,
    /// A measured profile (CSV of distance, elevation).
    Profile,
}

impl FileKind {
    /// The kind of `text` named `name`: by extension (.toml, .csv), then by content; `None`
    /// when it is neither. A .toml is a plan when it has a plan's own keys (`[vars]`, `method`,
    /// `trains`; a plan's `[vehicle]` table does not make it a vehicle file), else a vehicle
    /// file; one that is not valid TOML is judged by its lines, so that the parser of the kind
    /// it was meant to be names the error with its line.
    pub fn detect(name: &str, text: &str) -> Option<FileKind> {
        let lower = name.to_ascii_lowercase();
        if lower.ends_with(".toml") {
            let plan = match text.parse::<toml::Table>() {
                Ok(value) => PLAN_KEYS.iter().any(|k| value.contains_key(*k)),
                Err(_) => text.lines().any(names_plan_key),
            };
            return Some(if plan { FileKind::Plan } else { FileKind::Vehicle });
        }
        if lower.ends_with(".csv") {
            let header = text
                .lines()
                .take_while(|l| l.trim_start().starts_with('#') || l.trim().is_empty())
                .any(|l| l.contains("omega_unit") || l.contains("sided"));
            return Some(if header { FileKind::Spectrum } else { FileKind::Profile });
        }
        None
    }

    /// In words.
    pub fn name(self) -> &'static str {
        match self {
            FileKind::Vehicle => "vehicle file",
            FileKind::Plan => "sweep plan",
            FileKind::Spectrum => "tabulated track spectrum",
            FileKind::Profile => "measured track profile",
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A one-sided rad/m table of constant S over Ω `lo`–`hi`: its variance over a band inside
    /// it is S·(Ω_hi − Ω_lo) in closed form.
    fn flat_table(lo: f64, hi: f64, s: f64) -> TrackSpectrum {
        let text = format!("# omega_unit = rad/m\n# sided = one\n{lo},{s}\n{hi},{s}\n");
        TrackSpectrum::from_csv_str(&text, "flat.csv").unwrap()
    }

    #[test]
    fn a_spectrum_the_run_commands_refuse_is_refused_or_flagged() {
        // Over 1-150 m, Ω 2π/150 … 2π rad/m: the rms is √(S · 6.2413) m, 1 m at S = 0.16022.
        let c = spectrum(&flat_table(0.01, 10.0, 0.1602)).unwrap();
        assert!(c.facts.iter().any(|f| f == "covers the default wavelength band 1-150 m"), "{:?}", c.facts);
        assert!(c.facts.iter().any(|f| f.starts_with("profile rms 999.9 mm over 1-150 m")), "{:?}", c.facts);
        assert!(!c.warnings.iter().any(|w| w.contains("run commands refuse")), "{:?}", c.warnings);
        // Just over 1 m: refused as `analyze` refuses it. It was reported as not covering the
        // default band, with its rms over the whole table, and passed.
        let e = spectrum(&flat_table(0.01, 10.0, 0.1603)).unwrap_err().to_string();
        assert!(e.contains("over wavelengths 1 to 150 m = 1.0002") && e.contains("at most 1 m"), "{e}");
        // A table short of 150 m is measured over its own range (Ω 0.1-10: √(0.2 · 9.9) = 1.41
        // m), where a narrower --wavelength-m band may still pass: a warning.
        let c = spectrum(&flat_table(0.1, 10.0, 0.2)).unwrap();
        assert!(c.warnings.iter().any(|w| w.starts_with("does not cover the default wavelength band")), "{:?}", c);
        assert!(c.facts.iter().any(|f| f.starts_with("profile rms 1407 mm")), "{:?}", c.facts);
        assert!(c.warnings.iter().any(|w| w.contains("the run commands refuse a profile rms over 1 m")), "{:?}", c);
    }

    #[test]
    fn a_plan_check_counts_the_frequency_nodes_of_its_scenarios() {
        let two = "name='t'\ntrains=['thalys']\nmethod='grid'\npoints=3\n\
                   [vars.c1z]\nmin=10e3\nmax=100e3\n[vars.c2z]\nmin=10e3\nmax=100e3\n";
        let p = Plan::from_toml_str(two, "t").unwrap();
        let n = plan(&p).unwrap().nodes.unwrap();
        let sc = Scenario::prepare(&p.train_of(0).vehicle, &p.scenario_spec(0)).unwrap();
        assert_eq!((n.min, n.max, n.counted), (sc.node_count(), sc.node_count(), 1));
        let text = crate::report::check::plan_text(&plan(&p).unwrap(), None);
        assert!(text.contains(&format!("  frequency grid: {} nodes per case (SPEC §4", n.min)), "{text}");
        // The springs over wide ranges too: a wider set of designs needs more nodes (README).
        let four = format!("{two}[vars.k1z]\nmin=1.045e6\nmax=4.18e6\n[vars.k2z]\nmin=0.6125e6\nmax=6.125e6\n");
        let n4 = plan(&Plan::from_toml_str(&four, "t").unwrap()).unwrap().nodes.unwrap();
        assert!(n4.min > n.min, "{n4:?} vs {n:?}");
        // 20 speeds: the first 16 scenarios are counted, and the text says so.
        let speeds: Vec<String> = (0..20).map(|i| (100 + 10 * i).to_string()).collect();
        let many = format!("{two}[scenario]\nspeeds_kmh=[{}]\n", speeds.join(","));
        let c = plan(&Plan::from_toml_str(&many, "t").unwrap()).unwrap();
        assert_eq!(c.nodes.unwrap().counted, NODE_SCENARIOS);
        let text = crate::report::check::plan_text(&c, None);
        assert!(text.contains(" nodes per case over the first 16 of its 20 scenarios (SPEC §4"), "{text}");
    }

    #[test]
    fn the_compiled_in_trains_raise_no_warning() {
        for t in Train::all_builtin() {
            let c = vehicle(&t, "vehicle.").unwrap();
            assert!(c.warnings.is_empty(), "{}: {:?}", t.key, c.warnings);
        }
    }

    #[test]
    fn a_body_mass_in_tonnes_is_named_with_its_consequences() {
        // ICE 3 with m_c typed in t (49 for 49 000 kg): the body bounce rises far above
        // 2.5 Hz (at least sqrt(1000) times the 0.655 Hz of SPEC's ICE 3 would be 20.7 Hz) and
        // the pitch radius of gyration sqrt(I_c/m_c) to sqrt(2.576e6/49) = 229 m.
        let mut t = Train::builtin("ice3").unwrap();
        t.vehicle.m_c = 49.0;
        let c = vehicle(&t, "vehicle.").unwrap();
        let all = c.warnings.join("\n");
        assert!(all.contains("vehicle.m_c = 49 kg looks like t typed for kg (49 t = 49000 kg"), "{all}");
        assert!(c.body_bounce_hz > 20.7 && all.contains("body bounce"), "{all}");
        assert!(all.contains("vehicle.i_c = 2576000 kg m^2") && all.contains("229.3 m"), "{all}");
        // With the bogie mass in t as well the static wheel load Q0 = (m_c/4 + m_b/2) g is
        // 1000 times too small and the 3-sigma ratio far above 1.
        t.vehicle.m_b = 2.7;
        let c = vehicle(&t, "vehicle.").unwrap();
        assert!(c.wheel_load_ratio > 1.0, "{}", c.wheel_load_ratio);
        assert!(c.warnings.iter().any(|w| w.contains("lift off")), "{:?}", c.warnings);
        assert!(c.warnings.iter().any(|w| w.contains("vehicle.m_b = 2.7 kg looks like t")), "{:?}", c.warnings);
    }

    #[test]
    fn ranges_say_kilo_units_only_when_the_thousandfold_value_fits() {
        let c1z = range("c1z").unwrap();
        let w = range_warning("vars.c1z", 10.0, 100.0, c1z).unwrap();
        assert_eq!(w, "vars.c1z = 10-100 N s/m looks like kN s/m typed for N s/m (10-100 kN s/m = 10000-100000 N s/m; typical primary damping per wheelset 1000-200000 N s/m)");
        assert!(range_warning("c1z", 1e3, 1e3, c1z).is_none());
        assert!(range_warning("c1z", 500.0, 5e4, c1z).is_none(), "a range overlapping the typical one is fine");
        let w = range_warning("c1z", 1e7, 1e7, c1z).unwrap();
        assert!(w.contains("outside the typical") && !w.contains("looks like"), "{w}");
        // 0.01 N s/m × 1000 = 10 N s/m is still far below 1000: not a unit slip.
        assert!(!range_warning("c1z", 0.01, 0.01, c1z).unwrap().contains("looks like"));
    }

    #[test]
    fn files_are_recognised_by_extension_and_content() {
        assert_eq!(FileKind::detect("a.toml", "[vehicle]\nm_c = 1\n"), Some(FileKind::Vehicle));
        assert_eq!(FileKind::detect("p.TOML", "name = \"x\"\n[vars.c1z]\nmin = 1\n"), Some(FileKind::Plan));
        assert_eq!(
            FileKind::detect("s.csv", "# omega_unit = rad/m\n# sided = one\n0.1, 1e-6\n"),
            Some(FileKind::Spectrum)
        );
        assert_eq!(FileKind::detect("p.csv", "distance_m,elevation_m\n0,0\n"), Some(FileKind::Profile));
        // A plan with a [vehicle] table is a plan.
        let plan = "trains = [\"thalys\"]\nmethod = \"grid\"\n[vehicle]\nk2s = 5e6\n[vars.c2z]\nmin = 1\n";
        assert_eq!(FileKind::detect("p.toml", plan), Some(FileKind::Plan));
        assert_eq!(FileKind::detect("p.toml", "trains = [\"thalys\"]\n"), Some(FileKind::Plan));
        // Any other TOML is read as a vehicle file (its parser names what is missing) ...
        assert_eq!(FileKind::detect("x.toml", "a = 1\n"), Some(FileKind::Vehicle));
        assert_eq!(FileKind::detect("x.toml", ""), Some(FileKind::Vehicle));
        // ... also when it is not valid TOML, unless a line names a plan's key.
        assert_eq!(FileKind::detect("v.toml", "[vehicle]\nm_c = 1\nm_c = 2\n"), Some(FileKind::Vehicle));
        assert_eq!(FileKind::detect("v.toml", "[vehicle]\nmethods = 1 2\n"), Some(FileKind::Vehicle));
        assert_eq!(FileKind::detect("p.toml", "name = x\n [ vars.c1z ]\nmin = 1\n"), Some(FileKind::Plan));
        assert_eq!(FileKind::detect("p.toml", "method=\"grid\"\npoints = 3 3\n"), Some(FileKind::Plan));
        assert_eq!(FileKind::detect("p.toml", "\"trains\" = [\"thalys\"\n"), Some(FileKind::Plan));
        assert_eq!(FileKind::detect("x.txt", "a"), None);
    }

    #[test]
    fn a_profile_in_millimetres_is_flagged() {
        let x: Vec<f64> = (0..1001).map(|i| i as f64 * 0.25).collect();
        // A 3 mm amplitude sine (rms 3/sqrt(2) mm) written in mm: rms 2.12 "m".
        let z: Vec<f64> = x.iter().map(|x| 3.0 * (x * 0.5).sin()).collect();
        let c = profile(&Profile::Points { x: x.clone(), z: z.clone() }).unwrap();
        assert!(c.warnings.iter().any(|w| w.contains("mm typed for m")), "{:?}", c.warnings);
        let c = profile(&Profile::Points { x: x.clone(), z: z.iter().map(|v| v * 1e-3).collect() }).unwrap();
        assert!(c.warnings.is_empty(), "{:?}", c.warnings);
        // One elevation of 1e300 m: the squared deviation overflows, the rms is not finite.
        let mut huge = z.clone();
        huge[7] = 1e300;
        let e = profile(&Profile::Points { x, z: huge }).unwrap_err().to_string();
        assert!(e.contains("elevation rms of the profile is inf mm: not finite; an elevation lies beyond"), "{e}");
    }

    #[test]
    fn a_vehicle_beyond_the_numerical_range_is_an_error() {
        // m_c = 1e300 kg: the body's stiffness over mass underflows, the response is NaN.
        let mut t = Train::builtin("thalys").unwrap();
        t.vehicle.m_c = 1e300;
        let c = vehicle(&t, "vehicle.").unwrap();
        let e = c.require_finite("train thalys").unwrap_err().to_string();
        assert!(e.starts_with("the ") && e.contains(" of train thalys is "), "{e}");
        assert!(e.contains("at 300 km/h, german-low, 1-150 m: not finite; an input"), "{e}");
        assert!(e.ends_with("lies beyond the model's numerical range"), "{e}");
        // The compiled-in trains are finite.
        for t in Train::all_builtin() {
            vehicle(&t, "").unwrap().require_finite(&t.key).unwrap();
        }
    }

    #[test]
    fn the_estimate_adds_preparation_and_cases_shared_by_the_threads() {
        let s = Sample { prepare_s: 0.01, case_s: 1e-4, row_bytes: 500.0, file_bytes: 100.0 };
        let e = estimate(&s, 4, 10_000, None, 35, 2);
        assert!((e.seconds - (0.04 + 1.0) / 2.0).abs() < 1e-12);
        assert!((e.bytes - (100.0 + 5e6)).abs() < 1e-6);
        // Parquet: each part's own bytes once per part.
        let e = estimate(&s, 4, 10_000, Some(5), 35, 2);
        assert!((e.bytes - (500.0 + 5e6)).abs() < 1e-6 && e.parts == Some(5));
        assert_eq!((e.cases, e.columns), (10_000, 35));
    }
}
