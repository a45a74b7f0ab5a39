//! Time-domain response of the 6-DOF model (SPEC §2.3): exact discretisation of the state
//! `x = [q; q̇ − M⁻¹C_w z_w]`, which obeys `ẋ = A x + B̃ z_w` with
//! `B̃ = [M⁻¹C_w; M⁻¹(K_w − C M⁻¹C_w)]`, needs no input derivative and stays continuous when an
//! input jumps (the damper impulse `q̇(t⁺) = q̇(t⁻) + M⁻¹C_w Δz_w` is then exact).
//!
//! Discretisation with the matrix exponential of an augmented matrix, computed once per run:
//! zero-order hold `x_{k+1} = Φ x_k + Γ₀ u_k` for piecewise-constant inputs, first-order hold
//! `x_{k+1} = Φ x_k + (Γ₀ − Γ₁) u_k + Γ₁ u_{k+1}` for piecewise-linear inputs, with
//! `exp([[A h, B h, 0], [0, 0, I], [0, 0, 0]]) = [[Φ, Γ₀, Γ₁], …]`. For symmetric vehicles the
//! four blocks of SPEC §1 (bounce pair, pitch pair, two bogie-pitch scalars) are stepped
//! separately with fixed-size matrices; other vehicles use the full 12-state system. Both
//! paths give the same history to round-off (tested).
//!
//! Outputs (SPEC §1): body bounce and pitch, body acceleration at the centre, front (x = +l_c)
//! and rear (x = −l_c), secondary and primary strokes (positive in compression) and primary
//! element forces `k_1z d + c_1z ḋ` (the suspension part of the dynamic wheel load; ż_w analytic
//! for sines, central differences for sampled profiles, 0 for held inputs). Samples are taken at
//! `t_k = k·dt`, k = 0 … n; at t_0 the inputs already hold their t ≥ 0 values.

use crate::error::{Error, Result};
use crate::excitation::inputs::{Hold, InputStream, WheelInput};
use crate::model::{Block1, Block2, Suspension, Vehicle};
use nalgebra::{DMatrix, SMatrix, SVector};

/// How the vehicle starts.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Start {
    /// At rest with all inputs 0 at t = 0⁻ (the seed experiment): `q = q̇ = 0`.
    Rest,
    /// In static equilibrium on the initial elevations: `q = K⁻¹K_w z_w(0)`, `q̇ = 0` (track runs).
    Equilibrium,
}

/// Largest eigenvalue modulus `max_i |λ_i|` of the first-order system [rad/s] and the
/// slowest decay time `1 / min_i(−Re λ_i)` [s], from the modal analysis of SPEC §1
/// ([`crate::model::modal::modes`]).
fn eigen_limits(vehicle: &Vehicle) -> (f64, f64) {
    let m = crate::model::modal::modes(vehicle);
    (m.eigenvalues_max_abs(), -1.0 / m.max_real_part())
}

/// Largest allowed time step [s] (SPEC §2.3): `1 / (20 · max|λ| / 2π)`, and for track inputs at
/// most `λ_min / (10 v)` (`track = Some((lambda_min_m, speed_m_s))`).
pub fn dt_max(vehicle: &Vehicle, track: Option<(f64, f64)>) -> f64 {
    let (max_abs, _) = eigen_limits(vehicle);
    let modal = 2.0 * std::f64::consts::PI / (20.0 * max_abs);
    match track {
        Some((lambda_min, v)) => modal.min(lambda_min / (10.0 * v)),
        None => modal,
    }
}

/// Checks `dt` against (0, dt_max]; the error gives dt_max.
pub fn check_dt(vehicle: &Vehicle, dt: f64, track: Option<(f64, f64)>) -> Result<()> {
    let limit = dt_max(vehicle, track);
    if !(dt.is_finite() && dt > 0.0) {
        return Err(Error::invalid("dt", dt, format!("a time step > 0 s and at most dt_max = {limit:.6e} s")));
    }
    if dt > limit * (1.0 + 1e-12) {
        let why = match track {
            Some(_) => "1/(20 · largest modal frequency), and λ_min/(10 v) for track inputs",
            None => "1/(20 · largest modal frequency)",
        };
        return Err(Error::invalid("dt", dt, format!("at most dt_max = {limit:.6e} s ({why}, SPEC §2.3)")));
    }
    Ok(())
}

