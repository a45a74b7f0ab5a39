//! Undamped mode shapes (SPEC §1, §9) for pictures of the modal table: the eigenvectors of
//! K φ = ω² M φ on the full 6- or 7-DOF model with the static stiffnesses (as the undamped
//! table of SPEC §10), each labelled with the modal table's entry of the same frequency. A
//! double root (the front and rear bogie pitch of a symmetric vehicle) is rotated within its
//! plane so that one vector holds the whole of one coordinate and the other none of it: the
//! front and the rear bogie each pitch alone, as the table lists them.

use super::modal::{kind, modes};
use super::Vehicle;
use nalgebra::{DMatrix, DVector, SymmetricEigen};
use std::f64::consts::PI;

/// One undamped mode: its frequency, the modal table's label and its shape.
#[derive(Debug, Clone, PartialEq)]
pub struct ModeShape {
    /// Undamped natural frequency [Hz].
    pub freq_hz: f64,
    /// The modal table's label of the entry at this frequency.
    pub kind: &'static str,
    /// Displacements `[z_c, θ_c, z_b1, θ_b1, z_b2, θ_b2]` (and `q_b` for a flexible body)
    /// [m, rad], mass-normalised (φᵀ M φ = 1) with the largest entry of `√m_i φ_i` positive.
    pub q: Vec<f64>,
}

/// The undamped mode shapes of `vehicle`, by ascending frequency.
pub fn undamped_shapes(vehicle: &Vehicle) -> Vec<ModeShape> {
    let (m, k) = match vehicle.mck7() {
        Some((m, k, ..)) => {
            (m.diagonal().iter().copied().collect::<Vec<f64>>(), DMatrix::from_fn(7, 7, |i, j| k[(i, j)]))
        }
        None => {
            let (k, ..) = vehicle.mck();
            (vehicle.mass_matrix().diagonal().iter().copied().collect(), DMatrix::from_fn(6, 6, |i, j| k[(i, j)]))
        }
    };
    let n = m.len();
    let s: Vec<f64> = m.iter().map(|x| 1.0 / x.sqrt()).collect();
    let eig = SymmetricEigen::new(DMatrix::from_fn(n, n, |i, j| k[(i, j)] * s[i] * s[j]));
    let mut order: Vec<usize> = (0..n).collect();
    order.sort_by(|&a, &b| eig.eigenvalues[a].total_cmp(&eig.eigenvalues[b]));
    let mut lam: Vec<f64> = order.iter().map(|&i| eig.eigenvalues[i]).collect();
    let mut vecs: Vec<DVector<f64>> = order.iter().map(|&i| eig.eigenvectors.column(i).into_owned()).collect();
    // Double roots: rotate the pair so that the first vector holds the coordinate both share
    // most and the second none of it.
    let mut i = 0;
    while i + 1 < n {
        if (lam[i + 1] - lam[i]).abs() <= 1e-9 * lam[i + 1].abs().max(f64::MIN_POSITIVE) {
            let (u, w) = (vecs[i].clone(), vecs[i + 1].clone());
            let d = (0..n)
                .fold(0, |best, r| if u[r].hypot(w[r]) > u[best].hypot(w[best]) * (1.0 + 1e-9) { r } else { best });
            let r = u[d].hypot(w[d]);
            if r > 0.0 {
                vecs[i] = (&u * u[d] + &w * w[d]) / r;
                vecs[i + 1] = (&u * w[d] - &w * u[d]) / r;
                let mean = 0.5 * (lam[i] + lam[i + 1]);
                (lam[i], lam[i + 1]) = (mean, mean);
            }
            i += 2;
        } else {
            i += 1;
        }
    }
    let table = modes(vehicle).undamped;
    let mut used = vec![false; table.len()];
    lam.iter()
        .zip(&vecs)
        .map(|(l, v)| {
            let freq_hz = l.max(0.0).sqrt() / (2.0 * PI);
            let big = (0..n).fold(0, |b, r| if v[r].abs() > v[b].abs() { r } else { b });
            let sign = if v[big] < 0.0 { -1.0 } else { 1.0 };
            let q: Vec<f64> = (0..n).map(|r| sign * v[r] * s[r]).collect();
            ModeShape { freq_hz, kind: label(&table, &mut used, freq_hz, &q), q }
        })
        .collect()
}

