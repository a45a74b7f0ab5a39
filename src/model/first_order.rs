//! The first-order (state-space) form of the vehicle with SPEC §10's series branches: states
//! `x = [q, q̇, y]` with one state per series branch, the branch's own damper deflection `y`
//! (`c ẏ = k_s (d − y)`, branch force `k_s (d − y)` on the element deflection `d`). Without
//! elements it is the usual `[q, q̇]` system (12 states, or 14 with the bending coordinate).
//!
//! ```text
//! M q̈ = −K q − C q̇ + K_w z_w + C_w ż_w − Σ_b k_sb g_b (g_bᵀ q + h_bᵀ z_w − y_b)
//! ẏ_b = (k_sb / c_b) (g_bᵀ q + h_bᵀ z_w − y_b)
//! ```
//!
//! with K the parallel stiffnesses (k_1z, k_2z and the bending stiffness), C the ideal dashpots
//! only (a damper with a series stiffness is a branch instead), g_b the gradient of the branch's
//! element (d = g_bᵀ q + h_bᵀ z_w, h_b the unit vector of its wheelset for a primary element).
//! Used by the damped modes and the time domain; the frequency domain uses the equivalent
//! complex stiffnesses directly ([`Vehicle::element_values_at`]).

use super::Vehicle;
use nalgebra::{DMatrix, DVector};

/// Which element a series branch belongs to.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum BranchOf {
    /// The damper of primary element `j` (wheelsets 0–3) on its end bushes (`k1s`).
    PrimaryDamper(usize),
    /// The damper of secondary element `i` (front 0, rear 1) on its end bushes (`k2s`).
    SecondaryDamper(usize),
    /// The air-spring reservoir branch of secondary element `i` (`k2r` with `c2r`).
    Reservoir(usize),
}

/// One series (Maxwell) branch: a dashpot `c` in series with a stiffness `ks`.
#[derive(Debug, Clone, PartialEq)]
pub struct Branch {
    /// The element it belongs to.
    pub of: BranchOf,
    /// Damping [N·s/m].
    pub c: f64,
    /// Series stiffness [N/m].
    pub ks: f64,
    /// Gradient of the element deflection with respect to q (length = number of coordinates).
    pub g: DVector<f64>,
    /// The wheelset whose input adds to the deflection (primary elements).
    pub wheelset: Option<usize>,
}

/// The first-order system `ẋ = A x + B_z z_w + B_ż ż_w`.
#[derive(Debug, Clone, PartialEq)]
pub struct FirstOrder {
    /// Number of coordinates n (6 rigid, 7 with the bending coordinate).
    pub n: usize,
    /// State matrix (2n + branches square).
    pub a: DMatrix<f64>,
    /// Input matrix of the wheelset displacements (states × 4).
    pub b_z: DMatrix<f64>,
    /// Input matrix of the wheelset velocities (states × 4).
    pub b_zdot: DMatrix<f64>,
    /// The series branches, in state order after `[q, q̇]`.
    pub branches: Vec<Branch>,
    /// Mass matrix, parallel stiffness and ideal damping (n × n), and their input columns (n × 4).
    pub m: DMatrix<f64>,
    /// Parallel stiffness.
    pub k: DMatrix<f64>,
    /// Ideal damping.
    pub c: DMatrix<f64>,
    /// Stiffness input columns.
    pub kw: DMatrix<f64>,
    /// Damping input columns.
    pub cw: DMatrix<f64>,
}

impl FirstOrder {
    /// Number of states, 2n + branches.
    pub fn states(&self) -> usize {
        2 * self.n + self.branches.len()
    }
}

impl Vehicle {
    /// The series branches of SPEC §10 with the gradients of their elements (none without
    /// elements). Order: primary dampers 1–4, secondary dampers front/rear, reservoirs
    /// front/rear (each only when present).
    pub fn branches(&self) -> Vec<Branch> {
        let n = self.ndof();
        let e = self.element_values();
        let o = &self.elements;
        let pad = |g: &[f64]| DVector::from_fn(n, |i, _| g.get(i).copied().unwrap_or(0.0));
        let primary = self.primary_gradients();
        let secondary: Vec<DVector<f64>> = match self.secondary_gradients7() {
            Some(g7) => g7.iter().map(|g| pad(g.as_slice())).collect(),
            None => self.secondary_gradients().iter().map(|g| pad(g.as_slice())).collect(),
        };
        let mut out = Vec::new();
        if let Some(ks) = o.k1s {
            for (j, g) in primary.iter().enumerate() {
                out.push(Branch {
                    of: BranchOf::PrimaryDamper(j),
                    c: e.c1[j],
                    ks,
                    g: pad(g.as_slice()),
                    wheelset: Some(j),
                });
            }
        }
        if let Some(ks) = o.k2s {
            for (i, g) in secondary.iter().enumerate() {
                out.push(Branch { of: BranchOf::SecondaryDamper(i), c: e.c2[i], ks, g: g.clone(), wheelset: None });
            }
        }
        if let (Some(ks), Some(c)) = (o.k2r, o.c2r) {
            for (i, g) in secondary.iter().enumerate() {
                out.push(Branch { of: BranchOf::Reservoir(i), c, ks, g: g.clone(), wheelset: None });
            }
        }
        out
    }