/// Number of steps `n = duration/dt`; an error unless `duration > 0` and it is an integer
/// multiple of `dt` (relative mismatch ≤ 1e-9).
pub fn step_count(duration: f64, dt: f64) -> Result<usize> {
    if !(duration.is_finite() && duration > 0.0) {
        return Err(Error::invalid("duration", duration, "a finite duration > 0 s"));
    }
    if !(dt.is_finite() && dt > 0.0) {
        return Err(Error::invalid("dt", dt, "a time step > 0 s"));
    }
    let n = (duration / dt).round();
    if n < 1.0 || (n * dt - duration).abs() > 1e-9 * duration {
        return Err(Error::invalid("duration", duration, format!("a whole multiple of dt = {dt} s")));
    }
    Ok(n as usize)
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
}

/// Discrete system `x_{k+1} = Φ x_k + G₀ u_k + G₁ u_{k+1}`.
#[derive(Debug, Clone, Copy)]
struct Disc<const N: usize, const M: usize> {
    phi: SMatrix<f64, N, N>,
    g0: SMatrix<f64, N, M>,
    g1: SMatrix<f64, N, M>,
}

fn discretise<const N: usize, const M: usize>(
    a: &SMatrix<f64, N, N>,
    b: &SMatrix<f64, N, M>,
    h: f64,
    hold: Hold,
) -> Disc<N, M> {
    let size = match hold {
        Hold::Zero => N + M,
        Hold::FirstOrder => N + 2 * M,
    };
    let mut aug = DMatrix::<f64>::zeros(size, size);
    for i in 0..N {
        for j in 0..N {
            aug[(i, j)] = a[(i, j)] * h;
        }
        for j in 0..M {
            aug[(i, N + j)] = b[(i, j)] * h;
        }
    }
    if hold == Hold::FirstOrder {
        for j in 0..M {
            aug[(N + j, N + M + j)] = 1.0;
        }
    }
    let e = aug.exp();
    let mut phi = SMatrix::<f64, N, N>::zeros();
    let mut gam0 = SMatrix::<f64, N, M>::zeros();
    let mut gam1 = SMatrix::<f64, N, M>::zeros();
    for i in 0..N {
        for j in 0..N {
            phi[(i, j)] = e[(i, j)];
        }
        for j in 0..M {
            gam0[(i, j)] = e[(i, N + j)];
            if hold == Hold::FirstOrder {
                gam1[(i, j)] = e[(i, N + M + j)];
            }
        }
    }
    Disc { phi, g0: gam0 - gam1, g1: gam1 }
}

/// Continuous no-derivative form of a 2-DOF block: state `[q1, q2, v1, v2]`,
/// `v = q̇ − M⁻¹C_w u`, C_w = (0, c_in).
fn block2_system(b: &Block2) -> (SMatrix<f64, 4, 4>, SMatrix<f64, 4, 1>) {
    let [m1, m2] = b.m;
    let (k11, k12, k22) = (b.k[0], b.k[1], b.k[2]);
    let (c11, c12, c22) = (b.c[0], b.c[1], b.c[2]);
    let mut a = SMatrix::<f64, 4, 4>::zeros();
    a[(0, 2)] = 1.0;
    a[(1, 3)] = 1.0;
    a[(2, 0)] = -k11 / m1;
    a[(2, 1)] = -k12 / m1;
    a[(3, 0)] = -k12 / m2;
    a[(3, 1)] = -k22 / m2;
    a[(2, 2)] = -c11 / m1;
    a[(2, 3)] = -c12 / m1;
    a[(3, 2)] = -c12 / m2;
    a[(3, 3)] = -c22 / m2;
    let mcw = [0.0, b.c_in / m2];
    let mut bb = SMatrix::<f64, 4, 1>::zeros();
    bb[0] = mcw[0];
    bb[1] = mcw[1];
    // M⁻¹(K_w − C M⁻¹C_w), K_w = (0, k_in)
    bb[2] = (0.0 - (c11 * mcw[0] + c12 * mcw[1])) / m1;
    bb[3] = (b.k_in - (c12 * mcw[0] + c22 * mcw[1])) / m2;
    (a, bb)
}

