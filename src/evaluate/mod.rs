//! `evaluate(design, scenario) -> Evaluation`: the one evaluation path that `analyze`,
//! `optimize`, `sweep` and `table` all use (STYLE.md habit 2), and the scenario it runs on.
//!
//! A [`Scenario`] is prepared once (SPEC §4): the excited band, the frequency nodes and their
//! quadrature weights, the track spectrum, the comfort weightings and the wheelbase delay
//! phasors at every node. The nodes are composite Gauss–Legendre panels in ln f between the
//! break points {v/λ_max, v/λ_min, 0.4, 0.5, 30, 100 Hz} that lie in the excited band, refined
//! adaptively until every output is converged for a set of test designs spread over the
//! optimisation box the scenario is prepared for (corners, centre and seeded interior points),
//! because the resonances move when the parameters move. One evaluation is then a single pass
//! over the nodes with the block-structured kernel ([`crate::response::freq::accumulate`]).
//!
//! For a flexible body (SPEC §9, `vehicle.flex`) the same pass runs the flexible-body kernel
//! ([`crate::response::freq::accumulate_flex`]), fills [`Evaluation::ends`], and the grid is
//! refined for the coupled bending pole of every sampled design and, with
//! [`ScenarioSpec::bending_hz_range`], for bodies spread over that f_b range;
//! [`evaluate_vehicle`] evaluates a full vehicle (suspension and body) on such a scenario.
//!
//! The time-domain objective ([`time::time_evaluate`] on a [`time::TimeScenario`]) lives beside
//! it in [`time`].

use crate::comfort::acceleration_weights_squared;
use crate::comfort::sperling::wz_from_rms_each;
use crate::error::{Error, Result};
use crate::excitation::spectrum::{TrackSpectrum, WavelengthBand};
use crate::model::flex::BodyFlex;
use crate::model::modal::modes;
use crate::model::{Suspension, Vehicle};
pub use crate::response::freq::PrimaryTerms;
use crate::response::freq::{
    accumulate, accumulate_elements, accumulate_elements_travel, accumulate_flex, accumulate_flex_elements,
    accumulate_flex_elements_travel, accumulate_flex_travel, accumulate_general, accumulate_reusing, accumulate_travel,
    BodyEnds, Equivalent, NodeChunk, Sums, FLAT_SUMS, LANES,
};
use crate::response::simd::{with_kernel, Kernel};
use std::f64::consts::PI;

pub mod time;

/// What a scenario is: speed, track, band and the design box it must be accurate for.
#[derive(Debug, Clone, PartialEq)]
pub struct ScenarioSpec {
    /// Vehicle speed [m/s].
    pub speed: f64,
    /// Track irregularity spectrum.
    pub spectrum: TrackSpectrum,
    /// Wavelength band the spectrum is used over (zero outside).
    pub band: WavelengthBand,
    /// Lower box bound as a multiple of the baseline, for every design variable [-].
    pub box_lo: f64,
    /// Upper box bound as a multiple of the baseline [-].
    pub box_hi: f64,
    /// Per-parameter box, factors `[lo, hi]` on the baseline of k1z, c1z, k2z, c2z and c2r (in
    /// [`crate::optimize::Var::index`] order), each inside `[box_lo, box_hi]`: a sweep's
    /// parameters over their own ranges and the ones it does not vary at the baseline (`[1, 1]`),
    /// so the grid is refined for the designs the sweep can produce. `None`: every parameter
    /// over `[box_lo, box_hi]` (analyze, optimize, table).
    pub param_box: Option<[(f64, f64); 5]>,
    /// For a flexible body: the range of bending frequencies f_b [Hz] the grid must also be
    /// accurate for (a sweep that varies `bending_hz`); `None`: the vehicle's own f_b only.
    pub bending_hz_range: Option<(f64, f64)>,
}

impl ScenarioSpec {
    /// The factor range of each of k1z, c1z, k2z, c2z, c2r the grid is refined over:
    /// [`ScenarioSpec::param_box`], or `[box_lo, box_hi]` for all five.
    pub fn ranges(&self) -> [(f64, f64); 5] {
        self.param_box.unwrap_or([(self.box_lo, self.box_hi); 5])
    }

    /// The default scenario of SPEC §4 for a vehicle at `speed`: german-low, 1–150 m, 0.5×–2×.
    pub fn default_at(speed: f64) -> ScenarioSpec {
        ScenarioSpec {
            speed,
            spectrum: TrackSpectrum::named("german-low").expect("built-in spectrum"),
            band: WavelengthBand::default_band(),
            box_lo: 0.5,
            box_hi: 2.0,
            param_box: None,
            bending_hz_range: None,
        }
    }
}

/// Version of the rule that builds a scenario's frequency grid, recorded in a sweep's manifest
/// so that a folder is only resumed or merged with cases of the same grids. 1: one box over all
/// four parameters, 200 pole designs; 2: a sweep's parameters each over its own range (the
/// others at the baseline, [`ScenarioSpec::param_box`]) and the pole designs scaled with the box
/// ([`pole_design_count`]).
pub const GRID_RULE: u32 = 2;

/// What changed between grid rules 1 and 2, in words (for messages).
pub const GRID_RULE_CHANGE: &str =
    "rule 2 refines a sweep's grid for each parameter's own range and samples more designs' poles in a wide box";

/// Grid-refinement settings (defaults meet SPEC §4's 0.1 % with margin).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GridOptions {
    /// Gauss–Legendre points per panel.
    pub order: usize,
    /// A panel is split while its error estimate exceeds this fraction of an output's total.
    pub panel_tol: f64,
    /// Largest panel width as a frequency ratio.
    pub max_ratio: f64,
    /// Number of seeded interior test designs (besides the corners and the centre).
    pub interior_designs: usize,
    /// Panel width limit near resonances: a panel is split while its width exceeds `pole_kappa`
    /// times its distance (in the complex frequency plane, Hz) to the nearest pole of any
    /// sampled design in the box.
    pub pole_kappa: f64,
    /// Number of seeded designs whose poles are sampled (besides corners and centre) in the
    /// default 0.5×–2× box; a wider box gets as many more as keep the same density in each
    /// parameter ([`pole_design_count`]).
    pub pole_designs: usize,
    /// Largest number of quadrature nodes the refinement may reach; a box (or element factors)
    /// that would need more is refused as not converging ([`Scenario::prepare_with`]).
    pub max_nodes: usize,
}

impl Default for GridOptions {
    fn default() -> Self {
        GridOptions {
            order: 5,
            panel_tol: 1e-4,
            max_ratio: 2.0,
            interior_designs: 24,
            pole_kappa: 2.0,
            pole_designs: 200,
            max_nodes: 200_000,
        }
    }
}

/// A prepared scenario: everything that does not depend on the design, computed once.
#[derive(Debug, Clone)]
pub struct Scenario {
    /// The scenario as specified.
    pub spec: ScenarioSpec,
    /// The baseline vehicle (its inertia and geometry are used; the suspension comes from the
    /// design at each evaluation).
    pub vehicle: Vehicle,
    /// The excited band [Hz]: `[v/λ_max, v/λ_min]`.
    pub excited_hz: (f64, f64),
    /// Frequency panels [Hz] of the composite rule.
    pub panels: Vec<(f64, f64)>,
    /// Quadrature nodes [Hz] in ascending order (without padding).
    pub nodes_hz: Vec<f64>,
    chunks: Vec<NodeChunk>,
    /// A number no other scenario prepared by this process has (a clone keeps it: its nodes
    /// are the same), the node-set key of [`evaluate_reusing`].
    id: u64,
}

/// The next [`Scenario::id`].
static NEXT_SCENARIO_ID: std::sync::atomic::AtomicU64 = std::sync::atomic::AtomicU64::new(0);

