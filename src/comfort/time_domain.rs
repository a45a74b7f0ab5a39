//! Time-domain comfort indices (SPEC §3 on sampled signals): the weightings B_v, Wk and Wb
//! realised as state-space filters and discretised exactly (first-order hold on the samples,
//! zero initial state, SPEC §2.3 last point); W_z from the B_v-filtered rms (`wz`), the
//! spectral-line form (`wz-lines`: 5 s Hann windows, lines 0.6–30 Hz, Sperling's law per line),
//! EN 12299's vertical N_MV contribution (`nmv-z`), ISO 2631-1 a_w (Wk), the seed form
//! (`wz-seed`, unweighted rms), peaks, strokes and wheel loads, and the step metrics of SPEC §5.
//!
//! Every index is computed over the evaluation window of a [`History`] (after any run-in);
//! the filters run from the first recorded sample, so the run-in also settles them.
//! rms values of accelerations are √mean(a²) (as the paper); σ of strokes and wheel loads is
//! the sample standard deviation (SPEC §3.4).

use crate::comfort::filter::Rational;
use crate::comfort::iso::Weighting;
use crate::comfort::sperling::{bv_filter, sperling_law, wz_from_rms};
use crate::error::{Error, Result};
use crate::response::time::History;
use nalgebra::DMatrix;
use num_complex::Complex64;

/// Length of the `wz-lines` and `nmv-z` windows [s] (SPEC §3.1, §3.3).
pub const WINDOW_S: f64 = 5.0;
/// Frequency range of the `wz-lines` spectral lines [Hz], inclusive (SPEC §3.1).
pub const LINES_HZ: (f64, f64) = (0.6, 30.0);
/// Minimum duration for an EN 12299 N_MV evaluation [s] (5 minutes).
pub const NMV_MIN_S: f64 = 300.0;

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

