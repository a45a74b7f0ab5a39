//! Closed-form polynomial roots for the modal analysis: the quadratic (cancellation-free), the
//! largest real root of a cubic (Cardano / trigonometric form) and the four roots of a quartic
//! (Ferrari), each Newton-polished in f64 or complex arithmetic.

use super::C64;

/// Roots of `x² + p x + q = 0`: `([x1, x2], 0)` when real, `([re, re], im)` for `re ± i im`.
pub(super) fn quadratic(p: f64, q: f64) -> ([f64; 2], f64) {
    let disc = p * p - 4.0 * q;
    if disc >= 0.0 {
        let h = -0.5 * (p + p.signum() * disc.sqrt());
        if h == 0.0 {
            ([0.0, 0.0], 0.0)
        } else {
            ([h, q / h], 0.0)
        }
    } else {
        ([-0.5 * p; 2], 0.5 * (-disc).sqrt())
    }
}

/// The largest real root of `x³ + e2 x² + e1 x + e0 = 0` (Cardano / trigonometric form, then
/// Newton polish).
fn cubic_largest_root(e2: f64, e1: f64, e0: f64) -> f64 {
    let sh = e2 / 3.0;
    let p = e1 - e2 * sh;
    let q = e0 - sh * e1 + 2.0 * sh * sh * sh;
    let disc = 0.25 * q * q + p * p * p / 27.0;
    let t = if disc > 0.0 {
        let u = (-0.5 * q - q.signum() * disc.sqrt()).cbrt();
        if u == 0.0 {
            0.0
        } else {
            u - p / (3.0 * u)
        }
    } else {
        let r = (-p / 3.0).sqrt();
        let cos3 = if r > 0.0 { (-0.5 * q / (r * r * r)).clamp(-1.0, 1.0) } else { 0.0 };
        2.0 * r * (cos3.acos() / 3.0).cos()
    };
    let mut x = t - sh;
    for _ in 0..2 {
        let f = ((x + e2) * x + e1) * x + e0;
        let df = (3.0 * x + 2.0 * e2) * x + e1;
        if df != 0.0 {
            let next = x - f / df;
            if next.is_finite() {
                x = next;
            }
        }
    }
    x
}

/// The four roots of `a4 x⁴ + a3 x³ + a2 x² + a1 x + a0 = 0` (a4, a0 > 0). Real roots have
/// Im = 0; complex roots come as exact conjugate pairs.
///
/// The quartic is scaled to unit root product (`x = w0 μ`, `w0⁴ = a0/a4`). Ferrari's method
/// shifts by a quarter of the root sum, which costs accuracy on roots much smaller than that
/// shift; so it runs on whichever of the polynomial in μ and the one in 1/μ has the smaller root
/// sum. Each root is then polished by Newton steps on the scaled quartic in μ.
pub(super) fn quartic_roots(a4: f64, a3: f64, a2: f64, a1: f64, a0: f64) -> [C64; 4] {
    let w0 = (a0 / a4).sqrt().sqrt();
    let a = a3 / (a4 * w0);
    let b = a2 / (a4 * w0 * w0);
    let c = a1 / (a4 * w0 * w0 * w0);
    let d = a0 / (a4 * (w0 * w0) * (w0 * w0));
    let reversed = a.abs() > c.abs();
    let (mut roots, pair) = if reversed { ferrari(c / d, b / d, a / d, 1.0 / d) } else { ferrari(a, b, c, d) };
    for (i, is_pair) in pair.into_iter().enumerate() {
        if is_pair {
            let mut mu = roots[2 * i];
            if reversed {
                mu = mu.inv();
            }
            let mu = polish_complex(C64::new(mu.re, mu.im.abs()), a, b, c, d) * w0;
            roots[2 * i] = mu;
            roots[2 * i + 1] = mu.conj();
        } else {
            for r in &mut roots[2 * i..2 * i + 2] {
                let mu = if reversed { 1.0 / r.re } else { r.re };
                *r = C64::new(polish_real(mu, a, b, c, d) * w0, 0.0);
            }
        }
    }
    roots
}

