//! Rational transfer functions `H(s) = N(s) / D(s)` with real coefficients, used to state the
//! comfort weightings once and evaluate them on the jω axis, and their realisation as
//! discrete-time filters for sampled signals (SPEC §2.3 last point): polynomial roots, partial
//! fractions, exact first-order-hold discretisation ([`DiscreteFilter`]) and the fused bank that
//! runs B_v, Wk and Wb on two signals in one pass.

use crate::error::{Error, Result};
use crate::response::simd::{selected_kernel, Kernel};
use nalgebra::DMatrix;
use num_complex::Complex64;

/// `H(s) = Σ num[i] sⁱ / Σ den[i] sⁱ`, coefficients in ascending powers of s (s in rad/s).
#[derive(Debug, Clone, PartialEq)]
pub struct Rational {
    /// Numerator coefficients, ascending powers of s.
    pub num: Vec<f64>,
    /// Denominator coefficients, ascending powers of s.
    pub den: Vec<f64>,
}

fn poly_eval(c: &[f64], s: Complex64) -> Complex64 {
    c.iter().rev().fold(Complex64::new(0.0, 0.0), |acc, &a| acc * s + a)
}

fn poly_mul(a: &[f64], b: &[f64]) -> Vec<f64> {
    let mut out = vec![0.0; a.len() + b.len() - 1];
    for (i, &x) in a.iter().enumerate() {
        for (j, &y) in b.iter().enumerate() {
            out[i + j] += x * y;
        }
    }
    out
}

impl Rational {
    /// A constant gain.
    pub fn gain(k: f64) -> Self {
        Rational { num: vec![k], den: vec![1.0] }
    }
    /// Value at complex `s` [rad/s].
    pub fn eval(&self, s: Complex64) -> Complex64 {
        poly_eval(&self.num, s) / poly_eval(&self.den, s)
    }
    /// |H(j 2π f)| at frequency `f_hz` [Hz].
    pub fn magnitude_at_hz(&self, f_hz: f64) -> f64 {
        self.eval(Complex64::new(0.0, 2.0 * std::f64::consts::PI * f_hz)).norm()
    }
    /// Series connection `self · other`.
    pub fn mul(&self, other: &Rational) -> Rational {
        Rational { num: poly_mul(&self.num, &other.num), den: poly_mul(&self.den, &other.den) }
    }
    /// Substitutes `s → s / scale` (e.g. scale = 2π turns a polynomial in f into one in ω).
    pub fn scaled_variable(&self, scale: f64) -> Rational {
        let sc = |c: &[f64]| c.iter().enumerate().map(|(i, &a)| a / scale.powi(i as i32)).collect();
        Rational { num: sc(&self.num), den: sc(&self.den) }
    }
}

/// One mode of a discretised filter in the form `η_{k+1} = a η_k + g u_k`, contributing
/// `2 Re η_k` (complex pair) or `η_k` (real pole) to the output.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Mode {
    a: Complex64,
    g: Complex64,
    /// η_0 = init · u_0 (zero physical state at t_0).
    init: Complex64,
    pair: bool,
}

/// A rational weighting `H(s)` realised in parallel modal form and discretised exactly for
/// piecewise-linear input (first-order hold) at step `dt`, starting from zero state.
///
/// Each pole `p` with residue `r` is the state `ξ̇ = p ξ + u`; over one step
/// `ξ_{k+1} = e^{ph} ξ_k + h φ₁(ph) u_k + h φ₂(ph)(u_{k+1} − u_k)`, φ₁(z) = (e^z − 1)/z,
/// φ₂(z) = (e^z − 1 − z)/z² (series for small |z|). Poles must be simple (checked).
#[derive(Debug, Clone, PartialEq)]
pub struct DiscreteFilter {
    modes: Vec<Mode>,
    d: f64,
    dt: f64,
}

fn poly_deriv(c: &[f64]) -> Vec<f64> {
    c.iter().enumerate().skip(1).map(|(i, &a)| a * i as f64).collect()
}

