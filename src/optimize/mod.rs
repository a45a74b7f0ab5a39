//! Suspension optimisation (SPEC §6): design space, objective, bounded Nelder–Mead, and the
//! constrained variant.
//!
//! This file owns the unconstrained problem. A [`DesignSpace`] names the design variables
//! (any subset of k1z, c1z, k2z, c2z) and their box in SI; the optimiser works in the natural
//! logarithm of the chosen variables, and "scaled" distances divide each log coordinate by its
//! log-bound width (SPEC §6). A [`Problem`] is the objective (an index of SPEC §3 at a point
//! of the body, or the maximum over the three standard points) on one or more prepared
//! scenarios (one design across operating conditions), aggregated by max or mean; every value
//! comes from [`crate::evaluate::evaluate`], the one evaluation path.
//!
//! [`nelder_mead`] runs argmin's Nelder–Mead from an explicit initial simplex. Nelder–Mead has
//! no bounds, so it works in unconstrained coordinates u with the log coordinate
//! y = ln LO + (ln HI − ln LO)(1 − cos u)/2 (the transformation of D'Errico's `fminsearchbnd`):
//! every proposal maps into the box, the map is smooth, and an optimum on a bound becomes an
//! ordinary smooth minimum at u = 0 or π, which the simplex reaches to round-off. (Clipping with
//! a penalty was tried first: the simplex then crawls along the bound faces and the starts
//! disagree by several per cent.) argmin's own stopping rule (standard deviation of the simplex
//! costs) is replaced by SPEC §6's, measured in the scaled log variables: simplex spread ≤
//! `x_tol` **and** objective spread ≤ `f_tol` relative, at most `max_iters` iterations per start;
//! the simplex is mirrored from the evaluations argmin requests (see `BoundedNm`). A converged
//! run is restarted from its best point with a fresh simplex until a restart gains no more than
//! `f_tol` (the usual remedy for a simplex that collapses early), within the same iteration
//! budget. The best point ever evaluated is returned. A design that cannot be evaluated costs
//! +∞, never NaN (STYLE.md habit 7), and is counted.
//!
//! [`optimize`] runs several starts (the baseline, clipped into the box, plus seeded points) in
//! parallel with rayon, collects them in input order (so the result does not depend on the
//! thread count), keeps the best and reports the spread, the active bounds, the sensitivities
//! ∂ln f/∂ln x_i and the objective at every operating condition. Problems with constraints are
//! handed to [`constraints`].

pub mod constraints;

use crate::comfort::iso::{Weighting, ISO_BAND_HZ};
use crate::comfort::sperling::SPERLING_BAND_HZ;
use crate::error::{Error, Result};
use crate::evaluate::{evaluate, Evaluation, PointIndices, Scenario};
use crate::excitation::spectrum::WavelengthBand;
use crate::model::Suspension;
use argmin::core::{
    CostFunction, Executor, IterState, Problem as ArgminProblem, Solver, State, TerminationReason, TerminationStatus,
    KV,
};
use argmin::solver::neldermead::NelderMead;
use rayon::prelude::*;
use serde::Serialize;
use std::cell::RefCell;
use std::sync::atomic::{AtomicUsize, Ordering};

/// A design variable: one of the four nominal suspension parameters.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Var {
    /// Primary vertical stiffness per wheelset k1z [N/m].
    K1z,
    /// Primary vertical damping per wheelset c1z [N·s/m].
    C1z,
    /// Secondary vertical stiffness per bogie k2z [N/m].
    K2z,
    /// Secondary vertical damping per bogie c2z [N·s/m].
    C2z,
}

impl Var {
    /// All four, in the order (k1z, c1z, k2z, c2z) of [`Suspension::to_array`].
    pub const ALL: [Var; 4] = [Var::K1z, Var::C1z, Var::K2z, Var::C2z];

    /// Parses "k1z", "c1z", "k2z" or "c2z" (case-insensitive, surrounding blanks ignored).
    pub fn parse(name: &str) -> Result<Var> {
        let n = name.trim().to_ascii_lowercase();
        Var::ALL.into_iter().find(|v| v.name() == n).ok_or_else(|| Error::UnknownName {
            kind: "design variable".into(),
            name: name.trim().into(),
            known: "k1z, c1z, k2z, c2z".into(),
        })
    }

    /// Parses a comma-separated list ("c1z,c2z"); refuses an empty list and repeats.
    pub fn parse_list(list: &str) -> Result<Vec<Var>> {
        let mut out = Vec::new();
        for part in list.split(',') {
            let v = Var::parse(part)?;
            if out.contains(&v) {
                return Err(Error::invalid("--vars", list, "each of k1z, c1z, k2z, c2z at most once"));
            }
            out.push(v);
        }
        Ok(out)
    }

    /// Position in (k1z, c1z, k2z, c2z).
    pub fn index(self) -> usize {
        match self {
            Var::K1z => 0,
            Var::C1z => 1,
            Var::K2z => 2,
            Var::C2z => 3,
        }
    }

    /// Lower-case name: "k1z", "c1z", "k2z", "c2z".
    pub fn name(self) -> &'static str {
        ["k1z", "c1z", "k2z", "c2z"][self.index()]
    }

    /// SI unit of the variable: "N/m" or "N s/m".
    pub fn unit(self) -> &'static str {
        match self {
            Var::K1z | Var::K2z => "N/m",
            Var::C1z | Var::C2z => "N s/m",
        }
    }
}

/// The objective: which comfort index of SPEC §3 is minimised.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub enum Objective {
    /// Sperling W_z, PSD form (SPEC §3.1, the default) [-].
    Wz,
    /// Seed form 4.42 · a_rms^0.3 with the unweighted rms (SPEC §3.1) [-].
    WzSeed,
    /// ISO 2631-1 weighted rms a_w with Wk (default) or the EN 12299 Wb set (SPEC §3.2) [m/s²].
    Iso2631(Weighting),
    /// Unweighted rms body acceleration over the excited band (SPEC §3.4) [m/s²].
    ARms,
}

impl Objective {
    /// The accepted objective names.
    pub const KNOWN: &'static str = "wz, wz-seed, iso2631, a-rms";

