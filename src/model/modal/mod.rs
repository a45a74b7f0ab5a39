//! Modal analysis of the vehicle (SPEC §1 "Modal analysis"): undamped natural frequencies from
//! `K φ = ω² M φ` and damped modes from the eigenvalues of the first-order system, each labelled
//! by the body share of its (displacement) eigenvector.
//!
//! A symmetric vehicle is analysed block by block (bounce pair, pitch pair, two bogie-pitch
//! scalars, see [`Vehicle::blocks`]) in closed form: a quadratic in ω² per 2×2 block for the
//! undamped problem, and for the damped problem the real quartic `det(λ²M + λC + K) = 0` of
//! each pair (Ferrari's method through the real resolvent cubic, each root polished by Newton
//! steps on the quartic) and a quadratic per scalar. No general eigen-decomposition, no heap
//! allocation beyond the two output vectors: the whole [`modes`] must cost at most 2 µs
//! (`cargo bench --bench modal` measures about 0.6 µs).
//!
//! A symmetric vehicle with a flexible body (SPEC §9, [`Vehicle::blocks_flex`]) replaces the
//! bounce pair by the bounce triple (z_c, z̄_b, q_b): its undamped modes from the 3×3 symmetric
//! eigenproblem, its damped ones from the eigenvalues of its 6×6 first-order matrix polished by
//! Newton steps on `det(λ²M + λC + K)`; an asymmetric flexible vehicle goes through
//! [`modes_general7`].
//!
//! A vehicle whose elements differ ([`Vehicle::blocks`] is `None`) goes through
//! [`modes_general`]: the symmetric eigenproblem of `M^{-1/2} K M^{-1/2}` for the undamped modes
//! and the complex eigenvalues of the (balanced) 12×12 state matrix for the damped ones, with
//! eigenvectors from the null space of `λ²M + λC + K`; modes are labelled there by their
//! dominant kinetic-energy share.
//!
//! With SPEC §10's suspension elements (damper end stiffness, air-spring reservoir) the damped
//! table comes from the first-order system with one state per series branch
//! ([`Vehicle::first_order`]): the eigenvalues of its balanced state matrix, each refined as a
//! root of `det D(s)`, `D(s) = s²M + Σ_e z_e(s) g_e g_eᵀ` (+ the bending diagonal), and labelled
//! by the displacement part of its eigenvector (the null vector of `D(λ)`) with the labels
//! above; a mode whose energy sits mostly in the series springs also names that branch
//! ([`DampedMode::branch`]). The undamped table keeps the static stiffnesses k_1z, k_2z (the
//! ideal vehicle's table, [`Modes::undamped_static`]).

use super::{Block1, Block2, Block3, ElementOptions, FlexBlocks, Mat6, Suspension, Vehicle};
use nalgebra::{Complex, Matrix3, SMatrix, SVector, SymmetricEigen};
use std::f64::consts::PI;

pub mod eigen;
mod roots;

use roots::{newton_complex, quadratic, quartic_roots};

/// The mode labels (`kind` of [`UndampedMode`] and [`DampedMode`]), SPEC §1.
pub mod kind {
    /// Bounce pair, body share > 0.5.
    pub const BODY_BOUNCE: &str = "body bounce";
    /// Bounce pair, body share ≤ 0.5.
    pub const BOGIE_BOUNCE_IN_PHASE: &str = "bogie bounce in-phase";
    /// Pitch pair, body share > 0.5.
    pub const BODY_PITCH: &str = "body pitch";
    /// Pitch pair, body share ≤ 0.5.
    pub const BOGIE_BOUNCE_ANTI_PHASE: &str = "bogie bounce anti-phase";
    /// Front bogie pitch scalar.
    pub const BOGIE_PITCH_FRONT: &str = "bogie pitch front";
    /// Rear bogie pitch scalar.
    pub const BOGIE_PITCH_REAR: &str = "bogie pitch rear";
    /// The flexible body's first bending mode (SPEC §9): the bending coordinate holds the
    /// largest share of the M-weighted |φ|².
    pub const BODY_BENDING: &str = "body bending";
}

/// The series branches of SPEC §10 that [`DampedMode::branch`] names.
pub mod branch {
    /// The primary dampers on their end bushes (`k1s` in series with `c1z`).
    pub const PRIMARY_DAMPER: &str = "primary damper bushes (k1s)";
    /// The secondary dampers on their end bushes (`k2s` in series with `c2z`).
    pub const SECONDARY_DAMPER: &str = "secondary damper bushes (k2s)";
    /// The air-spring reservoir behind its orifice (`k2r` in series with `c2r`).
    pub const RESERVOIR: &str = "air-spring reservoir (k2r, c2r)";
}

/// `|Im λ| ≤ OVERDAMPED_TOL·|λ|` makes an eigenvalue real (SPEC §1).
const OVERDAMPED_TOL: f64 = 1e-9;

type C64 = Complex<f64>;

/// One undamped natural mode (`K φ = ω² M φ` of its block).
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct UndampedMode {
    /// Label (one of the [`kind`] constants).
    pub kind: &'static str,
    /// Natural frequency ω/2π \[Hz\].
    pub freq_hz: f64,
    /// Body share of the mode's kinetic energy, `m_1 φ_1² / (m_1 φ_1² + m_2 φ_2²)` over the
    /// block's two coordinates (over all six on [`modes_general`]; 0 for bogie pitch) [-].
    pub body_share: f64,
}

/// One damped mode: a complex eigenvalue λ (Im λ > 0, its conjugate not listed) or a real one.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct DampedMode {
    /// Label (one of the [`kind`] constants), from this entry's own body share.
    pub kind: &'static str,
    /// Undamped-equivalent frequency |λ|/2π \[Hz\].
    pub freq_hz: f64,
    /// Damped frequency Im λ/2π \[Hz\] (0 for a real λ).
    pub damped_freq_hz: f64,
    /// Damping ratio −Re λ/|λ| [-] (1 for a real, stable λ).
    pub damping_ratio: f64,
    /// True when λ is real (`|Im λ| ≤ 1e-9 |λ|`): the entry does not oscillate.
    pub overdamped: bool,
    /// Body share `m_1|φ_1|² / (m_1|φ_1|² + m_2|φ_2|²)` of the displacement eigenvector over
    /// the block's two coordinates (over all six on [`modes_general`]; 0 for bogie pitch) [-].
    pub body_share: f64,
    /// With SPEC §10's elements: the series branch ([`branch`]) whose spring holds the largest
    /// share of the mode's energy, when the series springs together hold more than half of it
    /// (the relaxation roots of a damper on its bushes or of the reservoir behind its orifice;
    /// the `kind` still names the coordinates that move, SPEC §10). `None` without elements and
    /// for the modes of the masses and parallel springs.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub branch: Option<&'static str>,
}

/// The modal analysis of one vehicle.
#[derive(Debug, Clone, Default, PartialEq, serde::Serialize)]
pub struct Modes {
    /// The undamped modes (six, seven with the bending coordinate), ascending `freq_hz`.
    pub undamped: Vec<UndampedMode>,
    /// Every damped eigenvalue (complex pairs once, real roots each), ascending `freq_hz`.
    pub damped: Vec<DampedMode>,
    /// True with SPEC §10's elements: the undamped table uses the static stiffnesses k_1z, k_2z
    /// (the series branches are not in `K φ = ω² M φ`), the damped one the full first-order
    /// system ([`Modes::undamped_note`] says so in words). Not serialised when false.
    #[serde(skip_serializing_if = "std::ops::Not::not")]
    pub undamped_static: bool,
}

fn is_bounce_kind(k: &str) -> bool {
    k == kind::BODY_BOUNCE || k == kind::BOGIE_BOUNCE_IN_PHASE
}

impl DampedMode {
    /// The eigenvalue λ [rad/s] of this entry (Im λ ≥ 0).
    pub fn eigenvalue(&self) -> Complex<f64> {
        let abs = 2.0 * PI * self.freq_hz;
        Complex::new(-self.damping_ratio * abs, 2.0 * PI * self.damped_freq_hz)
    }
}

impl Modes {
    /// The undamped body-bounce frequency \[Hz\] (SPEC §1: the one used for constraints and
    /// tables): the bounce-pair entry with the largest body share. NaN only when no entry is
    /// labelled as a bounce mode (possible only on the general path of a strongly asymmetric
    /// vehicle).
    pub fn body_bounce_hz(&self) -> f64 {
        self.undamped
            .iter()
            .filter(|m| is_bounce_kind(m.kind))
            .max_by(|a, b| a.body_share.total_cmp(&b.body_share))
            .map_or(f64::NAN, |m| m.freq_hz)
    }

    /// "The damped body bounce" of SPEC §1: the oscillating bounce-pair entry with the largest
    /// body share, else the real bounce-pair root with the largest share; `None` when there is
    /// no bounce-pair entry.
    pub fn damped_body_bounce(&self) -> Option<&DampedMode> {
        let best = |oscillating: bool| {
            self.damped
                .iter()
                .filter(|m| is_bounce_kind(m.kind) && m.overdamped != oscillating)
                .max_by(|a, b| a.body_share.total_cmp(&b.body_share))
        };
        best(true).or_else(|| best(false))
    }

    /// The coupled bending mode of a flexible body (SPEC §9): the oscillating damped entry
    /// labelled "body bending" (the one with the largest body share), else the real one with
    /// the largest share; `None` for a rigid body.
    pub fn damped_bending(&self) -> Option<&DampedMode> {
        let best = |oscillating: bool| {
            self.damped
                .iter()
                .filter(|m| m.kind == kind::BODY_BENDING && m.overdamped != oscillating)
                .max_by(|a, b| a.body_share.total_cmp(&b.body_share))
        };
        best(true).or_else(|| best(false))
    }

