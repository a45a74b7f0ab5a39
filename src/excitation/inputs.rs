//! Time-domain wheelset inputs (SPEC §2.3): the seeded generator (SplitMix64), the seed
//! paper's step, sine and random test signals, sine inputs with the wheelbase delays (for the
//! comparison with the frequency domain), spatial track profiles (synthesised from a spectrum
//! by harmonic superposition, or measured and read from CSV) and their sampling at the four
//! wheelsets of a vehicle moving at constant speed.
//!
//! Conventions: elevations in m, distances in m, times in s, speeds in m/s. Wheelset 1 leads;
//! wheelset j is `d_j` behind it (`Vehicle::wheelset_lags`). Every input says how it is held
//! between samples ([`Hold`]): zero-order hold for piecewise-constant signals (step, random),
//! first-order hold (linear between samples) for sines and profiles. This file does no I/O:
//! CSV text is parsed from a `&str`.

use crate::error::{Error, Result};

pub use crate::rng::SplitMix64;

/// Amplitude of the seed paper's test inputs [m] (SPEC §2.3: 0.01 m).
pub const SEED_AMPLITUDE_M: f64 = 0.01;
/// Frequency of the seed sine [Hz] (SPEC §2.3: the paper's "2π" is 1 Hz).
pub const SEED_SINE_HZ: f64 = 1.0;
/// Hold time of each value of the seed random input [s] (SPEC §2.3: 0.1 s).
pub const SEED_RANDOM_HOLD_S: f64 = 0.1;
/// Duration of the seed experiment [s] (SPEC §2.3).
pub const SEED_DURATION_S: f64 = 20.0;
/// Time step of the seed experiment [s] (SPEC §2.3).
pub const SEED_DT_S: f64 = 1e-3;
/// Minimum number of bins of a synthetic profile (SPEC §2.3).
pub const MIN_SYNTHESIS_BINS: usize = 4096;

/// How an input is interpolated between its samples.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Hold {
    /// Piecewise constant: the value at `t_k` holds on `[t_k, t_{k+1})` (jumps on the grid).
    Zero,
    /// Piecewise linear between the samples at `t_k` and `t_{k+1}`.
    FirstOrder,
}

/// The seed paper's three test signals (SPEC §2.3), amplitude [`SEED_AMPLITUDE_M`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SeedSignal {
    /// `z = 0.01 m` for `t ≥ 0`.
    Step,
    /// `z = 0.01 · sin(2π · 1 Hz · t)` [m].
    Sine,
    /// `z = 0.01 · (2u_k − 1)` [m] on `[0.1k, 0.1(k+1))` s, `u_k` from [`SplitMix64`] (`seed`).
    Random {
        /// Generator seed (default 0).
        seed: u64,
    },
}

impl SeedSignal {
    /// Name as on the command line (`step`, `sine`, `random`).
    pub fn name(&self) -> &'static str {
        match self {
            SeedSignal::Step => "step",
            SeedSignal::Sine => "sine",
            SeedSignal::Random { .. } => "random",
        }
    }
}

/// The value of the seed random input on hold interval `k` is `0.01 · (2u_k − 1)` [m]; this
/// returns the first `n` of them for `seed`.
pub fn seed_random_levels(seed: u64, n: usize) -> Vec<f64> {
    let mut g = SplitMix64::new(seed);
    (0..n).map(|_| SEED_AMPLITUDE_M * (2.0 * g.next_f64() - 1.0)).collect()
}

/// A spatial track profile (elevation [m] against distance [m]), read by linear interpolation.
#[derive(Debug, Clone, PartialEq)]
pub enum Profile {
    /// Uniform grid: `z[i]` at distance `x0 + i·dx`.
    Grid {
        /// Distance of the first sample [m].
        x0: f64,
        /// Grid spacing [m] (> 0).
        dx: f64,
        /// Elevations [m].
        z: Vec<f64>,
    },
    /// Tabulated points, distance strictly increasing.
    Points {
        /// Distances [m], strictly increasing.
        x: Vec<f64>,
        /// Elevations [m].
        z: Vec<f64>,
    },
}

impl Profile {
    /// Number of points (tabulated or on the grid).
    pub fn points(&self) -> usize {
        match self {
            Profile::Grid { z, .. } | Profile::Points { z, .. } => z.len(),
        }
    }

