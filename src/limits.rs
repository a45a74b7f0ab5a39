//! The documented ranges of the inputs every command checks, so that no value the model cannot
//! represent reaches it: speeds, wavelength bands, design boxes (multiples of the baseline),
//! element factors, the vehicle's masses, inertias, lengths, stiffnesses and dampings and a
//! measured profile's distances and elevations. A value outside its range is refused with its name, the value (written so
//! that 5e-324 does not read as 0) and the range. The ranges are generous for railway vehicles;
//! they exist so that results stay finite and the frequency grid stays bounded
//! ([`crate::evaluate::GridOptions::max_nodes`]).

use crate::error::{Error, Result};

/// Speeds [km/h]: from walking pace to well above any railway.
pub const SPEED_KMH: (f64, f64) = (0.1, 1000.0);

/// Wavelengths of a band [m] (both ends).
pub const WAVELENGTH_M: (f64, f64) = (0.01, 10_000.0);

/// Box bounds and sweep ranges as multiples of a train's baseline value [-]: LO ≥ 1e-3,
/// HI ≤ 1e3.
pub const BOX_FACTOR: (f64, f64) = (1e-3, 1e3);

/// Time steps of one time-domain run (duration / dt): a history of 1e9 steps is tens of GB.
pub const TIME_STEPS: f64 = 1e9;

/// A car body's first bending frequency `body_flex.bending_hz` (SPEC §9) [Hz]: far beyond the
/// 5–25 Hz of real bodies (warned about), short of a stiffness that underflows (1e-300 Hz gave
/// EI = 0); the top end keeps room for the rigid limit (1e5 Hz gives SPEC §7 to 1e-4).
pub const BENDING_HZ: (f64, f64) = (0.01, 1e6);

/// The shortest evaluation window of a time-domain comfort index [s]: one period of 0.5 Hz,
/// the lowest frequency the Sperling, Wk and Wb weightings count (SPEC §3). A shorter window
/// gives the filters' start-up transient, not a comfort value.
pub const MIN_WINDOW_S: f64 = 2.0;

/// Worker threads of `--jobs`: far more than any machine's cores (starting tens of thousands of
/// threads takes minutes and ends in a resource error).
pub const MAX_JOBS: usize = 1024;

/// Checks `--jobs`: 1 to [`MAX_JOBS`] threads, or not given.
pub fn jobs(n: Option<usize>) -> Result<()> {
    match n {
        Some(n) if n == 0 || n > MAX_JOBS => Err(Error::invalid("--jobs", n, format!("1 to {MAX_JOBS} threads"))),
        _ => Ok(()),
    }
}

/// Per-element multipliers of `[element_factors]` [-].
pub const ELEMENT_FACTOR: (f64, f64) = (1e-3, 1e3);

/// Masses of a vehicle file (`m_c`, `m_b`, `m_w`) [kg]: at most 1e7 kg (10 000 t), beyond the
/// heaviest rail vehicle (a loaded heavy-haul wagon is about 150 t, a multi-axle well wagon
/// with its load about 1000 t) and still representable when squared.
pub const MASS_KG: f64 = 1e7;

/// Pitch inertias of a vehicle file (`i_c`, `i_b`) [kg m²]: at most 1e10 kg m², the inertia
/// of a 1e7 kg body with a radius of gyration of about 30 m (a 100 m body); the seed trains'
/// bodies hold 1e6-3e6 kg m².
pub const INERTIA_KG_M2: f64 = 1e10;

/// Lengths of a vehicle file (`bogie_spacing_m`, `wheelbase_m`, `body_flex.length_m`) [m]: at
/// most 1000 m (a rail vehicle body is at most about 40 m, an articulated set's bogie spacing
/// much less).
pub const LENGTH_M: f64 = 1000.0;

/// Stiffnesses of a vehicle (`k1z`, `k2z` and the elements' `k1s`, `k2s`, `k2r`) [N/m]: at most
/// 1e14 N/m, 10⁷ times the stiffest suspension spring (1e5-1e7 N/m; the model is rigid in
/// effect from about 1e9, and an end bush of 1e13 is a rigid bush). The limit is on precision,
/// not overflow: Thalys's figures stay put up to k2z = 1e20 N/m and are wrong from 1e25-1e30
/// (every W_z the same, no error), so the box and sweep factors (up to 1e3) keep three decades
/// of margin.
pub const STIFFNESS_N_M: f64 = 1e14;

/// Dampings of a vehicle (`c1z`, `c2z`, `c2r`) [N s/m]: at most 1e12 N s/m, 10⁶ times the
/// strongest suspension damper (1e4-1e6 N s/m); Thalys's figures stay put up to c2z = 1e15 and
/// move from 1e20.
pub const DAMPING_N_S_M: f64 = 1e12;