/// The label of the unused table entry nearest `freq_hz`; among entries of equal frequency
/// (a double root) the bogie-pitch entry of the bogie that pitches in `q`.
fn label(table: &[super::modal::UndampedMode], used: &mut [bool], freq_hz: f64, q: &[f64]) -> &'static str {
    let near = |k: usize| (table[k].freq_hz - freq_hz).abs();
    let Some(best) = (0..table.len()).filter(|&k| !used[k]).min_by(|&a, &b| near(a).total_cmp(&near(b))) else {
        return "mode";
    };
    let tied: Vec<usize> =
        (0..table.len()).filter(|&k| !used[k] && near(k) <= near(best) + 1e-6 * freq_hz.max(1e-9)).collect();
    let front = q[super::dof::THB1].abs() >= q[super::dof::THB2].abs();
    let want = if front { kind::BOGIE_PITCH_FRONT } else { kind::BOGIE_PITCH_REAR };
    let pick = tied.iter().copied().find(|&k| table[k].kind == want).unwrap_or(best);
    used[pick] = true;
    table[pick].kind
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::Train;
    use crate::model::dof;
    use crate::model::flex::BodyFlex;

    /// K φ = ω² M φ for every shape (the residual relative to ‖K φ‖), and φᵀ M φ = 1.
    fn check_eigen(v: &Vehicle, shapes: &[ModeShape]) {
        let (m, k) = match v.mck7() {
            Some((m, k, ..)) => (DMatrix::from_fn(7, 7, |i, j| m[(i, j)]), DMatrix::from_fn(7, 7, |i, j| k[(i, j)])),
            None => {
                let (k, ..) = v.mck();
                let m = v.mass_matrix();
                (DMatrix::from_fn(6, 6, |i, j| m[(i, j)]), DMatrix::from_fn(6, 6, |i, j| k[(i, j)]))
            }
        };
        for sh in shapes {
            let phi = DVector::from_vec(sh.q.clone());
            let w2 = (2.0 * PI * sh.freq_hz).powi(2);
            let r = &k * &phi - &m * &phi * w2;
            assert!(r.norm() < 1e-9 * (&k * &phi).norm(), "{}: residual {}", sh.kind, r.norm());
            assert!(((phi.transpose() * &m * &phi)[0] - 1.0).abs() < 1e-9);
        }
    }

    #[test]
    fn thalys_shapes_are_the_modal_table_with_each_bogie_pitching_alone() {
        let v = Train::builtin("thalys").unwrap().vehicle;
        let shapes = undamped_shapes(&v);
        check_eigen(&v, &shapes);
        // SPEC §7: undamped 1.6819, 2.3515, 7.3018, 7.4435, 9.1108, 9.1108 Hz.
        let want = [1.6819, 2.3515, 7.3018, 7.4435, 9.1108, 9.1108];
        for (sh, f) in shapes.iter().zip(want) {
            assert!((sh.freq_hz - f).abs() < 1e-4, "{} {}", sh.kind, sh.freq_hz);
        }
        assert_eq!(shapes[0].kind, kind::BODY_BOUNCE);
        assert_eq!(shapes[1].kind, kind::BODY_PITCH);
        // The double root: one shape is the front bogie pitching alone, the other the rear.
        let (a, b) = (&shapes[4], &shapes[5]);
        assert_eq!((a.kind, b.kind), (kind::BOGIE_PITCH_FRONT, kind::BOGIE_PITCH_REAR));
        for (sh, own, other) in [(a, dof::THB1, dof::THB2), (b, dof::THB2, dof::THB1)] {
            assert!(sh.q[other].abs() < 1e-9 * sh.q[own].abs(), "{:?}", sh.q);
            assert!(sh.q[dof::ZC].abs() < 1e-9 * sh.q[own].abs(), "bogie pitch reaches the body: {:?}", sh.q);
        }
        // Body bounce: body and both bogies in phase, no pitch (symmetric vehicle).
        let q = &shapes[0].q;
        assert!(q[dof::ZC] > 0.0 && q[dof::ZB1] > 0.0 && (q[dof::ZB1] - q[dof::ZB2]).abs() < 1e-9 * q[dof::ZB1]);
        assert!(q[dof::THC].abs() < 1e-9 * q[dof::ZC]);
    }

    #[test]
    fn a_flexible_body_has_its_bending_shape() {
        let mut v = Train::builtin("thalys").unwrap().vehicle;
        v.flex = Some(BodyFlex { length_m: 25.5, bending_hz: 10.0, damping_ratio: 0.02 });
        let shapes = undamped_shapes(&v);
        assert_eq!(shapes.len(), 7);
        check_eigen(&v, &shapes);
        // SPEC §9: the bending entry at 10.1990 Hz.
        let b = shapes.iter().find(|s| s.kind == kind::BODY_BENDING).unwrap();
        assert!((b.freq_hz - 10.1990).abs() < 2e-3, "{}", b.freq_hz);
        assert!(b.q[dof::QB].abs() > b.q[dof::ZC].abs());
    }
}
