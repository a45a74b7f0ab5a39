//! The shortest round-trip text of many floats at once: the bytes of the `zmij` crate's
//! `format_finite` (serde_json's formatter), value by value, eight values at a time with
//! AVX-512 or four with AVX2.
//!
//! The shortest round-trip text of a float is the shortest decimal that reads back to its bits
//! (of two such, the nearer). zmij (Victor Zverovich's algorithm, ported to Rust by David
//! Tolnay; MIT licence) finds it by Schubfach's method with Xiang JunBo's scaling: the binary
//! significand, shifted, times the 128-bit significand of a power of ten, gives the 15- or
//! 16-digit shorter candidate, whether it lies inside the rounding interval, and the digit
//! after it. The AVX-512 path computes the same quantities with the same integer operations
//! (its `to_decimal` for a regular double) for eight lanes at once: the 64 × 64-bit products
//! from 32-bit ones, the powers of ten from registers. It then writes the 17 digits with
//! multiplications and shifts (four, two, then one digit per field) and lays each value out
//! by a byte permutation (two shuffles and a blend) from a table of zmij's layouts without an
//! exponent (`300.0`, `12.34`, `0.001234`).
//!
//! A lane takes that path when its value is positive, normal, not a power of two (whose
//! rounding interval is lopsided) and at least 10⁻⁵ and below 10¹⁶ (what zmij writes without
//! an exponent). Every other value (zero, negative, subnormal, a power of two, one written with
//! an exponent, NaN, ±∞) is written by zmij itself, as is every value on a CPU without AVX2 or
//! with the baseline kernel choice (`RIDEOPT_KERNEL`, see [`crate::response::simd`]). The AVX2
//! path does the AVX-512 one's steps four lanes at a time, with what AVX2 lacks built from what
//! it has. The tests hold every path to zmij's bytes on millions of values.

use crate::response::simd::{selected_kernel, Kernel};
use std::fmt::Write as _;

/// Appends `,` and the shortest round-trip text of each value of `vals` to `out`: the bytes of
/// [`push_one`] for each value in turn.
pub fn push_each(out: &mut String, vals: &[f64]) {
    push_each_on(path(), out, vals, None);
}

/// [`push_each`] with `,` and `text` after the first `at` values (`at` ≤ `vals.len()`): a CSV
/// row's floats around its status in one pass.
pub fn push_each_around(out: &mut String, vals: &[f64], at: usize, text: &str) {
    push_each_on(path(), out, vals, Some((at, text)));
}

/// Appends `,` and `v` in shortest round-trip form with zmij (`NaN`, `inf`, `-inf` for values
/// that are not finite).
pub fn push_one(out: &mut String, v: f64) {
    out.push(',');
    if v.is_finite() {
        out.push_str(zmij::Buffer::new().format_finite(v));
    } else {
        let _ = write!(out, "{v}");
    }
}

/// How [`push_each`] writes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Path {
    /// Eight values at a time (AVX-512 F, BW, DQ and CD, with AVX2: Skylake-SP, Zen 4 and later).
    Avx512,
    /// Four values at a time (AVX2).
    Avx2,
    /// zmij, value by value.
    Scalar,
}

impl Path {
    /// True when this CPU can take the path.
    pub fn is_supported(self) -> bool {
        #[cfg(target_arch = "x86_64")]
        {
            use std::arch::is_x86_feature_detected as has;
            match self {
                Path::Scalar => true,
                Path::Avx2 => has!("avx2"),
                Path::Avx512 => {
                    has!("avx512f") && has!("avx512bw") && has!("avx512dq") && has!("avx512cd") && has!("avx2")
                }
            }
        }
        #[cfg(not(target_arch = "x86_64"))]
        {
            self == Path::Scalar
        }
    }
}

/// The path [`push_each`] takes: the widest vector path the kernel choice allows
/// ([`selected_kernel`]: `RIDEOPT_KERNEL`, else the widest the CPU has) and the CPU has, else
/// zmij.
pub fn path() -> Path {
    let allowed: &[Path] = match selected_kernel() {
        Kernel::Avx512 => &[Path::Avx512, Path::Avx2],
        Kernel::Avx2 => &[Path::Avx2],
        _ => &[],
    };
    allowed.iter().copied().find(|p| p.is_supported()).unwrap_or(Path::Scalar)
}

/// [`push_each`] (with `insert`: [`push_each_around`]) on the given path (the tests compare the
/// paths; one the CPU cannot take writes as the scalar one).
pub fn push_each_on(path: Path, out: &mut String, vals: &[f64], insert: Option<(usize, &str)>) {
    if let Some((at, _)) = insert {
        assert!(at <= vals.len(), "insertion point {at} past {} values", vals.len());
    }
    #[cfg(target_arch = "x86_64")]
    if path != Path::Scalar && path.is_supported() {
        // SAFETY: the CPU has the features the variant is compiled for.
        unsafe {
            match path {
                Path::Avx512 => avx512::push_each(out, vals, insert),
                _ => avx2::push_each(out, vals, insert),
            }
        }
        return;
    }
    let (at, text) = insert.unwrap_or((usize::MAX, ""));
    for (i, &v) in vals.iter().enumerate() {
        if i == at {
            out.push(',');
            out.push_str(text);
        }
        push_one(out, v);
    }
    if at == vals.len() {
        out.push(',');
        out.push_str(text);
    }
}

/// `,` and `v` as [`push_one`] writes them, at the start of 32 bytes, and their length (at
/// most 25).
#[cold]
#[inline(never)]
#[cfg_attr(not(target_arch = "x86_64"), allow(dead_code))]
fn write_one(v: f64) -> ([u8; 32], usize) {
    let mut b = zmij::Buffer::new();
    let s = if v.is_finite() {
        b.format_finite(v)
    } else if v.is_nan() {
        "NaN"
    } else if v > 0.0 {
        "inf"
    } else {
        "-inf"
    };
    let mut t = [0; 32];
    t[0] = b',';
    t[1..=s.len()].copy_from_slice(s.as_bytes());
    (t, s.len() + 1)
}

/// 10¹⁵: a shorter candidate from here on has 16 digits, below it 15.
const THRESHOLD: u64 = 1_000_000_000_000_000;
/// The decimal exponents e of the text (`d.ddd × 10^e`) that zmij writes without an exponent,
/// from `E_MIN`: −5 ..= 15.
const E_MIN: i64 = -5;
const E_COUNT: usize = 21;
/// The powers of ten the path scales by: 10^k for k in −1 ..= 20 (k = 14 − e or 15 − e).
const K_COUNT: usize = 22;