fn poly_eval(c: &[f64], s: Complex64) -> Complex64 {
    c.iter().rev().fold(Complex64::new(0.0, 0.0), |acc, &a| acc * s + a)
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
struct BankSums {
    /// Σ y_f², Σ y_r², Σ y_f y_r over the evaluation window, per filter (B_v, Wk, Wb).
    ss: [[f64; 3]; 3],
    /// Wb: Σ y² per complete 5 s window for front, rear, centre ((y_f + y_r)/2).
    wb_windows: [Vec<f64>; 3],
    /// Wb: Σ y_c² over the evaluation window.
    wb_centre: f64,
}

/// B_v, Wk and Wb realised together on two signals: lane 2i + s is mode i (modes of the three
/// filters in order) on signal s (front, rear). Each filter output is the same sum in the same
/// order as [`DiscreteFilter::apply_into`], so the outputs are bit-identical to it.
#[derive(Debug, Clone)]
struct FilterBank {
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
    fn new(filters: [&DiscreteFilter; 3]) -> Option<FilterBank> {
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
    fn run(&self, af: &[f64], ar: &[f64], start: usize, window_n: usize) -> BankSums {
        #[cfg(target_arch = "x86_64")]
        {
            if std::arch::is_x86_feature_detected!("avx512f") {
                // SAFETY: the CPU supports the features the function is compiled for.
                return unsafe { self.run_avx512(af, ar, start, window_n) };
            }
            if std::arch::is_x86_feature_detected!("avx2") {
                // SAFETY: as above.
                return unsafe { self.run_avx2(af, ar, start, window_n) };
            }
        }
        self.run_impl(af, ar, start, window_n)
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

// ---------------------------------------------------------------------------------------------
// FFT (self-sorting Stockham, mixed radix) for the wz-lines windows.

/// A prepared complex DFT of length n (any n ≥ 1; small prime factors are fast).
#[derive(Debug, Clone)]
struct Fft {
    n: usize,
    /// (radix p, twiddles e^{−2πj r q/len} for q < len/p, r < p, the sub-length len).
    stages: Vec<(usize, usize, Vec<Complex64>)>,
    /// e^{−2πj k/p} for each distinct radix.
    roots: Vec<(usize, Vec<Complex64>)>,
}

impl Fft {
    fn new(n: usize) -> Fft {
        let mut factors = Vec::new();
        let mut m = n;
        for p in [4usize, 2, 3, 5] {
            while m.is_multiple_of(p) {
                factors.push(p);
                m /= p;
            }
        }
        let mut p = 7;
        while m > 1 {
            while m.is_multiple_of(p) {
                factors.push(p);
                m /= p;
            }
            p += 2;
        }
        let mut stages = Vec::new();
        let mut len = n;
        for &p in &factors {
            let sub = len / p;
            let mut tw = Vec::with_capacity(sub * p);
            for q in 0..sub {
                for r in 0..p {
                    tw.push(Complex64::from_polar(1.0, -2.0 * std::f64::consts::PI * (r * q) as f64 / len as f64));
                }
            }
            stages.push((p, len, tw));
            len = sub;
        }
        let mut roots: Vec<(usize, Vec<Complex64>)> = Vec::new();
        for &p in &factors {
            if !roots.iter().any(|(q, _)| *q == p) {
                roots.push((
                    p,
                    (0..p)
                        .map(|k| Complex64::from_polar(1.0, -2.0 * std::f64::consts::PI * k as f64 / p as f64))
                        .collect(),
                ));
            }
        }
        Fft { n, stages, roots }
    }

    /// In-place forward DFT `X_m = Σ x_n e^{−2πj mn/N}`; `work` is scratch of length n.
    fn run(&self, x: &mut [Complex64], work: &mut Vec<Complex64>) {
        let n = self.n;
        work.clear();
        work.resize(n, Complex64::new(0.0, 0.0));
        let mut s = 1usize; // stride
        let mut in_x = true;
        for (p, len, tw) in &self.stages {
            let (p, len) = (*p, *len);
            let m = len / p;
            let (src, dst): (&[Complex64], &mut [Complex64]) =
                if in_x { (&*x, &mut work[..]) } else { (&work[..], &mut *x) };
            let root = &self.roots.iter().find(|(q, _)| *q == p).expect("radix root").1;
            match p {
                2 => stage2(src, dst, s, m, tw),
                4 => stage4(src, dst, s, m, tw),
                5 => stage5(src, dst, s, m, tw),
                _ => stage_generic(src, dst, s, m, p, tw, root),
            }
            s *= p;
            in_x = !in_x;
        }
        if !in_x {
            x.copy_from_slice(work);
        }
    }
}

// One Stockham stage of radix p: input block k (of s·m values) holds x_k at q·s + r0; output
// chunk q (of s·p values) receives butterfly output r at r·s + r0, times the twiddle tw[q·p + r]
// (r = 0 has twiddle 1 and is not multiplied).

#[inline(always)]
fn stage2(src: &[Complex64], dst: &mut [Complex64], s: usize, m: usize, tw: &[Complex64]) {
    let (b0, b1) = src.split_at(s * m);
    for (q, d) in dst.chunks_exact_mut(2 * s).enumerate() {
        let t1 = tw[q * 2 + 1];
        let (d0, d1) = d.split_at_mut(s);
        let (i0, i1) = (&b0[q * s..(q + 1) * s], &b1[q * s..(q + 1) * s]);
        for r0 in 0..s {
            let (x0, x1) = (i0[r0], i1[r0]);
            d0[r0] = x0 + x1;
            d1[r0] = (x0 - x1) * t1;
        }
    }
}

#[inline(always)]
fn stage4(src: &[Complex64], dst: &mut [Complex64], s: usize, m: usize, tw: &[Complex64]) {
    let sm = s * m;
    let (b0, b1, b2, b3) = (&src[..sm], &src[sm..2 * sm], &src[2 * sm..3 * sm], &src[3 * sm..4 * sm]);
    for (q, d) in dst.chunks_exact_mut(4 * s).enumerate() {
        let (t1, t2, t3) = (tw[q * 4 + 1], tw[q * 4 + 2], tw[q * 4 + 3]);
        let (d0, rest) = d.split_at_mut(s);
        let (d1, rest) = rest.split_at_mut(s);
        let (d2, d3) = rest.split_at_mut(s);
        let r = q * s..(q + 1) * s;
        let (i0, i1, i2, i3) = (&b0[r.clone()], &b1[r.clone()], &b2[r.clone()], &b3[r]);
        for r0 in 0..s {
            let (x0, x1, x2, x3) = (i0[r0], i1[r0], i2[r0], i3[r0]);
            let t0 = x0 + x2;
            let u1 = x0 - x2;
            let u2 = x1 + x3;
            let d13 = x1 - x3;
            let u3 = Complex64::new(d13.im, -d13.re); // −j (x1 − x3)
            d0[r0] = t0 + u2;
            d1[r0] = (u1 + u3) * t1;
            d2[r0] = (t0 - u2) * t2;
            d3[r0] = (u1 - u3) * t3;
        }
    }
}

#[inline(always)]
fn stage5(src: &[Complex64], dst: &mut [Complex64], s: usize, m: usize, tw: &[Complex64]) {
    let (c1, c2) = ((0.4 * std::f64::consts::PI).cos(), (0.8 * std::f64::consts::PI).cos());
    let (s1, s2) = ((0.4 * std::f64::consts::PI).sin(), (0.8 * std::f64::consts::PI).sin());
    let sm = s * m;
    let b: [&[Complex64]; 5] = [0, 1, 2, 3, 4].map(|k| &src[k * sm..(k + 1) * sm]);
    for (q, d) in dst.chunks_exact_mut(5 * s).enumerate() {
        let (w1, w2, w3, w4) = (tw[q * 5 + 1], tw[q * 5 + 2], tw[q * 5 + 3], tw[q * 5 + 4]);
        let (d0, rest) = d.split_at_mut(s);
        let (d1, rest) = rest.split_at_mut(s);
        let (d2, rest) = rest.split_at_mut(s);
        let (d3, d4) = rest.split_at_mut(s);
        let r = q * s..(q + 1) * s;
        let (i0, i1, i2, i3, i4) = (&b[0][r.clone()], &b[1][r.clone()], &b[2][r.clone()], &b[3][r.clone()], &b[4][r]);
        for r0 in 0..s {
            let (a0, a1, a2, a3, a4) = (i0[r0], i1[r0], i2[r0], i3[r0], i4[r0]);
            let (b1, b2, e1, e2) = (a1 + a4, a2 + a3, a1 - a4, a2 - a3);
            let t1 = a0 + b1 * c1 + b2 * c2;
            let t2 = a0 + b1 * c2 + b2 * c1;
            let t3 = e1 * s1 + e2 * s2;
            let t4 = e1 * s2 - e2 * s1;
            // −j t = (t.im, −t.re)
            let mj3 = Complex64::new(t3.im, -t3.re);
            let mj4 = Complex64::new(t4.im, -t4.re);
            d0[r0] = a0 + b1 + b2;
            d1[r0] = (t1 + mj3) * w1;
            d2[r0] = (t2 + mj4) * w2;
            d3[r0] = (t2 - mj4) * w3;
            d4[r0] = (t1 - mj3) * w4;
        }
    }
}

fn stage_generic(
    src: &[Complex64],
    dst: &mut [Complex64],
    s: usize,
    m: usize,
    p: usize,
    tw: &[Complex64],
    root: &[Complex64],
) {
    let mut buf = vec![Complex64::new(0.0, 0.0); p];
    for q in 0..m {
        let twq = &tw[q * p..(q + 1) * p];
        for r0 in 0..s {
            for (k, b) in buf.iter_mut().enumerate() {
                *b = src[r0 + s * (q + k * m)];
            }
            for r in 0..p {
                let mut acc = buf[0];
                for (k, b) in buf.iter().enumerate().skip(1) {
                    acc += b * root[(r * k) % p];
                }
                dst[r0 + s * (p * q + r)] = acc * twq[r];
            }
        }
    }
}

/// `wz-lines` of one signal (SPEC §3.1): the mean and maximum over consecutive 5 s windows.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct WzLines {
    /// Mean over windows of W = (Σ_i W_i^10)^(1/10) (the headline value) [-].
    pub mean: f64,
    /// Maximum over windows [-].
    pub max: f64,
    /// Number of 5 s windows used.
    pub windows: usize,
}

/// `nmv-z` (SPEC §3.3): 6 · a_ZP95 of the Wb-weighted vertical acceleration, vertical part only.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct NmvZ {
    /// N_MV,z = 6 · a_ZP95 [-].
    pub value: f64,
    /// 95th percentile (nearest rank) of the 5 s window rms values [m/s²].
    pub a_zp95: f64,
    /// Number of 5 s windows.
    pub windows: usize,
    /// True when the run is shorter than the 5 minutes EN 12299 needs.
    pub shorter_than_5_min: bool,
}

/// Time-domain comfort indices at one body point.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct TimePointIndices {
    /// Longitudinal position [m].
    pub x_m: f64,
    /// W_z = 4.42 · aw_sperling^0.3 (SPEC §3.1, time domain) [-].
    pub wz: f64,
    /// rms of the B_v-filtered acceleration [m/s²].
    pub aw_sperling: f64,
    /// Seed form 4.42 · a_rms^0.3 [-].
    pub wz_seed: f64,
    /// Unweighted rms √mean(a²) [m/s²].
    pub a_rms: f64,
    /// Largest |a| [m/s²].
    pub acc_peak: f64,
    /// ISO 2631-1 a_w with Wk [m/s²].
    pub aw_wk: f64,
    /// EN 12299 Wb-weighted rms [m/s²].
    pub aw_wb: f64,
    /// Spectral-line form; `None` when the window is shorter than 5 s.
    pub wz_lines: Option<WzLines>,
    /// EN 12299 vertical contribution; `None` when shorter than 5 s.
    pub nmv_z: Option<NmvZ>,
}

/// Step metrics of SPEC §5 (null for other inputs).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct StepMetrics {
    /// z_c,final = mean of the four final wheelset inputs [m].
    pub zc_final_m: f64,
    /// max z_c − z_c,final [m].
    pub overshoot_m: f64,
    /// 100 · overshoot_m / z_c,final [%].
    pub overshoot_pct: f64,
    /// Time after the step of the last sample with |z_c − z_c,final| > 2 % |z_c,final| [s];
    /// `None` if it has not settled by the end of the run.
    pub settling_s: Option<f64>,
}

