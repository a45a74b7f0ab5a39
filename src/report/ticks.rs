//! Axis ticks and their labels for the plots: linear axes in 1-2-5 steps, logarithmic axes at
//! 1-2-5 × 10^k (or decades when the axis spans many), minor grid lines at every integer
//! multiple of a decade, and labels without float noise ("0.3", never "0.30000000000000004"),
//! without "-0" and with a k/M/G suffix for large design values ("20k", "1.5M", "1G").

/// A step of 1, 2 or 5 × 10^k near `span / target`.
fn nice_step(span: f64, target: usize) -> f64 {
    let raw = span / target.max(1) as f64;
    let mag = 10f64.powf(raw.log10().floor());
    let m = raw / mag;
    let f = if m < 1.5 {
        1.0
    } else if m < 3.0 {
        2.0
    } else if m < 7.0 {
        5.0
    } else {
        10.0
    };
    f * mag
}

/// Ticks of a linear axis over `[lo, hi]`: multiples of a 1-2-5 step, about `target` of them.
/// Returns (ticks, step).
pub fn linear(lo: f64, hi: f64, target: usize) -> (Vec<f64>, f64) {
    if !(lo.is_finite() && hi.is_finite()) || hi <= lo {
        return (vec![lo], 1.0);
    }
    let step = nice_step(hi - lo, target);
    let first = (lo / step).ceil() as i64;
    let last = (hi / step).floor() as i64;
    let ticks = (first..=last).map(|k| k as f64 * step).map(|v| if v == 0.0 { 0.0 } else { v }).collect();
    (ticks, step)
}

/// Ticks of a logarithmic axis over `[lo, hi]` (both > 0), as (labelled ticks, minor grid
/// values): 1, 1.5, 2, 3, 5, 7 × 10^k on an axis of at most about one decade, 1, 2, 5 × 10^k
/// when it spans at most three decades, else the decades (every
/// second or third decade beyond twelve); minor lines at 1…9 × 10^k.
pub fn log(lo: f64, hi: f64) -> (Vec<f64>, Vec<f64>) {
    if !(lo > 0.0 && hi > lo && hi.is_finite()) {
        return (vec![lo.max(f64::MIN_POSITIVE)], Vec::new());
    }
    let (k0, k1) = (lo.log10().floor() as i32, hi.log10().ceil() as i32);
    let decades = hi.log10() - lo.log10();
    let mantissas: &[f64] = if decades <= 1.2 {
        &[1.0, 1.5, 2.0, 3.0, 5.0, 7.0]
    } else if decades <= 3.2 {
        &[1.0, 2.0, 5.0]
    } else {
        &[1.0]
    };
    let every = if decades > 24.0 {
        3
    } else if decades > 12.0 {
        2
    } else {
        1
    };
    let inside = |v: f64| v >= lo * (1.0 - 1e-9) && v <= hi * (1.0 + 1e-9);
    let mut bold = Vec::new();
    let mut light = Vec::new();
    for k in k0..=k1 {
        let d = 10f64.powi(k);
        for m in 1..10 {
            let v = m as f64 * d;
            if inside(v) {
                light.push(v);
            }
        }
        if k.rem_euclid(every) == 0 {
            bold.extend(mantissas.iter().map(|m| m * d).filter(|v| inside(*v)));
        }
    }
    if bold.len() < 3 {
        // A narrow axis (60k-100k held only 70k and 100k): linear ticks read better.
        bold = linear(lo, hi, 5).0;
    }
    (bold, light)
}

/// A label for a tick of a linear axis with step `step`: as many decimals as the step needs,
/// no "-0".
pub fn label_linear(v: f64, step: f64) -> String {
    if v.abs() < step * 1e-9 {
        return "0".into();
    }
    if v.abs() >= 1e5 || v.abs() < 1e-4 {
        return label_sci(v);
    }
    let d = if step >= 1.0 { 0 } else { (-step.log10().floor()) as usize + usize::from(!is_power_of_ten(step)) };
    let s = format!("{v:.d$}");
    trim(&s)
}

fn is_power_of_ten(x: f64) -> bool {
    let l = x.log10();
    (l - l.round()).abs() < 1e-9
}

fn trim(s: &str) -> String {
    if s.contains('.') {
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    } else {
        s.to_string()
    }
}