    /// The note reports print beside the undamped table with SPEC §10's elements (`None`
    /// without them).
    pub fn undamped_note(&self) -> Option<&'static str> {
        self.undamped_static.then_some(
            "undamped frequencies with the static stiffnesses k1z, k2z (SPEC 10); the damper end \
             stiffnesses and the air-spring reservoir act in the damped table",
        )
    }

    /// The largest |λ| over all damped entries [rad/s] (0 when there are none).
    pub fn eigenvalues_max_abs(&self) -> f64 {
        self.damped.iter().map(|m| 2.0 * PI * m.freq_hz).fold(0.0, f64::max)
    }

    /// The largest Re λ over all damped entries [1/s] (−∞ when there are none); negative for a
    /// stable vehicle.
    pub fn max_real_part(&self) -> f64 {
        self.damped.iter().map(|m| m.eigenvalue().re).fold(f64::NEG_INFINITY, f64::max)
    }
}

/// The modal analysis of SPEC §1 for a validated vehicle (every parameter > 0): the block path
/// for a symmetric vehicle, [`modes_general`] otherwise; for a flexible body (SPEC §9) the
/// bounce-triple block path when symmetric, [`modes_general7`] otherwise; with SPEC §10's
/// elements the first-order system with the branch states (module docs; any vehicle).
pub fn modes(vehicle: &Vehicle) -> Modes {
    if !vehicle.elements.is_ideal() {
        return modes_elements(vehicle);
    }
    if vehicle.flex.is_some() {
        return match vehicle.blocks_flex() {
            Some(fb) => modes_flex(&fb),
            None => modes_general7(vehicle),
        };
    }
    let Some(blocks) = vehicle.blocks() else {
        return modes_general(vehicle);
    };
    // 6 undamped; damped at most 4 + 4 real roots for the pairs and 2 + 2 for the scalars.
    let mut undamped = Vec::with_capacity(6);
    let mut damped = Vec::with_capacity(12);
    push_pair(&blocks.bounce, kind::BODY_BOUNCE, kind::BOGIE_BOUNCE_IN_PHASE, &mut undamped, &mut damped);
    push_pair(&blocks.pitch, kind::BODY_PITCH, kind::BOGIE_BOUNCE_ANTI_PHASE, &mut undamped, &mut damped);
    push_bogie_pitch(&blocks.bogie_pitch, &mut undamped, &mut damped);
    sort_by_freq(&mut undamped, |m| m.freq_hz);
    sort_by_freq(&mut damped, |m| m.freq_hz);
    Modes { undamped, damped, undamped_static: false }
}

/// The undamped and damped entries of one 2×2 block, labelled `body` when the body share
/// exceeds 0.5, else `bogie`.
fn push_pair(
    b: &Block2,
    body: &'static str,
    bogie: &'static str,
    undamped: &mut Vec<UndampedMode>,
    damped: &mut Vec<DampedMode>,
) {
    let label = |share: f64| if share > 0.5 { body } else { bogie };
    for (omega2, share) in undamped_pair(b) {
        undamped.push(UndampedMode { kind: label(share), freq_hz: omega2.sqrt() / (2.0 * PI), body_share: share });
    }
    for lambda in pair_eigenvalues(b) {
        if let Some(lambda) = reported(lambda) {
            let share = pair_damped_share(b, lambda);
            damped.push(damped_mode(label(share), lambda, share));
        }
    }
}

/// The entries of the two (identical) bogie-pitch scalars, front before rear.
fn push_bogie_pitch(bp: &Block1, undamped: &mut Vec<UndampedMode>, damped: &mut Vec<DampedMode>) {
    for name in [kind::BOGIE_PITCH_FRONT, kind::BOGIE_PITCH_REAR] {
        undamped.push(UndampedMode { kind: name, freq_hz: (bp.k / bp.m).sqrt() / (2.0 * PI), body_share: 0.0 });
        for lambda in scalar_eigenvalues(bp) {
            if let Some(lambda) = reported(lambda) {
                damped.push(damped_mode(name, lambda, 0.0));
            }
        }
    }
}

/// The block path of a symmetric vehicle with a flexible body (SPEC §9 "Structure"): the bounce
/// triple (z_c, z̄_b, q_b) from its 3×3 symmetric eigenproblem (undamped) and the eigenvalues
/// of its 6×6 first-order matrix, each Newton-polished on `det(λ²M + λC + K)` (damped); the
/// pitch pair and the bogie-pitch scalars as on the rigid block path. Labels by the rule of
/// [`modes_general7`].
fn modes_flex(fb: &FlexBlocks) -> Modes {
    let mut undamped = Vec::with_capacity(7);
    let mut damped = Vec::with_capacity(14);
    let t = &fb.bounce;
    for (omega2, a) in undamped_triple(t) {
        let (kind, body_share) = triple_label(t, a);
        undamped.push(UndampedMode { kind, freq_hz: omega2.max(0.0).sqrt() / (2.0 * PI), body_share });
    }
    for lambda in triple_eigenvalues(t) {
        let (kind, share) = triple_label(t, triple_damped_weights(t, lambda));
        damped.push(damped_mode(kind, lambda, share));
    }
    push_pair(&fb.pitch, kind::BODY_PITCH, kind::BOGIE_BOUNCE_ANTI_PHASE, &mut undamped, &mut damped);
    push_bogie_pitch(&fb.bogie_pitch, &mut undamped, &mut damped);
    sort_by_freq(&mut undamped, |m| m.freq_hz);
    sort_by_freq(&mut damped, |m| m.freq_hz);
    Modes { undamped, damped, undamped_static: false }
}

/// Label and body share of a bounce-triple mode from `a_i = |φ_i|²` (masses m_c, 2m_b, μm_c):
/// "body bending" when the bending coordinate holds the largest energy share, else body bounce
/// (body share of z_c over z_c and z̄_b > 0.5) or bogie bounce in-phase; the share counts
/// bounce and bending, as [`modes_general7`].
fn triple_label(t: &Block3, a: [f64; 3]) -> (&'static str, f64) {
    let e = [t.m[0] * a[0], t.m[1] * a[1], t.m[2] * a[2]];
    let share = (e[0] + e[2]) / (e[0] + e[1] + e[2]);
    let kind = if e[2] >= e[0] && e[2] >= e[1] {
        kind::BODY_BENDING
    } else if e[0] / (e[0] + e[1]) > 0.5 {
        kind::BODY_BOUNCE
    } else {
        kind::BOGIE_BOUNCE_IN_PHASE
    };
    (kind, share)
}

/// The three `(ω², |φ_i|²)` of `K φ = ω² M φ` for the bounce triple (symmetric eigenproblem of
/// `M^{-1/2} K M^{-1/2}`), in nalgebra's order.
fn undamped_triple(t: &Block3) -> [(f64, [f64; 3]); 3] {
    let s = t.m.map(|m| 1.0 / m.sqrt());
    let k = Block3::full(&t.k);
    let kt = Matrix3::from_fn(|i, j| k[i][j] * s[i] * s[j]);
    let eig = SymmetricEigen::new(kt);
    [0, 1, 2].map(|c| (eig.eigenvalues[c], [0, 1, 2].map(|r| (eig.eigenvectors[(r, c)] * s[r]).powi(2))))
}

/// `D(λ) = λ²M + λC + K` of the bounce triple and its derivative `2λM + C`.
fn triple_dynamic(t: &Block3, lambda: C64) -> ([[C64; 3]; 3], [[C64; 3]; 3]) {
    let (k, c) = (Block3::full(&t.k), Block3::full(&t.c));
    let mut d = [[C64::new(0.0, 0.0); 3]; 3];
    let mut dd = d;
    for i in 0..3 {
        for j in 0..3 {
            let m = if i == j { t.m[i] } else { 0.0 };
            d[i][j] = lambda * lambda * m + lambda * c[i][j] + k[i][j];
            dd[i][j] = lambda * (2.0 * m) + c[i][j];
        }
    }
    (d, dd)
}

/// The cofactor matrix of a 3×3 complex matrix (its transpose is the adjugate).
fn cofactors(d: &[[C64; 3]; 3]) -> [[C64; 3]; 3] {
    let mut cof = [[C64::new(0.0, 0.0); 3]; 3];
    for (i, row) in cof.iter_mut().enumerate() {
        let (i1, i2) = ((i + 1) % 3, (i + 2) % 3);
        for (j, x) in row.iter_mut().enumerate() {
            let (j1, j2) = ((j + 1) % 3, (j + 2) % 3);
            *x = d[i1][j1] * d[i2][j2] - d[i1][j2] * d[i2][j1];
        }
    }
    cof
}

/// `det D(λ)` and its derivative `Σ cof_ij D'_ij` (Jacobi's formula).
fn triple_det(t: &Block3, lambda: C64) -> (C64, C64) {
    let (d, dd) = triple_dynamic(t, lambda);
    let cof = cofactors(&d);
    let det = d[0][0] * cof[0][0] + d[0][1] * cof[0][1] + d[0][2] * cof[0][2];
    let mut ddet = C64::new(0.0, 0.0);
    for i in 0..3 {
        for j in 0..3 {
            ddet += cof[i][j] * dd[i][j];
        }
    }
    (det, ddet)
}

