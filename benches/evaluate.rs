//! Benchmarks of the evaluation hot path: one `evaluate` (every output of SPEC §3.4 at three
//! points) on scenarios prepared for the default 0.5×–2× box and for 0.25×–4×, and the cost of
//! preparing a scenario; and the 7-DOF flexible body of SPEC §9 (Thalys, default box, f_b 10
//! Hz, ζ_b 0.02, L 25.5 m; target ≤ 2.0 µs per `evaluate`) on the structured kernel and on the
//! general 7×7 path; `evaluate_reusing` for designs that share their primary suspension; and SPEC §10's elements (all present, target ≤ 2.5 µs); the six W_z of an evaluation, one `pow` call each against the batch; and preparing the widest box the limits allow. Run with `cargo bench --bench evaluate`.

use criterion::{criterion_group, criterion_main, Criterion};
use rideopt::comfort::sperling::{wz_from_rms, wz_from_rms_each};
use rideopt::config::Train;
use rideopt::evaluate::{evaluate, evaluate_reusing, PrimaryTerms, Scenario, ScenarioSpec};
use rideopt::model::flex::BodyFlex;
use rideopt::model::ElementOptions;
use std::hint::black_box;

fn bench(c: &mut Criterion) {
    for t in Train::all_builtin() {
        for (lo, hi) in [(0.5, 2.0), (0.25, 4.0)] {
            let mut spec = ScenarioSpec::default_at(t.service_speed);
            spec.box_lo = lo;
            spec.box_hi = hi;
            let sc = Scenario::prepare(&t.vehicle, &spec).unwrap();
            let design = t.baseline().scaled([1.1, 0.9, 1.2, 0.8]);
            c.bench_function(&format!("evaluate/{}/box{lo}-{hi}/{}nodes", t.key, sc.node_count()), |b| {
                b.iter(|| evaluate(black_box(&design), black_box(&sc)))
            });
            if t.key == "thalys" {
                // Designs that share their primary suspension (a sweep grid stepping c2z): the
                // primary-only terms computed once (`evaluate_reusing`), the sums identical.
                let mut terms = PrimaryTerms::default();
                c.bench_function(&format!("evaluate-reusing/{}/box{lo}-{hi}", t.key), |b| {
                    b.iter(|| evaluate_reusing(black_box(&design), black_box(&sc), &mut terms))
                });
                c.bench_function(&format!("evaluate-baseline-kernel/{}/box{lo}-{hi}", t.key), |b| {
                    b.iter(|| sc.evaluate_baseline_kernel(black_box(&design)))
                });
                c.bench_function(&format!("prepare/{}/box{lo}-{hi}", t.key), |b| {
                    b.iter(|| Scenario::prepare(black_box(&t.vehicle), black_box(&spec)).unwrap())
                });
            }
        }
    }
    let t = Train::builtin("thalys").unwrap();
    let v = t.vehicle.with_flex(Some(BodyFlex { length_m: 25.5, bending_hz: 10.0, damping_ratio: 0.02 }));
    let spec = ScenarioSpec::default_at(t.service_speed);
    let sc = Scenario::prepare(&v, &spec).unwrap();
    let design = t.baseline().scaled([1.1, 0.9, 1.2, 0.8]);
    c.bench_function(&format!("evaluate-flex/thalys/box0.5-2/fb10/{}nodes", sc.node_count()), |b| {
        b.iter(|| evaluate(black_box(&design), black_box(&sc)))
    });
    c.bench_function("evaluate-flex-general-7x7/thalys/box0.5-2/fb10", |b| {
        b.iter(|| sc.evaluate_general(black_box(&design)))
    });
    c.bench_function("prepare-flex/thalys/box0.5-2/fb10", |b| {
        b.iter(|| Scenario::prepare(black_box(&v), black_box(&spec)).unwrap())
    });
    // SPEC §10: every element present (damper end stiffness primary and secondary, air-spring
    // reservoir; the README's values), rigid and with the flexible body; target ≤ 2.5 µs.
    let all = ElementOptions { k1s: Some(3e7), k2s: Some(5e6), k2r: Some(1.5e6), c2r: Some(60e3) };
    for (name, body) in [("rigid", None), ("fb10", v.flex)] {
        let mut w = t.vehicle.with_flex(body);
        w.elements = all;
        let sc = Scenario::prepare(&w, &spec).unwrap();
        c.bench_function(&format!("evaluate-elements/thalys/box0.5-2/{name}/{}nodes", sc.node_count()), |b| {
            b.iter(|| evaluate(black_box(&design), black_box(&sc)))
        });
    }
}

/// The six W_z of an evaluation (three points, B_v-weighted and unweighted): one call of the C
/// library's `pow` each, against the batch (`comfort::pow`, the same bits).
fn wz_six(c: &mut Criterion) {
    let rms = [0.0231, 0.0587, 0.0412, 0.1033, 0.0375, 0.0919];
    c.bench_function("wz/six-values-pow-each-call", |b| b.iter(|| black_box(rms).map(wz_from_rms)));
    c.bench_function("wz/six-values-batch", |b| b.iter(|| wz_from_rms_each(black_box(rms))));
}

/// Preparing a scenario for the widest box the limits allow (1e-3×–1e3× of the baseline):
/// thousands of poles of the box's designs steer the grid (a scan of all of them per panel and
/// round took about 70 s before they were searched in frequency order).
fn wide_box(c: &mut Criterion) {
    let t = Train::builtin("thalys").unwrap();
    let mut spec = ScenarioSpec::default_at(t.service_speed);
    spec.box_lo = 1e-3;
    spec.box_hi = 1e3;
    let mut g = c.benchmark_group("prepare-wide");
    g.sample_size(10);
    g.bench_function("thalys/box1e-3-1e3", |b| {
        b.iter(|| Scenario::prepare(black_box(&t.vehicle), black_box(&spec)).unwrap())
    });
    g.finish();
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(30).measurement_time(std::time::Duration::from_secs(2)).warm_up_time(std::time::Duration::from_millis(500));
    targets = bench, wz_six, wide_box
}
criterion_main!(benches);
