//! Sweep plans: the TOML file (`configs/sweeps/*.toml`), its validation into a [`Plan`], the
//! deterministic case enumeration and the plan hash.
//!
//! Case ids: the cases are numbered `0 … total−1` in the order scenario outer, design inner:
//! `case_id = scenario_index · designs + design_index`, scenarios ordered train, speed, track
//! (as listed in the plan), so a run prepares each scenario once and the scenario changes only
//! every `designs` cases. Designs: for `grid`, the full factorial with the last variable
//! varying fastest, variables in the fixed order k1z, c1z, k2z, c2z, bending_hz (whatever the
//! order in the file); for `lhs` and `sobol`, point `design_index` of the sample. The same
//! designs are used for every scenario. Bounds are in SI; `log` spaces the points evenly in ln x.
//!
//! Flexible body (SPEC §9): a `[body_flex]` table (the keys of a vehicle file's) gives every
//! train of the plan that body, key by key over a train file's own table
//! ([`BodyFlexFile::over`]); `[vars.bending_hz]` varies its bending frequency like a design
//! variable (then the table may leave out `bending_hz`/`ei_nm2`, and a train's own
//! `[body_flex]` is enough). The trains' bodies are part of the canonical plan, so the hash
//! changes with them; a rigid plan's canonical JSON is as before.
//!
//! The plan hash is SHA-256 of the canonical plan: the validated plan as compact JSON with the
//! variables in canonical order and every train resolved to its parameters (and tabulated
//! spectra to their rows), so formatting, comments and key order do not change it, but any
//! value that changes a row does.

use super::layout::{Index, Layout, Param};
use super::lhs::LatinHypercube;
use super::saltelli::{self, Saltelli};
use super::sobol::Sobol;
use crate::config::{builtin_keys, element_notes, BodyFlexFile, Train};
use crate::error::{Error, Result};
use crate::evaluate::ScenarioSpec;
use crate::excitation::spectrum::{TrackSpectrum, WavelengthBand};
use crate::model::Suspension;
use crate::optimize::Point;
use crate::settings::Setting;
use serde::{Deserialize, Deserializer, Serialize, Serializer};
use sha2::{Digest, Sha256};
use std::collections::BTreeMap;

mod validate;

pub use validate::Resolver;

/// Largest plan accepted (cases).
pub const MAX_CASES: u64 = 1_000_000_000_000;

/// Sampling method.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Method {
    /// Full factorial grid, `points` per variable.
    Grid,
    /// Latin hypercube of `points` designs.
    Lhs,
    /// Sobol sequence, the first `points` designs.
    Sobol,
    /// Saltelli's scheme for variance-based sensitivity: N = `points` (a power of two) Sobol
    /// points give N·(d+2) designs ([`super::saltelli`]).
    Saltelli,
}

impl Method {
    /// Name as in plans: grid, lhs, sobol.
    pub fn name(self) -> &'static str {
        match self {
            Method::Grid => "grid",
            Method::Lhs => "lhs",
            Method::Sobol => "sobol",
            Method::Saltelli => "saltelli",
        }
    }
}

/// Spacing of a variable's points.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum Scale {
    /// Evenly spaced in ln x (the default: suspension parameters span decades).
    #[default]
    Log,
    /// Evenly spaced in x.
    Linear,
}

/// One `[vars.NAME]` table as written.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct VarFile {
    /// Lower bound [SI: N/m or N·s/m].
    pub min: f64,
    /// Upper bound [SI].
    pub max: f64,
    /// `log` (default) or `linear`.
    #[serde(default)]
    pub scale: Scale,
    /// Grid only: points of this variable (default: the plan's `points`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub points: Option<u64>,
}

/// The `[scenario]` table as written.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub struct ScenarioFile {
    /// Speeds [km/h] (default: each train's service speed).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub speeds_kmh: Option<Vec<f64>>,
    /// Track spectra by name or CSV file (default: german-low).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub tracks: Option<Vec<String>>,
    /// Wavelength band [m] as [min, max] (default [1, 150]).
    #[serde(default, skip_serializing_if = "Option::is_none", deserialize_with = "crate::util::exact_array")]
    pub wavelength_m: Option<[f64; 2]>,
    /// Body points the post-processing ranks designs at: centre, front, rear, max (default
    /// centre). Every row holds the indices at all three points whatever this says.
    #[serde(default, skip_serializing_if = "Option::is_none", deserialize_with = "points_de")]
    pub points: Option<Vec<Point>>,
}

