//! The Sobol low-discrepancy sequence for sweep plans: unscrambled, base 2, 32-bit, in
//! Gray-code order (the order of Joe and Kuo's reference program and of SciPy's
//! `qmc.Sobol(scramble=False)`), with point 0 at the origin. Direction numbers: S. Joe and
//! F. Y. Kuo, "Constructing Sobol sequences with better two-dimensional projections", SIAM J.
//! Sci. Comput. 30 (2008) 2635–2654, file `new-joe-kuo-6.21201`, dimensions 1–4 (dimension 1
//! is the van der Corput sequence, all m_i = 1; dimensions 2–4 are the file's first three
//! rows). Any point is computed directly from its index, so a sweep case never depends on
//! which cases ran before it.

/// One row of `new-joe-kuo-6.21201`: degree `s`, coefficient bits `a`, initial `m_1 … m_s`.
struct JoeKuoRow {
    s: u32,
    a: u32,
    m: &'static [u32],
}

/// `new-joe-kuo-6.21201`, rows d = 2, 3, 4 (`d s a m_i`: `2 1 0 1`, `3 2 1 1 3`, `4 3 1 1 3 1`).
const JOE_KUO: [JoeKuoRow; 3] =
    [JoeKuoRow { s: 1, a: 0, m: &[1] }, JoeKuoRow { s: 2, a: 1, m: &[1, 3] }, JoeKuoRow { s: 3, a: 1, m: &[1, 3, 1] }];

/// Highest dimension available (the number of design variables, k1z c1z k2z c2z).
pub const MAX_DIM: usize = 4;

/// Bits per coordinate; the sequence has 2^32 distinct points.
pub const BITS: u32 = 32;

/// The generator's name as recorded in manifests.
pub const GENERATOR: &str = "Sobol sequence, unscrambled, Gray-code order, point 0 = origin; \
direction numbers of Joe & Kuo (2008), file new-joe-kuo-6.21201, dimensions 1-4 \
(1: van der Corput; 2: s=1 a=0 m=1; 3: s=2 a=1 m=1,3; 4: s=3 a=1 m=1,3,1); 32 bits";

/// Direction numbers `V[k]` (k = 0 … 31, left-aligned in 32 bits) of one dimension (0-based).
fn direction_numbers(dim: usize) -> [u32; BITS as usize] {
    let mut v = [0u32; BITS as usize];
    if dim == 0 {
        for (k, x) in v.iter_mut().enumerate() {
            *x = 1u32 << (31 - k);
        }
        return v;
    }
    let row = &JOE_KUO[dim - 1];
    let s = row.s as usize;
    for k in 0..s {
        v[k] = row.m[k] << (31 - k);
    }
    for k in s..BITS as usize {
        let mut x = v[k - s] ^ (v[k - s] >> s);
        for j in 1..s {
            if (row.a >> (s - 1 - j)) & 1 == 1 {
                x ^= v[k - j];
            }
        }
        v[k] = x;
    }
    v
}

/// A Sobol generator over the first `dims` dimensions.
#[derive(Debug, Clone)]
pub struct Sobol {
    v: Vec<[u32; BITS as usize]>,
}

impl Sobol {
    /// A generator of `dims` ≤ [`MAX_DIM`] dimensions (panics above: plans validate first).
    pub fn new(dims: usize) -> Sobol {
        assert!(dims <= MAX_DIM, "Sobol: at most {MAX_DIM} dimensions");
        Sobol { v: (0..dims).map(direction_numbers).collect() }
    }

