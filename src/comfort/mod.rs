//! Comfort indices (SPEC §3): Sperling W_z, ISO 2631-1 / EN 12299 weightings and their scales,
//! and the time-domain evaluation of the same indices.

pub mod fft;
pub mod filter;
pub mod iso;
pub mod pow;
pub mod sperling;
pub mod time_domain;

/// |W(f)|² of the four acceleration weightings every frequency-domain output uses, in the order
/// unweighted, B_v (Sperling), Wk (ISO 2631-1), Wb (EN 12299); each is zero outside its own band
/// (0.5–30 Hz for B_v, 0.4–100 Hz for Wk and Wb, SPEC §3). The excited band is applied by the
/// caller through the input spectrum.
pub fn acceleration_weights_squared(f_hz: f64) -> [f64; 4] {
    let inside = |band: (f64, f64)| f_hz >= band.0 && f_hz <= band.1;
    [
        1.0,
        if inside(sperling::SPERLING_BAND_HZ) { sperling::bv_squared(f_hz) } else { 0.0 },
        if inside(iso::ISO_BAND_HZ) { iso::Weighting::Wk.magnitude_squared(f_hz) } else { 0.0 },
        if inside(iso::ISO_BAND_HZ) { iso::Weighting::Wb.magnitude_squared(f_hz) } else { 0.0 },
    ]
}

#[cfg(test)]
mod tests {
    #[test]
    fn weights_are_zero_outside_their_bands_and_match_the_tables_inside() {
        // SPEC §3.1 B_v(2 Hz) = 0.6101, §3.2 Wk(2 Hz nominal = 10^0.3) = 0.5308.
        let w = super::acceleration_weights_squared(2.0);
        assert!((w[0] - 1.0).abs() < 1e-15 && (w[1].sqrt() - 0.6101).abs() < 5e-4);
        let wk = super::acceleration_weights_squared(10f64.powf(0.3));
        assert!((wk[2].sqrt() - 0.5308).abs() < 5e-4);
        let low = super::acceleration_weights_squared(0.45);
        assert!(low[1].abs() < 1e-300 && low[2] > 0.0);
        let high = super::acceleration_weights_squared(50.0);
        assert!(high[1].abs() < 1e-300 && high[3] > 0.0);
        assert!(super::acceleration_weights_squared(150.0)[2].abs() < 1e-300);
    }
}
