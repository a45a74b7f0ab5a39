//! Benchmark of the modal analysis (SPEC §1 "Modal analysis"): `modes()` on the block path,
//! for the Thalys (all modes oscillating) and the CRH2 (real roots in the pitch pair) of
//! SPEC §1.1; the target is at most 2 µs per call on one core. Also the flexible Thalys of
//! SPEC §9 (L 25.5 m, f_b 10 Hz, ζ_b 0.02) on the bounce-triple block path, and the general
//! 7-DOF path it replaces.

use criterion::{criterion_group, criterion_main, Criterion};
use rideopt::config::Train;
use rideopt::model::modal::{modes, modes_general7};
use rideopt::model::BodyFlex;
use std::hint::black_box;

fn bench_modes(c: &mut Criterion) {
    for key in ["thalys", "crh2"] {
        let v = Train::builtin(key).unwrap().vehicle;
        c.bench_function(&format!("modes/{key}"), |b| b.iter(|| modes(black_box(&v))));
    }
    let flex = Train::builtin("thalys").unwrap().vehicle.with_flex(Some(BodyFlex {
        length_m: 25.5,
        bending_hz: 10.0,
        damping_ratio: 0.02,
    }));
    c.bench_function("modes/thalys-flex", |b| b.iter(|| modes(black_box(&flex))));
    c.bench_function("modes_general7/thalys-flex", |b| b.iter(|| modes_general7(black_box(&flex))));
}

criterion_group!(benches, bench_modes);
criterion_main!(benches);