/// A plan file as written (`deny_unknown_fields`: a typo fails).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PlanFile {
    /// Sweep name: the results folder `results/<name>/`.
    pub name: String,
    /// Train keys (or `all`, or vehicle TOML files when run from the command line).
    pub trains: Vec<String>,
    /// `grid`, `lhs`, `sobol` or `saltelli`.
    pub method: Method,
    /// Points per variable (grid), in total (lhs, sobol) or the Sobol points N of a Saltelli
    /// design (N·(d+2) designs).
    pub points: u64,
    /// Seed of the Latin hypercube and of the Saltelli bootstrap (ignored by grid and sobol;
    /// default 1).
    #[serde(default = "default_seed")]
    pub seed: u64,
    /// Index the post-processing ranks by: wz (default), wz_seed, a_rms, aw_sperling, aw_wk,
    /// aw_wb.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub objective: Option<Index>,
    /// How many best designs per scenario and point go to best.csv (default 10).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub best: Option<usize>,
    /// Design variables.
    pub vars: BTreeMap<String, VarFile>,
    /// Scenario variables.
    #[serde(default)]
    pub scenario: ScenarioFile,
    /// The flexible body of every train of the plan (SPEC §9).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub body_flex: Option<BodyFlexFile>,
    /// `[vehicle]` keys set for every train of the plan, as `--set` does (e.g. `k2s = 5e6`,
    /// SPEC §10).
    #[serde(default, skip_serializing_if = "BTreeMap::is_empty")]
    pub vehicle: BTreeMap<String, f64>,
}

fn default_seed() -> u64 {
    1
}

/// Reads `scenario.points` through [`Point::parse`] (an unknown name is refused with the
/// allowed ones, at its line).
fn points_de<'de, D: Deserializer<'de>>(d: D) -> std::result::Result<Option<Vec<Point>>, D::Error> {
    let names = Vec::<String>::deserialize(d)?;
    names
        .iter()
        .map(|n| Point::parse(n).map_err(serde::de::Error::custom))
        .collect::<std::result::Result<_, _>>()
        .map(Some)
}

/// A validated design variable: which one, its range and spacing.
#[derive(Debug, Clone, PartialEq)]
pub struct DesignVar {
    /// The variable.
    pub var: Param,
    /// Lower bound [SI].
    pub min: f64,
    /// Upper bound [SI].
    pub max: f64,
    /// Spacing.
    pub scale: Scale,
    /// Grid points of this variable (lhs/sobol: the plan's total).
    pub points: u64,
}

/// Serialized (in the canonical plan the hash is taken of) as format 1 wrote it: name, slot
/// (the index in k1z, c1z, k2z, c2z), min, max, scale, points.
impl Serialize for DesignVar {
    fn serialize<S: Serializer>(&self, s: S) -> std::result::Result<S::Ok, S::Error> {
        use serde::ser::SerializeStruct;
        let mut st = s.serialize_struct("DesignVar", 6)?;
        st.serialize_field("name", &self.var)?;
        st.serialize_field("slot", &self.var.slot())?;
        st.serialize_field("min", &self.min)?;
        st.serialize_field("max", &self.max)?;
        st.serialize_field("scale", &self.scale)?;
        st.serialize_field("points", &self.points)?;
        st.end()
    }
}

impl DesignVar {
    /// Name: k1z, c1z, k2z, c2z or bending_hz.
    pub fn name(&self) -> &'static str {
        self.var.name()
    }

    /// The value at unit coordinate `u` ∈ [0, 1] (exact bounds at 0 and 1).
    pub fn at(&self, u: f64) -> f64 {
        if u <= 0.0 {
            return self.min;
        }
        if u >= 1.0 {
            return self.max;
        }
        match self.scale {
            Scale::Log => (self.min.ln() + u * (self.max.ln() - self.min.ln())).exp(),
            Scale::Linear => self.min + u * (self.max - self.min),
        }
    }

    /// Grid value number `i` of `points` (one point: the middle of the range).
    pub fn grid_value(&self, i: u64) -> f64 {
        if self.points == 1 {
            return self.at(0.5);
        }
        self.at(i as f64 / (self.points - 1) as f64)
    }
}

/// The most points of a grid variable whose values are tabulated when the plan is validated
/// (8 bytes each).
const GRID_TABLE: u64 = 1 << 16;

