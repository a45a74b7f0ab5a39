//! Benchmarks of the sweep hot path: one batch of 10^4 cases (evaluate + row formatting into
//! reused buffers, in case order) on a rayon pool of 1 and 2 threads, the pipeline
//! (`rideopt::sweep::run`: scenario preparation, batches, the writer thread) over 10^4 cases
//! into a sink that only counts bytes, the row formatting alone (one case), and the design
//! generators (Sobol, Latin hypercube). The end-to-end 10^6-case timing with the
//! writer and the disk is a CLI run recorded in BENCHMARKS.md. Run with
//! `cargo bench --bench sweep`.

use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use rideopt::sweep::lhs::LatinHypercube;
use rideopt::sweep::rows::{format_batch_into, format_row, PreparedScenario};
use rideopt::sweep::run::NoProgress;
use rideopt::sweep::sobol::Sobol;
use rideopt::sweep::{Plan, Sink};
use std::collections::HashMap;
use std::hint::black_box;
use std::sync::atomic::AtomicBool;

/// A sink that counts the bytes it is given.
struct Count(usize);

impl Sink for Count {
    type Error = std::convert::Infallible;
    fn write(&mut self, batch: &[rideopt::sweep::rows::BatchPart]) -> Result<(), Self::Error> {
        self.0 += batch.iter().map(|p| p.rows.len()).sum::<usize>();
        Ok(())
    }
}

const PLAN: &str = "name='bench'\ntrains=['thalys']\nmethod='grid'\npoints=1000\n\
[vars.c1z]\nmin=10e3\nmax=100e3\n[vars.c2z]\nmin=10e3\nmax=100e3\n";

fn bench(c: &mut Criterion) {
    let plan = Plan::from_toml_str(PLAN, "bench").unwrap();
    let prepared: HashMap<usize, PreparedScenario> = [(0, PreparedScenario::prepare(&plan, 0))].into_iter().collect();
    let mut g = c.benchmark_group("sweep-batch");
    g.throughput(Throughput::Elements(10_000));
    for threads in [1, 2] {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
        let mut parts = Vec::new();
        g.bench_function(format!("10k-cases/{threads}-threads"), |b| {
            b.iter(|| {
                pool.install(|| format_batch_into(&plan, &prepared, black_box(123_456..133_456), &mut parts, &|_| {}))
            })
        });
    }
    let pool = rayon::ThreadPoolBuilder::new().num_threads(2).build().unwrap();
    let go = AtomicBool::new(false);
    g.bench_function("run-10k-cases/2-threads", |b| {
        b.iter(|| {
            let r = rideopt::sweep::run(&plan, black_box(123_456..133_456), 2_500, &pool, Count(0), &NoProgress, &go);
            r.unwrap().sink.0
        })
    });
    g.finish();
    let mut s = String::with_capacity(1024);
    let mut v = [0.0; 2];
    c.bench_function("format_row/one-case", |b| {
        b.iter(|| {
            s.clear();
            format_row(&mut s, &plan, black_box(424_242), &prepared[&0], &mut v);
        })
    });
    let sobol = Sobol::new(4);
    c.bench_function("sobol/point-4d", |b| {
        b.iter(|| (0..4).map(|d| sobol.coordinate(black_box(987_654), d)).sum::<f64>())
    });
    let lhs = LatinHypercube::new(100_000, 4, 1);
    c.bench_function("lhs/point-4d", |b| b.iter(|| (0..4).map(|d| lhs.coordinate(black_box(54_321), d)).sum::<f64>()));
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(20).measurement_time(std::time::Duration::from_secs(3)).warm_up_time(std::time::Duration::from_millis(500));
    targets = bench
}
criterion_main!(benches);
