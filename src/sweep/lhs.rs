//! Latin hypercube samples for sweep plans, from a seeded SplitMix64 (Steele, Lea and Flood,
//! "Fast splittable pseudorandom number generators", OOPSLA 2014; the same generator as the
//! seed paper's random input, SPEC §2.3). Each dimension gets its own Fisher–Yates permutation
//! of the n strata (drawn in order, dimension by dimension, from one stream seeded with the
//! plan's seed); the position inside a stratum comes from a second, random-access SplitMix64
//! stream, so a point costs O(1) and only the permutations (4 bytes per point and dimension)
//! are held.

/// The generator's name as recorded in manifests.
pub const GENERATOR: &str = "Latin hypercube: per dimension a Fisher-Yates permutation of the n strata \
from SplitMix64(seed) (draws j = floor(x * (i+1) / 2^64)), jitter inside the stratum from SplitMix64 \
output k = dim * n + i of a second stream seeded with the first stream's next output; u = (perm + jitter) / n";

use crate::rng::unit;
pub use crate::rng::SplitMix64;

/// A Latin hypercube of `n` points in `dims` dimensions.
#[derive(Debug, Clone)]
pub struct LatinHypercube {
    n: u64,
    perms: Vec<Vec<u32>>,
    jitter_seed: u64,
}

impl LatinHypercube {
    /// Draws the permutations (n ≤ 2^32 − 1 points; plans validate first).
    pub fn new(n: u64, dims: usize, seed: u64) -> Self {
        match Self::try_new(n, dims, seed) {
            Ok(l) => l,
            Err(e) => panic!("LHS: {e}"),
        }
    }

    /// [`LatinHypercube::new`], with the point count and the permutations' memory (4 bytes per
    /// point and dimension) checked: an error instead of a panic or an abort.
    pub fn try_new(n: u64, dims: usize, seed: u64) -> crate::Result<Self> {
        if n > u64::from(u32::MAX) {
            return Err(crate::Error::invalid("points", n, "at most 2^32 - 1 for lhs"));
        }
        let mut rng = SplitMix64::new(seed);
        let mut perms = Vec::with_capacity(dims);
        for _ in 0..dims {
            let mut p: Vec<u32> = Vec::new();
            p.try_reserve_exact(n as usize).map_err(|_| {
                crate::Error::Unsupported(format!(
                    "cannot allocate the Latin hypercube of {n} points x {dims} variables ({} bytes)",
                    n * dims as u64 * 4
                ))
            })?;
            p.extend(0..n as u32);
            for i in (1..p.len()).rev() {
                let j = ((u128::from(rng.next_u64()) * (i as u128 + 1)) >> 64) as usize;
                p.swap(i, j);
            }
            perms.push(p);
        }
        let jitter_seed = rng.next_u64();
        Ok(LatinHypercube { n, perms, jitter_seed })
    }

    /// Coordinate `dim` of point `index` (< n), in [0, 1).
    pub fn coordinate(&self, index: u64, dim: usize) -> f64 {
        let stratum = f64::from(self.perms[dim][index as usize]);
        let jitter = unit(SplitMix64::nth(self.jitter_seed, dim as u64 * self.n + index));
        (stratum + jitter) / self.n as f64
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn each_dimension_hits_every_stratum_once() {
        // Definition of a Latin hypercube.
        let n = 997;
        let l = LatinHypercube::new(n, 4, 42);
        for d in 0..4 {
            let mut hit = vec![0u32; n as usize];
            for i in 0..n {
                let u = l.coordinate(i, d);
                assert!((0.0..1.0).contains(&u));
                hit[(u * n as f64) as usize] += 1;
            }
            assert!(hit.iter().all(|&h| h == 1), "dim {d}");
        }
    }

    #[test]
    fn points_follow_the_recorded_generator_with_sequential_streams() {
        // The sample rebuilt from the words of GENERATOR (as recorded in the manifest) with
        // plain sequential SplitMix64 streams — the jitter stream stepped through output by
        // output instead of the random access `coordinate` uses.
        let (n, dims, seed) = (50u64, 3usize, 7u64);
        let l = LatinHypercube::new(n, dims, seed);
        let mut rng = SplitMix64::new(seed);
        let mut perms = Vec::new();
        for _ in 0..dims {
            let mut p: Vec<u64> = (0..n).collect();
            for i in (1..n as usize).rev() {
                let j = ((u128::from(rng.next_u64()) * (i as u128 + 1)) >> 64) as usize;
                p.swap(i, j);
            }
            perms.push(p);
        }
        let mut jitter = SplitMix64::new(rng.next_u64());
        for d in 0..dims {
            for i in 0..n {
                let u = (perms[d][i as usize] as f64 + jitter.next_f64()) / n as f64;
                assert_eq!(l.coordinate(i, d).to_bits(), u.to_bits(), "point {i} dim {d}");
            }
        }
    }

    #[test]
    fn seed_changes_the_sample() {
        let (a, c) = (LatinHypercube::new(50, 2, 1), LatinHypercube::new(50, 2, 2));
        let pts = |l: &LatinHypercube| (0..50).map(|i| l.coordinate(i, 1).to_bits()).collect::<Vec<_>>();
        assert_ne!(pts(&a), pts(&c));
    }
}