/// The reported damped eigenvalues of the bounce triple: the eigenvalues of its balanced 6×6
/// first-order matrix `[[0, I], [−M⁻¹K, −M⁻¹C]]` (pairs once with Im λ > 0, real roots with
/// Im = 0), each polished by Newton steps on `det(λ²M + λC + K)` (a step kept only when it
/// reduces |det|; the Schur value kept when the polish would move it by more than 1e-6 |λ|).
fn triple_eigenvalues(t: &Block3) -> Vec<C64> {
    let (k, c) = (Block3::full(&t.k), Block3::full(&t.c));
    let mut a = SMatrix::<f64, 6, 6>::zeros();
    for i in 0..3 {
        a[(i, i + 3)] = 1.0;
        for j in 0..3 {
            a[(i + 3, j)] = -k[i][j] / t.m[i];
            a[(i + 3, j + 3)] = -c[i][j] / t.m[i];
        }
    }
    nalgebra::linalg::balancing::balance_parlett_reinsch(&mut a);
    let mut out = Vec::with_capacity(6);
    for lambda0 in eigen::eigenvalues(&a).iter() {
        let Some(lambda0) = reported(*lambda0) else {
            continue;
        };
        let mut x = newton_complex(lambda0, lambda0.im == 0.0, |x| triple_det(t, x));
        if !(x.re.is_finite() && x.im.is_finite()) || (x - lambda0).norm() > 1e-6 * lambda0.norm() {
            x = lambda0;
        }
        out.push(x);
    }
    out
}

/// `|φ_i|²` of the damped bounce-triple mode at λ: φ spans the null space of the complex
/// symmetric `D(λ)`, the (bilinear) cross product of its two rows with the largest such product.
fn triple_damped_weights(t: &Block3, lambda: C64) -> [f64; 3] {
    let (d, _) = triple_dynamic(t, lambda);
    let cross =
        |a: &[C64; 3], b: &[C64; 3]| [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]];
    let norm = |v: &[C64; 3]| v.iter().map(|z| z.norm_sqr()).sum::<f64>();
    let cands = [cross(&d[0], &d[1]), cross(&d[0], &d[2]), cross(&d[1], &d[2])];
    let best = cands.iter().max_by(|a, b| norm(a).total_cmp(&norm(b))).expect("three candidates");
    best.map(|z| z.norm_sqr())
}

/// Stable insertion sort by ascending key (the vectors hold at most a dozen entries; no
/// allocation, ties keep their order: front before rear).
fn sort_by_freq<T>(v: &mut [T], key: impl Fn(&T) -> f64) {
    for i in 1..v.len() {
        let mut j = i;
        while j > 0 && key(&v[j - 1]) > key(&v[j]) {
            v.swap(j - 1, j);
            j -= 1;
        }
    }
}

/// The eigenvalue to report for `lambda`, or `None` for the conjugate of a listed one: a pair
/// is listed once with Im λ > 0; a λ with `|Im λ| ≤ 1e-9|λ|` is real and listed as `Re λ`.
fn reported(lambda: C64) -> Option<C64> {
    let tol = OVERDAMPED_TOL * lambda.norm_sqr().sqrt();
    if lambda.im > tol {
        Some(lambda)
    } else if lambda.im < -tol {
        None
    } else {
        Some(C64::new(lambda.re, 0.0))
    }
}

fn damped_mode(kind: &'static str, lambda: C64, body_share: f64) -> DampedMode {
    let abs = lambda.norm_sqr().sqrt();
    DampedMode {
        kind,
        freq_hz: abs / (2.0 * PI),
        damped_freq_hz: lambda.im / (2.0 * PI),
        damping_ratio: -lambda.re / abs,
        overdamped: lambda.im.abs() <= OVERDAMPED_TOL * abs,
        body_share,
        branch: None,
    }
}

/// Body share `m_1 a_1 / (m_1 a_1 + m_2 a_2)` with `a_i = |φ_i|²`.
fn share(m: [f64; 2], a1: f64, a2: f64) -> f64 {
    let e1 = m[0] * a1;
    e1 / (e1 + m[1] * a2)
}

/// The undamped body-bounce frequency [Hz] alone, without the rest of the modal table: the
/// same number as `modes(vehicle).body_bounce_hz()` (the bounce-pair entry with the larger
/// body share), from the bounce block's closed-form quadratic when the vehicle is symmetric,
/// from the bounce triple's 3×3 eigenproblem for a symmetric flexible body (SPEC §9); with SPEC
/// §10's elements that of the ideal vehicle (the undamped table uses the static stiffnesses).
/// Used by the bounce-frequency constraint, which is evaluated thousands of times per run.
pub fn body_bounce_hz(vehicle: &Vehicle) -> f64 {
    if !vehicle.elements.is_ideal() {
        // SPEC §10: the undamped table uses the static stiffnesses (the ideal vehicle's).
        return body_bounce_hz(&without_elements(vehicle));
    }
    if vehicle.flex.is_some() {
        // The undamped bounce-kind entry of the bounce triple with the largest body share
        // (the same entries and the same rule as `modes(vehicle).body_bounce_hz()`).
        return match vehicle.blocks_flex() {
            Some(fb) => undamped_triple(&fb.bounce)
                .into_iter()
                .map(|(omega2, a)| (omega2, triple_label(&fb.bounce, a)))
                .filter(|(_, (k, _))| is_bounce_kind(k))
                .max_by(|a, b| a.1 .1.total_cmp(&b.1 .1))
                .map_or(f64::NAN, |(omega2, _)| omega2.max(0.0).sqrt() / (2.0 * PI)),
            None => modes(vehicle).body_bounce_hz(),
        };
    }
    match vehicle.blocks() {
        Some(b) => {
            let [lo, hi] = undamped_pair(&b.bounce);
            let (omega2, _) = if hi.1 > lo.1 { hi } else { lo };
            omega2.sqrt() / (2.0 * PI)
        }
        None => modes(vehicle).body_bounce_hz(),
    }
}

/// The two `(ω², body share)` of `K φ = ω² M φ` for a 2×2 block, ascending ω².
fn undamped_pair(b: &Block2) -> [(f64, f64); 2] {
    let [m1, m2] = b.m;
    let [k11, k12, k22] = b.k;
    // m1 m2 s² − (k11 m2 + k22 m1) s + (k11 k22 − k12²) = 0; the discriminant is a sum of
    // squares, so no cancellation; the small root from the product of the roots.
    let tr = k11 * m2 + k22 * m1;
    let disc = (k11 * m2 - k22 * m1).powi(2) + 4.0 * m1 * m2 * k12 * k12;
    let s_hi = (tr + disc.sqrt()) / (2.0 * m1 * m2);
    let s_lo = (k11 * k22 - k12 * k12) / (m1 * m2 * s_hi);
    [s_lo, s_hi].map(|s| {
        // (K − s M) φ = 0: φ from whichever row has the larger entries.
        let (a, c) = (k11 - s * m1, k22 - s * m2);
        let (p1, p2) = if a.abs() >= c.abs() { (k12, a) } else { (c, k12) };
        (s, share(b.m, p1 * p1, p2 * p2))
    })
}

/// Body share of the damped pair mode at λ: φ from the null space of `λ²M + λC + K`.
fn pair_damped_share(b: &Block2, lambda: C64) -> f64 {
    let l2 = lambda * lambda;
    let d11 = l2 * b.m[0] + lambda * b.c[0] + b.k[0];
    let d12 = lambda * b.c[1] + b.k[1];
    let d22 = l2 * b.m[1] + lambda * b.c[2] + b.k[2];
    // Rows (d11, d12) and (d12, d22): φ ⟂ the row with the larger entries.
    let r1 = d11.norm_sqr() + d12.norm_sqr();
    let r2 = d22.norm_sqr() + d12.norm_sqr();
    let (p1, p2) = if r1 >= r2 { (d12, d11) } else { (d22, d12) };
    share(b.m, p1.norm_sqr(), p2.norm_sqr())
}

/// The four roots of `det(λ²M + λC + K) = 0` of a 2×2 block [rad/s]; real roots have Im = 0,
/// complex ones come as exact conjugate pairs.
pub(crate) fn pair_eigenvalues(b: &Block2) -> [C64; 4] {
    let [m1, m2] = b.m;
    let [c11, c12, c22] = b.c;
    let [k11, k12, k22] = b.k;
    // (m1λ² + c11λ + k11)(m2λ² + c22λ + k22) − (c12λ + k12)².
    let a4 = m1 * m2;
    let a3 = m1 * c22 + c11 * m2;
    let a2 = m1 * k22 + c11 * c22 + k11 * m2 - c12 * c12;
    let a1 = c11 * k22 + k11 * c22 - 2.0 * c12 * k12;
    let a0 = k11 * k22 - k12 * k12;
    quartic_roots(a4, a3, a2, a1, a0)
}

/// The two roots of `m λ² + c λ + k = 0` [rad/s] (real roots with Im = 0).
pub(crate) fn scalar_eigenvalues(b: &Block1) -> [C64; 2] {
    let (re, im) = quadratic(b.c / b.m, b.k / b.m);
    [C64::new(re[0], im), C64::new(re[1], -im)]
}

/// Kinetic-energy weights of the six label groups of a displacement vector `φ`:
/// `[m_c|z_c|², I_c|θ_c|², 2m_b|z̄_b|², 2m_b|δ|², I_b|θ_b1|², I_b|θ_b2|²]` with
/// `z̄_b = (z_b1 + z_b2)/2`, `δ = (z_b1 − z_b2)/2` (they add up to `Σ m_i|φ_i|²`).
fn energy_groups(v: &Vehicle, phi: &SVector<C64, 6>) -> [f64; 6] {
    let mean = (phi[2] + phi[4]) * 0.5;
    let half_diff = (phi[2] - phi[4]) * 0.5;
    [
        v.m_c * phi[0].norm_sqr(),
        v.i_c * phi[1].norm_sqr(),
        2.0 * v.m_b * mean.norm_sqr(),
        2.0 * v.m_b * half_diff.norm_sqr(),
        v.i_b * phi[3].norm_sqr(),
        v.i_b * phi[5].norm_sqr(),
    ]
}

