//! Frequency-domain response of the 6-DOF model to harmonic wheelset inputs (SPEC §1, §2.1).
//!
//! Two paths compute the same thing:
//! * [`harmonic_response`]: the general M-C-K path, a 6×6 complex solve of
//!   `(K − ω²M + jωC) q = (K_w + jωC_w) z_w`, valid for any vehicle (also asymmetric ones);
//! * [`structured_harmonic`] and the node kernel [`accumulate`] (which `evaluate` runs over its
//!   prepared [`NodeChunk`]s): the block structure (bounce pair, pitch pair, bogie-pitch
//!   scalars) solved in closed form, for symmetric vehicles. Tests hold the two together to
//!   round-off.
//!
//! Inputs are complex amplitudes: `z_wj(t) = Re(Z_j e^{jωt})`. For a track seen at speed v,
//! `Z_j = e^{−jω τ_j}` with `τ_j = d_j / v` (SPEC §2.1).

use crate::model::{dof, Blocks, Vehicle};
use crate::response::simd::{selected_kernel, Kernel};
use nalgebra::{Complex, SMatrix, SVector};
use num_complex::Complex64;

/// Complex amplitudes of every output for one harmonic input set.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Harmonic {
    /// Generalised coordinates `q` [m, rad].
    pub q: [Complex64; 6],
    /// Body vertical acceleration at centre, front (x = +l_c), rear (x = −l_c) [m/s²].
    pub accel: [Complex64; 3],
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

/// Body acceleration at longitudinal position `x` [m] from a harmonic solution [m/s²].
pub fn accel_at(h: &Harmonic, f_hz: f64, x: f64) -> Complex64 {
    let omega = 2.0 * std::f64::consts::PI * f_hz;
    -(h.q[dof::ZC] + h.q[dof::THC] * x) * (omega * omega)
}

fn outputs_from_q(vehicle: &Vehicle, omega: f64, q: [Complex64; 6], inputs: [Complex64; 4]) -> Harmonic {
    let w2 = omega * omega;
    let lc = vehicle.l_c;
    let accel = [-q[dof::ZC] * w2, -(q[dof::ZC] + q[dof::THC] * lc) * w2, -(q[dof::ZC] - q[dof::THC] * lc) * w2];
    let dot = |g: &SVector<f64, 6>| (0..6).map(|i| q[i] * g[i]).sum::<Complex64>();
    let sg = vehicle.secondary_gradients();
    let secondary_stroke = [dot(&sg[0]), dot(&sg[1])];
    let pg = vehicle.primary_gradients();
    let e = vehicle.elements();
    let mut primary_stroke = [Complex64::new(0.0, 0.0); 4];
    let mut primary_force = [Complex64::new(0.0, 0.0); 4];
    for j in 0..4 {
        let d = inputs[j] + dot(&pg[j]);
        primary_stroke[j] = d;
        primary_force[j] = d * Complex64::new(e.k1[j], omega * e.c1[j]) - inputs[j] * (w2 * vehicle.m_w.unwrap_or(0.0));
    }
    Harmonic { q, accel, secondary_stroke, primary_stroke, primary_force }
}

/// The general M-C-K path: solves `(K − ω²M + jωC) q = (K_w + jωC_w) z_w` for any vehicle.
pub fn harmonic_response(vehicle: &Vehicle, f_hz: f64, inputs: [Complex64; 4]) -> Harmonic {
    let omega = 2.0 * std::f64::consts::PI * f_hz;
    let (k, c, kw, cw) = vehicle.mck();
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
    let blocks = vehicle.blocks()?;
    let omega = 2.0 * std::f64::consts::PI * f_hz;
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
}

