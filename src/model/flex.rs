//! The flexible car body of SPEC §9: a free–free uniform Euler–Bernoulli beam of length L whose
//! first symmetric bending mode is added to the rigid bounce and pitch as a seventh coordinate
//! `q_b` (the bending deflection at the body centre, the antinode).
//!
//! This file owns the beam constants (βL, the mode shape φ, the modal mass factor μ by
//! quadrature, the node position), the [`BodyFlex`] data (length, free–free bending frequency of
//! the body alone, modal damping ratio) with its validation, and the modal mass, stiffness and
//! damping that the 7-DOF assembly adds on the `q_b` diagonal.

use crate::error::{Error, Result};
use std::f64::consts::PI;

/// βL of the first free–free bending mode: the first positive root of cos βL · cosh βL = 1
/// (SPEC §9).
pub const BETA_L: f64 = 4.730040744862704;

/// Body length beyond the bogie spacing used when no length is given: L = 2 l_c + 6.8 m (SPEC §9).
pub const DEFAULT_OVERHANG_M: f64 = 6.8;

/// Default structural damping ratio of the bending mode [-] (SPEC §9, `--bending-zeta`).
pub const DEFAULT_DAMPING_RATIO: f64 = 0.02;

/// Largest accepted damping ratio of the bending mode [-] (SPEC §9).
pub const MAX_DAMPING_RATIO: f64 = 0.2;

/// Bending frequencies outside this range [Hz] are accepted with a warning (SPEC §9).
pub const PLAUSIBLE_BENDING_HZ: (f64, f64) = (5.0, 25.0);

/// The first symmetric free–free mode shape at `s = x/L` (−½ ≤ s ≤ ½), normalised to φ(0) = 1:
/// `φ(s) = (cosh u · cos 2us + cos u · cosh 2us) / (cosh u + cos u)` with u = βL/2 (SPEC §9).
pub fn phi(s: f64) -> f64 {
    let u = 0.5 * BETA_L;
    ((u.cosh() * (2.0 * u * s).cos()) + (u.cos() * (2.0 * u * s).cosh())) / (u.cosh() + u.cos())
}

/// μ = ∫ φ(s)² ds over [−½, ½] [-], by composite Simpson quadrature (4096 panels on [0, ½],
/// doubled by symmetry; the integrand is entire, so the error is far below 1e-12). Computed once
/// per process (the quadrature costs ~0.1 ms and every evaluation of a flexible body needs μ).
pub fn modal_mass_factor() -> f64 {
    static MU: std::sync::OnceLock<f64> = std::sync::OnceLock::new();
    *MU.get_or_init(modal_mass_quadrature)
}

fn modal_mass_quadrature() -> f64 {
    const N: usize = 4096;
    let h = 0.5 / N as f64;
    let f = |s: f64| phi(s).powi(2);
    let mut sum = f(0.0) + f(0.5);
    for i in 1..N {
        let w = if i % 2 == 1 { 4.0 } else { 2.0 };
        sum += w * f(i as f64 * h);
    }
    2.0 * sum * h / 3.0
}

/// |s| of the two nodes of φ (φ(±s) = 0, 0 < s < ½), by bisection to round-off.
pub fn node_position() -> f64 {
    let (mut a, mut b) = (0.0_f64, 0.5_f64);
    for _ in 0..200 {
        let m = 0.5 * (a + b);
        if phi(m) > 0.0 {
            a = m;
        } else {
            b = m;
        }
        if b - a <= f64::EPSILON * 0.5 {
            break;
        }
    }
    0.5 * (a + b)
}

/// The bending mode of a car body: its length, the free–free first bending frequency of the body
/// alone and its modal damping ratio (SPEC §9). A body without one is rigid.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct BodyFlex {
    /// Body length L [m] (must exceed 2 l_c).
    pub length_m: f64,
    /// Free–free first bending frequency f_b of the body alone [Hz].
    pub bending_hz: f64,
    /// Structural modal damping ratio ζ_b of that mode [-], 0 < ζ_b ≤ 0.2.
    pub damping_ratio: f64,
}

impl BodyFlex {
    /// The default body length for a half bogie spacing `l_c`: 2 l_c + 6.8 m [m].
    pub fn default_length(l_c: f64) -> f64 {
        2.0 * l_c + DEFAULT_OVERHANG_M
    }

    /// The bending frequency [Hz] of a body of mass `m_c` [kg], length `length_m` [m] and
    /// bending stiffness `ei` [N·m²]: ω_b² = EI (βL)⁴ / (m_c L³) (SPEC §9).
    pub fn bending_hz_from_ei(ei: f64, m_c: f64, length_m: f64) -> f64 {
        (ei * BETA_L.powi(4) / (m_c * length_m.powi(3))).sqrt() / (2.0 * PI)
    }