/// Every time-domain output over the evaluation window.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct TimeIndices {
    /// Duration of the evaluation window [s].
    pub window_s: f64,
    /// Indices at centre, front (+l_c) and rear (−l_c).
    pub points: [TimePointIndices; 3],
    /// max |z_c| [m].
    pub zc_peak_m: f64,
    /// max |θ_c| [rad].
    pub thc_peak_rad: f64,
    /// σ (sample standard deviation) of the secondary strokes front, rear [m].
    pub secondary_stroke_sigma: [f64; 2],
    /// σ of the primary strokes, wheelsets 1–4 [m].
    pub primary_stroke_sigma: [f64; 4],
    /// σ of the primary forces (dynamic wheel load, suspension part) [N].
    pub wheel_load_sigma: [f64; 4],
    /// 3σ dynamic wheel load / Q₀ [-].
    pub wheel_load_ratio_3sigma: [f64; 4],
}

/// Prepared filters and FFT for one time step: build once, evaluate many histories.
#[derive(Debug, Clone)]
pub struct TimeIndexer {
    dt: f64,
    bv: DiscreteFilter,
    wk: DiscreteFilter,
    wb: DiscreteFilter,
    window_n: usize,
    fft: Option<Fft>,
    hann: Vec<f64>,
    lines: Vec<(usize, f64)>,
    bank: Option<FilterBank>,
}

