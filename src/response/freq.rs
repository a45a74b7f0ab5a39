//! Frequency-domain response of the 6-DOF model and of the 7-DOF flexible-body model (SPEC §1,
//! §2.1, §9) to harmonic wheelset inputs.
//!
//! Two paths compute the same thing:
//! * [`harmonic_response`]: the general M-C-K path, a 6×6 (rigid) or 7×7 (flexible body,
//!   `mck7`) complex solve of `(K − ω²M + jωC) q = (K_w + jωC_w) z_w`, valid for any vehicle
//!   (also asymmetric ones);
//! * [`structured_harmonic`] and the node kernels [`accumulate`] (rigid) and
//!   [`accumulate_flex`] (flexible body; which `evaluate` runs over its prepared
//!   [`NodeChunk`]s): the block structure (bounce pair or bounce triple, pitch pair,
//!   bogie-pitch scalars) solved in closed form, for symmetric vehicles. Tests hold the two
//!   together to round-off.
//!
//! Inputs are complex amplitudes: `z_wj(t) = Re(Z_j e^{jωt})`. For a track seen at speed v,
//! `Z_j = e^{−jω τ_j}` with `τ_j = d_j / v` (SPEC §2.1).

use crate::model::elements::{inverse, maxwell_equivalent};
use crate::model::{dof, Block1, Block2, Block3, Blocks, Coef, FlexBlocks, PerNode, Vehicle};
use crate::response::simd::{selected_kernel, Kernel};
use nalgebra::{Complex, SMatrix, SVector};
use num_complex::Complex64;

/// Complex amplitudes of every output for one harmonic input set.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Harmonic {
    /// Generalised coordinates `q` [m, rad] of the rigid part.
    pub q: [Complex64; 6],
    /// Bending coordinate q_b [m] of a flexible body (0 for a rigid one).
    pub q_b: Complex64,
    /// Body vertical acceleration at centre, front (x = +l_c), rear (x = −l_c) [m/s²]
    /// (SPEC §9: `a(x) = z̈_c + x θ̈_c + φ(x/L) q̈_b`).
    pub accel: [Complex64; 3],
    /// Body vertical acceleration at the ends x = +L/2, −L/2 of a flexible body (0 for a rigid
    /// one) [m/s²].
    pub accel_ends: [Complex64; 2],
    /// Secondary deflections front, rear (positive in compression) [m].
    pub secondary_stroke: [Complex64; 2],
    /// Primary deflections, wheelsets 1–4 [m].
    pub primary_stroke: [Complex64; 4],
    /// Dynamic wheel load per wheelset: primary force `k d + c ḋ`, plus `m_w z̈_wj` when the
    /// vehicle has a wheelset mass [N].
    pub primary_force: [Complex64; 4],
}

/// Delay phasors `e^{−jωτ_j}` of the four wheelsets at speed `speed` [m/s] (SPEC §2.1).
pub fn delay_phasors(vehicle: &Vehicle, f_hz: f64, speed: f64) -> [Complex64; 4] {
    let omega = 2.0 * std::f64::consts::PI * f_hz;
    vehicle.wheelset_lags().map(|d| Complex64::from_polar(1.0, -omega * d / speed))
}

/// Every output at `f_hz` for a track seen at `speed` [m/s] (wheelbase delays included): the
/// structured path when the vehicle allows it, the general path otherwise.
pub fn track_harmonic(vehicle: &Vehicle, f_hz: f64, speed: f64) -> Harmonic {
    let inputs = delay_phasors(vehicle, f_hz, speed);
    structured_harmonic(vehicle, f_hz, inputs).unwrap_or_else(|| harmonic_response(vehicle, f_hz, inputs))
}

/// `n` frequencies log-spaced from `f0` to `f1` inclusive [Hz] (for tables and plots).
pub fn log_frequencies(f0: f64, f1: f64, n: usize) -> impl Iterator<Item = f64> {
    (0..n).map(move |i| f0 * (f1 / f0).powf(i as f64 / (n.max(2) - 1) as f64))
}

/// Body acceleration at longitudinal position `x` [m] from a harmonic solution [m/s²] of a
/// rigid body (the bending term is not included: use [`accel_at_on`] for a flexible one).
pub fn accel_at(h: &Harmonic, f_hz: f64, x: f64) -> Complex64 {
    let omega = 2.0 * std::f64::consts::PI * f_hz;
    -(h.q[dof::ZC] + h.q[dof::THC] * x) * (omega * omega)
}

/// Body acceleration at `x` [m] of `vehicle` (SPEC §9: `a(x) = z̈_c + x θ̈_c + φ(x/L) q̈_b`;
/// the bending term is 0 for a rigid body) [m/s²].
pub fn accel_at_on(vehicle: &Vehicle, h: &Harmonic, f_hz: f64, x: f64) -> Complex64 {
    let omega = 2.0 * std::f64::consts::PI * f_hz;
    -(h.q[dof::ZC] + h.q[dof::THC] * x + h.q_b * vehicle.bending_phi(x)) * (omega * omega)
}

fn outputs_from_q(vehicle: &Vehicle, omega: f64, q: [Complex64; 6], inputs: [Complex64; 4]) -> Harmonic {
    let w2 = omega * omega;
    let lc = vehicle.l_c;
    let accel = [-q[dof::ZC] * w2, -(q[dof::ZC] + q[dof::THC] * lc) * w2, -(q[dof::ZC] - q[dof::THC] * lc) * w2];
    let dot = |g: &SVector<f64, 6>| (0..6).map(|i| q[i] * g[i]).sum::<Complex64>();
    let sg = vehicle.secondary_gradients();
    let secondary_stroke = [dot(&sg[0]), dot(&sg[1])];
    let pg = vehicle.primary_gradients();
    let e = vehicle.element_values_at(omega);
    let mut primary_stroke = [Complex64::new(0.0, 0.0); 4];
    let mut primary_force = [Complex64::new(0.0, 0.0); 4];
    for j in 0..4 {
        let d = inputs[j] + dot(&pg[j]);
        primary_stroke[j] = d;
        primary_force[j] = d * Complex64::new(e.k1[j], omega * e.c1[j]) - inputs[j] * (w2 * vehicle.m_w.unwrap_or(0.0));
    }
    let zero = Complex64::new(0.0, 0.0);
    Harmonic { q, q_b: zero, accel, secondary_stroke, primary_stroke, primary_force, accel_ends: [zero; 2] }
}

/// The outputs of a flexible-body solution `q` (7 coordinates, q_b last; SPEC §9).
fn outputs_from_q7(vehicle: &Vehicle, omega: f64, q7: &[Complex64; 7], inputs: [Complex64; 4]) -> Harmonic {
    let mut q = [Complex64::new(0.0, 0.0); 6];
    q.copy_from_slice(&q7[..6]);
    let mut h = outputs_from_q(vehicle, omega, q, inputs);
    let w2 = omega * omega;
    let qb = q7[dof::QB];
    let at = |x: f64| -(q[dof::ZC] + q[dof::THC] * x + qb * vehicle.bending_phi(x)) * w2;
    let (lc, half) = (vehicle.l_c, vehicle.flex.map_or(0.0, |f| 0.5 * f.length_m));
    h.q_b = qb;
    h.accel = [at(0.0), at(lc), at(-lc)];
    h.accel_ends = [at(half), at(-half)];
    if let Some(sg) = vehicle.secondary_gradients7() {
        let dot = |g: &nalgebra::SVector<f64, 7>| (0..7).map(|i| q7[i] * g[i]).sum::<Complex64>();
        h.secondary_stroke = [dot(&sg[0]), dot(&sg[1])];
    }
    h
}

/// The general 7-DOF path of a flexible body (SPEC §9): `(K − ω²M + jωC) q = (K_w + jωC_w) z_w`
/// with the matrices of [`Vehicle::mck7`], any vehicle (also asymmetric, with element factors).
fn harmonic_response7(vehicle: &Vehicle, omega: f64, inputs: [Complex64; 4]) -> Option<Harmonic> {
    let (m, k, c, kw, cw) = vehicle.mck7_of(&vehicle.element_values_at(omega))?;
    let a: SMatrix<Complex<f64>, 7, 7> =
        SMatrix::from_fn(|i, j| Complex::new(k[(i, j)] - omega * omega * m[(i, j)], omega * c[(i, j)]));
    let z = SVector::<Complex<f64>, 4>::from_fn(|j, _| inputs[j]);
    let bw: SMatrix<Complex<f64>, 7, 4> = SMatrix::from_fn(|i, j| Complex::new(kw[(i, j)], omega * cw[(i, j)]));
    let rhs = bw * z;
    let sol = a.lu().solve(&rhs).unwrap_or_else(|| SVector::from_element(Complex::new(f64::NAN, f64::NAN)));
    let q7: [Complex64; 7] = std::array::from_fn(|i| sol[i]);
    Some(outputs_from_q7(vehicle, omega, &q7, inputs))
}