/// Label and body share from the energy groups: body when the body's share exceeds 0.5 (bounce
/// or pitch by the larger of the two), otherwise the largest bogie group.
fn label_general(e: [f64; 6]) -> (&'static str, f64) {
    let total: f64 = e.iter().sum();
    let body = (e[0] + e[1]) / total;
    if body > 0.5 {
        return (if e[0] >= e[1] { kind::BODY_BOUNCE } else { kind::BODY_PITCH }, body);
    }
    let names =
        [kind::BOGIE_BOUNCE_IN_PHASE, kind::BOGIE_BOUNCE_ANTI_PHASE, kind::BOGIE_PITCH_FRONT, kind::BOGIE_PITCH_REAR];
    let mut best = 0;
    for i in 1..4 {
        if e[2 + i] > e[2 + best] {
            best = i;
        }
    }
    (names[best], body)
}

/// An eigenvalue `lambda0` of the first-order system refined with its eigenvector φ: D(λ) is
/// complex symmetric, so the two-sided Rayleigh functional φᵀ D(μ) φ = qa μ² + qb μ + qc = 0
/// has a root μ within O(|δφ|²) of λ; the root nearer `lambda0` is taken unless it is not finite
/// or moved by more than 1e-6 |λ| (then `lambda0` stays). A real `lambda0` stays real.
fn rayleigh_refined(lambda0: C64, qa: C64, qb: C64, qc: C64) -> C64 {
    let root = (qb * qb - qa * qc * 4.0).sqrt();
    let cands = [(-qb + root) / (qa * 2.0), (-qb - root) / (qa * 2.0)];
    let mut lambda = if (cands[0] - lambda0).norm() <= (cands[1] - lambda0).norm() { cands[0] } else { cands[1] };
    if !(lambda.re.is_finite() && lambda.im.is_finite()) || (lambda - lambda0).norm() > 1e-6 * lambda0.norm() {
        lambda = lambda0;
    }
    if lambda0.im == 0.0 {
        lambda.im = 0.0;
    }
    lambda
}

/// The general M-C-K path (used by [`modes`] when the vehicle is not symmetric; public so the
/// block path can be checked against it). Undamped modes from the symmetric eigenproblem
/// `M^{-1/2} K M^{-1/2}`, damped ones from the complex eigenvalues of the balanced 12×12 state
/// matrix, each with its eigenvector from the null space of `λ²M + λC + K`, refined by the
/// two-sided Rayleigh functional. Labels by the dominant kinetic-energy share (see
/// [`kind`]); for equal front and rear bogies the front/rear label of the double bogie-pitch
/// root is arbitrary.
pub fn modes_general(vehicle: &Vehicle) -> Modes {
    let m = vehicle.mass_matrix();
    let (k, c, _, _) = vehicle.mck();
    let inv_sqrt_m = m.diagonal().map(|x| 1.0 / x.sqrt());
    let k_tilde = Mat6::from_fn(|i, j| k[(i, j)] * inv_sqrt_m[i] * inv_sqrt_m[j]);
    let eig = SymmetricEigen::new(k_tilde);
    let mut undamped = Vec::with_capacity(6);
    for i in 0..6 {
        let phi = SVector::<C64, 6>::from_fn(|r, _| C64::new(eig.eigenvectors[(r, i)] * inv_sqrt_m[r], 0.0));
        let (kind, body_share) = label_general(energy_groups(vehicle, &phi));
        undamped.push(UndampedMode { kind, freq_hz: eig.eigenvalues[i].max(0.0).sqrt() / (2.0 * PI), body_share });
    }

    let mut a = vehicle.state_space().0;
    nalgebra::linalg::balancing::balance_parlett_reinsch(&mut a);
    let to_c = |x: &Mat6| x.map(|v| C64::new(v, 0.0));
    let (mc, cc, kc) = (to_c(&m), to_c(&c), to_c(&k));
    let mut damped = Vec::with_capacity(12);
    for lambda0 in eigen::eigenvalues(&a).iter() {
        let Some(lambda0) = reported(*lambda0) else {
            continue;
        };
        let d: SMatrix<C64, 6, 6> = mc * (lambda0 * lambda0) + cc * lambda0 + kc;
        let svd = d.svd(false, true);
        let v_t = svd.v_t.expect("requested V^T");
        let phi: SVector<C64, 6> = v_t.row(5).transpose().map(|z| z.conj());
        let q = |x: &SMatrix<C64, 6, 6>| (phi.transpose() * x * phi)[0];
        let lambda = rayleigh_refined(lambda0, q(&mc), q(&cc), q(&kc));
        let (kind, share) = label_general(energy_groups(vehicle, &phi));
        damped.push(damped_mode(kind, lambda, share));
    }
    sort_by_freq(&mut undamped, |m| m.freq_hz);
    sort_by_freq(&mut damped, |m| m.freq_hz);
    Modes { undamped, damped, undamped_static: false }
}

/// Label and share of a 7-DOF displacement vector `φ` (q_b last, modal mass `m_qb`): as
/// [`label_general`], except that a mode whose bending coordinate holds the largest share of
/// `Σ m_i |φ_i|²` is [`kind::BODY_BENDING`]; the share counts bounce, pitch and bending.
fn label_flex(vehicle: &Vehicle, m_qb: f64, phi: &[C64]) -> (&'static str, f64) {
    let phi6 = SVector::<C64, 6>::from_fn(|r, _| phi[r]);
    let e6 = energy_groups(vehicle, &phi6);
    let eq = m_qb * phi[6].norm_sqr();
    let total: f64 = e6.iter().sum::<f64>() + eq;
    let share = (e6[0] + e6[1] + eq) / total;
    if e6.iter().all(|&e| eq >= e) {
        (kind::BODY_BENDING, share)
    } else {
        (label_general(e6).0, share)
    }
}

/// The same vehicle with ideal elements (the static stiffnesses and ideal dashpots of SPEC §1;
/// no reservoir, so no design c2r either).
fn without_elements(vehicle: &Vehicle) -> Vehicle {
    let suspension = Suspension { c2r: None, ..vehicle.suspension };
    Vehicle { elements: ElementOptions::default(), suspension, ..vehicle.clone() }
}

/// The modal analysis with SPEC §10's elements (module docs): the undamped table of the ideal
/// vehicle (static stiffnesses, [`Modes::undamped_static`]); the damped table from the
/// eigenvalues of the balanced first-order state matrix with the branch states, each refined
/// on `det D(s)` ([`crate::model::first_order::FirstOrder::refine_eigenvalue`]), labelled by its
/// displacement part (the rules of [`modes_general`] and [`modes_general7`]) and, when its
/// energy sits mostly in the series springs, by that branch ([`DampedMode::branch`]).
fn modes_elements(vehicle: &Vehicle) -> Modes {
    let undamped = modes(&without_elements(vehicle)).undamped;
    let fo = vehicle.first_order();
    let mut a = fo.a.clone();
    nalgebra::linalg::balancing::balance_parlett_reinsch(&mut a);
    let mut damped = Vec::with_capacity(fo.states());
    for lambda0 in eigen::eigenvalues(&a).iter() {
        let Some(lambda0) = reported(*lambda0) else {
            continue;
        };
        let lambda = fo.refine_eigenvalue(lambda0);
        let (_, phi) = fo.null_vector(lambda);
        let (kind, share) = if fo.n == 7 {
            label_flex(vehicle, fo.m[(6, 6)], phi.as_slice())
        } else {
            label_general(energy_groups(vehicle, &SVector::<C64, 6>::from_fn(|r, _| phi[r])))
        };
        let series = fo.series_energy_shares(lambda, &phi);
        let (i, top) = series.iter().enumerate().fold((0, 0.0), |b, (i, &e)| if e > b.1 { (i, e) } else { b });
        let branch = (series.iter().sum::<f64>() > 0.5 && top > 0.0)
            .then(|| [branch::PRIMARY_DAMPER, branch::SECONDARY_DAMPER, branch::RESERVOIR][i]);
        damped.push(DampedMode { branch, ..damped_mode(kind, lambda, share) });
    }
    sort_by_freq(&mut damped, |m| m.freq_hz);
    front_then_rear(&mut damped);
    Modes { undamped, damped, undamped_static: true }
}

/// Identical front and rear bogies give every bogie-pitch root twice, with a two-dimensional null
/// space whose basis (and so the front/rear label from the eigenvector) is arbitrary: two
/// neighbouring bogie-pitch entries within 1e-8 |λ| of each other are labelled front, then
/// rear (as on the block path).
fn front_then_rear(damped: &mut [DampedMode]) {
    let is_bp = |k: &str| k == kind::BOGIE_PITCH_FRONT || k == kind::BOGIE_PITCH_REAR;
    let mut i = 0;
    while i + 1 < damped.len() {
        let (a, b) = (damped[i].eigenvalue(), damped[i + 1].eigenvalue());
        if is_bp(damped[i].kind) && is_bp(damped[i + 1].kind) && (a - b).norm() <= 1e-8 * a.norm() {
            damped[i].kind = kind::BOGIE_PITCH_FRONT;
            damped[i + 1].kind = kind::BOGIE_PITCH_REAR;
            i += 2;
        } else {
            i += 1;
        }
    }
}

