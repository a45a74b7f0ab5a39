//! Which compiled variant of the hot kernels runs: the frequency kernel
//! (`response::freq::accumulate`), the block time stepper (`response::step::simulate`) and the
//! comfort filter bank (`comfort::filter`) are each compiled for the
//! baseline x86-64 target and for AVX2 and AVX-512. The variants use the same operations in the
//! same order (no FMA, fixed lane sums), so they give the same bits; forcing each one lets tests
//! and CI check that.
//!
//! The choice, in order of precedence: a per-thread override ([`with_kernel`], for tests that
//! compare variants side by side), the process-wide choice ([`set_kernel`], which the binary
//! makes from `RIDEOPT_KERNEL` at start-up), else the environment variable `RIDEOPT_KERNEL`
//! (`baseline`, `avx2`, `avx512` or `auto`; read once, on the first kernel call, so that
//! `RIDEOPT_KERNEL=baseline cargo test` runs the whole test suite on the baseline kernels; an
//! unknown value counts as `auto` here — the binary refuses it), else [`Kernel::Auto`]: the widest
//! variant the CPU supports. This environment read is the library's only one (documented
//! exception to "the library does no I/O"). A variant the CPU lacks falls back to the best
//! available one; [`set_kernel`] and [`with_kernel`] return the variant that actually runs.

use std::cell::Cell;
use std::sync::atomic::{AtomicU8, Ordering};

/// Name of the environment variable that forces a kernel variant.
pub const KERNEL_ENV: &str = "RIDEOPT_KERNEL";

/// A compiled variant of the SIMD kernels.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Kernel {
    /// The widest variant the CPU supports.
    Auto,
    /// The baseline target (x86-64: SSE2 only).
    Baseline,
    /// AVX2.
    Avx2,
    /// AVX-512 (F).
    Avx512,
}

impl Kernel {
    /// The three concrete variants, narrowest first.
    pub const VARIANTS: [Kernel; 3] = [Kernel::Baseline, Kernel::Avx2, Kernel::Avx512];

    /// Name as in `RIDEOPT_KERNEL` (`auto`, `baseline`, `avx2`, `avx512`).
    pub fn name(self) -> &'static str {
        match self {
            Kernel::Auto => "auto",
            Kernel::Baseline => "baseline",
            Kernel::Avx2 => "avx2",
            Kernel::Avx512 => "avx512",
        }
    }

    /// True when this CPU can run the variant (`Auto` and `Baseline` always).
    pub fn is_supported(self) -> bool {
        match self {
            Kernel::Auto | Kernel::Baseline => true,
            #[cfg(target_arch = "x86_64")]
            Kernel::Avx2 => std::arch::is_x86_feature_detected!("avx2"),
            #[cfg(target_arch = "x86_64")]
            Kernel::Avx512 => std::arch::is_x86_feature_detected!("avx512f"),
            #[cfg(not(target_arch = "x86_64"))]
            Kernel::Avx2 | Kernel::Avx512 => false,
        }
    }

    /// The variant that runs when this one is asked for: itself if supported, else the widest
    /// supported variant narrower than it (`Auto`: the widest supported). Never `Auto`.
    pub fn resolve(self) -> Kernel {
        let want = match self {
            Kernel::Auto => Kernel::Avx512,
            k => k,
        };
        let mut k = want;
        while !k.is_supported() {
            k = match k {
                Kernel::Avx512 => Kernel::Avx2,
                _ => Kernel::Baseline,
            };
        }
        k
    }

    fn code(self) -> u8 {
        match self {
            Kernel::Auto => 1,
            Kernel::Baseline => 2,
            Kernel::Avx2 => 3,
            Kernel::Avx512 => 4,
        }
    }

    fn from_code(c: u8) -> Option<Kernel> {
        match c {
            1 => Some(Kernel::Auto),
            2 => Some(Kernel::Baseline),
            3 => Some(Kernel::Avx2),
            4 => Some(Kernel::Avx512),
            _ => None,
        }
    }
}