/// Comfort indices at one body point.
#[derive(Debug, Clone, Copy, PartialEq, Default, serde::Serialize)]
pub struct PointIndices {
    /// Longitudinal position [m].
    pub x_m: f64,
    /// Sperling W_z, PSD form: 4.42 · aw_sperling^0.3 (SPEC §3.1).
    pub wz: f64,
    /// Seed form 4.42 · a_rms^0.3 with the unweighted rms.
    pub wz_seed: f64,
    /// Unweighted rms acceleration over the excited band [m/s²].
    pub a_rms: f64,
    /// B_v-weighted rms over 0.5–30 Hz ∩ excited band [m/s²].
    pub aw_sperling: f64,
    /// ISO 2631-1 Wk-weighted rms over 0.4–100 Hz ∩ excited band [m/s²].
    pub aw_wk: f64,
    /// EN 12299 Wb-weighted rms over 0.4–100 Hz ∩ excited band [m/s²].
    pub aw_wb: f64,
}

impl PointIndices {
    /// Every index NaN (not computed, or a design that cannot be evaluated).
    pub fn nan(x_m: f64) -> Self {
        let n = f64::NAN;
        PointIndices { x_m, wz: n, wz_seed: n, a_rms: n, aw_sperling: n, aw_wk: n, aw_wb: n }
    }
}

/// The largest element, NaN when any element is NaN (`f64::max` would silently skip it, and a
/// skipped stroke would read as a satisfied constraint).
fn largest(x: &[f64]) -> f64 {
    if x.iter().any(|v| v.is_nan()) {
        f64::NAN
    } else {
        x.iter().copied().fold(f64::NEG_INFINITY, f64::max)
    }
}

/// Names of the three standard points, in the order of [`Evaluation::points`].
pub const POINT_NAMES: [&str; 3] = ["centre", "front", "rear"];

/// Every frequency-domain output of one design on one scenario (SPEC §3.4).
#[derive(Debug, Clone, Copy, PartialEq, Default, serde::Serialize)]
pub struct Evaluation {
    /// Indices at the body centre, front (x = +l_c) and rear (x = −l_c).
    pub points: [PointIndices; 3],
    /// rms secondary stroke front, rear [m].
    pub secondary_stroke_rms: [f64; 2],
    /// rms primary stroke, wheelsets 1–4 [m].
    pub primary_stroke_rms: [f64; 4],
    /// rms dynamic wheel load, wheelsets 1–4 [N] (suspension part unless m_w is given).
    pub wheel_load_rms: [f64; 4],
    /// 3σ dynamic wheel load / static wheel load Q₀, wheelsets 1–4 [-].
    pub wheel_load_ratio_3sigma: [f64; 4],
    /// Indices at the body ends, front (x = +L/2) and rear (x = −L/2), for a flexible body with
    /// a length (SPEC §9 "Outputs": `front_end`, `rear_end`); `None` for a rigid body. Not part
    /// of the `max` point, which stays over the three standard points.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub ends: Option<[PointIndices; 2]>,
}

impl Evaluation {
    /// Every output NaN: the result for a design that cannot be evaluated (a parameter that is
    /// not finite or not > 0), so no stroke or load ever reads as 0 and passes a constraint.
    pub fn nan() -> Self {
        let n = f64::NAN;
        Evaluation {
            points: [PointIndices::nan(0.0); 3],
            secondary_stroke_rms: [n; 2],
            primary_stroke_rms: [n; 4],
            wheel_load_rms: [n; 4],
            wheel_load_ratio_3sigma: [n; 4],
            ends: None,
        }
    }

    /// Largest rms secondary stroke [m] (NaN if any element is NaN).
    pub fn max_secondary_stroke_rms(&self) -> f64 {
        largest(&self.secondary_stroke_rms)
    }
    /// Largest rms primary stroke [m] (NaN if any element is NaN).
    pub fn max_primary_stroke_rms(&self) -> f64 {
        largest(&self.primary_stroke_rms)
    }
    /// Largest 3σ wheel-load ratio [-] (NaN if any element is NaN).
    pub fn max_wheel_load_ratio(&self) -> f64 {
        largest(&self.wheel_load_ratio_3sigma)
    }
    /// The first output that is not finite, named as in the reports (`centre wz`, `secondary
    /// stroke rms 1`), with its value; `None` when every output is finite.
    pub fn first_non_finite(&self) -> Option<(String, f64)> {
        let names = POINT_NAMES.iter().chain(["front_end", "rear_end"].iter());
        for (p, name) in self.points.iter().chain(self.ends.iter().flatten()).zip(names) {
            for (what, x) in
                [("wz", p.wz), ("wz_seed", p.wz_seed), ("a_rms", p.a_rms), ("aw_wk", p.aw_wk), ("aw_wb", p.aw_wb)]
            {
                if !x.is_finite() {
                    return Some((format!("{name} {what}"), x));
                }
            }
        }
        let groups: [(&str, &[f64]); 4] = [
            ("secondary stroke rms", &self.secondary_stroke_rms),
            ("primary stroke rms", &self.primary_stroke_rms),
            ("wheel load rms", &self.wheel_load_rms),
            ("wheel load ratio 3 sigma", &self.wheel_load_ratio_3sigma),
        ];
        for (what, xs) in groups {
            if let Some((i, x)) = xs.iter().enumerate().find(|(_, x)| !x.is_finite()) {
                return Some((format!("{what} {}", i + 1), *x));
            }
        }
        None
    }

    /// True when every output is finite.
    pub fn is_finite(&self) -> bool {
        self.points
            .iter()
            .chain(self.ends.iter().flatten())
            .all(|p| p.wz.is_finite() && p.a_rms.is_finite() && p.aw_wk.is_finite() && p.aw_wb.is_finite())
            && self
                .secondary_stroke_rms
                .iter()
                .chain(&self.primary_stroke_rms)
                .chain(&self.wheel_load_rms)
                .all(|x| x.is_finite())
    }
}

/// Gauss–Legendre nodes and weights on [−1, 1] (Newton on P_n, Golub–Welsch-free).
pub fn gauss_legendre(n: usize) -> (Vec<f64>, Vec<f64>) {
    let mut x = vec![0.0; n];
    let mut w = vec![0.0; n];
    for i in 0..n.div_ceil(2) {
        let mut z = (PI * (i as f64 + 0.75) / (n as f64 + 0.5)).cos();
        let mut dp = 0.0;
        for _ in 0..100 {
            let (mut p0, mut p1) = (1.0, z);
            for k in 2..=n {
                let p2 = ((2 * k - 1) as f64 * z * p1 - (k - 1) as f64 * p0) / k as f64;
                p0 = p1;
                p1 = p2;
            }
            let pn = if n == 0 {
                1.0
            } else if n == 1 {
                z
            } else {
                p1
            };
            let pn1 = if n == 1 { 1.0 } else { p0 };
            dp = n as f64 * (z * pn - pn1) / (z * z - 1.0);
            let dz = pn / dp;
            z -= dz;
            if dz.abs() < 1e-16 {
                break;
            }
        }
        x[i] = -z;
        x[n - 1 - i] = z;
        w[i] = 2.0 / ((1.0 - z * z) * dp * dp);
        w[n - 1 - i] = w[i];
    }
    (x, w)
}

/// Per test design, the sums of a panel ([`Sums::flat`]) with its own rule and with the rule on
/// its halves.
type PanelSums = (Vec<[f64; FLAT_SUMS]>, Vec<[f64; FLAT_SUMS]>);

/// Node data builder for one scenario (speed, spectrum, band, geometry).
struct NodeFactory<'a> {
    vehicle: &'a Vehicle,
    spec: &'a ScenarioSpec,
    gl: (Vec<f64>, Vec<f64>),
}