fn mean_square(x: &[f64]) -> f64 {
    if x.is_empty() {
        0.0
    } else {
        x.iter().map(|v| v * v).sum::<f64>() / x.len() as f64
    }
}

fn sample_sigma(x: &[f64]) -> f64 {
    let n = x.len();
    if n < 2 {
        return 0.0;
    }
    let mean = x.iter().sum::<f64>() / n as f64;
    (x.iter().map(|v| (v - mean) * (v - mean)).sum::<f64>() / (n - 1) as f64).sqrt()
}

fn peak(x: &[f64]) -> f64 {
    x.iter().fold(0.0f64, |m, v| m.max(v.abs()))
}

/// Nearest-rank percentile `p` (0–100) of `values` (sorted copy): the value of rank ⌈p/100·n⌉.
pub fn nearest_rank(values: &[f64], p: f64) -> f64 {
    let mut v = values.to_vec();
    v.sort_by(|a, b| a.total_cmp(b));
    let rank = ((p / 100.0) * v.len() as f64).ceil().max(1.0) as usize;
    v[rank.min(v.len()) - 1]
}

impl TimeIndexer {
    /// Prepares the B_v, Wk and Wb filters and the 5 s window FFT for step `dt` [s].
    /// The window must hold a whole number of samples (5 s / dt within 1e-9).
    pub fn new(dt: f64) -> Result<TimeIndexer> {
        let bv = DiscreteFilter::new(&bv_filter(), dt)?;
        let wk = DiscreteFilter::new(&Weighting::Wk.rational(), dt)?;
        let wb = DiscreteFilter::new(&Weighting::Wb.rational(), dt)?;
        let nw = (WINDOW_S / dt).round();
        let window_n = if nw >= 2.0 && (nw * dt - WINDOW_S).abs() <= 1e-9 * WINDOW_S { nw as usize } else { 0 };
        let (fft, hann, lines) = if window_n > 0 {
            let hann: Vec<f64> = (0..window_n)
                .map(|i| 0.5 - 0.5 * (2.0 * std::f64::consts::PI * i as f64 / window_n as f64).cos())
                .collect();
            let df = 1.0 / (window_n as f64 * dt);
            let lines: Vec<(usize, f64)> = (1..window_n / 2)
                .map(|m| (m, m as f64 * df))
                .filter(|(_, f)| *f >= LINES_HZ.0 - 1e-9 && *f <= LINES_HZ.1 + 1e-9)
                .collect();
            (Some(Fft::new(window_n)), hann, lines)
        } else {
            (None, Vec::new(), Vec::new())
        };
        let bank = FilterBank::new([&bv, &wk, &wb]);
        Ok(TimeIndexer { dt, bv, wk, wb, window_n, fft, hann, lines, bank })
    }

