//! The time-domain steppers (SPEC §2.3) on the discretised systems of
//! [`crate::response::discretise`]: for symmetric vehicles the four blocks of SPEC §1 (bounce
//! pair, pitch pair, two bogie-pitch scalars) stepped as one 8-wide and one 4-wide operation on
//! plain arrays, with every output column computed per chunk of steps ([`simulate`]); for other
//! vehicles the full 12-state system ([`simulate_with`], also [`simulate_full`] for
//! comparisons). Both paths give the same history to round-off, and the block recorder is bit for
//! bit the sample-by-sample block path kept as a test oracle (tested).
//!
//! A flexible body (SPEC §9) adds the bending coordinate q_b: a symmetric vehicle steps the
//! bounce triple (z_c, z̄_b, q_b; 6 states) as one 6-wide operation, the pitch pair as one
//! 4-wide and the two bogie-pitch scalars as one 4-wide ([`Vehicle::blocks_flex`]); others step
//! the full 14-state system of [`Vehicle::mck7`]. The rigid path is untouched by this.
//!
//! SPEC §10's suspension elements (damper end bushes, air-spring reservoir) add one first-order
//! state per series branch, the damper's own deflection y: every such vehicle, symmetric or not,
//! rigid or flexible, steps the first-order system of [`Vehicle::first_order`] on the general
//! path (exact ZOH/FOH of the no-derivative form, sizes known at run time; the block kernels are
//! for ideal elements). Strokes stay the element deflections; a primary damper on bushes gives
//! the wheel load `k_1z d + k_1s (d − y)` (z_w only, no ż_w) and passes no impulse at a jump.
//!
//! Outputs (SPEC §1, §9): body bounce and pitch, body acceleration
//! `z̈_c + x θ̈_c + φ(x/L) q̈_b` at the centre, front (x = +l_c) and rear (x = −l_c) (for a
//! flexible body also at the ends ±L/2, and q_b), secondary (with `−φ_c q_b`) and primary strokes (positive in compression) and primary
//! element forces `k_1z d + c_1z ḋ` (the suspension part of the dynamic wheel load; ż_w analytic
//! for sines, central differences for sampled profiles, 0 for held inputs). Samples are taken at
//! `t_k = k·dt`, k = 0 … n; at t_0 the inputs already hold their t ≥ 0 values.

use crate::error::Result;
use crate::excitation::inputs::{Hold, InputStream, SampleSource, WheelInput};
use crate::model::Vehicle;
use crate::response::discretise::{
    block1_system, block2_system, block3_system, check_dt, discretise, discretise_dyn, element_system, full_system,
    full_system7, ElementSystem,
};
use crate::response::history::History;
use crate::response::simd::{selected_kernel, Kernel};
use nalgebra::{DVector, SMatrix, SVector};

mod flex;

use flex::FlexKernel;

/// How the vehicle starts.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Start {
    /// At rest with all inputs 0 at t = 0⁻ (the seed experiment): `q = q̇ = 0`.
    Rest,
    /// In static equilibrium on the initial elevations: `q = K⁻¹K_w z_w(0)`, `q̇ = 0` (track runs).
    Equilibrium,
}

/// The state of the model at one sample, in physical coordinates.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sample {
    /// `q = [z_c, θ_c, z_b1, θ_b1, z_b2, θ_b2]` [m, rad].
    pub q: [f64; 6],
    /// `q̇` [m/s, rad/s] (just after any jump).
    pub qd: [f64; 6],
    /// Body bounce acceleration z̈_c [m/s²].
    pub zc_dd: f64,
    /// Body pitch acceleration θ̈_c [rad/s²].
    pub thc_dd: f64,
    /// Wheelset inputs z_w [m].
    pub zw: [f64; 4],
    /// Their derivative ż_w as used in the primary forces [m/s].
    pub zw_d: [f64; 4],
    /// Bending coordinate q_b [m], its rate [m/s] and acceleration [m/s²] (SPEC §9; 0 for a
    /// rigid body).
    pub qb: [f64; 3],
    /// Branch force `k_1s (d_1j − y_j)` of each primary damper on its end bushes [N] (SPEC §10;
    /// 0 for ideal primary dampers, whose force `c_1z ḋ` the recorder forms from `q̇`, ż_w).
    pub primary_branch_force: [f64; 4],
}

/// Initial state `(q, v = q̇ − M⁻¹C_w z_w)` in physical coordinates (q_b last; 0 for a rigid
/// body).
fn initial_state(vehicle: &Vehicle, start: Start, zw0: [f64; 4]) -> ([f64; 7], [f64; 7]) {
    let (q, v) = initial_state6(vehicle, start, zw0);
    let ext = |a: [f64; 6]| [a[0], a[1], a[2], a[3], a[4], a[5], 0.0];
    match (start, vehicle.mck7(), full_system7(vehicle)) {
        (Start::Equilibrium, Some((_, k, _, kw, _)), Some((_, _, mcw))) => {
            let u = nalgebra::Vector4::from(zw0);
            let q = k.lu().solve(&(kw * u)).expect("K is positive definite");
            let v = -(mcw * u);
            (q.into(), v.into())
        }
        _ => (ext(q), ext(v)),
    }
}

/// [`initial_state`] of the rigid 6-DOF model.
fn initial_state6(vehicle: &Vehicle, start: Start, zw0: [f64; 4]) -> ([f64; 6], [f64; 6]) {
    match start {
        Start::Rest => ([0.0; 6], [0.0; 6]),
        Start::Equilibrium if vehicle.flex.is_some() => ([0.0; 6], [0.0; 6]),
        Start::Equilibrium => {
            let (k, _, kw, _) = vehicle.mck();
            let (_, _, mcw) = full_system(vehicle);
            let u = nalgebra::Vector4::from(zw0);
            let q = k.lu().solve(&(kw * u)).expect("K is positive definite");
            let v = -(mcw * u);
            (q.into(), v.into())
        }
    }
}

/// Block inputs from wheelset inputs: (w̄, w_d, z1 − z2, z3 − z4).
#[inline]
fn block_inputs(z: &[f64; 4]) -> (f64, f64, f64, f64) {
    (0.25 * (z[0] + z[1] + z[2] + z[3]), 0.25 * (z[0] + z[1] - z[2] - z[3]), z[0] - z[1], z[2] - z[3])
}

/// Runs the model on `input` for `n` steps of `dt` [s] from `start` on the general path (the
/// full 12-state system, or 14 states for a flexible body; any vehicle, also asymmetric ones)
/// and calls `sink(k, &s)` for every sample k = 0 … n. Checks `dt` against dt_max (without the
/// track limit: callers with track inputs check that first with [`check_dt`]).
pub fn simulate_with(
    vehicle: &Vehicle,
    input: &WheelInput,
    dt: f64,
    n: usize,
    start: Start,
    mut sink: impl FnMut(usize, &Sample),
) -> Result<()> {
    check_dt(vehicle, dt, None)?;
    let hold = input.hold();
    let mut stream = InputStream::new(input, dt, n)?;
    if !vehicle.elements.is_ideal() {
        element_run(&element_system(vehicle), hold, dt, n, start, &mut stream, &mut sink);
        return Ok(());
    }
    let init = |z| initial_state(vehicle, start, z);
    match full_system7(vehicle) {
        Some((a, b, mcw)) => general_run::<7, 14>(&a, &b, &mcw, hold, dt, n, init, &mut stream, &mut sink),
        None => {
            let (a, b, mcw) = full_system(vehicle);
            general_run::<6, 12>(&a, &b, &mcw, hold, dt, n, init, &mut stream, &mut sink)
        }
    }
    Ok(())
}

