//! Sperling ride comfort index W_z (SPEC §3.1): Sperling's law for one harmonic, the smooth
//! vertical weighting B_v(f) (as a closed-form magnitude and as a causal rational filter), the
//! W_z formula applied to a (weighted) rms acceleration, the Sperling perception scale and the
//! GB 5599 ride-quality grades. Integration over spectra and time signals lives elsewhere; this
//! file owns the constants and the scales.

use crate::comfort::filter::Rational;

/// Frequency band of the Sperling weighting integrals (SPEC §3.1), [Hz]: (0.5, 30).
pub const SPERLING_BAND_HZ: (f64, f64) = (0.5, 30.0);

/// Overall gain of the B_v weighting (SPEC §3.1) [1].
const BV_GAIN: f64 = 0.588;
/// Numerator of B_v in p = j f (f in Hz), ascending powers: N = 1.3824 p + 0.25 p².
const BV_NUM: [f64; 3] = [0.0, 1.3824, 0.25];
/// Denominator of B_v in p = j f, ascending powers: D = 1 + 1.563 p + 0.2777 p² + 0.0368 p³.
const BV_DEN: [f64; 4] = [1.0, 1.563, 0.2777, 0.0368];

/// Squared vertical Sperling weighting B_v(f)² [1] at frequency `f_hz` [Hz] (SPEC §3.1):
///
/// B_v² = 0.588² (1.3824² f² + (0.25 f²)²) / ((1 − 0.2777 f²)² + (1.563 f − 0.0368 f³)²).
///
/// SPEC writes the numerator coefficient as 1.911, the rounding of 1.3824² = 1.91102976; the
/// exact square is used so that the closed form and [`bv_filter`] are the same function (the
/// two differ by less than 1e-5 relative). The weighting uses 0.2777 (some codes write 0.277).
/// It is even in f; `bv_squared(0) = 0`.
pub fn bv_squared(f_hz: f64) -> f64 {
    let f = f_hz;
    let f2 = f * f;
    let n1 = BV_NUM[1] * f;
    let n2 = BV_NUM[2] * f2;
    let d_re = BV_DEN[0] - BV_DEN[2] * f2;
    let d_im = BV_DEN[1] * f - BV_DEN[3] * f2 * f;
    BV_GAIN * BV_GAIN * (n1 * n1 + n2 * n2) / (d_re * d_re + d_im * d_im)
}

/// Vertical Sperling weighting B_v(f) [1] at frequency `f_hz` [Hz] (SPEC §3.1), the square root
/// of [`bv_squared`]. Maximum ≈ 0.79 near 5–6 Hz; B_v(1 Hz) ≈ 0.489.
pub fn bv(f_hz: f64) -> f64 {
    bv_squared(f_hz).sqrt()
}

/// B_v as a causal, stable rational filter in s [rad/s] (SPEC §3.1):
/// H(s) = 0.588 N(s/2π) / D(s/2π), so that `bv_filter().magnitude_at_hz(f) == bv(f)`.
/// D is Hurwitz (1.563 · 0.2777 > 0.0368), N has a zero at s = 0 (no response to a constant).
pub fn bv_filter() -> Rational {
    let num = BV_NUM.iter().map(|&c| BV_GAIN * c).collect();
    Rational { num, den: BV_DEN.to_vec() }.scaled_variable(2.0 * std::f64::consts::PI)
}

/// Comfort correction F(f) [1] of Sperling's law, vertical direction (SPEC §3.1), at `f_hz` [Hz]:
/// 0.325 f² below 5.9 Hz, 400 / f² for 5.9 ≤ f < 20 Hz, 1 from 20 Hz.
///
/// SPEC defines the first branch from 0.5 Hz; it is extended down to 0 Hz here (callers limit
/// themselves to the Sperling band). Non-positive or NaN `f_hz` gives 0.
pub fn comfort_correction(f_hz: f64) -> f64 {
    if f_hz.is_nan() || f_hz <= 0.0 {
        0.0
    } else if f_hz < 5.9 {
        0.325 * f_hz * f_hz
    } else if f_hz < 20.0 {
        400.0 / (f_hz * f_hz)
    } else {
        1.0
    }
}

/// Sperling's law for one harmonic (SPEC §3.1): W = 0.896 (a³ F(f) / f)^(1/10), with
/// `a_peak_m_s2` the **peak** amplitude [m/s²] (converted to cm/s² inside) and `f_hz` [Hz].
///
/// Returns 0 for a zero amplitude or a non-positive frequency (no contribution); the sign of
/// the amplitude is ignored.
pub fn sperling_law(f_hz: f64, a_peak_m_s2: f64) -> f64 {
    if f_hz.is_nan() || f_hz <= 0.0 {
        return 0.0;
    }
    let a_cm = 100.0 * a_peak_m_s2.abs();
    0.896 * (a_cm * a_cm * a_cm * comfort_correction(f_hz) / f_hz).powf(0.1)
}

