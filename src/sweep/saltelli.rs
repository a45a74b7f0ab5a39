//! Variance-based global sensitivity for sweep plans (`method = "saltelli"`): the Saltelli
//! sampling scheme on the project's Sobol sequence and the estimators of the first-order and
//! total indices with bootstrap intervals.
//!
//! Sampling (A. Saltelli et al., "Variance based sensitivity analysis of model output. Design
//! and estimator for the total sensitivity index", Comput. Phys. Commun. 181 (2010) 259–270):
//! point j (j = 0 … N−1) of the 2d-dimensional Sobol sequence ([`super::sobol`]) gives row j of
//! A (its dimensions 1 … d) and of B (dimensions d+1 … 2d); A_B^(i) is A with column i taken
//! from B. A plan's design index is `j·(d+2) + k`: k = 0 is A_j, k = 1 is B_j, k = 2 + i is
//! A_B^(i)_j, so the N·(d+2) designs of one j are consecutive and every design is computed from
//! its index alone (shards, resume).
//!
//! Estimators, for each output f (values centred by their mean over A and B, which leaves both
//! estimators' expectations unchanged and removes the noise an offset adds to the first-order
//! one; SALib does the same): V = the variance of f over A and B together (2N values, divided by
//! 2N), first order S_i = (1/N) Σ_j f(B)_j (f(A_B^(i))_j − f(A)_j) / V (Saltelli et al. 2010,
//! table 2 (b)), total S_Ti = (1/2N) Σ_j (f(A)_j − f(A_B^(i))_j)² / V (M. J. W. Jansen,
//! "Analysis of variance designs for model output", Comput. Phys. Commun. 117 (1999) 35–43).
//! A j whose d+2 values are not all finite is left out of that output's sums.
//!
//! Intervals: the percentile bootstrap over j (B. Efron and R. Tibshirani, "An Introduction to
//! the Bootstrap", 1993, ch. 13): [`RESAMPLES`] resamples of N indices drawn with replacement;
//! index t of resample r is `⌊x·N / 2^64⌋` for output `r·N + t` of SplitMix64 seeded with the
//! plan's `seed` ([`crate::rng::SplitMix64::nth`]), the same resamples for every output and
//! scenario; the interval is the 2.5 % and 97.5 % percentile of the resampled estimates (the 25th
//! smallest and the 25th largest of 1000). A resample without variance (every index drawn the
//! same j, whose A and B points coincide: at N = 4, point 0 of A and of B is the box's corner,
//! about 4 of 1000 resamples) has no indices and is left out of the percentiles (the intervals
//! were NaN at N = 4).

use super::sobol::Sobol;
use crate::rng::SplitMix64;
use rayon::prelude::*;

/// Bootstrap resamples per interval.
pub const RESAMPLES: usize = 1000;

/// Largest N (`points`) of a Saltelli plan: the estimates keep the N·(d+2) outputs of one
/// scenario in memory (N = 2^18, d = 5: 73 MB).
pub const MAX_POINTS: u64 = 1 << 18;

/// The sampling scheme's description as recorded in manifests.
pub fn generator(d: usize) -> String {
    format!(
        "Saltelli (2010) scheme on a {}-dimensional Sobol set: A = dimensions 1-{d}, B = dimensions {}-{}; \
         design index j*{} + k: k = 0 A_j, k = 1 B_j, k = 2+i A_j with variable i from B_j; {}; \
         bootstrap: {RESAMPLES} resamples of j, index t of resample r = floor(x * N / 2^64) for SplitMix64(seed) \
         output r*N + t, 2.5 % and 97.5 % percentiles of the resamples with variance",
        2 * d,
        d + 1,
        2 * d,
        d + 2,
        super::sobol::generator(2 * d)
    )
}

/// The Saltelli designs of d variables: unit coordinates of every design index.
#[derive(Debug, Clone)]
pub struct Saltelli {
    sobol: Sobol,
    d: usize,
}

impl Saltelli {
    /// The scheme for `d` variables (2d ≤ [`super::sobol::MAX_DIM`]; plans validate first).
    pub fn new(d: usize) -> Saltelli {
        Saltelli { sobol: Sobol::new(2 * d), d }
    }

    /// Designs per Sobol point: d + 2 (A, B and the d matrices A_B^(i)).
    pub fn group(&self) -> u64 {
        self.d as u64 + 2
    }

    /// Unit coordinate of variable `var` in design `design` (in [0, 1)).
    pub fn coordinate(&self, design: u64, var: usize) -> f64 {
        let (j, k) = (design / self.group(), (design % self.group()) as usize);
        let from_b = k == 1 || k == var + 2;
        self.sobol.coordinate(j, if from_b { var + self.d } else { var })
    }
}