    /// The first-order system with the branch states (module docs).
    pub fn first_order(&self) -> FirstOrder {
        let n = self.ndof();
        let mut e = self.element_values();
        if self.elements.k1s.is_some() {
            e.c1 = [0.0; 4];
        }
        if self.elements.k2s.is_some() {
            e.c2 = [0.0; 2];
        }
        let (m, k, c, kw, cw) = match self.mck7_of(&e) {
            Some((m, k, c, kw, cw)) => (dm(&m), dm(&k), dm(&c), dm(&kw), dm(&cw)),
            None => {
                let (k, c, kw, cw) = self.mck_of(&e);
                (dm(&self.mass_matrix()), dm(&k), dm(&c), dm(&kw), dm(&cw))
            }
        };
        let branches = self.branches();
        let nb = branches.len();
        let ns = 2 * n + nb;
        let m_inv = DMatrix::from_diagonal(&m.diagonal().map(|x| 1.0 / x));
        let mut a = DMatrix::zeros(ns, ns);
        let mut b_z = DMatrix::zeros(ns, 4);
        let mut b_zdot = DMatrix::zeros(ns, 4);
        a.view_mut((0, n), (n, n)).copy_from(&DMatrix::identity(n, n));
        let mut k_total = k.clone();
        let mut kw_total = kw.clone();
        for (b, br) in branches.iter().enumerate() {
            let col = 2 * n + b;
            k_total += br.ks * &br.g * br.g.transpose();
            if let Some(j) = br.wheelset {
                let mut c_j = kw_total.column(j).clone_owned();
                c_j -= br.ks * &br.g;
                kw_total.set_column(j, &c_j);
            }
            // M q̈ += k_s g y_b
            let force = &m_inv * (br.ks * &br.g);
            a.view_mut((n, col), (n, 1)).copy_from(&force);
            // ẏ_b = (k_s/c)(gᵀ q + h z − y_b)
            let rate = br.ks / br.c;
            for i in 0..n {
                a[(col, i)] = rate * br.g[i];
            }
            a[(col, col)] = -rate;
            if let Some(j) = br.wheelset {
                b_z[(col, j)] = rate;
            }
        }
        a.view_mut((n, 0), (n, n)).copy_from(&(-&m_inv * &k_total));
        a.view_mut((n, n), (n, n)).copy_from(&(-&m_inv * &c));
        b_z.view_mut((n, 0), (n, 4)).copy_from(&(&m_inv * &kw_total));
        b_zdot.view_mut((n, 0), (n, 4)).copy_from(&(&m_inv * &cw));
        FirstOrder { n, a, b_z, b_zdot, branches, m, k, c, kw, cw }
    }
}

fn dm<const R: usize, const C: usize>(x: &nalgebra::SMatrix<f64, R, C>) -> DMatrix<f64> {
    DMatrix::from_fn(R, C, |i, j| x[(i, j)])
}

/// The branch force `k_s (d − y)` of branch `b` for deflection `d` and damper deflection `y`.
pub fn branch_force(b: &Branch, d: f64, y: f64) -> f64 {
    b.ks * (d - y)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::Train;
    use crate::model::{BodyFlex, ElementOptions};
    use crate::response::freq::{delay_phasors, harmonic_response};
    use num_complex::Complex64;

    fn with_all(key: &str, flex: bool) -> Vehicle {
        let mut v = Train::builtin(key).unwrap().vehicle;
        v.elements = ElementOptions { k1s: Some(3e7), k2s: Some(5e6), k2r: Some(1.5e6), c2r: Some(60e3) };
        if flex {
            v.flex = Some(BodyFlex { length_m: 2.0 * v.l_c + 6.8, bending_hz: 9.0, damping_ratio: 0.02 });
        }
        v
    }

    #[test]
    fn first_order_transfer_equals_the_complex_element_stiffnesses() {
        // Two formulations of SPEC §10: the branch states of the first-order system, solved at
        // s = jω, and the complex stiffnesses z_e(ω) of the frequency domain.
        for (key, flex) in [("thalys", false), ("ice3", true), ("crh2", false), ("manchester", true)] {
            let v = with_all(key, flex);
            let fo = v.first_order();
            assert_eq!(fo.states(), 2 * v.ndof() + 8);
            for f_hz in [0.7, 2.0, 8.0, 12.0, 30.0] {
                let w = 2.0 * std::f64::consts::PI * f_hz;
                let z = delay_phasors(&v, f_hz, 70.0);
                let ns = fo.states();
                let s = Complex64::new(0.0, w);
                let lhs = DMatrix::from_fn(ns, ns, |i, j| {
                    let d = if i == j { s } else { Complex64::new(0.0, 0.0) };
                    d - fo.a[(i, j)]
                });
                let rhs =
                    DVector::from_fn(ns, |i, _| (0..4).map(|j| (s * fo.b_zdot[(i, j)] + fo.b_z[(i, j)]) * z[j]).sum());
                let x = lhs.lu().solve(&rhs).unwrap();
                let h = harmonic_response(&v, f_hz, z);
                let scale = h.q.iter().map(|q| q.norm()).fold(0.0, f64::max);
                for i in 0..6 {
                    assert!((x[i] - h.q[i]).norm() <= 1e-9 * scale, "{key} {f_hz} Hz q{i}: {} vs {}", x[i], h.q[i]);
                }
                if flex {
                    assert!((x[6] - h.q_b).norm() <= 1e-9 * scale, "{key} q_b");
                }
            }
        }
    }
}