    /// Checks the data against a body of half bogie spacing `l_c` (SPEC §9 "Validation"):
    /// L finite and > 2 l_c, f_b > 0 and finite, 0 < ζ_b ≤ 0.2.
    pub fn validated(self, l_c: f64) -> Result<Self> {
        Self::check_length(self.length_m, l_c)?;
        if !(self.bending_hz.is_finite() && self.bending_hz > 0.0) {
            return Err(Error::invalid("body_flex.bending_hz", self.bending_hz, "a finite frequency > 0 Hz"));
        }
        crate::limits::in_range(
            "body_flex.bending_hz",
            self.bending_hz,
            crate::limits::BENDING_HZ,
            "a bending frequency",
            "Hz",
        )?;
        Self::check_damping(self.damping_ratio)?;
        Ok(self)
    }

    /// The length check of [`BodyFlex::validated`]: L finite, > 2 l_c and within
    /// [`crate::limits::length_m`]. Also for a body made rigid by `bending_hz = inf`, whose
    /// other keys are checked all the same.
    pub fn check_length(length_m: f64, l_c: f64) -> Result<()> {
        if !(length_m.is_finite() && length_m > 2.0 * l_c) {
            return Err(Error::invalid(
                "body_flex.length_m",
                length_m,
                format!("a finite body length greater than the bogie spacing 2 l_c = {} m", 2.0 * l_c),
            ));
        }
        crate::limits::length_m("body_flex.length_m", length_m)?;
        Ok(())
    }

    /// The damping check of [`BodyFlex::validated`]: 0 < ζ_b ≤ [`MAX_DAMPING_RATIO`].
    pub fn check_damping(damping_ratio: f64) -> Result<()> {
        if !(damping_ratio > 0.0 && damping_ratio <= MAX_DAMPING_RATIO) {
            return Err(Error::invalid(
                "body_flex.damping_ratio",
                damping_ratio,
                format!("0 < damping_ratio <= {MAX_DAMPING_RATIO}"),
            ));
        }
        Ok(())
    }

    /// A warning when f_b lies outside the plausible 5–25 Hz (SPEC §9: warn, not fail).
    pub fn warning(&self) -> Option<String> {
        let (lo, hi) = PLAUSIBLE_BENDING_HZ;
        (self.bending_hz < lo || self.bending_hz > hi).then(|| {
            format!(
                "body bending frequency {} Hz lies outside the usual {lo}-{hi} Hz of railway car bodies",
                crate::limits::num(self.bending_hz)
            )
        })
    }

    /// ω_b = 2π f_b [rad/s].
    pub fn omega(&self) -> f64 {
        2.0 * PI * self.bending_hz
    }

    /// EI = ω_b² m_c L³ / (βL)⁴ [N·m²] for a body of mass `m_c` [kg] (SPEC §9).
    pub fn ei(&self, m_c: f64) -> f64 {
        self.omega().powi(2) * m_c * self.length_m.powi(3) / BETA_L.powi(4)
    }

    /// φ at the longitudinal position `x` [m] (x forward from the body centre) [-].
    pub fn phi_at(&self, x: f64) -> f64 {
        phi(x / self.length_m)
    }

    /// Whether `x` [m] lies on the body, −L/2 ≤ x ≤ L/2.
    pub fn contains(&self, x: f64) -> bool {
        x.abs() <= 0.5 * self.length_m
    }

    /// Modal mass μ m_c [kg] (SPEC §9).
    pub fn modal_mass(&self, m_c: f64) -> f64 {
        modal_mass_factor() * m_c
    }

    /// Modal stiffness μ m_c ω_b² [N/m].
    pub fn modal_stiffness(&self, m_c: f64) -> f64 {
        self.modal_mass(m_c) * self.omega().powi(2)
    }