fn trim(c: &[f64]) -> Vec<f64> {
    let mut v = c.to_vec();
    while v.len() > 1 && v.last().is_some_and(|x| *x == 0.0) {
        v.pop();
    }
    v
}

/// Roots of a real polynomial (ascending coefficients), from the companion matrix of the
/// polynomial in a scaled variable, polished by Newton's method on the original.
fn roots(c: &[f64]) -> Vec<Complex64> {
    let c = trim(c);
    let n = c.len() - 1;
    if n == 0 {
        return Vec::new();
    }
    // s = scale · t with scale the geometric mean root modulus.
    let scale = (c[0].abs() / c[n].abs()).powf(1.0 / n as f64);
    let scale = if scale.is_finite() && scale > 0.0 { scale } else { 1.0 };
    let ct: Vec<f64> = c.iter().enumerate().map(|(i, &a)| a * scale.powi(i as i32)).collect();
    let lead = ct[n];
    let mut comp = DMatrix::<f64>::zeros(n, n);
    for i in 1..n {
        comp[(i, i - 1)] = 1.0;
    }
    for i in 0..n {
        comp[(i, n - 1)] = -ct[i] / lead;
    }
    let dc = poly_deriv(&c);
    comp.complex_eigenvalues()
        .iter()
        .map(|t| {
            let mut s = t * scale;
            for _ in 0..4 {
                let f = poly_eval(&c, s);
                let fd = poly_eval(&dc, s);
                if fd.norm() > 0.0 {
                    let step = f / fd;
                    if step.norm() < 0.1 * s.norm().max(1e-300) {
                        s -= step;
                    }
                }
            }
            s
        })
        .collect()
}

/// φ₁(z) = (e^z − 1)/z and φ₂(z) = (e^z − 1 − z)/z², by series for |z| < 0.1.
fn phi12(z: Complex64) -> (Complex64, Complex64) {
    if z.norm() < 0.1 {
        // Σ z^k/(k+1)!, Σ z^k/(k+2)!
        let mut p1 = Complex64::new(0.0, 0.0);
        let mut p2 = Complex64::new(0.0, 0.0);
        let mut term = Complex64::new(1.0, 0.0); // z^k / k!
        for k in 0..18 {
            p1 += term / (k as f64 + 1.0);
            p2 += term / ((k as f64 + 1.0) * (k as f64 + 2.0));
            term = term * z / (k as f64 + 1.0);
        }
        (p1, p2)
    } else {
        let e = z.exp();
        ((e - 1.0) / z, (e - 1.0 - z) / (z * z))
    }
}

impl DiscreteFilter {
    /// Realises `h` (proper, stable, simple poles) for samples at spacing `dt` [s].
    pub fn new(h: &Rational, dt: f64) -> Result<DiscreteFilter> {
        if !(dt.is_finite() && dt > 0.0) {
            return Err(Error::invalid("dt", dt, "a time step > 0 s"));
        }
        let den = trim(&h.den);
        let mut num = trim(&h.num);
        let nd = den.len() - 1;
        if num.len() - 1 > nd {
            return Err(Error::Unsupported("filter is not proper (numerator degree > denominator degree)".into()));
        }
        let mut d = 0.0;
        if num.len() - 1 == nd {
            d = num[nd] / den[nd];
            for i in 0..=nd {
                num[i] -= d * den[i];
            }
        }
        let poles = roots(&den);
        let dd = poly_deriv(&den);
        for (i, p) in poles.iter().enumerate() {
            if p.re >= 0.0 {
                return Err(Error::Unsupported(format!("filter pole {p} is not stable")));
            }
            for q in &poles[i + 1..] {
                if (p - q).norm() < 1e-6 * p.norm() {
                    return Err(Error::Unsupported("filter has a repeated pole; not supported".into()));
                }
            }
        }
        let mut modes = Vec::new();
        for p in &poles {
            let real = p.im.abs() <= 1e-9 * p.norm();
            if !real && p.im < 0.0 {
                continue;
            }
            let p = if real { Complex64::new(p.re, 0.0) } else { *p };
            let mut r = poly_eval(&num, p) / poly_eval(&dd, p);
            if real {
                r.im = 0.0;
            }
            let z = p * dt;
            let (p1, p2) = phi12(z);
            let a = z.exp();
            let b1 = p2 * dt;
            let b0 = p1 * dt - b1;
            // ζ = ξ − b1 u: ζ' = a ζ + (a b1 + b0) u; η = r ζ; y = (2)Re η + (2)Re(r b1) u.
            let g = r * (a * b1 + b0);
            let rb1 = r * b1;
            let w = if real { 1.0 } else { 2.0 };
            d += w * rb1.re;
            modes.push(Mode { a, g, init: -rb1, pair: !real });
        }
        Ok(DiscreteFilter { modes, d, dt })
    }

