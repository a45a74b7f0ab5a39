//! Time-domain comfort indices (SPEC §3 on sampled signals): the weightings B_v, Wk and Wb
//! realised as discrete filters ([`crate::comfort::filter`]: exact first-order hold on the
//! samples, zero initial state, SPEC §2.3 last point); W_z from the B_v-filtered rms (`wz`), the
//! spectral-line form (`wz-lines`: 5 s Hann windows through [`crate::comfort::fft`], lines
//! 0.6–30 Hz, Sperling's law per line), EN 12299's vertical N_MV contribution (`nmv-z`),
//! ISO 2631-1 a_w (Wk), the seed form (`wz-seed`, unweighted rms), peaks, strokes and wheel
//! loads, and the step metrics of SPEC §5.
//!
//! Every index is computed over the evaluation window of a [`History`] (after any run-in);
//! the filters run from the first recorded sample, so the run-in also settles them.
//! rms values of accelerations are √mean(a²) (as the paper); σ of strokes and wheel loads is
//! the sample standard deviation (SPEC §3.4).

use crate::comfort::fft::Fft;
use crate::comfort::filter::{DiscreteFilter, FilterBank};
use crate::comfort::iso::Weighting;
use crate::comfort::sperling::{bv_filter, sperling_law, wz_from_rms};
use crate::error::{Error, Result};
use crate::response::history::History;
use num_complex::Complex64;

/// Length of the `wz-lines` and `nmv-z` windows [s] (SPEC §3.1, §3.3).
pub const WINDOW_S: f64 = 5.0;
/// Frequency range of the `wz-lines` spectral lines [Hz], inclusive (SPEC §3.1).
pub const LINES_HZ: (f64, f64) = (0.6, 30.0);
/// Minimum duration for an EN 12299 N_MV evaluation [s] (5 minutes).
pub const NMV_MIN_S: f64 = 300.0;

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
    /// Indices at the body ends, front (+L/2) and rear (−L/2), of a flexible body with a
    /// length (SPEC §9 "Outputs": `front_end`, `rear_end`); `None` for a rigid body and for
    /// [`TimeIndexer::objective_indices`]. Not part of `max`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub ends: Option<[TimePointIndices; 2]>,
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