    /// Time step [s].
    pub fn dt(&self) -> f64 {
        self.dt
    }

    /// Frequencies of the `wz-lines` spectral lines [Hz].
    pub fn line_frequencies(&self) -> Vec<f64> {
        self.lines.iter().map(|l| l.1).collect()
    }

    /// `wz-lines` of two real signals at once (packed into one complex FFT per window); the
    /// windows start at sample 0 of the slices.
    fn wz_lines_pair(&self, a: &[f64], b: &[f64]) -> (Option<WzLines>, Option<WzLines>, Option<WzLines>) {
        let (Some(fft), n) = (&self.fft, self.window_n) else { return (None, None, None) };
        let windows = a.len() / n;
        if windows == 0 {
            return (None, None, None);
        }
        let wsum: f64 = self.hann.iter().sum();
        let mut buf = vec![Complex64::new(0.0, 0.0); n];
        let mut work = Vec::with_capacity(n);
        let mut per = [Vec::with_capacity(windows), Vec::with_capacity(windows), Vec::with_capacity(windows)];
        for w in 0..windows {
            let off = w * n;
            for i in 0..n {
                buf[i] = Complex64::new(self.hann[i] * a[off + i], self.hann[i] * b[off + i]);
            }
            fft.run(&mut buf, &mut work);
            let mut s10 = [0.0f64; 3];
            for &(m, f) in &self.lines {
                let zm = buf[m];
                let zn = buf[n - m].conj();
                let xa = (zm + zn) * 0.5;
                let xb = (zm - zn) * Complex64::new(0.0, -0.5);
                let xc = (xa + xb) * 0.5;
                for (s, x) in s10.iter_mut().zip([xa, xb, xc]) {
                    let amp = 2.0 * x.norm() / wsum;
                    *s += sperling_law(f, amp).powi(10);
                }
            }
            for (p, s) in per.iter_mut().zip(s10) {
                p.push(s.powf(0.1));
            }
        }
        let mk = |v: &Vec<f64>| {
            Some(WzLines {
                mean: v.iter().sum::<f64>() / v.len() as f64,
                max: v.iter().cloned().fold(0.0, f64::max),
                windows: v.len(),
            })
        };
        (mk(&per[0]), mk(&per[1]), mk(&per[2]))
    }

    /// `wz-lines` of one signal (SPEC §3.1), windows from sample 0; `None` if shorter than 5 s.
    pub fn wz_lines(&self, a: &[f64]) -> Option<WzLines> {
        self.wz_lines_pair(a, a).0
    }

    /// `nmv-z` from the Σ y² of each complete window of a signal of `len` samples.
    fn nmv_from_sums(&self, window_sums: &[f64], len: usize) -> Option<NmvZ> {
        let n = self.window_n;
        if n == 0 || len < n {
            return None;
        }
        let rms: Vec<f64> = window_sums.iter().map(|s| (s / n as f64).sqrt()).collect();
        let a95 = nearest_rank(&rms, 95.0);
        Some(NmvZ {
            value: 6.0 * a95,
            a_zp95: a95,
            windows: rms.len(),
            shorter_than_5_min: (len as f64) * self.dt < NMV_MIN_S - 1e-9,
        })
    }

    fn nmv(&self, wb: &[f64]) -> Option<NmvZ> {
        let n = self.window_n;
        if n == 0 || wb.len() < n {
            return None;
        }
        let rms: Vec<f64> = wb.chunks_exact(n).map(|c| mean_square(c).sqrt()).collect();
        let a95 = nearest_rank(&rms, 95.0);
        Some(NmvZ {
            value: 6.0 * a95,
            a_zp95: a95,
            windows: rms.len(),
            shorter_than_5_min: (wb.len() as f64) * self.dt < NMV_MIN_S - 1e-9,
        })
    }

    /// The indices of one acceleration signal `a` [m/s²] (samples at `dt`), evaluated from
    /// sample `start` on (the filters run from sample 0). `x_m` is recorded as given.
    pub fn point(&self, a: &[f64], start: usize, x_m: f64) -> TimePointIndices {
        let w = &a[start..];
        let yb = self.bv.apply(a);
        let yk = self.wk.apply(a);
        let yw = self.wb.apply(a);
        let aw_s = mean_square(&yb[start..]).sqrt();
        let a_rms = mean_square(w).sqrt();
        TimePointIndices {
            x_m,
            wz: wz_from_rms(aw_s),
            aw_sperling: aw_s,
            wz_seed: wz_from_rms(a_rms),
            a_rms,
            acc_peak: peak(w),
            aw_wk: mean_square(&yk[start..]).sqrt(),
            aw_wb: mean_square(&yw[start..]).sqrt(),
            wz_lines: self.wz_lines(w),
            nmv_z: self.nmv(&yw[start..]),
        }
    }