    /// First and last distance covered [m].
    pub fn range(&self) -> (f64, f64) {
        match self {
            Profile::Grid { x0, dx, z } => (*x0, x0 + dx * (z.len().saturating_sub(1)) as f64),
            Profile::Points { x, .. } => (x[0], x[x.len() - 1]),
        }
    }

    /// Parses a measured profile: CSV rows `distance [m], elevation [m]` (exactly two columns);
    /// blank lines and lines starting with `#` are skipped, a leading byte-order mark is
    /// ignored. The first row is a header only when it is not numeric, and then it must name
    /// the columns `distance_m,elevation_m`. Distances must be finite and strictly increasing,
    /// |distance| ≤ [`crate::limits::DISTANCE_M`], |elevation| ≤ [`crate::limits::ELEVATION_M`],
    /// and at least two rows are needed. Errors name `source_name` and the 1-based line.
    pub fn from_csv_str(text: &str, source_name: &str) -> Result<Profile> {
        const HEADER: [&str; 2] = ["distance_m", "elevation_m"];
        let text = text.strip_prefix('\u{feff}').unwrap_or(text);
        let mut x: Vec<f64> = Vec::new();
        let mut z: Vec<f64> = Vec::new();
        let mut first = true;
        let mut last_line = 1;
        for (i, line) in text.lines().enumerate() {
            let line_no = i + 1;
            last_line = line_no;
            let s = line.trim();
            if s.is_empty() || s.starts_with('#') {
                continue;
            }
            let fields: Vec<&str> = s.split(',').map(str::trim).collect();
            let numbers: Option<Vec<f64>> = fields.iter().map(|f| f.parse::<f64>().ok()).collect();
            let is_first = std::mem::replace(&mut first, false);
            let Some(nums) = numbers else {
                let header = fields.len() == 2 && fields.iter().zip(HEADER).all(|(f, h)| f.eq_ignore_ascii_case(h));
                if is_first && header {
                    continue;
                }
                let what = if is_first { "the header 'distance_m,elevation_m' or two numbers" } else { "two numbers" };
                return Err(Error::parse(
                    source_name,
                    line_no,
                    format!("expected {what} 'distance_m, elevation_m', found '{s}'"),
                ));
            };
            if nums.len() != 2 {
                return Err(Error::parse(
                    source_name,
                    line_no,
                    format!("expected two numbers 'distance_m, elevation_m', found {} columns: '{s}'", nums.len()),
                ));
            }
            let (xi, zi) = (nums[0], nums[1]);
            if !xi.is_finite() || !zi.is_finite() {
                return Err(Error::parse(source_name, line_no, "distance and elevation must be finite numbers"));
            }
            for (key, what, v, max) in [
                ("distance", "a distance", xi, crate::limits::DISTANCE_M),
                ("elevation", "an elevation", zi, crate::limits::ELEVATION_M),
            ] {
                if v.abs() > max {
                    return Err(Error::parse(
                        source_name,
                        line_no,
                        format!(
                            "{key} = {} m is not allowed: {what} between -{max:e} and {max:e} m",
                            crate::limits::num(v)
                        ),
                    ));
                }
            }
            if let Some(&last) = x.last() {
                if xi <= last {
                    return Err(Error::parse(
                        source_name,
                        line_no,
                        format!("distance {xi} m is not greater than the previous one ({last} m): distances must strictly increase"),
                    ));
                }
            }
            x.push(xi);
            z.push(zi);
        }
        if x.len() < 2 {
            return Err(Error::parse(
                source_name,
                last_line,
                format!("{} data row(s); a profile needs at least two rows (distance_m, elevation_m)", x.len()),
            ));
        }
        Ok(Profile::Points { x, z })
    }