/// The 128-bit significands of 10^k for k in −1 ..= 20, rounded down and normalised (top bit
/// set), as zmij's table holds them: the high words, then the low words, each padded to 24
/// (three registers). 10^k for k ≥ 0 is exact in 128 bits; 10⁻¹ is 0.cccc… in hexadecimal.
#[cfg_attr(not(target_arch = "x86_64"), allow(dead_code))]
static POW10_WORDS: [[u64; 24]; 2] = {
    let mut t = [[0; 24]; 2];
    t[0][0] = 0xcccc_cccc_cccc_cccc;
    t[1][0] = 0xcccc_cccc_cccc_cccc;
    let mut k = 1;
    let mut p: u128 = 1;
    while k < K_COUNT {
        let n = p << p.leading_zeros();
        t[0][k] = (n >> 64) as u64;
        t[1][k] = n as u64;
        p *= 10;
        k += 1;
    }
    t
};

/// Indices into a lane's 32 source bytes: the 17 digits are bytes 0 … 16, then `0`, `.`, `,`.
const ZERO: u8 = 17;
const POINT: u8 = 18;
const COMMA: u8 = 19;

/// The byte permute of each layout, by decimal exponent e (−5 ..= 15) and number of
/// significant digits l (1 ..= 17), at `(e + 5) · 17 + l − 1`: `,` and then zmij's text.
/// l ≤ e + 1: the digits, zeros up to e + 1 digits and `.0`; 0 ≤ e < l − 1: the digits with
/// `.` after e + 1 of them; e < 0: `0.`, −e − 1 zeros and the digits.
#[cfg_attr(not(target_arch = "x86_64"), allow(dead_code))]
static LAYOUT: [[u8; 32]; E_COUNT * 17] = {
    let mut t = [[ZERO; 32]; E_COUNT * 17];
    let mut i = 0;
    while i < t.len() {
        let (e, l) = ((i / 17) as i64 + E_MIN, (i % 17) as i64 + 1);
        let c = &mut t[i];
        c[0] = COMMA;
        let mut k = 0;
        if l - 1 <= e {
            while k <= e {
                c[k as usize + 1] = if k < l { k as u8 } else { ZERO };
                k += 1;
            }
            c[e as usize + 2] = POINT;
        } else if e >= 0 {
            while k < l {
                c[(k + 1 + (k > e) as i64) as usize] = k as u8;
                k += 1;
            }
            c[e as usize + 2] = POINT;
        } else {
            c[2] = POINT;
            while k < l {
                c[(2 - e + k) as usize] = k as u8;
                k += 1;
            }
        }
        i += 1;
    }
    t
};

/// The length of each layout's text with its comma (as [`LAYOUT`]): l ≤ e + 1: e + 4;
/// 0 ≤ e < l − 1: l + 2; e < 0: l − e + 2.
#[cfg_attr(not(target_arch = "x86_64"), allow(dead_code))]
static LAYOUT_LEN: [u8; E_COUNT * 17] = {
    let mut t = [0; E_COUNT * 17];
    let mut i = 0;
    while i < t.len() {
        let (e, l) = ((i / 17) as i64 + E_MIN, (i % 17) as i64 + 1);
        t[i] = (if l - 1 <= e {
            e + 4
        } else if e >= 0 {
            l + 2
        } else {
            l - e + 2
        }) as u8;
        i += 1;
    }
    t
};

#[cfg(target_arch = "x86_64")]
mod avx512 {
    use super::{E_COUNT, E_MIN, K_COUNT, POW10_WORDS, THRESHOLD};
    use std::arch::x86_64::*;

    /// [`super::push_each_on`] eight values at a time.
    ///
    /// # Safety
    /// The CPU must support AVX-512 F, BW, DQ and CD, and AVX2.
    #[target_feature(enable = "avx512f,avx512bw,avx512dq,avx512cd,avx2")]
    pub(super) unsafe fn push_each(out: &mut String, vals: &[f64], insert: Option<(usize, &str)>) {
        use super::avx2::{push_groups, GROUP};
        let fill = |group: &[f64], rows: &mut [[u64; 4]; GROUP], info: &mut [u64; GROUP]| {
            for (j, block) in group.chunks(8).enumerate() {
                // SAFETY: the load reads the block's values only (the mask); the stores
                // write rows and infos of the block's eight lanes (the group holds them).
                unsafe {
                    let mask = ((1u32 << block.len()) - 1) as u8;
                    let bits = _mm512_maskz_loadu_epi64(mask, block.as_ptr().cast());
                    let (w0, w1, w2, inf) = lanes(bits);
                    store_rows((&mut rows[8 * j..8 * j + 8]).try_into().unwrap(), w0, w1, w2);
                    _mm512_storeu_si512(info[8 * j..].as_mut_ptr().cast(), inf);
                }
            }
        };
        // SAFETY: the CPU has AVX2 (the caller's promise).
        unsafe { push_groups(out, vals, insert, fill) }
    }

    /// Which of eight values take this path (bit i for value i), for the tests.
    ///
    /// # Safety
    /// As [`push_each`].
    #[cfg(test)]
    #[target_feature(enable = "avx512f,avx512bw,avx512dq,avx512cd")]
    pub(super) unsafe fn on_path(vals: &[f64; 8]) -> u8 {
        // SAFETY: eight values are read.
        let (_, _, _, index) = lanes(unsafe { _mm512_loadu_si512(vals.as_ptr().cast()) });
        !_mm512_cmpeq_epu64_mask(index, c(!0))
    }

    /// The three source words of each lane into its row (the fourth word unused).
    #[inline]
    #[target_feature(enable = "avx512f")]
    fn store_rows(rows: &mut [[u64; 4]; 8], w0: __m512i, w1: __m512i, w2: __m512i) {
        for p in 0..4 {
            let l = 2 * p as i64;
            let a = _mm512_permutex2var_epi64(w0, _mm512_set_epi64(0, 0, 9 + l, 1 + l, 0, 0, 8 + l, l), w1);
            let r = _mm512_permutex2var_epi64(a, _mm512_set_epi64(0, 9 + l, 5, 4, 0, 8 + l, 1, 0), w2);
            // SAFETY: rows 2p and 2p + 1 are 64 contiguous bytes.
            unsafe { _mm512_storeu_si512(rows[2 * p].as_mut_ptr().cast(), r) };
        }
    }

    #[inline]
    #[target_feature(enable = "avx512f")]
    fn c(x: u64) -> __m512i {
        _mm512_set1_epi64(x as i64)
    }