    /// Parses `wz`, `wz-seed`, `iso2631` or `a-rms`; `weighting` (`wk` or `wb`) is only
    /// accepted with `iso2631` (default Wk).
    pub fn parse(name: &str, weighting: Option<&str>) -> Result<Objective> {
        let n = name.trim().to_ascii_lowercase();
        let o = match n.as_str() {
            "wz" => Objective::Wz,
            "wz-seed" => Objective::WzSeed,
            "a-rms" => Objective::ARms,
            "iso2631" => {
                let w = match weighting.map(|w| w.trim().to_ascii_lowercase()) {
                    None => Weighting::Wk,
                    Some(w) if w == "wk" => Weighting::Wk,
                    Some(w) if w == "wb" => Weighting::Wb,
                    Some(w) => {
                        return Err(Error::UnknownName {
                            kind: "vertical weighting".into(),
                            name: w,
                            known: "wk (ISO 2631-1), wb (EN 12299)".into(),
                        })
                    }
                };
                return Ok(Objective::Iso2631(w));
            }
            _ => {
                return Err(Error::UnknownName {
                    kind: "objective".into(),
                    name: name.trim().into(),
                    known: Self::KNOWN.into(),
                })
            }
        };
        if let Some(w) = weighting {
            return Err(Error::invalid(
                "--weighting",
                w,
                format!("only with --objective iso2631 (objective {} has its own weighting)", o.name()),
            ));
        }
        Ok(o)
    }

    /// Name as on the command line: "wz", "wz-seed", "iso2631", "a-rms".
    pub fn name(&self) -> &'static str {
        match self {
            Objective::Wz => "wz",
            Objective::WzSeed => "wz-seed",
            Objective::Iso2631(_) => "iso2631",
            Objective::ARms => "a-rms",
        }
    }

    /// Name with the weighting, for reports and folder names: "wz", "iso2631-wk", …
    pub fn label(&self) -> String {
        match self {
            Objective::Iso2631(w) => format!("iso2631-{}", w.name().to_ascii_lowercase()),
            o => o.name().to_string(),
        }
    }

    /// Unit of the objective value: "" (W_z) or "m/s^2".
    pub fn unit(&self) -> &'static str {
        match self {
            Objective::Wz | Objective::WzSeed => "",
            Objective::Iso2631(_) | Objective::ARms => "m/s^2",
        }
    }

    /// The index's own frequency band [Hz]: 0.5–30 for `wz`, 0.4–100 for `iso2631`, the whole
    /// axis (0, ∞) for the unweighted `wz-seed` and `a-rms` (they use the excited band).
    pub fn band_hz(&self) -> (f64, f64) {
        match self {
            Objective::Wz => SPERLING_BAND_HZ,
            Objective::Iso2631(_) => ISO_BAND_HZ,
            Objective::WzSeed | Objective::ARms => (0.0, f64::INFINITY),
        }
    }

    /// The value at one body point (NaN for the horizontal Wd weighting, which this vertical
    /// model does not compute; [`Objective::parse`] never returns it).
    pub fn value(&self, p: &PointIndices) -> f64 {
        match self {
            Objective::Wz => p.wz,
            Objective::WzSeed => p.wz_seed,
            Objective::Iso2631(Weighting::Wk) => p.aw_wk,
            Objective::Iso2631(Weighting::Wb) => p.aw_wb,
            Objective::Iso2631(Weighting::Wd) => f64::NAN,
            Objective::ARms => p.a_rms,
        }
    }

    /// Refuses a scenario whose excited band misses the index's band (the objective would be 0
    /// for every design), e.g. `--speed-kmh 1`.
    pub fn check_scenario(&self, sc: &Scenario) -> Result<()> {
        self.check_excited(sc.spec.speed, &sc.spec.band)
    }

    /// The same check before a scenario is prepared: speed [m/s] and wavelength band.
    pub fn check_excited(&self, speed: f64, band: &WavelengthBand) -> Result<()> {
        let (f0, f1) = band.freq_range_hz(speed);
        let (b0, b1) = self.band_hz();
        if f1 > b0 && f0 < b1 {
            return Ok(());
        }
        Err(Error::invalid(
            "scenario",
            format!("{:.4} km/h with wavelengths {}-{} m (excited band {:.4}-{:.4} Hz)", speed * 3.6, band.min_m, band.max_m, f0, f1),
            format!(
                "an excited band that overlaps the {}-{} Hz band of objective {} (raise --speed-kmh or widen --wavelength-m)",
                b0,
                b1,
                self.label()
            ),
        ))
    }
}

/// Where on the car body the objective is taken.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Point {
    /// Body centre, x = 0.
    Centre,
    /// Above the front bogie, x = +l_c.
    Front,
    /// Above the rear bogie, x = −l_c.
    Rear,
    /// The largest value over the three points.
    Max,
}

impl Point {
    /// Parses "centre" (also "center"), "front", "rear" or "max".
    pub fn parse(name: &str) -> Result<Point> {
        match name.trim().to_ascii_lowercase().as_str() {
            "centre" | "center" => Ok(Point::Centre),
            "front" => Ok(Point::Front),
            "rear" => Ok(Point::Rear),
            "max" => Ok(Point::Max),
            _ => Err(Error::UnknownName {
                kind: "point".into(),
                name: name.trim().into(),
                known: "centre, front, rear, max".into(),
            }),
        }
    }

    /// Name: "centre", "front", "rear", "max".
    pub fn name(self) -> &'static str {
        match self {
            Point::Centre => "centre",
            Point::Front => "front",
            Point::Rear => "rear",
            Point::Max => "max",
        }
    }

    /// The objective's value at this point of an evaluation (max over the points for `Max`;
    /// NaN propagates).
    pub fn value(self, objective: &Objective, e: &Evaluation) -> f64 {
        match self {
            Point::Centre => objective.value(&e.points[0]),
            Point::Front => objective.value(&e.points[1]),
            Point::Rear => objective.value(&e.points[2]),
            Point::Max => {
                let v = e.points.map(|p| objective.value(&p));
                if v.iter().any(|x| x.is_nan()) {
                    f64::NAN
                } else {
                    v.into_iter().fold(f64::NEG_INFINITY, f64::max)
                }
            }
        }
    }
}

/// How the objective is combined over several operating conditions (scenarios).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Aggregate {
    /// The worst condition (default).
    Max,
    /// The arithmetic mean over the conditions.
    Mean,
}

