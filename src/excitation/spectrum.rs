//! Track irregularity spectra (SPEC §2.1, §2.2): the German high-speed spectra (ORE B176
//! family), the FRA track classes 1–6 and tabulated spectra read from CSV text, all held in the
//! internal convention (spatial angular frequency Ω [rad/m], **one-sided** S(Ω) [m²/(rad/m)]);
//! the wavelength band they are used over (zero outside it), the temporal PSD seen at a speed,
//! G_t(f) = (2π/v) S(2πf/v) [m²/Hz], and the exact profile variance ∫ S dΩ over a band.

use crate::error::{Error, Result};
use std::f64::consts::PI;

/// Ω_c of the FRA spectra (SPEC §2.2) [rad/m].
const FRA_OMEGA_C: f64 = 0.8245;
/// A_v of FRA classes 1 … 6 (SPEC §2.2) [m²·rad/m].
const FRA_A_V: [f64; 6] = [1.2107e-4, 1.0181e-4, 0.6816e-4, 0.5376e-4, 0.2095e-4, 0.0339e-4];
/// Speed limits of FRA classes 1 … 6 for passenger trains [km/h] (15, 30, 60, 80, 90, 110 mph).
const FRA_MAX_SPEED_KMH: [f64; 6] = [24.0, 48.0, 97.0, 129.0, 145.0, 177.0];
/// Relative slack allowed when checking that a band lies inside a table's range (rounding of
/// cycle/m ↔ rad/m conversions).
const RANGE_SLACK: f64 = 1e-9;

/// A wavelength band [λ_min, λ_max] [m] over which a spectrum is used; the spectrum is zero
/// outside it (SPEC §2.1).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct WavelengthBand {
    /// Shortest wavelength λ_min [m].
    pub min_m: f64,
    /// Longest wavelength λ_max [m].
    pub max_m: f64,
}

impl WavelengthBand {
    /// A band from λ_min to λ_max [m]; both finite and > 0 with λ_min < λ_max, inside
    /// [`crate::limits::WAVELENGTH_M`].
    pub fn new(min_m: f64, max_m: f64) -> Result<Self> {
        let ok = min_m.is_finite() && max_m.is_finite() && min_m > 0.0 && min_m < max_m;
        if ok {
            crate::limits::wavelengths("wavelength band", min_m, max_m)?;
            Ok(WavelengthBand { min_m, max_m })
        } else {
            Err(Error::invalid(
                "wavelength band",
                format!("[{min_m}, {max_m}] m"),
                "finite wavelengths [min, max] in m with 0 < min < max",
            ))
        }
    }

    /// The default band, λ 1–150 m (SPEC §2.1).
    pub fn default_band() -> Self {
        WavelengthBand { min_m: 1.0, max_m: 150.0 }
    }

    /// (Ω_min, Ω_max) = (2π/λ_max, 2π/λ_min) [rad/m].
    pub fn omega_range(&self) -> (f64, f64) {
        (2.0 * PI / self.max_m, 2.0 * PI / self.min_m)
    }

    /// The excited temporal band (v/λ_max, v/λ_min) [Hz] at speed `speed_m_s` [m/s].
    pub fn freq_range_hz(&self, speed_m_s: f64) -> (f64, f64) {
        (speed_m_s / self.max_m, speed_m_s / self.min_m)
    }
}

impl Default for WavelengthBand {
    fn default() -> Self {
        WavelengthBand::default_band()
    }
}

/// A vertical track irregularity spectrum, one-sided, in Ω [rad/m] (SPEC §2.1, §2.2).
#[derive(Debug, Clone, PartialEq)]
pub enum TrackSpectrum {
    /// German high-speed spectrum: S(Ω) = A_v Ω_c² / ((Ω² + Ω_r²)(Ω² + Ω_c²)).
    German {
        /// "german-low" or "german-high".
        name: &'static str,
        /// A_v [m·rad].
        a_v: f64,
        /// Ω_c [rad/m].
        omega_c: f64,
        /// Ω_r [rad/m].
        omega_r: f64,
    },
    /// FRA track class: S(Ω) = 0.25 A_v Ω_c² / (Ω² (Ω² + Ω_c²)).
    Fra {
        /// Class 1 (worst) … 6 (best).
        class: u8,
        /// A_v [m²·rad/m].
        a_v: f64,
        /// Ω_c [rad/m].
        omega_c: f64,
    },
    /// A tabulated spectrum, log-log interpolated between its rows, zero outside its range.
    Tabulated {
        /// Where the table came from (file name).
        name: String,
        /// Spatial angular frequencies Ω [rad/m], strictly increasing, > 0.
        omega: Vec<f64>,
        /// One-sided S(Ω) [m²/(rad/m)], > 0.
        s: Vec<f64>,
    },
}