    /// The high and low words of the 128-bit products of the lanes of `a` and `b`.
    #[inline]
    #[target_feature(enable = "avx512f")]
    fn mul_wide(a: __m512i, b: __m512i) -> (__m512i, __m512i) {
        let (a1, b1) = (_mm512_srli_epi64::<32>(a), _mm512_srli_epi64::<32>(b));
        let p00 = _mm512_mul_epu32(a, b);
        let p01 = _mm512_mul_epu32(a, b1);
        let p10 = _mm512_mul_epu32(a1, b);
        let p11 = _mm512_mul_epu32(a1, b1);
        let m = c(0xffff_ffff);
        let mut mid = _mm512_add_epi64(
            _mm512_add_epi64(_mm512_srli_epi64::<32>(p00), _mm512_and_si512(p01, m)),
            _mm512_and_si512(p10, m),
        );
        // Opaque to the compiler, which otherwise sees the 64-bit high product in these
        // 32-bit ones and computes it lane by lane in scalar registers.
        // SAFETY: an empty instruction template.
        unsafe { std::arch::asm!("/* {0} */", inout(zmm_reg) mid, options(pure, nomem, nostack)) };
        let hi = _mm512_add_epi64(
            _mm512_add_epi64(p11, _mm512_srli_epi64::<32>(p01)),
            _mm512_add_epi64(_mm512_srli_epi64::<32>(p10), _mm512_srli_epi64::<32>(mid)),
        );
        // The low word: mid's low half over p00's low half.
        let lo = _mm512_mask_blend_epi32(0x5555, _mm512_slli_epi64::<32>(mid), p00);
        (hi, lo)
    }

    /// Eight decimal digits of each lane (< 10⁸) as bytes 0 … 9, the first in the lowest byte.
    #[inline]
    #[target_feature(enable = "avx512f,avx512bw")]
    fn bcd8(x: __m512i) -> __m512i {
        // abcd·2³² + efgh, then ab·2¹⁶ + cd in each half, then a·2⁸ + b in each quarter.
        let q = _mm512_srli_epi64::<40>(_mm512_mul_epu32(x, c(109_951_163)));
        let y = _mm512_add_epi64(x, _mm512_mul_epu32(q, c((1 << 32) - 10_000)));
        let q = _mm512_and_si512(
            _mm512_srli_epi32::<19>(_mm512_mullo_epi32(y, _mm512_set1_epi32(5243))),
            _mm512_set1_epi32(0x7f),
        );
        let y = _mm512_add_epi32(y, _mm512_mullo_epi32(q, _mm512_set1_epi32((1 << 16) - 100)));
        let q = _mm512_and_si512(
            _mm512_srli_epi16::<10>(_mm512_mullo_epi16(y, _mm512_set1_epi16(103))),
            _mm512_set1_epi16(0xf),
        );
        let y = _mm512_add_epi16(y, _mm512_mullo_epi16(q, _mm512_set1_epi16((1 << 8) - 10)));
        let swap = _mm512_set_epi64(
            0x08090a0b0c0d0e0f,
            0x0001020304050607,
            0x08090a0b0c0d0e0f,
            0x0001020304050607,
            0x08090a0b0c0d0e0f,
            0x0001020304050607,
            0x08090a0b0c0d0e0f,
            0x0001020304050607,
        );
        _mm512_shuffle_epi8(y, swap)
    }

    /// `x / d` and `x % d` per lane, for x < 2⁵⁷: a double estimate, corrected by one.
    #[inline]
    #[target_feature(enable = "avx512f,avx512dq")]
    fn div_rem(x: __m512i, d: u64, inv: f64) -> (__m512i, __m512i) {
        let q = _mm512_cvttpd_epi64(_mm512_mul_pd(_mm512_cvtepi64_pd(x), _mm512_set1_pd(inv)));
        let r = _mm512_sub_epi64(x, _mm512_mullo_epi64(q, c(d)));
        let lo = _mm512_cmplt_epi64_mask(r, _mm512_setzero_si512());
        let hi = _mm512_cmpge_epi64_mask(r, c(d));
        let q = _mm512_mask_add_epi64(_mm512_mask_sub_epi64(q, lo, q, c(1)), hi, q, c(1));
        let r = _mm512_mask_sub_epi64(_mm512_mask_add_epi64(r, lo, r, c(d)), hi, r, c(d));
        (q, r)
    }

