//! Rational transfer functions `H(s) = N(s) / D(s)` with real coefficients, used to state the
//! comfort weightings once, evaluate them on the jω axis and realise them as state-space filters
//! for time signals (SPEC §2.3 last point).

use num_complex::Complex64;

/// `H(s) = Σ num[i] sⁱ / Σ den[i] sⁱ`, coefficients in ascending powers of s (s in rad/s).
#[derive(Debug, Clone, PartialEq)]
pub struct Rational {
    /// Numerator coefficients, ascending powers of s.
    pub num: Vec<f64>,
    /// Denominator coefficients, ascending powers of s.
    pub den: Vec<f64>,
}

fn poly_eval(c: &[f64], s: Complex64) -> Complex64 {
    c.iter().rev().fold(Complex64::new(0.0, 0.0), |acc, &a| acc * s + a)
}

fn poly_mul(a: &[f64], b: &[f64]) -> Vec<f64> {
    let mut out = vec![0.0; a.len() + b.len() - 1];
    for (i, &x) in a.iter().enumerate() {
        for (j, &y) in b.iter().enumerate() {
            out[i + j] += x * y;
        }
    }
    out
}

impl Rational {
    /// A constant gain.
    pub fn gain(k: f64) -> Self {
        Rational { num: vec![k], den: vec![1.0] }
    }
    /// Value at complex `s` [rad/s].
    pub fn eval(&self, s: Complex64) -> Complex64 {
        poly_eval(&self.num, s) / poly_eval(&self.den, s)
    }
    /// |H(j 2π f)| at frequency `f_hz` [Hz].
    pub fn magnitude_at_hz(&self, f_hz: f64) -> f64 {
        self.eval(Complex64::new(0.0, 2.0 * std::f64::consts::PI * f_hz)).norm()
    }
    /// Series connection `self · other`.
    pub fn mul(&self, other: &Rational) -> Rational {
        Rational { num: poly_mul(&self.num, &other.num), den: poly_mul(&self.den, &other.den) }
    }
    /// Substitutes `s → s / scale` (e.g. scale = 2π turns a polynomial in f into one in ω).
    pub fn scaled_variable(&self, scale: f64) -> Rational {
        let sc = |c: &[f64]| c.iter().enumerate().map(|(i, &a)| a / scale.powi(i as i32)).collect();
        Rational { num: sc(&self.num), den: sc(&self.den) }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn first_order_low_pass_has_its_closed_form_magnitude() {
        // H = 1 / (1 + s/ω0): |H(jω0)| = 1/√2.
        let w0 = 10.0;
        let h = Rational { num: vec![1.0], den: vec![1.0, 1.0 / w0] };
        let m = h.eval(Complex64::new(0.0, w0)).norm();
        assert!((m - std::f64::consts::FRAC_1_SQRT_2).abs() < 1e-15);
    }

    #[test]
    fn product_multiplies_values_and_scaling_substitutes() {
        let a = Rational { num: vec![1.0, 2.0], den: vec![3.0, 1.0, 0.5] };
        let b = Rational { num: vec![0.5], den: vec![1.0, 4.0] };
        let s = Complex64::new(0.3, 1.7);
        assert!((a.mul(&b).eval(s) - a.eval(s) * b.eval(s)).norm() < 1e-14);
        let c = a.scaled_variable(2.0);
        assert!((c.eval(s) - a.eval(s / 2.0)).norm() < 1e-14);
    }
}