/// A distinct scenario of the plan.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PlanScenario {
    /// Index into [`Plan::trains`].
    pub train: usize,
    /// Speed [km/h] as written (or the train's service speed).
    pub speed_kmh: f64,
    /// Index into [`Plan::tracks`].
    pub track: usize,
}

/// A validated plan.
#[derive(Debug, Clone)]
pub struct Plan {
    /// The plan as written.
    pub file: PlanFile,
    /// Resolved trains, in plan order.
    pub trains: Vec<Train>,
    /// Track names as written and their spectra.
    pub tracks: Vec<(String, TrackSpectrum)>,
    /// Wavelength band.
    pub band: WavelengthBand,
    /// Design variables in canonical order.
    pub vars: Vec<DesignVar>,
    /// Distinct scenarios in enumeration order.
    pub scenarios: Vec<PlanScenario>,
    /// Designs per scenario.
    pub designs: u64,
    /// Ranking points.
    pub rank_points: Vec<Point>,
    /// Ranking index.
    pub objective: Index,
    /// Best designs kept per scenario and point.
    pub best: usize,
    /// Notes and warnings for the user (`note: …`, `warning: …`): defaulted body lengths,
    /// implausible bending frequencies.
    pub notes: Vec<String>,
    /// Per train (plan order): its flexible body as built, the baseline's body; in a plan that
    /// varies `bending_hz` (where every train's body in [`Plan::trains`] carries the range's
    /// lower end) the body before the variable replaced its frequency: the plan's `[body_flex]`
    /// with its own `bending_hz` or `ei_nm2`, else the train file's; `None` for a body rigid as
    /// built or one whose only frequency is the variable's. Not part of the plan hash (no row
    /// depends on it).
    pub built_bodies: Vec<Option<crate::model::flex::BodyFlex>>,
    sampler: Sampler,
    layout: Layout,
    canonical: String,
    hash: String,
}

/// The designs' generator. The Latin hypercube's permutations (4 bytes per point and
/// variable) are drawn on first use ([`Plan::prepare_designs`]), not while the plan is
/// validated: a plan is checked, hashed and merged without them, and the command line can
/// refuse an oversized plan before the memory is taken.
#[derive(Debug, Clone)]
enum Sampler {
    /// Each variable's grid values, index by index ([`DesignVar::grid_value`], made once; empty
    /// for a variable of more than [`GRID_TABLE`] points, whose values are made per case).
    Grid(Vec<Vec<f64>>),
    Lhs(std::sync::OnceLock<LatinHypercube>),
    Sobol(Sobol),
    Saltelli(Saltelli),
}

impl Plan {
    /// The validated plan as compact JSON, variables in canonical order, trains and tabulated
    /// spectra resolved (what the hash is taken of).
    fn canonical_json(&self) -> String {
        let tracks: Vec<serde_json::Value> = self
            .tracks
            .iter()
            .map(|(n, s)| match s {
                TrackSpectrum::Tabulated { omega, s, .. } => serde_json::json!({"name": n, "omega": omega, "s": s}),
                _ => serde_json::json!({"name": n}),
            })
            .collect();
        let v = serde_json::json!({
            "format": 1,
            "name": self.file.name,
            "method": self.file.method,
            "seed": self.file.seed,
            "vars": self.vars,
            "trains": self.trains,
            "speeds_kmh": self.file.scenario.speeds_kmh,
            "tracks": tracks,
            "wavelength_m": [self.band.min_m, self.band.max_m],
            "rank_points": self.rank_points,
            "objective": self.objective,
            "best": self.best,
        });
        serde_json::to_string(&v).expect("plain JSON")
    }

    /// The canonical plan (compact JSON) the hash is taken of.
    pub fn canonical(&self) -> &str {
        &self.canonical
    }

    /// `sha256:<hex>` of [`Plan::canonical`].
    pub fn hash(&self) -> &str {
        &self.hash
    }

    /// Total number of cases.
    pub fn total(&self) -> u64 {
        self.scenarios.len() as u64 * self.designs
    }

    /// The generator, as recorded in the manifest.
    pub fn generator(&self) -> String {
        match self.file.method {
            Method::Grid => {
                "full factorial grid, last variable fastest, variables in the order k1z, c1z, k2z, c2z".into()
            }
            Method::Lhs => format!("{} (seed {})", super::lhs::GENERATOR, self.file.seed),
            Method::Sobol => super::sobol::generator(self.vars.len()),
            Method::Saltelli => saltelli::generator(self.vars.len()),
        }
    }