/// Elevations of a measured profile [m], |z| at most 1e4 m (absolute heights above sea level
/// included: the highest railway runs at about 5000 m).
pub const ELEVATION_M: f64 = 1e4;

/// Profile rms of a track spectrum over the wavelength band [m]: at most 1 m. The built-in
/// spectra stay below 0.25 m even over the widest band allowed (FRA class 1 over 0.01–10 000 m:
/// 0.22 m), a poor track holds about 0.01 m over 1–150 m, and a table written in mm² instead of
/// m² (10⁶ times too large) reads 1000 times too rough: 3 m for german-low's 2.9 mm.
pub const PROFILE_RMS_M: f64 = 1.0;

/// Distances of a measured profile [m], |x| at most 1e8 m (twice the Earth's circumference, so
/// kilometre posts of any line fit; the spacing of the rows stays far above f64 resolution).
pub const DISTANCE_M: f64 = 1e8;

/// `x` when it is finite, > 0 and at most `max`, else an [`Error::InvalidParameter`] naming
/// `name`, the value (with `unit`) and what is allowed ("a mass > 0 and at most 1e7 kg").
pub fn positive_at_most(name: &str, x: f64, max: f64, what: &str, unit: &str) -> Result<f64> {
    if x > 0.0 && x <= max {
        Ok(x)
    } else {
        let show =
            |x: f64| if x.abs() >= 1e6 && x.is_finite() { format!("{x:e} {unit}") } else { format_unit(x, unit) };
        Err(Error::invalid(name, show(x), format!("{what} > 0 and at most {}", show(max))))
    }
}

/// A mass [kg] in (0, [`MASS_KG`]].
pub fn mass_kg(name: &str, x: f64) -> Result<f64> {
    positive_at_most(name, x, MASS_KG, "a mass", "kg")
}

/// A pitch inertia [kg m²] in (0, [`INERTIA_KG_M2`]].
pub fn inertia_kg_m2(name: &str, x: f64) -> Result<f64> {
    positive_at_most(name, x, INERTIA_KG_M2, "an inertia", "kg m^2")
}

/// A stiffness [N/m] in (0, [`STIFFNESS_N_M`]].
pub fn stiffness_n_m(name: &str, x: f64) -> Result<f64> {
    positive_at_most(name, x, STIFFNESS_N_M, "a stiffness", "N/m")
}

/// A damping [N s/m] in (0, [`DAMPING_N_S_M`]].
pub fn damping_n_s_m(name: &str, x: f64) -> Result<f64> {
    positive_at_most(name, x, DAMPING_N_S_M, "a damping", "N s/m")
}

/// A length [m] in (0, [`LENGTH_M`]].
pub fn length_m(name: &str, x: f64) -> Result<f64> {
    positive_at_most(name, x, LENGTH_M, "a length", "m")
}

/// A number for messages: plain for ordinary magnitudes (`-1`, `0.5`, `300`), in exponent form
/// for very large or small ones (`1e300`, `5e-324`, never `0` for a value that is not 0).
pub fn num(x: f64) -> String {
    let a = x.abs();
    if x.is_finite() && a != 0.0 && !(1e-4..1e16).contains(&a) {
        format!("{x:e}")
    } else {
        format!("{x}")
    }
}

/// The words for a range: `between 0.1 and 1000 km/h`.
pub fn range_words(range: (f64, f64), unit: &str) -> String {
    let unit = if unit.is_empty() { String::new() } else { format!(" {unit}") };
    format!("between {} and {}{unit}", num(range.0), num(range.1))
}

/// `x` when it lies in `range` (inclusive), else an [`Error::InvalidParameter`] naming `name`,
/// the value and the range, `what` describing the quantity ("a speed", "a factor").
pub fn in_range(name: &str, x: f64, range: (f64, f64), what: &str, unit: &str) -> Result<f64> {
    if x >= range.0 && x <= range.1 {
        Ok(x)
    } else {
        Err(Error::invalid(name, format_unit(x, unit), format!("{what} {}", range_words(range, unit))))
    }
}

fn format_unit(x: f64, unit: &str) -> String {
    if unit.is_empty() {
        num(x)
    } else {
        format!("{} {unit}", num(x))
    }
}

/// A speed [km/h] in [`SPEED_KMH`].
pub fn speed_kmh(name: &str, v: f64) -> Result<f64> {
    in_range(name, v, SPEED_KMH, "a speed", "km/h")
}

/// A speed [m/s] in [`SPEED_KMH`] (1e-9 relative slack for the km/h conversion).
pub fn speed_m_s(name: &str, v: f64) -> Result<f64> {
    let (lo, hi) = (SPEED_KMH.0 / 3.6 * (1.0 - 1e-9), SPEED_KMH.1 / 3.6 * (1.0 + 1e-9));
    if v >= lo && v <= hi {
        Ok(v)
    } else {
        Err(Error::invalid(
            name,
            format!("{} km/h", num(v * 3.6)),
            format!("a speed {}", range_words(SPEED_KMH, "km/h")),
        ))
    }
}

