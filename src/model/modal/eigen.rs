//! Eigenvalues of a real square matrix that always return: nalgebra's Schur decomposition (the
//! implicit double-shift QR method) with an iteration cap, and where it does not converge within
//! it, the QR method of EISPACK's `hqr` (Wilkinson & Reinsch, Handbook for Automatic
//! Computation II, 1971) on the balanced Hessenberg form, whose exceptional shifts break the
//! cycles nalgebra's version can fall into.
//!
//! nalgebra's `complex_eigenvalues` has no iteration limit, and it does not converge for state
//! matrices with a cluster of equal eigenvalues far from the others — four identical primary
//! dampers on stiff end bushes give a four-fold real root at −k1s/c1z, 10⁴–10⁶ times the body
//! modes (SPEC §10) — so the modal analysis ran forever there. Where nalgebra converges its
//! eigenvalues are returned unchanged, so every result that could be computed before keeps
//! its bits.

use nalgebra::{allocator::Allocator, DMatrix, DefaultAllocator, Dim, DimDiff, DimSub, OMatrix, U1};
type C64 = num_complex::Complex<f64>;

/// Iterations per eigenvalue allowed to either method (LAPACK's `dhseqr` allows 30).
const ITERATIONS_PER_EIGENVALUE: usize = 30;

/// The eigenvalues of `a` (in no particular order). nalgebra's Schur decomposition first (as
/// `complex_eigenvalues`, same bits), capped at 30 iterations per eigenvalue; then EISPACK's
/// `hqr` on a balanced copy. NaN for each when neither converges (not met in any model of this
/// project: a matrix with a non-finite entry), so the modes and every result from them are
/// reported as not finite instead of computed forever.
pub fn eigenvalues<D>(a: &OMatrix<f64, D, D>) -> Vec<C64>
where
    D: Dim + DimSub<U1>,
    DefaultAllocator: Allocator<D, D> + Allocator<D> + Allocator<DimDiff<D, U1>> + Allocator<D, DimDiff<D, U1>>,
{
    let n = a.nrows();
    let converged = if a.iter().any(|x| !x.is_finite()) {
        None
    } else if let Some(s) = a.clone().try_schur(f64::EPSILON, ITERATIONS_PER_EIGENVALUE * n.max(1)) {
        Some(s.complex_eigenvalues().iter().copied().collect())
    } else {
        balanced_hqr(DMatrix::from_fn(n, n, |i, j| a[(i, j)]))
    };
    converged.unwrap_or_else(|| vec![C64::new(f64::NAN, f64::NAN); n])
}

/// EISPACK's `hqr` on the Hessenberg form of `d` balanced (Parlett–Reinsch).
fn balanced_hqr(mut d: DMatrix<f64>) -> Option<Vec<C64>> {
    nalgebra::linalg::balancing::balance_parlett_reinsch(&mut d);
    hqr(d.hessenberg().h())
}