impl NodeFactory<'_> {
    /// The nodes (f, quadrature weight in Hz) of one panel [a, b] Hz, GL in ln f.
    fn panel_nodes(&self, a: f64, b: f64, out: &mut Vec<(f64, f64)>) {
        let (ua, ub) = (a.ln(), b.ln());
        let (c, h) = ((ua + ub) / 2.0, (ub - ua) / 2.0);
        for (x, w) in self.gl.0.iter().zip(&self.gl.1) {
            let f = (c + h * x).exp();
            out.push((f, w * h * f));
        }
    }

    fn chunks(&self, nodes: &[(f64, f64)]) -> Vec<NodeChunk> {
        let lags = self.vehicle.wheelset_lags();
        let mut chunks = vec![NodeChunk::default(); nodes.len().div_ceil(LANES)];
        for (n, &(f, q)) in nodes.iter().enumerate() {
            let ch = &mut chunks[n / LANES];
            let i = n % LANES;
            let omega = 2.0 * PI * f;
            ch.omega[i] = omega;
            ch.omega2[i] = omega * omega;
            let e: [(f64, f64); 4] = lags.map(|d| {
                let ph = -omega * d / self.spec.speed;
                (ph.cos(), ph.sin())
            });
            for (j, ej) in e.iter().enumerate() {
                ch.e[j][0][i] = ej.0;
                ch.e[j][1][i] = ej.1;
            }
            for k in 0..2 {
                let part = |x: (f64, f64)| if k == 0 { x.0 } else { x.1 };
                ch.wbar[k][i] = 0.25 * (part(e[0]) + part(e[1]) + part(e[2]) + part(e[3]));
                ch.wd[k][i] = 0.25 * (part(e[0]) + part(e[1]) - part(e[2]) - part(e[3]));
                ch.u[0][k][i] = part(e[0]) - part(e[1]);
                ch.u[1][k][i] = part(e[2]) - part(e[3]);
            }
            let g = q * self.spec.spectrum.temporal_psd(f, self.spec.speed, &self.spec.band);
            ch.g_disp[i] = g;
            let ga = g * omega.powi(4);
            for (k, w) in acceleration_weights_squared(f).iter().enumerate() {
                ch.g_acc[k][i] = ga * w;
            }
        }
        // Padding lanes: valid frequencies (no division by zero), zero weights.
        let used = nodes.len() % LANES;
        if let (Some(last), true) = (chunks.last_mut(), used != 0) {
            for i in used..LANES {
                last.omega[i] = 1.0;
                last.omega2[i] = 1.0;
            }
        }
        chunks
    }
}

/// Sums of one design over a node set, on the structured path when the vehicle allows it (the
/// rigid kernel, or the flexible-body kernel when `vehicle.flex` is set; with SPEC §10's
/// elements the same kernels with per-node block coefficients), the general path otherwise. `ACC = false`: strokes and wheel loads only.
fn sums_for_select<const ACC: bool>(vehicle: &Vehicle, chunks: &[NodeChunk]) -> Sums {
    let m_w = vehicle.m_w.unwrap_or(0.0);
    if let Some(eq) = Equivalent::of(vehicle) {
        return match (BodyEnds::of(vehicle), ACC) {
            (Some(ends), true) => accumulate_flex_elements(&eq, m_w, ends, chunks),
            (Some(ends), false) => accumulate_flex_elements_travel(&eq, m_w, ends, chunks),
            (None, true) => accumulate_elements(&eq, m_w, chunks),
            (None, false) => accumulate_elements_travel(&eq, m_w, chunks),
        };
    }
    if let Some(ends) = BodyEnds::of(vehicle) {
        return match vehicle.blocks_flex() {
            Some(fb) if ACC => accumulate_flex(&fb, vehicle.l_c, vehicle.l_b, m_w, ends, chunks),
            Some(fb) => accumulate_flex_travel(&fb, vehicle.l_c, vehicle.l_b, m_w, ends, chunks),
            None => accumulate_general(vehicle, chunks),
        };
    }
    match vehicle.blocks() {
        Some(b) if ACC => accumulate(&b, vehicle.l_c, vehicle.l_b, m_w, chunks),
        Some(b) => accumulate_travel(&b, vehicle.l_c, vehicle.l_b, m_w, chunks),
        None => accumulate_general(vehicle, chunks),
    }
}

/// Sums of one design over a node set (every output).
fn sums_for(vehicle: &Vehicle, chunks: &[NodeChunk]) -> Sums {
    sums_for_select::<true>(vehicle, chunks)
}

/// The bodies the grid must be accurate for: the vehicle's own and, for a flexible body with a
/// `bending_hz_range` (lo, hi), bodies with f_b at lo, hi and three log-spaced interior values
/// (same length and damping ratio). Empty extra set for a rigid body.
fn extra_bodies(vehicle: &Vehicle, spec: &ScenarioSpec) -> Vec<BodyFlex> {
    match (vehicle.flex, spec.bending_hz_range) {
        (Some(f), Some((lo, hi))) if lo.is_finite() && hi.is_finite() && lo > 0.0 && hi >= lo => {
            const N: usize = 5;
            (0..N).map(|i| BodyFlex { bending_hz: lo * (hi / lo).powf(i as f64 / (N - 1) as f64), ..f }).collect()
        }
        _ => Vec::new(),
    }
}

/// Deterministic test designs over the box `ranges` (factors `[lo, hi]` on the baseline of k1z,
/// c1z, k2z, c2z, c2r): the baseline, the 16 corners and seeded interior points (factors
/// uniform in log space). A parameter whose range is `[1, 1]` stays at the baseline.
pub(crate) fn test_designs(base: &Suspension, ranges: &[(f64, f64); 5], interior: usize) -> Vec<Suspension> {
    // A design variable c2r (SPEC §10) is a fifth box dimension: 32 corners, five factors.
    let c2r = base.c2r;
    let with_c2r = |s: Suspension, f: f64| Suspension { c2r: c2r.map(|c| c * f), ..s };
    let end = |i: usize, upper: bool| if upper { ranges[i].1 } else { ranges[i].0 };
    let mut out = vec![*base];
    for mask in 0..if c2r.is_some() { 32u32 } else { 16 } {
        let f = [0, 1, 2, 3].map(|i| end(i, mask & (1 << i) != 0));
        out.push(with_c2r(base.scaled(f), end(4, mask & 16 != 0)));
    }
    let mut rng = crate::rng::SplitMix64::new(0x5EED_0F5C_E7A2_1000);
    let logs = ranges.map(|(lo, hi)| (lo.ln(), hi.ln()));
    let mut factor = |i: usize| {
        let (llo, lhi) = logs[i];
        (llo + (lhi - llo) * rng.next_f64()).exp()
    };
    for _ in 0..interior {
        let f = [0, 1, 2, 3].map(&mut factor);
        let f5 = if c2r.is_some() { factor(4) } else { 1.0 };
        out.push(with_c2r(base.scaled(f), f5));
    }
    out
}

/// Most seeded pole designs a grid samples ([`pole_design_count`]).
pub const MAX_POLE_DESIGNS: usize = 20_000;

/// Seeded designs whose poles a grid samples: `per_default_box` for a box no wider than the
/// default 0.5×–2× in each parameter, and for a wider one as many more as keep that density in
/// each (`per_default_box · Π max(1, ln(hi/lo) / ln 4)` over k1z, c1z, k2z, c2z and, for an
/// air spring with a reservoir, c2r), at most [`MAX_POLE_DESIGNS`]. With a fixed count a wide
/// box left lightly damped designs between the sampled ones: a sweep over all four parameters
/// of every train (configs/sweeps/all-trains-sobol.toml) had outputs up to 0.49 % from the
/// converged value at 2–4 of 4 096 designs per CRH2 scenario, beyond SPEC §4's 0.1 %.
pub fn pole_design_count(per_default_box: usize, ranges: &[(f64, f64); 5], c2r: bool) -> usize {
    let dims = if c2r { 5 } else { 4 };
    let widen: f64 = ranges[..dims].iter().map(|&(lo, hi)| ((hi / lo).ln() / 4f64.ln()).max(1.0)).product();
    let n = (per_default_box as f64 * widen).round();
    if n >= MAX_POLE_DESIGNS as f64 {
        MAX_POLE_DESIGNS.max(per_default_box)
    } else {
        (n as usize).max(per_default_box)
    }
}

/// The vehicles a grid is refined for: [`test_designs`] with `interior` seeded points on the
/// vehicle's own body, then a quarter as many on each body of [`extra_bodies`] (a sweep's
/// `bending_hz_range`).
fn box_vehicles(vehicle: &Vehicle, spec: &ScenarioSpec, interior: usize) -> Vec<Vehicle> {
    let on = |v: &Vehicle, n: usize| {
        test_designs(&vehicle.suspension, &spec.ranges(), n)
            .into_iter()
            .map(|s| v.with_suspension(s))
            .collect::<Vec<_>>()
    };
    let mut out = on(vehicle, interior);
    for body in extra_bodies(vehicle, spec) {
        out.extend(on(&vehicle.with_flex(Some(body)), interior / 4));
    }
    out
}