    /// Splits a case id into (scenario index, design index).
    pub fn split_id(&self, case_id: u64) -> (usize, u64) {
        ((case_id / self.designs) as usize, case_id % self.designs)
    }

    /// The quantities the plan varies, in the order of [`Plan::vars`].
    pub fn params(&self) -> Vec<Param> {
        self.vars.iter().map(|v| v.var).collect()
    }

    /// Variable values [SI] of design `d`, in the order of [`Plan::vars`].
    pub fn design_values(&self, d: u64, out: &mut [f64]) {
        match &self.sampler {
            Sampler::Grid(values) => {
                let mut rest = d;
                for (k, v) in self.vars.iter().enumerate().rev() {
                    let i = rest % v.points;
                    out[k] = values[k].get(i as usize).copied().unwrap_or_else(|| v.grid_value(i));
                    rest /= v.points;
                }
            }
            Sampler::Lhs(cell) => {
                let l = cell.get_or_init(|| LatinHypercube::new(self.designs, self.vars.len(), self.file.seed));
                for (k, v) in self.vars.iter().enumerate() {
                    out[k] = v.at(l.coordinate(d, k));
                }
            }
            Sampler::Sobol(s) => {
                for (k, v) in self.vars.iter().enumerate() {
                    out[k] = v.at(s.coordinate(d, k));
                }
            }
            Sampler::Saltelli(s) => {
                for (k, v) in self.vars.iter().enumerate() {
                    out[k] = v.at(s.coordinate(d, k));
                }
            }
        }
    }

    /// Draws what the designs need before the first [`Plan::design_values`] (the Latin
    /// hypercube's permutations), with the allocation checked: an error instead of an abort
    /// when the memory is not there. Idempotent; nothing to do for grid and Sobol plans.
    pub fn prepare_designs(&self) -> Result<()> {
        if let Sampler::Lhs(cell) = &self.sampler {
            if cell.get().is_none() {
                let _ = cell.set(LatinHypercube::try_new(self.designs, self.vars.len(), self.file.seed)?);
            }
        }
        Ok(())
    }

    /// The suspension of case design `d` on scenario `s`: the variables set, the others at the
    /// train's baseline.
    pub fn design(&self, s: usize, values: &[f64]) -> Suspension {
        let mut d = self.trains[self.scenarios[s].train].baseline();
        for (v, x) in self.vars.iter().zip(values) {
            if let Some(var) = v.var.suspension() {
                d = d.with_value(var.index(), *x);
            }
        }
        d
    }

    /// The specification to prepare scenario `s` with, as multiples of the baseline: each
    /// varied parameter over its own range and the baseline (`param_box`), the others at the
    /// baseline, so the grid is refined for the designs the plan can produce; `box_lo`/`box_hi`
    /// enclose them all.
    pub fn scenario_spec(&self, s: usize) -> ScenarioSpec {
        let sc = &self.scenarios[s];
        let base = self.trains[sc.train].baseline();
        let mut ranges = [(1.0f64, 1.0f64); 5];
        for v in &self.vars {
            if let Some(var) = v.var.suspension() {
                let r = &mut ranges[var.index()];
                r.0 = r.0.min(v.min / var.of_design(&base));
                r.1 = r.1.max(v.max / var.of_design(&base));
            }
        }
        let lo = ranges.iter().map(|r| r.0).fold(1.0f64, f64::min);
        let mut hi = ranges.iter().map(|r| r.1).fold(1.0f64, f64::max);
        if hi <= lo {
            hi = lo * 1.000_001;
        }
        ScenarioSpec {
            speed: sc.speed_kmh / 3.6,
            spectrum: self.tracks[sc.track].1.clone(),
            band: self.band,
            box_lo: lo,
            box_hi: hi,
            param_box: Some(ranges),
            bending_hz_range: self.bending_var().map(|v| (v.min, v.max)),
        }
    }

    /// The `[vars.bending_hz]` variable, when the plan varies the bending frequency.
    pub fn bending_var(&self) -> Option<&DesignVar> {
        self.vars.iter().find(|v| v.var == Param::BendingHz)
    }