    /// The indices at the three standard points of a history. The filters and the window
    /// spectra run on the front and rear accelerations only; the centre follows by linearity
    /// (a_centre = (a_front + a_rear)/2), equal to [`Self::point`] on the centre signal to
    /// round-off (tested).
    pub fn three_points(&self, h: &History) -> [TimePointIndices; 3] {
        self.three_points_with(h, true)
    }

    fn three_points_with(&self, h: &History, with_lines: bool) -> [TimePointIndices; 3] {
        let s = h.eval_start;
        let (af, ar) = (&h.acc[1], &h.acc[2]);
        let nn = (af.len() - s) as f64;
        let ms3 = |sff: f64, srr: f64, sfr: f64| [sff / nn, srr / nn, (sff + 2.0 * sfr + srr) / (4.0 * nn)];
        let (bv, wk, wb, nmv) = match &self.bank {
            Some(bank) => {
                let sums = bank.run(af, ar, s, self.window_n);
                let [b, k, w] = sums.ss;
                let nmv = [0, 1, 2].map(|i| self.nmv_from_sums(&sums.wb_windows[i], af.len() - s));
                (ms3(b[0], b[1], b[2]), ms3(k[0], k[1], k[2]), [w[0] / nn, w[1] / nn, sums.wb_centre / nn], nmv)
            }
            None => {
                let (mut y1, mut y2) = (Vec::new(), Vec::new());
                // Weighted mean squares (front, rear, centre) per filter.
                let ms = |f: &DiscreteFilter, y1: &mut Vec<f64>, y2: &mut Vec<f64>| -> [f64; 3] {
                    f.apply_pair_into(af, ar, y1, y2);
                    let (mut sff, mut srr, mut sfr) = (0.0, 0.0, 0.0);
                    for k in s..af.len() {
                        sff += y1[k] * y1[k];
                        srr += y2[k] * y2[k];
                        sfr += y1[k] * y2[k];
                    }
                    ms3(sff, srr, sfr)
                };
                let bv = ms(&self.bv, &mut y1, &mut y2);
                let wk = ms(&self.wk, &mut y1, &mut y2);
                self.wb.apply_pair_into(af, ar, &mut y1, &mut y2);
                let yc: Vec<f64> = y1[s..].iter().zip(&y2[s..]).map(|(a, b)| 0.5 * (a + b)).collect();
                let nmv = [self.nmv(&y1[s..]), self.nmv(&y2[s..]), self.nmv(&yc)];
                let wb = [mean_square(&y1[s..]), mean_square(&y2[s..]), mean_square(&yc)];
                (bv, wk, wb, nmv)
            }
        };
        let (lf, lr, lc) = if with_lines { self.wz_lines_pair(&af[s..], &ar[s..]) } else { (None, None, None) };
        let lines = [lf, lr, lc];
        // Output order: centre, front, rear; internal order: front, rear, centre.
        let map = [2usize, 0, 1];
        let xs = [0.0, h.l_c, -h.l_c];
        let mut out = [None; 3];
        for p in 0..3 {
            let i = map[p];
            let w = &h.acc[p][s..];
            let a_rms = mean_square(w).sqrt();
            let aw_s = bv[i].sqrt();
            out[p] = Some(TimePointIndices {
                x_m: xs[p],
                wz: wz_from_rms(aw_s),
                aw_sperling: aw_s,
                wz_seed: wz_from_rms(a_rms),
                a_rms,
                acc_peak: peak(w),
                aw_wk: wk[i].sqrt(),
                aw_wb: wb[i].sqrt(),
                wz_lines: lines[i],
                nmv_z: nmv[i],
            });
        }
        out.map(|o| o.expect("filled"))
    }

    /// Every time-domain output of a history over its evaluation window.
    pub fn indices(&self, h: &History) -> Result<TimeIndices> {
        self.indices_with(h, true)
    }

    /// As [`Self::indices`] without the `wz-lines` spectra (`wz_lines` is `None`): what an
    /// objective needs, cheaper.
    pub fn objective_indices(&self, h: &History) -> Result<TimeIndices> {
        self.indices_with(h, false)
    }