    /// Samples the profile at the four wheelsets of a vehicle moving at `speed` [m/s]:
    /// wheelset 4 starts at the profile's first distance x₀ and wheelset j at time `t_k = k·dt`
    /// is at `x₀ + lags[3] − lags[j] + speed·t_k`, for k = 0 … n. Errors when the profile does
    /// not reach `x₀ + lags[3] + speed·n·dt` (the message gives the shortfall in m).
    pub fn sample_wheelsets(&self, speed: f64, lags: [f64; 4], dt: f64, n: usize) -> Result<[Vec<f64>; 4]> {
        let (x_first, x_last) = self.range();
        let needed = x_first + lags[3] + speed * dt * n as f64;
        if needed > x_last * (1.0 + 1e-12) + 1e-12 {
            return Err(Error::Unsupported(format!(
                "the profile is too short: it covers {x_first} … {x_last} m, the run needs up to {needed:.3} m \
                 (wheelset distance {:.3} m + speed {speed:.3} m/s × {:.3} s); shortfall {:.3} m",
                lags[3],
                dt * n as f64,
                needed - x_last
            )));
        }
        let mut out: [Vec<f64>; 4] = Default::default();
        for j in 0..4 {
            let start = x_first + lags[3] - lags[j];
            let mut col = Vec::with_capacity(n + 1);
            match self {
                Profile::Grid { x0, dx, z } => {
                    let last = z.len() - 1;
                    for k in 0..=n {
                        let xx = start + speed * dt * k as f64;
                        let s = ((xx - x0) / dx).max(0.0);
                        let i = (s.floor() as usize).min(last.saturating_sub(1));
                        let f = (s - i as f64).clamp(0.0, 1.0);
                        col.push(z[i] + f * (z[i + 1] - z[i]));
                    }
                }
                Profile::Points { x, z } => {
                    let last = x.len() - 1;
                    let mut i = 0usize;
                    for k in 0..=n {
                        let xx = start + speed * dt * k as f64;
                        while i + 1 < last && x[i + 1] <= xx {
                            i += 1;
                        }
                        let f = ((xx - x[i]) / (x[i + 1] - x[i])).clamp(0.0, 1.0);
                        col.push(z[i] + f * (z[i + 1] - z[i]));
                    }
                }
            }
            out[j] = col;
        }
        Ok(out)
    }
}

/// Harmonic superposition of SPEC §2.3: `z(x) = Σ_k √(2 S(Ω_k) ΔΩ) cos(Ω_k x + φ_k)` over
/// `n_bins` (≥ 4096) bins of equal width ΔΩ on `[omega_lo, omega_hi]` [rad/m], Ω_k jittered
/// uniformly inside bin k and φ_k uniform on [0, 2π). `psd` is the one-sided spatial PSD
/// [m²/(rad/m)] as a function of Ω [rad/m]. The generator seeded with `seed` is drawn in the
/// order (jitter u, phase u) for k = 0, 1, …; the profile is evaluated on the grid
/// `x_i = i·dx`, i = 0 … ⌈length/dx⌉ (`dx` ≤ λ_min/20 is the caller's choice).
///
/// Each cosine is advanced along the grid by the exact three-term recurrence
/// `c_{i+1} = 2 cos(Ω dx) c_i − c_{i−1}`, restarted from exact values every 512 points, so the
/// cost is about three operations per bin and grid point; blocks are computed in parallel and
/// the result does not depend on the number of threads.
pub fn synthesize_profile(
    psd: &(dyn Fn(f64) -> f64 + Sync),
    omega_lo: f64,
    omega_hi: f64,
    n_bins: usize,
    length_m: f64,
    dx: f64,
    seed: u64,
) -> Result<Profile> {
    use rayon::prelude::*;
    if !(omega_lo.is_finite() && omega_lo > 0.0 && omega_hi.is_finite() && omega_hi > omega_lo) {
        return Err(Error::invalid("synthesis band", format!("[{omega_lo}, {omega_hi}] rad/m"), "0 < Ω_lo < Ω_hi"));
    }
    if n_bins < MIN_SYNTHESIS_BINS {
        return Err(Error::invalid("synthesis bins", n_bins, format!("at least {MIN_SYNTHESIS_BINS} (SPEC §2.3)")));
    }
    if !(dx.is_finite() && dx > 0.0) {
        return Err(Error::invalid("synthesis dx", dx, "a finite spacing > 0 m"));
    }
    if !(length_m.is_finite() && length_m > 0.0) {
        return Err(Error::invalid("synthesis length", length_m, "a finite length > 0 m"));
    }
    let d_omega = (omega_hi - omega_lo) / n_bins as f64;
    let mut g = SplitMix64::new(seed);
    let mut omega = Vec::with_capacity(n_bins);
    let mut amp = Vec::with_capacity(n_bins);
    let mut phase = Vec::with_capacity(n_bins);
    for k in 0..n_bins {
        let w = omega_lo + (k as f64 + g.next_f64()) * d_omega;
        let phi = 2.0 * std::f64::consts::PI * g.next_f64();
        omega.push(w);
        amp.push((2.0 * psd(w) * d_omega).max(0.0).sqrt());
        phase.push(phi);
    }
    let two_c: Vec<f64> = omega.iter().map(|w| 2.0 * (w * dx).cos()).collect();
    let n_points = (length_m / dx).ceil() as usize + 1;
    const BLOCK: usize = 512;
    let mut z = vec![0.0; n_points];
    z.par_chunks_mut(BLOCK).enumerate().for_each(|(b, chunk)| {
        let i0 = b * BLOCK;
        let x0 = i0 as f64 * dx;
        let mut prev: Vec<f64> = (0..n_bins).map(|k| amp[k] * (omega[k] * (x0 - dx) + phase[k]).cos()).collect();
        let mut cur: Vec<f64> = (0..n_bins).map(|k| amp[k] * (omega[k] * x0 + phase[k]).cos()).collect();
        for out in chunk.iter_mut() {
            let mut acc = [0.0f64; 4];
            let mut k = 0;
            while k + 4 <= n_bins {
                for l in 0..4 {
                    let c = cur[k + l];
                    let nx = two_c[k + l] * c - prev[k + l];
                    prev[k + l] = c;
                    cur[k + l] = nx;
                    acc[l] += c;
                }
                k += 4;
            }
            while k < n_bins {
                let c = cur[k];
                let nx = two_c[k] * c - prev[k];
                prev[k] = c;
                cur[k] = nx;
                acc[0] += c;
                k += 1;
            }
            *out = (acc[0] + acc[1]) + (acc[2] + acc[3]);
        }
    });
    Ok(Profile::Grid { x0: 0.0, dx, z })
}