/// The general stepper on `D` coordinates (`S = 2D` states; `D = 7`: q_b is coordinate 6).
#[allow(clippy::too_many_arguments)]
fn general_run<const D: usize, const S: usize>(
    a: &SMatrix<f64, S, S>,
    b: &SMatrix<f64, S, 4>,
    mcw: &SMatrix<f64, D, 4>,
    hold: Hold,
    dt: f64,
    n: usize,
    init: impl FnOnce([f64; 4]) -> ([f64; 7], [f64; 7]),
    stream: &mut InputStream<'_>,
    sink: &mut impl FnMut(usize, &Sample),
) {
    let (d, a, b, mcw) = (Box::new(discretise(a, b, dt, hold)), Box::new(*a), Box::new(*b), Box::new(*mcw));
    let (mut z, mut zd) = stream.at(0);
    let (q0, v0) = init(z);
    let mut x = SVector::<f64, S>::zeros();
    for i in 0..D {
        x[i] = q0[i];
        x[D + i] = v0[i];
    }
    let mut u = nalgebra::Vector4::from(z);
    let emit = |x: &SVector<f64, S>, u: &nalgebra::Vector4<f64>, zd: [f64; 4]| {
        let qd = x.fixed_rows::<D>(D) + *mcw * u;
        let acc0 = a.row(D) * x + b.row(D) * u;
        let acc1 = a.row(D + 1) * x + b.row(D + 1) * u;
        let qb = if D > 6 { [x[6], qd[6], (a.row(D + 6) * x + b.row(D + 6) * u)[0]] } else { [0.0; 3] };
        Sample {
            q: [x[0], x[1], x[2], x[3], x[4], x[5]],
            qd: [qd[0], qd[1], qd[2], qd[3], qd[4], qd[5]],
            zc_dd: acc0[0],
            thc_dd: acc1[0],
            zw: (*u).into(),
            zw_d: zd,
            qb,
            primary_branch_force: [0.0; 4],
        }
    };
    sink(0, &emit(&x, &u, zd));
    for k in 1..=n {
        (z, zd) = stream.at(k);
        let un = nalgebra::Vector4::from(z);
        x = d.phi * x + d.g0 * u + d.g1 * un;
        u = un;
        sink(k, &emit(&x, &u, zd));
    }
}

/// The general stepper of a vehicle with SPEC §10's elements: the first-order system with one
/// state per series branch in the no-derivative form of [`ElementSystem`] (`x = x̃ + E z_w`),
/// discretised exactly (ZOH or FOH as the input says) and stepped with preallocated run-time
/// sized vectors. Samples as [`general_run`]'s: q̇ = ṽ + E_v z_w, the body accelerations from
/// the body rows of `A x̃ + B̃ z_w` (E is zero there), and the primary branch forces
/// `k_1s (d_1j − y_j)` (z_w only, no ż_w).
fn element_run(
    sys: &ElementSystem,
    hold: Hold,
    dt: f64,
    n_steps: usize,
    start: Start,
    stream: &mut InputStream<'_>,
    sink: &mut impl FnMut(usize, &Sample),
) {
    let fo = &sys.fo;
    let (n, ns) = (fo.n, fo.states());
    let d = discretise_dyn(&fo.a, &sys.b, dt, hold);
    let (mut z, mut zd) = stream.at(0);
    let mut x = element_initial_state(sys, start, z);
    let mut u = DVector::from_row_slice(&z);
    let mut un = u.clone();
    let mut next = DVector::zeros(ns);
    // Body rows of A and B̃: z̈_c, θ̈_c and (flexible body) q̈_b.
    let rows: Vec<usize> = if n == 7 { vec![n, n + 1, n + 6] } else { vec![n, n + 1] };
    let acc_rows: Vec<(DVector<f64>, DVector<f64>)> =
        rows.iter().map(|&r| (fo.a.row(r).transpose(), sys.b.row(r).transpose())).collect();
    // Primary branches: (wheelset, branch index).
    let primary: Vec<(usize, usize)> = fo
        .branches
        .iter()
        .enumerate()
        .filter_map(|(b, br)| match br.of {
            crate::model::first_order::BranchOf::PrimaryDamper(j) => Some((j, b)),
            _ => None,
        })
        .collect();
    let emit = |x: &DVector<f64>, u: &DVector<f64>, zd: [f64; 4]| {
        let mut qd = [0.0; 7];
        for (i, v) in qd.iter_mut().enumerate().take(n) {
            *v = x[n + i] + (0..4).map(|j| sys.e[(n + i, j)] * u[j]).sum::<f64>();
        }
        let mut acc = [0.0; 3];
        for (v, (a, b)) in acc.iter_mut().zip(&acc_rows) {
            *v = a.dot(x) + b.dot(u);
        }
        let mut branch_force = [0.0; 4];
        for &(j, b) in &primary {
            let br = &fo.branches[b];
            let dj = br.g.dot(&x.rows(0, n)) + u[j];
            branch_force[j] = br.ks * (dj - x[2 * n + b]);
        }
        Sample {
            q: [x[0], x[1], x[2], x[3], x[4], x[5]],
            qd: [qd[0], qd[1], qd[2], qd[3], qd[4], qd[5]],
            zc_dd: acc[0],
            thc_dd: acc[1],
            zw: [u[0], u[1], u[2], u[3]],
            zw_d: zd,
            qb: if n == 7 { [x[6], qd[6], acc[2]] } else { [0.0; 3] },
            primary_branch_force: branch_force,
        }
    };
    sink(0, &emit(&x, &u, zd));
    for k in 1..=n_steps {
        (z, zd) = stream.at(k);
        un.copy_from_slice(&z);
        next.gemv(1.0, &d.phi, &x, 0.0);
        next.gemv(1.0, &d.g0, &u, 1.0);
        next.gemv(1.0, &d.g1, &un, 1.0);
        std::mem::swap(&mut x, &mut next);
        std::mem::swap(&mut u, &mut un);
        sink(k, &emit(&x, &u, zd));
    }
}

/// Initial state `x̃` of [`element_run`]: 0 at rest; in static equilibrium (SPEC §2.3, track
/// runs) `q = K⁻¹K_w z_w(0)` with the parallel (static) stiffnesses, every branch relaxed
/// (`y_b = d_b`, no branch force) and `q̇ = 0`, so `x̃ = [q, −E_v z_w(0), d]`.
fn element_initial_state(sys: &ElementSystem, start: Start, zw0: [f64; 4]) -> DVector<f64> {
    let fo = &sys.fo;
    let n = fo.n;
    let mut x = DVector::zeros(fo.states());
    if start == Start::Rest {
        return x;
    }
    let u = DVector::from_row_slice(&zw0);
    let q = fo.k.clone().lu().solve(&(&fo.kw * &u)).expect("K is positive definite");
    x.rows_mut(0, n).copy_from(&q);
    x.rows_mut(n, n).copy_from(&-(sys.e.rows(n, n) * &u));
    for (b, br) in fo.branches.iter().enumerate() {
        x[2 * n + b] = br.g.dot(&q) + br.wheelset.map_or(0.0, |j| zw0[j]);
    }
    x
}

