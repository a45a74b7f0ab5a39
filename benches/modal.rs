//! Benchmark of the modal analysis (SPEC §1 "Modal analysis"): `modes()` on the block path,
//! for the Thalys (all modes oscillating) and the CRH2 (real roots in the pitch pair) of
//! SPEC §1.1; the target is at most 2 µs per call on one core.

use criterion::{criterion_group, criterion_main, Criterion};
use rideopt::config::Train;
use rideopt::model::modal::modes;
use std::hint::black_box;

fn bench_modes(c: &mut Criterion) {
    for key in ["thalys", "crh2"] {
        let v = Train::builtin(key).unwrap().vehicle;
        c.bench_function(&format!("modes/{key}"), |b| b.iter(|| modes(black_box(&v))));
    }
}

criterion_group!(benches, bench_modes);
criterion_main!(benches);