/// The first variable (index into the plan's variables) whose columns of A and B are the same
/// over the first `n` Sobol points of dimension 2d: then A_B^(i) = A row by row, and S_i and S_Ti
/// are 0 by construction whatever the model (the unscrambled sequence does this for small N,
/// e.g. every column at N = 2 and the second of two variables at N = 4).
pub fn coinciding_column(d: usize, n: u64) -> Option<usize> {
    let sobol = Sobol::new(2 * d);
    (0..d).find(|&i| (0..n).all(|j| sobol.coordinate(j, i).to_bits() == sobol.coordinate(j, i + d).to_bits()))
}

/// The first-order and total index of one variable, each with its bootstrap interval.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Indices {
    /// First-order index S_i [-].
    pub s1: f64,
    /// Lower end of the 95 % interval of S_i.
    pub s1_lo: f64,
    /// Upper end of the 95 % interval of S_i.
    pub s1_hi: f64,
    /// Total index S_Ti [-].
    pub st: f64,
    /// Lower end of the 95 % interval of S_Ti.
    pub st_lo: f64,
    /// Upper end of the 95 % interval of S_Ti.
    pub st_hi: f64,
}

/// The weighted sums of one output: Σw, Σw(f_A + f_B), Σw(f_A² + f_B²), then per variable
/// Σw f_B (f_ABi − f_A) and Σw (f_A − f_ABi)².
fn sums(values: &[f64], d: usize, k: usize, o: usize, weights: impl Fn(usize) -> f64) -> Vec<f64> {
    let g = d + 2;
    let n = values.len() / (g * k);
    let mut s = vec![0.0; 3 + 2 * d];
    for j in 0..n {
        let w = weights(j);
        if w == 0.0 {
            continue;
        }
        let f = |m: usize| values[(j * g + m) * k + o];
        if !(0..g).all(|m| f(m).is_finite()) {
            continue;
        }
        let (a, b) = (f(0), f(1));
        s[0] += w;
        s[1] += w * (a + b);
        s[2] += w * (a * a + b * b);
        for i in 0..d {
            let ab = f(2 + i);
            s[3 + i] += w * b * (ab - a);
            s[3 + d + i] += w * (a - ab) * (a - ab);
        }
    }
    s
}

/// (S_i, S_Ti) of every variable from the sums of [`sums`] (NaN without variance).
fn from_sums(s: &[f64], d: usize) -> Vec<(f64, f64)> {
    let w = s[0];
    let mean = s[1] / (2.0 * w);
    let v = s[2] / (2.0 * w) - mean * mean;
    let ok = w > 0.0 && v > 0.0;
    (0..d).map(|i| if ok { (s[3 + i] / w / v, s[3 + d + i] / (2.0 * w) / v) } else { (f64::NAN, f64::NAN) }).collect()
}

/// The 2.5 % and 97.5 % percentiles of the defined values of `x` (a NaN is a resample without
/// variance, whose indices are undefined; NaN when none is defined).
fn percentiles(x: &mut Vec<f64>) -> (f64, f64) {
    x.retain(|v| !v.is_nan());
    if x.is_empty() {
        return (f64::NAN, f64::NAN);
    }
    x.sort_by(f64::total_cmp);
    let k = ((0.025 * x.len() as f64).round() as usize).max(1);
    (x[k - 1], x[x.len() - k])
}