/// W_z = 4.42 · a^0.3 [1] from an rms acceleration `a_m_s2` [m/s²] (SPEC §3.1).
///
/// With the B_v-weighted rms this is the PSD / time-domain form `wz`; with the unweighted rms it
/// is the seed paper's corrected equation (1), `wz-seed`. The literal 4.42 (≈ (100·√2)^0.3) is
/// used, as in the paper. `a_m_s2` is an rms, so ≥ 0; a NaN propagates.
pub fn wz_from_rms(a_m_s2: f64) -> f64 {
    4.42 * a_m_s2.powf(0.3)
}

/// [`wz_from_rms`] of each of several rms values [m/s²], with the same bits (the powers through
/// [`super::pow::pow_each`], in vector lanes where the CPU allows).
pub fn wz_from_rms_each<const N: usize>(a_m_s2: [f64; N]) -> [f64; N] {
    super::pow::pow_each(a_m_s2, 0.3).map(|p| 4.42 * p)
}

/// Sperling perception scale (SPEC §3.1): the label of the highest scale entry ≤ `w`.
/// Below 1 (no entry) the label is "not noticeable"; NaN gives "undefined".
pub fn sperling_scale_label(w: f64) -> &'static str {
    const SCALE: [(f64, &str); 7] = [
        (4.0, "extremely unpleasant, prolonged exposure harmful"),
        (3.5, "extremely irregular, unpleasant"),
        (3.25, "very irregular"),
        (3.0, "strong, irregular, still tolerable"),
        (2.5, "more pronounced but not unpleasant"),
        (2.0, "clearly noticeable"),
        (1.0, "just noticeable"),
    ];
    if w.is_nan() {
        return "undefined";
    }
    SCALE.iter().find(|&&(lo, _)| w >= lo).map_or("not noticeable", |&(_, label)| label)
}