    /// The vehicle of case `values` on scenario `s`: the train's with the case's suspension (its
    /// c2r, when the plan varies it, reaches the air spring as in every other evaluation) and,
    /// when the plan varies it, the case's bending frequency (SPEC §9).
    pub fn vehicle(&self, s: usize, values: &[f64]) -> crate::model::Vehicle {
        let mut v = self.train_of(s).vehicle.with_suspension(self.design(s, values));
        if let Some(k) = self.vars.iter().position(|x| x.var == Param::BendingHz) {
            v.flex = v.flex.map(|f| crate::model::flex::BodyFlex { bending_hz: values[k], ..f });
        }
        v
    }

    /// The train of scenario `s`.
    pub fn train_of(&self, s: usize) -> &Train {
        &self.trains[self.scenarios[s].train]
    }

    /// The track name of scenario `s`.
    pub fn track_of(&self, s: usize) -> &str {
        &self.tracks[self.scenarios[s].track].0
    }

    /// The column table of this plan's cases.csv.
    pub fn layout(&self) -> &Layout {
        &self.layout
    }

    /// True for a grid that steps through one variable with one train, one track and several
    /// speeds (the heat map over variable × speed; [`Plan::speed_axis`]).
    pub fn is_var_speed_grid(&self) -> bool {
        self.speed_axis().is_some()
    }

    /// True for a grid that steps through exactly two variables (heat maps; [`Plan::heat_axes`]).
    pub fn is_two_variable_grid(&self) -> bool {
        self.heat_axes().is_some()
    }

    /// The variables a grid plan steps through: those of two or more points, in the order of
    /// [`Plan::vars`] (a variable of one point is held at the middle of its range). Empty for
    /// the other methods.
    pub fn grid_axes(&self) -> Vec<usize> {
        if self.file.method != Method::Grid {
            return Vec::new();
        }
        (0..self.vars.len()).filter(|&k| self.vars[k].points >= 2).collect()
    }

    /// The two variables of a grid that steps through exactly two (the heat maps' x and y).
    pub fn heat_axes(&self) -> Option<[usize; 2]> {
        match self.grid_axes()[..] {
            [a, b] => Some([a, b]),
            _ => None,
        }
    }

    /// The variable of a grid that steps through exactly one, with one train, one track and
    /// several speeds (the heat map over variable × speed).
    pub fn speed_axis(&self) -> Option<usize> {
        let one = self.trains.len() == 1 && self.tracks.len() == 1 && self.scenarios.len() > 1;
        match self.grid_axes()[..] {
            [a] if one => Some(a),
            _ => None,
        }
    }

    /// How the grid index of variable `k` is read off a design number of a grid plan (the
    /// last variable varies fastest).
    pub fn grid_axis(&self, k: usize) -> GridAxis {
        let inner = self.vars[k + 1..].iter().map(|v| v.points).product();
        GridAxis { inner, points: self.vars[k].points, first: k == 0 }
    }
}

/// How a grid variable's index is read off a design number `d`: `(d / inner) % points`, the
/// division skipped for the last variable and the remainder for the first
/// ([`Plan::grid_axis`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GridAxis {
    inner: u64,
    points: u64,
    first: bool,
}

impl GridAxis {
    /// The variable's grid index in design `d`.
    pub fn index(self, d: u64) -> u64 {
        let q = if self.inner == 1 { d } else { d / self.inner };
        if self.first {
            q
        } else {
            q % self.points
        }
    }
}

pub use crate::util::round_sig;

/// A shard `I/N`: the contiguous block of case ids `[⌊(I−1)·T/N⌋, ⌊I·T/N⌋)` of a plan of T
/// cases, so the N shards partition the plan, each is one range in id order (a merge is a
/// concatenation) and each prepares only the scenarios its block touches.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct Shard {
    /// 1-based index I.
    pub index: u64,
    /// Count N.
    pub count: u64,
}

impl Shard {
    /// The whole plan (1/1).
    pub const ALL: Shard = Shard { index: 1, count: 1 };

    /// Parses `I/N` with 1 ≤ I ≤ N.
    pub fn parse(s: &str) -> Result<Shard> {
        let bad = || {
            Error::invalid("--shard", s, "I/N with 1 <= I <= N (e.g. 3/8, or $SLURM_ARRAY_TASK_ID/8 with --array=1-8)")
        };
        let (i, n) = s.split_once('/').ok_or_else(bad)?;
        let (index, count): (u64, u64) = (i.trim().parse().map_err(|_| bad())?, n.trim().parse().map_err(|_| bad())?);
        if count == 0 || index == 0 || index > count {
            return Err(bad());
        }
        Ok(Shard { index, count })
    }