/// The indices of `k` outputs over `d` variables from one scenario's values, laid out
/// `values[design * k + output]` for the N·(d+2) designs in design-index order (a failed case
/// NaN), with intervals from `resamples` bootstrap resamples seeded with `seed`. Returns
/// `[output][variable]`. The resamples run in parallel (the current rayon pool); the result
/// does not depend on the thread count.
pub fn estimate(values: &[f64], d: usize, k: usize, seed: u64, resamples: usize) -> Vec<Vec<Indices>> {
    let g = d + 2;
    let n = values.len() / (g * k);
    // Centre each output on its mean over A and B (finite groups only).
    let mut centred = values.to_vec();
    for o in 0..k {
        let s = sums(values, d, k, o, |_| 1.0);
        let mean = s[1] / (2.0 * s[0]);
        if mean.is_finite() {
            for v in centred.iter_mut().skip(o).step_by(k) {
                *v -= mean;
            }
        }
    }
    let point: Vec<Vec<(f64, f64)>> = (0..k).map(|o| from_sums(&sums(&centred, d, k, o, |_| 1.0), d)).collect();
    let boot: Vec<Vec<Vec<(f64, f64)>>> = (0..resamples)
        .into_par_iter()
        .map(|r| {
            let mut count = vec![0u32; n];
            for t in 0..n {
                let x = SplitMix64::nth(seed, (r * n + t) as u64);
                count[((u128::from(x) * n as u128) >> 64) as usize] += 1;
            }
            (0..k).map(|o| from_sums(&sums(&centred, d, k, o, |j| f64::from(count[j])), d)).collect()
        })
        .collect();
    (0..k)
        .map(|o| {
            (0..d)
                .map(|i| {
                    let (mut s1, mut st): (Vec<f64>, Vec<f64>) = boot.iter().map(|b| b[o][i]).unzip();
                    let ((s1_lo, s1_hi), (st_lo, st_hi)) = (percentiles(&mut s1), percentiles(&mut st));
                    Indices { s1: point[o][i].0, s1_lo, s1_hi, st: point[o][i].1, st_lo, st_hi }
                })
                .collect()
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    #[test]
    fn small_n_whose_a_and_b_columns_coincide_are_found() {
        // Point j = 0 of an unscrambled Sobol sequence is 0 and point 1 is 1/2 in every
        // dimension, so at N = 2 every column of A equals its column of B.
        for d in 2..=6 {
            assert_eq!(coinciding_column(d, 2), Some(0), "d = {d}");
        }
        // Independently of `coinciding_column`: from N = 64 on no column pair agrees.
        for d in 2..=6 {
            let sob = Sobol::new(2 * d);
            for i in 0..d {
                assert!(
                    (0..64).any(|j| sob.coordinate(j, i).to_bits() != sob.coordinate(j, i + d).to_bits()),
                    "d = {d}, i = {i}"
                );
            }
            assert_eq!(coinciding_column(d, 64), None, "d = {d}");
        }
        // Where it reports a column, that column really agrees on all N points.
        for d in 2..=6 {
            for n in [4u64, 8, 16, 32] {
                if let Some(i) = coinciding_column(d, n) {
                    let sob = Sobol::new(2 * d);
                    assert!(
                        (0..n).all(|j| sob.coordinate(j, i).to_bits() == sob.coordinate(j, i + d).to_bits()),
                        "d = {d}, N = {n}"
                    );
                }
            }
        }
    }

    #[test]
    fn designs_take_their_columns_from_a_and_b() {
        // The scheme's definition: A_j = Sobol point j, dimensions 1..d; B_j = dimensions d+1..2d;
        // A_B^(i) = A with column i from B.
        let (d, s) = (3, Saltelli::new(3));
        let sob = Sobol::new(6);
        for j in [0u64, 1, 5, 77] {
            for i in 0..d {
                let a = sob.coordinate(j, i);
                let b = sob.coordinate(j, i + d);
                assert_eq!(s.coordinate(j * 5, i).to_bits(), a.to_bits());
                assert_eq!(s.coordinate(j * 5 + 1, i).to_bits(), b.to_bits());
                for m in 0..d {
                    let want = if m == i { b } else { a };
                    assert_eq!(s.coordinate(j * 5 + 2 + m as u64, i).to_bits(), want.to_bits(), "j {j} i {i} m {m}");
                }
            }
        }
    }

    /// The Ishigami function (T. Ishigami and T. Homma, 1990) on [−π, π]³ from unit coordinates.
    fn ishigami(u: [f64; 3], a: f64, b: f64) -> f64 {
        let x = u.map(|v| -PI + 2.0 * PI * v);
        x[0].sin() + a * x[1].sin().powi(2) + b * x[2].powi(4) * x[0].sin()
    }

    #[test]
    fn ishigami_indices_match_the_analytic_values() {
        // Analytic indices of the Ishigami function, a = 7, b = 0.1 (Sobol' and Levitan 1999;
        // Saltelli et al., "Global Sensitivity Analysis. The Primer", 2008, §4.8):
        // V = a²/8 + bπ⁴/5 + b²π⁸/18 + 1/2, V1 = (1 + bπ⁴/5)²/2, V2 = a²/8, V3 = 0,
        // V13 = 8b²π⁸/225; S_T1 = (V1 + V13)/V, S_T2 = V2/V, S_T3 = V13/V.
        let (a, b) = (7.0, 0.1);
        let pi4 = PI.powi(4);
        let v = a * a / 8.0 + b * pi4 / 5.0 + b * b * pi4 * pi4 / 18.0 + 0.5;
        let (v1, v2, v13) = (0.5 * (1.0 + b * pi4 / 5.0).powi(2), a * a / 8.0, 8.0 * b * b * pi4 * pi4 / 225.0);
        let s1 = [v1 / v, v2 / v, 0.0];
        let st = [(v1 + v13) / v, v2 / v, v13 / v];
        assert!((s1[0] - 0.3139).abs() < 1e-4 && (st[2] - 0.2437).abs() < 1e-4, "{s1:?} {st:?}");
        let n = 1u64 << 14;
        let s = Saltelli::new(3);
        let values: Vec<f64> = (0..n * 5).map(|d| ishigami([0, 1, 2].map(|i| s.coordinate(d, i)), a, b)).collect();
        let got = estimate(&values, 3, 1, 1, RESAMPLES);
        for i in 0..3 {
            let g = got[0][i];
            assert!((g.s1 - s1[i]).abs() <= 0.02, "S{}: {} vs {}", i + 1, g.s1, s1[i]);
            assert!((g.st - st[i]).abs() <= 0.02, "ST{}: {} vs {}", i + 1, g.st, st[i]);
            assert!(g.s1_lo <= s1[i] && s1[i] <= g.s1_hi, "S{} interval {g:?} misses {}", i + 1, s1[i]);
            assert!(g.st_lo <= st[i] && st[i] <= g.st_hi, "ST{} interval {g:?} misses {}", i + 1, st[i]);
            assert!(g.s1_lo <= g.s1 && g.s1 <= g.s1_hi && g.st_lo <= g.st && g.st <= g.st_hi, "{g:?}");
        }
    }

    #[test]
    fn resamples_without_variance_are_left_out_of_the_intervals() {
        // At N = 4, A_0 = B_0 (Sobol point 0 is the box's corner in every dimension), so a
        // resample that draws j = 0 four times has no variance and no indices: the intervals come
        // from the other resamples (they were NaN).
        let c = [1.0, 2.0, 3.0];
        let s = Saltelli::new(3);
        let values: Vec<f64> = (0..4 * 5).map(|d| (0..3).map(|i| c[i] * s.coordinate(d, i)).sum()).collect();
        assert_eq!(values[0].to_bits(), values[1].to_bits(), "f(A_0) = f(B_0)");
        let draw = |r: usize, t: usize| ((u128::from(SplitMix64::nth(1, (r * 4 + t) as u64)) * 4) >> 64) as usize;
        let degenerate = (0..RESAMPLES).filter(|&r| (0..4).all(|t| draw(r, t) == 0)).count();
        assert!(degenerate > 0, "seed 1 draws no resample without variance");
        let got = estimate(&values, 3, 1, 1, RESAMPLES);
        for g in &got[0] {
            let ends = [g.s1_lo, g.s1_hi, g.st_lo, g.st_hi];
            assert!(ends.iter().all(|x| x.is_finite()) && g.s1_lo <= g.s1_hi && g.st_lo <= g.st_hi, "{g:?}");
        }
        // Without variance anywhere (a constant output) nothing is defined.
        let flat = estimate(&[1.0; 4 * 5], 3, 1, 1, RESAMPLES);
        assert!(flat[0].iter().all(|g| g.s1.is_nan() && g.s1_lo.is_nan() && g.st_hi.is_nan()), "{flat:?}");
    }

    #[test]
    fn a_linear_model_gives_the_squared_weights() {
        // f = Σ c_i x_i with independent x_i ~ U(0, 1): S_i = S_Ti = c_i² / Σ c². A failed case
        // (NaN) drops its group only; an offset of 1e6 does not disturb the (centred) estimate.
        let c = [1.0, 2.0, 3.0];
        let n = 1u64 << 12;
        let s = Saltelli::new(3);
        let mut values: Vec<f64> = (0..n * 5)
            .flat_map(|d| {
                let f: f64 = (0..3).map(|i| c[i] * s.coordinate(d, i)).sum();
                [f, 1e6 + f]
            })
            .collect();
        values[2 * 5 * 17 + 2 * 3] = f64::NAN;
        let got = estimate(&values, 3, 2, 9, 200);
        for o in 0..2 {
            for i in 0..3 {
                let want = c[i] * c[i] / 14.0;
                assert!(
                    (got[o][i].s1 - want).abs() < 0.01 && (got[o][i].st - want).abs() < 0.01,
                    "{o} {i} {:?}",
                    got[o][i]
                );
            }
        }
        // The same resamples with one thread or several.
        let one = rayon::ThreadPoolBuilder::new().num_threads(1).build().unwrap();
        assert_eq!(one.install(|| estimate(&values, 3, 2, 9, 200)), got);
    }

    #[test]
    fn percentiles_take_the_25th_from_each_end_of_1000() {
        let mut x: Vec<f64> = (0..1000).rev().map(f64::from).collect();
        assert_eq!(percentiles(&mut x), (24.0, 975.0));
        // Undefined resamples (NaN) are left out: the percentiles of the 1000 others.
        let mut z: Vec<f64> = (0..1000).map(f64::from).chain([f64::NAN; 5]).collect();
        z.swap(3, 1002);
        assert_eq!(percentiles(&mut z), (24.0, 975.0));
        assert_eq!(percentiles(&mut vec![1.0, f64::NAN, 2.0]), (1.0, 2.0));
        let (lo, hi) = percentiles(&mut vec![f64::NAN; 3]);
        assert!(lo.is_nan() && hi.is_nan());
    }
}