/// The general path of the 7-DOF flexible-body model (SPEC §9), as [`modes_general`]: undamped
/// modes from `M^{-1/2} K M^{-1/2}`, damped ones from the balanced 14×14 state matrix with
/// eigenvectors from the null space of `λ²M + λC + K`. Labels as [`modes_general`], except that a
/// mode whose bending coordinate holds the largest share of `Σ m_i |φ_i|²` (weights m_c, I_c,
/// m_b, I_b, μ m_c) is [`kind::BODY_BENDING`]; its `body_share` counts bounce, pitch and bending.
/// A rigid vehicle is passed on to [`modes_general`].
pub fn modes_general7(vehicle: &Vehicle) -> Modes {
    let Some((m, k, c, _, _)) = vehicle.mck7() else {
        return modes_general(vehicle);
    };
    type M7 = SMatrix<f64, 7, 7>;
    let inv_sqrt_m = m.diagonal().map(|x| 1.0 / x.sqrt());
    let k_tilde = M7::from_fn(|i, j| k[(i, j)] * inv_sqrt_m[i] * inv_sqrt_m[j]);
    let eig = SymmetricEigen::new(k_tilde);
    let label = |phi: &SVector<C64, 7>| label_flex(vehicle, m[(6, 6)], phi.as_slice());
    let mut undamped = Vec::with_capacity(7);
    for i in 0..7 {
        let phi = SVector::<C64, 7>::from_fn(|r, _| C64::new(eig.eigenvectors[(r, i)] * inv_sqrt_m[r], 0.0));
        let (kind, body_share) = label(&phi);
        undamped.push(UndampedMode { kind, freq_hz: eig.eigenvalues[i].max(0.0).sqrt() / (2.0 * PI), body_share });
    }
    let m_inv = M7::from_diagonal(&m.diagonal().map(|x| 1.0 / x));
    let mut a = SMatrix::<f64, 14, 14>::zeros();
    a.fixed_view_mut::<7, 7>(0, 7).copy_from(&M7::identity());
    a.fixed_view_mut::<7, 7>(7, 0).copy_from(&(-m_inv * k));
    a.fixed_view_mut::<7, 7>(7, 7).copy_from(&(-m_inv * c));
    nalgebra::linalg::balancing::balance_parlett_reinsch(&mut a);
    let to_c = |x: &M7| x.map(|v| C64::new(v, 0.0));
    let (mc, cc, kc) = (to_c(&m), to_c(&c), to_c(&k));
    let mut damped = Vec::with_capacity(14);
    for lambda0 in eigen::eigenvalues(&a).iter() {
        let Some(lambda0) = reported(*lambda0) else {
            continue;
        };
        let d: SMatrix<C64, 7, 7> = mc * (lambda0 * lambda0) + cc * lambda0 + kc;
        let svd = d.svd(false, true);
        let v_t = svd.v_t.expect("requested V^T");
        let phi: SVector<C64, 7> = v_t.row(6).transpose().map(|z| z.conj());
        let q = |x: &SMatrix<C64, 7, 7>| (phi.transpose() * x * phi)[0];
        let lambda = rayleigh_refined(lambda0, q(&mc), q(&cc), q(&kc));
        let (kind, share) = label(&phi);
        damped.push(damped_mode(kind, lambda, share));
    }
    sort_by_freq(&mut undamped, |m| m.freq_hz);
    sort_by_freq(&mut damped, |m| m.freq_hz);
    Modes { undamped, damped, undamped_static: false }
}

#[cfg(test)]
mod body_bounce_tests {
    use super::*;
    use crate::config::Train;