/// Ferrari's method for `x⁴ + a x³ + b x² + c x + d = 0`: the roots as two factors' roots
/// (`[f1, f1', f2, f2']`) and whether each factor's roots are a complex pair.
fn ferrari(a: f64, b: f64, c: f64, d: f64) -> ([C64; 4], [bool; 2]) {
    // Depressed quartic in y = x + a/4: y⁴ + P y² + Q y + R.
    let a_2 = a * a;
    let pp = b - 0.375 * a_2;
    let qq = c - 0.5 * a * b + 0.125 * a_2 * a;
    let rr = d - 0.25 * a * c + a_2 * b / 16.0 - 3.0 * a_2 * a_2 / 256.0;
    // (y² + m)² = (2m − P) y² − Q y + (m² − R) is a perfect square at the largest root of the
    // resolvent cubic (it is ≥ P/2); then y⁴ + … = (y² − s y + m + t)(y² + s y + m − t).
    let m = cubic_largest_root(-0.5 * pp, -rr, 0.5 * pp * rr - 0.125 * qq * qq);
    let s2 = (2.0 * m - pp).max(0.0);
    let t2 = (m * m - rr).max(0.0);
    let (s, t) = if s2 >= t2 {
        let s = s2.sqrt();
        (s, if s > 0.0 { 0.5 * qq / s } else { 0.0 })
    } else {
        let t = qq.signum() * t2.sqrt();
        (0.5 * qq / t, t)
    };
    let shift = -0.25 * a;
    let mut roots = [C64::new(0.0, 0.0); 4];
    let mut pair = [false; 2];
    for (i, (p, q)) in [(-s, m + t), (s, m - t)].into_iter().enumerate() {
        let (re, im) = quadratic(p, q);
        pair[i] = im != 0.0;
        roots[2 * i] = C64::new(re[0] + shift, im);
        roots[2 * i + 1] = C64::new(re[1] + shift, -im);
    }
    (roots, pair)
}

/// At most this many Newton steps polish a root (they stop earlier once converged).
const MAX_POLISH: usize = 8;

/// Newton steps on the monic quartic μ⁴ + a μ³ + b μ² + c μ + d at a real root; a step is kept
/// only when it reduces |p|, and the iteration stops at a relative step of 1e-15.
fn polish_real(mut x: f64, a: f64, b: f64, c: f64, d: f64) -> f64 {
    let eval = |x: f64| ((((x + a) * x + b) * x + c) * x + d, ((4.0 * x + 3.0 * a) * x + 2.0 * b) * x + c);
    let (mut f, mut df) = eval(x);
    for _ in 0..MAX_POLISH {
        if f == 0.0 || df == 0.0 {
            break;
        }
        let step = f / df;
        let next = x - step;
        let (f_next, df_next) = eval(next);
        // Keep the step only when it reduces |p| (a NaN never does).
        let improves = f_next.abs() < f.abs();
        if !improves {
            break;
        }
        (x, f, df) = (next, f_next, df_next);
        if step.abs() <= 1e-15 * x.abs() {
            break;
        }
    }
    x
}

/// [`polish_real`] for a complex root.
fn polish_complex(x: C64, a: f64, b: f64, c: f64, d: f64) -> C64 {
    newton_complex(x, false, |x| ((((x + a) * x + b) * x + c) * x + d, ((x * 4.0 + 3.0 * a) * x + 2.0 * b) * x + c))
}

/// Newton steps `x ← x − f/f'` on `eval` (f and f' at x) from `x`: at most [`MAX_POLISH`], a step
/// kept only when it reduces |f| (a NaN never does), stopping at a relative step of 1e-15; with
/// `real` the iterate stays on the real axis.
pub(super) fn newton_complex(mut x: C64, real: bool, eval: impl Fn(C64) -> (C64, C64)) -> C64 {
    let (mut f, mut df) = eval(x);
    for _ in 0..MAX_POLISH {
        if f.norm_sqr() == 0.0 || df.norm_sqr() == 0.0 {
            break;
        }
        let step = f / df;
        let next = if real { C64::new(x.re - step.re, 0.0) } else { x - step };
        let (f_next, df_next) = eval(next);
        let improves = f_next.norm_sqr() < f.norm_sqr();
        if !improves {
            break;
        }
        (x, f, df) = (next, f_next, df_next);
        if step.norm_sqr() <= 1e-30 * x.norm_sqr() {
            break;
        }
    }
    x
}