/// A time-domain input on the four wheelsets.
#[derive(Debug, Clone, PartialEq)]
pub enum WheelInput {
    /// A seed signal applied identically and simultaneously to the selected wheelsets (no
    /// delay; the seed experiment drives wheelsets 1 and 2); the others stay at 0.
    Seed {
        /// Which signal.
        signal: SeedSignal,
        /// Which wheelsets carry it (1–4).
        wheelsets: [bool; 4],
    },
    /// `z_wj(t) = amplitude · sin(2π f (t − τ_j))` [m] (first-order hold, analytic ż_w).
    Sine {
        /// Amplitude on each wheelset [m].
        amplitude_m: [f64; 4],
        /// Frequency [Hz].
        freq_hz: f64,
        /// Delay of each wheelset [s] (`d_j / v` for a vehicle on a sinusoidal track).
        delay_s: [f64; 4],
    },
    /// Sampled elevations at `t_k = k·dt` for each wheelset (first-order hold; ż_w by central
    /// differences), as produced by [`Profile::sample_wheelsets`].
    Sampled {
        /// `z[j][k]` [m], k = 0 … n (all four of the same length).
        z: [Vec<f64>; 4],
    },
}

impl WheelInput {
    /// The seed experiment's input (SPEC §2.3): `signal` on wheelsets 1 and 2.
    pub fn seed(signal: SeedSignal) -> Self {
        WheelInput::Seed { signal, wheelsets: [true, true, false, false] }
    }

    /// How the input is held between samples.
    pub fn hold(&self) -> Hold {
        match self {
            WheelInput::Seed { signal: SeedSignal::Step | SeedSignal::Random { .. }, .. } => Hold::Zero,
            _ => Hold::FirstOrder,
        }
    }

