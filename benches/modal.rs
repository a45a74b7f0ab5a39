//! Benchmark of the modal analysis (SPEC §1 "Modal analysis"): `modes()` on the block path,
//! for the Thalys (all modes oscillating) and the CRH2 (real roots in the pitch pair) of
//! SPEC §1.1; the target is at most 2 µs per call on one core.

use criterion::{criterion_group, criterion_main, Criterion};
use rideopt::model::modal::modes;
use rideopt::model::{ElementFactors, Suspension, Vehicle};
use std::hint::black_box;

/// A vehicle from the columns of SPEC §1.1: `[m_c, I_c, 2l_c, m_b, I_b, 2l_b]` and
/// `[k1z, c1z, k2z, c2z]`.
fn train(inertia: [f64; 6], s: [f64; 4]) -> Vehicle {
    let [m_c, i_c, two_lc, m_b, i_b, two_lb] = inertia;
    Vehicle {
        m_c,
        i_c,
        l_c: two_lc / 2.0,
        m_b,
        i_b,
        l_b: two_lb / 2.0,
        m_w: None,
        suspension: Suspension::from_array(s),
        factors: ElementFactors::default(),
    }
}

fn bench_modes(c: &mut Criterion) {
    let thalys = train([26721.0, 1.15e6, 18.7, 3261.0, 2870.0, 3.0], [2.09e6, 40e3, 2.45e6, 40e3]);
    c.bench_function("modes/thalys", |b| b.iter(|| modes(black_box(&thalys))));
    let crh2 = train([33200.0, 1.402e6, 17.5, 2600.0, 2600.0, 2.5], [1.176e6, 19.6e3, 0.1931e6, 98e3]);
    c.bench_function("modes/crh2", |b| b.iter(|| modes(black_box(&crh2))));
}

criterion_group!(benches, bench_modes);
criterion_main!(benches);