    /// Time step the filter was discretised for [s].
    pub fn dt(&self) -> f64 {
        self.dt
    }

    /// Filters `u` (samples at `t_k = k·dt`, linear in between) from zero state into `y`
    /// (resized to `u.len()`).
    pub fn apply_into(&self, u: &[f64], y: &mut Vec<f64>) {
        y.clear();
        y.resize(u.len(), 0.0);
        if u.is_empty() {
            return;
        }
        let mut eta: Vec<Complex64> = self.modes.iter().map(|m| m.init * u[0]).collect();
        for (k, &uk) in u.iter().enumerate() {
            let mut acc = self.d * uk;
            for (m, e) in self.modes.iter().zip(eta.iter_mut()) {
                acc += if m.pair { 2.0 * e.re } else { e.re };
                *e = m.a * *e + m.g * uk;
            }
            y[k] = acc;
        }
    }

    /// Filters `u` from zero state.
    pub fn apply(&self, u: &[f64]) -> Vec<f64> {
        let mut y = Vec::new();
        self.apply_into(u, &mut y);
        y
    }

    /// Filters two signals of equal length together (same result as two [`Self::apply_into`]
    /// calls, faster: the modes of both signals are updated as one fixed-width lane array).
    pub fn apply_pair_into(&self, u1: &[f64], u2: &[f64], y1: &mut Vec<f64>, y2: &mut Vec<f64>) {
        assert_eq!(u1.len(), u2.len());
        const L: usize = 16;
        if 2 * self.modes.len() > L {
            self.apply_into(u1, y1);
            self.apply_into(u2, y2);
            return;
        }
        y1.clear();
        y2.clear();
        y1.resize(u1.len(), 0.0);
        y2.resize(u1.len(), 0.0);
        if u1.is_empty() {
            return;
        }
        // Lane 2i is mode i on signal 1, lane 2i+1 mode i on signal 2; unused lanes stay 0.
        let (mut re, mut im) = ([0.0f64; L], [0.0f64; L]);
        let (mut w, mut ar, mut ai, mut gr, mut gi) = ([0.0f64; L], [0.0f64; L], [0.0f64; L], [0.0f64; L], [0.0f64; L]);
        for (i, m) in self.modes.iter().enumerate() {
            for (l, u0) in [(2 * i, u1[0]), (2 * i + 1, u2[0])] {
                let e = m.init * u0;
                re[l] = e.re;
                im[l] = e.im;
                w[l] = if m.pair { 2.0 } else { 1.0 };
                ar[l] = m.a.re;
                ai[l] = m.a.im;
                gr[l] = m.g.re;
                gi[l] = m.g.im;
            }
        }
        for k in 0..u1.len() {
            let mut ul = [0.0f64; L];
            for l in 0..L / 2 {
                ul[2 * l] = u1[k];
                ul[2 * l + 1] = u2[k];
            }
            let mut acc = [0.0f64; L];
            for l in 0..L {
                acc[l] = w[l] * re[l];
                let nr = ar[l] * re[l] - ai[l] * im[l] + gr[l] * ul[l];
                let ni = ar[l] * im[l] + ai[l] * re[l] + gi[l] * ul[l];
                re[l] = nr;
                im[l] = ni;
            }
            let (mut s1, mut s2) = (self.d * u1[k], self.d * u2[k]);
            for i in 0..self.modes.len() {
                s1 += acc[2 * i];
                s2 += acc[2 * i + 1];
            }
            y1[k] = s1;
            y2[k] = s2;
        }
    }
}