    /// The lanes of eight values (their bits): the three source words and the layout index of
    /// each (as [`super::avx2::push_groups`] takes them). The steps of zmij's `to_decimal` for a
    /// regular double and of its `write`, branch-free.
    #[inline]
    #[target_feature(enable = "avx512f,avx512bw,avx512dq,avx512cd")]
    fn lanes(bits: __m512i) -> (__m512i, __m512i, __m512i, __m512i) {
        let raw_exp = _mm512_srli_epi64::<52>(bits);
        let frac = _mm512_and_si512(bits, c((1 << 52) - 1));
        let cc = _mm512_or_si512(frac, c(1 << 52));
        let bin_exp = _mm512_sub_epi64(raw_exp, c(1075));
        let dec_exp = _mm512_srai_epi64::<20>(_mm512_mullo_epi64(bin_exp, c(315_653)));
        // Table row −dec_exp (k = −dec_exp − 1 from −1).
        let row = _mm512_sub_epi64(_mm512_setzero_si512(), dec_exp);
        let in_table = _mm512_cmplt_epu64_mask(row, c(K_COUNT as u64));
        let row = _mm512_maskz_mov_epi64(in_table, row);
        // The table's 22 rows from registers (three of eight words for each half).
        // SAFETY: each load reads 8 of the 24 words.
        let [phi, plo] = POW10_WORDS.map(|t| unsafe {
            let w = |i: usize| _mm512_loadu_si512(t[8 * i..].as_ptr().cast());
            let low = _mm512_permutex2var_epi64(w(0), row, w(1));
            _mm512_mask_permutexvar_epi64(low, _mm512_cmpge_epu64_mask(row, c(16)), row, w(2))
        });
        let neg = _mm512_sub_epi64(c(!0), dec_exp); // −(dec_exp + 1)
        let shift = _mm512_add_epi64(
            _mm512_add_epi64(bin_exp, _mm512_srai_epi64::<16>(_mm512_mullo_epi64(neg, c(217_707)))),
            c(7),
        );
        let shift_ok = _mm512_cmple_epu64_mask(_mm512_sub_epi64(shift, c(3)), c(4));
        let shift = _mm512_and_si512(shift, c(7));
        // 1 for an even significand (zmij closes its interval then). In this path's range no
        // interval end is a decimal of 16 digits or fewer, so it changes no result here (with it
        // left out, 10⁹ values checked offline gave the same text); kept as zmij computes it.
        let even = _mm512_andnot_si512(cc, c(1));
        let y = _mm512_sllv_epi64(cc, shift);
        let (p_hi, p_lo) = mul_wide(phi, y);
        let (q_hi, _) = mul_wide(plo, y);
        let lo = _mm512_add_epi64(p_lo, q_hi);
        let hi = _mm512_mask_add_epi64(p_hi, _mm512_cmplt_epu64_mask(lo, p_lo), p_hi, c(1));
        let integral = _mm512_srli_epi64::<6>(hi);
        let fractional = _mm512_or_si512(_mm512_slli_epi64::<58>(hi), _mm512_srli_epi64::<6>(lo));
        let half_ulp = _mm512_add_epi64(_mm512_srlv_epi64(phi, _mm512_sub_epi64(c(7), shift)), even);
        let round_up = _mm512_cmplt_epu64_mask(_mm512_add_epi64(fractional, half_ulp), fractional);
        let round_down = _mm512_cmpgt_epu64_mask(half_ulp, fractional);
        let sig = _mm512_mask_add_epi64(integral, round_up, integral, c(1));
        let f8 = _mm512_slli_epi64::<3>(fractional);
        let s = _mm512_add_epi64(f8, _mm512_slli_epi64::<1>(fractional));
        let d_hi = _mm512_add_epi64(_mm512_srli_epi64::<61>(fractional), _mm512_srli_epi64::<63>(fractional));
        let d_hi = _mm512_mask_add_epi64(d_hi, _mm512_cmplt_epu64_mask(s, f8), d_hi, c(1));
        let s2 = _mm512_add_epi64(s, c((1 << 63) + 6));
        let digit = _mm512_mask_add_epi64(d_hi, _mm512_cmplt_epu64_mask(s2, s), d_hi, c(1));
        let digit = _mm512_mask_mov_epi64(digit, _mm512_cmpeq_epu64_mask(fractional, c(1 << 62)), c(2));
        let has_last = !(round_up | round_down);
        let extra = _mm512_cmpge_epu64_mask(sig, c(THRESHOLD));
        let e = _mm512_mask_add_epi64(_mm512_add_epi64(dec_exp, c(15)), extra, dec_exp, c(16));
        let n = _mm512_add_epi64(
            _mm512_add_epi64(_mm512_slli_epi64::<3>(sig), _mm512_slli_epi64::<1>(sig)),
            _mm512_maskz_mov_epi64(has_last, digit),
        );
        let n17 = _mm512_mask_add_epi64(n, !extra, _mm512_slli_epi64::<3>(n), _mm512_slli_epi64::<1>(n));
        let (a, b) = div_rem(n17, 1_000_000_000, 1e-9);
        let c8 = _mm512_srli_epi64::<35>(_mm512_mul_epu32(b, c(0xcccc_cccd)));
        let d16 = _mm512_sub_epi64(b, _mm512_add_epi64(_mm512_slli_epi64::<3>(c8), _mm512_slli_epi64::<1>(c8)));
        let (b0, b1) = (bcd8(a), bcd8(c8));
        // Trailing zero digits (without the last digit): 0 if d16 ≠ 0, else 1 + those of b1,
        // and 8 more plus those of b0 when b1 is 0.
        let lz = |x| _mm512_srli_epi64::<3>(_mm512_lzcnt_epi64(x));
        let b1_zero = _mm512_cmpeq_epu64_mask(b1, _mm512_setzero_si512());
        let tz = _mm512_mask_add_epi64(_mm512_add_epi64(lz(b1), c(1)), b1_zero, _mm512_add_epi64(lz(b1), c(1)), lz(b0));
        let tz = _mm512_maskz_mov_epi64(_mm512_cmpeq_epu64_mask(d16, _mm512_setzero_si512()), tz);
        let l = _mm512_mask_mov_epi64(
            _mm512_sub_epi64(c(17), tz),
            has_last,
            _mm512_mask_add_epi64(c(16), extra, c(16), c(1)),
        );
        let ok = _mm512_cmple_epu64_mask(_mm512_sub_epi64(raw_exp, c(1)), c(0x7fd))
            & _mm512_test_epi64_mask(frac, frac)
            & in_table
            & shift_ok
            & _mm512_cmple_epu64_mask(_mm512_sub_epi64(e, c(E_MIN as u64)), c(E_COUNT as u64 - 1))
            & _mm512_cmple_epu64_mask(_mm512_sub_epi64(sig, c(THRESHOLD / 10)), c(THRESHOLD * 10 - THRESHOLD / 10 - 1))
            & (_mm512_cmple_epu64_mask(digit, c(9)) | !has_last);
        let index = _mm512_add_epi64(
            _mm512_mullo_epi64(_mm512_sub_epi64(e, c(E_MIN as u64)), c(17)),
            _mm512_sub_epi64(l, c(1)),
        );
        let index = _mm512_mask_mov_epi64(c(!0), ok, index);
        let zeros = c(0x3030_3030_3030_3030);
        let w2 = _mm512_or_si512(_mm512_add_epi64(d16, c(0x30)), c(0x2c2e_3000));
        (_mm512_add_epi64(b0, zeros), _mm512_add_epi64(b1, zeros), w2, index)
    }
}

#[cfg(target_arch = "x86_64")]
mod avx2 {
    //! [`super::push_each_on`] four values at a time with AVX2: the AVX-512 path's operations,
    //! with what AVX2 lacks built from what it has (unsigned 64-bit compares from signed ones,
    //! arithmetic shifts from a bias, the double estimate of a quotient from the exponent
    //! bits; the significant-digit count per value), and the driver both paths share
    //! (`push_groups`).
    use super::{E_COUNT, E_MIN, K_COUNT, LAYOUT, LAYOUT_LEN, POW10_WORDS, THRESHOLD};
    use std::arch::x86_64::*;

    /// [`super::push_each_on`] four values at a time.
    ///
    /// # Safety
    /// The CPU must support AVX2.
    #[target_feature(enable = "avx2")]
    pub(super) unsafe fn push_each(out: &mut String, vals: &[f64], insert: Option<(usize, &str)>) {
        let fill = |group: &[f64], rows: &mut [[u64; 4]; GROUP], info: &mut [u64; GROUP]| {
            for (j, block) in group.chunks(4).enumerate() {
                let mut bits = [0u64; 4];
                for (b, v) in bits.iter_mut().zip(block) {
                    *b = v.to_bits();
                }
                // SAFETY: the loads and stores touch `bits`, and the block's four rows and
                // infos (the group holds them).
                unsafe {
                    let (w0, w1, w2, inf) = lanes(_mm256_loadu_si256(bits.as_ptr().cast()));
                    store_rows((&mut rows[4 * j..4 * j + 4]).try_into().unwrap(), w0, w1, w2);
                    _mm256_storeu_si256(info[4 * j..].as_mut_ptr().cast(), inf);
                }
            }
            for (f, row) in info.iter_mut().zip(rows.iter()).take(group.len()) {
                *f = layout_index(*f, row);
            }
        };
        // SAFETY: the CPU has AVX2 (the caller's promise).
        unsafe { push_groups(out, vals, insert, fill) }
    }