    /// The case-id range of this shard in a plan of `total` cases.
    pub fn range(&self, total: u64) -> std::ops::Range<u64> {
        let at = |k: u64| ((u128::from(k) * u128::from(total)) / u128::from(self.count)) as u64;
        at(self.index - 1)..at(self.index)
    }

    /// `I-of-N`, for folder names.
    pub fn label(&self) -> String {
        format!("{}-of-{}", self.index, self.count)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const ISSUE_PLAN: &str = r#"
name = "ice3-damping"
trains = ["ice3"]
method = "grid"            # grid | lhs | sobol
points = 40                # per variable for grid, in total for lhs and sobol
seed = 1
[vars.c1z]
min = 10e3
max = 100e3
scale = "log"
[vars.c2z]
min = 10e3
max = 100e3
scale = "log"
[scenario]
speeds_kmh = [250, 300]
tracks = ["german-low"]
"#;

    #[test]
    fn the_issue_plan_parses_and_enumerates() {
        let p = Plan::from_toml_str(ISSUE_PLAN, "issue.toml").unwrap();
        assert_eq!(p.designs, 1600);
        assert_eq!(p.scenarios.len(), 2);
        assert_eq!(p.total(), 3200);
        let mut v = [0.0; 2];
        p.design_values(0, &mut v);
        assert_eq!(v.map(f64::to_bits), [10e3f64.to_bits(); 2]);
        p.design_values(1599, &mut v);
        assert_eq!(v.map(f64::to_bits), [100e3f64.to_bits(); 2]);
        // Design 1 steps the last variable (c2z) by one log step: 10e3 · 10^(1/39).
        p.design_values(1, &mut v);
        assert!((v[0] - 10e3).abs() < 1e-9 && (v[1] / (10e3 * 10f64.powf(1.0 / 39.0)) - 1.0).abs() < 1e-14);
        assert_eq!(p.split_id(1600), (1, 0));
        let s = p.design(0, &v);
        assert_eq!(s.k1z.to_bits(), p.trains[0].baseline().k1z.to_bits());
        let spec = p.scenario_spec(1);
        assert!((spec.speed - 300.0 / 3.6).abs() < 1e-12);
        assert!(spec.box_lo <= 10e3 / 54e3 + 1e-12 && spec.box_hi >= 100e3 / 29e3 - 1e-12);
    }

    #[test]
    fn tabulated_grid_values_are_the_computed_ones() {
        // Every design of a two-variable grid, and a variable too long to tabulate: each value
        // is the bits grid_value computes, variable by variable (the last one fastest).
        let p = Plan::from_toml_str(ISSUE_PLAN, "issue.toml").unwrap();
        let mut v = [0.0; 2];
        for d in 0..p.designs {
            p.design_values(d, &mut v);
            let want = [p.vars[0].grid_value(d / 40), p.vars[1].grid_value(d % 40)];
            assert_eq!(v.map(f64::to_bits), want.map(f64::to_bits), "design {d}");
        }
        let long = format!(
            "name='g'\ntrains=['thalys']\nmethod='grid'\npoints=2\n[vars.c1z]\nmin=1e4\nmax=1e5\n\
             [vars.c2z]\nmin=1e4\nmax=1e5\npoints={}\n",
            GRID_TABLE + 3
        );
        let p = Plan::from_toml_str(&long, "g.toml").unwrap();
        let n = GRID_TABLE + 3;
        for d in [0, 1, GRID_TABLE - 1, GRID_TABLE, n - 1, n, n + GRID_TABLE + 1, 2 * n - 1] {
            p.design_values(d, &mut v);
            let want = [p.vars[0].grid_value(d / n), p.vars[1].grid_value(d % n)];
            assert_eq!(v.map(f64::to_bits), want.map(f64::to_bits), "design {d}");
        }
        assert_eq!(v[1].to_bits(), 1e5f64.to_bits());
    }

    #[test]
    fn hash_ignores_layout_and_sees_values() {
        let a = Plan::from_toml_str(ISSUE_PLAN, "a").unwrap();
        let reordered = "name = 'ice3-damping'\nmethod = 'grid'\ntrains = ['ice3']\npoints = 40\n\
            [scenario]\ntracks = ['german-low']\nspeeds_kmh = [250.0, 300.0]\n\
            [vars.c2z]\nmax = 1e5 # comment\nmin = 10000.0\n[vars.c1z]\nmin = 1e4\nmax = 100000\nscale = 'log'\n";
        let b = Plan::from_toml_str(reordered, "b").unwrap();
        assert_eq!(a.hash(), b.hash());
        let c = Plan::from_toml_str(&ISSUE_PLAN.replace("points = 40", "points = 41"), "c").unwrap();
        assert_ne!(a.hash(), c.hash());
    }

    #[test]
    fn a_vehicle_table_sets_keys_of_every_train() {
        // Issue 10: a plan's [vehicle] table does what --set does, for every train; the hash sees it.
        let text = format!("{ISSUE_PLAN}[vehicle]\nk2s = 5e6\nk2r = 1.5e6\nc2r = 60e3\n");
        let p = Plan::from_toml_str(&text, "v.toml").unwrap();
        let e = p.trains[0].vehicle.elements;
        assert_eq!((e.k1s, e.k2s, e.k2r, e.c2r), (None, Some(5e6), Some(1.5e6), Some(60e3)));
        assert_ne!(p.hash(), Plan::from_toml_str(ISSUE_PLAN, "a").unwrap().hash());
        let bad = err_of(&format!("{ISSUE_PLAN}[vehicle]\nk2r = 1.5e6\n"));
        assert!(bad.contains("vehicle.k2r") && bad.contains("together with c2r") && bad.contains("line 19"), "{bad}");
        // c2r as a variable: with the air spring, and refused without it.
        let c2r = format!("{ISSUE_PLAN}[vars.c2r]\nmin = 30e3\nmax = 90e3\n[vehicle]\nk2r = 1.5e6\nc2r = 60e3\n");
        let p = Plan::from_toml_str(&c2r, "c.toml").unwrap();
        let mut v = vec![0.0; p.vars.len()];
        p.design_values(p.designs - 1, &mut v);
        assert_eq!(p.design(0, &v).c2r, Some(90e3));
        let no = err_of(&format!("{ISSUE_PLAN}[vars.c2r]\nmin = 30e3\nmax = 90e3\n"));
        assert!(no.contains("vars.c2r") && no.contains("air-spring reservoir"), "{no}");
        let unknown = err_of(&format!("{ISSUE_PLAN}[vehicle]\nk9s = 1.0\n"));
        assert!(unknown.contains("k9s") && unknown.contains("vehicle.k1s"), "{unknown}");
    }

    fn err_of(text: &str) -> String {
        Plan::from_toml_str(text, "bad.toml").unwrap_err().to_string()
    }

    #[test]
    fn bad_plans_are_refused_with_their_line() {
        let e = err_of(&ISSUE_PLAN.replace("[vars.c2z]", "[vars.c3z]"));
        assert!(
            e.contains("unknown design variable 'c3z'") && e.contains("k1z, c1z, k2z, c2z") && e.contains("line 11"),
            "{e}"
        );
        let e = err_of(
            &ISSUE_PLAN.replace("max = 100e3\nscale = \"log\"\n[vars.c2z]", "max = 5e3\nscale = \"log\"\n[vars.c2z]"),
        );
        assert!(e.contains("vars.c1z") && e.contains("min < max"), "{e}");
        let e = err_of(&ISSUE_PLAN.replace("points = 40", "points = 0"));
        assert!(e.contains("points = 0") && e.contains("at least 1"), "{e}");
        let e = err_of(&ISSUE_PLAN.replace("[\"ice3\"]", "[\"ice4\"]"));
        assert!(e.contains("unknown train 'ice4'") && e.contains("line 3"), "{e}");
        let e = err_of(&ISSUE_PLAN.replace("seed = 1", "sed = 1"));
        assert!(e.contains("unknown field") && e.contains("line 6"), "{e}");
        let e = err_of(&ISSUE_PLAN.replace("german-low", "german-lo"));
        assert!(e.contains("unknown track"), "{e}");
        // Closed sets name the key's value, the allowed values and the line of the value.
        let e = err_of(&ISSUE_PLAN.replace("seed = 1", "objective = \"wz2\""));
        assert!(
            e.contains("unknown objective 'wz2'")
                && e.contains("wz, wz_seed, a_rms, aw_sperling, aw_wk, aw_wb")
                && e.contains("line 6"),
            "{e}"
        );
        let e = err_of(&ISSUE_PLAN.replace("tracks = [", "points = [\"centre\", \"roof\"]\ntracks = ["));
        assert!(
            e.contains("unknown point 'roof'") && e.contains("centre, front, rear, max") && e.contains("line 17"),
            "{e}"
        );
        let e = err_of(&ISSUE_PLAN.replace("scale = \"log\"\n[vars.c2z]", "scale = \"ln\"\n[vars.c2z]"));
        assert!(
            e.contains("unknown variant `ln`") && e.contains("expected `log` or `linear`") && e.contains("line 10"),
            "{e}"
        );
        let e = err_of(&ISSUE_PLAN.replace("[vars.c2z]", "[vars.C2z]"));
        assert!(e.contains("unknown design variable 'C2z'"), "{e}");
    }

    #[test]
    fn shards_partition_the_plan() {
        for total in [0u64, 1, 7, 1000, 1001] {
            for n in 1..=9u64 {
                let mut next = 0;
                for i in 1..=n {
                    let r = Shard { index: i, count: n }.range(total);
                    assert_eq!(r.start, next);
                    next = r.end;
                }
                assert_eq!(next, total);
            }
        }
        assert!(Shard::parse("0/3").is_err() && Shard::parse("4/3").is_err() && Shard::parse("x").is_err());
        assert_eq!(Shard::parse("2/3").unwrap(), Shard { index: 2, count: 3 });
    }

    #[test]
    fn a_saltelli_plan_takes_all_six_variables_and_carries_c2r() {
        // Every sweep variable (c2r with an air spring, bending_hz with a flexible body): the
        // scheme needs 2 x 6 = 12 Sobol dimensions. A_B^(i) differs from A_j in variable i only,
        // taken from B_j; c2r reaches the design, and the air spring of the vehicle a flexible-body
        // case is evaluated with, as the other variables do.
        let text = r#"
name = "six"
trains = ["thalys"]
method = "saltelli"
points = 8
[body_flex]
damping_ratio = 0.02
[vehicle]
k2r = 1.5e6
c2r = 60e3
[vars.k1z]
min = 1e6
max = 3e6
[vars.c1z]
min = 20e3
max = 80e3
[vars.k2z]
min = 1e6
max = 4e6
[vars.c2z]
min = 20e3
max = 80e3
[vars.bending_hz]
min = 8.0
max = 14.0
scale = "linear"
[vars.c2r]
min = 30e3
max = 90e3
"#;
        let p = Plan::from_toml_str(text, "six.toml").unwrap();
        let names: Vec<&str> = p.vars.iter().map(|v| v.name()).collect();
        assert_eq!(names, ["k1z", "c1z", "k2z", "c2z", "bending_hz", "c2r"]);
        assert_eq!((p.designs, p.layout().var(5)), (8 * 8, 9));
        assert_eq!(p.layout().names()[9], "c2r_n_s_per_m");
        let (mut a, mut b, mut ab) = ([0.0; 6], [0.0; 6], [0.0; 6]);
        for j in 0..8u64 {
            p.design_values(j * 8, &mut a);
            p.design_values(j * 8 + 1, &mut b);
            for i in 0..6 {
                p.design_values(j * 8 + 2 + i as u64, &mut ab);
                for m in 0..6 {
                    let want = if m == i { b[m] } else { a[m] };
                    assert_eq!(ab[m].to_bits(), want.to_bits(), "j {j} i {i} m {m}");
                }
            }
            assert_eq!(p.design(0, &b).c2r, Some(b[5]));
            // The vehicle a flexible-body case is evaluated with carries both to the model.
            let v = p.vehicle(0, &b);
            assert_eq!((v.elements.c2r, v.flex.map(|f| f.bending_hz)), (Some(b[5]), Some(b[4])), "j {j}");
            assert!((30e3..=90e3).contains(&b[5]) && (8.0..=14.0).contains(&b[4]), "{b:?}");
        }
    }

    #[test]
    fn sobol_and_lhs_designs_stay_inside_the_bounds() {
        for m in ["lhs", "sobol"] {
            let text = ISSUE_PLAN.replace("\"grid\"", &format!("\"{m}\"")).replace("points = 40", "points = 64");
            let p = Plan::from_toml_str(&text, "p").unwrap();
            assert_eq!(p.designs, 64);
            let mut v = [0.0; 2];
            for d in 0..64 {
                p.design_values(d, &mut v);
                assert!(v.iter().all(|x| (10e3..=100e3).contains(x)), "{m} {d} {v:?}");
            }
        }
    }
}
