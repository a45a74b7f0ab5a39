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
//!
//! For the damped modes this file also gives the dynamic stiffness of the same system at a
//! complex `s`, `D(s) = s²M + sC + K + Σ_b M_b(s) g_b g_bᵀ` with the Maxwell branch
//! `M_b(s) = s c_b k_sb / (k_sb + s c_b)` ([`FirstOrder::dynamic_stiffness`]): the eigenvalues of
//! `A` are the roots of `det D(s)` (eliminating `y_b = k_sb/(k_sb + s c_b) d_b`), their
//! displacement parts the null vectors of `D(λ)` ([`FirstOrder::null_vector`]); a root is
//! refined on `D` ([`FirstOrder::refine_eigenvalue`]) and the energy of a mode split between the
//! masses and parallel springs and the series springs of each branch
//! ([`FirstOrder::series_energy_shares`]).

use super::Vehicle;
use nalgebra::{Complex, DMatrix, DVector};

type C64 = Complex<f64>;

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

    /// The dynamic stiffness `D(s) = s²M + sC + K + Σ_b M_b(s) g_b g_bᵀ` (module docs; K and C
    /// the parallel springs and ideal dashpots, with the bending diagonal of a flexible body) and
    /// its derivative `D'(s) = 2sM + C + Σ_b c_b k_sb² / (k_sb + s c_b)² g_b g_bᵀ` (n × n, complex
    /// symmetric).
    pub fn dynamic_stiffness(&self, s: C64) -> (DMatrix<C64>, DMatrix<C64>) {
        let n = self.n;
        let mut d = DMatrix::from_fn(n, n, |i, j| s * s * self.m[(i, j)] + s * self.c[(i, j)] + self.k[(i, j)]);
        let mut dd = DMatrix::from_fn(n, n, |i, j| s * (2.0 * self.m[(i, j)]) + self.c[(i, j)]);
        for b in &self.branches {
            let den = s * b.c + b.ks;
            let z = s * (b.c * b.ks) / den;
            let dz = C64::new(b.c * b.ks * b.ks, 0.0) / (den * den);
            for i in 0..n {
                for j in 0..n {
                    let gg = b.g[i] * b.g[j];
                    if gg != 0.0 {
                        d[(i, j)] += z * gg;
                        dd[(i, j)] += dz * gg;
                    }
                }
            }
        }
        (d, dd)
    }

    /// `σ_min / σ_max` of `D(λ)` and the right singular vector of `σ_min`: the displacement part
    /// φ of the mode at λ (unit length; `D(λ) φ ≈ 0`).
    pub fn null_vector(&self, lambda: C64) -> (f64, DVector<C64>) {
        let (d, _) = self.dynamic_stiffness(lambda);
        null_vector_of(d)
    }

    /// An eigenvalue `lambda0` of [`FirstOrder::a`] refined as a root of `det D(s)`: Newton steps
    /// on the Rayleigh functional `r(μ) = φᵀ D(μ) φ` (D is complex symmetric, so φ is its left and
    /// right null vector, and the step converges quadratically, also at the double roots of two
    /// identical bogies), φ renewed from the SVD after each step. A step is kept only when it
    /// lowers `σ_min / σ_max` of `D`; the refinement never moves the root by more than
    /// 1e-6 |λ0| (the value from the state matrix stays otherwise), and a real `lambda0` stays
    /// real.
    pub fn refine_eigenvalue(&self, lambda0: C64) -> C64 {
        let real = lambda0.im == 0.0;
        let (mut ratio, mut phi) = self.null_vector(lambda0);
        let mut lambda = lambda0;
        for _ in 0..MAX_REFINE {
            if ratio.is_nan() || ratio <= 1e-15 {
                break;
            }
            let (d, dd) = self.dynamic_stiffness(lambda);
            let r = bilinear(&phi, &d);
            let dr = bilinear(&phi, &dd);
            let mut next = lambda - r / dr;
            if real {
                next.im = 0.0;
            }
            if !(next.re.is_finite() && next.im.is_finite()) || (next - lambda0).norm() > 1e-6 * lambda0.norm() {
                break;
            }
            let (ratio_next, phi_next) = self.null_vector(next);
            if ratio_next.is_nan() || ratio_next >= ratio {
                break;
            }
            (lambda, ratio, phi) = (next, ratio_next, phi_next);
        }
        lambda
    }

    /// The share of a mode's energy (λ, displacement part φ of unit length) held in the series
    /// springs of each kind of branch: `[primary dampers, secondary dampers, reservoirs]`, each
    /// `E_b / (T + V + Σ_b E_b)` with the kinetic energy `T = |λ|² φᴴMφ`, the parallel springs'
    /// `V = φᴴKφ` and the series spring's `E_b = k_sb |d_b − y_b|²`, `d_b − y_b = λ/(λ + k_sb/c_b)
    /// g_bᵀφ` (the factors ½ cancel). All 0 without branches.
    pub fn series_energy_shares(&self, lambda: C64, phi: &DVector<C64>) -> [f64; 3] {
        let n = self.n;
        let kinetic: f64 = (0..n).map(|i| self.m[(i, i)] * phi[i].norm_sqr()).sum::<f64>() * lambda.norm_sqr();
        let mut parallel = 0.0;
        for i in 0..n {
            for j in 0..n {
                parallel += (phi[i].conj() * phi[j]).re * self.k[(i, j)];
            }
        }
        let mut series = [0.0; 3];
        for b in &self.branches {
            let d: C64 = (0..n).map(|i| phi[i] * b.g[i]).sum();
            let rel = lambda / (lambda + b.ks / b.c);
            let e = b.ks * (rel * d).norm_sqr();
            let kind = match b.of {
                BranchOf::PrimaryDamper(_) => 0,
                BranchOf::SecondaryDamper(_) => 1,
                BranchOf::Reservoir(_) => 2,
            };
            series[kind] += e;
        }
        let total = kinetic + parallel + series.iter().sum::<f64>();
        if total.is_finite() {
            series.map(|e| e / total)
        } else {
            // λ = −k_s/c exactly: all the energy is in that branch's spring.
            series.map(|e| if e.is_finite() { 0.0 } else { 1.0 })
        }
    }
}

/// At most this many refinement steps per eigenvalue (they stop earlier once converged).
const MAX_REFINE: usize = 8;

/// `φᵀ D φ` (bilinear, no conjugate: D is complex symmetric).
fn bilinear(phi: &DVector<C64>, d: &DMatrix<C64>) -> C64 {
    (phi.transpose() * d * phi)[0]
}

/// `σ_min / σ_max` of `d` and the right singular vector of `σ_min`; `(NaN, 0)` when `d` is not
/// finite (λ on a branch pole `−k_s/c`) or the SVD does not converge.
fn null_vector_of(d: DMatrix<C64>) -> (f64, DVector<C64>) {
    let n = d.nrows();
    let failed = || (f64::NAN, DVector::zeros(n));
    if !d.iter().all(|z| z.re.is_finite() && z.im.is_finite()) {
        return failed();
    }
    let Some(svd) = d.try_svd(false, true, f64::EPSILON, 1000) else {
        return failed();
    };
    let v_t = svd.v_t.expect("requested V^T");
    let sv = &svd.singular_values;
    let (mut lo, mut hi) = (0, 0);
    for i in 1..sv.len() {
        if sv[i] < sv[lo] {
            lo = i;
        }
        if sv[i] > sv[hi] {
            hi = i;
        }
    }
    let phi = v_t.row(lo).transpose().map(|z| z.conj());
    (sv[lo] / sv[hi], phi)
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
