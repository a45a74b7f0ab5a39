//! The Sobol low-discrepancy sequence for sweep plans: unscrambled, base 2, 32-bit, in
//! Gray-code order (the order of Joe and Kuo's reference program and of SciPy's
//! `qmc.Sobol(scramble=False)`), with point 0 at the origin. Direction numbers: S. Joe and
//! F. Y. Kuo, "Constructing Sobol sequences with better two-dimensional projections", SIAM J.
//! Sci. Comput. 30 (2008) 2635–2654, file `new-joe-kuo-6.21201`, dimensions 1–12 (dimension 1
//! is the van der Corput sequence, all m_i = 1; dimensions 2–12 are the file's first eleven
//! rows: enough for the 2d dimensions of a Saltelli design over all d ≤ 6 sweep variables).
//! Any point is
//! computed directly from its index, so a sweep case never depends on which cases ran before it.

/// One row of `new-joe-kuo-6.21201`: degree `s`, coefficient bits `a`, initial `m_1 … m_s`.
struct JoeKuoRow {
    s: u32,
    a: u32,
    m: &'static [u32],
}

/// `new-joe-kuo-6.21201`, rows d = 2 … 12 (`d s a m_i`): `2 1 0 1`, `3 2 1 1 3`, `4 3 1 1 3 1`,
/// `5 3 2 1 1 1`, `6 4 1 1 1 3 3`, `7 4 4 1 3 5 13`, `8 5 2 1 1 5 5 17`, `9 5 4 1 1 5 5 5`,
/// `10 5 7 1 1 7 11 19`, `11 5 11 1 1 5 1 1`, `12 5 13 1 1 1 3 11`.
const JOE_KUO: [JoeKuoRow; 11] = [
    JoeKuoRow { s: 1, a: 0, m: &[1] },
    JoeKuoRow { s: 2, a: 1, m: &[1, 3] },
    JoeKuoRow { s: 3, a: 1, m: &[1, 3, 1] },
    JoeKuoRow { s: 3, a: 2, m: &[1, 1, 1] },
    JoeKuoRow { s: 4, a: 1, m: &[1, 1, 3, 3] },
    JoeKuoRow { s: 4, a: 4, m: &[1, 3, 5, 13] },
    JoeKuoRow { s: 5, a: 2, m: &[1, 1, 5, 5, 17] },
    JoeKuoRow { s: 5, a: 4, m: &[1, 1, 5, 5, 5] },
    JoeKuoRow { s: 5, a: 7, m: &[1, 1, 7, 11, 19] },
    JoeKuoRow { s: 5, a: 11, m: &[1, 1, 5, 1, 1] },
    JoeKuoRow { s: 5, a: 13, m: &[1, 1, 1, 3, 11] },
];

/// Highest dimension available: twice the six sweep variables (k1z c1z k2z c2z bending_hz c2r),
/// the matrices A and B of a Saltelli design side by side.
pub const MAX_DIM: usize = 12;

/// Bits per coordinate; the sequence has 2^32 distinct points.
pub const BITS: u32 = 32;