impl Aggregate {
    /// Parses "max" or "mean".
    pub fn parse(name: &str) -> Result<Aggregate> {
        match name.trim().to_ascii_lowercase().as_str() {
            "max" => Ok(Aggregate::Max),
            "mean" => Ok(Aggregate::Mean),
            _ => Err(Error::UnknownName {
                kind: "aggregate".into(),
                name: name.trim().into(),
                known: "max, mean".into(),
            }),
        }
    }

    /// Name: "max" or "mean".
    pub fn name(self) -> &'static str {
        match self {
            Aggregate::Max => "max",
            Aggregate::Mean => "mean",
        }
    }

    /// Combines per-condition values (NaN or an empty slice give NaN).
    pub fn combine(self, values: &[f64]) -> f64 {
        if values.is_empty() || values.iter().any(|v| v.is_nan()) {
            return f64::NAN;
        }
        match self {
            Aggregate::Max => values.iter().copied().fold(f64::NEG_INFINITY, f64::max),
            Aggregate::Mean => values.iter().sum::<f64>() / values.len() as f64,
        }
    }
}

/// The searched design space: named variables with their box [SI]; the variables not chosen
/// stay at the baseline.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct DesignSpace {
    /// The chosen variables, in the order of the optimiser's coordinates.
    pub vars: Vec<Var>,
    /// Lower bound of each chosen variable [SI: N/m or N·s/m].
    pub lo: Vec<f64>,
    /// Upper bound of each chosen variable [SI].
    pub hi: Vec<f64>,
    /// The baseline design (the train as built).
    pub baseline: Suspension,
}

impl DesignSpace {
    /// A space with absolute bounds [SI]; checks each variable once, `lo`/`hi` the same length,
    /// and 0 < LO < HI, finite.
    pub fn new(baseline: Suspension, vars: Vec<Var>, lo: Vec<f64>, hi: Vec<f64>) -> Result<Self> {
        if vars.is_empty() {
            return Err(Error::invalid("--vars", "(none)", "at least one of k1z, c1z, k2z, c2z"));
        }
        for (i, v) in vars.iter().enumerate() {
            if vars[..i].contains(v) {
                return Err(Error::invalid("--vars", v.name(), "each of k1z, c1z, k2z, c2z at most once"));
            }
        }
        if lo.len() != vars.len() || hi.len() != vars.len() {
            return Err(Error::invalid(
                "bounds",
                format!("{} lower, {} upper", lo.len(), hi.len()),
                format!("one pair per variable ({})", vars.len()),
            ));
        }
        for (i, v) in vars.iter().enumerate() {
            let (l, h) = (lo[i], hi[i]);
            if !(l.is_finite() && h.is_finite() && l > 0.0 && l < h) {
                return Err(Error::invalid(
                    format!("bounds of {}", v.name()),
                    format!("[{l}, {h}] {}", v.unit()),
                    "finite bounds with 0 < LO < HI",
                ));
            }
        }
        crate::error::require_positive("baseline k1z", baseline.k1z)?;
        crate::error::require_positive("baseline c1z", baseline.c1z)?;
        crate::error::require_positive("baseline k2z", baseline.k2z)?;
        crate::error::require_positive("baseline c2z", baseline.c2z)?;
        Ok(DesignSpace { vars, lo, hi, baseline })
    }

    /// A space with bounds as multiples of the baseline, `lo_factor`·x₀ … `hi_factor`·x₀
    /// (`--bounds LO,HI`, default 0.5,2); checks 0 < LO < HI.
    pub fn relative(baseline: Suspension, vars: Vec<Var>, lo_factor: f64, hi_factor: f64) -> Result<Self> {
        if !(lo_factor.is_finite() && hi_factor.is_finite() && lo_factor > 0.0 && lo_factor < hi_factor) {
            return Err(Error::invalid(
                "--bounds",
                format!("{lo_factor},{hi_factor}"),
                "0 < LO < HI (multiples of the baseline)",
            ));
        }
        let b = baseline.to_array();
        let lo = vars.iter().map(|v| b[v.index()] * lo_factor).collect();
        let hi = vars.iter().map(|v| b[v.index()] * hi_factor).collect();
        Self::new(baseline, vars, lo, hi)
    }

    /// Number of optimiser coordinates.
    pub fn dim(&self) -> usize {
        self.vars.len()
    }

    /// The log coordinates (ln of each chosen variable in SI) of a design.
    pub fn to_log(&self, s: &Suspension) -> Vec<f64> {
        let a = s.to_array();
        self.vars.iter().map(|v| a[v.index()].ln()).collect()
    }

    /// The design at log coordinates `y`, clipped into the box; unchosen variables at baseline.
    pub fn design(&self, y: &[f64]) -> Suspension {
        let (llo, lhi) = self.log_bounds();
        let yc: Vec<f64> = y.iter().enumerate().map(|(i, &v)| clip(v, llo[i], lhi[i])).collect();
        self.design_unclipped(&yc)
    }

    /// The design at log coordinates `y` without clipping (for finite differences at a bound).
    pub fn design_unclipped(&self, y: &[f64]) -> Suspension {
        let mut a = self.baseline.to_array();
        for (v, &yi) in self.vars.iter().zip(y) {
            a[v.index()] = yi.exp();
        }
        Suspension::from_array(a)
    }

    /// (ln LO, ln HI) of each chosen variable.
    pub fn log_bounds(&self) -> (Vec<f64>, Vec<f64>) {
        (self.lo.iter().map(|x| x.ln()).collect(), self.hi.iter().map(|x| x.ln()).collect())
    }

    /// Width ln HI − ln LO of each log coordinate.
    pub fn log_widths(&self) -> Vec<f64> {
        self.lo.iter().zip(&self.hi).map(|(l, h)| (h / l).ln()).collect()
    }

    /// `y` projected (clipped) onto the log box.
    pub fn clip_log(&self, y: &[f64]) -> Vec<f64> {
        let (llo, lhi) = self.log_bounds();
        y.iter().enumerate().map(|(i, &v)| clip(v, llo[i], lhi[i])).collect()
    }

    /// Scaled distance of SPEC §6: the Euclidean norm of the log-coordinate differences, each
    /// divided by its log-bound width [-] (1 = across the box in one coordinate).
    pub fn scaled_distance(&self, a: &[f64], b: &[f64]) -> f64 {
        self.log_widths().iter().zip(a.iter().zip(b)).map(|(w, (x, y))| ((x - y) / w).powi(2)).sum::<f64>().sqrt()
    }