    /// Checks the input against the time grid: `dt` must divide the random hold time 0.1 s
    /// (integer arithmetic on `round(0.1/dt)`, relative mismatch ≤ 1e-9) and sampled inputs must
    /// hold `n + 1` samples.
    pub fn check_grid(&self, dt: f64, n: usize) -> Result<()> {
        match self {
            WheelInput::Seed { signal: SeedSignal::Random { .. }, .. } => {
                random_hold_samples(dt)?;
            }
            WheelInput::Sampled { z } if z.iter().any(|c| c.len() != n + 1) => {
                return Err(Error::invalid(
                    "sampled input length",
                    z[0].len(),
                    format!("{} samples (duration/dt + 1)", n + 1),
                ));
            }
            WheelInput::Sine { freq_hz, amplitude_m, delay_s } => {
                if !(freq_hz.is_finite() && *freq_hz > 0.0) {
                    return Err(Error::invalid("sine frequency", freq_hz, "a finite frequency > 0 Hz"));
                }
                if amplitude_m.iter().chain(delay_s).any(|a| !a.is_finite()) {
                    return Err(Error::invalid(
                        "sine amplitude/delay",
                        format!("{amplitude_m:?}/{delay_s:?}"),
                        "finite numbers",
                    ));
                }
            }
            _ => {}
        }
        Ok(())
    }
}

/// Number of samples per hold interval of the seed random input, `n = round(0.1/dt)`; an error
/// when `dt` does not divide 0.1 s (every switching instant must fall on the grid, SPEC §2.3).
pub fn random_hold_samples(dt: f64) -> Result<usize> {
    let n = (SEED_RANDOM_HOLD_S / dt).round();
    if n < 1.0 || ((n * dt) - SEED_RANDOM_HOLD_S).abs() > 1e-9 * SEED_RANDOM_HOLD_S {
        return Err(Error::invalid(
            "dt",
            dt,
            format!(
                "a time step that divides the random input's hold time {SEED_RANDOM_HOLD_S} s (e.g. 1e-3, 2e-3, 5e-3)"
            ),
        ));
    }
    Ok(n as usize)
}

/// One kind of wheelset input, sampled at `t_k = k·dt`: `(z_w(t_k), ż_w(t_k))` [m, m/s].
/// The concrete sources below are what [`InputStream::visit`] hands to a [`SampleVisitor`], so
/// a time-stepping loop can be compiled once per input kind (no per-step dispatch).
pub trait SampleSource {
    /// `(z_w(t_k), ż_w(t_k))`; sine sources must be called with k = 0, 1, 2, … in order.
    fn at(&mut self, k: usize) -> ([f64; 4], [f64; 4]);
}

/// A generic consumer of a [`SampleSource`] (see [`InputStream::visit`]).
pub trait SampleVisitor {
    /// What the visit returns.
    type Out;
    /// Consumes the concrete source.
    fn visit<S: SampleSource>(self, source: S) -> Self::Out;
}

/// A held constant on the selected wheelsets (the seed step), ż_w = 0.
#[derive(Debug, Clone, Copy)]
pub struct ConstSource {
    z: [f64; 4],
}

impl SampleSource for ConstSource {
    #[inline(always)]
    fn at(&mut self, _k: usize) -> ([f64; 4], [f64; 4]) {
        (self.z, [0.0; 4])
    }
}

/// The seed random input: level `levels[k / hold_n]` on the selected wheelsets, ż_w = 0.
#[derive(Debug, Clone, Copy)]
pub struct RandomSource<'a> {
    levels: &'a [f64],
    hold_n: usize,
    mask: [bool; 4],
}

impl SampleSource for RandomSource<'_> {
    #[inline(always)]
    fn at(&mut self, k: usize) -> ([f64; 4], [f64; 4]) {
        let v = self.levels[k / self.hold_n];
        let mut z = [0.0; 4];
        for j in 0..4 {
            if self.mask[j] {
                z[j] = v;
            }
        }
        (z, [0.0; 4])
    }
}

/// The seed sine `0.01 · sin(2π · 1 Hz · t)` on the selected wheelsets (analytic ż_w): the
/// phasor e^{jωt_k} advanced by rotation, re-synchronised every 256 steps.
#[derive(Debug, Clone, Copy)]
pub struct SeedSineSource {
    dt: f64,
    rot: (f64, f64),
    ph: (f64, f64),
    mask: [bool; 4],
}