/// `2e-6`, `1.5e7`: mantissa with up to three significant digits and a plain exponent.
fn label_sci(v: f64) -> String {
    let e = v.abs().log10().floor() as i32;
    let m = v / 10f64.powi(e);
    let (m, e) = if (m.abs() - 10.0).abs() < 1e-9 { (m / 10.0, e + 1) } else { (m, e) };
    format!("{}e{e}", trim(&format!("{m:.2}")))
}

/// A label for a value on a logarithmic axis: plain between 0.001 and 10 000 ("0.05", "200"),
/// else `2e-6`.
pub fn label_log(v: f64) -> String {
    if (1e-3..1e4).contains(&v.abs()) {
        trim(&format!("{v:.4}"))
    } else {
        label_sci(v)
    }
}

/// A design value with a k/M/G suffix and up to three significant digits (98 716 → "98.7k",
/// 1.5e6 → "1.5M", 1e9 → "1G", 5.5 → "5.5").
pub fn label_si(v: f64) -> String {
    let (x, suffix) = if v.abs() >= 1e9 {
        (v / 1e9, "G")
    } else if v.abs() >= 1e6 {
        (v / 1e6, "M")
    } else if v.abs() >= 1e3 {
        (v / 1e3, "k")
    } else {
        (v, "")
    };
    if x == 0.0 {
        return "0".into();
    }
    let d = (2 - x.abs().log10().floor() as i32).max(0) as usize;
    format!("{}{suffix}", trim(&format!("{x:.d$}")))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn linear_ticks_are_multiples_of_1_2_5_steps() {
        let (t, step) = linear(0.0, 1.0, 5);
        assert!((step - 0.2).abs() < 1e-15);
        assert_eq!(
            t.iter().map(|v| label_linear(*v, step)).collect::<Vec<_>>(),
            ["0", "0.2", "0.4", "0.6", "0.8", "1"]
        );
        let (t, step) = linear(-0.03, 0.031, 6);
        let labels: Vec<String> = t.iter().map(|v| label_linear(*v, step)).collect();
        assert_eq!(labels, ["-0.03", "-0.02", "-0.01", "0", "0.01", "0.02", "0.03"]);
        assert!(!labels.iter().any(|l| l == "-0"));
        let (t, step) = linear(200.0, 350.0, 6);
        assert_eq!(
            (t.first().map(|v| v.to_bits()), t.last().map(|v| v.to_bits()), step.to_bits()),
            (Some(200f64.to_bits()), Some(340f64.to_bits()), 20f64.to_bits())
        );
        assert_eq!(label_linear(225.0, 25.0), "225");
        assert_eq!(label_linear(0.25, 0.05), "0.25");
    }

    #[test]
    fn log_ticks_are_decades_or_1_2_5() {
        let (bold, light) = log(10e3, 100e3);
        assert_eq!(
            bold.iter().map(|v| label_si(*v)).collect::<Vec<_>>(),
            ["10k", "15k", "20k", "30k", "50k", "70k", "100k"]
        );
        assert_eq!(light.len(), 10);
        // A narrow axis gets linear ticks (60k-100k had only 70k and 100k).
        let (bold, _) = log(60e3, 100e3);
        assert_eq!(bold.iter().map(|v| label_si(*v)).collect::<Vec<_>>(), ["60k", "70k", "80k", "90k", "100k"]);
        let (bold, _) = log(0.3, 80.0);
        assert_eq!(bold.iter().map(|v| label_log(*v)).collect::<Vec<_>>(), ["0.5", "1", "2", "5", "10", "20", "50"]);
        let (bold, _) = log(1e-9, 1e-1);
        assert_eq!(
            bold.iter().map(|v| label_log(*v)).collect::<Vec<_>>(),
            ["1e-9", "1e-8", "1e-7", "1e-6", "1e-5", "1e-4", "0.001", "0.01", "0.1"]
        );
    }

    #[test]
    fn labels_have_no_float_noise() {
        assert_eq!(label_log(0.1 + 0.2), "0.3");
        assert_eq!(label_log(2e-6), "2e-6");
        assert_eq!(label_si(98_716.0), "98.7k");
        assert_eq!(label_si(2.45e6), "2.45M");
        assert_eq!(label_si(5.5), "5.5");
        assert_eq!(label_si(1e9), "1G");
        assert_eq!(label_si(2.5e10), "25G");
        assert_eq!(label_si(999e6), "999M");
        assert_eq!(label_linear(-1e-17, 0.1), "0");
    }
}