/// Rounds of the error-driven refinement (each may split every panel).
const MAX_ROUNDS: usize = 40;

/// The error for a grid that does not converge within [`GridOptions::max_nodes`] (or
/// [`MAX_ROUNDS`]): it names the box and any element factors, the usual causes.
fn not_converging(vehicle: &Vehicle, spec: &ScenarioSpec, opts: &GridOptions, where_: &str) -> Error {
    use crate::limits::num;
    let f = &vehicle.factors;
    let factors = if *f == crate::model::ElementFactors::default() {
        String::new()
    } else {
        format!(" with element factors k1z {:?}, c1z {:?}, k2z {:?}, c2z {:?}", f.k1z, f.c1z, f.k2z, f.c2z)
    };
    Error::Unsupported(format!(
        "the frequency grid does not converge for the box {}x-{}x of the baseline{factors}: more than {} nodes (or {MAX_ROUNDS} rounds) would be needed {where_}; narrow the box (--bounds, [bounds], a sweep's ranges) or the element factors",
        num(spec.box_lo),
        num(spec.box_hi),
        opts.max_nodes
    ))
}

impl Scenario {
    /// Prepares a scenario with the default grid options.
    pub fn prepare(vehicle: &Vehicle, spec: &ScenarioSpec) -> Result<Scenario> {
        Self::prepare_with(vehicle, spec, &GridOptions::default())
    }

    /// Prepares a scenario: validates it, builds and refines the grid for its box.
    pub fn prepare_with(vehicle: &Vehicle, spec: &ScenarioSpec, opts: &GridOptions) -> Result<Scenario> {
        if !(spec.speed.is_finite() && spec.speed > 0.0) {
            return Err(Error::invalid("speed", format!("{} km/h", spec.speed * 3.6), "a finite speed > 0"));
        }
        crate::limits::speed_m_s("speed", spec.speed)?;
        if !(spec.box_lo.is_finite() && spec.box_lo > 0.0 && spec.box_hi.is_finite() && spec.box_hi > spec.box_lo) {
            return Err(Error::invalid(
                "bounds",
                format!("{},{}", spec.box_lo, spec.box_hi),
                "0 < LO < HI (multiples of the baseline)",
            ));
        }
        crate::limits::box_factors("bounds", spec.box_lo, spec.box_hi)?;
        if let Some(ranges) = &spec.param_box {
            let inside = |&(lo, hi): &(f64, f64)| {
                lo.is_finite() && hi.is_finite() && lo > 0.0 && lo <= hi && lo >= spec.box_lo && hi <= spec.box_hi
            };
            if !ranges.iter().all(inside) {
                return Err(Error::invalid(
                    "bounds",
                    format!("{ranges:?}"),
                    format!("per-parameter ranges 0 < lo ≤ hi inside the box {}–{}", spec.box_lo, spec.box_hi),
                ));
            }
        }
        if opts.order < 1
            || opts.panel_tol.is_nan()
            || opts.panel_tol <= 0.0
            || opts.max_ratio.is_nan()
            || opts.max_ratio <= 1.0
        {
            return Err(Error::invalid("grid options", format!("{opts:?}"), "order ≥ 1, panel_tol > 0, max_ratio > 1"));
        }
        spec.spectrum.check_band(&spec.band)?;
        let excited_hz = spec.band.freq_range_hz(spec.speed);
        let factory = NodeFactory { vehicle, spec, gl: gauss_legendre(opts.order) };
        // Segments between the break points, then panels no wider than max_ratio.
        let mut bps = vec![excited_hz.0, excited_hz.1];
        for b in [0.4, 0.5, 30.0, 100.0] {
            if b > excited_hz.0 && b < excited_hz.1 {
                bps.push(b);
            }
        }
        bps.sort_by(f64::total_cmp);
        let mut panels = Vec::new();
        for w in bps.windows(2) {
            let n = ((w[1] / w[0]).ln() / opts.max_ratio.ln()).ceil().max(1.0) as usize;
            let r = (w[1] / w[0]).powf(1.0 / n as f64);
            for i in 0..n {
                let a = w[0] * r.powi(i as i32);
                let b = if i + 1 == n { w[1] } else { a * r };
                panels.push((a, b));
            }
        }
        // Poles of sampled designs over the box: (f, σ) in Hz, f = Im λ/2π, σ = −Re λ/2π (for a
        // flexible body the bending pole too, and for every body of `bending_hz_range`).
        let pole_vehicles = box_vehicles(
            vehicle,
            spec,
            pole_design_count(opts.pole_designs, &spec.ranges(), vehicle.suspension.c2r.is_some()),
        );
        let poles: Vec<(f64, f64)> = pole_vehicles
            .iter()
            .flat_map(|v| {
                modes(v)
                    .damped
                    .iter()
                    .map(|m| {
                        let l = m.eigenvalue();
                        (l.im.abs() / (2.0 * PI), -l.re / (2.0 * PI))
                    })
                    .collect::<Vec<_>>()
            })
            .collect();
        // The distance of the nearest pole to the panel [a, b]. The poles of finite frequency
        // are sorted by it and scanned outwards from a until their frequency alone puts them
        // farther than the nearest so far (a margin of 1e-9 keeps the result the full scan's to
        // the bit: a rounded √(dx² + σ²) may fall an ulp below dx); a box of 1e-3×–1e3× has
        // thousands of poles, which a scan of every pole per panel and round made minutes.
        let distance = |a: f64, b: f64, (f, sigma): (f64, f64)| {
            let dx = if f < a {
                a - f
            } else if f > b {
                f - b
            } else {
                0.0
            };
            (dx * dx + sigma * sigma).sqrt()
        };
        let (mut sorted, other): (Vec<_>, Vec<_>) = poles.iter().copied().partition(|p: &(f64, f64)| p.0.is_finite());
        sorted.sort_by(|x, y| x.0.total_cmp(&y.0));
        let pole_distance = |a: f64, b: f64| {
            let mut best = other.iter().map(|&p| distance(a, b, p)).fold(f64::INFINITY, f64::min);
            let i = sorted.partition_point(|p| p.0 < a);
            for &p in &sorted[i..] {
                if p.0 - b > best * (1.0 + 1e-9) {
                    break;
                }
                best = best.min(distance(a, b, p));
            }
            for &p in sorted[..i].iter().rev() {
                if a - p.0 > best * (1.0 + 1e-9) {
                    break;
                }
                best = best.min(distance(a, b, p));
            }
            best
        };
        let too_many = |panels: usize| panels.saturating_mul(opts.order) > opts.max_nodes;
        // Bounded like the error-driven rounds below: a pole on the axis (σ = 0, or one that
        // round-off puts there for extreme inputs) splits its panel every round, one panel more
        // each time, and would otherwise take max_nodes rounds over every panel and pole.
        for round in 0.. {
            if round == MAX_ROUNDS || too_many(panels.len()) {
                return Err(not_converging(vehicle, spec, opts, "near the poles of the box's designs"));
            }
            let mut next = Vec::with_capacity(panels.len());
            for &(a, b) in &panels {
                if b - a > opts.pole_kappa * pole_distance(a, b) && b / a > 1.0 + 1e-9 {
                    let m = (a * b).sqrt();
                    next.push((a, m));
                    next.push((m, b));
                } else {
                    next.push((a, b));
                }
            }
            let done = next.len() == panels.len();
            panels = next;
            if done {
                break;
            }
        }
        let designs = box_vehicles(vehicle, spec, opts.interior_designs);
        // Per panel: coarse sums per design (None = not yet computed) and whether it passed.
        let panel_sums = |a: f64, b: f64| -> PanelSums {
            let mut coarse = Vec::new();
            factory.panel_nodes(a, b, &mut coarse);
            let mut fine = Vec::new();
            let m = (a * b).sqrt();
            factory.panel_nodes(a, m, &mut fine);
            factory.panel_nodes(m, b, &mut fine);
            let (cc, fc) = (factory.chunks(&coarse), factory.chunks(&fine));
            let c: Vec<[f64; FLAT_SUMS]> = designs.iter().map(|v| sums_for(v, &cc).flat()).collect();
            let f: Vec<[f64; FLAT_SUMS]> = designs.iter().map(|v| sums_for(v, &fc).flat()).collect();
            (c, f)
        };
        let mut state: Vec<(f64, f64, PanelSums)> = panels.iter().map(|&(a, b)| (a, b, panel_sums(a, b))).collect();
        for iteration in 0.. {
            if iteration == MAX_ROUNDS || too_many(state.len()) {
                return Err(not_converging(
                    vehicle,
                    spec,
                    opts,
                    "where the outputs of the box's designs are not converged",
                ));
            }
            // Totals per design and output on the current (fine) estimate.
            let mut totals = vec![[0.0f64; FLAT_SUMS]; designs.len()];
            for p in &state {
                for (t, f) in totals.iter_mut().zip(&p.2 .1) {
                    for k in 0..FLAT_SUMS {
                        t[k] += f[k];
                    }
                }
            }
            let mut next = Vec::with_capacity(state.len() * 2);
            let mut split_any = false;
            for p in state {
                let err =
                    p.2 .0
                        .iter()
                        .zip(&p.2 .1)
                        .zip(&totals)
                        .map(|((c, f), t)| {
                            (0..FLAT_SUMS)
                                .map(|k| if t[k] > 0.0 { (c[k] - f[k]).abs() / t[k] } else { 0.0 })
                                .fold(0.0, f64::max)
                        })
                        .fold(0.0, f64::max);
                if err > opts.panel_tol && p.1 / p.0 > 1.0 + 1e-9 {
                    split_any = true;
                    let m = (p.0 * p.1).sqrt();
                    for (a, b) in [(p.0, m), (m, p.1)] {
                        next.push((a, b, panel_sums(a, b)));
                    }
                } else {
                    next.push(p);
                }
            }
            state = next;
            if !split_any {
                break;
            }
        }
        let panels: Vec<(f64, f64)> = state.iter().map(|p| (p.0, p.1)).collect();
        let mut nodes = Vec::new();
        for &(a, b) in &panels {
            factory.panel_nodes(a, b, &mut nodes);
        }
        let chunks = factory.chunks(&nodes);
        Ok(Scenario {
            spec: spec.clone(),
            vehicle: vehicle.clone(),
            excited_hz,
            panels,
            nodes_hz: nodes.iter().map(|n| n.0).collect(),
            chunks,
            id: NEXT_SCENARIO_ID.fetch_add(1, std::sync::atomic::Ordering::Relaxed),
        })
    }