/// Both ends of a wavelength band [m] in [`WAVELENGTH_M`].
pub fn wavelengths(name: &str, min_m: f64, max_m: f64) -> Result<()> {
    for x in [min_m, max_m] {
        if !(x >= WAVELENGTH_M.0 && x <= WAVELENGTH_M.1) {
            return Err(Error::invalid(
                name,
                format!("[{}, {}] m", num(min_m), num(max_m)),
                format!("wavelengths {} with min < max", range_words(WAVELENGTH_M, "m")),
            ));
        }
    }
    Ok(())
}

/// True when LO,HI (multiples of the baseline) lie inside [`BOX_FACTOR`] with LO < HI.
pub fn box_ok(lo: f64, hi: f64) -> bool {
    lo >= BOX_FACTOR.0 && hi <= BOX_FACTOR.1 && lo < hi
}

/// A box LO,HI (multiples of the baseline) inside [`BOX_FACTOR`] with LO < HI.
pub fn box_factors(name: &str, lo: f64, hi: f64) -> Result<()> {
    if box_ok(lo, hi) {
        Ok(())
    } else {
        Err(Error::invalid(
            name,
            format!("{},{}", num(lo), num(hi)),
            format!("0 < LO < HI (multiples of the baseline), both {}", range_words(BOX_FACTOR, "")),
        ))
    }
}

/// An element factor in [`ELEMENT_FACTOR`].
pub fn element_factor(name: &str, x: f64) -> Result<f64> {
    in_range(name, x, ELEMENT_FACTOR, "a factor", "")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn numbers_in_messages_never_hide_their_magnitude() {
        assert_eq!(num(-1.0), "-1");
        assert_eq!(num(0.5), "0.5");
        assert_eq!(num(300.0), "300");
        assert_eq!(num(0.0), "0");
        assert_eq!(num(5e-324), "5e-324");
        assert_eq!(num(1e300), "1e300");
        assert_eq!(num(f64::INFINITY), "inf");
    }

    #[test]
    fn ranges_are_inclusive_and_name_the_value() {
        assert!(speed_kmh("v", 0.1).is_ok() && speed_kmh("v", 1000.0).is_ok());
        let e = speed_kmh("--speed-kmh", 5e-324).unwrap_err().to_string();
        assert_eq!(e, "--speed-kmh = 5e-324 km/h is not allowed: a speed between 0.1 and 1000 km/h");
        assert!(speed_kmh("v", f64::NAN).is_err());
        // m/s at the ends of the range, after the conversion's rounding.
        assert!(speed_m_s("v", 1000.0 / 3.6).is_ok() && speed_m_s("v", 0.1 / 3.6).is_ok());
        assert!(speed_m_s("v", 1000.1 / 3.6).is_err());
        assert!(box_factors("b", 1e-3, 1e3).is_ok());
        let e = box_factors("--bounds", 1e-20, 1e20).unwrap_err().to_string();
        assert!(e.starts_with("--bounds = 1e-20,1e20 is not allowed"), "{e}");
        assert!(box_factors("b", 2.0, 1.0).is_err() && box_factors("b", f64::NAN, 1.0).is_err());
        assert!(wavelengths("w", 1.0, 150.0).is_ok() && wavelengths("w", 1e-300, 1e300).is_err());
        assert!(element_factor("f", 1e20).is_err() && element_factor("f", 1.1).is_ok());
    }

    #[test]
    fn vehicle_quantities_have_an_upper_limit_named_in_the_message() {
        assert_eq!(mass_kg("m", MASS_KG), Ok(MASS_KG));
        let e = mass_kg("vehicle.m_c", 1e300).unwrap_err().to_string();
        assert_eq!(e, "vehicle.m_c = 1e300 kg is not allowed: a mass > 0 and at most 1e7 kg");
        let e = inertia_kg_m2("vehicle.i_c", 2e10).unwrap_err().to_string();
        assert_eq!(e, "vehicle.i_c = 2e10 kg m^2 is not allowed: an inertia > 0 and at most 1e10 kg m^2");
        let e = length_m("vehicle.wheelbase_m", 1e300).unwrap_err().to_string();
        assert_eq!(e, "vehicle.wheelbase_m = 1e300 m is not allowed: a length > 0 and at most 1000 m");
        for x in [0.0, -1.0, f64::NAN, f64::INFINITY] {
            assert!(mass_kg("m", x).is_err() && length_m("l", x).is_err(), "{x}");
        }
    }
}