/// Simulates `n` steps of `dt` and records every output column (preallocated; no allocation
/// per step). `eval_start` marks the first sample of the evaluation window and `t0` the time
/// of sample 0.
pub fn simulate(vehicle: &Vehicle, input: &WheelInput, dt: f64, n: usize, start: Start) -> Result<History> {
    simulate_impl(vehicle, input, dt, n, start, false)
}

/// As [`simulate`], into an existing history whose columns are cleared and refilled (their
/// allocations are reused: no fresh memory, no page faults when the capacity suffices). The
/// result is identical to [`simulate`]'s; `h`'s metadata is reset for `vehicle` and `dt`.
pub fn simulate_into(
    vehicle: &Vehicle,
    input: &WheelInput,
    dt: f64,
    n: usize,
    start: Start,
    h: &mut History,
) -> Result<()> {
    let mut fresh = History::with_capacity(vehicle, dt, 0);
    std::mem::swap(&mut fresh.zc, &mut h.zc);
    std::mem::swap(&mut fresh.thc, &mut h.thc);
    std::mem::swap(&mut fresh.acc, &mut h.acc);
    std::mem::swap(&mut fresh.secondary_stroke, &mut h.secondary_stroke);
    std::mem::swap(&mut fresh.primary_stroke, &mut h.primary_stroke);
    std::mem::swap(&mut fresh.primary_force, &mut h.primary_force);
    let flexible = fresh.is_flexible();
    std::mem::swap(&mut fresh.acc_ends, &mut h.acc_ends);
    std::mem::swap(&mut fresh.qb, &mut h.qb);
    for c in fresh.columns_mut() {
        c.clear();
        c.reserve(n + 1);
    }
    for c in fresh.extra_columns_mut() {
        c.clear();
        if flexible {
            c.reserve(n + 1);
        }
    }
    *h = simulate_into_history(vehicle, input, dt, n, start, false, fresh)?;
    Ok(())
}

/// As [`simulate`], always on the general 12-state path (for comparisons).
pub fn simulate_full(vehicle: &Vehicle, input: &WheelInput, dt: f64, n: usize, start: Start) -> Result<History> {
    simulate_impl(vehicle, input, dt, n, start, true)
}

fn simulate_impl(
    vehicle: &Vehicle,
    input: &WheelInput,
    dt: f64,
    n: usize,
    start: Start,
    full: bool,
) -> Result<History> {
    simulate_into_history(vehicle, input, dt, n, start, full, History::with_capacity(vehicle, dt, n + 1))
}

/// Fills the empty columns of `h` (capacity reserved by the caller).
fn simulate_into_history(
    vehicle: &Vehicle,
    input: &WheelInput,
    dt: f64,
    n: usize,
    start: Start,
    full: bool,
    mut h: History,
) -> Result<History> {
    // SPEC §10's elements: the block kernels are for ideal elements; the general path steps the
    // first-order system with the branch states.
    if !full && vehicle.elements.is_ideal() {
        if let Some(bl) = vehicle.blocks() {
            check_dt(vehicle, dt, None)?;
            let stream = InputStream::new(input, dt, n)?;
            let kernel = BlockKernel::new(vehicle, &bl, dt, input.hold());
            stream.visit(Run { kernel: &kernel, vehicle, start, n, h: &mut h });
            return Ok(h);
        }
        if let Some(fb) = vehicle.blocks_flex() {
            check_dt(vehicle, dt, None)?;
            let stream = InputStream::new(input, dt, n)?;
            let kernel = FlexKernel::new(vehicle, &fb, dt, input.hold());
            stream.visit(Run { kernel: &kernel, vehicle, start, n, h: &mut h });
            return Ok(h);
        }
    }
    record_samples(vehicle, input, dt, n, start, h)
}

/// Records a history from the [`Sample`]s of [`simulate_with`] (the general path).
fn record_samples(
    vehicle: &Vehicle,
    input: &WheelInput,
    dt: f64,
    n: usize,
    start: Start,
    mut h: History,
) -> Result<History> {
    let rec = SampleRecorder::new(vehicle);
    simulate_with(vehicle, input, dt, n, start, |_, s| rec.push(&mut h, s))?;
    Ok(h)
}

/// The output formulas on one [`Sample`] (the reference the chunked block recorder follows).
struct SampleRecorder {
    lc: f64,
    lb: f64,
    k1: [f64; 4],
    c1: [f64; 4],
    flex: Option<FlexPoints>,
    /// The primary dampers sit on end bushes (SPEC §10): the wheel load is
    /// `k_1z d + k_1s (d − y)` ([`Sample::primary_branch_force`]) instead of `k_1z d + c_1z ḋ`.
    primary_branch: bool,
}

/// Output coefficients of a flexible body (SPEC §9): φ_c = φ(l_c/L) at ±l_c, φ_e = φ(±1/2) at
/// the ends, and L/2 [m].
#[derive(Debug, Clone, Copy)]
struct FlexPoints {
    phi_c: f64,
    phi_e: f64,
    half_l: f64,
}

impl FlexPoints {
    fn new(vehicle: &Vehicle) -> Option<FlexPoints> {
        let f = vehicle.flex?;
        let half_l = 0.5 * f.length_m;
        Some(FlexPoints { phi_c: f.phi_at(vehicle.l_c), phi_e: f.phi_at(half_l), half_l })
    }
}

impl SampleRecorder {
    fn new(vehicle: &Vehicle) -> SampleRecorder {
        let e = vehicle.element_values();
        SampleRecorder {
            lc: vehicle.l_c,
            lb: vehicle.l_b,
            k1: e.k1,
            c1: e.c1,
            flex: FlexPoints::new(vehicle),
            primary_branch: vehicle.elements.k1s.is_some(),
        }
    }

    fn push(&self, h: &mut History, s: &Sample) {
        let (lc, lb) = (self.lc, self.lb);
        let q = &s.q;
        let qd = &s.qd;
        h.zc.push(q[0]);
        h.thc.push(q[1]);
        if let Some(f) = self.flex {
            // SPEC §9: a(x) = z̈_c + x θ̈_c + φ(x/L) q̈_b (φ(0) = 1), d_2 gains −φ_c q_b.
            let (qb, qb_dd) = (s.qb[0], s.qb[2]);
            h.acc[0].push(s.zc_dd + qb_dd);
            h.acc[1].push((s.zc_dd + lc * s.thc_dd) + f.phi_c * qb_dd);
            h.acc[2].push((s.zc_dd - lc * s.thc_dd) + f.phi_c * qb_dd);
            h.secondary_stroke[0].push((q[2] - q[0] - lc * q[1]) - f.phi_c * qb);
            h.secondary_stroke[1].push((q[4] - q[0] + lc * q[1]) - f.phi_c * qb);
            h.acc_ends[0].push((s.zc_dd + f.half_l * s.thc_dd) + f.phi_e * qb_dd);
            h.acc_ends[1].push((s.zc_dd - f.half_l * s.thc_dd) + f.phi_e * qb_dd);
            h.qb.push(qb);
        } else {
            h.acc[0].push(s.zc_dd);
            h.acc[1].push(s.zc_dd + lc * s.thc_dd);
            h.acc[2].push(s.zc_dd - lc * s.thc_dd);
            h.secondary_stroke[0].push(q[2] - q[0] - lc * q[1]);
            h.secondary_stroke[1].push(q[4] - q[0] + lc * q[1]);
        }
        let d = [
            s.zw[0] - q[2] - lb * q[3],
            s.zw[1] - q[2] + lb * q[3],
            s.zw[2] - q[4] - lb * q[5],
            s.zw[3] - q[4] + lb * q[5],
        ];
        let dd = [
            s.zw_d[0] - qd[2] - lb * qd[3],
            s.zw_d[1] - qd[2] + lb * qd[3],
            s.zw_d[2] - qd[4] - lb * qd[5],
            s.zw_d[3] - qd[4] + lb * qd[5],
        ];
        for j in 0..4 {
            h.primary_stroke[j].push(d[j]);
            let force = if self.primary_branch {
                self.k1[j] * d[j] + s.primary_branch_force[j]
            } else {
                self.k1[j] * d[j] + self.c1[j] * dd[j]
            };
            h.primary_force[j].push(force);
        }
    }
}

