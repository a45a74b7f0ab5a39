//! Suspension elements of SPEC §10, as complex element stiffnesses: a damper on rubber end bushes
//! (a series stiffness k_s with the dashpot c: a Maxwell branch) and the three-parameter (Zener)
//! air spring (static stiffness k_2z in parallel with a reservoir stiffness k_2r in series with
//! the orifice damping c_2r). Linear and exact in the frequency domain (ω in rad/s):
//!
//! ```text
//! M(c, k_s; ω) = jω c k_s / (k_s + jω c)          (k_s absent or ∞: jω c)
//! z_1(ω) = k_1z + M(c_1z, k_1s)                    primary element, per wheelset
//! z_2(ω) = k_2z + M(c_2z, k_2s) + M(c_2r, k_2r)    secondary element, per bogie
//! ```
//!
//! This file owns the element data ([`ElementOptions`]), its validation and warnings, and the
//! complex stiffnesses; the model layers that use them (frequency domain, time domain with one
//! extra first-order state per series branch, modes) build on these functions.

use crate::error::{Error, Result};
use num_complex::Complex64;

/// The optional element data of SPEC §10, per element, SI; `None` = absent (an ideal dashpot, no
/// reservoir branch).
#[derive(Debug, Clone, Copy, PartialEq, Default, serde::Serialize, serde::Deserialize)]
pub struct ElementOptions {
    /// Series (end-bush) stiffness of each primary damper [N/m].
    pub k1s: Option<f64>,
    /// Series (end-bush) stiffness of each secondary damper [N/m].
    pub k2s: Option<f64>,
    /// Air-spring reservoir (volume) stiffness per bogie [N/m]; with `c2r`.
    pub k2r: Option<f64>,
    /// Air-spring orifice damping per bogie [N·s/m]; with `k2r`.
    pub c2r: Option<f64>,
}

/// A series stiffness below this multiple of its stage's parallel stiffness draws a warning
/// (SPEC §10: a soft bush makes the damper ineffective).
pub const SOFT_BUSH_RATIO: f64 = 10.0;

impl ElementOptions {
    /// The elements in words: "ideal dampers", or what is present ("suspension elements:
    /// secondary damper end stiffness k2s 5.000e6 N/m, …"), as the reports give them.
    pub fn describe(&self) -> String {
        if self.is_ideal() {
            return "ideal dampers".into();
        }
        let mut parts = Vec::new();
        if let Some(k) = self.k1s {
            parts.push(format!("primary damper end stiffness k1s {k:.3e} N/m"));
        }
        if let Some(k) = self.k2s {
            parts.push(format!("secondary damper end stiffness k2s {k:.3e} N/m"));
        }
        if let (Some(k), Some(c)) = (self.k2r, self.c2r) {
            parts.push(format!("air-spring reservoir k2r {k:.3e} N/m with orifice c2r {c:.3e} N s/m"));
        }
        format!("suspension elements: {}", parts.join(", "))
    }

    /// True when no element is present (the ideal model of SPEC §1).
    pub fn is_ideal(&self) -> bool {
        self.k1s.is_none() && self.k2s.is_none() && self.k2r.is_none() && self.c2r.is_none()
    }

    /// Checks SPEC §10's rules: every key given is finite and > 0; `k2r` and `c2r` together or
    /// neither.
    pub fn validated(self) -> Result<Self> {
        use crate::limits::{damping_n_s_m, stiffness_n_m};
        type Limit = fn(&str, f64) -> Result<f64>;
        let keys: [(&str, Option<f64>, Limit); 4] = [
            ("k1s", self.k1s, stiffness_n_m),
            ("k2s", self.k2s, stiffness_n_m),
            ("k2r", self.k2r, stiffness_n_m),
            ("c2r", self.c2r, damping_n_s_m),
        ];
        for (name, v, limit) in keys {
            if let Some(x) = v {
                if !(x.is_finite() && x > 0.0) {
                    return Err(Error::invalid(name, x, "a finite number > 0"));
                }
                limit(name, x)?;
            }
        }
        match (self.k2r, self.c2r) {
            (Some(k), None) => Err(Error::invalid("k2r", k, "given together with c2r (the orifice damping)")),
            (None, Some(c)) => Err(Error::invalid("c2r", c, "given together with k2r (the reservoir stiffness)")),
            _ => Ok(self),
        }
    }

