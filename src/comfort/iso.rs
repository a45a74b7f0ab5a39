//! ISO 2631-1 and EN 12299 frequency weightings (SPEC §3.2): Wk (ISO 2631-1 vertical), Wb (EN
//! 12299 set) and Wd (horizontal), each stated once as the rational function
//! W(s) = H_h H_l H_t H_s of s [rad/s] and evaluated on the jω axis; plus the ISO 2631-1
//! comfort-reaction labels (SPEC §3.2) and the EN 12299 N_MV comfort scale (SPEC §3.3).

use crate::comfort::filter::Rational;
use std::f64::consts::{PI, SQRT_2};

/// Frequency band of the ISO / EN weighted integrals (SPEC §3.2), [Hz]: (0.4, 100).
/// ISO 2631-1 evaluates 0.5–80 Hz; the band-limiting filters make the difference ≤ 0.2 %.
pub const ISO_BAND_HZ: (f64, f64) = (0.4, 100.0);

/// A frequency weighting of ISO 2631-1 / EN 12299 (SPEC §3.2 parameter table).
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Weighting {
    /// Wk: ISO 2631-1 vertical comfort weighting.
    Wk,
    /// Wb: the EN 12299 vertical weighting set (K = 1.024).
    Wb,
    /// Wd: horizontal weighting (no upward step H_s), for completeness.
    Wd,
}

/// Parameters of one weighting: frequencies [Hz], quality factors [1], gain K [1].
struct Params {
    f1: f64,
    f2: f64,
    f3: f64,
    f4: f64,
    q4: f64,
    /// (f5, Q5, f6, Q6, K) of the upward step H_s; `None` for Wd.
    step: Option<(f64, f64, f64, f64, f64)>,
}

impl Weighting {
    /// Short name as in the standards: "Wk", "Wb", "Wd".
    pub fn name(self) -> &'static str {
        match self {
            Weighting::Wk => "Wk",
            Weighting::Wb => "Wb",
            Weighting::Wd => "Wd",
        }
    }

    fn params(self) -> Params {
        match self {
            Weighting::Wk => {
                Params { f1: 0.4, f2: 100.0, f3: 12.5, f4: 12.5, q4: 0.63, step: Some((2.37, 0.91, 3.35, 0.91, 1.0)) }
            }
            Weighting::Wb => {
                Params { f1: 0.4, f2: 100.0, f3: 16.0, f4: 16.0, q4: 0.63, step: Some((2.5, 0.80, 4.0, 0.80, 1.024)) }
            }
            Weighting::Wd => Params { f1: 0.4, f2: 100.0, f3: 2.0, f4: 2.0, q4: 0.63, step: None },
        }
    }

    /// The weighting W(s) = H_h H_l H_t H_s (SPEC §3.2) as a rational function of s [rad/s]
    /// (Wd without H_s):
    ///
    /// * H_h = s² / (s² + √2 ω1 s + ω1²), high-pass band limit;
    /// * H_l = 1 / (1 + √2 s/ω2 + (s/ω2)²), low-pass band limit;
    /// * H_t = (1 + s/ω3) / (1 + s/(Q4 ω4) + (s/ω4)²), acceleration–velocity transition;
    /// * H_s = K (ω5/ω6)² (1 + s/(Q5 ω5) + (s/ω5)²) / (1 + s/(Q6 ω6) + (s/ω6)²), upward step.
    ///
    /// Proper (numerator degree ≤ denominator degree) and stable; it is realised as a
    /// state-space filter for time signals.
    pub fn rational(self) -> Rational {
        let p = self.params();
        let w = |f: f64| 2.0 * PI * f;
        let (w1, w2, w3, w4) = (w(p.f1), w(p.f2), w(p.f3), w(p.f4));
        let hh = Rational { num: vec![0.0, 0.0, 1.0], den: vec![w1 * w1, SQRT_2 * w1, 1.0] };
        let hl = Rational { num: vec![1.0], den: vec![1.0, SQRT_2 / w2, 1.0 / (w2 * w2)] };
        let ht = Rational { num: vec![1.0, 1.0 / w3], den: vec![1.0, 1.0 / (p.q4 * w4), 1.0 / (w4 * w4)] };
        let mut h = hh.mul(&hl).mul(&ht);
        if let Some((f5, q5, f6, q6, k)) = p.step {
            let (w5, w6) = (w(f5), w(f6));
            let g = k * (w5 / w6) * (w5 / w6);
            let hs = Rational {
                num: vec![g, g / (q5 * w5), g / (w5 * w5)],
                den: vec![1.0, 1.0 / (q6 * w6), 1.0 / (w6 * w6)],
            };
            h = h.mul(&hs);
        }
        h
    }

    /// |W(j2πf)| [1] at frequency `f_hz` [Hz], evaluated factor by factor (each factor is a
    /// ratio of polynomials of degree ≤ 2, so no cancellation at low or high frequency).
    pub fn magnitude(self, f_hz: f64) -> f64 {
        self.magnitude_squared(f_hz).sqrt()
    }

    /// |W(j2πf)|² [1] at frequency `f_hz` [Hz]: the factor the one-sided acceleration PSD is
    /// multiplied by in the weighted integral a_w² = ∫ |W|² G_a df.
    pub fn magnitude_squared(self, f_hz: f64) -> f64 {
        let p = self.params();
        let x = 2.0 * PI * f_hz; // ω [rad/s]
                                 // |1 + j x/(Q w) + (j x/w)²|² = (1 − (x/w)²)² + (x/(Q w))²
        let quad = |w: f64, q: f64| {
            let r = x / w;
            let re = 1.0 - r * r;
            let im = r / q;
            re * re + im * im
        };
        // H_h = 1 / (1 + √2 ω1/p + (ω1/p)²) = (p/ω1)² / ((p/ω1)² + √2 p/ω1 + 1).
        let r1 = x / p.f1 / (2.0 * PI);
        let hh = r1.powi(4) / quad(2.0 * PI * p.f1, 1.0 / SQRT_2);
        let hl = 1.0 / quad(2.0 * PI * p.f2, 1.0 / SQRT_2);
        let r3 = x / (2.0 * PI * p.f3);
        let ht = (1.0 + r3 * r3) / quad(2.0 * PI * p.f4, p.q4);
        let hs = match p.step {
            Some((f5, q5, f6, q6, k)) => {
                let g = k * (f5 / f6) * (f5 / f6);
                g * g * quad(2.0 * PI * f5, q5) / quad(2.0 * PI * f6, q6)
            }
            None => 1.0,
        };
        hh * hl * ht * hs
    }
}