    /// The box as multiples of the baseline for [`crate::evaluate::ScenarioSpec`]: the smallest
    /// lower and the largest upper factor over the chosen variables, widened to include 1.
    pub fn box_factors(&self) -> (f64, f64) {
        let b = self.baseline.to_array();
        let mut lo = 1.0f64;
        let mut hi = 1.0f64;
        for (i, v) in self.vars.iter().enumerate() {
            lo = lo.min(self.lo[i] / b[v.index()]);
            hi = hi.max(self.hi[i] / b[v.index()]);
        }
        (lo, hi)
    }
}

fn clip(v: f64, lo: f64, hi: f64) -> f64 {
    if v.is_nan() {
        lo
    } else {
        v.max(lo).min(hi)
    }
}

/// One optimisation problem: the space, the objective at a point, the prepared scenarios (one
/// per operating condition) and how they are aggregated, plus any constraints.
#[derive(Debug, Clone)]
pub struct Problem {
    /// The design space.
    pub space: DesignSpace,
    /// The comfort index minimised.
    pub objective: Objective,
    /// Where on the body.
    pub point: Point,
    /// One prepared scenario per operating condition (speed × track), prepared for the box.
    pub scenarios: Vec<Scenario>,
    /// How the per-condition values are combined.
    pub aggregate: Aggregate,
    /// Constraints (empty: the unconstrained problem of this file; see [`constraints`]).
    pub constraints: Vec<constraints::Constraint>,
    /// When set, the objective is taken from a deterministic time-domain run (fixed input and
    /// seed) instead of the frequency domain; `scenarios` then holds the one matching
    /// frequency-domain scenario, used for the reports' spectra and for constraints.
    pub time_domain: Option<crate::response::time::TimeScenario>,
}

impl Problem {
    /// Builds an unconstrained problem, checking that there is at least one scenario and that
    /// every scenario's excited band reaches the objective's band.
    pub fn new(
        space: DesignSpace,
        objective: Objective,
        point: Point,
        scenarios: Vec<Scenario>,
        aggregate: Aggregate,
    ) -> Result<Problem> {
        if scenarios.is_empty() {
            return Err(Error::invalid("scenarios", "(none)", "at least one operating condition"));
        }
        for sc in &scenarios {
            objective.check_scenario(sc)?;
        }
        Ok(Problem { space, objective, point, scenarios, aggregate, constraints: Vec::new(), time_domain: None })
    }

    /// The objective of one design: [`evaluate`] on every scenario, the index at the point,
    /// aggregated; +∞ when the result is not finite (never NaN).
    pub fn objective_value(&self, s: &Suspension) -> f64 {
        let v = if let Some(ts) = &self.time_domain {
            self.time_value(s, ts)
        } else if self.scenarios.len() == 1 {
            self.point.value(&self.objective, &evaluate(s, &self.scenarios[0]))
        } else {
            let vals: Vec<f64> =
                self.scenarios.iter().map(|sc| self.point.value(&self.objective, &evaluate(s, sc))).collect();
            self.aggregate.combine(&vals)
        };
        if v.is_finite() {
            v
        } else {
            f64::INFINITY
        }
    }

    /// Uses a time-domain run for the objective (one operating condition only; `wz`,
    /// `wz-seed`, `a-rms` or `iso2631` with Wk).
    pub fn with_time_domain(mut self, ts: crate::response::time::TimeScenario) -> Result<Problem> {
        if self.scenarios.len() != 1 {
            return Err(Error::invalid(
                "operating conditions",
                self.scenarios.len(),
                "exactly one speed and track for a time-domain objective",
            ));
        }
        if matches!(self.objective, Objective::Iso2631(Weighting::Wb) | Objective::Iso2631(Weighting::Wd)) {
            return Err(Error::invalid(
                "objective",
                self.objective.label(),
                "wz, wz-seed, a-rms or iso2631 with Wk in the time domain",
            ));
        }
        self.time_domain = Some(ts);
        Ok(self)
    }

    /// Which domain the objective is computed in, in words (for reports).
    pub fn domain_description(&self) -> String {
        match &self.time_domain {
            Some(ts) => ts.describe(),
            None => "frequency domain: one-sided response PSDs integrated over the excited band".to_string(),
        }
    }

    fn time_value(&self, s: &Suspension, ts: &crate::response::time::TimeScenario) -> f64 {
        let e = crate::response::time::time_evaluate(s, ts);
        let at = |p: usize| match self.objective {
            Objective::Wz => e.wz[p],
            Objective::WzSeed => e.wz_seed[p],
            Objective::ARms => e.a_rms[p],
            Objective::Iso2631(Weighting::Wk) => e.aw_wk[p],
            Objective::Iso2631(_) => f64::NAN,
        };
        match self.point {
            Point::Centre => at(0),
            Point::Front => at(1),
            Point::Rear => at(2),
            Point::Max => {
                let v = [at(0), at(1), at(2)];
                if v.iter().any(|x| x.is_nan()) {
                    f64::NAN
                } else {
                    v.into_iter().fold(f64::NEG_INFINITY, f64::max)
                }
            }
        }
    }

    /// The objective per condition (same order as `scenarios`), +∞ where not finite.
    pub fn condition_values(&self, s: &Suspension) -> Vec<f64> {
        if self.time_domain.is_some() {
            return vec![self.objective_value(s)];
        }
        self.scenarios
            .iter()
            .map(|sc| {
                let v = self.point.value(&self.objective, &evaluate(s, sc));
                if v.is_finite() {
                    v
                } else {
                    f64::INFINITY
                }
            })
            .collect()
    }

    /// The full evaluation of a design on every scenario (same order as `scenarios`).
    pub fn evaluations_of(&self, s: &Suspension) -> Vec<Evaluation> {
        self.scenarios.iter().map(|sc| evaluate(s, sc)).collect()
    }

    /// The objective as a function of the log coordinates (clipped into the box).
    pub fn log_cost(&self, y: &[f64]) -> f64 {
        self.objective_value(&self.space.design(y))
    }
}

/// Optimiser settings (defaults: SPEC §6 termination, 8 starts, seed 0).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct OptimizeOptions {
    /// Number of starts: the baseline plus `starts − 1` seeded points (default 8).
    pub starts: usize,
    /// Seed of the start points (same seed → same result, whatever the thread count).
    pub seed: u64,
    /// Largest number of Nelder–Mead iterations per start (default 2000).
    pub max_iters: usize,
    /// Simplex spread at convergence, in the scaled log variables [-] (default 1e-6).
    pub x_tol: f64,
    /// Objective spread over the simplex at convergence, relative to |best| [-] (default 1e-10).
    pub f_tol: f64,
}