    /// The layout index of a value from its lane's info (e + 5 in bits 0 … 7, whether the last
    /// digit is written in bit 8, whether the candidate has 16 digits in bit 9; `u64::MAX` off
    /// the path) and its row: the significant digits are 16 or 17 with the last digit, else up
    /// to the last non-zero one (digits 16, then 15 … 8, then 7 … 0).
    #[inline]
    fn layout_index(info: u64, row: &[u64; 4]) -> u64 {
        if info == u64::MAX {
            return info;
        }
        let [w0, w1, w2, _] = row.map(|w| w ^ 0x3030_3030_3030_3030);
        let tz = if w2 & 0xff != 0 {
            0
        } else if w1 != 0 {
            1 + w1.leading_zeros() / 8
        } else {
            9 + w0.leading_zeros() / 8
        };
        let l = if info >> 8 & 1 == 1 { 16 + (info >> 9 & 1) as u32 } else { 17 - tz };
        (info & 0xff) * 17 + l as u64 - 1
    }

    /// Values per group: their lanes are computed first, then their text.
    pub(super) const GROUP: usize = 32;

    /// What both vector paths share: `vals` in groups, `fill` giving each group's rows (the
    /// source words of each value: the ASCII digits 0 … 7, 8 … 15, and digit 16 with `0`, `.`,
    /// `,`) and layout indices in [`LAYOUT`] (`u64::MAX` for a value off the path), then each
    /// value's text from its row and layout, or from zmij. The lane computations of a group are
    /// independent, so the core overlaps them.
    ///
    /// # Safety
    /// The CPU must support AVX2.
    #[inline]
    #[target_feature(enable = "avx2")]
    pub(super) unsafe fn push_groups(
        out: &mut String,
        vals: &[f64],
        insert: Option<(usize, &str)>,
        mut fill: impl FnMut(&[f64], &mut [[u64; 4]; GROUP], &mut [u64; GROUP]),
    ) {
        let (insert_at, text) = insert.unwrap_or((usize::MAX, ""));
        let mut rows = [[0u64; 4]; GROUP];
        let mut info = [0u64; GROUP];
        for (g, group) in vals.chunks(GROUP).enumerate() {
            fill(group, &mut rows, &mut info);
            // SAFETY: every byte written is ASCII or `text`, so `out` stays UTF-8; each value
            // writes 32 bytes into the capacity reserved for it and advances by its text's
            // length, the inserted text its length and comma.
            unsafe {
                let v = out.as_mut_vec();
                v.reserve(group.len() * 32 + text.len() + 1);
                let mut at = v.len();
                let base = v.as_mut_ptr();
                let first = g * GROUP;
                for (i, &x) in group.iter().enumerate() {
                    if first + i == insert_at {
                        at += write_text(base.add(at), text);
                    }
                    let dst = base.add(at);
                    let k = info[i] as usize;
                    if k < LAYOUT.len() {
                        _mm256_storeu_si256(dst.cast(), permute(&LAYOUT[k], &rows[i]));
                        at += LAYOUT_LEN[k] as usize;
                    } else {
                        let (t, len) = super::write_one(x);
                        std::ptr::copy_nonoverlapping(t.as_ptr(), dst, 32);
                        at += len;
                    }
                }
                v.set_len(at);
            }
        }
        if insert_at == vals.len() {
            out.push(',');
            out.push_str(text);
        }
    }

    /// The bytes of `row` at the 32 indices of `ctrl` (each below 32): each index's low four bits
    /// pick from the row's first 16 bytes and from its last 16 (both in each half), and bit 4
    /// chooses. (With VBMI this is one byte permute, but the two shuffles were as fast.)
    #[inline]
    #[target_feature(enable = "avx2")]
    fn permute(ctrl: &[u8; 32], row: &[u64; 4]) -> __m256i {
        // SAFETY: both are 32 bytes.
        unsafe {
            let c = _mm256_loadu_si256(ctrl.as_ptr().cast());
            let lo = _mm256_broadcastsi128_si256(_mm_loadu_si128(row.as_ptr().cast()));
            let hi = _mm256_broadcastsi128_si256(_mm_loadu_si128(row[2..].as_ptr().cast()));
            let high = _mm256_cmpgt_epi8(c, _mm256_set1_epi8(15));
            _mm256_blendv_epi8(_mm256_shuffle_epi8(lo, c), _mm256_shuffle_epi8(hi, c), high)
        }
    }

    /// Writes `,` and `text` at `dst`; returns their length.
    ///
    /// # Safety
    /// `dst` must have room for them.
    #[inline]
    unsafe fn write_text(dst: *mut u8, text: &str) -> usize {
        // SAFETY: as the caller promises.
        unsafe {
            *dst = b',';
            std::ptr::copy_nonoverlapping(text.as_ptr(), dst.add(1), text.len());
        }
        text.len() + 1
    }

    /// Which of four values take this path (bit i for value i), for the tests.
    ///
    /// # Safety
    /// As [`push_each`].
    #[cfg(test)]
    #[target_feature(enable = "avx2")]
    pub(super) unsafe fn on_path(vals: &[f64; 4]) -> u8 {
        // SAFETY: four values are read.
        let (_, _, _, info) = lanes(unsafe { _mm256_loadu_si256(vals.as_ptr().cast()) });
        let off = _mm256_cmpeq_epi64(info, _mm256_set1_epi64x(-1));
        !_mm256_movemask_pd(_mm256_castsi256_pd(off)) as u8 & 0xf
    }

    /// The three source words of each of four lanes into its row (the fourth word 0).
    #[inline]
    #[target_feature(enable = "avx2")]
    fn store_rows(rows: &mut [[u64; 4]; 4], w0: __m256i, w1: __m256i, w2: __m256i) {
        let z = _mm256_setzero_si256();
        let (t0, t1) = (_mm256_unpacklo_epi64(w0, w1), _mm256_unpackhi_epi64(w0, w1));
        let (t2, t3) = (_mm256_unpacklo_epi64(w2, z), _mm256_unpackhi_epi64(w2, z));
        let r = [
            _mm256_permute2x128_si256::<0x20>(t0, t2),
            _mm256_permute2x128_si256::<0x20>(t1, t3),
            _mm256_permute2x128_si256::<0x31>(t0, t2),
            _mm256_permute2x128_si256::<0x31>(t1, t3),
        ];
        for (row, r) in rows.iter_mut().zip(r) {
            // SAFETY: a row is 32 bytes.
            unsafe { _mm256_storeu_si256(row.as_mut_ptr().cast(), r) };
        }
    }

    #[inline]
    #[target_feature(enable = "avx2")]
    fn c(x: u64) -> __m256i {
        _mm256_set1_epi64x(x as i64)
    }

    /// All ones in the lanes where `a < b` (unsigned).
    #[inline]
    #[target_feature(enable = "avx2")]
    fn lt(a: __m256i, b: __m256i) -> __m256i {
        let s = c(1 << 63);
        _mm256_cmpgt_epi64(_mm256_xor_si256(b, s), _mm256_xor_si256(a, s))
    }

