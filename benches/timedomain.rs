//! Benchmarks of the time domain (issue 5): 60 s at dt = 1 ms with the seed sine input and every
//! `history.csv` column kept in memory (no file writing); the time-domain comfort indices at the
//! three standard points (B_v, Wk, Wb filters, `wz-lines`, `nmv-z`) on that history; and track
//! synthesis (german-low, λ 1–150 m, 4096 bins) for 60 s at the Thalys service speed; and the
//! same seed-sine run on the flexible Thalys (SPEC §9: L 25.5 m, f_b 10 Hz, ζ_b 0.02; the
//! bounce-triple block path) into a reused history (target ≤ 3 ms).
//! Run with `cargo bench --bench timedomain`.

use criterion::{criterion_group, criterion_main, Criterion};
use rideopt::comfort::time_domain::TimeIndexer;
use rideopt::config::Train;
use rideopt::evaluate::time::{time_evaluate, TimeInput, TimeScenario};
use rideopt::excitation::inputs::{SeedSignal, WheelInput};
use rideopt::excitation::spectrum::{TrackSpectrum, WavelengthBand};
use rideopt::model::BodyFlex;
use rideopt::response::runs::{synthesize_track, TrackRun};
use rideopt::response::step::{simulate, simulate_into, Start};
use std::hint::black_box;

fn bench(c: &mut Criterion) {
    let t = Train::builtin("thalys").unwrap();
    let v = &t.vehicle;
    let sine = WheelInput::seed(SeedSignal::Sine);
    c.bench_function("simulate/thalys/seed-sine/60s-dt1ms", |b| {
        b.iter(|| simulate(black_box(v), black_box(&sine), 1e-3, 60_000, Start::Rest).unwrap())
    });
    // The same run into a reused history: the compute without the page faults of ~7 MB of
    // fresh columns (what repeated runs, e.g. an objective, can have).
    let mut reuse = simulate(v, &sine, 1e-3, 60_000, Start::Rest).unwrap();
    c.bench_function("simulate-into-reused/thalys/seed-sine/60s-dt1ms", |b| {
        b.iter(|| simulate_into(black_box(v), black_box(&sine), 1e-3, 60_000, Start::Rest, &mut reuse).unwrap())
    });
    let h = simulate(v, &sine, 1e-3, 60_000, Start::Rest).unwrap();
    assert_eq!(h, reuse);
    let flex =
        v.with_flex(Some(BodyFlex { length_m: 25.5, bending_hz: 10.0, damping_ratio: 0.02 })).validated().unwrap();
    let mut reuse_flex = simulate(&flex, &sine, 1e-3, 60_000, Start::Rest).unwrap();
    c.bench_function("simulate-into-reused/thalys-flex-10hz/seed-sine/60s-dt1ms", |b| {
        b.iter(|| {
            simulate_into(black_box(&flex), black_box(&sine), 1e-3, 60_000, Start::Rest, &mut reuse_flex).unwrap()
        })
    });
    let ix = TimeIndexer::new(1e-3).unwrap();
    c.bench_function("indices/three-points/60s-dt1ms", |b| b.iter(|| ix.indices(black_box(&h)).unwrap()));
    c.bench_function("indices/prepare-filters-and-fft", |b| b.iter(|| TimeIndexer::new(black_box(1e-3)).unwrap()));
    let ts = TimeScenario::prepare(v, TimeInput::Sine, 60.0, 1e-3, 0).unwrap();
    c.bench_function("objective/time_evaluate/thalys/seed-sine/60s-dt1ms", |b| {
        b.iter(|| time_evaluate(black_box(&v.suspension), black_box(&ts)))
    });
    let run = TrackRun {
        speed: t.service_speed,
        spectrum: TrackSpectrum::named("german-low").unwrap(),
        band: WavelengthBand::new(1.0, 150.0).unwrap(),
        dt: 1e-3,
        duration: 60.0,
        seed: 0,
        bins: 4096,
    };
    let mut g = c.benchmark_group("synthesis");
    g.sample_size(10);
    g.bench_function("german-low/4096bins/thalys-300kmh/60s+run-in", |b| {
        b.iter(|| synthesize_track(black_box(v), black_box(&run)).unwrap())
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
