//! The project's one pseudorandom generator: SplitMix64 (Steele, Lea and Flood, "Fast splittable
//! pseudorandom number generators", OOPSLA 2014), exactly as SPEC §2.3 uses it. The state
//! advances by the golden-ratio increment before each output, so the first output `x_0` is
//! taken after one advance. Seed 0 gives `0xE220A8397B1DCDAF`, `0x6E789E6AA1B965F4`,
//! `0x06C45D188009454F`. Used by the seed random input, track synthesis, the optimiser's start
//! points, Latin hypercubes and the grid's interior test designs.

/// The golden-ratio increment of the state.
const GAMMA: u64 = 0x9E37_79B9_7F4A_7C15;

/// The SplitMix64 output function.
fn mix(mut z: u64) -> u64 {
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// A SplitMix64 stream.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct SplitMix64 {
    state: u64,
}

impl SplitMix64 {
    /// A generator seeded with `seed`.
    pub fn new(seed: u64) -> Self {
        SplitMix64 { state: seed }
    }

    /// The next 64-bit output `x_k`.
    #[allow(clippy::should_implement_trait)]
    pub fn next_u64(&mut self) -> u64 {
        self.state = self.state.wrapping_add(GAMMA);
        mix(self.state)
    }

    /// The next uniform number `u_k = (x_k >> 11) · 2⁻⁵³` in [0, 1) [-].
    pub fn next_f64(&mut self) -> f64 {
        unit(self.next_u64())
    }

    /// Output `k` (0-based) of a generator seeded with `seed`, without stepping through the
    /// others.
    pub fn nth(seed: u64, k: u64) -> u64 {
        mix(seed.wrapping_add(GAMMA.wrapping_mul(k.wrapping_add(1))))
    }
}

/// Uniform [0, 1) with 53 bits from one output: `(x >> 11) · 2⁻⁵³`.
pub fn unit(x: u64) -> f64 {
    (x >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn matches_the_published_first_outputs() {
        // SPEC §2.3: seed 0 gives x_0 = 0xE220A8397B1DCDAF, x_1 = 0x6E789E6AA1B965F4,
        // x_2 = 0x06C45D188009454F; random access gives the same outputs.
        let mut r = SplitMix64::new(0);
        let want = [0xE220_A839_7B1D_CDAF_u64, 0x6E78_9E6A_A1B9_65F4, 0x06C4_5D18_8009_454F];
        for (k, w) in want.iter().enumerate() {
            assert_eq!(r.next_u64(), *w);
            assert_eq!(SplitMix64::nth(0, k as u64), *w);
        }
    }

    #[test]
    fn unit_maps_the_extremes_into_the_half_open_interval() {
        assert_eq!(unit(0).to_bits(), 0.0f64.to_bits());
        assert!(unit(u64::MAX) < 1.0);
        assert!(unit(u64::MAX) > 1.0 - 2.0 * f64::EPSILON);
    }
}