    /// Warnings of SPEC §10 for stage stiffnesses `k1z`, `k2z` [N/m]: a series stiffness below
    /// [`SOFT_BUSH_RATIO`] × the parallel stiffness of its stage.
    pub fn warnings(&self, k1z: f64, k2z: f64) -> Vec<String> {
        let mut out = Vec::new();
        for (name, ks, stage, k) in [("k1s", self.k1s, "k1z", k1z), ("k2s", self.k2s, "k2z", k2z)] {
            if let Some(ks) = ks {
                if ks < SOFT_BUSH_RATIO * k {
                    out.push(format!(
                        "{name} = {} N/m is below {SOFT_BUSH_RATIO} x {stage} = {} N/m: the end bushes make the damper ineffective",
                        crate::limits::num(ks),
                        crate::limits::num(SOFT_BUSH_RATIO * k)
                    ));
                }
            }
        }
        out
    }
}

/// The Maxwell branch `M(c, k_s; ω) = jω c k_s / (k_s + jω c)` [N/m]; `k_s = None` (or ∞) is the
/// ideal dashpot `jω c`.
pub fn maxwell(c: f64, ks: Option<f64>, omega: f64) -> Complex64 {
    let jwc = Complex64::new(0.0, omega * c);
    match ks {
        Some(k) if k.is_finite() => jwc * k / (Complex64::new(k, 0.0) + jwc),
        _ => jwc,
    }
}

/// The Maxwell branch as an equivalent parallel stiffness and damping at ω,
/// `M(c, k_s; ω) = k_eq + jω c_eq` with `t = ω c / k_s`: `k_eq = ω c t / (1 + t²)`,
/// `c_eq = c / (1 + t²)`. `inv_ks` = 1/k_s (0: no series stiffness, the ideal dashpot: exactly
/// `(0, c)`). Written without branches or overflow (no k_s²), so it also runs per frequency node.
#[inline(always)]
pub fn maxwell_equivalent(c: f64, inv_ks: f64, omega: f64) -> (f64, f64) {
    let a = omega * c;
    let t = a * inv_ks;
    let r = 1.0 / (1.0 + t * t);
    (a * t * r, c * r)
}

/// 1/k_s of an optional series stiffness (0 when absent).
pub fn inverse(ks: Option<f64>) -> f64 {
    ks.map_or(0.0, |k| 1.0 / k)
}

impl ElementOptions {
    /// The equivalent stage values `[k_1, c_1, k_2, c_2]` at ω of elements with parallel values
    /// `(k1z, c1z, k2z, c2z)`: `z_1(ω) = k_1 + jω c_1`, `z_2(ω) = k_2 + jω c_2` (SPEC §10).
    pub fn stage_values(&self, k1z: f64, c1z: f64, k2z: f64, c2z: f64, omega: f64) -> [f64; 4] {
        let (k1b, c1) = maxwell_equivalent(c1z, inverse(self.k1s), omega);
        let (k2b, c2b) = maxwell_equivalent(c2z, inverse(self.k2s), omega);
        let (krb, crb) = self.reservoir(omega);
        [k1z + k1b, c1, k2z + k2b + krb, c2b + crb]
    }

    /// The reservoir branch `M(c_2r, k_2r)` as (k_eq, c_eq) at ω; (0, 0) without an air spring.
    pub fn reservoir(&self, omega: f64) -> (f64, f64) {
        match (self.k2r, self.c2r) {
            (Some(k), Some(c)) => maxwell_equivalent(c, 1.0 / k, omega),
            _ => (0.0, 0.0),
        }
    }

    /// The series branches present, as (name of the damping, name of the series stiffness).
    pub fn present(&self) -> Vec<&'static str> {
        let mut out = Vec::new();
        for (name, v) in [("k1s", self.k1s), ("k2s", self.k2s), ("k2r", self.k2r), ("c2r", self.c2r)] {
            if v.is_some() {
                out.push(name);
            }
        }
        out
    }
}

/// Complex stiffness of one primary element, `z_1(ω) = k_1z + M(c_1z, k_1s)` [N/m].
pub fn primary_stiffness(k1z: f64, c1z: f64, e: &ElementOptions, omega: f64) -> Complex64 {
    maxwell(c1z, e.k1s, omega) + k1z
}