impl Default for OptimizeOptions {
    fn default() -> Self {
        OptimizeOptions { starts: 8, seed: 0, max_iters: 2000, x_tol: 1e-6, f_tol: 1e-10 }
    }
}

impl OptimizeOptions {
    /// Checks starts ≥ 1, max_iters ≥ 1 and finite tolerances > 0.
    pub fn validated(self) -> Result<Self> {
        if self.starts < 1 {
            return Err(Error::invalid("--starts", self.starts, "at least 1"));
        }
        if self.max_iters < 1 {
            return Err(Error::invalid("max_iters", self.max_iters, "at least 1"));
        }
        crate::error::require_positive("x_tol", self.x_tol)?;
        crate::error::require_positive("f_tol", self.f_tol)?;
        Ok(self)
    }
}

/// The outcome of one Nelder–Mead start.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RunOutcome {
    /// Log coordinates of the best point ever evaluated (inside the box).
    pub best_y: Vec<f64>,
    /// Its cost.
    pub best_cost: f64,
    /// Cost evaluations of this start (initial simplices, iterations, restarts).
    pub evaluations: usize,
    /// How many of them were +∞ (a design that could not be evaluated).
    pub infinite_costs: usize,
    /// Nelder–Mead iterations.
    pub iterations: usize,
    /// True when SPEC §6's termination was met; false when `max_iters` stopped the run.
    pub converged: bool,
    /// Best cost so far after each evaluation (length `evaluations`).
    pub history: Vec<f64>,
}

/// The cost argmin sees: the user's cost at the box point `map(u)` of the unconstrained
/// coordinates `u` (see [`nelder_mead`]); records every evaluation for the simplex mirror, the
/// best point and the history.
struct BoxedCost<'a> {
    cost: &'a (dyn Fn(&[f64]) -> f64 + Sync),
    llo: Vec<f64>,
    width: Vec<f64>,
    rec: RefCell<Record>,
}

#[derive(Default)]
struct Record {
    /// Evaluations since the mirror was last updated: (u, cost).
    pending: Vec<(Vec<f64>, f64)>,
    best_y: Vec<f64>,
    best: f64,
    history: Vec<f64>,
    infinite: usize,
}

impl BoxedCost<'_> {
    fn eval(&self, u: &[f64]) -> f64 {
        // y = ln LO + w (1 − cos u)/2; on the stack for up to four variables (every valid
        // design space), since this runs once per evaluation.
        let map = |i: usize, v: f64| self.llo[i] + self.width[i] * 0.5 * (1.0 - v.cos());
        let mut buf = [0.0f64; 4];
        let heap: Vec<f64>;
        let y: &[f64] = if u.len() <= 4 {
            for (i, v) in u.iter().enumerate() {
                buf[i] = map(i, *v);
            }
            &buf[..u.len()]
        } else {
            heap = u.iter().enumerate().map(|(i, v)| map(i, *v)).collect();
            &heap
        };
        let raw = (self.cost)(y);
        let c = if raw.is_nan() { f64::INFINITY } else { raw };
        let mut r = self.rec.borrow_mut();
        if c == f64::INFINITY {
            r.infinite += 1;
        }
        if r.history.is_empty() || c < r.best {
            r.best = c;
            r.best_y.clear();
            r.best_y.extend_from_slice(y);
        }
        let best = r.best;
        r.history.push(best);
        r.pending.push((u.to_vec(), c));
        c
    }
}

impl CostFunction for BoxedCost<'_> {
    type Param = Vec<f64>;
    type Output = f64;
    fn cost(&self, u: &Self::Param) -> std::result::Result<f64, argmin::core::Error> {
        Ok(self.eval(u))
    }
}

type NmState = IterState<Vec<f64>, (), (), (), (), f64>;

/// argmin's Nelder–Mead with SPEC §6's termination. argmin keeps its simplex private, so this
/// wrapper mirrors it from the evaluations each step requests: one (reflection), two
/// (expansion: the better of the two replaces the worst vertex; contraction: the second point
/// replaces it) or 2 + n (shrink: the n shrunk points replace every vertex but the best), and
/// sorts it with the same stable sort argmin uses, so the mirror is argmin's simplex exactly.
struct BoundedNm {
    inner: NelderMead<Vec<f64>, f64>,
    simplex: Vec<(Vec<f64>, f64)>,
    x_tol: f64,
    f_tol: f64,
    converged: bool,
}

fn sort_simplex(s: &mut [(Vec<f64>, f64)]) {
    // The same comparison as argmin's `sort_param_vecs` (stable, NaN never occurs).
    s.sort_by(|a, b| a.1.partial_cmp(&b.1).unwrap_or(std::cmp::Ordering::Equal));
}

impl BoundedNm {
    fn take_pending(problem: &ArgminProblem<BoxedCost<'_>>) -> Vec<(Vec<f64>, f64)> {
        problem.problem.as_ref().map(|c| std::mem::take(&mut c.rec.borrow_mut().pending)).unwrap_or_default()
    }

    /// SPEC §6's test on the mirrored simplex: objective spread first (cheap), then the
    /// simplex spread in the scaled log variables.
    fn spread_ok(&self) -> bool {
        let best_c = self.simplex[0].1;
        let fmax = self.simplex.iter().map(|v| v.1).fold(f64::NEG_INFINITY, f64::max);
        if !(best_c.is_finite() && fmax.is_finite()) || fmax - best_c > self.f_tol * best_c.abs().max(f64::MIN_POSITIVE)
        {
            return false;
        }
        // Scaled log coordinate (y − ln LO)/w = (1 − cos u)/2.
        let to_scaled = |u: &[f64]| -> Vec<f64> { u.iter().map(|v| 0.5 * (1.0 - v.cos())).collect() };
        let best = to_scaled(&self.simplex[0].0);
        self.simplex.iter().skip(1).all(|(u, _)| {
            to_scaled(u).iter().zip(&best).map(|(a, b)| (a - b).powi(2)).sum::<f64>().sqrt() <= self.x_tol
        })
    }
}