    /// A number no other scenario prepared by this process has (a clone keeps it): the
    /// node-set key of [`crate::response::freq::accumulate_reusing`].
    pub fn id(&self) -> u64 {
        self.id
    }

    /// Number of frequency nodes.
    pub fn node_count(&self) -> usize {
        self.nodes_hz.len()
    }

    /// Static wheel load Q₀ [N] of the scenario's vehicle.
    pub fn static_wheel_load(&self) -> f64 {
        self.vehicle.static_wheel_load()
    }

    /// The same scenario on the general M-C-K path (for checks; much slower).
    pub fn evaluate_general(&self, design: &Suspension) -> Evaluation {
        let v = self.vehicle.with_suspension(*design);
        self.finish(&v, accumulate_general(&v, &self.chunks))
    }

    /// [`evaluate`] with the kernel compiled for the baseline target only (no AVX), for
    /// benchmarks and to check that every kernel variant gives the same bits.
    pub fn evaluate_baseline_kernel(&self, design: &Suspension) -> Evaluation {
        self.evaluate_with_kernel(design, Kernel::Baseline).1
    }

    /// [`evaluate`] on the kernel variant `kernel` (or the best available if the CPU lacks it:
    /// the variant that ran is returned), whatever the process-wide choice.
    pub fn evaluate_with_kernel(&self, design: &Suspension, kernel: Kernel) -> (Kernel, Evaluation) {
        with_kernel(kernel, || evaluate(design, self))
    }

    /// The evaluation of `v` (a vehicle of this scenario's geometry) from its sums.
    fn finish(&self, v: &Vehicle, s: Sums) -> Evaluation {
        let lc = v.l_c;
        let xs = [0.0, lc, -lc];
        let point = |x_m: f64, [a, bv, wk, wb]: [f64; 4], [wz, wz_seed]: [f64; 2]| PointIndices {
            x_m,
            wz,
            wz_seed,
            a_rms: a,
            aw_sperling: bv,
            aw_wk: wk,
            aw_wb: wb,
        };
        // W_z (B_v-weighted rms) and W_z seed (unweighted) of every point in one call.
        let rms = s.acc.map(|acc| acc.map(f64::sqrt));
        let wz = wz_from_rms_each([rms[0][1], rms[0][0], rms[1][1], rms[1][0], rms[2][1], rms[2][0]]);
        let points = [0, 1, 2].map(|p| point(xs[p], rms[p], [wz[2 * p], wz[2 * p + 1]]));
        let ends = v.flex.map(|f| 0.5 * f.length_m).map(|h| {
            let rms = s.ends.map(|acc| acc.map(f64::sqrt));
            let wz = wz_from_rms_each([rms[0][1], rms[0][0], rms[1][1], rms[1][0]]);
            [point(h, rms[0], [wz[0], wz[1]]), point(-h, rms[1], [wz[2], wz[3]])]
        });
        let q0 = v.static_wheel_load();
        let wheel_load_rms = s.force.map(f64::sqrt);
        Evaluation {
            points,
            secondary_stroke_rms: s.secondary.map(f64::sqrt),
            primary_stroke_rms: s.primary.map(f64::sqrt),
            wheel_load_rms,
            wheel_load_ratio_3sigma: wheel_load_rms.map(|f| 3.0 * f / q0),
            ends,
        }
    }
}

/// Strokes and wheel loads only (the body accelerations are not computed: every
/// [`PointIndices`] value except `x_m` is NaN). Same nodes and sums as [`evaluate`], so the
/// stroke and wheel-load outputs are identical to the bit; for constraint evaluations.
pub fn evaluate_travel(design: &Suspension, scenario: &Scenario) -> Evaluation {
    let v = scenario.vehicle.with_suspension(*design);
    if !design.is_valid() {
        return evaluate(design, scenario);
    }
    let mut e = scenario.finish(&v, sums_for_select::<false>(&v, &scenario.chunks));
    for p in e.points.iter_mut().chain(e.ends.iter_mut().flatten()) {
        *p = PointIndices::nan(p.x_m);
    }
    e
}

/// Evaluates one design on a prepared scenario: every output of SPEC §3.4 at the three points
/// (and at the body ends for a flexible body, SPEC §9).
/// A design with a non-positive or non-finite parameter gives non-finite outputs (callers such
/// as the optimiser map that to +∞).
pub fn evaluate(design: &Suspension, scenario: &Scenario) -> Evaluation {
    if !design.is_valid() {
        return Evaluation::nan();
    }
    let v = scenario.vehicle.with_suspension(*design);
    scenario.finish(&v, sums_for(&v, &scenario.chunks))
}

/// [`evaluate`] for designs evaluated one after another on one thread, reusing `terms` (the
/// terms that depend on the primary suspension only, [`PrimaryTerms`]) while consecutive
/// designs of a rigid-body vehicle with ideal elements share their primary suspension (a sweep
/// grid whose last variable is a secondary one). Identical to [`evaluate`] to the bit.
pub fn evaluate_reusing(design: &Suspension, scenario: &Scenario, terms: &mut PrimaryTerms) -> Evaluation {
    if !design.is_valid() {
        return Evaluation::nan();
    }
    let v = scenario.vehicle.with_suspension(*design);
    // A flexible body or SPEC §10's elements: the kernels of `sums_for`, which have no terms to
    // reuse. An ideal rigid vehicle is what `sums_for` sends to `accumulate`.
    if v.flex.is_some() || !v.elements.is_ideal() {
        return scenario.finish(&v, sums_for(&v, &scenario.chunks));
    }
    let sums = match v.blocks() {
        Some(b) => accumulate_reusing(&b, v.l_c, v.l_b, v.m_w.unwrap_or(0.0), &scenario.chunks, scenario.id, terms),
        None => accumulate_general(&v, &scenario.chunks),
    };
    scenario.finish(&v, sums)
}