    /// `a` where `m` is all ones, else `b`.
    #[inline]
    #[target_feature(enable = "avx2")]
    fn sel(m: __m256i, a: __m256i, b: __m256i) -> __m256i {
        _mm256_blendv_epi8(b, a, m)
    }

    /// `x >> S` (arithmetic) for lanes from −2⁴⁰ on: a bias of 2⁴⁰ makes them non-negative.
    #[inline]
    #[target_feature(enable = "avx2")]
    fn sra<const S: i32>(x: __m256i) -> __m256i {
        _mm256_sub_epi64(_mm256_srli_epi64::<S>(_mm256_add_epi64(x, c(1 << 40))), c(1 << (40 - S)))
    }

    /// As the AVX-512 path's `mul_wide`.
    #[inline]
    #[target_feature(enable = "avx2")]
    fn mul_wide(a: __m256i, b: __m256i) -> (__m256i, __m256i) {
        let (a1, b1) = (_mm256_srli_epi64::<32>(a), _mm256_srli_epi64::<32>(b));
        let p00 = _mm256_mul_epu32(a, b);
        let p01 = _mm256_mul_epu32(a, b1);
        let p10 = _mm256_mul_epu32(a1, b);
        let p11 = _mm256_mul_epu32(a1, b1);
        let m = c(0xffff_ffff);
        let mut mid = _mm256_add_epi64(
            _mm256_add_epi64(_mm256_srli_epi64::<32>(p00), _mm256_and_si256(p01, m)),
            _mm256_and_si256(p10, m),
        );
        // SAFETY: an empty instruction template (see the AVX-512 path).
        unsafe { std::arch::asm!("/* {0} */", inout(ymm_reg) mid, options(pure, nomem, nostack)) };
        let hi = _mm256_add_epi64(
            _mm256_add_epi64(p11, _mm256_srli_epi64::<32>(p01)),
            _mm256_add_epi64(_mm256_srli_epi64::<32>(p10), _mm256_srli_epi64::<32>(mid)),
        );
        (hi, _mm256_blend_epi32::<0b0101_0101>(_mm256_slli_epi64::<32>(mid), p00))
    }

    /// As the AVX-512 path's `bcd8`.
    #[inline]
    #[target_feature(enable = "avx2")]
    fn bcd8(x: __m256i) -> __m256i {
        let q = _mm256_srli_epi64::<40>(_mm256_mul_epu32(x, c(109_951_163)));
        let y = _mm256_add_epi64(x, _mm256_mul_epu32(q, c((1 << 32) - 10_000)));
        let q = _mm256_srli_epi32::<19>(_mm256_mullo_epi32(y, _mm256_set1_epi32(5243)));
        let q = _mm256_and_si256(q, _mm256_set1_epi32(0x7f));
        let y = _mm256_add_epi32(y, _mm256_mullo_epi32(q, _mm256_set1_epi32((1 << 16) - 100)));
        let q = _mm256_srli_epi16::<10>(_mm256_mullo_epi16(y, _mm256_set1_epi16(103)));
        let q = _mm256_and_si256(q, _mm256_set1_epi16(0xf));
        let y = _mm256_add_epi16(y, _mm256_mullo_epi16(q, _mm256_set1_epi16((1 << 8) - 10)));
        let swap = _mm256_set_epi64x(0x08090a0b0c0d0e0f, 0x0001020304050607, 0x08090a0b0c0d0e0f, 0x0001020304050607);
        _mm256_shuffle_epi8(y, swap)
    }

    /// `x / 10⁹` and `x % 10⁹` per lane, for x < 2⁵⁷: a double estimate from x >> 5 (exact
    /// below 2⁵², through the exponent bits), corrected by one.
    #[inline]
    #[target_feature(enable = "avx2")]
    fn div_rem_1e9(x: __m256i) -> (__m256i, __m256i) {
        const D: u64 = 1_000_000_000;
        let two52 = c(0x4330_0000_0000_0000);
        let f = _mm256_sub_pd(
            _mm256_castsi256_pd(_mm256_or_si256(_mm256_srli_epi64::<5>(x), two52)),
            _mm256_castsi256_pd(two52),
        );
        let t = _mm256_round_pd::<{ _MM_FROUND_TO_ZERO | _MM_FROUND_NO_EXC }>(_mm256_mul_pd(f, _mm256_set1_pd(32e-9)));
        let q = _mm256_xor_si256(_mm256_castpd_si256(_mm256_add_pd(t, _mm256_castsi256_pd(two52))), two52);
        let r = _mm256_sub_epi64(x, _mm256_mul_epu32(q, c(D)));
        let lo = _mm256_cmpgt_epi64(_mm256_setzero_si256(), r);
        let hi = _mm256_cmpgt_epi64(r, c(D - 1));
        let q = _mm256_sub_epi64(_mm256_add_epi64(q, lo), hi);
        let r = _mm256_sub_epi64(_mm256_add_epi64(r, _mm256_and_si256(lo, c(D))), _mm256_and_si256(hi, c(D)));
        (q, r)
    }