impl<'a> Solver<BoxedCost<'a>, NmState> for BoundedNm {
    fn name(&self) -> &str {
        "Nelder-Mead (argmin) in bounded log space"
    }

    fn init(
        &mut self,
        problem: &mut ArgminProblem<BoxedCost<'a>>,
        state: NmState,
    ) -> std::result::Result<(NmState, Option<KV>), argmin::core::Error> {
        let out = Solver::<BoxedCost<'a>, NmState>::init(&mut self.inner, problem, state)?;
        self.simplex = Self::take_pending(problem);
        sort_simplex(&mut self.simplex);
        Ok(out)
    }

    fn next_iter(
        &mut self,
        problem: &mut ArgminProblem<BoxedCost<'a>>,
        state: NmState,
    ) -> std::result::Result<(NmState, Option<KV>), argmin::core::Error> {
        let best_before = self.simplex[0].1;
        let out = Solver::<BoxedCost<'a>, NmState>::next_iter(&mut self.inner, problem, state)?;
        let mut ev = Self::take_pending(problem);
        let n = self.simplex.len();
        match ev.len() {
            1 => self.simplex[n - 1] = ev.remove(0),
            2 => {
                let (xr, x2) = (ev.remove(0), ev.remove(0));
                self.simplex[n - 1] = if xr.1 < best_before {
                    // Expansion: argmin keeps the expanded point only when strictly better.
                    if x2.1 < xr.1 {
                        x2
                    } else {
                        xr
                    }
                } else {
                    x2
                };
            }
            k if k == n + 1 => {
                // Shrink: reflection, contraction, then the n shrunk vertices in order.
                for (slot, v) in self.simplex.iter_mut().skip(1).zip(ev.drain(2..)) {
                    *slot = v;
                }
            }
            k => {
                return Err(argmin::core::Error::msg(format!(
                    "Nelder-Mead mirror: unexpected {k} evaluations in one step"
                )));
            }
        }
        sort_simplex(&mut self.simplex);
        debug_assert!(
            out.0.get_param().is_none_or(|p| *p == self.simplex[0].0),
            "simplex mirror out of step with argmin"
        );
        Ok(out)
    }

    fn terminate(&mut self, _state: &NmState) -> TerminationStatus {
        if self.spread_ok() {
            self.converged = true;
            TerminationStatus::Terminated(TerminationReason::SolverConverged)
        } else {
            TerminationStatus::NotTerminated
        }
    }
}

/// Initial step of the simplex along each unconstrained coordinate u [rad]: 0.25 rad moves a
/// mid-box point by 12 % of the log width.
const INITIAL_STEP: f64 = 0.25;

/// Largest number of Nelder–Mead runs per start (the first plus restarts).
const MAX_RESTARTS: usize = 5;

/// Nelder–Mead (argmin) on `cost` over the log box of `space`, from `y0` (clipped into the box).
///
/// `cost` takes log coordinates (always inside the box; NaN is counted and treated as +∞). The
/// search runs in the unconstrained coordinates u of the module docs; the initial simplex is
/// u₀ plus a step of 0.25 rad along each coordinate (towards the middle of the box).
/// Termination: SPEC §6 (`opts.x_tol`, `opts.f_tol` in the scaled log variables, at most
/// `opts.max_iters` iterations in all), with restarts from the best point while they gain more
/// than `f_tol`. Returns the best point ever evaluated, which lies in the box.
pub fn nelder_mead(
    cost: &(dyn Fn(&[f64]) -> f64 + Sync),
    y0: &[f64],
    space: &DesignSpace,
    opts: &OptimizeOptions,
) -> RunOutcome {
    let (llo, _) = space.log_bounds();
    let width = space.log_widths();
    let y0 = space.clip_log(y0);
    let n = y0.len();
    let mut boxed = BoxedCost { cost, llo: llo.clone(), width: width.clone(), rec: RefCell::new(Record::default()) };
    // u of a box point: the inverse of the map on [0, π].
    let to_u = |y: &[f64]| -> Vec<f64> {
        y.iter().enumerate().map(|(i, &v)| (1.0 - 2.0 * (v - llo[i]) / width[i]).clamp(-1.0, 1.0).acos()).collect()
    };
    let mut start = to_u(&y0);
    let mut iterations = 0usize;
    let mut converged = false;
    let mut previous = f64::INFINITY;
    for restart in 0..MAX_RESTARTS {
        let mut simplex = vec![start.clone()];
        for i in 0..n {
            let mut v = start.clone();
            v[i] += if v[i] <= std::f64::consts::FRAC_PI_2 { INITIAL_STEP } else { -INITIAL_STEP };
            simplex.push(v);
        }
        let solver = BoundedNm {
            inner: NelderMead::new(simplex).with_sd_tolerance(0.0).expect("0 is a valid tolerance"),
            simplex: Vec::new(),
            x_tol: opts.x_tol,
            f_tol: opts.f_tol,
            converged: false,
        };
        let budget = (opts.max_iters - iterations) as u64;
        let run = Executor::new(boxed, solver).configure(|s| s.max_iters(budget)).timer(false).run();
        let r = match run {
            Ok(r) => r,
            // Not reachable: the cost never fails and the mirror always matches argmin's
            // steps. Reported as a non-converged start with nothing evaluated.
            Err(_) => {
                return RunOutcome {
                    best_y: y0,
                    best_cost: f64::INFINITY,
                    evaluations: 0,
                    infinite_costs: 0,
                    iterations,
                    converged: false,
                    history: Vec::new(),
                }
            }
        };
        iterations += r.state.get_iter() as usize;
        converged = r.solver.converged;
        boxed = r.problem.problem.expect("argmin returns the problem");
        let best = {
            let mut rec = boxed.rec.borrow_mut();
            rec.pending.clear();
            start = to_u(&rec.best_y);
            rec.best
        };
        let improved = restart == 0 || previous - best > opts.f_tol * best.abs();
        previous = best;
        if !converged || !improved || iterations >= opts.max_iters || !best.is_finite() {
            break;
        }
    }
    let r = boxed.rec.into_inner();
    RunOutcome {
        best_y: r.best_y,
        best_cost: r.best,
        evaluations: r.history.len(),
        infinite_costs: r.infinite,
        iterations,
        converged,
        history: r.history,
    }
}