/// The generator's name as recorded in manifests for a plan of `dims` dimensions: the direction
/// numbers of the dimensions used (at least 1-4, the text of plans before dimension 5 existed).
pub fn generator(dims: usize) -> String {
    let used = dims.clamp(4, MAX_DIM);
    let rows: Vec<String> = JOE_KUO[..used - 1]
        .iter()
        .enumerate()
        .map(|(i, r)| {
            let m: Vec<String> = r.m.iter().map(u32::to_string).collect();
            format!("{}: s={} a={} m={}", i + 2, r.s, r.a, m.join(","))
        })
        .collect();
    format!(
        "Sobol sequence, unscrambled, Gray-code order, point 0 = origin; direction numbers of Joe & Kuo \
         (2008), file new-joe-kuo-6.21201, dimensions 1-{used} (1: van der Corput; {}); 32 bits",
        rows.join("; ")
    )
}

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
    fn dimensions_5_to_10_match_the_published_sequence() {
        // SciPy 1.17.1 `qmc.Sobol(d=10, scramble=False).random(32)`, columns 5–10, times 32
        // (exact binary fractions), and `qmc.Sobol(d=10, scramble=False, bits=32)` points 1000,
        // 12345 and 131071 times 2^32 (all ten columns). SciPy ships Joe & Kuo's
        // new-joe-kuo-6.21201 direction numbers (its `_sobol_direction_numbers.npz` holds the
        // rows of JOE_KUO: polynomials 3, 7, 11, 13, 19, 25, 37, 41, 47 and their m_i).
        let want: [[u32; 32]; 6] = [
            [
                0, 16, 24, 8, 12, 28, 20, 4, 18, 2, 10, 26, 30, 14, 6, 22, 9, 25, 17, 1, 5, 21, 29, 13, 27, 11, 3, 19,
                23, 7, 15, 31,
            ],
            [
                0, 16, 24, 8, 4, 20, 28, 12, 10, 26, 18, 2, 14, 30, 22, 6, 31, 15, 7, 23, 27, 11, 3, 19, 21, 5, 13, 29,
                17, 1, 9, 25,
            ],
            [
                0, 16, 8, 24, 12, 28, 4, 20, 14, 30, 6, 22, 2, 18, 10, 26, 17, 1, 25, 9, 29, 13, 21, 5, 31, 15, 23, 7,
                19, 3, 27, 11,
            ],
            [
                0, 16, 24, 8, 28, 12, 4, 20, 30, 14, 6, 22, 2, 18, 26, 10, 27, 11, 3, 19, 7, 23, 31, 15, 5, 21, 29, 13,
                25, 9, 1, 17,
            ],
            [
                0, 16, 24, 8, 28, 12, 4, 20, 30, 14, 6, 22, 2, 18, 26, 10, 15, 31, 23, 7, 19, 3, 11, 27, 17, 1, 9, 25,
                13, 29, 21, 5,
            ],
            [
                0, 16, 24, 8, 20, 4, 12, 28, 10, 26, 18, 2, 30, 14, 6, 22, 5, 21, 29, 13, 17, 1, 9, 25, 15, 31, 23, 7,
                27, 11, 3, 19,
            ],
        ];
        let s = Sobol::new(10);
        assert_first_32(&s, 4, &want);
        let far: [(u64, [u32; 10]); 3] = [
            (
                1000,
                [
                    943718400, 415236096, 2227175424, 2906652672, 1203765248, 3896508416, 197132288, 3862953984,
                    2151677952, 297795584,
                ],
            ),
            (
                12345,
                [
                    2752774144, 3493593088, 688652288, 2262564864, 3816030208, 252968960, 546570240, 486801408,
                    3443785728, 1845231616,
                ],
            ),
            (
                131071,
                [
                    32768, 2147516416, 3900735488, 546275328, 579305472, 1207992320, 3329785856, 438599680, 4071784448,
                    171606016,
                ],
            ),
        ];
        for (i, w) in far {
            assert_point_32_bits(&s, 0, i, &w);
        }
    }

    #[test]
    fn dimensions_11_and_12_match_the_published_sequence() {
        // SciPy 1.17.1 `qmc.Sobol(d=12, scramble=False).random(32)`, columns 11 and 12, times 32,
        // and `qmc.Sobol(d=12, scramble=False, bits=32)` points 1000, 12345 and 131071 times 2^32
        // (the Saltelli matrices of six variables use them).
        let want: [[u32; 32]; 2] = [
            [
                0, 16, 24, 8, 28, 12, 4, 20, 22, 6, 14, 30, 10, 26, 18, 2, 3, 19, 27, 11, 31, 15, 7, 23, 21, 5, 13, 29,
                9, 25, 17, 1,
            ],
            [
                0, 16, 24, 8, 12, 28, 20, 4, 2, 18, 26, 10, 14, 30, 22, 6, 13, 29, 21, 5, 1, 17, 25, 9, 15, 31, 23, 7,
                3, 19, 27, 11,
            ],
        ];
        let s = Sobol::new(12);
        assert_first_32(&s, 10, &want);
        for (i, w) in [
            (1000u64, [364904448u32, 1094713344]),
            (12345, [319029248, 2571894784]),
            (131071, [1041072128, 1846771712]),
        ] {
            assert_point_32_bits(&s, 10, i, &w);
        }
    }

    /// Points 0–31 of the dimensions `first`, `first + 1`, … (0-based) equal the published
    /// columns `cols` (times 32: exact binary fractions).
    fn assert_first_32(s: &Sobol, first: usize, cols: &[[u32; 32]]) {
        for (k, col) in cols.iter().enumerate() {
            for (i, &w) in col.iter().enumerate() {
                let got = s.coordinate(i as u64, first + k).to_bits();
                assert_eq!(got, (f64::from(w) / 32.0).to_bits(), "point {i} dim {}", first + k + 1);
            }
        }
    }

    /// Point `i`'s coordinates from dimension `first` (0-based) on equal the published 32-bit
    /// values `w` (times 2^32).
    fn assert_point_32_bits(s: &Sobol, first: usize, i: u64, w: &[u32]) {
        for (k, &x) in w.iter().enumerate() {
            let got = s.coordinate(i, first + k).to_bits();
            assert_eq!(got, (f64::from(x) / 4_294_967_296.0).to_bits(), "point {i} dim {}", first + k + 1);
        }
    }

    #[test]
    fn the_generator_text_of_four_dimensions_is_unchanged() {
        // The text manifests recorded before dimensions 5-10 were added (plans of up to four
        // variables keep byte-identical manifests).
        let old = "Sobol sequence, unscrambled, Gray-code order, point 0 = origin; direction numbers of Joe & Kuo \
            (2008), file new-joe-kuo-6.21201, dimensions 1-4 (1: van der Corput; 2: s=1 a=0 m=1; 3: s=2 a=1 m=1,3; \
            4: s=3 a=1 m=1,3,1); 32 bits";
        for dims in 1..=4 {
            assert_eq!(generator(dims), old);
        }
        assert!(
            generator(10).contains("dimensions 1-10") && generator(10).ends_with("10: s=5 a=7 m=1,1,7,11,19); 32 bits")
        );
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