// ---------------------------------------------------------------------------------------------
// The three weightings on the front and rear accelerations in one pass.

/// Lanes of the fused filter bank (2 signals × the modes of B_v, Wk and Wb, padded).
const BANK_LANES: usize = 24;

/// Mean squares of the filtered front, rear and centre signals over the evaluation window, and
/// the Wb sums per 5 s window (for `nmv-z`).
#[derive(Debug, Clone, Default)]
pub(crate) struct BankSums {
    /// Σ y_f², Σ y_r², Σ y_f y_r over the evaluation window, per filter (B_v, Wk, Wb).
    pub(crate) ss: [[f64; 3]; 3],
    /// Wb: Σ y² per complete 5 s window for front, rear, centre ((y_f + y_r)/2).
    pub(crate) wb_windows: [Vec<f64>; 3],
    /// Wb: Σ y_c² over the evaluation window.
    pub(crate) wb_centre: f64,
}

/// B_v, Wk and Wb realised together on two signals: lane 2i + s is mode i (modes of the three
/// filters in order) on signal s (front, rear). Each filter output is the same sum in the same
/// order as [`DiscreteFilter::apply_into`], so the outputs are bit-identical to it.
#[derive(Debug, Clone)]
pub(crate) struct FilterBank {
    /// Mode ranges of the three filters.
    ranges: [(usize, usize); 3],
    d: [f64; 3],
    w: [f64; BANK_LANES],
    ar: [f64; BANK_LANES],
    ai: [f64; BANK_LANES],
    gr: [f64; BANK_LANES],
    gi: [f64; BANK_LANES],
    init: [Complex64; BANK_LANES],
}

impl FilterBank {
    /// The bank of three filters (`None` when their modes do not fit the lanes).
    pub(crate) fn new(filters: [&DiscreteFilter; 3]) -> Option<FilterBank> {
        let total: usize = filters.iter().map(|f| f.modes.len()).sum();
        if 2 * total > BANK_LANES {
            return None;
        }
        let mut b = FilterBank {
            ranges: [(0, 0); 3],
            d: [0.0; 3],
            w: [0.0; BANK_LANES],
            ar: [0.0; BANK_LANES],
            ai: [0.0; BANK_LANES],
            gr: [0.0; BANK_LANES],
            gi: [0.0; BANK_LANES],
            init: [Complex64::new(0.0, 0.0); BANK_LANES],
        };
        let mut i = 0;
        for (fi, f) in filters.iter().enumerate() {
            b.d[fi] = f.d;
            let start = i;
            for m in &f.modes {
                for l in [2 * i, 2 * i + 1] {
                    b.w[l] = if m.pair { 2.0 } else { 1.0 };
                    b.ar[l] = m.a.re;
                    b.ai[l] = m.a.im;
                    b.gr[l] = m.g.re;
                    b.gi[l] = m.g.im;
                    b.init[l] = m.init;
                }
                i += 1;
            }
            b.ranges[fi] = (start, i);
        }
        Some(b)
    }