impl std::str::FromStr for Kernel {
    type Err = String;
    /// Parses `auto`, `baseline`, `avx2` or `avx512`; the error names the allowed values.
    fn from_str(s: &str) -> Result<Kernel, String> {
        [Kernel::Auto, Kernel::Baseline, Kernel::Avx2, Kernel::Avx512]
            .into_iter()
            .find(|k| k.name() == s)
            .ok_or_else(|| format!("unknown kernel '{s}' (allowed: auto, baseline, avx2, avx512)"))
    }
}

/// The process-wide resolved choice (0: not made yet).
static PROCESS: AtomicU8 = AtomicU8::new(0);

thread_local! {
    /// A per-thread resolved override (0: none).
    static THREAD: Cell<u8> = const { Cell::new(0) };
}

/// Sets the process-wide variant; returns the one that runs (`k` itself if the CPU supports it,
/// else the best available).
pub fn set_kernel(k: Kernel) -> Kernel {
    let r = k.resolve();
    PROCESS.store(r.code(), Ordering::Relaxed);
    r
}

/// Runs `f` with the kernels of this thread forced to `k` (resolved as in [`set_kernel`]) and
/// returns the variant that ran with `f`'s result; other threads are not affected.
pub fn with_kernel<R>(k: Kernel, f: impl FnOnce() -> R) -> (Kernel, R) {
    struct Restore(u8);
    impl Drop for Restore {
        fn drop(&mut self) {
            THREAD.with(|t| t.set(self.0));
        }
    }
    let r = k.resolve();
    let _restore = Restore(THREAD.with(|t| t.replace(r.code())));
    (r, f())
}

/// The variant the kernels of this thread run now (never `Auto`).
pub fn selected_kernel() -> Kernel {
    if let Some(k) = Kernel::from_code(THREAD.with(Cell::get)) {
        return k;
    }
    if let Some(k) = Kernel::from_code(PROCESS.load(Ordering::Relaxed)) {
        return k;
    }
    let from_env = std::env::var(KERNEL_ENV).ok().and_then(|v| v.parse::<Kernel>().ok()).unwrap_or(Kernel::Auto);
    // Several threads may get here at once; they all store the same value.
    let r = from_env.resolve();
    let _ = PROCESS.compare_exchange(0, r.code(), Ordering::Relaxed, Ordering::Relaxed);
    Kernel::from_code(PROCESS.load(Ordering::Relaxed)).unwrap_or(r)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_parse_back_and_unknown_names_list_the_allowed_values() {
        for k in [Kernel::Auto, Kernel::Baseline, Kernel::Avx2, Kernel::Avx512] {
            assert_eq!(k.name().parse::<Kernel>(), Ok(k));
        }
        let e = "sse".parse::<Kernel>().unwrap_err();
        assert!(e.contains("'sse'") && e.contains("baseline, avx2, avx512"), "{e}");
    }

    #[test]
    fn a_forced_variant_resolves_to_a_supported_one_and_is_scoped_to_the_thread() {
        assert_eq!(Kernel::Baseline.resolve(), Kernel::Baseline);
        for k in Kernel::VARIANTS {
            let r = k.resolve();
            assert!(r.is_supported() && r != Kernel::Auto);
            // Supported: itself; unsupported: a narrower variant.
            assert!(if k.is_supported() { r == k } else { r.code() < k.code() }, "{k:?} -> {r:?}");
            let (ran, inside) = with_kernel(k, selected_kernel);
            assert_eq!((ran, inside), (r, r));
        }
        let outside = selected_kernel();
        let (_, nested) = with_kernel(Kernel::Baseline, || with_kernel(Kernel::Avx2, selected_kernel).1);
        assert_eq!(nested, Kernel::Avx2.resolve());
        assert_eq!(selected_kernel(), outside);
        assert_eq!(Kernel::Auto.resolve(), *Kernel::VARIANTS.iter().rev().find(|k| k.is_supported()).unwrap());
    }
}