    /// Coordinate `dim` of point `index` (< 2^32), in [0, 1): the XOR of the direction numbers
    /// selected by the bits of the Gray code of `index`.
    pub fn coordinate(&self, index: u64, dim: usize) -> f64 {
        let g = index ^ (index >> 1);
        let mut x = 0u32;
        for (k, vk) in self.v[dim].iter().enumerate() {
            if (g >> k) & 1 == 1 {
                x ^= vk;
            }
        }
        f64::from(x) / 4_294_967_296.0
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn first_points_match_the_published_two_dimensional_sequence() {
        // SciPy documentation, `qmc.Sobol(d=2, scramble=False).random_base2(m=3)` (same
        // Joe–Kuo numbers, same order): exact binary fractions.
        let want = [
            [0.0, 0.0],
            [0.5, 0.5],
            [0.75, 0.25],
            [0.25, 0.75],
            [0.375, 0.375],
            [0.875, 0.875],
            [0.625, 0.125],
            [0.125, 0.625],
        ];
        let s = Sobol::new(2);
        for (i, w) in want.iter().enumerate() {
            for d in 0..2 {
                assert!((s.coordinate(i as u64, d) - w[d]).abs() < 1e-15, "point {i} dim {d}");
            }
        }
    }

    #[test]
    fn first_points_match_the_published_sequence_in_dimensions_3_and_4() {
        // The published sequence: SciPy 1.17 `qmc.Sobol(d=4, scramble=False).random(16)`,
        // columns 3 and 4 (SciPy ships Joe & Kuo's new-joe-kuo-6.21201 direction numbers,
        // unscrambled, Gray-code order, point 0 = origin, so its first points are Joe & Kuo's
        // sequence). Exact binary fractions.
        let want3: [f64; 16] = [
            0.0, 0.5, 0.25, 0.75, 0.625, 0.125, 0.875, 0.375, 0.9375, 0.4375, 0.6875, 0.1875, 0.3125, 0.8125, 0.0625,
            0.5625,
        ];
        let want4: [f64; 16] = [
            0.0, 0.5, 0.25, 0.75, 0.875, 0.375, 0.625, 0.125, 0.4375, 0.9375, 0.1875, 0.6875, 0.5625, 0.0625, 0.8125,
            0.3125,
        ];
        let s = Sobol::new(4);
        for i in 0..16 {
            assert_eq!(s.coordinate(i as u64, 2).to_bits(), want3[i].to_bits(), "point {i} dim 3");
            assert_eq!(s.coordinate(i as u64, 3).to_bits(), want4[i].to_bits(), "point {i} dim 4");
        }
    }

    #[test]
    fn every_dimension_stratifies_each_power_of_two_prefix() {
        // Property of every Sobol dimension (each is a (0,1)-sequence in base 2): the first
        // 2^m points hit each interval [k/2^m, (k+1)/2^m) exactly once.
        let s = Sobol::new(MAX_DIM);
        for m in [1u32, 4, 8, 10] {
            let n = 1usize << m;
            for d in 0..MAX_DIM {
                let mut hit = vec![0u32; n];
                for i in 0..n {
                    hit[(s.coordinate(i as u64, d) * n as f64) as usize] += 1;
                }
                assert!(hit.iter().all(|&h| h == 1), "dim {d}, m {m}");
            }
        }
    }

    #[test]
    fn two_dimensional_projections_are_nets() {
        // Joe & Kuo chose their numbers for good 2-D projections; dims 1–2 of any Sobol
        // sequence form a (0, m, 2)-net: every 2^a × 2^(m−a) box holds exactly one of the first
        // 2^m points. For the other pairs, at most 2^t points with t ≤ 1 for these m.
        let s = Sobol::new(MAX_DIM);
        let m = 6u32;
        let n = 1usize << m;
        for (d1, d2, t) in [(0, 1, 0u32), (0, 2, 1), (1, 2, 1), (0, 3, 1), (2, 3, 1), (1, 3, 1)] {
            for a in 0..=m {
                let (nx, ny) = (1usize << a, 1usize << (m - a));
                let mut hit = vec![0u32; n];
                for i in 0..n {
                    let x = (s.coordinate(i as u64, d1) * nx as f64) as usize;
                    let y = (s.coordinate(i as u64, d2) * ny as f64) as usize;
                    hit[x * ny + y] += 1;
                }
                assert!(hit.iter().all(|&h| h <= 1 << t), "dims {d1},{d2}, a {a}");
            }
        }
    }
}