    /// Runs the bank over the front and rear signals from zero state; sums from sample `start`
    /// on, windows of `window_n` samples (0: none) from `start`.
    pub(crate) fn run(&self, af: &[f64], ar: &[f64], start: usize, window_n: usize) -> BankSums {
        match selected_kernel() {
            // SAFETY: `selected_kernel` only returns variants the CPU supports.
            #[cfg(target_arch = "x86_64")]
            Kernel::Avx512 => unsafe { self.run_avx512(af, ar, start, window_n) },
            // SAFETY: as above.
            #[cfg(target_arch = "x86_64")]
            Kernel::Avx2 => unsafe { self.run_avx2(af, ar, start, window_n) },
            _ => self.run_impl(af, ar, start, window_n),
        }
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx512f")]
    unsafe fn run_avx512(&self, af: &[f64], ar: &[f64], start: usize, window_n: usize) -> BankSums {
        self.run_impl(af, ar, start, window_n)
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    unsafe fn run_avx2(&self, af: &[f64], ar: &[f64], start: usize, window_n: usize) -> BankSums {
        self.run_impl(af, ar, start, window_n)
    }

    #[inline(always)]
    fn run_impl(&self, af: &[f64], ar: &[f64], start: usize, window_n: usize) -> BankSums {
        const L: usize = BANK_LANES;
        let n = af.len().min(ar.len());
        let mut out = BankSums::default();
        if n == 0 {
            return out;
        }
        let (mut re, mut im) = ([0.0f64; L], [0.0f64; L]);
        for l in 0..L {
            let u0 = if l % 2 == 0 { af[0] } else { ar[0] };
            let e = self.init[l] * u0;
            re[l] = e.re;
            im[l] = e.im;
        }
        let mut ss = [[0.0f64; 3]; 3];
        let (mut win, mut wc) = ([0.0f64; 3], 0.0f64);
        let mut in_win = 0usize;
        let (af, ar) = (&af[..n], &ar[..n]);
        for k in 0..n {
            let (uf, ur) = (af[k], ar[k]);
            let mut acc = [0.0f64; L];
            for l in 0..L {
                let ul = if l % 2 == 0 { uf } else { ur };
                acc[l] = self.w[l] * re[l];
                let nr = self.ar[l] * re[l] - self.ai[l] * im[l] + self.gr[l] * ul;
                let ni = self.ar[l] * im[l] + self.ai[l] * re[l] + self.gi[l] * ul;
                re[l] = nr;
                im[l] = ni;
            }
            if k < start {
                continue;
            }
            let mut y = [[0.0f64; 2]; 3];
            for f in 0..3 {
                let (m0, m1) = self.ranges[f];
                let (mut yf, mut yr) = (self.d[f] * uf, self.d[f] * ur);
                for m in m0..m1 {
                    yf += acc[2 * m];
                    yr += acc[2 * m + 1];
                }
                y[f] = [yf, yr];
                ss[f][0] += yf * yf;
                ss[f][1] += yr * yr;
                ss[f][2] += yf * yr;
            }
            let [wf, wr] = y[2];
            let yc = 0.5 * (wf + wr);
            wc += yc * yc;
            if window_n > 0 {
                win[0] += wf * wf;
                win[1] += wr * wr;
                win[2] += yc * yc;
                in_win += 1;
                if in_win == window_n {
                    for (v, s) in out.wb_windows.iter_mut().zip(win) {
                        v.push(s);
                    }
                    win = [0.0; 3];
                    in_win = 0;
                }
            }
        }
        out.ss = ss;
        out.wb_centre = wc;
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn first_order_low_pass_has_its_closed_form_magnitude() {
        // H = 1 / (1 + s/ω0): |H(jω0)| = 1/√2.
        let w0 = 10.0;
        let h = Rational { num: vec![1.0], den: vec![1.0, 1.0 / w0] };
        let m = h.eval(Complex64::new(0.0, w0)).norm();
        assert!((m - std::f64::consts::FRAC_1_SQRT_2).abs() < 1e-15);
    }

    #[test]
    fn product_multiplies_values_and_scaling_substitutes() {
        let a = Rational { num: vec![1.0, 2.0], den: vec![3.0, 1.0, 0.5] };
        let b = Rational { num: vec![0.5], den: vec![1.0, 4.0] };
        let s = Complex64::new(0.3, 1.7);
        assert!((a.mul(&b).eval(s) - a.eval(s) * b.eval(s)).norm() < 1e-14);
        let c = a.scaled_variable(2.0);
        assert!((c.eval(s) - a.eval(s / 2.0)).norm() < 1e-14);
    }
}