fn block1_system(b: &Block1) -> (SMatrix<f64, 2, 2>, SMatrix<f64, 2, 1>) {
    let mut a = SMatrix::<f64, 2, 2>::zeros();
    a[(0, 1)] = 1.0;
    a[(1, 0)] = -b.k / b.m;
    a[(1, 1)] = -b.c / b.m;
    let mcw = b.c_in / b.m;
    let bb = SMatrix::<f64, 2, 1>::new(mcw, (b.k_in - b.c * mcw) / b.m);
    (a, bb)
}

/// Full 12-state no-derivative form `(A, B̃, M⁻¹C_w)`.
fn full_system(vehicle: &Vehicle) -> (SMatrix<f64, 12, 12>, SMatrix<f64, 12, 4>, SMatrix<f64, 6, 4>) {
    let m = vehicle.mass_matrix();
    let m_inv = m.try_inverse().expect("positive diagonal mass matrix");
    let (k, c, kw, cw) = vehicle.mck();
    let (a, _, _) = vehicle.state_space();
    let mcw = m_inv * cw;
    let mut b = SMatrix::<f64, 12, 4>::zeros();
    b.fixed_view_mut::<6, 4>(0, 0).copy_from(&mcw);
    b.fixed_view_mut::<6, 4>(6, 0).copy_from(&(m_inv * (kw - c * mcw)));
    let _ = k;
    (a, b, mcw)
}