// ---------------------------------------------------------------------------------------------
// Fast block path for recording histories: the four blocks stepped on plain fixed-size arrays
// (column-major Φ, so each product is the same sum in the same order as nalgebra's, and the
// history is bit-identical to the [`simulate_with`] path, tested), states buffered for a chunk
// of steps in struct-of-arrays form, then every output column computed over the chunk in
// vectorisable loops and appended once. Compiled per input kind (no per-step dispatch) and,
// on x86-64, in AVX-512 / AVX2 variants chosen at run time (same code, no FMA contraction, so
// the variants give the same bits).

/// Steps per chunk (the chunk's states, 24 × CHUNK values, stay in L1).
const CHUNK: usize = 128;

/// Indices of the buffered per-step values.
mod rec {
    pub const XB: usize = 0; // 4: z_c, z̄_b, v_c, v̄_b
    pub const XP: usize = 4; // 4: θ_c, δ, v_θ, v_δ
    pub const XF: usize = 8; // 2: θ_b1, v_θb1
    pub const XR: usize = 10; // 2: θ_b2, v_θb2
    pub const U: usize = 12; // 4: block inputs (w̄, w_d, z1 − z2, z3 − z4)
    pub const Z: usize = 16; // 4: z_w
    pub const ZD: usize = 20; // 4: ż_w
    pub const N: usize = 24;
}

/// The discretised blocks and output coefficients of a symmetric vehicle.
#[derive(Debug, Clone, Copy)]
struct BlockKernel {
    /// Φ columns, G₀, G₁ of the bounce and pitch pairs.
    b_phi: [[f64; 4]; 4],
    b_g0: [f64; 4],
    b_g1: [f64; 4],
    p_phi: [[f64; 4]; 4],
    p_g0: [f64; 4],
    p_g1: [f64; 4],
    /// Φ columns, G₀, G₁ of the bogie-pitch scalar.
    t_phi: [[f64; 2]; 2],
    t_g0: [f64; 2],
    t_g1: [f64; 2],
    /// Row 2 of the pairs' A and B̃ (body accelerations).
    a_b2: [f64; 4],
    bb2: f64,
    a_p2: [f64; 4],
    bp2: f64,
    mcw_b: f64,
    mcw_p: f64,
    mcw_t: f64,
    lc: f64,
    lb: f64,
    k1: [f64; 4],
    c1: [f64; 4],
}

fn cols4(m: &SMatrix<f64, 4, 4>) -> [[f64; 4]; 4] {
    [0, 1, 2, 3].map(|j| [m[(0, j)], m[(1, j)], m[(2, j)], m[(3, j)]])
}

impl BlockKernel {
    fn new(vehicle: &Vehicle, bl: &crate::model::Blocks, dt: f64, hold: Hold) -> BlockKernel {
        let (a_b, b_b) = block2_system(&bl.bounce);
        let (a_p, b_p) = block2_system(&bl.pitch);
        let (a_t, b_t) = block1_system(&bl.bogie_pitch);
        let db = discretise(&a_b, &b_b, dt, hold);
        let dp = discretise(&a_p, &b_p, dt, hold);
        let dtp = discretise(&a_t, &b_t, dt, hold);
        let e = vehicle.element_values();
        BlockKernel {
            b_phi: cols4(&db.phi),
            b_g0: db.g0.into(),
            b_g1: db.g1.into(),
            p_phi: cols4(&dp.phi),
            p_g0: dp.g0.into(),
            p_g1: dp.g1.into(),
            t_phi: [[dtp.phi[(0, 0)], dtp.phi[(1, 0)]], [dtp.phi[(0, 1)], dtp.phi[(1, 1)]]],
            t_g0: dtp.g0.into(),
            t_g1: dtp.g1.into(),
            a_b2: [a_b[(2, 0)], a_b[(2, 1)], a_b[(2, 2)], a_b[(2, 3)]],
            bb2: b_b[2],
            a_p2: [a_p[(2, 0)], a_p[(2, 1)], a_p[(2, 2)], a_p[(2, 3)]],
            bp2: b_p[2],
            mcw_b: bl.bounce.c_in / bl.bounce.m[1],
            mcw_p: bl.pitch.c_in / bl.pitch.m[1],
            mcw_t: bl.bogie_pitch.c_in / bl.bogie_pitch.m,
            lc: vehicle.l_c,
            lb: vehicle.l_b,
            k1: e.k1,
            c1: e.c1,
        }
    }
}

/// A block stepper: records a history from one concrete input source (the rigid
/// [`BlockKernel`], the flexible body's [`FlexKernel`]).
trait BlockStepper: Sized {
    /// Steps `r.n` samples of `source` into `r.h`.
    fn run<S: SampleSource>(r: Run<'_, Self>, source: S);
}

/// The visitor that runs the block stepper `K` on one concrete input source, compiled for the
/// kernel variant selected at run time (the same code in each, so the same bits).
struct Run<'a, K> {
    kernel: &'a K,
    vehicle: &'a Vehicle,
    start: Start,
    n: usize,
    h: &'a mut History,
}