    #[test]
    fn closed_form_body_bounce_is_the_modal_tables_value() {
        // Same quadratic, same selection rule as the modal table: identical to the bit.
        for t in Train::all_builtin() {
            for f in [[1.0; 4], [0.25, 4.0, 4.0, 0.25], [4.0, 0.25, 0.25, 4.0], [0.3, 1.7, 2.2, 0.9]] {
                let v = t.vehicle.with_suspension(t.baseline().scaled(f));
                assert_eq!(body_bounce_hz(&v).to_bits(), modes(&v).body_bounce_hz().to_bits(), "{}", t.key);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::{ElementFactors, Suspension};
    use nalgebra::Matrix4;
    use proptest::prelude::*;

    /// A vehicle from the columns of SPEC §1.1 (2l_c and 2l_b as the table gives them).
    fn train(m_c: f64, i_c: f64, two_lc: f64, m_b: f64, i_b: f64, two_lb: f64, s: [f64; 4]) -> Vehicle {
        Vehicle {
            m_c,
            i_c,
            l_c: two_lc / 2.0,
            m_b,
            i_b,
            l_b: two_lb / 2.0,
            m_w: None,
            suspension: Suspension::from_array(s),
            factors: ElementFactors::default(),
            flex: None,
            elements: Default::default(),
        }
    }

    fn thalys() -> Vehicle {
        train(26721.0, 1.15e6, 18.7, 3261.0, 2870.0, 3.0, [2.09e6, 40e3, 2.45e6, 40e3])
    }
    fn ice3() -> Vehicle {
        train(49000.0, 2.576e6, 17.38, 2700.0, 3330.0, 2.5, [0.69e6, 54e3, 0.603e6, 29e3])
    }
    fn crh2() -> Vehicle {
        train(33200.0, 1.402e6, 17.5, 2600.0, 2600.0, 2.5, [1.176e6, 19.6e3, 0.1931e6, 98e3])
    }

    fn rel(a: f64, b: f64) -> f64 {
        (a - b).abs() / b.abs()
    }

    /// Σ (2 for an oscillating entry, 1 for a real one) per block kind group.
    fn weight(m: &DampedMode) -> usize {
        if m.overdamped {
            1
        } else {
            2
        }
    }

    fn block_counts(modes: &Modes) -> [usize; 4] {
        let mut n = [0; 4];
        for m in &modes.damped {
            let i = match m.kind {
                kind::BODY_BOUNCE | kind::BOGIE_BOUNCE_IN_PHASE => 0,
                kind::BODY_PITCH | kind::BOGIE_BOUNCE_ANTI_PHASE => 1,
                kind::BOGIE_PITCH_FRONT => 2,
                kind::BOGIE_PITCH_REAR => 3,
                other => panic!("unexpected label {other}"),
            };
            n[i] += weight(m);
        }
        n
    }

    /// Largest relative distance of a one-to-one nearest matching of two root sets, or ∞ when
    /// the sizes differ.
    fn set_distance(a: &[C64], b: &[C64]) -> f64 {
        if a.len() != b.len() {
            return f64::INFINITY;
        }
        let mut used = vec![false; b.len()];
        let mut worst: f64 = 0.0;
        for x in a {
            let (j, d) = b
                .iter()
                .enumerate()
                .filter(|(j, _)| !used[*j])
                .map(|(j, y)| (j, (x - y).norm()))
                .min_by(|p, q| p.1.total_cmp(&q.1))
                .expect("same length");
            used[j] = true;
            worst = worst.max(d / x.norm());
        }
        worst
    }

    fn damped_eigenvalues(m: &Modes) -> Vec<C64> {
        m.damped.iter().map(DampedMode::eigenvalue).collect()
    }

    /// The 4×4 first-order matrix `[[0, I], [−M⁻¹K, −M⁻¹C]]` of a 2×2 block.
    fn block_state_matrix(b: &Block2) -> Matrix4<f64> {
        let [m1, m2] = b.m;
        let [k11, k12, k22] = b.k;
        let [c11, c12, c22] = b.c;
        Matrix4::new(
            0.0,
            0.0,
            1.0,
            0.0, //
            0.0,
            0.0,
            0.0,
            1.0, //
            -k11 / m1,
            -k12 / m1,
            -c11 / m1,
            -c12 / m1, //
            -k12 / m2,
            -k22 / m2,
            -c12 / m2,
            -c22 / m2,
        )
    }

    fn quartic_vs_nalgebra(v: &Vehicle) -> f64 {
        let b = v.blocks().expect("symmetric");
        [b.bounce, b.pitch]
            .iter()
            .map(|blk| {
                let ours = pair_eigenvalues(blk);
                // Balancing (a diagonal similarity) keeps the eigenvalues and sharpens Schur.
                let mut a = block_state_matrix(blk);
                nalgebra::linalg::balancing::balance_parlett_reinsch(&mut a);
                let reference: Vec<C64> = a.complex_eigenvalues().iter().copied().collect();
                set_distance(&reference, &ours)
            })
            .fold(0.0, f64::max)
    }

    #[test]
    fn thalys_undamped_frequencies_match_spec_7() {
        // SPEC §7: 1.6819, 2.3515, 7.3018, 7.4435, 9.1108, 9.1108 Hz (4 digits → 0.02 % rel).
        let m = modes(&thalys());
        let spec = [1.6819, 2.3515, 7.3018, 7.4435, 9.1108, 9.1108];
        assert_eq!(m.undamped.len(), 6);
        for (got, want) in m.undamped.iter().zip(spec) {
            assert!(rel(got.freq_hz, want) < 2e-4, "{got:?} vs {want}");
        }
        assert_eq!(m.undamped[0].kind, kind::BODY_BOUNCE);
        assert_eq!(m.undamped[1].kind, kind::BODY_PITCH);
        assert_eq!(m.undamped[4].kind, kind::BOGIE_PITCH_FRONT);
        assert_eq!(m.undamped[5].kind, kind::BOGIE_PITCH_REAR);
        assert!(rel(m.body_bounce_hz(), 1.6819) < 2e-4);
    }

    #[test]
    fn thalys_damped_body_bounce_matches_spec_7() {
        // SPEC §7: damped body bounce 1.6821 Hz, ζ 0.0924.
        let m = modes(&thalys());
        let bb = m.damped_body_bounce().expect("Thalys has a body bounce");
        assert_eq!(bb.kind, kind::BODY_BOUNCE);
        assert!(!bb.overdamped);
        assert!(rel(bb.freq_hz, 1.6821) < 2e-3, "{bb:?}");
        assert!(rel(bb.damping_ratio, 0.0924) < 5e-3, "{bb:?}");
    }

    #[test]
    fn crh2_pitch_pair_has_a_real_root_and_a_pair_both_body_pitch() {
        // SPEC §1 "Modal analysis": CRH2's pitch pair has a real root at 0.4095 Hz and an
        // oscillating pair at 2.1487 Hz, both labelled "body pitch".
        let m = modes(&crh2());
        let near = |f: f64| {
            m.damped.iter().find(|d| rel(d.freq_hz, f) < 1e-3).unwrap_or_else(|| panic!("no entry near {f} Hz: {m:?}"))
        };
        let real = near(0.4095);
        assert!(real.overdamped && real.damped_freq_hz == 0.0 && (real.damping_ratio - 1.0).abs() < 1e-12, "{real:?}");
        assert_eq!(real.kind, kind::BODY_PITCH);
        let pair = near(2.1487);
        assert!(!pair.overdamped && pair.damped_freq_hz > 0.0, "{pair:?}");
        assert_eq!(pair.kind, kind::BODY_PITCH);
        assert!(m.damped.len() > 6, "real roots are never dropped");
    }

    #[test]
    fn bogie_pitch_undamped_is_the_closed_form() {
        // Scalar block I_b θ̈ + 2 l_b² k1z θ = 0: f = sqrt(2 l_b² k1z / I_b)/2π.
        for v in [thalys(), ice3(), crh2()] {
            let f = (2.0 * v.l_b * v.l_b * v.suspension.k1z / v.i_b).sqrt() / (2.0 * PI);
            let m = modes(&v);
            for k in [kind::BOGIE_PITCH_FRONT, kind::BOGIE_PITCH_REAR] {
                let e = m.undamped.iter().find(|u| u.kind == k).expect("bogie pitch mode");
                assert!(rel(e.freq_hz, f) < 1e-12, "{e:?} vs {f}");
                assert!(e.body_share.abs() < 1e-15);
            }
        }
    }

    #[test]
    fn body_bounce_on_rigid_bogies_is_the_closed_form() {
        // k1z → ∞ pins the bogies to the track: the body bounces on 2 k2z alone,
        // f = sqrt(2 k2z / m_c)/2π (the k1z-finite correction is O(k2z/k1z) ≈ 1e-6).
        for v in [thalys(), ice3(), crh2()] {
            let s = Suspension { k1z: 1e12, ..v.suspension };
            let v = v.with_suspension(s);
            let f = (2.0 * s.k2z / v.m_c).sqrt() / (2.0 * PI);
            let got = modes(&v).body_bounce_hz();
            assert!(rel(got, f) < 1e-5, "{got} vs {f}");
        }
    }

    #[test]
    fn bogie_pitch_damped_roots_are_the_closed_form_quadratic() {
        // I λ² + c λ + k = 0 with ω_n = sqrt(k/I), ζ = c/(2 sqrt(k I)): for ζ < 1
        // λ = ω_n(−ζ ± i sqrt(1 − ζ²)), else two real roots ω_n(−ζ ± sqrt(ζ² − 1)).
        for c1_factor in [1.0, 0.1, 10.0] {
            let v0 = thalys();
            let v = v0.with_suspension(Suspension { c1z: v0.suspension.c1z * c1_factor, ..v0.suspension });
            let (k, c, i) = (2.0 * v.l_b.powi(2) * v.suspension.k1z, 2.0 * v.l_b.powi(2) * v.suspension.c1z, v.i_b);
            let omega_n = (k / i).sqrt();
            let zeta = c / (2.0 * (k * i).sqrt());
            let m = modes(&v);
            let front: Vec<&DampedMode> = m.damped.iter().filter(|d| d.kind == kind::BOGIE_PITCH_FRONT).collect();
            if zeta < 1.0 {
                assert_eq!(front.len(), 1, "ζ = {zeta}");
                let d = front[0];
                assert!(rel(d.freq_hz, omega_n / (2.0 * PI)) < 1e-12);
                assert!(rel(d.damping_ratio, zeta) < 1e-12);
                assert!(rel(d.damped_freq_hz, omega_n * (1.0 - zeta * zeta).sqrt() / (2.0 * PI)) < 1e-12);
            } else {
                assert_eq!(front.len(), 2, "ζ = {zeta}");
                let r = (zeta * zeta - 1.0).sqrt();
                let want = [omega_n * (zeta - r), omega_n * (zeta + r)];
                for (d, w) in front.iter().zip(want) {
                    assert!(d.overdamped && rel(2.0 * PI * d.freq_hz, w) < 1e-12, "{d:?} vs |λ| = {w}");
                }
            }
        }
    }

    #[test]
    fn quartic_matches_nalgebra_on_the_spec_trains() {
        // Reference: nalgebra's Schur eigenvalues of each pair block's 4×4 first-order matrix.
        for v in [thalys(), ice3(), crh2()] {
            let d = quartic_vs_nalgebra(&v);
            assert!(d < 1e-9, "relative distance {d:e}");
        }
    }

    #[test]
    fn entry_counts_are_consistent_on_the_spec_trains() {
        // Per block Σ(2 per oscillating entry, 1 per real root) = the block's order (4, 4, 2, 2).
        for v in [thalys(), ice3(), crh2()] {
            let m = modes(&v);
            assert_eq!(block_counts(&m), [4, 4, 2, 2], "{m:?}");
            assert!(m.damped.windows(2).all(|w| w[0].freq_hz <= w[1].freq_hz));
            assert!(m.undamped.windows(2).all(|w| w[0].freq_hz <= w[1].freq_hz));
            let max_abs = damped_eigenvalues(&m).iter().map(|l| l.norm()).fold(0.0, f64::max);
            assert!(rel(m.eigenvalues_max_abs(), max_abs) < 1e-15);
        }
    }

    #[test]
    fn general_path_reproduces_the_block_path_with_unit_factors() {
        // SPEC §1 "Structure": the general M-C-K path agrees with the fast path to round-off.
        for v in [thalys(), ice3(), crh2()] {
            let fast = modes(&v);
            let general = modes_general(&v);
            assert_eq!(fast.undamped.len(), general.undamped.len());
            for (a, b) in fast.undamped.iter().zip(&general.undamped) {
                assert!(rel(b.freq_hz, a.freq_hz) < 1e-10, "{a:?} vs {b:?}");
                assert!((a.body_share - b.body_share).abs() < 1e-8, "{a:?} vs {b:?}");
                if !a.kind.starts_with("bogie pitch") {
                    assert_eq!(a.kind, b.kind);
                }
            }
            let d = set_distance(&damped_eigenvalues(&fast), &damped_eigenvalues(&general));
            assert!(d < 1e-9, "relative distance {d:e}");
            assert!(rel(general.body_bounce_hz(), fast.body_bounce_hz()) < 1e-10);
            let (a, b) = (fast.damped_body_bounce().unwrap(), general.damped_body_bounce().unwrap());
            assert!(rel(b.freq_hz, a.freq_hz) < 1e-9 && (a.body_share - b.body_share).abs() < 1e-8);
        }
    }

    #[test]
    fn asymmetric_vehicle_uses_the_general_path_continuously() {
        // A 1e-6 perturbation of one primary element moves every eigenvalue by O(1e-6): the
        // asymmetric result stays within 1e-5 of the symmetric one, with the same labels for
        // the body modes.
        let v = thalys();
        let mut w = v.clone();
        w.factors.k1z[0] = 1.0 + 1e-6;
        assert!(w.blocks().is_none());
        let (a, b) = (modes(&v), modes(&w));
        assert!(rel(b.body_bounce_hz(), a.body_bounce_hz()) < 1e-5);
        let d = set_distance(&damped_eigenvalues(&a), &damped_eigenvalues(&b));
        assert!(d < 1e-5, "relative distance {d:e}");
        assert_eq!(b.undamped[0].kind, kind::BODY_BOUNCE);
        assert_eq!(b.undamped[1].kind, kind::BODY_PITCH);
        assert!(b.max_real_part() < 0.0);
    }

    /// Thalys with every parameter multiplied by `exp(u_i)`, `u_i ∈ [ln 0.05, ln 20]`; `l_b` kept
    /// below `0.9 l_c` so the bogies do not overlap.
    fn scaled_thalys(u: [f64; 10]) -> Vehicle {
        let f = u.map(f64::exp);
        let t = thalys();
        let l_c = t.l_c * f[2];
        let s = t.suspension.to_array();
        Vehicle {
            m_c: t.m_c * f[0],
            i_c: t.i_c * f[1],
            l_c,
            m_b: t.m_b * f[3],
            i_b: t.i_b * f[4],
            l_b: (t.l_b * f[5]).min(0.9 * l_c),
            suspension: Suspension::from_array([s[0] * f[6], s[1] * f[7], s[2] * f[8], s[3] * f[9]]),
            ..t
        }
    }

    #[test]
    fn widely_spread_real_roots_keep_full_accuracy() {
        // A pitch pair with roots from 2.5 to 1.3e5 rad/s, two of them 5 % apart (a case the
        // property test found: Ferrari's shift by a quarter of the root sum lost 4 digits on
        // the small roots before the reversed-polynomial choice). References: nalgebra's 4×4
        // Schur eigenvalues and the 12×12 general path; the two close roots, from mpmath
        // polyroots at 60 digits, are −2.53331568458978 and −2.66875552444375 rad/s.
        let u = [
            0.0,
            -2.73118729036462,
            2.5163191882480276,
            1.4114067666487977,
            0.0,
            0.0,
            -2.4796961424167265,
            0.7661144889480459,
            -0.9042874942614982,
            2.229084180557829,
        ];
        let v = scaled_thalys(u);
        assert!(quartic_vs_nalgebra(&v) < 1e-9);
        let fast = modes(&v);
        let d = set_distance(&damped_eigenvalues(&fast), &damped_eigenvalues(&modes_general(&v)));
        assert!(d < 1e-9, "relative distance {d:e}");
        let roots = pair_eigenvalues(&v.blocks().unwrap().pitch);
        for want in [-2.53331568458978, -2.66875552444375] {
            assert!(roots.iter().any(|r| r.im == 0.0 && rel(r.re, want) < 1e-13), "{roots:?}");
        }
    }

    const LN20: f64 = 2.995_732_273_553_991;

    proptest! {
        // Failures are reported, not written into the source tree.
        #![proptest_config(ProptestConfig { failure_persistence: None, ..ProptestConfig::default() })]

        #[test]
        fn quartic_matches_nalgebra_on_random_designs(u in proptest::array::uniform4(-1.6f64..1.6)) {
            // Designs: the four suspension values of each SPEC §1.1 train × e^[−1.6, 1.6] (≈ ×0.2…×5).
            for v in [thalys(), ice3(), crh2()] {
                let s = v.suspension.to_array();
                let v = v.with_suspension(Suspension::from_array([0, 1, 2, 3].map(|i| s[i] * u[i].exp())));
                let d = quartic_vs_nalgebra(&v);
                prop_assert!(d < 1e-9, "relative distance {:e} for {:?}", d, v.suspension);
            }
        }

        #[test]
        fn random_vehicles_are_stable_counted_and_match_the_general_path(
            u in proptest::array::uniform10(-LN20..LN20)
        ) {
            // SPEC §1: with all parameters > 0 every eigenvalue has Re λ < 0; per block
            // Σ(2 oscillating, 1 real) = 4, 4, 2, 2; the quartic matches the 4×4 Schur
            // eigenvalues, and the fast and general paths agree.
            let v = scaled_thalys(u);
            let q = quartic_vs_nalgebra(&v);
            prop_assert!(q < 1e-9, "quartic vs 4×4: relative distance {:e}", q);
            let fast = modes(&v);
            prop_assert!(fast.max_real_part() < 0.0, "{:?}", fast);
            prop_assert_eq!(block_counts(&fast), [4, 4, 2, 2]);
            let general = modes_general(&v);
            prop_assert!(general.max_real_part() < 0.0);
            let d = set_distance(&damped_eigenvalues(&fast), &damped_eigenvalues(&general));
            prop_assert!(d < 1e-7, "relative distance {:e}\n{:?}\n{:?}", d, fast, general);
            for (a, b) in fast.undamped.iter().zip(&general.undamped) {
                prop_assert!(rel(b.freq_hz, a.freq_hz) < 1e-7, "{:?} vs {:?}", a, b);
            }
        }
    }
}

#[cfg(test)]
mod flex_tests {
    //! The bounce-triple block path (SPEC §9 "Structure") against the general 7-DOF path
    //! [`modes_general7`] and against the 7×7 `det(λ²M + λC + K)`.
    use super::*;
    use crate::config::Train;
    use crate::model::{BodyFlex, Suspension};
    use proptest::prelude::*;

    fn rel(a: f64, b: f64) -> f64 {
        (a - b).abs() / b.abs()
    }

    fn flexible(key: &str, design: [f64; 4], f_b: f64, zeta_b: f64, extra_length: f64) -> Vehicle {
        let v = Train::builtin(key).unwrap().vehicle;
        let s = v.suspension.to_array();
        let v = v.with_suspension(Suspension::from_array([0, 1, 2, 3].map(|i| s[i] * design[i])));
        let length_m = 2.0 * v.l_c + extra_length;
        v.with_flex(Some(BodyFlex { length_m, bending_hz: f_b, damping_ratio: zeta_b }))
    }

    /// Fast and general paths agree: undamped frequencies and labels one to one (the front/rear
    /// label of the double bogie-pitch root is arbitrary on the general path), each damped entry
    /// has a general entry with |λ|, ζ within `tol` (relative) and the same label.
    fn agree(v: &Vehicle, tol: f64) -> std::result::Result<(), String> {
        assert!(v.blocks_flex().is_some());
        let (fast, general) = (modes(v), modes_general7(v));
        if fast.undamped.len() != 7 || general.undamped.len() != 7 || fast.damped.len() != general.damped.len() {
            return Err(format!("sizes differ\n{fast:?}\n{general:?}"));
        }
        for (a, b) in fast.undamped.iter().zip(&general.undamped) {
            let same_kind =
                a.kind == b.kind || (a.kind.starts_with("bogie pitch") && b.kind.starts_with("bogie pitch"));
            if rel(a.freq_hz, b.freq_hz) > tol || !same_kind || (a.body_share - b.body_share).abs() > 1e-8 {
                return Err(format!("undamped {a:?} vs {b:?}"));
            }
        }
        for a in &fast.damped {
            let b = general
                .damped
                .iter()
                .min_by(|p, q| {
                    (p.eigenvalue() - a.eigenvalue()).norm().total_cmp(&(q.eigenvalue() - a.eigenvalue()).norm())
                })
                .expect("non-empty");
            let same_kind =
                a.kind == b.kind || (a.kind.starts_with("bogie pitch") && b.kind.starts_with("bogie pitch"));
            if rel(a.freq_hz, b.freq_hz) > tol
                || rel(a.damping_ratio, b.damping_ratio) > tol
                || !same_kind
                || a.overdamped != b.overdamped
            {
                return Err(format!("damped {a:?} vs {b:?}"));
            }
        }
        Ok(())
    }

    /// `σ_min / σ_max` of the 7×7 `λ²M + λC + K` at each damped entry's λ.
    fn worst_singular_ratio(v: &Vehicle) -> f64 {
        let (m, k, c, _, _) = v.mck7().unwrap();
        let to_c = |x: &crate::model::Mat7| x.map(|r| C64::new(r, 0.0));
        let (mc, cc, kc) = (to_c(&m), to_c(&c), to_c(&k));
        modes(v)
            .damped
            .iter()
            .map(|d| {
                let l = d.eigenvalue();
                let sv = (mc * (l * l) + cc * l + kc).singular_values();
                sv.min() / sv.max()
            })
            .fold(0.0, f64::max)
    }

    #[test]
    fn thalys_bending_case_fast_equals_general_and_meets_spec_9() {
        // SPEC §9 reference case (L 25.5 m, f_b 10 Hz, ζ_b 0.02; tolerance 0.2 %): damped
        // bending entry 10.0765 Hz, ζ 0.0397; fast = general7 to 1e-9.
        let v = flexible("thalys", [1.0; 4], 10.0, 0.02, 25.5 - 18.7);
        agree(&v, 1e-9).unwrap();
        let m = modes(&v);
        let bend: Vec<_> = m.damped.iter().filter(|d| d.kind == kind::BODY_BENDING).collect();
        assert_eq!(bend.len(), 1);
        assert!(rel(bend[0].freq_hz, 10.0765) < 2e-3 && rel(bend[0].damping_ratio, 0.0397) < 2e-3, "{:?}", bend[0]);
        assert_eq!(m.undamped[6].kind, kind::BODY_BENDING);
        assert!(rel(m.undamped[6].freq_hz, 10.1990) < 2e-3);
        assert!(worst_singular_ratio(&v) <= 1e-10);
    }

    #[test]
    fn closed_form_body_bounce_is_the_flexible_modal_tables_value() {
        // Same eigenproblem, same selection rule as the modal table: identical to the bit, and
        // within 1e-9 of the general 7-DOF path; SPEC §9: 1.6680 Hz for the reference case.
        for key in ["thalys", "ice3", "crh2"] {
            for f_b in [6.0, 10.0, 20.0] {
                let v = flexible(key, [1.0; 4], f_b, 0.02, 6.8);
                let f = body_bounce_hz(&v);
                assert_eq!(f.to_bits(), modes(&v).body_bounce_hz().to_bits(), "{key} {f_b}");
                assert!(rel(f, modes_general7(&v).body_bounce_hz()) < 1e-9);
            }
        }
        let v = flexible("thalys", [1.0; 4], 10.0, 0.02, 25.5 - 18.7);
        assert!(rel(body_bounce_hz(&v), 1.6680) < 2e-3);
    }

    #[test]
    fn an_asymmetric_flexible_vehicle_uses_the_general_path() {
        let mut v = flexible("thalys", [1.0; 4], 10.0, 0.02, 6.8);
        v.factors.c2z[0] = 1.3;
        assert!(v.blocks_flex().is_none());
        assert_eq!(modes(&v), modes_general7(&v));
    }

    proptest! {
        #![proptest_config(ProptestConfig { failure_persistence: None, cases: 64, ..ProptestConfig::default() })]

        #[test]
        fn fast_flexible_path_matches_general7_on_random_designs(
            u in proptest::array::uniform4(-1.6f64..1.6),
            f_b in 5.0f64..25.0,
            zeta_b in 0.005f64..0.2,
            extra in 1.0f64..12.0,
            t in 0usize..3,
        ) {
            // Designs: suspension × e^[−1.6, 1.6] of each SPEC §1.1 train, f_b over SPEC §9's
            // plausible range, ζ_b over its valid range, L − 2l_c from 1 to 12 m. Reference: the
            // general 7-DOF path; the damped λ are roots of the 7×7 det(λ²M + λC + K).
            let key = ["thalys", "ice3", "crh2"][t];
            let v = flexible(key, u.map(f64::exp), f_b, zeta_b, extra);
            if let Err(e) = agree(&v, 1e-9) {
                return Err(TestCaseError::fail(e));
            }
            let r = worst_singular_ratio(&v);
            prop_assert!(r <= 1e-10, "σ_min/σ_max {:e}", r);
        }
    }
}

#[cfg(test)]
mod elements_tests {
    //! The damped table with SPEC §10's elements: its eigenvalues against the dynamic stiffness
    //! `D(s) = s²M + Σ_e z_e(s) g_e g_eᵀ (+ the bending diagonal)` written here from SPEC §10's
    //! element stiffnesses (not from the first-order system the table comes from), a closed-form
    //! cubic for bogie pitch, and the static undamped table.
    use super::*;
    use crate::config::Train;
    use crate::model::{BodyFlex, ElementOptions};
    use nalgebra::{DMatrix, DVector};

    const ALL: ElementOptions = ElementOptions { k1s: Some(3e7), k2s: Some(5e6), k2r: Some(1.5e6), c2r: Some(60e3) };

    fn vehicle(key: &str, elements: ElementOptions, flex: bool) -> Vehicle {
        let mut v = Train::builtin(key).unwrap().vehicle;
        v.elements = elements;
        if flex {
            v.flex = Some(BodyFlex { length_m: 2.0 * v.l_c + 6.8, bending_hz: 9.0, damping_ratio: 0.02 });
        }
        v.validated().unwrap()
    }

    /// SPEC §10: `z(s) = k + Σ M(c, k_s; s)`, `M = s c k_s / (k_s + s c)` (k_s absent: s c).
    fn maxwell(c: f64, ks: Option<f64>, s: C64) -> C64 {
        match ks {
            Some(k) => s * c * k / (s * c + k),
            None => s * c,
        }
    }

    /// `D(s)` of SPEC §10 from the element stiffnesses (per element: the `[element_factors]`
    /// multiply k and c) and the gradients of SPEC §1 / §9.
    fn spec_dynamic_stiffness(v: &Vehicle, s: C64) -> DMatrix<C64> {
        let n = v.ndof();
        let e = &v.elements;
        let p = v.element_values();
        let z1 = |j: usize| maxwell(p.c1[j], e.k1s, s) + p.k1[j];
        let reservoir = match (e.k2r, e.c2r) {
            (Some(k), Some(c)) => maxwell(c, Some(k), s),
            _ => C64::new(0.0, 0.0),
        };
        let z2 = |i: usize| maxwell(p.c2[i], e.k2s, s) + reservoir + p.k2[i];
        let pad = |g: &[f64]| DVector::from_fn(n, |i, _| g.get(i).copied().unwrap_or(0.0));
        let secondary: Vec<DVector<f64>> = match v.secondary_gradients7() {
            Some(g) => g.iter().map(|g| pad(g.as_slice())).collect(),
            None => v.secondary_gradients().iter().map(|g| pad(g.as_slice())).collect(),
        };
        let m = v.mass_matrix();
        let mut d = DMatrix::from_fn(n, n, |i, j| if i < 6 && j < 6 { s * s * m[(i, j)] } else { C64::new(0.0, 0.0) });
        for (j, g) in v.primary_gradients().iter().map(|g| pad(g.as_slice())).enumerate() {
            d += (&g * g.transpose()).map(|x| z1(j) * x);
        }
        for (i, g) in secondary.iter().enumerate() {
            d += (g * g.transpose()).map(|x| z2(i) * x);
        }
        if let Some(f) = v.flex {
            d[(6, 6)] += s * s * f.modal_mass(v.m_c) + s * f.modal_damping(v.m_c) + f.modal_stiffness(v.m_c);
        }
        d
    }

    fn singular_ratio(d: DMatrix<C64>) -> f64 {
        let sv = d.singular_values();
        sv.min() / sv.max()
    }

    #[test]
    fn damped_eigenvalues_are_roots_of_the_spec_dynamic_stiffness() {
        // Issue 10: every damped eigenvalue is a root of det D(s): σ_min/σ_max of D(λ) ≤ 1e-10,
        // for every compiled-in train with all elements, rigid and flexible. The table holds every
        // root: Σ (2 per oscillating entry, 1 per real one) = 2n + 8 branch states, all stable.
        for t in Train::all_builtin() {
            for flex in [false, true] {
                let v = vehicle(&t.key, ALL, flex);
                let m = modes(&v);
                let states: usize = m.damped.iter().map(|d| if d.overdamped { 1 } else { 2 }).sum();
                assert_eq!(states, 2 * v.ndof() + 8, "{} flex={flex}: {m:?}", t.key);
                assert!(m.max_real_part() < 0.0, "{} flex={flex}", t.key);
                for d in &m.damped {
                    let r = singular_ratio(spec_dynamic_stiffness(&v, d.eigenvalue()));
                    assert!(r <= 1e-10, "{} flex={flex}: {d:?}: σ_min/σ_max {r:e}", t.key);
                }
                // Identical front and rear bogies: each bogie-pitch root once per bogie.
                let count = |k: &str| m.damped.iter().filter(|d| d.kind == k).count();
                assert_eq!(count(kind::BOGIE_PITCH_FRONT), count(kind::BOGIE_PITCH_REAR), "{m:?}");
                assert_eq!(count(kind::BODY_BENDING) > 0, flex, "{m:?}");
            }
        }
        // An asymmetric vehicle (no block structure) with elements, rigid and flexible.
        for flex in [false, true] {
            let mut v = vehicle("thalys", ALL, flex);
            v.factors.k1z[0] = 1.3;
            v.factors.c1z[3] = 0.6;
            v.factors.c2z[0] = 1.4;
            for d in &modes(&v).damped {
                let r = singular_ratio(spec_dynamic_stiffness(&v, d.eigenvalue()));
                assert!(r <= 1e-10, "asymmetric flex={flex}: {d:?}: σ_min/σ_max {r:e}");
            }
        }
    }

    #[test]
    fn undamped_table_uses_the_static_stiffnesses_and_says_so() {
        // SPEC §10: the undamped table is that of k_1z, k_2z (the ideal vehicle's, bit for bit);
        // `undamped_static` marks it and is absent from the serialised ideal table.
        for t in Train::all_builtin() {
            for flex in [false, true] {
                let ideal = vehicle(&t.key, ElementOptions::default(), flex);
                let with = vehicle(&t.key, ALL, flex);
                let (a, b) = (modes(&ideal), modes(&with));
                assert_eq!(a.undamped, b.undamped, "{}", t.key);
                assert!(b.undamped_static && !a.undamped_static);
                assert!(b.undamped_note().is_some() && a.undamped_note().is_none());
                assert_eq!(body_bounce_hz(&with).to_bits(), b.body_bounce_hz().to_bits());
                assert_eq!(body_bounce_hz(&with).to_bits(), body_bounce_hz(&ideal).to_bits());
                let ja = serde_json::to_string(&a).unwrap();
                assert!(!ja.contains("undamped_static") && !ja.contains("branch"), "{ja}");
                let jb = serde_json::to_value(&b).unwrap();
                assert_eq!(jb["undamped_static"], true);
            }
        }
    }

    /// Roots of `a3 s³ + a2 s² + a1 s + a0` from the eigenvalues of the companion matrix.
    fn cubic_roots(a3: f64, a2: f64, a1: f64, a0: f64) -> Vec<C64> {
        let c = nalgebra::Matrix3::new(-a2 / a3, -a1 / a3, -a0 / a3, 1.0, 0.0, 0.0, 0.0, 1.0, 0.0);
        c.complex_eigenvalues().iter().copied().collect()
    }

    #[test]
    fn bogie_pitch_with_damper_bushes_is_the_closed_form_cubic() {
        // Bogie pitch alone (SPEC §1 structure, SPEC §10 primary element): I_b s² + 2 l_b² z_1(s)
        // = 0 with z_1 = k_1z + s c k_1s/(k_1s + s c), i.e. the cubic
        // I_b c s³ + I_b k_1s s² + 2 l_b² c (k_1z + k_1s) s + 2 l_b² k_1z k_1s = 0. Its roots are
        // the "bogie pitch front" entries (and the same "rear" ones). The branch is named when
        // the bush holds more than half of the energy, in closed form for θ_b = 1:
        // E_s / (I_b |λ|² + 2 l_b² k_1z + E_s), E_s = 2 l_b² k_1s |λ / (λ + k_1s/c)|²; with
        // k_1s ≥ 10 k_1z (a bush that is no warning) the fastest root is that relaxation.
        for t in Train::all_builtin() {
            for k1s in [3e6, 3e7, 3e8] {
                let v = vehicle(&t.key, ElementOptions { k1s: Some(k1s), ..Default::default() }, false);
                let (ib, lb, c, k) = (v.i_b, v.l_b, v.suspension.c1z, v.suspension.k1z);
                let roots = cubic_roots(ib * c, ib * k1s, 2.0 * lb * lb * c * (k + k1s), 2.0 * lb * lb * k * k1s);
                let m = modes(&v);
                for k_name in [kind::BOGIE_PITCH_FRONT, kind::BOGIE_PITCH_REAR] {
                    let got: Vec<&DampedMode> = m.damped.iter().filter(|d| d.kind == k_name).collect();
                    let want: Vec<C64> = roots.iter().filter_map(|r| reported(*r)).collect();
                    assert_eq!(got.len(), want.len(), "{} k1s {k1s}: {got:?} vs {want:?}", t.key);
                    for w in &want {
                        let d = got
                            .iter()
                            .min_by(|a, b| (a.eigenvalue() - w).norm().total_cmp(&(b.eigenvalue() - w).norm()))
                            .unwrap();
                        assert!((d.eigenvalue() - w).norm() <= 1e-9 * w.norm(), "{} k1s {k1s}: {d:?} vs {w}", t.key);
                        let e_s = 2.0 * lb * lb * k1s * (w / (w + k1s / c)).norm_sqr();
                        let share = e_s / (ib * w.norm_sqr() + 2.0 * lb * lb * k + e_s);
                        let want = (share > 0.5).then_some(branch::PRIMARY_DAMPER);
                        assert_eq!(d.branch, want, "{} k1s {k1s}: {d:?}, bush share {share}", t.key);
                    }
                    let fastest = got.iter().max_by(|a, b| a.freq_hz.total_cmp(&b.freq_hz)).unwrap();
                    if k1s >= 10.0 * k {
                        assert!(fastest.overdamped && fastest.branch.is_some(), "{} k1s {k1s}: {fastest:?}", t.key);
                    }
                }
            }
        }
    }
}