/// Definite integral of the power law through (a, s_a) with log-log slope `k` from a to b:
/// ∫_a^b s_a (Ω/a)^k dΩ, stable for k ≈ −1.
fn power_law_integral(a: f64, b: f64, s_a: f64, k: f64) -> f64 {
    let l = (b / a).ln();
    let m = k + 1.0;
    let ml = m * l;
    let factor = if ml.abs() < 1e-12 { l * (1.0 + 0.5 * ml) } else { ml.exp_m1() / m };
    s_a * a * factor
}

/// atan(x2) − atan(x1) for 0 ≤ x1 ≤ x2, without cancellation.
fn atan_diff(x1: f64, x2: f64) -> f64 {
    ((x2 - x1) / (1.0 + x1 * x2)).atan()
}

impl TrackSpectrum {
    /// The names accepted by [`TrackSpectrum::named`].
    pub const KNOWN: &'static [&'static str] =
        &["german-low", "german-high", "fra-1", "fra-2", "fra-3", "fra-4", "fra-5", "fra-6"];

    /// The built-in spectrum called `name` (case-insensitive): one of [`Self::KNOWN`].
    pub fn named(name: &str) -> Result<Self> {
        let key = name.trim().to_ascii_lowercase();
        let german = |name, a_v| TrackSpectrum::German { name, a_v, omega_c: 0.8246, omega_r: 0.0206 };
        match key.as_str() {
            "german-low" => Ok(german("german-low", 4.032e-7)),
            "german-high" => Ok(german("german-high", 1.080e-6)),
            _ => {
                let class = key.strip_prefix("fra-").and_then(|c| c.parse::<u8>().ok()).filter(|c| (1..=6).contains(c));
                match class {
                    Some(class) => Ok(TrackSpectrum::Fra {
                        class,
                        a_v: FRA_A_V[usize::from(class) - 1],
                        omega_c: FRA_OMEGA_C,
                    }),
                    None => Err(Error::UnknownName {
                        kind: "track".into(),
                        name: name.into(),
                        known: format!(
                            "{}, or a CSV file of a tabulated spectrum with header lines `# omega_unit = rad/m|cycle/m` and `# sided = one|two`",
                            Self::KNOWN.join(", ")
                        ),
                    }),
                }
            }
        }
    }

    /// Reads a tabulated spectrum from CSV text (SPEC §2.2). `source_name` (the file name) is
    /// used in error messages and as the spectrum's name.
    ///
    /// Format: comment lines start with `#`; two of them are required header keys,
    /// `# omega_unit = rad/m | cycle/m` and `# sided = one | two` (any order, spaces
    /// tolerated), and they must come before the first data row. Data rows are
    /// `spatial frequency, S` (comma separated), frequencies strictly increasing and > 0,
    /// S > 0; blank lines are skipped; at least two rows. Converted to the internal convention:
    /// cycle/m → Ω = 2πn, S_Ω = S_n / 2π; two-sided → × 2. Errors carry the 1-based line
    /// (for too few rows: the last line; for a missing header in a file without rows: line 1).
    pub fn from_csv_str(text: &str, source_name: &str) -> Result<Self> {
        let text = text.strip_prefix('\u{feff}').unwrap_or(text);
        let err = |line: usize, msg: String| Error::parse(source_name, line, msg);
        // Some(true) = cycle/m, Some(false) = rad/m.
        let mut cycles: Option<bool> = None;
        // Some(true) = two-sided.
        let mut two_sided: Option<bool> = None;
        let mut omega: Vec<f64> = Vec::new();
        let mut s: Vec<f64> = Vec::new();
        let mut last_line = 0;
        for (i, raw) in text.lines().enumerate() {
            let line = i + 1;
            last_line = line;
            let t = raw.trim();
            if t.is_empty() {
                continue;
            }
            if let Some(comment) = t.strip_prefix('#') {
                let Some((key, value)) = comment.split_once('=') else {
                    continue;
                };
                let key = key.trim().to_ascii_lowercase();
                let value = value.trim().to_ascii_lowercase();
                let (slot, parsed, allowed) = match key.as_str() {
                    "omega_unit" => {
                        let v = match value.as_str() {
                            "rad/m" => Some(false),
                            "cycle/m" => Some(true),
                            _ => None,
                        };
                        (&mut cycles, v, "rad/m or cycle/m")
                    }
                    "sided" => {
                        let v = match value.as_str() {
                            "one" => Some(false),
                            "two" => Some(true),
                            _ => None,
                        };
                        (&mut two_sided, v, "one or two")
                    }
                    _ => continue,
                };
                let Some(v) = parsed else {
                    return Err(err(line, format!("{key} = '{value}' is not allowed: {allowed}")));
                };
                if !omega.is_empty() {
                    return Err(err(line, format!("header key {key} after the first data row")));
                }
                if slot.is_some_and(|old| old != v) {
                    return Err(err(line, format!("header key {key} given twice, differently")));
                }
                *slot = Some(v);
                continue;
            }
            // A data row: it needs the complete header first.
            if cycles.is_none() {
                return Err(err(
                    line,
                    "data row before the header line '# omega_unit = rad/m' or \
                     '# omega_unit = cycle/m'"
                        .into(),
                ));
            }
            if two_sided.is_none() {
                return Err(err(line, "data row before the header line '# sided = one' or '# sided = two'".into()));
            }
            let fields: Vec<&str> = t.split(',').map(str::trim).collect();
            let nums: Option<Vec<f64>> = if fields.len() == 2 {
                fields.iter().map(|x| x.parse::<f64>().ok().filter(|v| v.is_finite())).collect()
            } else {
                None
            };
            let Some(nums) = nums else {
                return Err(err(line, format!("expected two finite numbers 'spatial frequency, S', found '{t}'")));
            };
            let (n, sv) = (nums[0], nums[1]);
            if n <= 0.0 {
                return Err(err(line, format!("spatial frequency {n} is not allowed: must be > 0")));
            }
            if sv <= 0.0 {
                return Err(err(line, format!("S = {sv} is not allowed: must be > 0")));
            }
            let (w, mut sw) = if cycles == Some(true) { (2.0 * PI * n, sv / (2.0 * PI)) } else { (n, sv) };
            if two_sided == Some(true) {
                sw *= 2.0;
            }
            if let Some(&prev) = omega.last() {
                if w <= prev {
                    return Err(err(
                        line,
                        format!("spatial frequency {n} does not increase (strictly increasing required)"),
                    ));
                }
            }
            omega.push(w);
            s.push(sw);
        }
        if cycles.is_none() || two_sided.is_none() {
            let which = if cycles.is_none() {
                "'# omega_unit = rad/m' or '# omega_unit = cycle/m'"
            } else {
                "'# sided = one' or '# sided = two'"
            };
            return Err(err(1, format!("missing header line {which}")));
        }
        if omega.len() < 2 {
            return Err(err(last_line.max(1), format!("{} data row(s); at least 2 are needed", omega.len())));
        }
        Ok(TrackSpectrum::Tabulated { name: source_name.to_string(), omega, s })
    }

    /// Name for outputs: "german-low", "fra-6", or the tabulated spectrum's source name.
    pub fn name(&self) -> String {
        match self {
            TrackSpectrum::German { name, .. } => (*name).to_string(),
            TrackSpectrum::Fra { class, .. } => format!("fra-{class}"),
            TrackSpectrum::Tabulated { name, .. } => name.clone(),
        }
    }

    /// One-sided spatial PSD S(Ω) [m²/(rad/m)] at `omega` [rad/m], ignoring the band.
    /// Tabulated: log-log interpolation inside the table's range, 0 outside it. Non-positive Ω
    /// gives 0.
    pub fn spatial_psd(&self, omega: f64) -> f64 {
        if omega.is_nan() || omega <= 0.0 {
            return 0.0;
        }
        let w2 = omega * omega;
        match self {
            TrackSpectrum::German { a_v, omega_c, omega_r, .. } => {
                a_v * omega_c * omega_c / ((w2 + omega_r * omega_r) * (w2 + omega_c * omega_c))
            }
            TrackSpectrum::Fra { a_v, omega_c, .. } => 0.25 * a_v * omega_c * omega_c / (w2 * (w2 + omega_c * omega_c)),
            TrackSpectrum::Tabulated { omega: om, s, .. } => {
                if om.len() < 2 || s.len() != om.len() {
                    return 0.0;
                }
                let (first, last) = (om[0], om[om.len() - 1]);
                if omega < first || omega > last {
                    return 0.0;
                }
                // First index with om[i] > omega, clamped so that [i-1, i] is a segment.
                let i = om.partition_point(|&x| x <= omega).clamp(1, om.len() - 1);
                let (a, b) = (om[i - 1], om[i]);
                let k = (s[i] / s[i - 1]).ln() / (b / a).ln();
                s[i - 1] * (omega / a).powf(k)
            }
        }
    }

    /// Whether the spectrum is defined over `band`: always for a built-in spectrum; for a
    /// table, when its Ω range holds the band's (to a relative 1e-9).
    pub fn covers(&self, band: &WavelengthBand) -> bool {
        match self {
            TrackSpectrum::Tabulated { omega, .. } if !omega.is_empty() => {
                let (lo, hi) = band.omega_range();
                let (first, last) = (omega[0], omega[omega.len() - 1]);
                lo >= first * (1.0 - RANGE_SLACK) && hi <= last * (1.0 + RANGE_SLACK)
            }
            _ => true,
        }
    }

    /// Checks that the spectrum is defined over `band` (and that the band itself is valid).
    /// Built-in spectra are defined everywhere; a tabulated spectrum's table must cover the band
    /// (Ω range 2π/λ_max … 2π/λ_min), otherwise the error names both ranges. The profile rms
    /// over the band must be at most [`crate::limits::PROFILE_RMS_M`] (a table in the wrong
    /// units, or a value like 1e308, gave comfort indices of 1e36 with no error).
    pub fn check_band(&self, band: &WavelengthBand) -> Result<()> {
        let band = WavelengthBand::new(band.min_m, band.max_m)?;
        if let TrackSpectrum::Tabulated { name, omega, s } = self {
            if omega.len() < 2 || s.len() != omega.len() {
                return Err(Error::Unsupported(format!(
                    "tabulated spectrum '{name}' needs at least 2 rows of (omega, S) of equal length"
                )));
            }
            let (lo, hi) = band.omega_range();
            let (first, last) = (omega[0], omega[omega.len() - 1]);
            if !self.covers(&band) {
                return Err(Error::invalid(
                    "wavelength band",
                    format!("{} to {} m (Omega {:.6} to {:.6} rad/m)", band.min_m, band.max_m, lo, hi),
                    format!(
                        "a band inside the range of the table '{name}': wavelengths {:.6} to \
                         {:.6} m (Omega {:.6} to {:.6} rad/m)",
                        2.0 * PI / last,
                        2.0 * PI / first,
                        first,
                        last
                    ),
                ));
            }
        }
        let rms = self.variance(&band).sqrt();
        if rms.is_nan() || rms > crate::limits::PROFILE_RMS_M {
            // A table with values near f64::MAX overflows the integral (inf − inf = NaN): say so
            // rather than print "NaN m".
            let value = match self {
                TrackSpectrum::Tabulated { s, .. } if !rms.is_finite() => format!(
                    "too large to compute (the integral overflows; the table's largest S is {} m² per rad/m)",
                    crate::limits::num(s.iter().copied().fold(0.0, f64::max))
                ),
                _ => format!("{} m", crate::limits::num(rms)),
            };
            return Err(Error::invalid(
                format!("profile rms of track '{}' over wavelengths {} to {} m", self.name(), band.min_m, band.max_m),
                value,
                format!(
                    "at most {} m (a poor track has about 0.01 m; is S in m² per rad/m or per cycle/m, \
                     not mm²?)",
                    crate::limits::PROFILE_RMS_M
                ),
            ));
        }
        Ok(())
    }

    /// One-sided temporal PSD G_t(f) = (2π/v) S(2πf/v) [m²/Hz] at `f_hz` [Hz] for a vehicle at
    /// `speed_m_s` [m/s] (SPEC §2.1); zero outside the excited band [v/λ_max, v/λ_min] and for
    /// a non-positive speed.
    pub fn temporal_psd(&self, f_hz: f64, speed_m_s: f64, band: &WavelengthBand) -> f64 {
        if speed_m_s.is_nan() || speed_m_s <= 0.0 {
            return 0.0;
        }
        let (f_lo, f_hi) = band.freq_range_hz(speed_m_s);
        if f_hz.is_nan() || f_hz < f_lo || f_hz > f_hi {
            return 0.0;
        }
        let scale = 2.0 * PI / speed_m_s;
        scale * self.spatial_psd(scale * f_hz)
    }

    /// Speed limit [km/h] of an FRA class for passenger trains (class 1 … 6: 24, 48, 97, 129,
    /// 145, 177 km/h), above which the class is not defined (warn); `None` for other spectra.
    pub fn max_speed_kmh(&self) -> Option<f64> {
        match self {
            TrackSpectrum::Fra { class, .. } => FRA_MAX_SPEED_KMH.get(usize::from(*class).wrapping_sub(1)).copied(),
            _ => None,
        }
    }

    /// Profile variance ∫ S dΩ [m²] over `band` (the square of the profile rms), in closed form:
    /// partial fractions and arctan for German and FRA, the exact integral of the piecewise
    /// power law (log-log interpolation) for a tabulated spectrum (only the part of the band
    /// inside the table counts; see [`Self::check_band`]).
    pub fn variance(&self, band: &WavelengthBand) -> f64 {
        let (lo, hi) = band.omega_range();
        if lo.is_nan() || hi.is_nan() || lo >= hi {
            return 0.0;
        }
        match self {
            TrackSpectrum::German { a_v, omega_c, omega_r, .. } => {
                // 1/((x+r²)(x+c²)) = (1/(x+r²) − 1/(x+c²)) / (c² − r²), x = Ω².
                let (c, r) = (*omega_c, *omega_r);
                a_v * c * c / (c * c - r * r) * (atan_diff(lo / r, hi / r) / r - atan_diff(lo / c, hi / c) / c)
            }
            TrackSpectrum::Fra { a_v, omega_c, .. } => {
                // Ω_c²/(Ω²(Ω²+Ω_c²)) = 1/Ω² − 1/(Ω²+Ω_c²).
                let c = *omega_c;
                0.25 * a_v * ((hi - lo) / (lo * hi) - atan_diff(lo / c, hi / c) / c)
            }
            TrackSpectrum::Tabulated { omega, s, .. } => {
                let mut total = 0.0;
                for i in 1..omega.len().min(s.len()) {
                    let (a, b) = (omega[i - 1].max(lo), omega[i].min(hi));
                    if a >= b {
                        continue;
                    }
                    let k = (s[i] / s[i - 1]).ln() / (omega[i] / omega[i - 1]).ln();
                    let s_a = s[i - 1] * (a / omega[i - 1]).powf(k);
                    total += power_law_integral(a, b, s_a, k);
                }
                total
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn band(min: f64, max: f64) -> WavelengthBand {
        WavelengthBand::new(min, max).unwrap()
    }

    fn rms_mm(name: &str, b: &WavelengthBand) -> f64 {
        TrackSpectrum::named(name).unwrap().variance(b).sqrt() * 1e3
    }

    /// SPEC §2.2 profile rms values (one-sided). 5-digit values to 1e-4 relative, the 4-digit
    /// values of the 1.524–304.8 m band to 2e-4.
    #[test]
    fn profile_rms_matches_spec() {
        let cases = [
            ("german-low", 1.0, 150.0, 2.8649, 1e-4),
            ("german-high", 1.0, 150.0, 4.6887, 1e-4),
            ("fra-6", 1.0, 150.0, 4.3208, 1e-4),
            ("fra-5", 1.0, 150.0, 10.7413, 1e-4),
            ("german-low", 0.5, 80.0, 2.0740, 1e-4),
            ("german-high", 0.5, 80.0, 3.3944, 1e-4),
            ("fra-6", 1.524, 304.8, 6.287, 2e-4),
            ("fra-5", 1.524, 304.8, 15.628, 2e-4),
        ];
        for (name, lo, hi, want, tol) in cases {
            let got = rms_mm(name, &band(lo, hi));
            assert!((got / want - 1.0).abs() < tol, "{name} {lo}-{hi} m: {got} mm vs SPEC {want}");
        }
    }

    /// Closed-form variance against an independent numerical quadrature of S(Ω) (composite
    /// Simpson in ln Ω, 20 000 intervals), 1e-9 relative.
    #[test]
    fn closed_form_variance_equals_quadrature_of_spatial_psd() {
        let b = band(1.0, 150.0);
        for name in TrackSpectrum::KNOWN {
            let sp = TrackSpectrum::named(name).unwrap();
            let (lo, hi) = b.omega_range();
            let q = simpson_log(|w| sp.spatial_psd(w), lo, hi, 20_000);
            assert!((sp.variance(&b) / q - 1.0).abs() < 1e-9, "{name}");
        }
    }

    /// ∫ g(x) dx over [lo, hi] by composite Simpson in u = ln x (n even).
    fn simpson_log(g: impl Fn(f64) -> f64, lo: f64, hi: f64, n: usize) -> f64 {
        let (u0, u1) = (lo.ln(), hi.ln());
        let h = (u1 - u0) / n as f64;
        let mut sum = 0.0;
        for i in 0..=n {
            let u = if i == n { u1 } else { u0 + h * i as f64 };
            let x = u.exp();
            let w = if i == 0 || i == n {
                1.0
            } else if i % 2 == 1 {
                4.0
            } else {
                2.0
            };
            sum += w * g(x) * x;
        }
        sum * h / 3.0
    }

    /// SPEC §2.1 variance conservation: ∫ S dΩ = ∫ G_t df over the excited band, for the
    /// built-in spectra at two speeds and a tabulated spectrum, 1e-6 relative.
    #[test]
    fn variance_is_conserved_in_the_temporal_psd() {
        let b = WavelengthBand::default_band();
        let mut spectra: Vec<TrackSpectrum> =
            ["german-low", "fra-6"].iter().map(|n| TrackSpectrum::named(n).unwrap()).collect();
        spectra.push(german_low_table());
        for sp in &spectra {
            for v in [50.0, 83.3] {
                let (f_lo, f_hi) = b.freq_range_hz(v);
                let q = simpson_log(|f| sp.temporal_psd(f, v, &b), f_lo, f_hi, 20_000);
                let var = sp.variance(&b);
                assert!((q / var - 1.0).abs() < 1e-6, "{} at {v} m/s: {q} vs {var}", sp.name());
            }
        }
        // Zero outside the excited band (SPEC §2.1).
        let sp = &spectra[0];
        assert!(sp.temporal_psd(50.0 / 150.0 * 0.99, 50.0, &b).abs() < 1e-300);
        assert!(sp.temporal_psd(50.0 * 1.01, 50.0, &b).abs() < 1e-300);
        assert!(sp.temporal_psd(10.0, 50.0, &b) > 0.0);
    }

    /// german-low S_n two-sided in cycle/m from the SPEC §2.2 formula: S_n,two = S_Ω(2πn)·2π/2.
    fn german_low_csv() -> String {
        let (a, c, r) = (4.032e-7, 0.8246, 0.0206);
        let mut text = String::from("# a test table\n#sided = two\n#  omega_unit=cycle/m\n\n");
        let (n0, n1, m): (f64, f64, usize) = (1.0 / 200.0, 2.5, 3000);
        for i in 0..=m {
            let n = n0 * (n1 / n0).powf(i as f64 / m as f64);
            let w = 2.0 * PI * n;
            let s_omega = a * c * c / ((w * w + r * r) * (w * w + c * c));
            text.push_str(&format!("{n:.17e}, {:.17e}\n", s_omega * 2.0 * PI / 2.0));
        }
        text
    }

    fn german_low_table() -> TrackSpectrum {
        TrackSpectrum::from_csv_str(&german_low_csv(), "german-low.csv").unwrap()
    }

    /// A spectrum rougher than 1 m rms over the band is refused, naming the track, the band and
    /// the rms: german-low tabulated in mm² (10⁶ times S) gives 2.8649 mm × 1000 = 2.86 m over
    /// 1–150 m (SPEC §2.2); one row of 1e308 is far too rough, two overflow the integral. Every
    /// built-in passes over the widest band allowed (0.01–10 000 m; FRA class 1 there: 0.22 m,
    /// closed form 0.25 A_v/Ω_lo).
    #[test]
    fn a_spectrum_rougher_than_a_metre_rms_is_refused() {
        let b = WavelengthBand::default_band();
        german_low_table().check_band(&b).unwrap();
        let mm2 = TrackSpectrum::Tabulated {
            name: "mm2.csv".into(),
            omega: match german_low_table() {
                TrackSpectrum::Tabulated { omega, .. } => omega,
                _ => unreachable!(),
            },
            s: match german_low_table() {
                TrackSpectrum::Tabulated { s, .. } => s.iter().map(|x| x * 1e6).collect(),
                _ => unreachable!(),
            },
        };
        let e = mm2.check_band(&b).unwrap_err().to_string();
        assert!(e.starts_with("profile rms of track 'mm2.csv' over wavelengths 1 to 150 m = 2.86"), "{e}");
        assert!(e.contains("is not allowed: at most 1 m"), "{e}");
        let huge = "# omega_unit = rad/m\n# sided = one\n0.001,1e-3\n0.01,1e308\n10,1e-9\n100,1e-12\n";
        let e = TrackSpectrum::from_csv_str(huge, "huge.csv").unwrap().check_band(&b).unwrap_err().to_string();
        assert!(e.contains("track 'huge.csv'") && e.contains("at most 1 m"), "{e}");
        // Two rows of 1e308 overflow the integral itself (inf − inf): no "NaN m" in the message.
        let overflow = "# omega_unit = rad/m\n# sided = one\n0.01,1e308\n1,1e-6\n10,1e308\n";
        let e = TrackSpectrum::from_csv_str(overflow, "o.csv").unwrap().check_band(&b).unwrap_err().to_string();
        assert!(e.contains("too large to compute") && e.contains("largest S is 1e308") && !e.contains("NaN"), "{e}");
        let widest = band(0.01, 10_000.0);
        for name in ["german-low", "german-high", "fra-1", "fra-2", "fra-3", "fra-4", "fra-5", "fra-6"] {
            TrackSpectrum::named(name).unwrap().check_band(&widest).unwrap();
        }
        let fra1 = TrackSpectrum::named("fra-1").unwrap().variance(&widest).sqrt();
        let lo = 2.0 * PI / 10_000.0;
        assert!((fra1 / (0.25 * 1.2107e-4 / lo).sqrt() - 1.0).abs() < 0.01 && fra1 < 0.25, "{fra1}");
    }

    /// A tabulated copy of german-low (cycle/m, two-sided, dense log grid) converts back to the
    /// internal convention: the same variance over two bands (1e-3 relative) and the same S(Ω)
    /// between the nodes (log-log interpolation error of a 3000-node grid ≪ 1e-3).
    #[test]
    fn tabulated_german_low_reproduces_the_formula() {
        let tab = german_low_table();
        let ger = TrackSpectrum::named("german-low").unwrap();
        for b in [band(1.0, 150.0), band(0.5, 80.0)] {
            tab.check_band(&b).unwrap();
            let (vt, vg) = (tab.variance(&b), ger.variance(&b));
            assert!((vt / vg - 1.0).abs() < 1e-3, "{b:?}: {vt} vs {vg}");
        }
        for w in [0.05, 0.3, 1.0, 3.7, 8.0] {
            let (st, sg) = (tab.spatial_psd(w), ger.spatial_psd(w));
            assert!((st / sg - 1.0).abs() < 1e-3, "S({w}): {st} vs {sg}");
        }
        assert_eq!(tab.name(), "german-low.csv");
        assert!(tab.max_speed_kmh().is_none());
    }

    /// The exact power-law integral: a table with S ∝ Ω^k gives the closed form
    /// ∫ Ω^k dΩ = (b^{k+1} − a^{k+1})/(k+1), including k = −1 (ln b/a); 1e-12 relative.
    #[test]
    fn tabulated_power_law_integral_is_exact() {
        for k in [-3.0, -2.0, -1.0, -0.5, 0.0, 1.0] {
            let mut text = String::from("# omega_unit = rad/m\n# sided = one\n");
            for w in [0.01f64, 0.1, 1.0, 10.0] {
                text.push_str(&format!("{w}, {:.17e}\n", w.powf(k)));
            }
            let tab = TrackSpectrum::from_csv_str(&text, "power.csv").unwrap();
            let b = band(1.0, 150.0);
            let (lo, hi) = b.omega_range();
            let want = if (k + 1.0f64).abs() < 1e-12 {
                (hi / lo).ln()
            } else {
                (hi.powf(k + 1.0) - lo.powf(k + 1.0)) / (k + 1.0)
            };
            let got = tab.variance(&b);
            assert!((got / want - 1.0).abs() < 1e-12, "k = {k}: {got} vs {want}");
        }
    }

    fn parse_err_line(text: &str) -> (usize, String) {
        match TrackSpectrum::from_csv_str(text, "track.csv") {
            Err(Error::Parse { source_name, line, message }) => {
                assert_eq!(source_name, "track.csv");
                (line, message)
            }
            other => panic!("expected a parse error, got {other:?}"),
        }
    }

    /// Each refused CSV gives Error::Parse with the file name and the offending line.
    #[test]
    fn csv_errors_name_file_and_line() {
        let h = "# omega_unit = rad/m\n# sided = one\n";
        // Missing header keys (data row before the header is complete).
        let (line, msg) = parse_err_line("# sided = one\n0.1, 1e-6\n1.0, 1e-7\n");
        assert_eq!(line, 2);
        assert!(msg.contains("omega_unit") && msg.contains("cycle/m"), "{msg}");
        let (line, msg) = parse_err_line("# omega_unit = rad/m\n\n0.1, 1e-6\n");
        assert_eq!(line, 3);
        assert!(msg.contains("sided") && msg.contains("two"), "{msg}");
        let (line, _) = parse_err_line("# comment only\n");
        assert_eq!(line, 1);
        // Unknown unit value / sided value.
        let (line, msg) = parse_err_line("# comment\n# omega_unit = Hz\n# sided = one\n");
        assert_eq!(line, 2);
        assert!(msg.contains("rad/m or cycle/m"), "{msg}");
        let (line, _) = parse_err_line("# omega_unit = rad/m\n# sided = both\n");
        assert_eq!(line, 2);
        // A row that is not two numbers.
        assert_eq!(parse_err_line(&format!("{h}0.1, 1e-6\n0.2; 1e-7\n")).0, 4);
        assert_eq!(parse_err_line(&format!("{h}0.1, 1e-6, 3\n")).0, 3);
        assert_eq!(parse_err_line(&format!("{h}0.1, abc\n")).0, 3);
        assert_eq!(parse_err_line(&format!("{h}0.1, inf\n")).0, 3);
        // Non-increasing frequencies.
        let (line, msg) = parse_err_line(&format!("{h}0.1, 1e-6\n0.2, 1e-7\n\n0.2, 1e-8\n"));
        assert_eq!(line, 6);
        assert!(msg.contains("increas"), "{msg}");
        assert_eq!(parse_err_line(&format!("{h}0.1, 1e-6\n0.05, 1e-7\n")).0, 4);
        // Non-positive S or frequency.
        assert_eq!(parse_err_line(&format!("{h}0.1, 1e-6\n0.2, 0\n")).0, 4);
        assert_eq!(parse_err_line(&format!("{h}0.1, -1e-6\n")).0, 3);
        assert_eq!(parse_err_line(&format!("{h}0, 1e-6\n0.2, 1e-7\n")).0, 3);
        // Fewer than two rows: the last line.
        let (line, msg) = parse_err_line(&format!("{h}0.1, 1e-6\n"));
        assert_eq!(line, 3);
        assert!(msg.contains("at least 2"), "{msg}");
    }

    /// Unit conversions of SPEC §2.2: cycle/m → Ω = 2πn, S_Ω = S_n/2π; two-sided → × 2.
    #[test]
    fn csv_units_convert_to_the_internal_convention() {
        let text = "# omega_unit = cycle/m\n# sided = two\n0.1, 2.0\n1.0, 4.0\n";
        let TrackSpectrum::Tabulated { omega, s, .. } = TrackSpectrum::from_csv_str(text, "t.csv").unwrap() else {
            panic!("not tabulated")
        };
        assert!((omega[0] - 0.2 * PI).abs() < 1e-15 && (omega[1] - 2.0 * PI).abs() < 1e-14);
        assert!((s[0] - 2.0 / PI).abs() < 1e-15 && (s[1] - 4.0 / PI).abs() < 1e-15);
    }

    /// A band outside the table is refused with both ranges in the message; a band inside it
    /// passes.
    #[test]
    fn band_outside_the_table_is_refused() {
        let text = "# omega_unit = rad/m\n# sided = one\n0.1, 1e-5\n3.0, 1e-8\n";
        let tab = TrackSpectrum::from_csv_str(text, "short.csv").unwrap();
        tab.check_band(&band(2.5, 60.0)).unwrap();
        let e = tab.check_band(&WavelengthBand::default_band()).unwrap_err();
        let Error::InvalidParameter { name, value, allowed } = &e else { panic!("{e:?}") };
        assert_eq!(name, "wavelength band");
        assert!(value.contains("1 to 150 m") && value.contains("rad/m"), "{value}");
        assert!(allowed.contains("short.csv") && allowed.contains("2.094395 to 62.831853 m"));
        assert!(allowed.contains("0.100000 to 3.000000 rad/m"), "{allowed}");
        // Built-in spectra accept any valid band.
        TrackSpectrum::named("german-low").unwrap().check_band(&band(0.1, 1000.0)).unwrap();
    }

    /// Band validation, ranges (SPEC §2.1: Ω = 2π/λ, f = v/λ) and the default band.
    #[test]
    fn wavelength_band_validation_and_ranges() {
        for (lo, hi) in [(0.0, 150.0), (-1.0, 150.0), (150.0, 1.0), (5.0, 5.0), (1.0, f64::INFINITY), (f64::NAN, 2.0)] {
            let e = WavelengthBand::new(lo, hi).unwrap_err();
            assert!(matches!(&e, Error::InvalidParameter { name, .. } if name == "wavelength band"));
        }
        let b = WavelengthBand::default_band();
        assert_eq!(b, band(1.0, 150.0));
        let (w0, w1) = b.omega_range();
        assert!((w0 - 2.0 * PI / 150.0).abs() < 1e-15 && (w1 - 2.0 * PI).abs() < 1e-15);
        let (f0, f1) = b.freq_range_hz(75.0);
        assert!((f0 - 0.5).abs() < 1e-15 && (f1 - 75.0).abs() < 1e-15);
        let invalid = WavelengthBand { min_m: 10.0, max_m: 1.0 };
        assert!(TrackSpectrum::named("fra-6").unwrap().check_band(&invalid).is_err());
    }

    /// Names, the unknown-name error and the FRA speed limits (15 … 110 mph in km/h).
    #[test]
    fn names_and_speed_limits() {
        for name in TrackSpectrum::KNOWN {
            assert_eq!(TrackSpectrum::named(name).unwrap().name(), *name);
        }
        assert_eq!(TrackSpectrum::named("German-Low").unwrap().name(), "german-low");
        for bad in ["fra-0", "fra-7", "german", ""] {
            let e = TrackSpectrum::named(bad).unwrap_err();
            let Error::UnknownName { kind, known, .. } = &e else { panic!("{e:?}") };
            assert_eq!(kind, "track");
            assert!(known.contains("german-low") && known.contains("fra-6") && known.contains("CSV"));
        }
        let limits = [24.0, 48.0, 97.0, 129.0, 145.0, 177.0];
        let mph = [15.0, 30.0, 60.0, 80.0, 90.0, 110.0];
        for (c, (&kmh, &m)) in limits.iter().zip(&mph).enumerate() {
            let sp = TrackSpectrum::named(&format!("fra-{}", c + 1)).unwrap();
            let got = sp.max_speed_kmh().unwrap();
            assert!((got - kmh).abs() < 1e-12);
            assert!((got - m * 1.609344).abs() < 0.5, "class {}: {got} vs {m} mph", c + 1);
        }
        assert!(TrackSpectrum::named("german-high").unwrap().max_speed_kmh().is_none());
    }
}