impl TimeIndices {
    /// The first index that is not finite, named as in `indices.json` (`centre wz`,
    /// `secondary_stroke_sigma 1`), with its value; `None` when every index is finite.
    pub fn first_non_finite(&self) -> Option<(String, f64)> {
        let ends = self.ends.iter().flatten();
        for (p, name) in self.points.iter().chain(ends).zip(["centre", "front", "rear", "front_end", "rear_end"]) {
            let values = [
                ("wz", p.wz),
                ("aw_sperling", p.aw_sperling),
                ("wz_seed", p.wz_seed),
                ("a_rms", p.a_rms),
                ("acc_peak", p.acc_peak),
                ("aw_wk", p.aw_wk),
                ("aw_wb", p.aw_wb),
            ];
            if let Some((what, x)) = values.into_iter().find(|(_, x)| !x.is_finite()) {
                return Some((format!("{name} {what}"), x));
            }
        }
        let peaks = [self.zc_peak_m, self.thc_peak_rad];
        let groups: [(&str, &[f64]); 6] = [
            ("zc_peak_m", &peaks[..1]),
            ("thc_peak_rad", &peaks[1..]),
            ("secondary_stroke_sigma", &self.secondary_stroke_sigma),
            ("primary_stroke_sigma", &self.primary_stroke_sigma),
            ("wheel_load_sigma", &self.wheel_load_sigma),
            ("wheel_load_ratio_3sigma", &self.wheel_load_ratio_3sigma),
        ];
        let found =
            groups.iter().find_map(|(what, xs)| xs.iter().position(|x| !x.is_finite()).map(|i| (*what, i, xs[i])));
        found.map(|(what, i, x)| (format!("{what} {}", i + 1), x))
    }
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
        let ms = [mean_square(&yb[start..]), mean_square(&yk[start..]), mean_square(&yw[start..])];
        point_indices(x_m, w, ms, self.wz_lines(w), self.nmv(&yw[start..]))
    }

    /// The indices at the three standard points of a history. The filters and the window
    /// spectra run on the front and rear accelerations only; the centre follows by linearity
    /// (a_centre = (a_front + a_rear)/2), equal to [`Self::point`] on the centre signal to
    /// round-off (tested).
    pub fn three_points(&self, h: &History) -> [TimePointIndices; 3] {
        self.three_points_with(h, true)
    }

    /// Weighted mean squares (B_v, Wk, Wb) and N_MV,z of two body signals `af`, `ar` and of
    /// their mean, in the order (first, second, mean), over the samples from `s` on.
    #[allow(clippy::type_complexity)]
    fn weighted_pair(&self, af: &[f64], ar: &[f64], s: usize) -> ([f64; 3], [f64; 3], [f64; 3], [Option<NmvZ>; 3]) {
        let nn = (af.len() - s) as f64;
        let ms3 = |sff: f64, srr: f64, sfr: f64| [sff / nn, srr / nn, (sff + 2.0 * sfr + srr) / (4.0 * nn)];
        match &self.bank {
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
        }
    }

    fn three_points_with(&self, h: &History, with_lines: bool) -> [TimePointIndices; 3] {
        let s = h.eval_start;
        let (af, ar) = (&h.acc[1], &h.acc[2]);
        let (mut bv, mut wk, mut wb, mut nmv) = self.weighted_pair(af, ar, s);
        let (lf, lr, mut lc) = if with_lines { self.wz_lines_pair(&af[s..], &ar[s..]) } else { (None, None, None) };
        if h.is_flexible() {
            // The centre is the mean of front and rear only on a rigid body (a point moves
            // z_c + x θ_c); the bending mode adds φ(x/L) q̈_b with φ(0) = 1 but φ(±l_c) = φ_c
            // (SPEC §9), so the centre signal is weighted on its own.
            let ac = &h.acc[0];
            let (cb, ck, cw, cn) = self.weighted_pair(ac, ac, s);
            (bv[2], wk[2], wb[2], nmv[2]) = (cb[0], ck[0], cw[0], cn[0]);
            if with_lines {
                lc = self.wz_lines_pair(&ac[s..], &ac[s..]).0;
            }
        }
        let lines = [lf, lr, lc];
        // Output order: centre, front, rear; internal order: front, rear, centre.
        let map = [2usize, 0, 1];
        let xs = [0.0, h.l_c, -h.l_c];
        [0, 1, 2].map(|p| {
            let i = map[p];
            point_indices(xs[p], &h.acc[p][s..], [bv[i], wk[i], wb[i]], lines[i], nmv[i])
        })
    }

    /// The indices at the body ends ±L/2 of a flexible body of length `l` (front, rear).
    fn end_points(&self, h: &History, l: f64) -> [TimePointIndices; 2] {
        let s = h.eval_start;
        let (af, ar) = (&h.acc_ends[0], &h.acc_ends[1]);
        let (bv, wk, wb, nmv) = self.weighted_pair(af, ar, s);
        let (lf, lr, _) = self.wz_lines_pair(&af[s..], &ar[s..]);
        let lines = [lf, lr];
        let xs = [0.5 * l, -0.5 * l];
        [0, 1].map(|i| point_indices(xs[i], &h.acc_ends[i][s..], [bv[i], wk[i], wb[i]], lines[i], nmv[i]))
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
        let ends = match h.body_length_m {
            Some(l) if with_lines && h.acc_ends[0].len() == h.len() => Some(self.end_points(h, l)),
            _ => None,
        };
        Ok(TimeIndices {
            window_s: (h.len() - 1 - s) as f64 * h.dt,
            points: self.three_points_with(h, with_lines),
            ends,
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

/// The indices of one body point at `x_m` from its acceleration `w` over the evaluation window
/// and its weighted mean squares `[B_v, Wk, Wb]`.
fn point_indices(
    x_m: f64,
    w: &[f64],
    ms: [f64; 3],
    wz_lines: Option<WzLines>,
    nmv_z: Option<NmvZ>,
) -> TimePointIndices {
    let a_rms = mean_square(w).sqrt();
    let aw_s = ms[0].sqrt();
    TimePointIndices {
        x_m,
        wz: wz_from_rms(aw_s),
        aw_sperling: aw_s,
        wz_seed: wz_from_rms(a_rms),
        a_rms,
        acc_peak: peak(w),
        aw_wk: ms[1].sqrt(),
        aw_wb: ms[2].sqrt(),
        wz_lines,
        nmv_z,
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
            crate::response::step::simulate(&v, &input, 1e-3, 23_456, crate::response::step::Start::Rest).unwrap();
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
        // z = 1 − e^{−t} cos(πt): overshoot at the first maximum; settling by the 2 % band rule.
        let dt = 1e-3;
        let z: Vec<f64> = (0..10_000)
            .map(|k| 1.0 - (-(k as f64) * dt).exp() * (std::f64::consts::PI * k as f64 * dt).cos())
            .collect();
        let m = step_metrics(&z, dt, 1.0);
        // Closed form: ż = 0 at tan πt = −1/π, t* = 1 − atan(1/π)/π = 0.901907, so the overshoot
        // is e^{−t*} π/√(1 + π²) = 0.3866784 (sampling at 1 ms moves it by < 1e-6).
        assert!((m.overshoot_m - 0.3866784).abs() < 1e-6, "{}", m.overshoot_m);
        let s = m.settling_s.unwrap();
        // |e^{−t} cos πt| ≤ 0.02 for all later t; the envelope passes 0.02 at t = ln 50 = 3.91 s.
        assert!(s <= 50f64.ln() + 1e-3 && s > 3.0, "{s}");
        assert!(step_metrics(&z[..100], dt, 1.0).settling_s.is_none());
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
            assert!((exact - want).abs() < 6e-5, "table value {want} vs {exact}");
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
        // Zero state at t_0 and Wk strictly proper (its low-pass H_l, SPEC §3.2): y(0) = 0 even
        // for u(0) = b[0] = 1 (a[0] = 0 would give 0 whatever the initial state).
        assert!((b[0] - 1.0).abs() < 1e-15);
        assert!(y2[0].abs() < 1e-15, "zero initial state: y0 = {}", y2[0]);
    }
}