    /// The lanes of four values (their bits): the three source words of each (as on the
    /// AVX-512 path) and its info: e + 5 (bits 0 … 7), whether the last digit is written (bit
    /// 8) and whether the candidate has 16 digits (bit 9); `u64::MAX` for a lane off the path.
    #[inline]
    #[target_feature(enable = "avx2")]
    fn lanes(bits: __m256i) -> (__m256i, __m256i, __m256i, __m256i) {
        let ones = _mm256_set1_epi64x(-1);
        let raw_exp = _mm256_srli_epi64::<52>(bits);
        let frac = _mm256_and_si256(bits, c((1 << 52) - 1));
        let cc = _mm256_or_si256(frac, c(1 << 52));
        let bin_exp = _mm256_sub_epi64(raw_exp, c(1075));
        let dec_exp = sra::<20>(_mm256_mul_epi32(bin_exp, c(315_653)));
        let row = _mm256_sub_epi64(_mm256_setzero_si256(), dec_exp);
        let in_table = lt(row, c(K_COUNT as u64));
        let row = _mm256_and_si256(row, in_table);
        // SAFETY: the rows are below K_COUNT (the others 0).
        let [phi, plo] = POW10_WORDS.map(|t| unsafe { _mm256_i64gather_epi64::<8>(t.as_ptr().cast(), row) });
        let neg = _mm256_sub_epi64(c(!0), dec_exp);
        let shift = _mm256_add_epi64(_mm256_add_epi64(bin_exp, sra::<16>(_mm256_mul_epi32(neg, c(217_707)))), c(7));
        let shift_ok = lt(_mm256_sub_epi64(shift, c(3)), c(5));
        let shift = _mm256_and_si256(shift, c(7));
        // (The `even` bit: see the AVX-512 path.)
        let even = _mm256_andnot_si256(cc, c(1));
        let y = _mm256_sllv_epi64(cc, shift);
        let (p_hi, p_lo) = mul_wide(phi, y);
        let (q_hi, _) = mul_wide(plo, y);
        let lo = _mm256_add_epi64(p_lo, q_hi);
        let hi = _mm256_sub_epi64(p_hi, lt(lo, p_lo));
        let integral = _mm256_srli_epi64::<6>(hi);
        let fractional = _mm256_or_si256(_mm256_slli_epi64::<58>(hi), _mm256_srli_epi64::<6>(lo));
        let half_ulp = _mm256_add_epi64(_mm256_srlv_epi64(phi, _mm256_sub_epi64(c(7), shift)), even);
        let round_up = lt(_mm256_add_epi64(fractional, half_ulp), fractional);
        let round_down = lt(fractional, half_ulp);
        let sig = _mm256_sub_epi64(integral, round_up);
        let f8 = _mm256_slli_epi64::<3>(fractional);
        let s = _mm256_add_epi64(f8, _mm256_slli_epi64::<1>(fractional));
        let d_hi = _mm256_add_epi64(_mm256_srli_epi64::<61>(fractional), _mm256_srli_epi64::<63>(fractional));
        let d_hi = _mm256_sub_epi64(d_hi, lt(s, f8));
        let s2 = _mm256_add_epi64(s, c((1 << 63) + 6));
        let digit = _mm256_sub_epi64(d_hi, lt(s2, s));
        let digit = sel(_mm256_cmpeq_epi64(fractional, c(1 << 62)), c(2), digit);
        let has_last = _mm256_andnot_si256(_mm256_or_si256(round_up, round_down), ones);
        let extra = _mm256_andnot_si256(lt(sig, c(THRESHOLD)), ones);
        let e5 = _mm256_sub_epi64(_mm256_add_epi64(dec_exp, c((15 - E_MIN) as u64)), extra);
        let n = _mm256_add_epi64(
            _mm256_add_epi64(_mm256_slli_epi64::<3>(sig), _mm256_slli_epi64::<1>(sig)),
            _mm256_and_si256(has_last, digit),
        );
        let n17 = sel(extra, n, _mm256_add_epi64(_mm256_slli_epi64::<3>(n), _mm256_slli_epi64::<1>(n)));
        let (a, b) = div_rem_1e9(n17);
        let c8 = _mm256_srli_epi64::<35>(_mm256_mul_epu32(b, c(0xcccc_cccd)));
        let d16 = _mm256_sub_epi64(b, _mm256_add_epi64(_mm256_slli_epi64::<3>(c8), _mm256_slli_epi64::<1>(c8)));
        let ok = [
            lt(_mm256_sub_epi64(raw_exp, c(1)), c(0x7fe)),
            _mm256_andnot_si256(_mm256_cmpeq_epi64(frac, _mm256_setzero_si256()), ones),
            in_table,
            shift_ok,
            lt(e5, c(E_COUNT as u64)),
            lt(_mm256_sub_epi64(sig, c(THRESHOLD / 10)), c(THRESHOLD * 10 - THRESHOLD / 10)),
            _mm256_or_si256(lt(digit, c(10)), _mm256_andnot_si256(has_last, ones)),
        ]
        .into_iter()
        .fold(ones, |m, x| _mm256_and_si256(m, x));
        let flags = _mm256_or_si256(_mm256_and_si256(has_last, c(1 << 8)), _mm256_and_si256(extra, c(1 << 9)));
        let info = sel(ok, _mm256_or_si256(e5, flags), ones);
        let zeros = c(0x3030_3030_3030_3030);
        let w2 = _mm256_or_si256(_mm256_add_epi64(d16, c(0x30)), c(0x2c2e_3000));
        (_mm256_add_epi64(bcd8(a), zeros), _mm256_add_epi64(bcd8(c8), zeros), w2, info)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The paths this CPU runs.
    fn paths() -> Vec<Path> {
        [Path::Scalar, Path::Avx2, Path::Avx512].into_iter().filter(|p| p.is_supported()).collect()
    }

    /// Asserts that every path writes `vals` as zmij does value by value, in calls of 1 … 41
    /// values in turn (partial blocks and groups of every length, at every offset).
    fn assert_zmij_bytes(what: &str, vals: &[f64]) {
        for p in paths() {
            let (mut at, mut n) = (0, 1);
            while at < vals.len() {
                let part = &vals[at..(at + n).min(vals.len())];
                let mut want = String::from("x");
                part.iter().for_each(|&v| push_one(&mut want, v));
                let mut got = String::from("x");
                push_each_on(p, &mut got, part, None);
                if got != want {
                    let first = part.iter().find(|&&v| {
                        let (mut a, mut b) = (String::new(), String::new());
                        push_one(&mut a, v);
                        push_each_on(p, &mut b, &[v], None);
                        a != b
                    });
                    panic!("{what}, {p:?}: {got} != {want} (first: {first:?})");
                }
                at += n;
                n = n % 41 + 1;
            }
        }
    }

    /// A xorshift stream of 64-bit words.
    fn words(mut x: u64) -> impl FnMut() -> u64 {
        move || {
            x ^= x << 13;
            x ^= x >> 7;
            x ^= x << 17;
            x
        }
    }

    /// Values around the edges the path tests: powers of ten from 10⁻⁸ to 10¹⁸ (the range
    /// without an exponent, the 15/16-digit threshold) and powers of two from 2⁻³⁰ to 2⁶⁰
    /// (lopsided intervals), each with the 40 doubles on either side; specials.
    fn edges() -> Vec<f64> {
        let mut v = vec![0.0, -0.0, f64::MIN_POSITIVE, 5e-324, 1e-310, f64::MAX, f64::NAN, f64::INFINITY];
        // The last: a tie at the 17th digit (…456.25 is written …456.2).
        v.extend([f64::NEG_INFINITY, -f64::NAN, 1.0, 0.1, 0.3, 2.0 / 3.0, 1e-5, 1_234_567_890_123_456.0 + 0.25]);
        let centres =
            (-8..=18).map(|p| format!("1e{p}").parse::<f64>().unwrap()).chain((-30..=60).map(|k| 2f64.powi(k)));
        for c in centres {
            let mut x = c;
            for _ in 0..40 {
                x = x.next_down();
            }
            for _ in 0..81 {
                v.push(x);
                x = x.next_up();
            }
        }
        v.extend(v.clone().iter().map(|x| -x));
        v
    }

    #[test]
    fn every_path_writes_the_bytes_of_zmij() {
        assert_zmij_bytes("edges", &edges());
        let mut w = words(0x9e37_79b9_7f4a_7c15);
        let bits: Vec<f64> = (0..200_000).map(|_| f64::from_bits(w())).collect();
        assert_zmij_bytes("random bit patterns", &bits);
        // Log-uniform in 10⁻⁷ … 10¹⁸: mostly the 16- and 17-digit texts of computed values.
        let logs: Vec<f64> =
            (0..400_000).map(|_| 10f64.powf(-7.0 + 25.0 * (w() >> 11) as f64 / 2f64.powi(53))).collect();
        assert_zmij_bytes("log-uniform", &logs);
        // Short decimals (trailing zeros, integers, every layout): d · 10^p.
        let short: Vec<f64> =
            (0..200_000).map(|_| (w() % 100_000) as f64 * 10f64.powi((w() % 26) as i32 - 9)).collect();
        assert_zmij_bytes("short decimals", &short);
    }

    /// The AVX-512 path takes exactly the values its doc names (else the test above would
    /// only check the fallback).
    #[test]
    fn the_vector_path_takes_the_values_zmij_writes_without_an_exponent() {
        let mut w = words(0x2545_f491_4f6c_dd1d);
        let mut vals = edges();
        vals.extend((0..100_000).map(|_| 10f64.powf(-7.0 + 25.0 * (w() >> 11) as f64 / 2f64.powi(53))));
        vals.extend((0..100_000).map(|_| (w() % 100_000) as f64 * 10f64.powi((w() % 26) as i32 - 9)));
        let named = |v: f64| {
            let mut t = String::new();
            push_one(&mut t, v);
            v > 0.0 && v.is_normal() && v.to_bits() & ((1 << 52) - 1) != 0 && !t.contains('e')
        };
        let mut taken = 0;
        for block in vals.chunks_exact(8) {
            let masks = [
                // SAFETY: each only when the CPU has its path.
                Path::Avx512.is_supported().then(|| unsafe { avx512::on_path(block.try_into().unwrap()) }),
                Path::Avx2.is_supported().then(|| unsafe {
                    avx2::on_path(block[..4].try_into().unwrap()) | avx2::on_path(block[4..].try_into().unwrap()) << 4
                }),
            ];
            for (i, &v) in block.iter().enumerate() {
                for mask in masks.iter().flatten() {
                    assert_eq!(mask >> i & 1 == 1, named(v), "{v:e}");
                }
                taken += named(v) as usize;
            }
        }
        assert!(taken > 150_000, "{taken}");
    }

    /// The offline check (`cargo test --release --lib float_text -- --ignored`; 10⁹ values, or
    /// `RIDEOPT_FLOAT_TEXT_VALUES`): the path's exponent range with random significands, short
    /// decimals, random bit patterns, and integers and halves, quarters and eighths up to 2⁵³,
    /// in blocks of 4096 written in calls of 1 … 64 values.
    #[test]
    #[ignore]
    fn every_path_writes_the_bytes_of_zmij_on_many_values() {
        let n: u64 = std::env::var("RIDEOPT_FLOAT_TEXT_VALUES").map_or(1_000_000_000, |v| v.parse().unwrap());
        let mut w = words(0x5851_f42d_4c95_7f2d);
        let scale = [1e-12, 1e-9, 1e-6, 1e-3, 1e-2, 0.1, 1.0, 10.0, 1e3, 1e6, 1e8];
        let mut vals = vec![0.0; 4096];
        let (mut got, mut want) = (String::new(), String::new());
        for b in 0..n.div_ceil(4096) {
            for v in vals.iter_mut() {
                let r = w();
                *v = match b % 4 {
                    0 => f64::from_bits(((1006 + (r >> 52) % 71) << 52) | (r & ((1 << 52) - 1))),
                    1 => (r % 100_000_000) as f64 * scale[(r >> 40) as usize % scale.len()],
                    2 => f64::from_bits(r),
                    _ => ((r >> 11) % (1 << 53)) as f64 * [0.125, 0.25, 0.5, 1.0, 2.0][(r >> 3) as usize % 5],
                };
            }
            for p in paths() {
                got.clear();
                want.clear();
                let len = 1 + (w() % 64) as usize;
                vals.chunks(len).for_each(|c| push_each_on(p, &mut got, c, None));
                vals.iter().for_each(|&v| push_one(&mut want, v));
                assert!(got == want, "{p:?}, block {b}");
            }
        }
    }

    #[test]
    fn a_text_goes_in_at_its_place() {
        let mut w = words(7);
        let vals: Vec<f64> = (0..70).map(|_| 10f64.powf(-3.0 + 6.0 * (w() >> 11) as f64 / 2f64.powi(53))).collect();
        for p in paths() {
            for n in 0..=vals.len() {
                for at in 0..=n {
                    let mut want = String::from("x");
                    vals[..at].iter().for_each(|&v| push_one(&mut want, v));
                    want.push_str(",ok");
                    vals[at..n].iter().for_each(|&v| push_one(&mut want, v));
                    let mut got = String::from("x");
                    push_each_on(p, &mut got, &vals[..n], Some((at, "ok")));
                    assert_eq!(got, want, "{p:?}, {n} values, at {at}");
                }
            }
        }
    }

    #[test]
    fn the_kernel_choice_picks_the_path() {
        use crate::response::simd::with_kernel;
        let widest = |of: &[Path]| of.iter().copied().find(|p| p.is_supported()).unwrap();
        assert_eq!(with_kernel(Kernel::Baseline, path).1, Path::Scalar);
        assert_eq!(with_kernel(Kernel::Avx2, path).1, widest(&[Path::Avx2, Path::Scalar]));
        assert_eq!(with_kernel(Kernel::Avx512, path).1, widest(&[Path::Avx512, Path::Avx2, Path::Scalar]));
    }

    #[test]
    fn the_layouts_are_zmijs() {
        // (e, l) → the text of 1234…(l digits) × 10^(e − l + 1), against zmij.
        let mut checked = 0;
        for e in E_MIN..E_MIN + E_COUNT as i64 {
            for l in 1..=17i64 {
                let digits: String = (0..l).map(|i| char::from(b'1' + (i % 9) as u8)).collect();
                let v: f64 = format!("{digits}e{}", e - l + 1).parse().unwrap();
                let mut t = String::new();
                push_one(&mut t, v);
                // The value's own digits (17 may not be its shortest text): compare layouts only.
                if t.trim_start_matches(',').replace(['.', '0'], "") != digits.replace('0', "") {
                    continue;
                }
                let i = ((e - E_MIN) * 17 + l - 1) as usize;
                let src: Vec<u8> = digits.bytes().chain(std::iter::repeat(b'9')).take(17).chain(*b"0.,").collect();
                let text: Vec<u8> = LAYOUT[i][..LAYOUT_LEN[i] as usize].iter().map(|&k| src[k as usize]).collect();
                assert_eq!(String::from_utf8(text).unwrap(), t, "e {e}, l {l}");
                checked += 1;
            }
        }
        // All but the 17-digit ones whose double's shortest text is shorter.
        assert!(checked >= E_COUNT * 16, "{checked}");
    }
}