    fn indices_with(&self, h: &History, with_lines: bool) -> Result<TimeIndices> {
        if (h.dt - self.dt).abs() > 1e-12 * self.dt {
            return Err(Error::invalid("dt", h.dt, format!("the step the indexer was prepared for ({} s)", self.dt)));
        }
        let s = h.eval_start;
        if h.len() <= s + 1 {
            return Err(Error::Unsupported("the evaluation window holds fewer than two samples".into()));
        }
        let q0 = h.static_wheel_load;
        let sig4 = |c: &[Vec<f64>; 4]| [0, 1, 2, 3].map(|j| sample_sigma(&c[j][s..]));
        let wl = sig4(&h.primary_force);
        Ok(TimeIndices {
            window_s: (h.len() - 1 - s) as f64 * h.dt,
            points: self.three_points_with(h, with_lines),
            zc_peak_m: peak(&h.zc[s..]),
            thc_peak_rad: peak(&h.thc[s..]),
            secondary_stroke_sigma: [
                sample_sigma(&h.secondary_stroke[0][s..]),
                sample_sigma(&h.secondary_stroke[1][s..]),
            ],
            primary_stroke_sigma: sig4(&h.primary_stroke),
            wheel_load_sigma: wl,
            wheel_load_ratio_3sigma: wl.map(|x| 3.0 * x / q0),
        })
    }
}