/// The general M-C-K path: solves `(K − ω²M + jωC) q = (K_w + jωC_w) z_w` for any vehicle, on
/// the 7-DOF matrices for a flexible body (SPEC §9), with each element's `k + jωc` its complex
/// stiffness `z_e(ω)` when SPEC §10's elements are present (`D(ω) q = R(ω) z_w`).
pub fn harmonic_response(vehicle: &Vehicle, f_hz: f64, inputs: [Complex64; 4]) -> Harmonic {
    let omega = 2.0 * std::f64::consts::PI * f_hz;
    if vehicle.flex.is_some() {
        if let Some(h) = harmonic_response7(vehicle, omega, inputs) {
            return h;
        }
    }
    let (k, c, kw, cw) = vehicle.mck_of(&vehicle.element_values_at(omega));
    let m = vehicle.mass_matrix();
    let a: SMatrix<Complex<f64>, 6, 6> =
        SMatrix::from_fn(|i, j| Complex::new(k[(i, j)] - omega * omega * m[(i, j)], omega * c[(i, j)]));
    let z = SVector::<Complex<f64>, 4>::from_fn(|j, _| inputs[j]);
    let bw: SMatrix<Complex<f64>, 6, 4> = SMatrix::from_fn(|i, j| Complex::new(kw[(i, j)], omega * cw[(i, j)]));
    let rhs = bw * z;
    let sol = a.lu().solve(&rhs).unwrap_or_else(|| SVector::from_element(Complex::new(f64::NAN, f64::NAN)));
    let q = [sol[0], sol[1], sol[2], sol[3], sol[4], sol[5]];
    outputs_from_q(vehicle, omega, q, inputs)
}

/// Transfer function of a 2-DOF block: `(x1, x2)` per unit input at `ω`.
fn block2_transfer(b: &crate::model::Block2, omega: f64) -> (Complex64, Complex64) {
    let w2 = omega * omega;
    let a11 = Complex64::new(b.k[0] - w2 * b.m[0], omega * b.c[0]);
    let a12 = Complex64::new(b.k[1], omega * b.c[1]);
    let a22 = Complex64::new(b.k[2] - w2 * b.m[1], omega * b.c[2]);
    let r = Complex64::new(b.k_in, omega * b.c_in);
    let h = r / (a11 * a22 - a12 * a12);
    (-a12 * h, a11 * h)
}

/// The structured path for one frequency (symmetric vehicles only; `None` otherwise).
pub fn structured_harmonic(vehicle: &Vehicle, f_hz: f64, inputs: [Complex64; 4]) -> Option<Harmonic> {
    let omega = 2.0 * std::f64::consts::PI * f_hz;
    if !vehicle.elements.is_ideal() && vehicle.flex.is_none() && vehicle.is_symmetric() {
        // SPEC §10: the elements of a stage are identical, so at one frequency the vehicle is the
        // ideal-element vehicle with the equivalent stage values.
        return structured_harmonic(&vehicle.equivalent_at(omega), f_hz, inputs);
    }
    let blocks = vehicle.blocks()?;
    let wbar = (inputs[0] + inputs[1] + inputs[2] + inputs[3]) * 0.25;
    let wd = (inputs[0] + inputs[1] - inputs[2] - inputs[3]) * 0.25;
    let (hz, hb) = block2_transfer(&blocks.bounce, omega);
    let (ht, hd) = block2_transfer(&blocks.pitch, omega);
    let p = &blocks.bogie_pitch;
    let hp = Complex64::new(p.k_in, omega * p.c_in) / Complex64::new(p.k - omega * omega * p.m, omega * p.c);
    let (zc, zb, thc, delta) = (hz * wbar, hb * wbar, ht * wd, hd * wd);
    let q = [zc, thc, zb + delta, hp * (inputs[0] - inputs[1]), zb - delta, hp * (inputs[2] - inputs[3])];
    Some(outputs_from_q(vehicle, omega, q, inputs))
}

/// Number of frequency nodes processed together by [`accumulate`] (lanes of one chunk).
pub const LANES: usize = 8;

/// Per-node data of a prepared frequency grid, `LANES` nodes at a time (structure of arrays
/// inside a chunk so the kernel vectorises). Padding nodes carry zero weights.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct NodeChunk {
    /// ω [rad/s].
    pub omega: [f64; LANES],
    /// ω² [rad²/s²].
    pub omega2: [f64; LANES],
    /// Mean input phasor w̄ = Σ e^{−jωτ_j}/4 (real, imaginary parts).
    pub wbar: [[f64; LANES]; 2],
    /// Pitch input phasor w_d = (E1 + E2 − E3 − E4)/4.
    pub wd: [[f64; LANES]; 2],
    /// Bogie-pitch inputs E1 − E2 (front) and E3 − E4 (rear), re/im.
    pub u: [[[f64; LANES]; 2]; 2],
    /// The four delay phasors E_j, re/im.
    pub e: [[[f64; LANES]; 2]; 4],
    /// Quadrature weight × G_t(f) for strokes and forces [m²/Hz · Hz].
    pub g_disp: [f64; LANES],
    /// Acceleration weights: quadrature weight × G_t × ω⁴ × |W(f)|² (× band indicator) for the
    /// unweighted, B_v, Wk and Wb integrals.
    pub g_acc: [[f64; LANES]; 4],
}

/// Sums of the one-sided response PSDs over a node set (not yet square-rooted).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Sums {
    /// Acceleration mean squares `[point][weighting]`, points centre/front/rear, weightings
    /// unweighted, B_v, Wk, Wb [(m/s²)²].
    pub acc: [[f64; 4]; 3],
    /// Secondary stroke mean squares front, rear [m²].
    pub secondary: [f64; 2],
    /// Primary stroke mean squares, wheelsets 1–4 [m²].
    pub primary: [f64; 4],
    /// Dynamic wheel load mean squares, wheelsets 1–4 [N²].
    pub force: [f64; 4],
    /// Acceleration mean squares at the body ends `[front end, rear end][weighting]` of a
    /// flexible body (x = ±L/2; zero for a rigid body) [(m/s²)²].
    pub ends: [[f64; 4]; 2],
}

/// Number of values in [`Sums::flat`].
pub const FLAT_SUMS: usize = 30;

impl Sums {
    /// Every sum as one flat array (for convergence checks): 12 + 2 + 4 + 4 values, then the 8
    /// body-end values (zero for a rigid body).
    pub fn flat(&self) -> [f64; FLAT_SUMS] {
        let mut out = [0.0; FLAT_SUMS];
        for p in 0..3 {
            out[4 * p..4 * p + 4].copy_from_slice(&self.acc[p]);
        }
        out[12..14].copy_from_slice(&self.secondary);
        out[14..18].copy_from_slice(&self.primary);
        out[18..22].copy_from_slice(&self.force);
        out[22..26].copy_from_slice(&self.ends[0]);
        out[26..30].copy_from_slice(&self.ends[1]);
        out
    }
}

/// The structured kernel: for every node, the block transfer functions in closed form, the
/// outputs, and their |·|² accumulated with the node weights. No allocation, no branches in
/// the inner loops, which run over the `LANES` nodes of a chunk in separate short passes so
/// that they vectorise without register spills. `m_w` is the wheelset mass (0 when the vehicle
/// has none).
///
/// The same code is compiled for the baseline target and, on x86-64, for AVX2 and AVX-512;
/// [`crate::response::simd::selected_kernel`] picks one at run time (the widest the CPU
/// supports unless forced). No fused multiply-add is used and the
/// lanes are summed in a fixed order, so every variant gives bit-identical results.
pub fn accumulate(blocks: &Blocks, l_c: f64, l_b: f64, m_w: f64, chunks: &[NodeChunk]) -> Sums {
    accumulate_select::<f64, Blocks, true>(blocks, l_c, l_b, m_w, chunks)
}

/// [`accumulate`] without the body accelerations (`Sums::acc` stays zero): strokes and wheel
/// loads only, for constraint evaluations.
pub fn accumulate_travel(blocks: &Blocks, l_c: f64, l_b: f64, m_w: f64, chunks: &[NodeChunk]) -> Sums {
    accumulate_select::<f64, Blocks, false>(blocks, l_c, l_b, m_w, chunks)
}

