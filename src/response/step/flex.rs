//! Fast block path of a flexible body (SPEC §9): the bounce triple (z_c, z̄_b, q_b; 6 states)
//! stepped as one 6-wide operation, the pitch pair as one 4-wide and the two bogie-pitch scalars
//! as one 4-wide, on plain arrays (column-major Φ), buffered per chunk and recorded as the rigid
//! block path does; the same code in every kernel variant (no FMA), so they give the same bits.
//! The rigid [`super::BlockKernel`] path is not touched by it.

use super::*;

/// Indices of the buffered per-step values of the flexible block path.
mod recf {
    pub const XB: usize = 0; // 6: z_c, z̄_b, q_b, v_c, v̄_b, v_q
    pub const XP: usize = 6; // 4: θ_c, δ, v_θ, v_δ
    pub const XF: usize = 10; // 2: θ_b1, v_θb1
    pub const XR: usize = 12; // 2: θ_b2, v_θb2
    pub const U: usize = 14; // 4: block inputs (w̄, w_d, z1 − z2, z3 − z4)
    pub const Z: usize = 18; // 4: z_w
    pub const ZD: usize = 22; // 4: ż_w
    pub const N: usize = 26;
}

/// The discretised blocks and output coefficients of a symmetric vehicle with a flexible body.
#[derive(Debug, Clone, Copy)]
pub(super) struct FlexKernel {
    /// Φ columns, G₀, G₁ of the bounce triple.
    b_phi: [[f64; 6]; 6],
    b_g0: [f64; 6],
    b_g1: [f64; 6],
    /// Φ columns, G₀, G₁ of the pitch pair.
    p_phi: [[f64; 4]; 4],
    p_g0: [f64; 4],
    p_g1: [f64; 4],
    /// Φ columns, G₀, G₁ of the bogie-pitch scalar.
    t_phi: [[f64; 2]; 2],
    t_g0: [f64; 2],
    t_g1: [f64; 2],
    /// Rows 3 (z̈_c) and 5 (q̈_b) of the triple's A and B̃; row 2 (θ̈_c) of the pitch pair's.
    a_z: [f64; 6],
    b_z: f64,
    a_q: [f64; 6],
    b_q: f64,
    a_p2: [f64; 4],
    bp2: f64,
    mcw_b: f64,
    mcw_p: f64,
    mcw_t: f64,
    lc: f64,
    lb: f64,
    k1: [f64; 4],
    c1: [f64; 4],
    pts: FlexPoints,
}

impl FlexKernel {
    pub(super) fn new(vehicle: &Vehicle, bl: &crate::model::FlexBlocks, dt: f64, hold: Hold) -> FlexKernel {
        let (a_b, b_b) = block3_system(&bl.bounce);
        let (a_p, b_p) = block2_system(&bl.pitch);
        let (a_t, b_t) = block1_system(&bl.bogie_pitch);
        let db = discretise(&a_b, &b_b, dt, hold);
        let dp = discretise(&a_p, &b_p, dt, hold);
        let dtp = discretise(&a_t, &b_t, dt, hold);
        let e = vehicle.element_values();
        let row6 = |r: usize| [0, 1, 2, 3, 4, 5].map(|j| a_b[(r, j)]);
        FlexKernel {
            b_phi: [0, 1, 2, 3, 4, 5].map(|j| [0, 1, 2, 3, 4, 5].map(|i| db.phi[(i, j)])),
            b_g0: db.g0.into(),
            b_g1: db.g1.into(),
            p_phi: cols4(&dp.phi),
            p_g0: dp.g0.into(),
            p_g1: dp.g1.into(),
            t_phi: [[dtp.phi[(0, 0)], dtp.phi[(1, 0)]], [dtp.phi[(0, 1)], dtp.phi[(1, 1)]]],
            t_g0: dtp.g0.into(),
            t_g1: dtp.g1.into(),
            a_z: row6(3),
            b_z: b_b[3],
            a_q: row6(5),
            b_q: b_b[5],
            a_p2: [a_p[(2, 0)], a_p[(2, 1)], a_p[(2, 2)], a_p[(2, 3)]],
            bp2: b_p[2],
            mcw_b: bl.bounce.c_in / bl.bounce.m[1],
            mcw_p: bl.pitch.c_in / bl.pitch.m[1],
            mcw_t: bl.bogie_pitch.c_in / bl.bogie_pitch.m,
            lc: vehicle.l_c,
            lb: vehicle.l_b,
            k1: e.k1,
            c1: e.c1,
            pts: FlexPoints::new(vehicle).expect("a flexible body"),
        }
    }
}