/// The start points in log coordinates: the baseline clipped into the box, then
/// `opts.starts − 1` points uniform in the log box from `opts.seed`. The flag is true when the
/// box excludes the baseline (it was clipped).
pub fn start_points(space: &DesignSpace, opts: &OptimizeOptions) -> (Vec<Vec<f64>>, bool) {
    let yb = space.to_log(&space.baseline);
    let yc = space.clip_log(&yb);
    let clipped = yb.iter().zip(&yc).any(|(a, b)| (a - b).abs() > 0.0);
    let (llo, lhi) = space.log_bounds();
    let mut rng = crate::rng::SplitMix64::new(opts.seed ^ 0x7269_6465_6F70_7431);
    let mut out = vec![yc];
    for _ in 1..opts.starts.max(1) {
        out.push((0..space.dim()).map(|i| llo[i] + (lhi[i] - llo[i]) * rng.next_f64()).collect());
    }
    (out, clipped)
}

/// Log step of the central differences (SPEC §6).
pub const FD_STEP: f64 = 1e-4;

/// Sensitivities ∂ln f/∂ln x_i of the problem's objective at `s`, for each chosen variable, by
/// central differences with step [`FD_STEP`] in the log variables (SPEC §6); the differences
/// may step just outside the box (the model is valid there). NaN when f is not finite and > 0.
pub fn sensitivities(problem: &Problem, s: &Suspension) -> Vec<(Var, f64)> {
    let y = problem.space.to_log(s);
    problem
        .space
        .vars
        .iter()
        .enumerate()
        .map(|(i, &v)| {
            let mut yp = y.clone();
            let mut ym = y.clone();
            yp[i] += FD_STEP;
            ym[i] -= FD_STEP;
            let fp = problem.objective_value(&problem.space.design_unclipped(&yp));
            let fm = problem.objective_value(&problem.space.design_unclipped(&ym));
            let d = if fp.is_finite() && fm.is_finite() && fp > 0.0 && fm > 0.0 {
                (fp.ln() - fm.ln()) / (2.0 * FD_STEP)
            } else {
                f64::NAN
            };
            (v, d)
        })
        .collect()
}

/// Tolerance in log space for a bound to count as active (SPEC §6).
pub const ACTIVE_BOUND_TOL: f64 = 1e-6;

/// The bounds `y` sits on (within [`ACTIVE_BOUND_TOL`] in log space), as "k2z:lower",
/// "c1z:upper", in the order of the space's variables.
pub fn active_bounds(space: &DesignSpace, y: &[f64]) -> Vec<String> {
    let (llo, lhi) = space.log_bounds();
    let mut out = Vec::new();
    for (i, v) in space.vars.iter().enumerate() {
        if (y[i] - llo[i]).abs() <= ACTIVE_BOUND_TOL {
            out.push(format!("{}:lower", v.name()));
        } else if (lhi[i] - y[i]).abs() <= ACTIVE_BOUND_TOL {
            out.push(format!("{}:upper", v.name()));
        }
    }
    out
}

/// One constraint's row in a constrained report (filled by [`constraints`]).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ConstraintRow {
    /// The constraint as written ("secondary-stroke-rms <= 1.0*baseline").
    pub name: String,
    /// Its limit [unit of the constrained quantity].
    pub limit: f64,
    /// Value at the baseline design.
    pub baseline: f64,
    /// Value at the optimum.
    pub optimum: f64,
    /// Margin to the limit (positive = satisfied) [same unit].
    pub margin: f64,
    /// True when |margin| ≤ 1e-3·|limit| (SPEC §6).
    pub active: bool,
    /// Lagrange multiplier μ = −∂f*/∂limit of the original problem (active constraints only)
    /// [objective unit per constraint unit].
    pub multiplier: Option<f64>,
}

/// The constrained part of a result (SPEC §6), filled by [`constraints`].
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ConstrainedReport {
    /// Every constraint's value, limit and margin.
    pub constraints: Vec<ConstraintRow>,
    /// False when no design in the box meets every constraint (the optimum is then the
    /// least-violating design).
    pub feasible: bool,
    /// QP projection steps taken.
    pub qp_steps: usize,
    /// QP steps that fell back (solver status not solved).
    pub qp_fallbacks: usize,
    /// Candidates that violated a constraint.
    pub infeasible_candidates: usize,
    /// Names of constraints that conflict (when infeasible).
    pub conflicting: Vec<String>,
    /// Set when the optimum's undamped body-bounce frequency lies below v/λ_max (SPEC §6).
    pub low_bounce_flag: Option<String>,
}

/// The objective at one operating condition, at the baseline and at the optimum.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ConditionValue {
    /// Speed [km/h].
    pub speed_kmh: f64,
    /// Track spectrum name.
    pub track: String,
    /// Objective at the baseline [objective unit].
    pub baseline: f64,
    /// Objective at the optimum [objective unit].
    pub optimum: f64,
}

/// The result of [`optimize`].
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct OptimizeResult {
    /// The train as built.
    pub baseline: Suspension,
    /// The best design found (inside the box).
    pub optimum: Suspension,
    /// Objective at the baseline (unclipped, even when the box excludes it).
    pub baseline_objective: f64,
    /// Objective at the optimum.
    pub optimum_objective: f64,
    /// 100 · (baseline − optimum) / baseline [%] (positive = better).
    pub improvement_pct: f64,
    /// Every start, in start order (start 0 = the clipped baseline).
    pub starts: Vec<RunOutcome>,
    /// max − min of the starts' best objectives [objective unit] (+∞ if a start found nothing
    /// finite).
    pub starts_spread: f64,
    /// True when the box excludes the baseline (start 0 was clipped into it).
    pub baseline_clipped: bool,
    /// Cost evaluations over all starts.
    pub evaluations: usize,
    /// How many evaluations were +∞.
    pub infinite_costs: usize,
    /// Convergence of the winning start: (evaluation number from 1, best objective so far).
    pub convergence: Vec<(usize, f64)>,
    /// Index of the winning start.
    pub best_start: usize,
    /// Bounds the optimum sits on ("k2z:lower", …).
    pub active_bounds: Vec<String>,
    /// ∂ln f/∂ln x_i at the optimum per chosen variable.
    pub sensitivities: Vec<(Var, f64)>,
    /// The objective at every operating condition.
    pub per_condition: Vec<ConditionValue>,
    /// The constrained report (None for an unconstrained problem).
    pub constrained: Option<ConstrainedReport>,
    /// Wall time of the optimisation itself [s] (not of preparing scenarios or writing files).
    pub wall_s: f64,
}