/// Complex stiffness of one secondary element, `z_2(ω) = k_2z + M(c_2z, k_2s) + M(c_2r, k_2r)`
/// [N/m] (the last branch absent without an air-spring reservoir).
pub fn secondary_stiffness(k2z: f64, c2z: f64, e: &ElementOptions, omega: f64) -> Complex64 {
    let reservoir = match (e.k2r, e.c2r) {
        (Some(k), Some(c)) => maxwell(c, Some(k), omega),
        _ => Complex64::new(0.0, 0.0),
    };
    maxwell(c2z, e.k2s, omega) + reservoir + k2z
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_very_stiff_bush_is_the_ideal_dashpot() {
        // SPEC §10 / issue 10: k_s → ∞ (1e15) equals the ideal model to 1e-6 (relative).
        for f_hz in [0.5, 2.0, 8.0, 12.0, 30.0] {
            let w = 2.0 * std::f64::consts::PI * f_hz;
            let ideal = maxwell(40e3, None, w);
            let stiff = maxwell(40e3, Some(1e15), w);
            assert!((stiff - ideal).norm() <= 1e-6 * ideal.norm(), "{f_hz} Hz: {stiff} vs {ideal}");
        }
    }

    #[test]
    fn maxwell_branch_matches_its_closed_form_limits() {
        // Closed forms: at the corner ω c = k_s the branch is k_s (1 + j)/2; far above it, the
        // bush alone (→ k_s); far below, the dashpot (→ jω c).
        let (c, ks) = (40e3, 5e6);
        let wc = ks / c;
        let m = maxwell(c, Some(ks), wc);
        assert!((m - Complex64::new(0.5 * ks, 0.5 * ks)).norm() < 1e-9 * ks);
        let hi = maxwell(c, Some(ks), 1e4 * wc);
        assert!((hi.re / ks - 1.0).abs() < 1e-7 && hi.im / ks < 2e-4);
        let lo = maxwell(c, Some(ks), 1e-4 * wc);
        let jwc = Complex64::new(0.0, 1e-4 * wc * c);
        assert!((lo - jwc).norm() < 2e-4 * jwc.norm());
    }

    #[test]
    fn equivalent_values_are_the_complex_branch() {
        // k_eq + jω c_eq = M(c, k_s; ω) (closed form of the branch), and exactly (0, c) without
        // a series stiffness.
        for (c, ks) in [(40e3, 5e6), (60e3, 1.5e6), (4e3, 3e7)] {
            for f_hz in [0.3, 2.0, 8.0, 12.0, 40.0] {
                let w = 2.0 * std::f64::consts::PI * f_hz;
                let (k, ce) = maxwell_equivalent(c, 1.0 / ks, w);
                let m = maxwell(c, Some(ks), w);
                assert!((Complex64::new(k, w * ce) - m).norm() <= 1e-13 * m.norm(), "{c} {ks} {f_hz}");
            }
        }
        assert_eq!(maxwell_equivalent(40e3, 0.0, 50.0), (0.0, 40e3));
    }

    #[test]
    fn without_orifice_damping_the_reservoir_branch_vanishes() {
        // c2r → 0 removes the branch (issue 10): M(c2r → 0) = jω c2r → 0.
        let w = 2.0 * std::f64::consts::PI * 8.0;
        let none = ElementOptions::default();
        let tiny = ElementOptions { k2r: Some(1.5e6), c2r: Some(1e-12), ..none };
        let a = secondary_stiffness(2.45e6, 40e3, &none, w);
        let b = secondary_stiffness(2.45e6, 40e3, &tiny, w);
        assert!((a - b).norm() <= 1e-15 * a.norm().max(1.0) + 1e-9, "{a} vs {b}");
        // and the ideal model is k + jω c
        assert!((a - Complex64::new(2.45e6, w * 40e3)).norm() < 1e-9);
        assert!((primary_stiffness(2.09e6, 40e3, &none, w) - Complex64::new(2.09e6, w * 40e3)).norm() < 1e-9);
    }

    #[test]
    fn validation_and_warnings_name_the_key() {
        let ok = ElementOptions { k1s: Some(5e7), k2s: Some(5e6), k2r: Some(1.5e6), c2r: Some(60e3) };
        assert!(ok.validated().is_ok());
        assert!(ElementOptions::default().is_ideal() && !ok.is_ideal());
        for (bad, key) in [
            (ElementOptions { k1s: Some(0.0), ..ok }, "k1s"),
            (ElementOptions { k2s: Some(f64::INFINITY), ..ok }, "k2s"),
            (ElementOptions { c2r: None, ..ok }, "k2r"),
            (ElementOptions { k2r: None, ..ok }, "c2r"),
            (ElementOptions { c2r: Some(f64::NAN), ..ok }, "c2r"),
        ] {
            let e = bad.validated().unwrap_err().to_string();
            assert!(e.starts_with(key), "{key}: {e}");
        }
        // 5e6 < 10 × k2z = 2.45e7: warned; 5e7 > 10 × k1z = 2.09e7: not.
        let w = ok.warnings(2.09e6, 2.45e6);
        assert_eq!(w.len(), 1, "{w:?}");
        assert!(w[0].starts_with("k2s = 5000000 N/m"), "{}", w[0]);
    }
}