/// Step metrics of SPEC §5 for a body-bounce history `zc` [m] sampled at `dt` [s] from the
/// step instant, with `zc_final` the mean of the four final wheelset inputs [m].
pub fn step_metrics(zc: &[f64], dt: f64, zc_final: f64) -> StepMetrics {
    let max = zc.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
    let overshoot = max - zc_final;
    let band = 0.02 * zc_final.abs();
    let last_out = zc.iter().rposition(|z| (z - zc_final).abs() > band);
    let settling_s = match last_out {
        None => Some(0.0),
        Some(k) if k + 1 == zc.len() => None,
        Some(k) => Some(k as f64 * dt),
    };
    StepMetrics {
        zc_final_m: zc_final,
        overshoot_m: overshoot,
        overshoot_pct: 100.0 * overshoot / zc_final,
        settling_s,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sine(f: f64, amp: f64, dt: f64, t: f64) -> Vec<f64> {
        let n = (t / dt).round() as usize;
        (0..=n).map(|k| amp * (2.0 * std::f64::consts::PI * f * k as f64 * dt).sin()).collect()
    }

    #[test]
    fn fft_equals_the_direct_dft() {
        for n in [1usize, 2, 3, 4, 5, 6, 8, 12, 20, 49, 250, 5000] {
            let x: Vec<Complex64> =
                (0..n).map(|i| Complex64::new((i as f64 * 0.37).sin(), (i as f64 * 1.3).cos())).collect();
            let mut y = x.clone();
            let mut work = Vec::new();
            Fft::new(n).run(&mut y, &mut work);
            for m in [0, n / 3, n - 1] {
                let d: Complex64 = x
                    .iter()
                    .enumerate()
                    .map(|(i, v)| {
                        v * Complex64::from_polar(1.0, -2.0 * std::f64::consts::PI * ((i * m) % n) as f64 / n as f64)
                    })
                    .sum();
                assert!((d - y[m]).norm() < 1e-10 * (n as f64), "n={n} m={m}: {} vs {}", y[m], d);
            }
        }
    }

    #[test]
    fn filtered_sines_have_the_weighting_magnitude() {
        // Steady-state gain of the discretised filter = |H(j2πf)| · (FOH gain of a sampled
        // sine, 1 − (πf dt)²/3 to leading order): closed forms of SPEC §3.1 table and §3.2.
        let dt = 1e-3;
        for (h, f, want) in [
            (bv_filter(), 1.0, 0.4892),
            (bv_filter(), 4.0, 0.7717),
            (bv_filter(), 10.0, 0.4922),
            (Weighting::Wk.rational(), 1.0, 0.4825),
            (Weighting::Wk.rational(), 10f64.powf(0.6), 0.9648),
            (Weighting::Wb.rational(), 10f64.powf(0.6), 0.8183),
            (Weighting::Wb.rational(), 10f64.powf(0.9), 1.0557),
        ] {
            let filt = DiscreteFilter::new(&h, dt).unwrap();
            let exact = h.magnitude_at_hz(f);
            if want > 0.0 {
                assert!((exact - want).abs() < 6e-5, "table value {want} vs {exact}");
            }
            let x = sine(f, 1.0, dt, 40.0);
            let y = filt.apply(&x);
            // Single-bin projection over a whole number of periods after 20 s.
            let periods = (20.0 * f).floor();
            let len = (periods / f / dt).round() as usize;
            let (mut c, mut sn) = (0.0, 0.0);
            for (i, v) in y[20_000..20_000 + len].iter().enumerate() {
                let ph = 2.0 * std::f64::consts::PI * f * (20_000 + i) as f64 * dt;
                c += v * ph.cos();
                sn += v * ph.sin();
            }
            let amp = 2.0 * (c * c + sn * sn).sqrt() / len as f64;
            let foh = 1.0 - (std::f64::consts::PI * f * dt).powi(2) / 3.0;
            assert!((amp / (exact * foh) - 1.0).abs() < 2e-4, "f={f}: {amp} vs {}", exact * foh);
        }
    }

    #[test]
    fn pair_filter_equals_single_filter() {
        let filt = DiscreteFilter::new(&Weighting::Wk.rational(), 1e-3).unwrap();
        let a = sine(1.3, 0.2, 1e-3, 3.0);
        let b: Vec<f64> = a.iter().enumerate().map(|(i, v)| v * 0.5 + (i as f64 * 0.01).cos()).collect();
        let (mut y1, mut y2) = (Vec::new(), Vec::new());
        filt.apply_pair_into(&a, &b, &mut y1, &mut y2);
        assert_eq!(y1, filt.apply(&a));
        assert_eq!(y2, filt.apply(&b));
        assert!(y1[0].abs() < 1e-18, "zero initial state: y0 = {}", y1[0]);
    }

    #[test]
    fn fused_filter_bank_equals_the_separate_filters_bit_for_bit() {
        // The bank computes every filter output with the same sums in the same order as
        // `apply_pair_into`; the indices must be identical, with and without a run-in.
        let ix = TimeIndexer::new(1e-3).unwrap();
        assert!(ix.bank.is_some());
        let mut plain = ix.clone();
        plain.bank = None;
        let v = crate::config::Train::builtin("ice3").unwrap().vehicle;
        let input =
            crate::excitation::inputs::WheelInput::seed(crate::excitation::inputs::SeedSignal::Random { seed: 4 });
        let mut h =
            crate::response::time::simulate(&v, &input, 1e-3, 23_456, crate::response::time::Start::Rest).unwrap();
        for start in [0, 1234] {
            h.eval_start = start;
            assert_eq!(ix.three_points(&h), plain.three_points(&h), "start {start}");
        }
    }

    #[test]
    fn wz_lines_matches_the_spec_reference_values() {
        // SPEC §3.1: 20 s of a 1 Hz sine of peak 0.10 m/s² gives 1.6338; 5 Hz, 0.50 m/s² 3.1101.
        let ix = TimeIndexer::new(1e-3).unwrap();
        assert_eq!(ix.line_frequencies().len(), 148);
        for (f, a, want) in [(1.0, 0.10, 1.6338), (5.0, 0.50, 3.1101)] {
            let x = sine(f, a, 1e-3, 20.0);
            let w = ix.wz_lines(&x).unwrap();
            assert_eq!(w.windows, 4);
            assert!((w.mean - want).abs() < 1e-4, "{f} Hz: {} vs {want}", w.mean);
        }
    }

    #[test]
    fn nearest_rank_percentile() {
        // 60 windows: rank ⌈0.95·60⌉ = 57.
        let v: Vec<f64> = (1..=60).rev().map(|i| i as f64).collect();
        assert!((nearest_rank(&v, 95.0) - 57.0).abs() < 1e-12);
        assert!((nearest_rank(&[3.0], 95.0) - 3.0).abs() < 1e-12);
    }

    #[test]
    fn step_metrics_follow_the_spec_rule() {
        // z = 1 − e^{−t} cos(πt): overshoot e^{-1}·… at t = 1; settling by the 2 % band rule.
        let dt = 1e-3;
        let z: Vec<f64> = (0..10_000)
            .map(|k| 1.0 - (-(k as f64) * dt).exp() * (std::f64::consts::PI * k as f64 * dt).cos())
            .collect();
        let m = step_metrics(&z, dt, 1.0);
        let max = z.iter().cloned().fold(f64::MIN, f64::max);
        assert!((m.overshoot_m - (max - 1.0)).abs() < 1e-15);
        let s = m.settling_s.unwrap();
        // |e^{−t} cos πt| ≤ 0.02 for all later t; the envelope passes 0.02 at t = ln 50 = 3.91 s.
        assert!(s <= 50f64.ln() + 1e-3 && s > 3.0, "{s}");
        assert!(step_metrics(&z[..100], dt, 1.0).settling_s.is_none());
    }
}