/// The terms of [`accumulate`] that depend on the primary suspension only, per chunk of a node
/// set: the bogie pitch `l_b θ_bi` of both bogies and, without a wheelset mass, the wheel-load
/// weight `g_disp (k1² + ω² c1²)`. Designs that share their primary suspension (consecutive
/// cases of a sweep grid whose last variable is a secondary one) share them: see
/// [`accumulate_reusing`].
#[derive(Debug, Clone, Default)]
pub struct PrimaryTerms {
    /// What `terms` were computed for: the node set's key, then the bits of the bogie pitch
    /// block, `l_b`, the bounce block's input stiffness and damping and the wheelset mass.
    key: Option<TermsKey>,
    /// The key of the previous call (the terms are computed when two calls in a row share one).
    last: Option<TermsKey>,
    /// Per chunk: the bogie pitch (re, im front, re, im rear) and the wheel-load weight.
    terms: Vec<[Lanes; 5]>,
}

/// The node set and the bits of the primary-only block values ([`PrimaryTerms`]).
type TermsKey = (u64, [u64; 9]);

/// True when two keys are equal (compared word by word: a call to memcmp per design cost more
/// than the comparison).
fn same_key(a: &Option<TermsKey>, b: &TermsKey) -> bool {
    a.is_some_and(|(n, k)| n == b.0 && k.iter().zip(&b.1).fold(0, |acc, (x, y)| acc | (x ^ y)) == 0)
}

/// [`accumulate`] reusing `terms` when they were computed for the same node set (`node_set`: a
/// key unique to `chunks`, e.g. its scenario's [`crate::evaluate::Scenario::id`]) and the same
/// primary suspension. The terms are computed when the previous call had the same node set
/// and primary (so a run of designs that do not share them, e.g. a Latin hypercube, costs only
/// the comparison). The arithmetic is that of [`accumulate`], operation for operation: the sums
/// are identical to the bit.
pub fn accumulate_reusing(
    blocks: &Blocks,
    l_c: f64,
    l_b: f64,
    m_w: f64,
    chunks: &[NodeChunk],
    node_set: u64,
    terms: &mut PrimaryTerms,
) -> Sums {
    let pb = &blocks.bogie_pitch;
    let bounce = &blocks.bounce;
    let key = (node_set, [pb.m, pb.k, pb.c, pb.k_in, pb.c_in, l_b, bounce.k_in, bounce.c_in, m_w].map(f64::to_bits));
    let kernel = selected_kernel();
    let valid = same_key(&terms.key, &key) && terms.terms.len() == chunks.len();
    if !valid {
        if !same_key(&terms.last, &key) {
            terms.last = Some(key);
            return accumulate(blocks, l_c, l_b, m_w, chunks);
        }
        terms.key = None;
        terms.terms.clear();
        terms.terms.resize(chunks.len(), [[0.0; LANES]; 5]);
        match kernel {
            // SAFETY: `selected_kernel` only returns variants the CPU supports.
            #[cfg(target_arch = "x86_64")]
            Kernel::Avx512 => unsafe { primary_terms_avx512(blocks, l_b, chunks, &mut terms.terms) },
            // SAFETY: as above.
            #[cfg(target_arch = "x86_64")]
            Kernel::Avx2 => unsafe { primary_terms_avx2(blocks, l_b, chunks, &mut terms.terms) },
            _ => primary_terms(blocks, l_b, chunks, &mut terms.terms),
        }
        terms.key = Some(key);
    }
    let pre = Precomputed(&terms.terms);
    match kernel {
        // SAFETY: `selected_kernel` only returns variants the CPU supports.
        #[cfg(target_arch = "x86_64")]
        Kernel::Avx512 => unsafe { accumulate_pre_avx512(blocks, &pre, l_c, l_b, m_w, chunks) },
        // SAFETY: as above.
        #[cfg(target_arch = "x86_64")]
        Kernel::Avx2 => unsafe { accumulate_pre_avx2(blocks, &pre, l_c, l_b, m_w, chunks) },
        _ => accumulate_pre_dispatch_mw(blocks, &pre, l_c, l_b, m_w, chunks),
    }
}

