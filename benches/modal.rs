//! Benchmark of the modal analysis (SPEC §1 "Modal analysis"): `modes()` of the Thalys
//! (SPEC §1.1) on the block path; the target is at most 2 µs per call on one core.

use criterion::{criterion_group, criterion_main, Criterion};
use rideopt::model::modal::modes;
use rideopt::model::{ElementFactors, Suspension, Vehicle};
use std::hint::black_box;

/// The Thalys of SPEC §1.1.
fn thalys() -> Vehicle {
    Vehicle {
        m_c: 26721.0,
        i_c: 1.15e6,
        l_c: 18.7 / 2.0,
        m_b: 3261.0,
        i_b: 2870.0,
        l_b: 1.5,
        m_w: None,
        suspension: Suspension {
            k1z: 2.09e6,
            c1z: 40e3,
            k2z: 2.45e6,
            c2z: 40e3,
        },
        factors: ElementFactors::default(),
    }
}

fn bench_modes(c: &mut Criterion) {
    let vehicle = thalys();
    c.bench_function("modes/thalys", |b| b.iter(|| modes(black_box(&vehicle))));
}

criterion_group!(benches, bench_modes);
criterion_main!(benches);