    /// Modal damping 2 ζ_b μ m_c ω_b [N·s/m].
    pub fn modal_damping(&self, m_c: f64) -> f64 {
        2.0 * self.damping_ratio * self.modal_mass(m_c) * self.omega()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn beta_l_is_the_first_root_of_the_free_free_frequency_equation() {
        // cos βL cosh βL = 1 (closed form of the free–free beam), to round-off of the product
        // (cosh βL ≈ 56.7, so 1e-13 relative is ~1e-11 absolute).
        let r = BETA_L.cos() * BETA_L.cosh() - 1.0;
        assert!(r.abs() < 1e-11, "residual {r}");
        // and it is the first positive root: cos x cosh x − 1 ≈ −x⁴/6 < 0 just above 0 and has no
        // other zero before βL (checked on a 1e-3 sweep).
        let mut x = 1e-2_f64;
        while x < BETA_L - 1e-3 {
            assert!(x.cos() * x.cosh() - 1.0 < 0.0, "root before βL near {x}");
            x += 1e-3;
        }
    }

    #[test]
    fn mode_shape_constants_match_spec_section_9_and_the_closed_forms() {
        let u = 0.5 * BETA_L;
        assert!((phi(0.0) - 1.0).abs() < 1e-15);
        // φ(½) in closed form: 2 cosh u cos u / (cosh u + cos u); SPEC §9 prints −1.645218.
        let end = 2.0 * u.cosh() * u.cos() / (u.cosh() + u.cos());
        assert!((phi(0.5) - end).abs() < 1e-12);
        assert!((phi(-0.5) - end).abs() < 1e-12);
        assert!((end - (-1.645218)).abs() < 5e-7, "{end}");
        // Free–free modes normalised to ∫φ² = 1 have end value 2, so μ = φ(½)²/4 in closed form
        // (Blevins, Formulas for natural frequency and mode shape, table 8-1); SPEC: 0.676685.
        let mu = modal_mass_factor();
        assert!((mu - end * end / 4.0).abs() < 1e-9, "μ {mu} vs {}", end * end / 4.0);
        assert!((mu - 0.676685).abs() < 5e-7);
        // Nodes: φ = 0 at |s| = 0.275842 (SPEC §9; 0.2242 L from the ends in Blevins).
        let n = node_position();
        assert!(phi(n).abs() < 1e-12);
        assert!((n - 0.275842).abs() < 5e-7, "{n}");
    }

    #[test]
    fn mode_is_orthogonal_to_rigid_bounce_and_pitch() {
        // SPEC §9: φ ⟂ 1 and φ ⟂ x, so the mass matrix stays diagonal. ∫φ ds by Simpson.
        const N: usize = 4096;
        let h = 1.0 / N as f64;
        let (mut i0, mut i1) = (0.0, 0.0);
        for i in 0..=N {
            let s = -0.5 + i as f64 * h;
            let w = if i == 0 || i == N {
                1.0
            } else if i % 2 == 1 {
                4.0
            } else {
                2.0
            };
            i0 += w * phi(s);
            i1 += w * s * phi(s);
        }
        assert!((i0 * h / 3.0).abs() < 1e-12, "∫φ = {}", i0 * h / 3.0);
        assert!((i1 * h / 3.0).abs() < 1e-12);
    }

    #[test]
    fn thalys_reference_constants_of_spec_section_9() {
        // SPEC §9, Thalys (m_c 26 721 kg, l_c 9.35 m), L 25.5 m, f_b 10 Hz: EI 3.4944e9 N m²,
        // φ_c = φ(l_c/L) = −0.63528.
        let f = BodyFlex { length_m: 25.5, bending_hz: 10.0, damping_ratio: 0.02 }.validated(9.35).unwrap();
        assert!((f.ei(26721.0) / 3.4944e9 - 1.0).abs() < 2e-5, "{}", f.ei(26721.0));
        assert!((f.phi_at(9.35) - (-0.63528)).abs() < 5e-6, "{}", f.phi_at(9.35));
        assert!((BodyFlex::default_length(9.35) - 25.5).abs() < 1e-12);
        // EI and f_b are inverse maps of each other.
        let back = BodyFlex::bending_hz_from_ei(f.ei(26721.0), 26721.0, 25.5);
        assert!((back - 10.0).abs() < 1e-12);
    }

    #[test]
    fn validation_names_the_key_and_the_allowed_range() {
        let ok = BodyFlex { length_m: 25.5, bending_hz: 10.0, damping_ratio: 0.02 };
        for (bad, key) in [
            (BodyFlex { length_m: 18.7, ..ok }, "length_m"),
            (BodyFlex { length_m: f64::INFINITY, ..ok }, "length_m"),
            (BodyFlex { bending_hz: 0.0, ..ok }, "bending_hz"),
            (BodyFlex { bending_hz: f64::NAN, ..ok }, "bending_hz"),
            // Below the documented range EI underflows (1e-300 Hz gave EI = 0: no stiffness).
            (BodyFlex { bending_hz: 1e-300, ..ok }, "between 0.01 and 1000000 Hz"),
            (BodyFlex { bending_hz: 2e6, ..ok }, "between 0.01 and 1000000 Hz"),
            (BodyFlex { damping_ratio: 0.0, ..ok }, "damping_ratio"),
            (BodyFlex { damping_ratio: 0.25, ..ok }, "damping_ratio"),
        ] {
            let e = bad.validated(9.35).unwrap_err().to_string();
            assert!(e.contains(key), "{e}");
        }
        assert!(ok.warning().is_none());
        assert!(BodyFlex { bending_hz: 4.0, ..ok }.warning().unwrap().contains("5-25 Hz"));
        assert!(BodyFlex { bending_hz: 30.0, ..ok }.warning().is_some());
    }
}