/// Vehicle ride-quality grade of a passenger car (GB 5599 practice, SPEC §3.1):
/// W ≤ 2.5 "excellent", ≤ 2.75 "good", ≤ 3.0 "acceptable", above (or NaN) "not acceptable".
pub fn ride_quality_grade(w: f64) -> &'static str {
    if w <= 2.5 {
        "excellent"
    } else if w <= 2.75 {
        "good"
    } else if w <= 3.0 {
        "acceptable"
    } else {
        "not acceptable"
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// SPEC §3.1 reference table of B_v(f). The table has 4 decimals (rounding ±5e-5, which
    /// also covers the 1.911 vs 1.3824² numerator, < 1e-5 here).
    #[test]
    fn bv_matches_spec_table() {
        let table = [
            (0.5, 0.3366),
            (1.0, 0.4892),
            (2.0, 0.6101),
            (4.0, 0.7717),
            (6.0, 0.7900),
            (8.0, 0.6378),
            (10.0, 0.4922),
            (15.0, 0.2987),
            (20.0, 0.2139),
        ];
        for (f, want) in table {
            let got = bv(f);
            // The table is a 4-decimal rounding of the formula (SPEC's 5e-4 is met with margin).
            assert!((got - want).abs() <= 5.1e-5, "B_v({f}) = {got}, SPEC {want} (rounding)");
        }
    }

    /// SPEC §3.1 writes the numerator with 1.911 ≈ 1.3824²: the literal form agrees to 1e-5 rel.
    #[test]
    fn bv_agrees_with_the_literal_spec_formula() {
        for i in 1..=300 {
            let f = 0.1 * i as f64;
            let f2 = f * f;
            let lit = 0.588
                * ((1.911 * f2 + (0.25 * f2).powi(2))
                    / ((1.0 - 0.2777 * f2).powi(2) + (1.563 * f - 0.0368 * f2 * f).powi(2)))
                .sqrt();
            assert!((bv(f) / lit - 1.0).abs() < 1e-5, "f = {f}");
        }
    }

    /// Closed-form identity: |H(j2πf)| of the causal filter is B_v(f) (SPEC §3.1).
    #[test]
    fn bv_filter_magnitude_equals_bv() {
        let h = bv_filter();
        for i in 0..=400 {
            let f = 0.05 * 10f64.powf(i as f64 / 100.0); // 0.05 … 500 Hz
            let (a, b) = (h.magnitude_at_hz(f), bv(f));
            assert!((a / b - 1.0).abs() < 1e-12, "f = {f}: {a} vs {b}");
        }
        // Causal and proper: numerator degree 2 < denominator degree 3, zero at s = 0.
        assert_eq!(h.num.len(), 3);
        assert_eq!(h.den.len(), 4);
        assert!(h.num[0].abs() < 1e-300);
    }

    /// SPEC §3.1 single sinusoids (peak A): Sperling's law 1.598 / 2.381 / 3.041; PSD form with
    /// a_w = B_v(f) · A / √2 (rms of a weighted sine) 1.611 / 2.393 / 3.039. Tolerance 1e-3.
    #[test]
    fn single_sinusoids_match_spec() {
        let cases = [(1.0, 0.10, 1.598, 1.611), (2.0, 0.30, 2.381, 2.393), (5.0, 0.50, 3.041, 3.039)];
        for (f, a, law, psd) in cases {
            let w_law = sperling_law(f, a);
            assert!((w_law - law).abs() < 1e-3, "law at {f} Hz: {w_law} vs {law}");
            let w_psd = wz_from_rms(bv(f) * a / std::f64::consts::SQRT_2);
            assert!((w_psd - psd).abs() < 1e-3, "PSD form at {f} Hz: {w_psd} vs {psd}");
        }
        // SPEC §3.1 Sperling's law at 1 Hz, a = 10 cm/s², F = 0.325, by hand:
        // 0.896 · (10³ · 0.325)^0.1 = 0.896 · 325^0.1 = 1.5977041 (a in cm/s², not m/s²).
        assert!((sperling_law(1.0, 0.1) - 1.5977041).abs() < 1e-7);
        // SPEC §3.1 seed form: 4.42 · 0.0582^0.3 = 1.883.
        assert!((wz_from_rms(0.0582) - 1.883).abs() < 1e-3);
        assert!(sperling_law(1.0, 0.0).abs() < 1e-300);
        assert!(sperling_law(0.0, 1.0).abs() < 1e-300);
    }

    /// SPEC §3.1 comfort correction branches and their boundaries.
    #[test]
    fn comfort_correction_branches() {
        assert!((comfort_correction(1.0) - 0.325).abs() < 1e-15);
        // By hand: 0.325 · 5² = 8.125; 400 / 5.9² = 400 / 34.81 = 11.4909509.
        assert!((comfort_correction(5.0) - 8.125).abs() < 1e-12);
        assert!((comfort_correction(5.9) - 11.4909509).abs() < 1e-7);
        assert!((comfort_correction(10.0) - 4.0).abs() < 1e-12);
        assert!((comfort_correction(20.0) - 1.0).abs() < 1e-15);
        assert!((comfort_correction(50.0) - 1.0).abs() < 1e-15);
        assert!(comfort_correction(-1.0).abs() < 1e-300);
    }

    /// SPEC §3.1 scale: the highest entry ≤ W, checked at and just below each boundary.
    #[test]
    fn scale_labels_at_boundaries() {
        assert_eq!(sperling_scale_label(0.5), "not noticeable");
        assert_eq!(sperling_scale_label(0.999), "not noticeable");
        assert_eq!(sperling_scale_label(1.0), "just noticeable");
        assert_eq!(sperling_scale_label(1.999), "just noticeable");
        assert_eq!(sperling_scale_label(2.0), "clearly noticeable");
        assert_eq!(sperling_scale_label(2.5), "more pronounced but not unpleasant");
        assert_eq!(sperling_scale_label(2.999), "more pronounced but not unpleasant");
        assert_eq!(sperling_scale_label(3.0), "strong, irregular, still tolerable");
        assert_eq!(sperling_scale_label(3.25), "very irregular");
        assert_eq!(sperling_scale_label(3.49), "very irregular");
        assert_eq!(sperling_scale_label(3.5), "extremely irregular, unpleasant");
        assert_eq!(sperling_scale_label(4.0), "extremely unpleasant, prolonged exposure harmful");
        assert_eq!(sperling_scale_label(9.0), "extremely unpleasant, prolonged exposure harmful");
        assert_eq!(sperling_scale_label(f64::NAN), "undefined");
    }

    /// GB 5599 grades (SPEC §3.1): the thresholds are inclusive upper limits.
    #[test]
    fn ride_quality_grades_at_boundaries() {
        assert_eq!(ride_quality_grade(1.8), "excellent");
        assert_eq!(ride_quality_grade(2.5), "excellent");
        assert_eq!(ride_quality_grade(2.5001), "good");
        assert_eq!(ride_quality_grade(2.75), "good");
        assert_eq!(ride_quality_grade(2.7501), "acceptable");
        assert_eq!(ride_quality_grade(3.0), "acceptable");
        assert_eq!(ride_quality_grade(3.0001), "not acceptable");
        assert_eq!(ride_quality_grade(f64::NAN), "not acceptable");
    }
}