impl<K: BlockStepper> crate::excitation::inputs::SampleVisitor for Run<'_, K> {
    type Out = ();
    fn visit<S: SampleSource>(self, source: S) {
        match selected_kernel() {
            // SAFETY: `selected_kernel` only returns variants the CPU supports.
            #[cfg(target_arch = "x86_64")]
            Kernel::Avx512 => unsafe { run_avx512(self, source) },
            // SAFETY: as above.
            #[cfg(target_arch = "x86_64")]
            Kernel::Avx2 => unsafe { run_avx2(self, source) },
            _ => K::run(self, source),
        }
    }
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f")]
unsafe fn run_avx512<K: BlockStepper, S: SampleSource>(r: Run<'_, K>, source: S) {
    K::run(r, source)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn run_avx2<K: BlockStepper, S: SampleSource>(r: Run<'_, K>, source: S) {
    K::run(r, source)
}

impl BlockStepper for BlockKernel {
    #[inline(always)]
    fn run<S: SampleSource>(r: Run<'_, Self>, source: S) {
        block_run(r, source)
    }
}

#[inline(always)]
fn block_run<S: SampleSource>(r: Run<'_, BlockKernel>, mut source: S) {
    let Run { kernel: kn, vehicle, start, n, h } = r;
    let (mut z, mut zd) = source.at(0);
    let (q0, v0) = initial_state(vehicle, start, z);
    let mut xb = [q0[0], 0.5 * (q0[2] + q0[4]), v0[0], 0.5 * (v0[2] + v0[4])];
    let mut xp = [q0[1], 0.5 * (q0[2] - q0[4]), v0[1], 0.5 * (v0[2] - v0[4])];
    let mut xf = [q0[3], v0[3]];
    let mut xr = [q0[5], v0[5]];
    let mut u = block_inputs(&z);
    let mut buf = [[0.0f64; CHUNK]; rec::N];
    let mut k = 0usize; // next sample to record
    while k <= n {
        let len = CHUNK.min(n + 1 - k);
        for i in 0..len {
            if k + i > 0 {
                (z, zd) = source.at(k + i);
                let un = block_inputs(&z);
                // `Φ x + G₀ u₀ + G₁ u₁` summed as nalgebra does, `((Σ_j Φ_{:,j} x_j) + G₀u₀) + G₁u₁`
                // with j in order; the bounce and pitch pairs as one 8-lane step, the two
                // bogie scalars as one 4-lane step.
                let mut y8 = [0.0f64; 8];
                for i in 0..4 {
                    y8[i] = kn.b_phi[0][i] * xb[0];
                    y8[4 + i] = kn.p_phi[0][i] * xp[0];
                }
                for j in 1..4 {
                    for i in 0..4 {
                        y8[i] += kn.b_phi[j][i] * xb[j];
                        y8[4 + i] += kn.p_phi[j][i] * xp[j];
                    }
                }
                for i in 0..4 {
                    xb[i] = (y8[i] + kn.b_g0[i] * u.0) + kn.b_g1[i] * un.0;
                    xp[i] = (y8[4 + i] + kn.p_g0[i] * u.1) + kn.p_g1[i] * un.1;
                }
                let mut y4 = [0.0f64; 4];
                for i in 0..2 {
                    y4[i] = kn.t_phi[0][i] * xf[0];
                    y4[2 + i] = kn.t_phi[0][i] * xr[0];
                }
                for i in 0..2 {
                    y4[i] += kn.t_phi[1][i] * xf[1];
                    y4[2 + i] += kn.t_phi[1][i] * xr[1];
                }
                for i in 0..2 {
                    xf[i] = (y4[i] + kn.t_g0[i] * u.2) + kn.t_g1[i] * un.2;
                    xr[i] = (y4[2 + i] + kn.t_g0[i] * u.3) + kn.t_g1[i] * un.3;
                }
                u = un;
            }
            for j in 0..4 {
                buf[rec::XB + j][i] = xb[j];
                buf[rec::XP + j][i] = xp[j];
                buf[rec::Z + j][i] = z[j];
                buf[rec::ZD + j][i] = zd[j];
            }
            for j in 0..2 {
                buf[rec::XF + j][i] = xf[j];
                buf[rec::XR + j][i] = xr[j];
            }
            buf[rec::U][i] = u.0;
            buf[rec::U + 1][i] = u.1;
            buf[rec::U + 2][i] = u.2;
            buf[rec::U + 3][i] = u.3;
        }
        record_chunk(kn, &buf, len, h);
        k += len;
    }
}

/// Appends the output columns of `len` buffered steps to `h` (the formulas of
/// [`simulate_with`]'s samples and [`simulate_impl`]'s recorder, in the same order).
#[inline(always)]
fn record_chunk(kn: &BlockKernel, b: &[[f64; CHUNK]; rec::N], len: usize, h: &mut History) {
    let (lc, lb) = (kn.lc, kn.lb);
    let mut out = [0.0f64; CHUNK];
    let xb = |j: usize| &b[rec::XB + j][..len];
    let xp = |j: usize| &b[rec::XP + j][..len];
    h.zc.extend_from_slice(xb(0));
    h.thc.extend_from_slice(xp(0));
    // Accelerations: z̈_c = a_b2·x_b + bb2 w̄, θ̈_c = a_p2·x_p + bp2 w_d.
    let mut zdd = [0.0f64; CHUNK];
    let mut tdd = [0.0f64; CHUNK];
    for i in 0..len {
        let x = [b[rec::XB][i], b[rec::XB + 1][i], b[rec::XB + 2][i], b[rec::XB + 3][i]];
        let y = [b[rec::XP][i], b[rec::XP + 1][i], b[rec::XP + 2][i], b[rec::XP + 3][i]];
        zdd[i] =
            (((kn.a_b2[0] * x[0] + kn.a_b2[1] * x[1]) + kn.a_b2[2] * x[2]) + kn.a_b2[3] * x[3]) + kn.bb2 * b[rec::U][i];
        tdd[i] = (((kn.a_p2[0] * y[0] + kn.a_p2[1] * y[1]) + kn.a_p2[2] * y[2]) + kn.a_p2[3] * y[3])
            + kn.bp2 * b[rec::U + 1][i];
    }
    h.acc[0].extend_from_slice(&zdd[..len]);
    for i in 0..len {
        out[i] = zdd[i] + lc * tdd[i];
    }
    h.acc[1].extend_from_slice(&out[..len]);
    for i in 0..len {
        out[i] = zdd[i] - lc * tdd[i];
    }
    h.acc[2].extend_from_slice(&out[..len]);
    // Bogie bounce q2 = z̄ + δ, q4 = z̄ − δ and their rates.
    let mut q2 = [0.0f64; CHUNK];
    let mut q4 = [0.0f64; CHUNK];
    let mut qd2 = [0.0f64; CHUNK];
    let mut qd4 = [0.0f64; CHUNK];
    for i in 0..len {
        q2[i] = b[rec::XB + 1][i] + b[rec::XP + 1][i];
        q4[i] = b[rec::XB + 1][i] - b[rec::XP + 1][i];
        let zbar_d = b[rec::XB + 3][i] + kn.mcw_b * b[rec::U][i];
        let delta_d = b[rec::XP + 3][i] + kn.mcw_p * b[rec::U + 1][i];
        qd2[i] = zbar_d + delta_d;
        qd4[i] = zbar_d - delta_d;
    }
    for i in 0..len {
        out[i] = q2[i] - b[rec::XB][i] - lc * b[rec::XP][i];
    }
    h.secondary_stroke[0].extend_from_slice(&out[..len]);
    for i in 0..len {
        out[i] = q4[i] - b[rec::XB][i] + lc * b[rec::XP][i];
    }
    h.secondary_stroke[1].extend_from_slice(&out[..len]);
    // Primary strokes and forces: wheelsets 1, 2 on the front bogie, 3, 4 on the rear.
    let mut frc = [0.0f64; CHUNK];
    for j in 0..4 {
        let (qb, qdb, xt) = if j < 2 { (&q2, &qd2, rec::XF) } else { (&q4, &qd4, rec::XR) };
        let sg = if j % 2 == 0 { -1.0 } else { 1.0 };
        let (k1, c1) = (kn.k1[j], kn.c1[j]);
        let (zj, zdj) = (&b[rec::Z + j], &b[rec::ZD + j]);
        let (th, thd_v) = (&b[xt], &b[xt + 1]);
        let u_t = &b[rec::U + 2 + j / 2];
        for i in 0..len {
            // d = z_w − q_b ∓ l_b θ_b; ḋ likewise with θ̇_b = v_θ + mcw_t · (z1 − z2 or z3 − z4).
            let thd = thd_v[i] + kn.mcw_t * u_t[i];
            let (d, dd) = if sg < 0.0 {
                (zj[i] - qb[i] - lb * th[i], zdj[i] - qdb[i] - lb * thd)
            } else {
                (zj[i] - qb[i] + lb * th[i], zdj[i] - qdb[i] + lb * thd)
            };
            out[i] = d;
            frc[i] = k1 * d + c1 * dd;
        }
        h.primary_stroke[j].extend_from_slice(&out[..len]);
        h.primary_force[j].extend_from_slice(&frc[..len]);
    }
}

/// The block path on [`Sample`]s with nalgebra's fixed-size products: the reference the fast
/// block recorder ([`BlockKernel`]) is tested against bit for bit (tests only; production runs
/// the fast recorder on symmetric vehicles and [`simulate_with`] on the others).
#[cfg(test)]
mod oracle {
    use super::*;
    use crate::response::discretise::{block1_system, block2_system, Disc};
    use nalgebra::{SMatrix, SVector};

    struct BlockPath {
        bounce: Disc<4, 1>,
        pitch: Disc<4, 1>,
        bogie: Disc<2, 1>,
        a_b: SMatrix<f64, 4, 4>,
        b_b: SMatrix<f64, 4, 1>,
        a_p: SMatrix<f64, 4, 4>,
        b_p: SMatrix<f64, 4, 1>,
        // M⁻¹C_w factors: bogie-bounce coordinate of each pair, bogie pitch
        mcw_b: f64,
        mcw_p: f64,
        mcw_t: f64,
    }

    /// As [`simulate_with`], on the four blocks of a symmetric vehicle (`None` for others).
    pub(super) fn simulate_blocks_with(
        vehicle: &Vehicle,
        input: &WheelInput,
        dt: f64,
        n: usize,
        start: Start,
        mut sink: impl FnMut(usize, &Sample),
    ) -> Option<Result<()>> {
        let bl = vehicle.blocks()?;
        Some((|| {
            check_dt(vehicle, dt, None)?;
            let hold = input.hold();
            let mut stream = InputStream::new(input, dt, n)?;
            let (a_b, b_b) = block2_system(&bl.bounce);
            let (a_p, b_p) = block2_system(&bl.pitch);
            let (a_t, b_t) = block1_system(&bl.bogie_pitch);
            let bp = Box::new(BlockPath {
                bounce: discretise(&a_b, &b_b, dt, hold),
                pitch: discretise(&a_p, &b_p, dt, hold),
                bogie: discretise(&a_t, &b_t, dt, hold),
                a_b,
                b_b,
                a_p,
                b_p,
                mcw_b: bl.bounce.c_in / bl.bounce.m[1],
                mcw_p: bl.pitch.c_in / bl.pitch.m[1],
                mcw_t: bl.bogie_pitch.c_in / bl.bogie_pitch.m,
            });
            let (mut z, mut zd) = stream.at(0);
            let (q0, v0) = initial_state(vehicle, start, z);
            let BlockPath { bounce, pitch, bogie, a_b, b_b, a_p, b_p, mcw_b, mcw_p, mcw_t } = *bp;
            // Block coordinates: z̄ = (z_b1 + z_b2)/2, δ = (z_b1 − z_b2)/2.
            let mut xb = SVector::<f64, 4>::new(q0[0], 0.5 * (q0[2] + q0[4]), v0[0], 0.5 * (v0[2] + v0[4]));
            let mut xp = SVector::<f64, 4>::new(q0[1], 0.5 * (q0[2] - q0[4]), v0[1], 0.5 * (v0[2] - v0[4]));
            let mut xf = SVector::<f64, 2>::new(q0[3], v0[3]);
            let mut xr = SVector::<f64, 2>::new(q0[5], v0[5]);
            let a_b2 = a_b.row(2).into_owned();
            let a_p2 = a_p.row(2).into_owned();
            let (bb2, bp2) = (b_b[2], b_p[2]);
            let mut u = block_inputs(&z);
            let emit = |xb: &SVector<f64, 4>,
                        xp: &SVector<f64, 4>,
                        xf: &SVector<f64, 2>,
                        xr: &SVector<f64, 2>,
                        u: (f64, f64, f64, f64),
                        z: [f64; 4],
                        zd: [f64; 4]| {
                let zbar_d = xb[3] + mcw_b * u.0;
                let delta_d = xp[3] + mcw_p * u.1;
                Sample {
                    q: [xb[0], xp[0], xb[1] + xp[1], xf[0], xb[1] - xp[1], xr[0]],
                    qd: [xb[2], xp[2], zbar_d + delta_d, xf[1] + mcw_t * u.2, zbar_d - delta_d, xr[1] + mcw_t * u.3],
                    zc_dd: (a_b2 * xb)[0] + bb2 * u.0,
                    thc_dd: (a_p2 * xp)[0] + bp2 * u.1,
                    zw: z,
                    zw_d: zd,
                    qb: [0.0; 3],
                    primary_branch_force: [0.0; 4],
                }
            };
            sink(0, &emit(&xb, &xp, &xf, &xr, u, z, zd));
            for k in 1..=n {
                (z, zd) = stream.at(k);
                let un = block_inputs(&z);
                xb = bounce.phi * xb + bounce.g0 * u.0 + bounce.g1 * un.0;
                xp = pitch.phi * xp + pitch.g0 * u.1 + pitch.g1 * un.1;
                xf = bogie.phi * xf + bogie.g0 * u.2 + bogie.g1 * un.2;
                xr = bogie.phi * xr + bogie.g0 * u.3 + bogie.g1 * un.3;
                u = un;
                sink(k, &emit(&xb, &xp, &xf, &xr, u, z, zd));
            }
            Ok(())
        })())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::Train;
    use crate::excitation::inputs::SeedSignal;
    use crate::response::history::HISTORY_COLUMNS;

    fn thalys() -> Vehicle {
        Train::builtin("thalys").unwrap().vehicle
    }

    #[test]
    fn bogie_pitch_step_matches_the_closed_form_with_its_impulse() {
        // Issue 5: I_b θ̈ + 2l_b²c θ̇ + 2l_b²k θ = l_b(k z_w1 + c ż_w1), step h on wheelset 1 at
        // t = 0 from rest. The impulse gives θ̇(0⁺) = l_b c h / I_b; then
        // θ = θ∞ + e^{−σt}(A cos ω_d t + B sin ω_d t), θ∞ = h/(2 l_b), A = −θ∞,
        // B = (θ̇(0⁺) − σA)/ω_d (closed form of the underdamped oscillator).
        for key in ["thalys", "ice3", "crh2"] {
            let v = Train::builtin(key).unwrap().vehicle;
            let s = v.suspension;
            let (ib, lb, h) = (v.i_b, v.l_b, 0.01);
            let k = 2.0 * lb * lb * s.k1z;
            let c = 2.0 * lb * lb * s.c1z;
            let sigma = c / (2.0 * ib);
            let wd = (k / ib - sigma * sigma).sqrt();
            let th_inf = h / (2.0 * lb);
            let a = -th_inf;
            let b = (lb * s.c1z * h / ib - (-sigma) * a) / wd;
            let input = WheelInput::Seed { signal: SeedSignal::Step, wheelsets: [true, false, false, false] };
            let dt = 1e-3;
            let n = 2000;
            let mut err: f64 = 0.0;
            let mut max_ref: f64 = 0.0;
            for full in [false, true] {
                let check = |kk: usize, smp: &Sample| {
                    let t = kk as f64 * dt;
                    let r = th_inf + (-sigma * t).exp() * (a * (wd * t).cos() + b * (wd * t).sin());
                    let rd = (-sigma * t).exp()
                        * ((-sigma * a + wd * b) * (wd * t).cos() + (-sigma * b - wd * a) * (wd * t).sin());
                    max_ref = max_ref.max(r.abs());
                    err = err.max((smp.q[3] - r).abs());
                    assert!(
                        (smp.qd[3] - rd).abs() < 1e-6 * (lb * s.c1z * h / ib),
                        "{key} t={t}: θ̇ {} vs {rd}",
                        smp.qd[3]
                    );
                    // The rear bogie is not excited.
                    assert!(smp.q[5].abs() < 1e-15);
                };
                if full {
                    simulate_with(&v, &input, dt, n, Start::Rest, check).unwrap();
                } else {
                    oracle::simulate_blocks_with(&v, &input, dt, n, Start::Rest, check).unwrap().unwrap();
                }
                assert!(err <= 1e-6 * max_ref, "{key} full={full}: {err} vs {max_ref}");
            }
        }
    }

    #[test]
    fn block_path_equals_the_general_path_to_round_off() {
        // SPEC §1: a general M-C-K path must agree with any specialised fast path to round-off.
        let v = thalys();
        let inputs = [
            WheelInput::seed(SeedSignal::Random { seed: 3 }),
            WheelInput::Sine {
                amplitude_m: [0.01, 0.008, 0.006, 0.004],
                freq_hz: 3.0,
                delay_s: [0.0, 0.01, 0.1, 0.13],
            },
        ];
        for input in &inputs {
            let a = simulate(&v, input, 1e-3, 5000, Start::Equilibrium).unwrap();
            let b = simulate_full(&v, input, 1e-3, 5000, Start::Equilibrium).unwrap();
            for (ca, cb) in a.columns().iter().zip(b.columns()) {
                let scale = ca.iter().fold(0.0f64, |m, x| m.max(x.abs()));
                let diff = ca.iter().zip(cb).fold(0.0f64, |m, (x, y)| m.max((x - y).abs()));
                assert!(diff <= 1e-9 * scale, "{diff} vs {scale}");
            }
        }
    }

    #[test]
    fn fast_block_recorder_is_bit_identical_to_the_sample_path() {
        // The chunked block recorder computes the same sums in the same order as the
        // Sample-based recorder on the nalgebra block path (`oracle`).
        for key in ["thalys", "ice3", "crh2"] {
            let train = Train::builtin(key).unwrap();
            let v = &train.vehicle;
            let delays = v.wheelset_lags().map(|d| d / train.service_speed);
            let z: [Vec<f64>; 4] =
                [0.0, 0.3, 1.1, 1.7].map(|p| (0..=3001).map(|k| 0.004 * (0.013 * k as f64 + p).sin()).collect());
            let inputs = [
                (WheelInput::seed(SeedSignal::Step), Start::Rest),
                (WheelInput::seed(SeedSignal::Sine), Start::Rest),
                (WheelInput::seed(SeedSignal::Random { seed: 9 }), Start::Rest),
                (WheelInput::Sine { amplitude_m: [0.005; 4], freq_hz: 2.5, delay_s: delays }, Start::Equilibrium),
                (WheelInput::Sampled { z }, Start::Equilibrium),
            ];
            for (input, start) in &inputs {
                let n = 3001;
                let fast = simulate(v, input, 1e-3, n, *start).unwrap();
                let h = History::with_capacity(v, 1e-3, n + 1);
                let rec = SampleRecorder::new(v);
                let mut slow = h;
                oracle::simulate_blocks_with(v, input, 1e-3, n, *start, |_, s| rec.push(&mut slow, s))
                    .unwrap()
                    .unwrap();
                let mut reused = simulate(v, &WheelInput::seed(SeedSignal::Step), 1e-3, 10, Start::Rest).unwrap();
                simulate_into(v, input, 1e-3, n, *start, &mut reused).unwrap();
                assert_eq!(reused, fast);
                assert_eq!(fast.len(), n + 1);
                for (i, (a, b)) in fast.columns().iter().zip(slow.columns()).enumerate() {
                    assert!(
                        a.iter().zip(b).all(|(x, y)| x.to_bits() == y.to_bits()) && a.len() == b.len(),
                        "{key} {input:?}: column {}",
                        HISTORY_COLUMNS[i]
                    );
                }
            }
        }
    }

    #[test]
    fn step_settles_at_the_mean_input_and_acceleration_at_zero_plus_is_the_impulse() {
        // SPEC §5: z_c,final = mean of the four wheelset inputs (h on 1–4, h/2 on 1 and 2).
        // SPEC §2.3: body acceleration at 0⁺: Thalys 0.367, ICE 3 0.237, CRH2 0.445 m/s².
        for (key, a0) in [("thalys", 0.367), ("ice3", 0.237), ("crh2", 0.445)] {
            let v = Train::builtin(key).unwrap().vehicle;
            let h2 = simulate(&v, &WheelInput::seed(SeedSignal::Step), 1e-3, 60_000, Start::Rest).unwrap();
            let all = WheelInput::Seed { signal: SeedSignal::Step, wheelsets: [true; 4] };
            let h4 = simulate(&v, &all, 1e-3, 60_000, Start::Rest).unwrap();
            assert!((h2.zc.last().unwrap() - 0.005).abs() < 1e-6 * 0.005, "{key}");
            assert!((h4.zc.last().unwrap() - 0.01).abs() < 1e-6 * 0.01, "{key}");
            assert!(h4.thc.last().unwrap().abs() < 1e-9);
            assert!((h2.acc[0][0].abs() - a0).abs() < 0.0006, "{key}: {}", h2.acc[0][0]);
        }
    }
    fn flex(v: &Vehicle, length_m: f64, bending_hz: f64, damping_ratio: f64) -> Vehicle {
        v.with_flex(Some(crate::model::BodyFlex { length_m, bending_hz, damping_ratio })).validated().unwrap()
    }

    /// Every column, the extra ones included, of `a` within `tol` × its largest |value| of `b`.
    fn assert_close(a: &History, b: &History, tol: f64, what: &str) {
        assert_eq!(a.extra_column_names(), b.extra_column_names());
        let (ea, eb) = (a.extra_columns(), b.extra_columns());
        let names = HISTORY_COLUMNS.iter().chain(a.extra_column_names());
        let ca = a.columns().into_iter().chain(ea);
        let cb = b.columns().into_iter().chain(eb);
        for ((name, ca), cb) in names.zip(ca).zip(cb) {
            assert_eq!(ca.len(), cb.len(), "{what}: {name}");
            let scale = ca.iter().fold(0.0f64, |m, x| m.max(x.abs()));
            let diff = ca.iter().zip(cb).fold(0.0f64, |m, (x, y)| m.max((x - y).abs()));
            assert!(diff <= tol * scale, "{what}: {name}: {diff} vs {scale}");
        }
    }

    #[test]
    fn flexible_block_path_equals_the_general_14_state_path_to_1e_9() {
        // SPEC §9 "Structure": the bounce triple (z_c, z̄_b, q_b), the pitch pair and the bogie
        // pitch must reproduce the general 7-DOF model (`mck7`, 14 states) to round-off, over
        // random designs and bending data, for held (ZOH) and sampled (FOH) inputs.
        let base = thalys();
        let mut rng = crate::rng::SplitMix64::new(11);
        let mut rnd = move || rng.next_f64();
        for case in 0..6 {
            let f = [0, 1, 2, 3].map(|_| 0.5 * 4f64.powf(rnd()));
            let v0 = base.with_suspension(base.suspension.scaled(f));
            let length = 2.0 * v0.l_c + 1.0 + 9.0 * rnd();
            let v = flex(&v0, length, 6.0 + 14.0 * rnd(), 0.01 + 0.09 * rnd());
            assert!(v.blocks_flex().is_some());
            let delays = v.wheelset_lags().map(|d| d / 80.0);
            let z: [Vec<f64>; 4] =
                [0.0, 0.4, 1.3, 2.1].map(|p| (0..=3000).map(|k| 0.004 * (0.021 * k as f64 + p).sin()).collect());
            let inputs = [
                (WheelInput::seed(SeedSignal::Random { seed: case }), Start::Rest),
                (WheelInput::Seed { signal: SeedSignal::Step, wheelsets: [true, true, false, false] }, Start::Rest),
                (
                    WheelInput::Sine { amplitude_m: [0.01, 0.008, 0.006, 0.004], freq_hz: 9.0, delay_s: delays },
                    Start::Equilibrium,
                ),
                (WheelInput::Sampled { z }, Start::Equilibrium),
            ];
            for (input, start) in &inputs {
                let a = simulate(&v, input, 1e-3, 3000, *start).unwrap();
                let b = simulate_full(&v, input, 1e-3, 3000, *start).unwrap();
                assert!(a.is_flexible() && a.qb.len() == 3001);
                assert_close(&a, &b, 1e-9, &format!("case {case} {input:?}"));
            }
        }
    }

    #[test]
    fn flexible_kernel_variants_are_bit_identical_and_rigid_columns_are_unchanged() {
        // `response::simd`: the three compiled variants use the same operations in the same
        // order, so they give the same bits (also on the flexible block path); a rigid history
        // keeps exactly its 15 columns.
        use crate::response::simd::{with_kernel, Kernel};
        let v = flex(&thalys(), 25.5, 10.0, 0.02);
        let delays = v.wheelset_lags().map(|d| d / 83.3);
        let inputs = [
            (WheelInput::seed(SeedSignal::Sine), Start::Rest),
            (WheelInput::seed(SeedSignal::Random { seed: 5 }), Start::Rest),
            (WheelInput::Sine { amplitude_m: [0.003; 4], freq_hz: 10.0, delay_s: delays }, Start::Equilibrium),
        ];
        for (input, start) in &inputs {
            let runs = Kernel::VARIANTS.map(|k| with_kernel(k, || simulate(&v, input, 1e-3, 4000, *start).unwrap()).1);
            for r in &runs[1..] {
                let all = |h: &History| {
                    h.columns()
                        .iter()
                        .chain(&h.extra_columns())
                        .flat_map(|c| c.iter().map(|x| x.to_bits()))
                        .collect::<Vec<_>>()
                };
                assert_eq!(all(r), all(&runs[0]), "{input:?}");
            }
            let mut reused = simulate(&thalys(), input, 1e-3, 10, *start).unwrap();
            simulate_into(&v, input, 1e-3, 4000, *start, &mut reused).unwrap();
            assert_eq!(reused, runs[0]);
        }
        let rigid = simulate(&thalys(), &WheelInput::seed(SeedSignal::Sine), 1e-3, 100, Start::Rest).unwrap();
        assert!(!rigid.is_flexible() && rigid.extra_columns().is_empty() && rigid.qb.is_empty());
        let mut csv = Vec::new();
        rigid.write_csv(&mut csv).unwrap();
        let header = String::from_utf8(csv).unwrap().lines().next().unwrap().to_string();
        assert_eq!(header.split(',').count(), 16);
        let fl = simulate(&v, &WheelInput::seed(SeedSignal::Sine), 1e-3, 100, Start::Rest).unwrap();
        let mut csv = Vec::new();
        fl.write_csv(&mut csv).unwrap();
        let text = String::from_utf8(csv).unwrap();
        let header = text.lines().next().unwrap();
        assert!(header.ends_with(",acc_front_end_m_s2,acc_rear_end_m_s2,qb_m"), "{header}");
        assert!(text.lines().skip(1).all(|l| l.split(',').count() == 19));
    }

    #[test]
    fn flexible_step_on_all_wheelsets_settles_at_h_without_bending() {
        // Closed form: a uniform lift h of the four wheelsets has the static solution
        // q = (h, 0, h, 0, h, 0, 0) (the secondary deflections vanish, so the body does not bend:
        // SPEC §9 matrices); after 60 s every transient has decayed (slowest decay < 1 s).
        for f_b in [6.0, 10.0, 16.0] {
            let v = flex(&thalys(), 25.5, f_b, 0.02);
            let all = WheelInput::Seed { signal: SeedSignal::Step, wheelsets: [true; 4] };
            let h = simulate(&v, &all, 1e-3, 60_000, Start::Rest).unwrap();
            let h_full = simulate_full(&v, &all, 1e-3, 60_000, Start::Rest).unwrap();
            for r in [&h, &h_full] {
                assert!((r.zc.last().unwrap() - 0.01).abs() < 1e-6 * 0.01, "f_b {f_b}");
                assert!(r.thc.last().unwrap().abs() < 1e-9);
                assert!(r.qb.last().unwrap().abs() < 1e-9 * 0.01, "f_b {f_b}: q_b {}", r.qb.last().unwrap());
                assert!(r.secondary_stroke[0].last().unwrap().abs() < 1e-9 * 0.01);
                // The body is bent during the transient (the mode is excited through φ_c).
                assert!(r.qb.iter().fold(0.0f64, |m, x| m.max(x.abs())) > 1e-6);
            }
        }
    }

    #[test]
    fn flexible_equilibrium_start_has_no_body_acceleration() {
        // SPEC §2.3: track runs start in static equilibrium q = K⁻¹K_w z_w(0); the body
        // coordinates carry no C_w term (M⁻¹C_w is zero in the z_c, θ_c, q_b rows), so the body
        // accelerations at t = 0 vanish (closed form), at every point including the ends.
        // The inputs are uneven (pitch and bogie pitch loaded) and then ramp.
        let v = flex(&thalys(), 25.5, 10.0, 0.02);
        let z: [Vec<f64>; 4] =
            [0.011, -0.004, 0.007, 0.002].map(|z0| (0..=200).map(|k| z0 + 1e-5 * k as f64).collect());
        for full in [false, true] {
            let input = WheelInput::Sampled { z: z.clone() };
            let h = if full {
                simulate_full(&v, &input, 1e-3, 200, Start::Equilibrium)
            } else {
                simulate(&v, &input, 1e-3, 200, Start::Equilibrium)
            }
            .unwrap();
            for c in h.acc.iter().chain(&h.acc_ends) {
                assert!(c[0].abs() < 1e-9, "full={full}: {}", c[0]);
            }
            // Static equilibrium does not bend the body either: the body's vertical balance
            // makes the two pivot forces cancel, so the modal force φ_c (F_1 + F_2) is zero.
            assert!(h.qb[0].abs() < 1e-12, "full={full}: q_b(0) = {}", h.qb[0]);
            assert!(h.qb.iter().any(|x| x.abs() > 1e-9), "the ramp excites the mode");
        }
    }
}