impl SampleSource for SeedSineSource {
    #[inline(always)]
    fn at(&mut self, k: usize) -> ([f64; 4], [f64; 4]) {
        let w = 2.0 * std::f64::consts::PI * SEED_SINE_HZ;
        if k.is_multiple_of(256) {
            let (s, c) = (w * k as f64 * self.dt).sin_cos();
            self.ph = (c, s);
        } else {
            let (rc, rs) = self.rot;
            let p = self.ph;
            self.ph = (p.0 * rc - p.1 * rs, p.0 * rs + p.1 * rc);
        }
        let (c, s) = self.ph;
        let mut z = [0.0; 4];
        let mut zd = [0.0; 4];
        for j in 0..4 {
            if self.mask[j] {
                z[j] = SEED_AMPLITUDE_M * s;
                zd[j] = SEED_AMPLITUDE_M * w * c;
            }
        }
        (z, zd)
    }
}

/// `amplitude_j · sin(ω(t − τ_j))` on each wheelset (analytic ż_w): phasors advanced by
/// rotation, re-synchronised every 256 steps.
#[derive(Debug, Clone, Copy)]
pub struct SineSource {
    dt: f64,
    omega: f64,
    rot: (f64, f64),
    ph: [(f64, f64); 4],
    amplitude_m: [f64; 4],
    delay_s: [f64; 4],
}

impl SampleSource for SineSource {
    #[inline(always)]
    fn at(&mut self, k: usize) -> ([f64; 4], [f64; 4]) {
        if k.is_multiple_of(256) {
            for j in 0..4 {
                let (s, c) = (self.omega * (k as f64 * self.dt - self.delay_s[j])).sin_cos();
                self.ph[j] = (c, s);
            }
        } else {
            let (rc, rs) = self.rot;
            for p in self.ph.iter_mut() {
                *p = (p.0 * rc - p.1 * rs, p.0 * rs + p.1 * rc);
            }
        }
        let mut z = [0.0; 4];
        let mut zd = [0.0; 4];
        for j in 0..4 {
            z[j] = self.amplitude_m[j] * self.ph[j].1;
            zd[j] = self.amplitude_m[j] * self.omega * self.ph[j].0;
        }
        (z, zd)
    }
}

/// Sampled elevations (first-order hold), ż_w by central differences (one-sided at the ends).
#[derive(Debug, Clone, Copy)]
pub struct SampledSource<'a> {
    z: &'a [Vec<f64>; 4],
    dt: f64,
}

impl SampleSource for SampledSource<'_> {
    #[inline(always)]
    fn at(&mut self, k: usize) -> ([f64; 4], [f64; 4]) {
        let z = self.z;
        let last = z[0].len() - 1;
        let mut zz = [0.0; 4];
        let mut zd = [0.0; 4];
        for j in 0..4 {
            zz[j] = z[j][k];
            zd[j] = if last == 0 {
                0.0
            } else if k == 0 {
                (z[j][1] - z[j][0]) / self.dt
            } else if k == last {
                (z[j][last] - z[j][last - 1]) / self.dt
            } else {
                (z[j][k + 1] - z[j][k - 1]) / (2.0 * self.dt)
            };
        }
        (zz, zd)
    }
}

#[derive(Debug, Clone)]
enum Kind<'a> {
    Const(ConstSource),
    Random { levels: Vec<f64>, hold_n: usize, mask: [bool; 4] },
    SeedSine(SeedSineSource),
    Sine(SineSource),
    Sampled(SampledSource<'a>),
}

/// Streams the samples `z_w(t_k)` and `ż_w(t_k)` of a [`WheelInput`] for k = 0, 1, … without
/// allocating per step (used by the time-domain response).
#[derive(Debug, Clone)]
pub struct InputStream<'a> {
    kind: Kind<'a>,
}