/// Optimises a problem: every start (see [`start_points`]) with [`nelder_mead`] in parallel
/// (rayon, current thread pool; results collected in start order so the thread count never
/// changes the result), the best start wins (the lowest index on ties). `progress(done, total)`
/// is called as starts finish (from worker threads, in any order). Problems with constraints are
/// handed to [`constraints`].
pub fn optimize(problem: &Problem, opts: &OptimizeOptions, progress: &(dyn Fn(usize, usize) + Sync)) -> OptimizeResult {
    if !problem.constraints.is_empty() {
        return constraints::optimize_constrained(problem, opts, progress);
    }
    let t0 = std::time::Instant::now();
    let (starts_y, baseline_clipped) = start_points(&problem.space, opts);
    let total = starts_y.len();
    let done = AtomicUsize::new(0);
    let cost = |y: &[f64]| problem.log_cost(y);
    let runs: Vec<RunOutcome> = starts_y
        .par_iter()
        .map(|y0| {
            let r = nelder_mead(&cost, y0, &problem.space, opts);
            progress(done.fetch_add(1, Ordering::SeqCst) + 1, total);
            r
        })
        .collect();
    finish_result(problem, runs, baseline_clipped, None, t0.elapsed().as_secs_f64())
}

/// Assembles an [`OptimizeResult`] from finished starts (also used by the constrained variant):
/// picks the winner (lowest cost, lowest index on ties), and computes the spread, the active
/// bounds, the sensitivities and the per-condition values.
pub fn finish_result(
    problem: &Problem,
    runs: Vec<RunOutcome>,
    baseline_clipped: bool,
    constrained: Option<ConstrainedReport>,
    wall_s: f64,
) -> OptimizeResult {
    let mut best_start = 0;
    for (i, r) in runs.iter().enumerate() {
        if r.best_cost < runs[best_start].best_cost {
            best_start = i;
        }
    }
    let best = &runs[best_start];
    let optimum = problem.space.design(&best.best_y);
    let baseline = problem.space.baseline;
    let baseline_objective = problem.objective_value(&baseline);
    let optimum_objective = problem.objective_value(&optimum);
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for r in &runs {
        lo = lo.min(r.best_cost);
        hi = hi.max(r.best_cost);
    }
    let starts_spread = if hi.is_finite() { hi - lo } else { f64::INFINITY };
    let bv = problem.condition_values(&baseline);
    let ov = problem.condition_values(&optimum);
    let per_condition = problem
        .scenarios
        .iter()
        .zip(bv.iter().zip(&ov))
        .map(|(sc, (b, o))| ConditionValue {
            speed_kmh: sc.spec.speed * 3.6,
            track: sc.spec.spectrum.name(),
            baseline: *b,
            optimum: *o,
        })
        .collect();
    OptimizeResult {
        baseline,
        optimum,
        baseline_objective,
        optimum_objective,
        improvement_pct: 100.0 * (baseline_objective - optimum_objective) / baseline_objective,
        starts_spread,
        baseline_clipped,
        evaluations: runs.iter().map(|r| r.evaluations).sum(),
        infinite_costs: runs.iter().map(|r| r.infinite_costs).sum(),
        convergence: best.history.iter().enumerate().map(|(i, c)| (i + 1, *c)).collect(),
        best_start,
        active_bounds: active_bounds(&problem.space, &best.best_y),
        sensitivities: sensitivities(problem, &optimum),
        per_condition,
        constrained,
        wall_s,
        starts: runs,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn space2() -> DesignSpace {
        let b = Suspension { k1z: 1.0, c1z: 2.0, k2z: 3.0, c2z: 4.0 };
        DesignSpace::relative(b, vec![Var::C1z, Var::C2z], 0.5, 2.0).unwrap()
    }

    #[test]
    fn nelder_mead_finds_interior_and_bound_minima_of_a_quadratic() {
        // Closed form: min of (y0 − a)² + (y1 − b)² over a box is the projection of (a, b).
        let s = space2();
        let (llo, lhi) = s.log_bounds();
        let target = [(2.0f64 * 1.2).ln(), (4.0f64 * 3.0).ln()]; // c2z target outside (above 2x)
        let cost = |y: &[f64]| (y[0] - target[0]).powi(2) + (y[1] - target[1]).powi(2) + 1.0;
        let r = nelder_mead(&cost, &s.to_log(&s.baseline), &s, &OptimizeOptions::default());
        assert!(r.converged);
        assert!((r.best_y[0] - target[0]).abs() < 1e-5, "{:?}", r.best_y);
        assert!(r.best_y[1] <= lhi[1] && r.best_y[1] >= llo[1]);
        assert_eq!(active_bounds(&s, &r.best_y), vec!["c2z:upper".to_string()]);
        assert_eq!(r.history.len(), r.evaluations);
        assert_eq!(r.infinite_costs, 0);
    }

    #[test]
    fn infinite_costs_are_counted_not_nan() {
        // A cost that is NaN on half the box: the optimiser must still end at a finite point.
        let s = space2();
        let cost = |y: &[f64]| if y[0] > 2.0f64.ln() { f64::NAN } else { (y[0] - 0.5).powi(2) + (y[1] - 1.5).powi(2) };
        let r = nelder_mead(&cost, &s.to_log(&s.baseline), &s, &OptimizeOptions::default());
        assert!(r.best_cost.is_finite());
        assert!(r.infinite_costs > 0);
    }

    #[test]
    fn parsing_refuses_unknown_names() {
        assert!(matches!(Var::parse("k3z"), Err(Error::UnknownName { .. })));
        assert!(matches!(Objective::parse("comfort", None), Err(Error::UnknownName { .. })));
        assert!(Objective::parse("wz", Some("wb")).is_err());
        assert_eq!(Objective::parse("iso2631", Some("wb")).unwrap(), Objective::Iso2631(Weighting::Wb));
        assert!(DesignSpace::relative(Suspension { k1z: 1.0, c1z: 1.0, k2z: 1.0, c2z: 1.0 }, vec![Var::K1z], 2.0, 2.0)
            .is_err());
        assert!(DesignSpace::relative(Suspension { k1z: 1.0, c1z: 1.0, k2z: 1.0, c2z: 1.0 }, vec![Var::K1z], 0.0, 2.0)
            .is_err());
    }
}