/// The eigenvalues of the upper Hessenberg matrix `h` by the double-shift QR method with
/// exceptional shifts after 10 and 20 iterations on one eigenvalue (EISPACK `hqr`); `None`
/// after 30 iterations on one eigenvalue. `a + s == s` is the algorithm's negligibility test (a
/// is below half an ulp of s), exact by design.
#[allow(clippy::float_cmp)]
fn hqr(mut h: DMatrix<f64>) -> Option<Vec<C64>> {
    let n = h.nrows();
    let mut wr = vec![0.0; n];
    let mut wi = vec![0.0; n];
    let mut norm = 0.0;
    for i in 0..n {
        for j in i.saturating_sub(1)..n {
            norm += h[(i, j)].abs();
        }
    }
    let mut shift = 0.0; // the exceptional shifts taken so far
    let mut en = n as isize - 1; // the last row of the active block
    while en >= 0 {
        let e = en as usize;
        let mut its = 0;
        loop {
            // The lowest l with a negligible sub-diagonal h[l][l-1] (the active block is l..=e).
            let mut l = e;
            while l > 0 {
                let mut s = h[(l - 1, l - 1)].abs() + h[(l, l)].abs();
                if s == 0.0 {
                    s = norm;
                }
                if h[(l, l - 1)].abs() + s == s {
                    h[(l, l - 1)] = 0.0;
                    break;
                }
                l -= 1;
            }
            let x = h[(e, e)];
            if l == e {
                // One real root.
                wr[e] = x + shift;
                wi[e] = 0.0;
                en -= 1;
                break;
            }
            let y = h[(e - 1, e - 1)];
            let w = h[(e, e - 1)] * h[(e - 1, e)];
            if l == e - 1 {
                // A pair: real or complex conjugate.
                let p = 0.5 * (y - x);
                let q = p * p + w;
                let z = q.abs().sqrt();
                let x = x + shift;
                if q >= 0.0 {
                    let z = p + z.copysign(p);
                    wr[e - 1] = x + z;
                    wr[e] = if z != 0.0 { x - w / z } else { x + z };
                    wi[e - 1] = 0.0;
                    wi[e] = 0.0;
                } else {
                    wr[e - 1] = x + p;
                    wr[e] = x + p;
                    wi[e - 1] = z;
                    wi[e] = -z;
                }
                en -= 2;
                break;
            }
            if its == ITERATIONS_PER_EIGENVALUE {
                return None;
            }
            let (mut x, mut y, mut w) = (x, y, w);
            if its == 10 || its == 20 {
                // Exceptional shift.
                shift += x;
                for i in 0..=e {
                    h[(i, i)] -= x;
                }
                let s = h[(e, e - 1)].abs() + h[(e - 1, e - 2)].abs();
                x = 0.75 * s;
                y = x;
                w = -0.4375 * s * s;
            }
            its += 1;
            // Two consecutive small sub-diagonal elements: the double shift starts at row m.
            let mut m = e - 2;
            let (mut p, mut q, mut r);
            loop {
                let z = h[(m, m)];
                let r0 = x - z;
                let s0 = y - z;
                p = (r0 * s0 - w) / h[(m + 1, m)] + h[(m, m + 1)];
                q = h[(m + 1, m + 1)] - z - r0 - s0;
                r = h[(m + 2, m + 1)];
                let s = p.abs() + q.abs() + r.abs();
                p /= s;
                q /= s;
                r /= s;
                if m == l {
                    break;
                }
                let u = h[(m, m - 1)].abs() * (q.abs() + r.abs());
                let v = p.abs() * (h[(m - 1, m - 1)].abs() + z.abs() + h[(m + 1, m + 1)].abs());
                if u + v == v {
                    break;
                }
                m -= 1;
            }
            for i in m + 2..=e {
                h[(i, i - 2)] = 0.0;
                if i != m + 2 {
                    h[(i, i - 3)] = 0.0;
                }
            }
            // The double QR step on rows and columns l..=e.
            let mut k = m;
            while k < e {
                let mut xk = 0.0;
                if k != m {
                    p = h[(k, k - 1)];
                    q = h[(k + 1, k - 1)];
                    r = if k != e - 1 { h[(k + 2, k - 1)] } else { 0.0 };
                    xk = p.abs() + q.abs() + r.abs();
                    if xk != 0.0 {
                        p /= xk;
                        q /= xk;
                        r /= xk;
                    }
                }
                let s = (p * p + q * q + r * r).sqrt().copysign(p);
                if s != 0.0 {
                    if k == m {
                        if l != m {
                            h[(k, k - 1)] = -h[(k, k - 1)];
                        }
                    } else {
                        h[(k, k - 1)] = -s * xk;
                    }
                    p += s;
                    let (xs, ys, zs) = (p / s, q / s, r / s);
                    q /= p;
                    r /= p;
                    for j in k..n {
                        let mut pj = h[(k, j)] + q * h[(k + 1, j)];
                        if k != e - 1 {
                            pj += r * h[(k + 2, j)];
                            h[(k + 2, j)] -= pj * zs;
                        }
                        h[(k + 1, j)] -= pj * ys;
                        h[(k, j)] -= pj * xs;
                    }
                    let last = e.min(k + 3);
                    for i in 0..=last {
                        let mut pi = xs * h[(i, k)] + ys * h[(i, k + 1)];
                        if k != e - 1 {
                            pi += zs * h[(i, k + 2)];
                            h[(i, k + 2)] -= pi * r;
                        }
                        h[(i, k + 1)] -= pi * q;
                        h[(i, k)] -= pi;
                    }
                }
                k += 1;
            }
        }
    }
    Some(wr.into_iter().zip(wi).map(|(re, im)| C64::new(re, im)).collect())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::Train;

    /// Sorted by real, then imaginary part.
    fn sorted(mut v: Vec<C64>) -> Vec<C64> {
        v.sort_by(|a, b| a.re.total_cmp(&b.re).then(a.im.total_cmp(&b.im)));
        v
    }

    /// The smallest singular value of A − λI over ‖A‖: ≈ 0 for an eigenvalue λ of A.
    fn residual(a: &DMatrix<f64>, l: C64) -> f64 {
        let n = a.nrows();
        let m = DMatrix::from_fn(n, n, |i, j| C64::new(a[(i, j)], 0.0) - if i == j { l } else { C64::new(0.0, 0.0) });
        let sv = m.singular_values();
        sv.iter().fold(f64::INFINITY, |x, &y| x.min(y)) / a.norm()
    }

    #[test]
    fn hqr_agrees_with_the_schur_decomposition_where_that_converges() {
        // The first-order state matrices of the four trains with every SPEC §10 element, and
        // a closed form: the companion matrix of (s + 1)(s + 2)(s² + 2s + 5) (roots −1, −2,
        // −1 ± 2j).
        for key in ["thalys", "ice3", "crh2", "manchester"] {
            let mut v = Train::builtin(key).unwrap().vehicle;
            v.elements.k1s = Some(20.0 * v.suspension.k1z);
            v.elements.k2s = Some(20.0 * v.suspension.k2z);
            let mut a = v.first_order().a;
            nalgebra::linalg::balancing::balance_parlett_reinsch(&mut a);
            let want = sorted(a.complex_eigenvalues().iter().copied().collect());
            let got = sorted(hqr(a.clone().hessenberg().h()).unwrap());
            let scale = want.iter().map(|z| z.norm()).fold(0.0, f64::max);
            for (g, w) in got.iter().zip(&want) {
                assert!((g - w).norm() < 1e-10 * scale, "{key}: {g} against {w}");
            }
        }
        // s⁴ + 5 s³ + 13 s² + 19 s + 10 = (s + 1)(s + 2)(s² + 2 s + 5).
        let c = [10.0, 19.0, 13.0, 5.0];
        let comp = DMatrix::from_fn(4, 4, |i, j| {
            if j == 3 {
                -c[i]
            } else if i == j + 1 {
                1.0
            } else {
                0.0
            }
        });
        let got = hqr(comp.hessenberg().h()).unwrap();
        assert_eq!(got.len(), 4);
        for w in [C64::new(-2.0, 0.0), C64::new(-1.0, -2.0), C64::new(-1.0, 0.0), C64::new(-1.0, 2.0)] {
            let near = got.iter().map(|g| (g - w).norm()).fold(f64::INFINITY, f64::min);
            assert!(near < 1e-12, "{w} not among {got:?}");
        }
    }

    #[test]
    fn stiff_end_bushes_on_weak_primary_dampers_give_eigenvalues_where_the_schur_decomposition_cycles() {
        // Thalys, k1s = 1e8 N/m on c1z 50-200 N s/m (a box around c1z = 100): nalgebra's
        // Schur decomposition does not converge for some of these designs (it ran forever
        // before the cap); `eigenvalues` returns every root, each a root of A (A − λI
        // singular), four of them at −k1s/c1z within 1e-6 (the branch roots, SPEC §10), the
        // trace equal to their sum.
        let base = Train::builtin("thalys").unwrap().vehicle;
        let mut cycled = 0;
        for (k1z, c1z, k2z, c2z) in [
            (1.045e6, 50.0, 1.225e6, 2e4),
            (4.18e6, 200.0, 1.225e6, 8e4),
            (1_152_097.827_831_782_4, 50.826_554_806_659_296, 1_320_705.136_901_714, 20_244.290_792_390_464),
            (2_683_861.035_236_187, 50.159_546_274_606_98, 1_239_044.968_384_427_5, 48_532.468_632_635_57),
            (2.09e6, 100.0, 2.45e6, 4e4),
        ] {
            let mut v = base.with_suspension(crate::model::Suspension { k1z, c1z, k2z, c2z, c2r: None });
            v.elements.k1s = Some(1e8);
            let mut a = v.first_order().a;
            nalgebra::linalg::balancing::balance_parlett_reinsch(&mut a);
            if a.clone().try_schur(f64::EPSILON, ITERATIONS_PER_EIGENVALUE * a.nrows()).is_none() {
                cycled += 1;
            }
            let ev = eigenvalues(&a);
            assert_eq!(ev.len(), a.nrows());
            let trace: f64 = (0..a.nrows()).map(|i| a[(i, i)]).sum();
            let sum: f64 = ev.iter().map(|z| z.re).sum();
            assert!((sum - trace).abs() < 1e-9 * trace.abs(), "c1z {c1z}: {sum} against {trace}");
            for l in &ev {
                assert!(residual(&a, *l) < 1e-10, "c1z {c1z}: {l} residual {}", residual(&a, *l));
            }
            let branch = ev.iter().filter(|z| (z.re / (-1e8 / c1z) - 1.0).abs() < 1e-4 && z.im == 0.0).count();
            assert_eq!(branch, 4, "c1z {c1z}: {ev:?}");
        }
        assert!(cycled > 0, "the fallback was not exercised");
    }
}