impl Sums {
    /// Every sum as one flat array (for convergence checks): 12 + 2 + 4 + 4 values.
    pub fn flat(&self) -> [f64; 22] {
        let mut out = [0.0; 22];
        for p in 0..3 {
            out[4 * p..4 * p + 4].copy_from_slice(&self.acc[p]);
        }
        out[12..14].copy_from_slice(&self.secondary);
        out[14..18].copy_from_slice(&self.primary);
        out[18..22].copy_from_slice(&self.force);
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
    accumulate_select::<true>(blocks, l_c, l_b, m_w, chunks)
}

/// [`accumulate`] without the body accelerations (`Sums::acc` stays zero): strokes and wheel
/// loads only, for constraint evaluations.
pub fn accumulate_travel(blocks: &Blocks, l_c: f64, l_b: f64, m_w: f64, chunks: &[NodeChunk]) -> Sums {
    accumulate_select::<false>(blocks, l_c, l_b, m_w, chunks)
}

fn accumulate_select<const ACC: bool>(blocks: &Blocks, l_c: f64, l_b: f64, m_w: f64, chunks: &[NodeChunk]) -> Sums {
    match selected_kernel() {
        // SAFETY: `selected_kernel` only returns variants the CPU supports.
        #[cfg(target_arch = "x86_64")]
        Kernel::Avx512 => unsafe { accumulate_avx512::<ACC>(blocks, l_c, l_b, m_w, chunks) },
        // SAFETY: as above.
        #[cfg(target_arch = "x86_64")]
        Kernel::Avx2 => unsafe { accumulate_avx2::<ACC>(blocks, l_c, l_b, m_w, chunks) },
        _ => accumulate_dispatch_mw::<ACC>(blocks, l_c, l_b, m_w, chunks),
    }
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f")]
unsafe fn accumulate_avx512<const ACC: bool>(
    blocks: &Blocks,
    l_c: f64,
    l_b: f64,
    m_w: f64,
    chunks: &[NodeChunk],
) -> Sums {
    accumulate_dispatch_mw::<ACC>(blocks, l_c, l_b, m_w, chunks)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn accumulate_avx2<const ACC: bool>(
    blocks: &Blocks,
    l_c: f64,
    l_b: f64,
    m_w: f64,
    chunks: &[NodeChunk],
) -> Sums {
    accumulate_dispatch_mw::<ACC>(blocks, l_c, l_b, m_w, chunks)
}

#[inline(always)]
fn accumulate_dispatch_mw<const ACC: bool>(
    blocks: &Blocks,
    l_c: f64,
    l_b: f64,
    m_w: f64,
    chunks: &[NodeChunk],
) -> Sums {
    if m_w > 0.0 {
        accumulate_impl::<true, ACC>(blocks, l_c, l_b, m_w, chunks)
    } else {
        accumulate_impl::<false, ACC>(blocks, l_c, l_b, 0.0, chunks)
    }
}

type Lanes = [f64; LANES];

/// One 2-DOF block for the lanes of a chunk: returns (x1, x2) = (−a12 h u, a11 h u) with
/// h = (k_in + jω c_in) / det(A), A = K − ω²M + jωC, u the block's input phasor.
#[inline(always)]
fn block2_lanes(b: &crate::model::Block2, w: &Lanes, w2: &Lanes, u: &[Lanes; 2]) -> [Lanes; 4] {
    let mut out = [[0.0; LANES]; 4];
    for i in 0..LANES {
        let a11r = b.k[0] - w2[i] * b.m[0];
        let a11i = w[i] * b.c[0];
        let a12r = b.k[1];
        let a12i = w[i] * b.c[1];
        let a22r = b.k[2] - w2[i] * b.m[1];
        let a22i = w[i] * b.c[2];
        let detr = a11r * a22r - a11i * a22i - (a12r * a12r - a12i * a12i);
        let deti = a11r * a22i + a11i * a22r - 2.0 * a12r * a12i;
        let inv = 1.0 / (detr * detr + deti * deti);
        let rr = b.k_in;
        let ri = w[i] * b.c_in;
        let hr = (rr * detr + ri * deti) * inv;
        let hi = (ri * detr - rr * deti) * inv;
        let gr = hr * u[0][i] - hi * u[1][i];
        let gi = hr * u[1][i] + hi * u[0][i];
        out[0][i] = -(a12r * gr - a12i * gi);
        out[1][i] = -(a12r * gi + a12i * gr);
        out[2][i] = a11r * gr - a11i * gi;
        out[3][i] = a11r * gi + a11i * gr;
    }
    out
}

#[inline(always)]
fn accumulate_impl<const WITH_MW: bool, const ACC: bool>(
    blocks: &Blocks,
    lc: f64,
    lb: f64,
    mw: f64,
    chunks: &[NodeChunk],
) -> Sums {
    const L: usize = LANES;
    let pb = &blocks.bogie_pitch;
    // k1 and c1 per wheelset recovered from the bounce block input (k_in = 4 k1).
    let k1 = blocks.bounce.k_in * 0.25;
    let c1 = blocks.bounce.c_in * 0.25;
    let mut acc = [[[0.0f64; L]; 4]; 3];
    let mut sec = [[0.0f64; L]; 2];
    let mut pri = [[0.0f64; L]; 4];
    let mut frc = [[0.0f64; L]; 4];
    for ch in chunks {
        let (w, w2) = (&ch.omega, &ch.omega2);
        // Bounce pair (Z, B) and pitch pair (θ_c, δ).
        let [zr, zi, br, bi] = block2_lanes(&blocks.bounce, w, w2, &ch.wbar);
        let [tr, ti, dr, di] = block2_lanes(&blocks.pitch, w, w2, &ch.wd);
        // Bogie pitch l_b θ_bi = l_b h_p u_i.
        let mut p = [[0.0f64; L]; 4];
        for i in 0..L {
            let denr = pb.k - w2[i] * pb.m;
            let deni = w[i] * pb.c;
            let inv = lb / (denr * denr + deni * deni);
            let nr = pb.k_in;
            let ni = w[i] * pb.c_in;
            let hr = (nr * denr + ni * deni) * inv;
            let hi = (ni * denr - nr * deni) * inv;
            let u = &ch.u;
            p[0][i] = hr * u[0][0][i] - hi * u[0][1][i];
            p[1][i] = hr * u[0][1][i] + hi * u[0][0][i];
            p[2][i] = hr * u[1][0][i] - hi * u[1][1][i];
            p[3][i] = hr * u[1][1][i] + hi * u[1][0][i];
        }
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
        let e = &ch.e;
        for i in 0..L {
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
                let gf = gd * (k1 * k1 + w2[i] * c1 * c1);
                for (j, &(xr, xi)) in d.iter().enumerate() {
                    let m2 = xr * xr + xi * xi;
                    pri[j][i] += gd * m2;
                    frc[j][i] += gf * m2;
                }
            }
        }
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

/// The general path over a node set: [`harmonic_response`] per node, same weights and sums as
/// [`accumulate`]. Used for asymmetric vehicles and to check the structured kernel.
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

    #[test]
    fn structured_path_equals_general_path_to_round_off() {
        // SPEC §1: "A general M-C-K path must agree with any specialised fast path to round-off".
        for v in [thalys(), thalys().with_suspension(Suspension { k1z: 1.1e6, c1z: 77e3, k2z: 4.4e6, c2z: 21e3 })] {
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
}