impl<'a> InputStream<'a> {
    /// Prepares the stream for `n + 1` samples at spacing `dt` [s] (checks the input with
    /// [`WheelInput::check_grid`]).
    pub fn new(input: &'a WheelInput, dt: f64, n: usize) -> Result<Self> {
        input.check_grid(dt, n)?;
        let kind = match input {
            WheelInput::Seed { signal: SeedSignal::Step, wheelsets } => {
                Kind::Const(ConstSource { z: wheelsets.map(|on| if on { SEED_AMPLITUDE_M } else { 0.0 }) })
            }
            WheelInput::Seed { signal: SeedSignal::Random { seed }, wheelsets } => {
                let hold_n = random_hold_samples(dt)?;
                Kind::Random { levels: seed_random_levels(*seed, n / hold_n + 1), hold_n, mask: *wheelsets }
            }
            WheelInput::Seed { signal: SeedSignal::Sine, wheelsets } => {
                let omega = 2.0 * std::f64::consts::PI * SEED_SINE_HZ;
                let (si, co) = (omega * dt).sin_cos();
                Kind::SeedSine(SeedSineSource { dt, rot: (co, si), ph: (1.0, 0.0), mask: *wheelsets })
            }
            WheelInput::Sine { amplitude_m, freq_hz, delay_s } => {
                let omega = 2.0 * std::f64::consts::PI * freq_hz;
                let (si, co) = (omega * dt).sin_cos();
                Kind::Sine(SineSource {
                    dt,
                    omega,
                    rot: (co, si),
                    ph: [(1.0, 0.0); 4],
                    amplitude_m: *amplitude_m,
                    delay_s: *delay_s,
                })
            }
            WheelInput::Sampled { z } => Kind::Sampled(SampledSource { z, dt }),
        };
        Ok(InputStream { kind })
    }

    /// `(z_w(t_k), ż_w(t_k))` [m, m/s]. For sine inputs (seed sine included) `k` must start at 0
    /// and advance by one per call (the phasors are stepped); other inputs accept any `k`.
    #[inline]
    pub fn at(&mut self, k: usize) -> ([f64; 4], [f64; 4]) {
        match &mut self.kind {
            Kind::Const(s) => s.at(k),
            Kind::Random { levels, hold_n, mask } => RandomSource { levels, hold_n: *hold_n, mask: *mask }.at(k),
            Kind::SeedSine(s) => s.at(k),
            Kind::Sine(s) => s.at(k),
            Kind::Sampled(s) => s.at(k),
        }
    }