/// The [`PrimaryTerms`] of every chunk into `out` (one entry per chunk), by the expressions of
/// [`bogie_pitch_lanes`] and [`primary_lanes`].
#[inline(always)]
fn primary_terms(blocks: &Blocks, lb: f64, chunks: &[NodeChunk], out: &mut [[Lanes; 5]]) {
    let pb = &blocks.bogie_pitch;
    let (k_in, c_in) = (blocks.bounce.k_in, blocks.bounce.c_in);
    for (t, ch) in out.iter_mut().zip(chunks) {
        let [p0, p1, p2, p3] = bogie_pitch_lanes(pb, lb, &ch.omega, &ch.omega2, &ch.u);
        let mut gf = [0.0; LANES];
        for i in 0..LANES {
            let k1 = k_in * 0.25;
            let c1 = c_in * 0.25;
            gf[i] = ch.g_disp[i] * (k1 * k1 + ch.omega2[i] * c1 * c1);
        }
        *t = [p0, p1, p2, p3, gf];
    }
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f")]
unsafe fn primary_terms_avx512(blocks: &Blocks, lb: f64, chunks: &[NodeChunk], out: &mut [[Lanes; 5]]) {
    primary_terms(blocks, lb, chunks, out)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn primary_terms_avx2(blocks: &Blocks, lb: f64, chunks: &[NodeChunk], out: &mut [[Lanes; 5]]) {
    primary_terms(blocks, lb, chunks, out)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f")]
unsafe fn accumulate_pre_avx512(
    b: &Blocks,
    pre: &Precomputed,
    l_c: f64,
    l_b: f64,
    m_w: f64,
    chunks: &[NodeChunk],
) -> Sums {
    accumulate_pre_dispatch_mw(b, pre, l_c, l_b, m_w, chunks)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn accumulate_pre_avx2(
    b: &Blocks,
    pre: &Precomputed,
    l_c: f64,
    l_b: f64,
    m_w: f64,
    chunks: &[NodeChunk],
) -> Sums {
    accumulate_pre_dispatch_mw(b, pre, l_c, l_b, m_w, chunks)
}

#[inline(always)]
fn accumulate_pre_dispatch_mw(
    b: &Blocks,
    pre: &Precomputed,
    l_c: f64,
    l_b: f64,
    m_w: f64,
    chunks: &[NodeChunk],
) -> Sums {
    match (m_w > 0.0, b.shares_rows()) {
        (true, true) => accumulate_impl::<f64, Blocks, Precomputed, true, true, true>(b, pre, l_c, l_b, m_w, chunks),
        (true, false) => accumulate_impl::<f64, Blocks, Precomputed, true, true, false>(b, pre, l_c, l_b, m_w, chunks),
        (false, true) => accumulate_impl::<f64, Blocks, Precomputed, false, true, true>(b, pre, l_c, l_b, 0.0, chunks),
        (false, false) => {
            accumulate_impl::<f64, Blocks, Precomputed, false, true, false>(b, pre, l_c, l_b, 0.0, chunks)
        }
    }
}

/// Where the kernel takes the primary-only terms of chunk `k` from: computed in place
/// ([`Computed`]) or from [`PrimaryTerms`] ([`Precomputed`]).
trait PrimarySource<C: Coef> {
    /// The bogie pitch of chunk `k` (`ch`, blocks `pb`).
    fn pitch(&self, k: usize, pb: &Block1<C>, lb: f64, ch: &NodeChunk) -> [Lanes; 4];
    /// The wheel-load weight of chunk `k` without a wheelset mass, or `None` to compute it.
    fn load_weight(&self, k: usize) -> Option<&Lanes>;
}

/// The primary-only terms computed per chunk.
struct Computed;

impl<C: Coef> PrimarySource<C> for Computed {
    #[inline(always)]
    fn pitch(&self, _: usize, pb: &Block1<C>, lb: f64, ch: &NodeChunk) -> [Lanes; 4] {
        bogie_pitch_lanes(pb, lb, &ch.omega, &ch.omega2, &ch.u)
    }
    #[inline(always)]
    fn load_weight(&self, _: usize) -> Option<&Lanes> {
        None
    }
}

/// The primary-only terms of [`PrimaryTerms`].
struct Precomputed<'a>(&'a [[Lanes; 5]]);

impl PrimarySource<f64> for Precomputed<'_> {
    #[inline(always)]
    fn pitch(&self, k: usize, _: &Block1, _: f64, _: &NodeChunk) -> [Lanes; 4] {
        let t = &self.0[k];
        [t[0], t[1], t[2], t[3]]
    }
    #[inline(always)]
    fn load_weight(&self, k: usize) -> Option<&Lanes> {
        Some(&self.0[k][4])
    }
}

fn accumulate_select<C: Coef, S: Source<Blocks<C>>, const ACC: bool>(
    src: &S,
    l_c: f64,
    l_b: f64,
    m_w: f64,
    chunks: &[NodeChunk],
) -> Sums {
    match selected_kernel() {
        // SAFETY: `selected_kernel` only returns variants the CPU supports.
        #[cfg(target_arch = "x86_64")]
        Kernel::Avx512 => unsafe { accumulate_avx512::<C, S, ACC>(src, l_c, l_b, m_w, chunks) },
        // SAFETY: as above.
        #[cfg(target_arch = "x86_64")]
        Kernel::Avx2 => unsafe { accumulate_avx2::<C, S, ACC>(src, l_c, l_b, m_w, chunks) },
        _ => accumulate_dispatch_mw::<C, S, ACC>(src, l_c, l_b, m_w, chunks),
    }
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f")]
unsafe fn accumulate_avx512<C: Coef, S: Source<Blocks<C>>, const ACC: bool>(
    src: &S,
    l_c: f64,
    l_b: f64,
    m_w: f64,
    chunks: &[NodeChunk],
) -> Sums {
    accumulate_dispatch_mw::<C, S, ACC>(src, l_c, l_b, m_w, chunks)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn accumulate_avx2<C: Coef, S: Source<Blocks<C>>, const ACC: bool>(
    src: &S,
    l_c: f64,
    l_b: f64,
    m_w: f64,
    chunks: &[NodeChunk],
) -> Sums {
    accumulate_dispatch_mw::<C, S, ACC>(src, l_c, l_b, m_w, chunks)
}

#[inline(always)]
fn accumulate_dispatch_mw<C: Coef, S: Source<Blocks<C>>, const ACC: bool>(
    src: &S,
    l_c: f64,
    l_b: f64,
    m_w: f64,
    chunks: &[NodeChunk],
) -> Sums {
    match (m_w > 0.0, src.shares_rows()) {
        (true, true) => accumulate_impl::<C, S, Computed, true, ACC, true>(src, &Computed, l_c, l_b, m_w, chunks),
        (true, false) => accumulate_impl::<C, S, Computed, true, ACC, false>(src, &Computed, l_c, l_b, m_w, chunks),
        (false, true) => accumulate_impl::<C, S, Computed, false, ACC, true>(src, &Computed, l_c, l_b, 0.0, chunks),
        (false, false) => accumulate_impl::<C, S, Computed, false, ACC, false>(src, &Computed, l_c, l_b, 0.0, chunks),
    }
}

/// Where a kernel takes its block coefficients from, chunk by chunk: a block form fixed for every
/// node (ideal elements: the block itself) or one computed per node from SPEC §10's elements
/// ([`Equivalent`]).
pub trait Source<B> {
    /// The blocks of chunk `ch`.
    fn at(&self, ch: &NodeChunk) -> B;
    /// True when every chunk's blocks share the rows of [`Blocks::shares_rows`] (the kernel then
    /// computes them once per node); false unless known.
    #[inline(always)]
    fn shares_rows(&self) -> bool {
        false
    }
}

impl Source<Blocks> for Blocks {
    #[inline(always)]
    fn at(&self, _: &NodeChunk) -> Blocks {
        *self
    }
    #[inline(always)]
    fn shares_rows(&self) -> bool {
        Blocks::shares_rows(self)
    }
}

impl Source<FlexBlocks> for FlexBlocks {
    #[inline(always)]
    fn at(&self, _: &NodeChunk) -> FlexBlocks {
        *self
    }
}

/// Per-node coefficients of a chunk.
pub type Lanes8 = PerNode<LANES>;

/// The block form of a symmetric vehicle with SPEC §10's elements, per node: the elements of a
/// stage are identical, so at each ω the vehicle is the ideal-element one with the equivalent
/// stage values `z_1(ω) = k_1 + jω c_1`, `z_2(ω) = k_2 + jω c_2` (branch-free per lane).
#[derive(Debug, Clone)]
pub struct Equivalent {
    vehicle: Vehicle,
    /// (k1z, c1z, k2z, c2z) of the design.
    s: [f64; 4],
    /// 1/k1s, 1/k2s (0 when absent), 1/k2r (0 when absent), c2r (0 when absent).
    inv: [f64; 3],
    c2r: f64,
}

impl Equivalent {
    /// The source for `vehicle` (symmetric, with elements; `None` otherwise).
    pub fn of(vehicle: &Vehicle) -> Option<Equivalent> {
        if vehicle.elements.is_ideal() || !vehicle.is_symmetric() {
            return None;
        }
        let o = &vehicle.elements;
        let (inv_r, c2r) = match (o.k2r, o.c2r) {
            (Some(k), Some(c)) => (1.0 / k, c),
            _ => (0.0, 0.0),
        };
        Some(Equivalent {
            vehicle: vehicle.clone(),
            s: vehicle.suspension.to_array(),
            inv: [inverse(o.k1s), inverse(o.k2s), inv_r],
            c2r,
        })
    }

    #[inline(always)]
    fn stages(&self, ch: &NodeChunk) -> [Lanes8; 4] {
        let [k1z, c1z, k2z, c2z] = self.s;
        let mut out = [PerNode([0.0; LANES]); 4];
        for i in 0..LANES {
            let w = ch.omega[i];
            let (k1b, c1) = maxwell_equivalent(c1z, self.inv[0], w);
            let (k2b, c2b) = maxwell_equivalent(c2z, self.inv[1], w);
            let (krb, crb) = maxwell_equivalent(self.c2r, self.inv[2], w);
            out[0].0[i] = k1z + k1b;
            out[1].0[i] = c1;
            out[2].0[i] = k2z + k2b + krb;
            out[3].0[i] = c2b + crb;
        }
        out
    }
}

impl Source<Blocks<Lanes8>> for Equivalent {
    #[inline(always)]
    fn at(&self, ch: &NodeChunk) -> Blocks<Lanes8> {
        let [k1, c1, k2, c2] = self.stages(ch);
        self.vehicle.blocks_of(k1, c1, k2, c2)
    }
}

impl Source<FlexBlocks<Lanes8>> for Equivalent {
    #[inline(always)]
    fn at(&self, ch: &NodeChunk) -> FlexBlocks<Lanes8> {
        let [k1, c1, k2, c2] = self.stages(ch);
        self.vehicle.flex_blocks_of(k1, c1, k2, c2).expect("a flexible body (checked by the caller)")
    }
}

/// [`accumulate`] for a symmetric rigid-body vehicle with SPEC §10's elements (the block
/// structure per node, [`Equivalent`]).
pub fn accumulate_elements(eq: &Equivalent, m_w: f64, chunks: &[NodeChunk]) -> Sums {
    let v = &eq.vehicle;
    accumulate_select::<Lanes8, Equivalent, true>(eq, v.l_c, v.l_b, m_w, chunks)
}

/// [`accumulate_travel`] with SPEC §10's elements.
pub fn accumulate_elements_travel(eq: &Equivalent, m_w: f64, chunks: &[NodeChunk]) -> Sums {
    let v = &eq.vehicle;
    accumulate_select::<Lanes8, Equivalent, false>(eq, v.l_c, v.l_b, m_w, chunks)
}

/// [`accumulate_flex`] with SPEC §10's elements.
pub fn accumulate_flex_elements(eq: &Equivalent, m_w: f64, ends: BodyEnds, chunks: &[NodeChunk]) -> Sums {
    let v = &eq.vehicle;
    accumulate_flex_select::<Lanes8, Equivalent, true>(eq, v.l_c, v.l_b, m_w, ends, chunks)
}

/// [`accumulate_flex_travel`] with SPEC §10's elements.
pub fn accumulate_flex_elements_travel(eq: &Equivalent, m_w: f64, ends: BodyEnds, chunks: &[NodeChunk]) -> Sums {
    let v = &eq.vehicle;
    accumulate_flex_select::<Lanes8, Equivalent, false>(eq, v.l_c, v.l_b, m_w, ends, chunks)
}

type Lanes = [f64; LANES];

/// The solve of one 2-DOF block at one node from its matrix entries `a11`, `a12`, `a22` and its
/// input `r = k_in + jω c_in` (re, im each) and input phasor `u`: (x1, x2) = (−a12 h u, a11 h u)
/// with h = r / det(A), as (re, im, re, im).
#[inline(always)]
fn solve2(
    (a11r, a11i): (f64, f64),
    (a12r, a12i): (f64, f64),
    (a22r, a22i): (f64, f64),
    (rr, ri): (f64, f64),
    (ur, ui): (f64, f64),
) -> [f64; 4] {
    let detr = a11r * a22r - a11i * a22i - (a12r * a12r - a12i * a12i);
    let deti = a11r * a22i + a11i * a22r - 2.0 * a12r * a12i;
    let inv = 1.0 / (detr * detr + deti * deti);
    let hr = (rr * detr + ri * deti) * inv;
    let hi = (ri * detr - rr * deti) * inv;
    let gr = hr * ur - hi * ui;
    let gi = hr * ui + hi * ur;
    [-(a12r * gr - a12i * gi), -(a12r * gi + a12i * gr), a11r * gr - a11i * gi, a11r * gi + a11i * gr]
}

/// One 2-DOF block for the lanes of a chunk: returns (x1, x2) = (−a12 h u, a11 h u) with
/// h = (k_in + jω c_in) / det(A), A = K − ω²M + jωC, u the block's input phasor.
#[inline(always)]
fn block2_lanes<T: Coef>(b: &Block2<T>, w: &Lanes, w2: &Lanes, u: &[Lanes; 2]) -> [Lanes; 4] {
    let mut out = [[0.0; LANES]; 4];
    for i in 0..LANES {
        let a11 = (b.k[0].at(i) - w2[i] * b.m[0], w[i] * b.c[0].at(i));
        let a12 = (b.k[1].at(i), w[i] * b.c[1].at(i));
        let a22 = (b.k[2].at(i) - w2[i] * b.m[1], w[i] * b.c[2].at(i));
        let r = (b.k_in.at(i), w[i] * b.c_in.at(i));
        let x = solve2(a11, a12, a22, r, (u[0][i], u[1][i]));
        for (o, x) in out.iter_mut().zip(x) {
            o[i] = x;
        }
    }
    out
}

/// The bounce and pitch blocks of a chunk together, [`block2_lanes`] of each, for blocks that
/// share their second row and their input (`k[2]`, `c[2]`, `m[1]`, `k_in`, `c_in`: both are the
/// mean bogie bounce and the bogie stages, [`crate::model::Vehicle::blocks_of`]) and whose bounce
/// coupling damping is the negated direct one (`c[1] = −c[0]`): `a22`, `jω c_in` and the bounce
/// `a12i = −a11i` are computed once. Every value is the one [`block2_lanes`] computes, to the bit
/// (rounding is symmetric, so `ω·(−c) = −(ω·c)`); [`Blocks::shares_rows`] says when it applies.
#[inline(always)]
fn block2_pair_lanes<T: Coef>(
    b: &Block2<T>,
    p: &Block2<T>,
    w: &Lanes,
    w2: &Lanes,
    ub: &[Lanes; 2],
    up: &[Lanes; 2],
) -> ([Lanes; 4], [Lanes; 4]) {
    let mut zb = [[0.0; LANES]; 4];
    let mut td = [[0.0; LANES]; 4];
    for i in 0..LANES {
        let a22 = (b.k[2].at(i) - w2[i] * b.m[1], w[i] * b.c[2].at(i));
        let r = (b.k_in.at(i), w[i] * b.c_in.at(i));
        let a11 = (b.k[0].at(i) - w2[i] * b.m[0], w[i] * b.c[0].at(i));
        let x = solve2(a11, (b.k[1].at(i), -a11.1), a22, r, (ub[0][i], ub[1][i]));
        for (o, x) in zb.iter_mut().zip(x) {
            o[i] = x;
        }
        let a11 = (p.k[0].at(i) - w2[i] * p.m[0], w[i] * p.c[0].at(i));
        let a12 = (p.k[1].at(i), w[i] * p.c[1].at(i));
        let x = solve2(a11, a12, a22, r, (up[0][i], up[1][i]));
        for (o, x) in td.iter_mut().zip(x) {
            o[i] = x;
        }
    }
    (zb, td)
}

/// The bogie pitch of the lanes of a chunk: `l_b θ_bi = l_b h_p u_i` for the front and rear
/// bogie (re, im of each), `h_p = (k_in + jω c_in) / (k − ω² m + jω c)`.
#[inline(always)]
fn bogie_pitch_lanes<T: Coef>(pb: &Block1<T>, lb: f64, w: &Lanes, w2: &Lanes, u: &[[Lanes; 2]; 2]) -> [Lanes; 4] {
    let mut p = [[0.0f64; LANES]; 4];
    for i in 0..LANES {
        let denr = pb.k.at(i) - w2[i] * pb.m;
        let deni = w[i] * pb.c.at(i);
        let inv = lb / (denr * denr + deni * deni);
        let nr = pb.k_in.at(i);
        let ni = w[i] * pb.c_in.at(i);
        let hr = (nr * denr + ni * deni) * inv;
        let hi = (ni * denr - nr * deni) * inv;
        p[0][i] = hr * u[0][0][i] - hi * u[0][1][i];
        p[1][i] = hr * u[0][1][i] + hi * u[0][0][i];
        p[2][i] = hr * u[1][0][i] - hi * u[1][1][i];
        p[3][i] = hr * u[1][1][i] + hi * u[1][0][i];
    }
    p
}

/// Adds the lanes of a chunk to the primary-stroke and wheel-load sums: strokes
/// `d_1j = E_j − z_bi ∓ l_b θ_bi` from the mean bogie bounce B̄ and δ (`b` = re/im of each) and
/// the bogie pitch `p`, wheel loads `(k1 + jω c1) d_1j` (minus `m_w ω² E_j` with a wheelset mass),
/// k1 and c1 per wheelset recovered from the bounce block input (`k_in` = 4 k1, `c_in` = 4 c1).
#[inline(always)]
fn primary_lanes<T: Coef, const WITH_MW: bool>(
    ch: &NodeChunk,
    (k_in, c_in): (T, T),
    mw: f64,
    [br, bi, dr, di]: [Lanes; 4],
    (p, gf_pre): (&[Lanes; 4], Option<&Lanes>),
    pri: &mut [Lanes; 4],
    frc: &mut [Lanes; 4],
) {
    let (w, w2, e) = (&ch.omega, &ch.omega2, &ch.e);
    for i in 0..LANES {
        let b1r = br[i] + dr[i];
        let b1i = bi[i] + di[i];
        let b2r = br[i] - dr[i];
        let b2i = bi[i] - di[i];
        let d = [
            (e[0][0][i] - b1r - p[0][i], e[0][1][i] - b1i - p[1][i]),
            (e[1][0][i] - b1r + p[0][i], e[1][1][i] - b1i + p[1][i]),
            (e[2][0][i] - b2r - p[2][i], e[2][1][i] - b2i - p[3][i]),
            (e[3][0][i] - b2r + p[2][i], e[3][1][i] - b2i + p[3][i]),
        ];
        let gd = ch.g_disp[i];
        let k1 = k_in.at(i) * 0.25;
        let c1 = c_in.at(i) * 0.25;
        if WITH_MW {
            let cw = w[i] * c1;
            let mw2 = mw * w2[i];
            for (j, &(xr, xi)) in d.iter().enumerate() {
                pri[j][i] += gd * (xr * xr + xi * xi);
                let fr = k1 * xr - cw * xi - mw2 * e[j][0][i];
                let fi = k1 * xi + cw * xr - mw2 * e[j][1][i];
                frc[j][i] += gd * (fr * fr + fi * fi);
            }
        } else {
            let gf = match gf_pre {
                Some(g) => g[i],
                None => gd * (k1 * k1 + w2[i] * c1 * c1),
            };
            for (j, &(xr, xi)) in d.iter().enumerate() {
                let m2 = xr * xr + xi * xi;
                pri[j][i] += gd * m2;
                frc[j][i] += gf * m2;
            }
        }
    }
}

#[inline(always)]
fn accumulate_impl<
    C: Coef,
    S: Source<Blocks<C>>,
    P: PrimarySource<C>,
    const WITH_MW: bool,
    const ACC: bool,
    const SHARED: bool,
>(
    src: &S,
    pre: &P,
    lc: f64,
    lb: f64,
    mw: f64,
    chunks: &[NodeChunk],
) -> Sums {
    const L: usize = LANES;
    let mut acc = [[[0.0f64; L]; 4]; 3];
    let mut sec = [[0.0f64; L]; 2];
    let mut pri = [[0.0f64; L]; 4];
    let mut frc = [[0.0f64; L]; 4];
    for (k, ch) in chunks.iter().enumerate() {
        let blocks = src.at(ch);
        let pb = &blocks.bogie_pitch;
        let bounce_in = (blocks.bounce.k_in, blocks.bounce.c_in);
        let (w, w2) = (&ch.omega, &ch.omega2);
        // Bounce pair (Z, B) and pitch pair (θ_c, δ).
        let ([zr, zi, br, bi], [tr, ti, dr, di]) = if SHARED {
            block2_pair_lanes(&blocks.bounce, &blocks.pitch, w, w2, &ch.wbar, &ch.wd)
        } else {
            (block2_lanes(&blocks.bounce, w, w2, &ch.wbar), block2_lanes(&blocks.pitch, w, w2, &ch.wd))
        };
        // Bogie pitch l_b θ_bi = l_b h_p u_i.
        let p = pre.pitch(k, pb, lb, ch);
        // Accelerations (ω⁴ is folded into the weights) and secondary strokes
        // d_21 = (B − Z) + (δ − l_c θ_c), d_22 = (B − Z) − (δ − l_c θ_c).
        for i in 0..L {
            let ltr = lc * tr[i];
            let lti = lc * ti[i];
            if ACC {
                let a_c = zr[i] * zr[i] + zi[i] * zi[i];
                let a_f = (zr[i] + ltr) * (zr[i] + ltr) + (zi[i] + lti) * (zi[i] + lti);
                let a_r = (zr[i] - ltr) * (zr[i] - ltr) + (zi[i] - lti) * (zi[i] - lti);
                for k in 0..4 {
                    let g = ch.g_acc[k][i];
                    acc[0][k][i] += g * a_c;
                    acc[1][k][i] += g * a_f;
                    acc[2][k][i] += g * a_r;
                }
            }
            let gd = ch.g_disp[i];
            let sr = br[i] - zr[i];
            let si = bi[i] - zi[i];
            let qr = dr[i] - ltr;
            let qi = di[i] - lti;
            sec[0][i] += gd * ((sr + qr) * (sr + qr) + (si + qi) * (si + qi));
            sec[1][i] += gd * ((sr - qr) * (sr - qr) + (si - qi) * (si - qi));
        }
        // Primary strokes d_1j = E_j − z_bi ∓ l_b θ_bi and wheel loads.
        let gf = pre.load_weight(k);
        primary_lanes::<C, WITH_MW>(ch, bounce_in, mw, [br, bi, dr, di], (&p, gf), &mut pri, &mut frc);
    }
    let sum = |a: &[f64; L]| a.iter().sum::<f64>();
    let mut out = Sums::default();
    for p in 0..3 {
        for k in 0..4 {
            out.acc[p][k] = sum(&acc[p][k]);
        }
    }
    for j in 0..2 {
        out.secondary[j] = sum(&sec[j]);
    }
    for j in 0..4 {
        out.primary[j] = sum(&pri[j]);
        out.force[j] = sum(&frc[j]);
    }
    out
}

/// Positions of the body ends of a flexible body for [`accumulate_flex`]: `half_length` = L/2
/// [m] and `phi_end` = φ(±½) [-] (the mode is symmetric).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BodyEnds {
    /// L/2 [m].
    pub half_length: f64,
    /// φ(±½) [-].
    pub phi_end: f64,
}

impl BodyEnds {
    /// The ends of `vehicle`'s flexible body; `None` for a rigid body.
    pub fn of(vehicle: &Vehicle) -> Option<BodyEnds> {
        let f = vehicle.flex?;
        let half_length = 0.5 * f.length_m;
        Some(BodyEnds { half_length, phi_end: f.phi_at(half_length) })
    }
}

/// The structured kernel of the flexible body (SPEC §9 "Structure"): as [`accumulate`], with the
/// bounce triple (z_c, z̄_b, q_b) solved in closed form per node (3×3 complex symmetric, input
/// on coordinate 2: `x = (k_in + jω c_in) w̄ adj(A)[:, 2] / det A`), the pitch pair and the
/// bogie pitch as for the rigid body. Outputs: `a(x) = z̈_c + x θ̈_c + φ(x/L) q̈_b` at the
/// centre (φ = 1), at x = ±l_c (φ_c) and at the ends x = ±L/2 ([`Sums::ends`]); secondary
/// strokes `d_2i = z̄_b ± δ − z_c ∓ l_c θ_c − φ_c q_b`; primary strokes and wheel loads from
/// z̄_b as for the rigid body. Same SIMD variants, no FMA, fixed lane sums: bit-identical
/// across variants.
pub fn accumulate_flex(fb: &FlexBlocks, l_c: f64, l_b: f64, m_w: f64, ends: BodyEnds, chunks: &[NodeChunk]) -> Sums {
    accumulate_flex_select::<f64, FlexBlocks, true>(fb, l_c, l_b, m_w, ends, chunks)
}

/// [`accumulate_flex`] without the body accelerations (`Sums::acc` and `Sums::ends` stay zero).
pub fn accumulate_flex_travel(
    fb: &FlexBlocks,
    l_c: f64,
    l_b: f64,
    m_w: f64,
    ends: BodyEnds,
    chunks: &[NodeChunk],
) -> Sums {
    accumulate_flex_select::<f64, FlexBlocks, false>(fb, l_c, l_b, m_w, ends, chunks)
}

fn accumulate_flex_select<C: Coef, S: Source<FlexBlocks<C>>, const ACC: bool>(
    src: &S,
    l_c: f64,
    l_b: f64,
    m_w: f64,
    ends: BodyEnds,
    chunks: &[NodeChunk],
) -> Sums {
    match selected_kernel() {
        // SAFETY: `selected_kernel` only returns variants the CPU supports.
        #[cfg(target_arch = "x86_64")]
        Kernel::Avx512 => unsafe { accumulate_flex_avx512::<C, S, ACC>(src, l_c, l_b, m_w, ends, chunks) },
        // SAFETY: as above.
        #[cfg(target_arch = "x86_64")]
        Kernel::Avx2 => unsafe { accumulate_flex_avx2::<C, S, ACC>(src, l_c, l_b, m_w, ends, chunks) },
        _ => accumulate_flex_dispatch_mw::<C, S, ACC>(src, l_c, l_b, m_w, ends, chunks),
    }
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f")]
unsafe fn accumulate_flex_avx512<C: Coef, S: Source<FlexBlocks<C>>, const ACC: bool>(
    src: &S,
    l_c: f64,
    l_b: f64,
    m_w: f64,
    ends: BodyEnds,
    chunks: &[NodeChunk],
) -> Sums {
    accumulate_flex_dispatch_mw::<C, S, ACC>(src, l_c, l_b, m_w, ends, chunks)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn accumulate_flex_avx2<C: Coef, S: Source<FlexBlocks<C>>, const ACC: bool>(
    src: &S,
    l_c: f64,
    l_b: f64,
    m_w: f64,
    ends: BodyEnds,
    chunks: &[NodeChunk],
) -> Sums {
    accumulate_flex_dispatch_mw::<C, S, ACC>(src, l_c, l_b, m_w, ends, chunks)
}

#[inline(always)]
fn accumulate_flex_dispatch_mw<C: Coef, S: Source<FlexBlocks<C>>, const ACC: bool>(
    src: &S,
    l_c: f64,
    l_b: f64,
    m_w: f64,
    ends: BodyEnds,
    chunks: &[NodeChunk],
) -> Sums {
    if m_w > 0.0 {
        accumulate_flex_impl::<C, S, true, ACC>(src, l_c, l_b, m_w, ends, chunks)
    } else {
        accumulate_flex_impl::<C, S, false, ACC>(src, l_c, l_b, 0.0, ends, chunks)
    }
}

/// Complex product of (re, im) pairs (no FMA: the same bits on every kernel variant).
#[inline(always)]
fn cmul(a: (f64, f64), b: (f64, f64)) -> (f64, f64) {
    (a.0 * b.0 - a.1 * b.1, a.0 * b.1 + a.1 * b.0)
}

/// The bounce triple for the lanes of a chunk: (Z, B̄, Q) re/im, from
/// `x = (k_in + jω c_in) w̄ adj(A)[:, 2] / det A`, using the structure of the triple
/// (SPEC §9): `A = D + a g gᵀ` with `a = k_11 + jω c_11` (both secondary elements),
/// `g = (−1, 1, −φ_c)` and `D = diag(d1, d2, d3)`, `d1 = −ω² m_c` (real), `d2` the bogie's
/// primary part, `d3` the body mode's own part. Then (cofactors of row 2, written out)
/// `adj(A)[:, 2] = (a d3, d1 d3 + a (d3 + φ_c² d1), a φ_c d1)` and
/// `det A = d2 · adj_22 + a d1 d3`: seven complex products and one division per node.
#[inline(always)]
fn block3_lanes<T: Coef>(b: &Block3<T>, phi: f64, w: &Lanes, w2: &Lanes, u: &[Lanes; 2]) -> [Lanes; 6] {
    let mut out = [[0.0; LANES]; 6];
    let phi2 = phi * phi;
    for i in 0..LANES {
        let (k2d, c2d) = (b.k[3].at(i) - b.k[0].at(i), b.c[3].at(i) - b.c[0].at(i));
        let (k3d, c3d) = (b.k[5].at(i) - b.k[0].at(i) * phi2, b.c[5].at(i) - b.c[0].at(i) * phi2);
        let a = (b.k[0].at(i), w[i] * b.c[0].at(i));
        let d1 = -w2[i] * b.m[0];
        let d2 = (k2d - w2[i] * b.m[1], w[i] * c2d);
        let d3 = (k3d - w2[i] * b.m[2], w[i] * c3d);
        let p = cmul(a, d3);
        let r = cmul(a, (d3.0 + phi2 * d1, d3.1));
        let bb = (d1 * d3.0 + r.0, d1 * d3.1 + r.1);
        let e = cmul(d2, bb);
        let det = (e.0 + d1 * p.0, e.1 + d1 * p.1);
        let inv = 1.0 / (det.0 * det.0 + det.1 * det.1);
        let n = cmul((b.k_in.at(i), w[i] * b.c_in.at(i)), (u[0][i], u[1][i]));
        let g = ((n.0 * det.0 + n.1 * det.1) * inv, (n.1 * det.0 - n.0 * det.1) * inv);
        let z = cmul(p, g);
        let x2 = cmul(bb, g);
        let ag = cmul(a, g);
        let s = phi * d1;
        out[0][i] = z.0;
        out[1][i] = z.1;
        out[2][i] = x2.0;
        out[3][i] = x2.1;
        out[4][i] = s * ag.0;
        out[5][i] = s * ag.1;
    }
    out
}

#[inline(always)]
fn accumulate_flex_impl<C: Coef, S: Source<FlexBlocks<C>>, const WITH_MW: bool, const ACC: bool>(
    src: &S,
    lc: f64,
    lb: f64,
    mw: f64,
    ends: BodyEnds,
    chunks: &[NodeChunk],
) -> Sums {
    const L: usize = LANES;
    let (he, pe) = (ends.half_length, ends.phi_end);
    let mut acc = [[[0.0f64; L]; 4]; 5];
    let mut sec = [[0.0f64; L]; 2];
    let mut pri = [[0.0f64; L]; 4];
    let mut frc = [[0.0f64; L]; 4];
    for ch in chunks {
        let fb = src.at(ch);
        let pb = &fb.bogie_pitch;
        let pc = fb.phi_c;
        let bounce_in = (fb.bounce.k_in, fb.bounce.c_in);
        let (w, w2) = (&ch.omega, &ch.omega2);
        // Bounce triple (Z, B̄, Q) and pitch pair (θ_c, δ).
        let [zr, zi, br, bi, qr_, qi_] = block3_lanes(&fb.bounce, fb.phi_c, w, w2, &ch.wbar);
        let [tr, ti, dr, di] = block2_lanes(&fb.pitch, w, w2, &ch.wd);
        // Bogie pitch l_b θ_bi = l_b h_p u_i.
        let p = bogie_pitch_lanes(pb, lb, w, w2, &ch.u);
        // Accelerations (ω⁴ is folded into the weights) and secondary strokes
        // d_21 = (B̄ − Z − φ_c Q) + (δ − l_c θ_c), d_22 = (B̄ − Z − φ_c Q) − (δ − l_c θ_c).
        for i in 0..L {
            let ltr = lc * tr[i];
            let lti = lc * ti[i];
            if ACC {
                let (cr, ci) = (zr[i] + qr_[i], zi[i] + qi_[i]);
                let (sr, si) = (zr[i] + pc * qr_[i], zi[i] + pc * qi_[i]);
                let (er, ei) = (zr[i] + pe * qr_[i], zi[i] + pe * qi_[i]);
                let (hr, hi) = (he * tr[i], he * ti[i]);
                let a = [
                    cr * cr + ci * ci,
                    (sr + ltr) * (sr + ltr) + (si + lti) * (si + lti),
                    (sr - ltr) * (sr - ltr) + (si - lti) * (si - lti),
                    (er + hr) * (er + hr) + (ei + hi) * (ei + hi),
                    (er - hr) * (er - hr) + (ei - hi) * (ei - hi),
                ];
                for k in 0..4 {
                    let g = ch.g_acc[k][i];
                    for (pt, &ap) in a.iter().enumerate() {
                        acc[pt][k][i] += g * ap;
                    }
                }
            }
            let gd = ch.g_disp[i];
            let sr = br[i] - zr[i] - pc * qr_[i];
            let si = bi[i] - zi[i] - pc * qi_[i];
            let qr = dr[i] - ltr;
            let qi = di[i] - lti;
            sec[0][i] += gd * ((sr + qr) * (sr + qr) + (si + qi) * (si + qi));
            sec[1][i] += gd * ((sr - qr) * (sr - qr) + (si - qi) * (si - qi));
        }
        // Primary strokes d_1j = E_j − z_bi ∓ l_b θ_bi and wheel loads.
        primary_lanes::<C, WITH_MW>(ch, bounce_in, mw, [br, bi, dr, di], (&p, None), &mut pri, &mut frc);
    }
    let sum = |a: &[f64; L]| a.iter().sum::<f64>();
    let mut out = Sums::default();
    for k in 0..4 {
        for p in 0..3 {
            out.acc[p][k] = sum(&acc[p][k]);
        }
        for p in 0..2 {
            out.ends[p][k] = sum(&acc[3 + p][k]);
        }
    }
    for j in 0..2 {
        out.secondary[j] = sum(&sec[j]);
    }
    for j in 0..4 {
        out.primary[j] = sum(&pri[j]);
        out.force[j] = sum(&frc[j]);
    }
    out
}

/// The general path over a node set: [`harmonic_response`] per node (6×6, or 7×7 for a flexible
/// body), same weights and sums as [`accumulate`] / [`accumulate_flex`]. Used for asymmetric
/// vehicles and to check the structured kernels.
pub fn accumulate_general(vehicle: &Vehicle, chunks: &[NodeChunk]) -> Sums {
    let mut out = Sums::default();
    for ch in chunks {
        for i in 0..LANES {
            if ch.g_disp[i] == 0.0 && ch.g_acc.iter().all(|g| g[i] == 0.0) {
                continue;
            }
            let omega = ch.omega[i];
            let f_hz = omega / (2.0 * std::f64::consts::PI);
            let inputs = [0, 1, 2, 3].map(|j| Complex64::new(ch.e[j][0][i], ch.e[j][1][i]));
            let h = harmonic_response(vehicle, f_hz, inputs);
            let w4 = omega.powi(4);
            for p in 0..3 {
                let a2 = h.accel[p].norm_sqr() / w4;
                for k in 0..4 {
                    out.acc[p][k] += ch.g_acc[k][i] * a2;
                }
            }
            if vehicle.flex.is_some() {
                for p in 0..2 {
                    let a2 = h.accel_ends[p].norm_sqr() / w4;
                    for k in 0..4 {
                        out.ends[p][k] += ch.g_acc[k][i] * a2;
                    }
                }
            }
            for j in 0..2 {
                out.secondary[j] += ch.g_disp[i] * h.secondary_stroke[j].norm_sqr();
            }
            for j in 0..4 {
                out.primary[j] += ch.g_disp[i] * h.primary_stroke[j].norm_sqr();
                out.force[j] += ch.g_disp[i] * h.primary_force[j].norm_sqr();
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::Suspension;

    fn thalys() -> Vehicle {
        crate::config::Train::builtin("thalys").unwrap().vehicle
    }

    fn rel(a: Complex64, b: Complex64, scale: f64) -> f64 {
        (a - b).norm() / scale
    }

    /// Chunks of `n` nodes between 0.3 and 80 Hz with the delay phasors of `v` at 83 m/s and
    /// positive weights (the kernel is arithmetic: any such values exercise it).
    fn some_chunks(v: &Vehicle, n: usize) -> Vec<NodeChunk> {
        let mut chunks = vec![NodeChunk::default(); n.div_ceil(LANES)];
        for k in 0..n {
            let (ch, i) = (&mut chunks[k / LANES], k % LANES);
            let f = 0.3 * (80.0f64 / 0.3).powf(k as f64 / (n - 1) as f64);
            let w = 2.0 * std::f64::consts::PI * f;
            let e = delay_phasors(v, f, 83.0);
            ch.omega[i] = w;
            ch.omega2[i] = w * w;
            let wbar = (e[0] + e[1] + e[2] + e[3]) / 4.0;
            let wd = (e[0] + e[1] - e[2] - e[3]) / 4.0;
            (ch.wbar[0][i], ch.wbar[1][i], ch.wd[0][i], ch.wd[1][i]) = (wbar.re, wbar.im, wd.re, wd.im);
            for (j, u) in [e[0] - e[1], e[2] - e[3]].iter().enumerate() {
                (ch.u[j][0][i], ch.u[j][1][i]) = (u.re, u.im);
            }
            for (j, ej) in e.iter().enumerate() {
                (ch.e[j][0][i], ch.e[j][1][i]) = (ej.re, ej.im);
            }
            ch.g_disp[i] = 1e-7 / (1.0 + f);
            for (q, g) in ch.g_acc.iter_mut().enumerate() {
                g[i] = ch.g_disp[i] * w.powi(4) / (1.0 + q as f64 * f);
            }
        }
        chunks
    }

    #[test]
    fn the_rows_shared_by_the_bounce_and_pitch_blocks_give_the_bits_of_two_block_solves() {
        let v = thalys();
        let chunks = some_chunks(&v, 155);
        let bits = |s: Sums| s.flat().map(f64::to_bits);
        for f in [[1.0, 1.0, 1.0, 1.0], [0.5, 2.0, 1.7, 0.3], [2.5, 0.25, 0.4, 2.5]] {
            let d = v.suspension.scaled(f);
            let blocks = v.blocks_of(d.k1z, d.c1z, d.k2z, d.c2z);
            assert!(blocks.shares_rows());
            for mw in [0.0, 1800.0] {
                // The two block solves of each chunk, on the baseline target.
                let two = |b: &Blocks| {
                    if mw > 0.0 {
                        accumulate_impl::<f64, Blocks, Computed, true, true, false>(
                            b, &Computed, v.l_c, v.l_b, mw, &chunks,
                        )
                    } else {
                        accumulate_impl::<f64, Blocks, Computed, false, true, false>(
                            b, &Computed, v.l_c, v.l_b, 0.0, &chunks,
                        )
                    }
                };
                let want = bits(two(&blocks));
                for kernel in Kernel::VARIANTS {
                    crate::response::simd::with_kernel(kernel, || {
                        assert_eq!(
                            bits(accumulate(&blocks, v.l_c, v.l_b, mw, &chunks)),
                            want,
                            "{kernel:?}, {f:?}, {mw}"
                        );
                        // Strokes and wheel loads alone (constraint evaluations): the same bits.
                        let travel = bits(accumulate_travel(&blocks, v.l_c, v.l_b, mw, &chunks));
                        assert_eq!(travel[12..22], want[12..22], "{kernel:?} travel, {f:?}, {mw}");
                        let mut terms = PrimaryTerms::default();
                        for _ in 0..3 {
                            let got = accumulate_reusing(&blocks, v.l_c, v.l_b, mw, &chunks, 7, &mut terms);
                            assert_eq!(bits(got), want, "{kernel:?} reusing, {f:?}, {mw}");
                        }
                    });
                }
                // Blocks that do not share the rows take the two solves.
                let mut other = blocks;
                other.pitch.c[2] *= 1.5;
                assert!(!other.shares_rows());
                assert_eq!(bits(accumulate(&other, v.l_c, v.l_b, mw, &chunks)), bits(two(&other)));
            }
        }
    }

    #[test]
    fn structured_path_equals_general_path_to_round_off() {
        // SPEC §1: "A general M-C-K path must agree with any specialised fast path to round-off".
        for v in
            [thalys(), thalys().with_suspension(Suspension { k1z: 1.1e6, c1z: 77e3, k2z: 4.4e6, c2z: 21e3, c2r: None })]
        {
            for &f in &[0.3, 1.0, 1.7, 4.2, 9.1, 33.0, 80.0] {
                let inputs = delay_phasors(&v, f, 83.33);
                let g = harmonic_response(&v, f, inputs);
                let s = structured_harmonic(&v, f, inputs).unwrap();
                let scale_q = g.q.iter().map(|x| x.norm()).fold(0.0, f64::max);
                for i in 0..6 {
                    assert!(rel(g.q[i], s.q[i], scale_q) < 1e-9, "q{i} at {f} Hz");
                }
                for p in 0..3 {
                    assert!(rel(g.accel[p], s.accel[p], g.accel[p].norm().max(1e-30)) < 1e-9);
                }
                for j in 0..4 {
                    assert!(rel(g.primary_force[j], s.primary_force[j], g.primary_force[j].norm()) < 1e-9);
                }
            }
        }
    }

    #[test]
    fn quasi_static_limit_follows_the_track() {
        // Closed form: as ω → 0 with equal inputs, every body follows the track rigidly and the
        // suspension deflections vanish.
        let v = thalys();
        let h = harmonic_response(&v, 1e-6, [Complex64::new(1.0, 0.0); 4]);
        assert!((h.q[dof::ZC] - 1.0).norm() < 1e-9);
        assert!(h.q[dof::THC].norm() < 1e-9);
        assert!(h.secondary_stroke.iter().all(|d| d.norm() < 1e-9));
        assert!(h.primary_stroke.iter().all(|d| d.norm() < 1e-9));
    }

    #[test]
    fn pure_pitch_input_excites_no_bounce() {
        // Block structure (SPEC §1): a front/rear antisymmetric input drives only the pitch pair.
        let v = thalys();
        let one = Complex64::new(1.0, 0.0);
        let h = harmonic_response(&v, 2.0, [one, one, -one, -one]);
        assert!(h.q[dof::ZC].norm() < 1e-12 * h.q[dof::THC].norm() * v.l_c);
        assert!(h.q[dof::THB1].norm() < 1e-12);
    }

    fn flexible_thalys() -> Vehicle {
        thalys().with_flex(Some(crate::model::flex::BodyFlex { length_m: 25.5, bending_hz: 10.0, damping_ratio: 0.02 }))
    }

    #[test]
    fn flexible_body_quasi_static_limit_follows_the_track() {
        // Closed form: as ω → 0 with equal inputs the whole vehicle follows the track; the body
        // does not bend (q_b → 0) and every deflection vanishes.
        let v = flexible_thalys();
        let h = harmonic_response(&v, 1e-6, [Complex64::new(1.0, 0.0); 4]);
        assert!((h.q[dof::ZC] - 1.0).norm() < 1e-9);
        assert!(h.q_b.norm() < 1e-9);
        assert!(h.secondary_stroke.iter().chain(&h.primary_stroke).all(|d| d.norm() < 1e-9));
    }

    #[test]
    fn pure_pitch_input_does_not_bend_the_body() {
        // SPEC §9 "Structure": q_b couples only with z_c and z̄_b, so an antisymmetric input
        // (front/rear opposite) leaves the bending coordinate and the centre at rest.
        let v = flexible_thalys();
        let one = Complex64::new(1.0, 0.0);
        let h = harmonic_response(&v, 9.0, [one, one, -one, -one]);
        assert!(h.q_b.norm() < 1e-12 * h.q[dof::THC].norm() * v.l_c);
        assert!(h.accel[0].norm() < 1e-12 * h.accel[1].norm());
        // The ends see the pitch only: a(±L/2) = ∓ω² (L/2) θ_c.
        let w2 = (2.0 * std::f64::consts::PI * 9.0f64).powi(2);
        let want = -h.q[dof::THC] * (12.75 * w2);
        assert!((h.accel_ends[0] - want).norm() < 1e-9 * want.norm());
        assert!((accel_at_on(&v, &h, 9.0, 12.75) - want).norm() < 1e-9 * want.norm());
    }

    #[test]
    fn a_very_stiff_body_gives_the_rigid_response() {
        // SPEC §9: rigid limit f_b → ∞. At f_b = 1e6 Hz the bending coordinate is O((f/f_b)²).
        let mut v = flexible_thalys();
        v.flex.as_mut().unwrap().bending_hz = 1e6;
        for &f in &[0.7, 1.7, 9.1, 40.0] {
            let inputs = delay_phasors(&v, f, 83.33);
            let (r, g) = (harmonic_response(&thalys(), f, inputs), harmonic_response(&v, f, inputs));
            for p in 0..3 {
                assert!(rel(r.accel[p], g.accel[p], r.accel[p].norm()) < 1e-6, "accel {p} at {f} Hz");
            }
            for j in 0..2 {
                let n = r.secondary_stroke[j].norm();
                assert!(rel(r.secondary_stroke[j], g.secondary_stroke[j], n) < 1e-6, "stroke {j} at {f} Hz");
            }
        }
    }
}