/// Initial state `(q, v = q̇ − M⁻¹C_w z_w)` in physical coordinates.
fn initial_state(vehicle: &Vehicle, start: Start, zw0: [f64; 4]) -> ([f64; 6], [f64; 6]) {
    match start {
        Start::Rest => ([0.0; 6], [0.0; 6]),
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

enum Path {
    Blocks(Box<BlockPath>),
    Full {
        d: Box<Disc<12, 4>>,
        a: Box<SMatrix<f64, 12, 12>>,
        b: Box<SMatrix<f64, 12, 4>>,
        mcw: Box<SMatrix<f64, 6, 4>>,
    },
}

/// Block inputs from wheelset inputs: (w̄, w_d, z1 − z2, z3 − z4).
#[inline]
fn block_inputs(z: &[f64; 4]) -> (f64, f64, f64, f64) {
    (0.25 * (z[0] + z[1] + z[2] + z[3]), 0.25 * (z[0] + z[1] - z[2] - z[3]), z[0] - z[1], z[2] - z[3])
}

/// Runs the model on `input` for `n` steps of `dt` [s] from `start` and calls `sink(k, &s)`
/// for every sample k = 0 … n. `force_full` uses the 12-state path even for symmetric vehicles
/// (for tests and comparisons). Checks `dt` against dt_max (without the track limit: callers
/// with track inputs check that first with [`check_dt`]).
pub fn simulate_with(
    vehicle: &Vehicle,
    input: &WheelInput,
    dt: f64,
    n: usize,
    start: Start,
    force_full: bool,
    mut sink: impl FnMut(usize, &Sample),
) -> Result<()> {
    check_dt(vehicle, dt, None)?;
    let hold = input.hold();
    let mut stream = InputStream::new(input, dt, n)?;
    let blocks = if force_full { None } else { vehicle.blocks() };
    let path = match blocks {
        Some(bl) => {
            let (a_b, b_b) = block2_system(&bl.bounce);
            let (a_p, b_p) = block2_system(&bl.pitch);
            let (a_t, b_t) = block1_system(&bl.bogie_pitch);
            Path::Blocks(Box::new(BlockPath {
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
            }))
        }
        None => {
            let (a, b, mcw) = full_system(vehicle);
            Path::Full { d: Box::new(discretise(&a, &b, dt, hold)), a: Box::new(a), b: Box::new(b), mcw: Box::new(mcw) }
        }
    };
    let (mut z, mut zd) = stream.at(0);
    let (q0, v0) = initial_state(vehicle, start, z);
    match path {
        Path::Blocks(bp) => {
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
        }
        Path::Full { d, a, b, mcw } => {
            let mut x = SVector::<f64, 12>::zeros();
            for i in 0..6 {
                x[i] = q0[i];
                x[6 + i] = v0[i];
            }
            let mut u = nalgebra::Vector4::from(z);
            let emit = |x: &SVector<f64, 12>, u: &nalgebra::Vector4<f64>, zd: [f64; 4]| {
                let qd = x.fixed_rows::<6>(6) + *mcw * u;
                let acc0 = a.row(6) * x + b.row(6) * u;
                let acc1 = a.row(7) * x + b.row(7) * u;
                Sample {
                    q: [x[0], x[1], x[2], x[3], x[4], x[5]],
                    qd: qd.into(),
                    zc_dd: acc0[0],
                    thc_dd: acc1[0],
                    zw: (*u).into(),
                    zw_d: zd,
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
    }
    Ok(())
}

/// Names and units of the [`History`] columns, in order (for CSV headers and plots).
pub const HISTORY_COLUMNS: [&str; 15] = [
    "zc_m",
    "thc_rad",
    "acc_centre_m_s2",
    "acc_front_m_s2",
    "acc_rear_m_s2",
    "secondary_stroke_front_m",
    "secondary_stroke_rear_m",
    "primary_stroke_1_m",
    "primary_stroke_2_m",
    "primary_stroke_3_m",
    "primary_stroke_4_m",
    "primary_force_1_n",
    "primary_force_2_n",
    "primary_force_3_n",
    "primary_force_4_n",
];

/// A recorded time history, sampled at `t_k = t0 + k·dt`.
#[derive(Debug, Clone, PartialEq)]
pub struct History {
    /// Time step [s].
    pub dt: f64,
    /// Time of sample 0 [s] (negative when a run-in precedes the evaluation window).
    pub t0: f64,
    /// First sample of the evaluation window (samples before it are run-in).
    pub eval_start: usize,
    /// Half bogie spacing l_c [m] (front and rear points at ±l_c).
    pub l_c: f64,
    /// Static wheel load Q₀ [N] of the vehicle (SPEC §3.4).
    pub static_wheel_load: f64,
    /// Body bounce z_c [m].
    pub zc: Vec<f64>,
    /// Body pitch θ_c [rad].
    pub thc: Vec<f64>,
    /// Body vertical acceleration at the centre, front (+l_c) and rear (−l_c) [m/s²].
    pub acc: [Vec<f64>; 3],
    /// Secondary strokes front, rear [m] (positive in compression).
    pub secondary_stroke: [Vec<f64>; 2],
    /// Primary strokes of wheelsets 1–4 [m] (positive in compression).
    pub primary_stroke: [Vec<f64>; 4],
    /// Primary element forces `k_1z d + c_1z ḋ` of wheelsets 1–4 [N] (dynamic wheel load,
    /// suspension part only).
    pub primary_force: [Vec<f64>; 4],
}

impl History {
    /// An empty history of `vehicle` at step `dt` [s] with room for `cap` samples per column.
    fn with_capacity(vehicle: &Vehicle, dt: f64, cap: usize) -> History {
        let col = || Vec::with_capacity(cap);
        History {
            dt,
            t0: 0.0,
            eval_start: 0,
            l_c: vehicle.l_c,
            static_wheel_load: vehicle.static_wheel_load(),
            zc: col(),
            thc: col(),
            acc: [col(), col(), col()],
            secondary_stroke: [col(), col()],
            primary_stroke: [col(), col(), col(), col()],
            primary_force: [col(), col(), col(), col()],
        }
    }

    /// Number of samples.
    pub fn len(&self) -> usize {
        self.zc.len()
    }

    /// True when no sample was recorded.
    pub fn is_empty(&self) -> bool {
        self.zc.is_empty()
    }

    /// Time of sample `k` [s].
    pub fn t(&self, k: usize) -> f64 {
        self.t0 + k as f64 * self.dt
    }

    /// The columns in the order of [`HISTORY_COLUMNS`].
    pub fn columns(&self) -> [&[f64]; 15] {
        [
            &self.zc,
            &self.thc,
            &self.acc[0],
            &self.acc[1],
            &self.acc[2],
            &self.secondary_stroke[0],
            &self.secondary_stroke[1],
            &self.primary_stroke[0],
            &self.primary_stroke[1],
            &self.primary_stroke[2],
            &self.primary_stroke[3],
            &self.primary_force[0],
            &self.primary_force[1],
            &self.primary_force[2],
            &self.primary_force[3],
        ]
    }

    fn columns_mut(&mut self) -> [&mut Vec<f64>; 15] {
        let [a0, a1, a2] = &mut self.acc;
        let [s0, s1] = &mut self.secondary_stroke;
        let [p0, p1, p2, p3] = &mut self.primary_stroke;
        let [f0, f1, f2, f3] = &mut self.primary_force;
        [&mut self.zc, &mut self.thc, a0, a1, a2, s0, s1, p0, p1, p2, p3, f0, f1, f2, f3]
    }

    /// Writes the evaluation window as CSV (header `t_s,` + [`HISTORY_COLUMNS`]; `t` from the
    /// start of the window), every value with 17 significant digits' round-trip format.
    pub fn write_csv(&self, mut w: impl std::io::Write) -> std::io::Result<()> {
        write!(w, "t_s")?;
        for c in HISTORY_COLUMNS {
            write!(w, ",{c}")?;
        }
        writeln!(w)?;
        let cols = self.columns();
        let mut line = String::with_capacity(400);
        for k in self.eval_start..self.len() {
            use std::fmt::Write as _;
            line.clear();
            let _ = write!(line, "{}", (k - self.eval_start) as f64 * self.dt);
            for c in &cols {
                let _ = write!(line, ",{:e}", c[k]);
            }
            line.push('\n');
            w.write_all(line.as_bytes())?;
        }
        Ok(())
    }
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
    for c in fresh.columns_mut() {
        c.clear();
        c.reserve(n + 1);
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
    if !full {
        if let Some(bl) = vehicle.blocks() {
            check_dt(vehicle, dt, None)?;
            let stream = InputStream::new(input, dt, n)?;
            let kernel = BlockKernel::new(vehicle, &bl, dt, input.hold());
            stream.visit(BlockRun { kernel: &kernel, vehicle, start, n, h: &mut h });
            return Ok(h);
        }
    }
    record_samples(vehicle, input, dt, n, start, full, h)
}

/// Records a history from the [`Sample`]s of [`simulate_with`] (the general path, and the
/// reference the fast block recorder is tested against).
fn record_samples(
    vehicle: &Vehicle,
    input: &WheelInput,
    dt: f64,
    n: usize,
    start: Start,
    full: bool,
    mut h: History,
) -> Result<History> {
    let e = vehicle.elements();
    let (lc, lb) = (vehicle.l_c, vehicle.l_b);
    simulate_with(vehicle, input, dt, n, start, full, |_, s| {
        let q = &s.q;
        let qd = &s.qd;
        h.zc.push(q[0]);
        h.thc.push(q[1]);
        h.acc[0].push(s.zc_dd);
        h.acc[1].push(s.zc_dd + lc * s.thc_dd);
        h.acc[2].push(s.zc_dd - lc * s.thc_dd);
        h.secondary_stroke[0].push(q[2] - q[0] - lc * q[1]);
        h.secondary_stroke[1].push(q[4] - q[0] + lc * q[1]);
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
            h.primary_force[j].push(e.k1[j] * d[j] + e.c1[j] * dd[j]);
        }
    })?;
    Ok(h)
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
        let e = vehicle.elements();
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

/// The visitor that runs a [`BlockKernel`] on one concrete input source.
struct BlockRun<'a> {
    kernel: &'a BlockKernel,
    vehicle: &'a Vehicle,
    start: Start,
    n: usize,
    h: &'a mut History,
}

impl crate::excitation::inputs::SampleVisitor for BlockRun<'_> {
    type Out = ();
    fn visit<S: crate::excitation::inputs::SampleSource>(self, source: S) {
        #[cfg(target_arch = "x86_64")]
        {
            if std::arch::is_x86_feature_detected!("avx512f") {
                // SAFETY: the CPU supports the features the function is compiled for.
                return unsafe { block_run_avx512(self, source) };
            }
            if std::arch::is_x86_feature_detected!("avx2") {
                // SAFETY: as above.
                return unsafe { block_run_avx2(self, source) };
            }
        }
        block_run(self, source)
    }
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f")]
unsafe fn block_run_avx512<S: crate::excitation::inputs::SampleSource>(r: BlockRun<'_>, source: S) {
    block_run(r, source)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn block_run_avx2<S: crate::excitation::inputs::SampleSource>(r: BlockRun<'_>, source: S) {
    block_run(r, source)
}

#[inline(always)]
fn block_run<S: crate::excitation::inputs::SampleSource>(r: BlockRun<'_>, mut source: S) {
    let BlockRun { kernel: kn, vehicle, start, n, h } = r;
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

// ---------------------------------------------------------------------------------------------
// The time-domain objective (issue 5): a scenario prepared once, evaluated for many designs.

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
    indexer: crate::comfort::time_domain::TimeIndexer,
}

impl TimeScenario {
    /// Prepares `input` on `vehicle` (geometry and baseline design) for `duration` [s] at
    /// `dt` [s] with generator `seed`. Errors for bad input: duration ≤ 0 or not a multiple of
    /// dt, dt ≤ 0 or above the baseline's dt_max, dt not dividing 0.1 s (random), a bad band
    /// or bin count (track).
    pub fn prepare(vehicle: &Vehicle, input: TimeInput, duration: f64, dt: f64, seed: u64) -> Result<TimeScenario> {
        let vehicle = vehicle.clone().validated()?;
        let n_eval = step_count(duration, dt)?;
        let indexer = crate::comfort::time_domain::TimeIndexer::new(dt)?;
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
    if !design.to_array().iter().all(|x| x.is_finite() && *x > 0.0) {
        return TimeEvaluation::nan(TimeStatus::InvalidDesign);
    }
    let v = ts.vehicle.with_suspension(*design);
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::Train;
    use crate::excitation::inputs::SeedSignal;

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
                simulate_with(&v, &input, dt, n, Start::Rest, full, |kk, smp| {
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
                })
                .unwrap();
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
        // Sample-based recorder on the block path of `simulate_with`.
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
                let slow = record_samples(v, input, 1e-3, n, *start, false, h).unwrap();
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

    #[test]
    fn eigen_limits_from_the_modal_analysis_equal_the_full_state_space() {
        // dt_max and the run-in come from `modal::modes` (block eigenvalues); the 12-state
        // first-order matrix has the same spectrum (SPEC §1 structure).
        for key in ["thalys", "ice3", "crh2"] {
            let v = Train::builtin(key).unwrap().vehicle;
            let (a, _, _) = v.state_space();
            let ev = a.complex_eigenvalues();
            let max_abs = ev.iter().map(|l| l.norm()).fold(0.0, f64::max);
            let min_decay = ev.iter().map(|l| -l.re).fold(f64::INFINITY, f64::min);
            let (m, decay) = eigen_limits(&v);
            assert!((m / max_abs - 1.0).abs() < 1e-12, "{key}: {m} vs {max_abs}");
            assert!((decay * min_decay - 1.0).abs() < 1e-12, "{key}: {decay} vs {}", 1.0 / min_decay);
        }
    }

    #[test]
    fn bad_steps_are_refused_with_dt_max() {
        let v = thalys();
        let lim = dt_max(&v, None);
        let msg = check_dt(&v, 2.0 * lim, None).unwrap_err().to_string();
        assert!(msg.contains(&format!("{lim:.6e}")), "{msg}");
        assert!(check_dt(&v, 0.0, None).is_err());
        assert!(check_dt(&v, -1e-3, None).is_err());
        assert!(step_count(0.0, 1e-3).is_err());
        assert!(step_count(1.0005, 1e-3).is_err());
        assert_eq!(step_count(20.0, 1e-3).unwrap(), 20_000);
    }
}