    /// Hands the concrete source (from sample 0) to `v`, so its loop is compiled for this
    /// input kind; the samples are those of [`Self::at`].
    pub fn visit<V: SampleVisitor>(&self, v: V) -> V::Out {
        match &self.kind {
            Kind::Const(s) => v.visit(*s),
            Kind::Random { levels, hold_n, mask } => v.visit(RandomSource { levels, hold_n: *hold_n, mask: *mask }),
            Kind::SeedSine(s) => v.visit(*s),
            Kind::Sine(s) => v.visit(*s),
            Kind::Sampled(s) => v.visit(*s),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn splitmix64_matches_the_published_first_outputs() {
        // SPEC §2.3: seed 0 gives these x_0, x_1, x_2 and z_0..z_2 = +7.66622, −1.36944, −9.47132 mm.
        let mut g = SplitMix64::new(0);
        assert_eq!(g.next_u64(), 0xE220_A839_7B1D_CDAF);
        assert_eq!(g.next_u64(), 0x6E78_9E6A_A1B9_65F4);
        assert_eq!(g.next_u64(), 0x06C4_5D18_8009_454F);
        let z = seed_random_levels(0, 3);
        for (got, want) in z.iter().zip([7.66622e-3, -1.36944e-3, -9.47132e-3]) {
            assert!((got - want).abs() < 0.6e-8, "{got} vs {want}");
        }
    }

    #[test]
    fn dt_must_divide_the_random_hold_time() {
        assert_eq!(random_hold_samples(1e-3).unwrap(), 100);
        assert_eq!(random_hold_samples(0.1 / 3.0).unwrap(), 3);
        assert!(random_hold_samples(3e-3).is_err());
        assert!(random_hold_samples(0.3).is_err());
    }

    #[test]
    fn profile_csv_is_checked() {
        let p = Profile::from_csv_str("distance_m,elevation_m\n0,0\n1,0.001\n2,0\n", "p.csv").unwrap();
        assert_eq!(p.range(), (0.0, 2.0));
        let e = Profile::from_csv_str("0,0\n1,0\n1,0.1\n", "p.csv").unwrap_err();
        match e {
            Error::Parse { line, .. } => assert_eq!(line, 3),
            other => panic!("{other:?}"),
        }
        assert!(Profile::from_csv_str("0,0\nabc\n", "p.csv").is_err());
    }

    fn line_of_err(text: &str) -> (usize, String) {
        match Profile::from_csv_str(text, "p.csv").unwrap_err() {
            Error::Parse { line, message, .. } => (line, message),
            other => panic!("{other:?}"),
        }
    }

    #[test]
    fn profile_header_rule_columns_and_bom() {
        // A byte-order mark before the header (or the first row) is not part of it.
        let p = Profile::from_csv_str("\u{feff}distance_m,elevation_m\n0,0\n1,0\n", "p.csv").unwrap();
        assert_eq!(p.range(), (0.0, 1.0));
        let p = Profile::from_csv_str("\u{feff}0,0.5\n1,0\n", "p.csv").unwrap();
        assert_eq!(p.range(), (0.0, 1.0));
        // A first row that is not numeric must be the header; one that is numeric is data.
        let (line, msg) = line_of_err("0,zero\n1,0\n2,0\n");
        assert!(line == 1 && msg.contains("found '0,zero'"), "{line} {msg}");
        let (line, msg) = line_of_err("x,y\n1,0\n2,0\n");
        assert!(line == 1 && msg.contains("distance_m,elevation_m"), "{line} {msg}");
        // Extra columns are refused, as in spectra; too few rows name a real line.
        let (line, msg) = line_of_err("distance_m,elevation_m\n0,0,7\n1,0\n");
        assert!(line == 2 && msg.contains("3 columns"), "{line} {msg}");
        let (line, msg) = line_of_err("distance_m,elevation_m\n0,0\n");
        assert!(line == 2 && msg.contains("1 data row"), "{line} {msg}");
        assert_eq!(line_of_err("").0, 1);
    }

    #[test]
    fn sampling_reads_linear_profiles_exactly_and_reports_shortfall() {
        // z(x) = 0.001 x is reproduced exactly by linear interpolation at any position.
        let p = Profile::Points { x: vec![0.0, 10.0, 100.0], z: vec![0.0, 0.01, 0.1] };
        let lags = [0.0, 2.0, 18.0, 20.0];
        let z = p.sample_wheelsets(5.0, lags, 0.01, 1000).unwrap();
        for (j, col) in z.iter().enumerate() {
            for (k, v) in col.iter().enumerate() {
                let x = 20.0 - lags[j] + 5.0 * 0.01 * k as f64;
                assert!((v - 0.001 * x).abs() < 1e-15);
            }
        }
        let msg = p.sample_wheelsets(5.0, lags, 0.01, 20000).unwrap_err().to_string();
        // Needed 20 + 5·200 = 1020 m, covered up to 100 m: shortfall 920 m.
        assert!(msg.contains("920.000"), "{msg}");
    }

    #[test]
    fn synthetic_profile_matches_the_published_german_low_rms() {
        // SPEC §2.2: german-low over λ 1–150 m has a profile rms of 2.8649 mm; SPEC §2.3: the
        // sample rms of a long realisation matches √(∫S dΩ) to about 1 %.
        let (a, wc, wr) = (4.032e-7, 0.8246, 0.0206);
        let s = move |w: f64| a * wc * wc / ((w * w + wr * wr) * (w * w + wc * wc));
        let tau = 2.0 * std::f64::consts::PI;
        let p = synthesize_profile(&s, tau / 150.0, tau, 4096, 20_000.0, 0.05, 7).unwrap();
        let Profile::Grid { z, .. } = &p else { panic!() };
        let rms = (z.iter().map(|v| v * v).sum::<f64>() / z.len() as f64).sqrt();
        assert!((rms / 2.8649e-3 - 1.0).abs() < 0.015, "rms {rms}");
        // The recurrence equals direct evaluation (same seed, same draws) at a far point.
        let mut g = SplitMix64::new(7);
        let d = (tau - tau / 150.0) / 4096.0;
        let i = 333_333usize;
        let x = i as f64 * 0.05;
        let mut direct = 0.0;
        for k in 0..4096 {
            let w = tau / 150.0 + (k as f64 + g.next_f64()) * d;
            let phi = tau * g.next_f64();
            direct += (2.0 * s(w) * d).sqrt() * (w * x + phi).cos();
        }
        assert!((z[i] - direct).abs() < 1e-12, "{} vs {direct}", z[i]);
    }
}
