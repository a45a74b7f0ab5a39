//! A prepared complex DFT (self-sorting Stockham FFT, mixed radix 4, 2, 3, 5, any length) for
//! the 5 s windows of `wz-lines` (SPEC §3.1).

use num_complex::Complex64;

// ---------------------------------------------------------------------------------------------
// FFT (self-sorting Stockham, mixed radix) for the wz-lines windows.

/// A prepared complex DFT of length n (any n ≥ 1; small prime factors are fast).
#[derive(Debug, Clone)]
pub(crate) struct Fft {
    n: usize,
    /// (radix p, twiddles e^{−2πj r q/len} for q < len/p, r < p, the sub-length len).
    stages: Vec<(usize, usize, Vec<Complex64>)>,
    /// e^{−2πj k/p} for each distinct radix.
    roots: Vec<(usize, Vec<Complex64>)>,
}

impl Fft {
    /// Prepares the DFT of length `n` ≥ 1.
    pub(crate) fn new(n: usize) -> Fft {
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
    pub(crate) fn run(&self, x: &mut [Complex64], work: &mut Vec<Complex64>) {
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

#[cfg(test)]
mod tests {
    use super::*;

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
}