/// ISO 2631-1 comfort reaction for a weighted rms acceleration `aw_m_s2` [m/s²] (SPEC §3.2):
/// the highest label whose lower threshold a_w reaches (< 0.315 "not uncomfortable", then 0.315,
/// 0.5, 0.8, 1.25, 2 m/s²). NaN gives "undefined".
pub fn iso_comfort_label(aw_m_s2: f64) -> &'static str {
    const SCALE: [(f64, &str); 5] = [
        (2.0, "extremely uncomfortable"),
        (1.25, "very uncomfortable"),
        (0.8, "uncomfortable"),
        (0.5, "fairly uncomfortable"),
        (0.315, "a little uncomfortable"),
    ];
    if aw_m_s2.is_nan() {
        return "undefined";
    }
    SCALE.iter().find(|&&(lo, _)| aw_m_s2 >= lo).map_or("not uncomfortable", |&(_, l)| l)
}

/// EN 12299 comfort scale for an N_MV value `n` [1] (SPEC §3.3), lower bounds inclusive:
/// < 1 "very comfortable", [1, 2) "comfortable", [2, 4) "medium", [4, 5) "uncomfortable",
/// ≥ 5 "very uncomfortable". NaN gives "undefined".
pub fn nmv_label(n: f64) -> &'static str {
    const SCALE: [(f64, &str); 4] =
        [(5.0, "very uncomfortable"), (4.0, "uncomfortable"), (2.0, "medium"), (1.0, "comfortable")];
    if n.is_nan() {
        return "undefined";
    }
    SCALE.iter().find(|&&(lo, _)| n >= lo).map_or("very comfortable", |&(_, l)| l)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Exact band centres f = 10^(n/10) Hz of SPEC §3.2's table.
    const N: [i32; 8] = [-3, 0, 3, 6, 9, 12, 15, 19];

    fn check_table(w: Weighting, want: [f64; 8]) {
        for (n, want) in N.iter().zip(want) {
            let f = 10f64.powf(*n as f64 / 10.0);
            let got = w.magnitude(f);
            // The table is a 4-decimal rounding of the formula (SPEC's 5e-4 is met with margin).
            assert!((got - want).abs() <= 5.1e-5, "{} at {f} Hz: {got} vs SPEC {want}", w.name());
        }
    }

    /// SPEC §3.2 |Wk| table at the exact band centres, to its 4-decimal rounding.
    #[test]
    fn wk_matches_spec_table() {
        check_table(Weighting::Wk, [0.4188, 0.4825, 0.5308, 0.9648, 1.0374, 0.7743, 0.4031, 0.1339]);
    }

    /// SPEC §3.2 |Wb| (EN 12299) table at the exact band centres, to its 4-decimal rounding.
    #[test]
    fn wb_matches_spec_table() {
        check_table(Weighting::Wb, [0.3359, 0.3911, 0.4362, 0.8183, 1.0557, 0.9227, 0.5288, 0.1760]);
    }

    /// The factored magnitude and the expanded rational function are the same function
    /// (closed-form identity), for all three weightings, 0.01–1000 Hz.
    #[test]
    fn magnitude_equals_rational_magnitude() {
        for w in [Weighting::Wk, Weighting::Wb, Weighting::Wd] {
            let h = w.rational();
            assert!(h.num.len() <= h.den.len(), "{} proper", w.name());
            for i in 0..=500 {
                let f = 0.01 * 10f64.powf(i as f64 / 100.0);
                let (a, b) = (w.magnitude(f), h.magnitude_at_hz(f));
                assert!((a / b - 1.0).abs() < 1e-10, "{} at {f} Hz: {a} vs {b}", w.name());
            }
        }
    }

    /// Wd closed form: at f3 = f4 = 2 Hz, H_t = (1 + j) / (j/0.63), |H_t| = 0.63·√2; the band
    /// limits at 2 Hz give |H_h| = 1/√(1 + (0.2)⁴), |H_l| = 1/√(1 + (0.02)⁴).
    #[test]
    fn wd_has_its_closed_form_at_two_hz() {
        let want = 0.63 * SQRT_2 / (1.0 + 0.2f64.powi(4)).sqrt() / (1.0 + 0.02f64.powi(4)).sqrt();
        assert!((Weighting::Wd.magnitude(2.0) - want).abs() < 1e-12);
    }

    /// Names and serde spelling (lowercase, as in TOML configs).
    #[test]
    fn names_and_serde() {
        assert_eq!(Weighting::Wk.name(), "Wk");
        assert_eq!(Weighting::Wb.name(), "Wb");
        assert_eq!(Weighting::Wd.name(), "Wd");
        assert_eq!(serde_json::to_string(&Weighting::Wb).unwrap(), "\"wb\"");
        let w: Weighting = serde_json::from_str("\"wk\"").unwrap();
        assert_eq!(w, Weighting::Wk);
    }

    /// SPEC §3.2 comfort reactions at their thresholds.
    #[test]
    fn iso_labels_at_boundaries() {
        assert_eq!(iso_comfort_label(0.1), "not uncomfortable");
        assert_eq!(iso_comfort_label(0.3149), "not uncomfortable");
        assert_eq!(iso_comfort_label(0.315), "a little uncomfortable");
        assert_eq!(iso_comfort_label(0.5), "fairly uncomfortable");
        assert_eq!(iso_comfort_label(0.79), "fairly uncomfortable");
        assert_eq!(iso_comfort_label(0.8), "uncomfortable");
        assert_eq!(iso_comfort_label(1.25), "very uncomfortable");
        assert_eq!(iso_comfort_label(1.99), "very uncomfortable");
        assert_eq!(iso_comfort_label(2.0), "extremely uncomfortable");
        assert_eq!(iso_comfort_label(f64::NAN), "undefined");
    }

    /// SPEC §3.3 N_MV scale at its thresholds.
    #[test]
    fn nmv_labels_at_boundaries() {
        assert_eq!(nmv_label(0.5), "very comfortable");
        assert_eq!(nmv_label(0.999), "very comfortable");
        assert_eq!(nmv_label(1.0), "comfortable");
        assert_eq!(nmv_label(2.0), "medium");
        assert_eq!(nmv_label(3.99), "medium");
        assert_eq!(nmv_label(4.0), "uncomfortable");
        assert_eq!(nmv_label(5.0), "very uncomfortable");
        assert_eq!(nmv_label(f64::NAN), "undefined");
    }
}