impl BlockStepper for FlexKernel {
    #[inline(always)]
    fn run<S: SampleSource>(r: Run<'_, Self>, source: S) {
        flex_run(r, source)
    }
}

#[inline(always)]
fn flex_run<S: SampleSource>(r: Run<'_, FlexKernel>, mut source: S) {
    let Run { kernel: kn, vehicle, start, n, h } = r;
    let (mut z, mut zd) = source.at(0);
    let (q0, v0) = initial_state(vehicle, start, z);
    let mut xb = [q0[0], 0.5 * (q0[2] + q0[4]), q0[6], v0[0], 0.5 * (v0[2] + v0[4]), v0[6]];
    let mut xp = [q0[1], 0.5 * (q0[2] - q0[4]), v0[1], 0.5 * (v0[2] - v0[4])];
    let mut xf = [q0[3], v0[3]];
    let mut xr = [q0[5], v0[5]];
    let mut u = block_inputs(&z);
    let mut buf = [[0.0f64; CHUNK]; recf::N];
    let mut k = 0usize; // next sample to record
    while k <= n {
        let len = CHUNK.min(n + 1 - k);
        for i in 0..len {
            if k + i > 0 {
                (z, zd) = source.at(k + i);
                let un = block_inputs(&z);
                // `Φ x + G₀ u₀ + G₁ u₁` as `((Σ_j Φ_{:,j} x_j) + G₀u₀) + G₁u₁`, j in order.
                let mut y6 = [0.0f64; 6];
                for i in 0..6 {
                    y6[i] = kn.b_phi[0][i] * xb[0];
                }
                for j in 1..6 {
                    for i in 0..6 {
                        y6[i] += kn.b_phi[j][i] * xb[j];
                    }
                }
                for i in 0..6 {
                    xb[i] = (y6[i] + kn.b_g0[i] * u.0) + kn.b_g1[i] * un.0;
                }
                let mut y4 = [0.0f64; 4];
                for i in 0..4 {
                    y4[i] = kn.p_phi[0][i] * xp[0];
                }
                for j in 1..4 {
                    for i in 0..4 {
                        y4[i] += kn.p_phi[j][i] * xp[j];
                    }
                }
                for i in 0..4 {
                    xp[i] = (y4[i] + kn.p_g0[i] * u.1) + kn.p_g1[i] * un.1;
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
            for j in 0..6 {
                buf[recf::XB + j][i] = xb[j];
            }
            for j in 0..4 {
                buf[recf::XP + j][i] = xp[j];
                buf[recf::Z + j][i] = z[j];
                buf[recf::ZD + j][i] = zd[j];
            }
            for j in 0..2 {
                buf[recf::XF + j][i] = xf[j];
                buf[recf::XR + j][i] = xr[j];
            }
            buf[recf::U][i] = u.0;
            buf[recf::U + 1][i] = u.1;
            buf[recf::U + 2][i] = u.2;
            buf[recf::U + 3][i] = u.3;
        }
        record_chunk_flex(kn, &buf, len, h);
        k += len;
    }
}

/// Appends the output columns of `len` buffered steps of the flexible block path to `h` (the
/// formulas of [`SampleRecorder::push`] for a flexible body).
#[inline(always)]
fn record_chunk_flex(kn: &FlexKernel, b: &[[f64; CHUNK]; recf::N], len: usize, h: &mut History) {
    let (lc, lb) = (kn.lc, kn.lb);
    let FlexPoints { phi_c, phi_e, half_l } = kn.pts;
    let mut out = [0.0f64; CHUNK];
    h.zc.extend_from_slice(&b[recf::XB][..len]);
    h.thc.extend_from_slice(&b[recf::XP][..len]);
    h.qb.extend_from_slice(&b[recf::XB + 2][..len]);
    // z̈_c = a_z·x_b + b_z w̄, q̈_b = a_q·x_b + b_q w̄, θ̈_c = a_p2·x_p + bp2 w_d.
    let mut zdd = [0.0f64; CHUNK];
    let mut qdd = [0.0f64; CHUNK];
    let mut tdd = [0.0f64; CHUNK];
    for i in 0..len {
        let x = [0, 1, 2, 3, 4, 5].map(|j| b[recf::XB + j][i]);
        let y = [b[recf::XP][i], b[recf::XP + 1][i], b[recf::XP + 2][i], b[recf::XP + 3][i]];
        let mut sz = kn.a_z[0] * x[0];
        let mut sq = kn.a_q[0] * x[0];
        for j in 1..6 {
            sz += kn.a_z[j] * x[j];
            sq += kn.a_q[j] * x[j];
        }
        zdd[i] = sz + kn.b_z * b[recf::U][i];
        qdd[i] = sq + kn.b_q * b[recf::U][i];
        tdd[i] = (((kn.a_p2[0] * y[0] + kn.a_p2[1] * y[1]) + kn.a_p2[2] * y[2]) + kn.a_p2[3] * y[3])
            + kn.bp2 * b[recf::U + 1][i];
    }
    for i in 0..len {
        out[i] = zdd[i] + qdd[i];
    }
    h.acc[0].extend_from_slice(&out[..len]);
    for i in 0..len {
        out[i] = (zdd[i] + lc * tdd[i]) + phi_c * qdd[i];
    }
    h.acc[1].extend_from_slice(&out[..len]);
    for i in 0..len {
        out[i] = (zdd[i] - lc * tdd[i]) + phi_c * qdd[i];
    }
    h.acc[2].extend_from_slice(&out[..len]);
    for i in 0..len {
        out[i] = (zdd[i] + half_l * tdd[i]) + phi_e * qdd[i];
    }
    h.acc_ends[0].extend_from_slice(&out[..len]);
    for i in 0..len {
        out[i] = (zdd[i] - half_l * tdd[i]) + phi_e * qdd[i];
    }
    h.acc_ends[1].extend_from_slice(&out[..len]);
    // Bogie bounce q2 = z̄ + δ, q4 = z̄ − δ and their rates.
    let mut q2 = [0.0f64; CHUNK];
    let mut q4 = [0.0f64; CHUNK];
    let mut qd2 = [0.0f64; CHUNK];
    let mut qd4 = [0.0f64; CHUNK];
    for i in 0..len {
        q2[i] = b[recf::XB + 1][i] + b[recf::XP + 1][i];
        q4[i] = b[recf::XB + 1][i] - b[recf::XP + 1][i];
        let zbar_d = b[recf::XB + 4][i] + kn.mcw_b * b[recf::U][i];
        let delta_d = b[recf::XP + 3][i] + kn.mcw_p * b[recf::U + 1][i];
        qd2[i] = zbar_d + delta_d;
        qd4[i] = zbar_d - delta_d;
    }
    // Secondary strokes d_2i = z_bi − (z_c ± l_c θ_c + φ_c q_b) (SPEC §9).
    for i in 0..len {
        out[i] = (q2[i] - b[recf::XB][i] - lc * b[recf::XP][i]) - phi_c * b[recf::XB + 2][i];
    }
    h.secondary_stroke[0].extend_from_slice(&out[..len]);
    for i in 0..len {
        out[i] = (q4[i] - b[recf::XB][i] + lc * b[recf::XP][i]) - phi_c * b[recf::XB + 2][i];
    }
    h.secondary_stroke[1].extend_from_slice(&out[..len]);
    // Primary strokes and forces: wheelsets 1, 2 on the front bogie, 3, 4 on the rear.
    let mut frc = [0.0f64; CHUNK];
    for j in 0..4 {
        let (qb, qdb, xt) = if j < 2 { (&q2, &qd2, recf::XF) } else { (&q4, &qd4, recf::XR) };
        let sg = if j % 2 == 0 { -1.0 } else { 1.0 };
        let (k1, c1) = (kn.k1[j], kn.c1[j]);
        let (zj, zdj) = (&b[recf::Z + j], &b[recf::ZD + j]);
        let (th, thd_v) = (&b[xt], &b[xt + 1]);
        let u_t = &b[recf::U + 2 + j / 2];
        for i in 0..len {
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