/// Every output of a full vehicle: its suspension AND its body (`vehicle.flex`, whose
/// `bending_hz` and damping ratio may differ from the scenario's nominal body, e.g. in a sweep
/// that varies `bending_hz`), on a scenario prepared for the same geometry (masses, inertias,
/// l_c, l_b, wheelset mass and, for a flexible body, the length L). The grid is only guaranteed
/// to meet SPEC §4's 0.1 % for a suspension inside the prepared box and for f_b inside the
/// prepared range (the scenario body's f_b and `ScenarioSpec::bending_hz_range`). A vehicle with
/// a suspension parameter that is not finite or not > 0, or an invalid body, gives
/// [`Evaluation::nan`].
pub fn evaluate_vehicle(vehicle: &Vehicle, scenario: &Scenario) -> Evaluation {
    let suspension_ok = vehicle.suspension.is_valid();
    let body_ok = vehicle.flex.is_none_or(|f| f.validated(vehicle.l_c).is_ok());
    if !(suspension_ok && body_ok) {
        return Evaluation::nan();
    }
    scenario.finish(vehicle, sums_for(vehicle, &scenario.chunks))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::Train;
    use crate::model::ElementOptions;

    #[test]
    fn reusing_the_primary_terms_gives_the_bits_of_a_fresh_evaluation() {
        let t = Train::builtin("thalys").unwrap();
        let base = t.baseline();
        // A grid row stepping c2z (the terms reused), then a new c1z, k1z (recomputed), then
        // the first primary again; a second scenario (another node set) in between.
        let designs: Vec<Suspension> = [
            [1.0, 1.0, 1.0, 1.0],
            [1.0, 1.0, 1.0, 0.6],
            [1.0, 1.0, 1.3, 1.7],
            [1.0, 0.7, 1.3, 1.7],
            [1.4, 0.7, 1.3, 1.7],
            [1.0, 1.0, 0.8, 0.9],
        ]
        .iter()
        .map(|&f| base.scaled(f))
        .collect();
        let mut heavy = t.vehicle.clone();
        heavy.m_w = Some(1800.0);
        let mut bushed = t.vehicle.clone();
        bushed.elements = ElementOptions { k1s: Some(3e7), k2s: Some(5e6), k2r: None, c2r: None };
        let flexible = t.vehicle.with_flex(Some(BodyFlex { length_m: 25.5, bending_hz: 10.0, damping_ratio: 0.02 }));
        for vehicle in [&t.vehicle, &heavy, &bushed, &flexible] {
            let a = Scenario::prepare(vehicle, &ScenarioSpec::default_at(t.service_speed)).unwrap();
            // A track twice as rough: the same nodes (so the terms' length alone does not tell
            // the scenarios apart), other weights.
            let mut rough = ScenarioSpec::default_at(t.service_speed);
            match &mut rough.spectrum {
                TrackSpectrum::German { a_v, .. } => *a_v *= 2.0,
                other => panic!("the default track is a German spectrum, not {other:?}"),
            }
            let b = Scenario::prepare(vehicle, &rough).unwrap();
            assert_eq!(a.nodes_hz, b.nodes_hz);
            let c = Scenario::prepare(vehicle, &ScenarioSpec::default_at(0.6 * t.service_speed)).unwrap();
            assert!(a.id != b.id && b.id != c.id);
            for kernel in Kernel::VARIANTS {
                with_kernel(kernel, || {
                    let mut terms = PrimaryTerms::default();
                    for (i, d) in designs.iter().enumerate() {
                        for sc in [&a, &a, &b, &a, &c, &a] {
                            let bits = |e: Evaluation| format!("{e:?}");
                            assert_eq!(
                                bits(evaluate_reusing(d, sc, &mut terms)),
                                bits(evaluate(d, sc)),
                                "{kernel:?}, design {i}"
                            );
                        }
                    }
                    // An invalid design is NaN, as in evaluate, and leaves the terms usable.
                    let bad = Suspension { c2z: -1.0, ..designs[0] };
                    assert!(!evaluate_reusing(&bad, &a, &mut terms).is_finite());
                    assert_eq!(evaluate_reusing(&designs[1], &a, &mut terms), evaluate(&designs[1], &a));
                });
            }
        }
    }

    #[test]
    fn pole_designs_keep_the_default_box_density_in_a_wider_box() {
        let uniform = |lo: f64, hi: f64| [(lo, hi); 5];
        // The default 0.5×–2× box (4 or 5 parameters) and anything narrower: the base count.
        assert_eq!(pole_design_count(200, &uniform(0.5, 2.0), false), 200);
        assert_eq!(pole_design_count(200, &uniform(0.5, 2.0), true), 200);
        assert_eq!(pole_design_count(200, &uniform(0.9, 1.1), false), 200);
        // ln 16 / ln 4 = 2 per parameter: 2⁴ and 2⁵ times as many.
        assert_eq!(pole_design_count(200, &uniform(0.25, 4.0), false), 3200);
        assert_eq!(pole_design_count(200, &uniform(0.25, 4.0), true), 6400);
        // Parameters a sweep does not vary ([1, 1]) count as narrow ones.
        let two = [(1.0, 1.0), (0.25, 4.0), (1.0, 1.0), (0.25, 4.0), (1.0, 1.0)];
        assert_eq!(pole_design_count(200, &two, false), 800);
        assert_eq!(pole_design_count(200, &uniform(1e-3, 1e3), false), MAX_POLE_DESIGNS);
    }

    #[test]
    fn test_designs_keep_a_fixed_parameter_at_the_baseline_and_the_uniform_box_as_before() {
        let base = Train::builtin("thalys").unwrap().baseline();
        let ranges = [(1.0, 1.0), (0.25, 2.5), (1.0, 1.0), (0.5, 3.0), (1.0, 1.0)];
        let designs = test_designs(&base, &ranges, 50);
        assert_eq!(designs.len(), 1 + 16 + 50);
        for d in &designs {
            assert_eq!((d.k1z, d.k2z), (base.k1z, base.k2z));
            assert!(d.c1z >= 0.25 * base.c1z * (1.0 - 1e-12) && d.c1z <= 2.5 * base.c1z * (1.0 + 1e-12));
            assert!(d.c2z >= 0.5 * base.c2z * (1.0 - 1e-12) && d.c2z <= 3.0 * base.c2z * (1.0 + 1e-12));
        }
        // The uniform box gives the designs of grid rule 1: corners at the box's ends and the
        // seeded interior factors of the same SplitMix64 sequence, in log space.
        let cube = test_designs(&base, &[(0.5, 2.0); 5], 3);
        let bits = |s: &Suspension| s.to_array().map(f64::to_bits);
        assert_eq!(bits(&cube[1]), bits(&base.scaled([0.5; 4])));
        assert_eq!(bits(&cube[16]), bits(&base.scaled([2.0; 4])));
        let mut rng = crate::rng::SplitMix64::new(0x5EED_0F5C_E7A2_1000);
        let (lo, hi) = (0.5f64.ln(), 2f64.ln());
        let f = [0, 1, 2, 3].map(|_| (lo + (hi - lo) * rng.next_f64()).exp());
        assert_eq!(bits(&cube[17]), bits(&base.scaled(f)));
    }

    #[test]
    fn every_kernel_variant_gives_the_same_bits() {
        // The SIMD variants use the same operations in the same order (no FMA, fixed lane sums).
        let t = Train::builtin("ice3").unwrap();
        let sc = Scenario::prepare(&t.vehicle, &ScenarioSpec::default_at(t.service_speed)).unwrap();
        let d = t.baseline().scaled([1.3, 0.7, 0.9, 1.6]);
        let base = format!("{:?}", sc.evaluate_baseline_kernel(&d));
        for k in Kernel::VARIANTS.into_iter().filter(|k| k.is_supported()) {
            let (ran, e) = sc.evaluate_with_kernel(&d, k);
            assert_eq!(ran, k);
            assert_eq!(format!("{e:?}"), base, "{k:?}");
            let (_, travel) = with_kernel(k, || evaluate_travel(&d, &sc));
            assert_eq!(format!("{:?}", travel.primary_stroke_rms), format!("{:?}", e.primary_stroke_rms), "{k:?}");
        }
        assert_eq!(format!("{:?}", evaluate(&d, &sc)), base);
    }

    #[test]
    fn travel_only_evaluation_gives_the_same_strokes_and_wheel_loads() {
        let t = Train::builtin("manchester").unwrap();
        let sc = Scenario::prepare(&t.vehicle, &ScenarioSpec::default_at(t.service_speed)).unwrap();
        let d = t.baseline().scaled([0.6, 1.8, 1.4, 0.7]);
        let (a, b) = (evaluate(&d, &sc), evaluate_travel(&d, &sc));
        assert_eq!(
            format!("{:?}", (a.secondary_stroke_rms, a.primary_stroke_rms, a.wheel_load_rms)),
            format!("{:?}", (b.secondary_stroke_rms, b.primary_stroke_rms, b.wheel_load_rms))
        );
        assert!(b.points[0].wz.is_nan());
    }

    #[test]
    fn a_design_that_cannot_be_evaluated_gives_nan_everywhere() {
        let t = Train::builtin("thalys").unwrap();
        let sc = Scenario::prepare(&t.vehicle, &ScenarioSpec::default_at(t.service_speed)).unwrap();
        let mut d = t.baseline();
        d.c2z = 0.0;
        for e in [evaluate(&d, &sc), evaluate_travel(&d, &sc)] {
            assert!(!e.is_finite());
            assert!(e.max_primary_stroke_rms().is_nan() && e.max_secondary_stroke_rms().is_nan());
            assert!(e.max_wheel_load_ratio().is_nan());
            assert!(e.wheel_load_ratio_3sigma.iter().chain(&e.secondary_stroke_rms).all(|x| x.is_nan()));
        }
    }

    #[test]
    fn gauss_legendre_integrates_polynomials_exactly() {
        // Closed form: an n-point rule is exact for degree 2n − 1; ∫_{-1}^{1} x^6 dx = 2/7.
        let (x, w) = gauss_legendre(4);
        let i: f64 = x.iter().zip(&w).map(|(x, w)| w * x.powi(6)).sum();
        assert!((i - 2.0 / 7.0).abs() < 1e-14);
        let s: f64 = w.iter().sum();
        assert!((s - 2.0).abs() < 1e-14);
        let (x5, w5) = gauss_legendre(5);
        let i5: f64 = x5.iter().zip(&w5).map(|(x, w)| w * x.powi(8)).sum();
        assert!((i5 - 2.0 / 9.0).abs() < 1e-14);
    }

    /// Asserts SPEC §7's "Published reference values (Thalys, default scenario)" within `rel`.
    fn assert_spec7_thalys(e: &Evaluation, rel: f64) {
        let close = |got: f64, want: f64, what: &str| {
            assert!((got / want - 1.0).abs() < rel, "{what}: got {got}, SPEC §7 {want}");
        };
        let table = [
            [2.5573, 2.9442, 0.25813, 0.16139, 0.17162, 0.14770],
            [3.6373, 4.1269, 0.79554, 0.52224, 0.53276, 0.44340],
            [3.6749, 4.1971, 0.84155, 0.54044, 0.53772, 0.44893],
        ];
        for (p, row) in table.iter().enumerate() {
            let pi = &e.points[p];
            let got = [pi.wz, pi.wz_seed, pi.a_rms, pi.aw_sperling, pi.aw_wk, pi.aw_wb];
            for k in 0..6 {
                close(got[k], row[k], &format!("{} column {k}", POINT_NAMES[p]));
            }
        }
        close(e.secondary_stroke_rms[0] * 1e3, 2.3105, "secondary front");
        close(e.secondary_stroke_rms[1] * 1e3, 2.5382, "secondary rear");
        for (j, want) in [1.5250, 1.6592, 1.7340, 1.8555].iter().enumerate() {
            close(e.primary_stroke_rms[j] * 1e3, *want, "primary");
        }
        for (j, want) in [0.13731, 0.15065, 0.15150, 0.16387].iter().enumerate() {
            close(e.wheel_load_ratio_3sigma[j], *want, "wheel load");
        }
    }

    #[test]
    fn thalys_default_scenario_matches_spec_section_7() {
        // SPEC §7, "Published reference values (Thalys, default scenario)", tolerance 0.2 %.
        let t = Train::builtin("thalys").unwrap();
        let sc = Scenario::prepare(&t.vehicle, &ScenarioSpec::default_at(t.service_speed)).unwrap();
        let e = evaluate(&t.baseline(), &sc);
        assert_spec7_thalys(&e, 2e-3);
    }

    /// Thalys with the flexible body of SPEC §9's reference case (L 25.5 m, ζ_b 0.02) at `f_b`.
    fn flexible_thalys(f_b: f64) -> (Train, Vehicle) {
        let t = Train::builtin("thalys").unwrap();
        let body = BodyFlex { length_m: 25.5, bending_hz: f_b, damping_ratio: 0.02 };
        let v = t.vehicle.with_flex(Some(body.validated(t.vehicle.l_c).unwrap()));
        (t, v)
    }

    #[test]
    fn flexible_thalys_matches_spec_section_9() {
        // SPEC §9 "Reference values", tolerance 0.2 %: Thalys, default scenario, L 25.5 m,
        // f_b 10 Hz, ζ_b 0.02.
        let (t, v) = flexible_thalys(10.0);
        let sc = Scenario::prepare(&v, &ScenarioSpec::default_at(t.service_speed)).unwrap();
        let e = evaluate(&t.baseline(), &sc);
        let close = |got: f64, want: f64, what: &str| {
            assert!((got / want - 1.0).abs() < 2e-3, "{what}: got {got}, SPEC §9 {want}");
        };
        close(e.points[0].wz, 2.7150, "W_z centre");
        close(e.points[1].wz, 3.6330, "W_z front");
        close(e.points[2].wz, 3.6706, "W_z rear");
        close(e.points[0].aw_wb, 0.23056, "aw_wb centre");
        close(e.secondary_stroke_rms[0] * 1e3, 2.3161, "secondary front");
        close(e.secondary_stroke_rms[1] * 1e3, 2.5464, "secondary rear");
        let ends = e.ends.expect("a flexible body reports its ends");
        assert_eq!((ends[0].x_m, ends[1].x_m), (12.75, -12.75));
        assert!(ends.iter().all(|p| p.wz.is_finite() && p.wz > 0.0));
    }

    #[test]
    fn very_stiff_body_gives_the_rigid_values_of_spec_section_7() {
        // SPEC §9: "Rigid limit (f_b → ∞) = §7". At f_b = 1e5 Hz the bending term is
        // O((f/f_b)²) ≈ 1e-7 relative over the excited band.
        let (t, v) = flexible_thalys(1e5);
        let spec = ScenarioSpec::default_at(t.service_speed);
        let sc = Scenario::prepare(&v, &spec).unwrap();
        let e = evaluate(&t.baseline(), &sc);
        // SPEC §7's printed values (5 significant figures) within 1e-4 relative.
        assert_spec7_thalys(&e, 1e-4);
    }

    #[test]
    fn every_kernel_variant_gives_the_same_bits_for_a_flexible_body() {
        // As for the rigid body: same operations in the same order on every variant.
        let (t, v) = flexible_thalys(8.0);
        let sc = Scenario::prepare(&v, &ScenarioSpec::default_at(t.service_speed)).unwrap();
        let d = t.baseline().scaled([1.3, 0.7, 0.9, 1.6]);
        let base = format!("{:?}", sc.evaluate_baseline_kernel(&d));
        for k in Kernel::VARIANTS.into_iter().filter(|k| k.is_supported()) {
            let (ran, e) = sc.evaluate_with_kernel(&d, k);
            assert_eq!(ran, k);
            assert_eq!(format!("{e:?}"), base, "{k:?}");
            let (_, travel) = with_kernel(k, || evaluate_travel(&d, &sc));
            assert_eq!(format!("{:?}", travel.secondary_stroke_rms), format!("{:?}", e.secondary_stroke_rms), "{k:?}");
            assert_eq!(format!("{:?}", travel.wheel_load_rms), format!("{:?}", e.wheel_load_rms), "{k:?}");
            assert!(travel.ends.unwrap()[0].wz.is_nan());
        }
        assert_eq!(format!("{:?}", evaluate(&d, &sc)), base);
        let (_, g) = sc.evaluate_with_kernel(&d, Kernel::Baseline);
        assert!(g.ends.is_some());
    }

    #[test]
    fn evaluate_vehicle_follows_the_body_of_the_vehicle() {
        // The scenario's own body gives `evaluate` to the bit; another f_b gives what a scenario
        // prepared for that body gives (within SPEC §4's 0.1 % when f_b is in the prepared
        // range); a rigid vehicle on a rigid scenario is `evaluate`; an invalid body is NaN.
        let (t, v) = flexible_thalys(10.0);
        let mut spec = ScenarioSpec::default_at(t.service_speed);
        spec.bending_hz_range = Some((7.0, 14.0));
        let sc = Scenario::prepare(&v, &spec).unwrap();
        let d = t.baseline().scaled([0.8, 1.2, 1.1, 0.9]);
        assert_eq!(format!("{:?}", evaluate_vehicle(&v.with_suspension(d), &sc)), format!("{:?}", evaluate(&d, &sc)));
        let (_, v12) = flexible_thalys(12.0);
        let own = Scenario::prepare(&v12, &ScenarioSpec::default_at(t.service_speed)).unwrap();
        let (a, b) = (evaluate_vehicle(&v12.with_suspension(d), &sc), evaluate(&d, &own));
        for (x, y) in [(a.points[0].wz, b.points[0].wz), (a.ends.unwrap()[1].aw_wb, b.ends.unwrap()[1].aw_wb)] {
            assert!((x / y - 1.0).abs() < 1e-3, "{x} vs {y}");
        }
        assert!((a.points[0].wz - evaluate(&d, &sc).points[0].wz).abs() > 1e-3, "f_b must matter");
        let rigid = Scenario::prepare(&t.vehicle, &ScenarioSpec::default_at(t.service_speed)).unwrap();
        let r = evaluate_vehicle(&t.vehicle.with_suspension(d), &rigid);
        assert_eq!(format!("{r:?}"), format!("{:?}", evaluate(&d, &rigid)));
        assert!(r.ends.is_none());
        let mut bad = v12.with_suspension(d);
        bad.flex.as_mut().unwrap().damping_ratio = 0.0;
        assert!(!evaluate_vehicle(&bad, &sc).is_finite());
    }

    /// Every reported number of an evaluation, flat (for path comparisons).
    fn flat(e: &Evaluation) -> Vec<f64> {
        let mut out = Vec::new();
        let ends = e.ends.map(|x| x.to_vec()).unwrap_or_default();
        for p in e.points.iter().chain(&ends) {
            out.extend([p.wz, p.wz_seed, p.a_rms, p.aw_sperling, p.aw_wk, p.aw_wb]);
        }
        out.extend(e.secondary_stroke_rms.iter().chain(&e.primary_stroke_rms).chain(&e.wheel_load_rms));
        out.extend(e.wheel_load_ratio_3sigma);
        out
    }

    fn assert_close(a: &Evaluation, b: &Evaluation, rel: f64, what: &str) {
        let (x, y) = (flat(a), flat(b));
        assert_eq!(x.len(), y.len(), "{what}");
        for (i, (p, q)) in x.iter().zip(&y).enumerate() {
            assert!((p - q).abs() <= rel * q.abs(), "{what}: output {i}: {p} vs {q} (rel {rel})");
        }
    }

    /// `key` with every SPEC §10 element (the README's air spring and end bushes) and optionally
    /// the flexible body of SPEC §9 at 9 Hz.
    fn with_elements(key: &str, flex: bool) -> (Train, Vehicle) {
        let t = Train::builtin(key).unwrap();
        let mut v = t.vehicle.clone();
        v.elements = ElementOptions { k1s: Some(3e7), k2s: Some(5e6), k2r: Some(1.5e6), c2r: Some(60e3) };
        if flex {
            let body = BodyFlex { length_m: 2.0 * v.l_c + 6.8, bending_hz: 9.0, damping_ratio: 0.02 };
            v.flex = Some(body.validated(v.l_c).unwrap());
        }
        (t, v.validated().unwrap())
    }

    #[test]
    fn elements_fast_path_equals_the_general_path() {
        // SPEC §10: "The block structure and the fast path hold unchanged"; issue 10: fast =
        // general path to 1e-9, on every train, rigid and flexible, at the baseline and off it.
        for key in ["thalys", "ice3", "crh2", "manchester"] {
            for flex in [false, true] {
                let (t, v) = with_elements(key, flex);
                let sc = Scenario::prepare(&v, &ScenarioSpec::default_at(t.service_speed)).unwrap();
                for d in [t.baseline(), t.baseline().scaled([0.6, 1.7, 1.3, 0.5])] {
                    let (fast, general) = (evaluate(&d, &sc), sc.evaluate_general(&d));
                    assert!(fast.is_finite(), "{key}");
                    assert_close(&fast, &general, 1e-9, &format!("{key} flex={flex}"));
                    assert_eq!(fast.ends.is_some(), flex);
                }
            }
        }
    }

    #[test]
    fn very_stiff_bushes_and_no_orifice_damping_give_the_ideal_model() {
        // Issue 10: k_s → ∞ (1e15) equals the ideal model to 1e-6; c2r → 0 removes the branch.
        for (key, flex) in [("thalys", false), ("ice3", true)] {
            let (t, mut v) = with_elements(key, flex);
            let ideal = Vehicle { elements: ElementOptions::default(), ..v.clone() };
            let spec = ScenarioSpec::default_at(t.service_speed);
            let sc_ideal = Scenario::prepare(&ideal, &spec).unwrap();
            let d = t.baseline().scaled([1.2, 0.8, 0.9, 1.4]);
            let want = evaluate(&d, &sc_ideal);
            v.elements = ElementOptions { k1s: Some(1e15), k2s: Some(1e15), k2r: None, c2r: None };
            assert_close(&evaluate_vehicle(&v.with_suspension(d), &sc_ideal), &want, 1e-6, "k_s = 1e15");
            v.elements = ElementOptions { k1s: None, k2s: None, k2r: Some(1.5e6), c2r: Some(1e-9) };
            assert_close(&evaluate_vehicle(&v.with_suspension(d), &sc_ideal), &want, 1e-9, "c2r = 1e-9");
            // and the elements matter at the README's values
            v.elements = ElementOptions { k1s: None, k2s: Some(5e6), k2r: None, c2r: None };
            let soft = evaluate_vehicle(&v.with_suspension(d), &sc_ideal);
            assert!((soft.points[0].wz / want.points[0].wz - 1.0).abs() > 1e-3, "k2s = 5e6 must change W_z");
        }
    }

    #[test]
    fn every_kernel_variant_gives_the_same_bits_with_elements() {
        for flex in [false, true] {
            let (t, v) = with_elements("crh2", flex);
            let sc = Scenario::prepare(&v, &ScenarioSpec::default_at(t.service_speed)).unwrap();
            let d = t.baseline().scaled([1.3, 0.7, 0.9, 1.6]);
            let base = format!("{:?}", sc.evaluate_baseline_kernel(&d));
            for k in Kernel::VARIANTS.into_iter().filter(|k| k.is_supported()) {
                let (_, e) = sc.evaluate_with_kernel(&d, k);
                assert_eq!(format!("{e:?}"), base, "{k:?}");
                let (_, travel) = with_kernel(k, || evaluate_travel(&d, &sc));
                assert_eq!(format!("{:?}", travel.wheel_load_rms), format!("{:?}", e.wheel_load_rms), "{k:?}");
            }
        }
    }
}
