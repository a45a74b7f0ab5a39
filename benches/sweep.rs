//! Benchmarks of the sweep hot path on the scenario of `configs/sweeps/million.toml` (Thalys,
//! c1z and c2z over 10–100 kN s/m): one evaluation alone; one batch of 10^4 cases (evaluate +
//! CSV rows, or evaluate + typed columns, into reused buffers, in case order) on a rayon pool
//! of 1 and 2 threads; the pipeline (`rideopt::sweep::run`: scenario preparation, batches, the
//! writer thread) over 10^4 cases into a sink that only counts bytes, as CSV and as Parquet
//! parts; the writing alone (one CSV row, one case's columns, the Parquet encoding and file
//! assembly of a 10^4-case part), and the design generators (Sobol, Latin hypercube). The
//! end-to-end 10^6-case timings with the writer and the disk are CLI runs recorded in
//! BENCHMARKS.md. Run with `cargo bench --bench sweep`.

use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use rideopt::evaluate::evaluate;
use rideopt::sweep::columns::ColumnPart;
use rideopt::sweep::dataset::PartEncoder;
use rideopt::sweep::lhs::LatinHypercube;
use rideopt::sweep::rows::{format_batch_into, format_row, push_csv_row, PreparedScenario, RowForm};
use rideopt::sweep::run::{Batch, NoProgress, Output};
use rideopt::sweep::sobol::Sobol;
use rideopt::sweep::{Plan, Sink};
use std::collections::HashMap;
use std::hint::black_box;
use std::sync::atomic::AtomicBool;

/// A sink that counts the bytes it is given (CSV rows, or a Parquet part assembled in memory).
struct Count<'a>(usize, Option<&'a PartEncoder>);

impl Sink for Count<'_> {
    type Error = rideopt::Error;
    fn write(&mut self, batch: &Batch) -> Result<(), Self::Error> {
        self.0 += match self.1 {
            None => batch.parts.iter().map(|p| p.rows.len()).sum::<usize>(),
            Some(enc) => enc.write(Vec::new(), batch.encoded.as_ref().map_err(Clone::clone)?, &batch.ids)?.len(),
        };
        Ok(())
    }
}

const PLAN: &str = "name='bench'\ntrains=['thalys']\nmethod='grid'\npoints=1000\n\
[vars.c1z]\nmin=10e3\nmax=100e3\n[vars.c2z]\nmin=10e3\nmax=100e3\n";

fn bench(c: &mut Criterion) {
    let plan = Plan::from_toml_str(PLAN, "bench").unwrap();
    let prepared: HashMap<usize, PreparedScenario> = [(0, PreparedScenario::prepare(&plan, 0))].into_iter().collect();
    let sc = prepared[&0].scenario.as_ref().unwrap();
    let layout = plan.layout();
    let mut v = [0.0; 2];
    plan.design_values(424_242, &mut v);
    c.bench_function("evaluate/one-case", |b| b.iter(|| evaluate(&plan.design(0, black_box(&v)), sc)));
    let mut g = c.benchmark_group("sweep-batch");
    g.throughput(Throughput::Elements(10_000));
    let encoder = PartEncoder::new(&plan, layout).unwrap();
    for threads in [1, 2] {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
        let mut parts = Vec::new();
        for (name, form) in [("10k-cases", RowForm::Text), ("10k-cases-columns", RowForm::Columns)] {
            g.bench_function(format!("{name}/{threads}-threads"), |b| {
                b.iter(|| {
                    let ids = black_box(123_456..133_456);
                    pool.install(|| format_batch_into(&plan, layout, form, &prepared, ids, &mut parts, &|_| {}))
                })
            });
        }
        // The encoder's input: the columns of the 10^4 cases (whichever benchmarks ran above).
        pool.install(|| {
            format_batch_into(&plan, layout, RowForm::Columns, &prepared, 123_456..133_456, &mut parts, &|_| {})
        });
        assert_eq!(parts.iter().map(|p| p.cols.len()).sum::<usize>(), 10_000);
        g.bench_function(format!("parquet-encode-10k-cases/{threads}-threads"), |b| {
            b.iter(|| pool.install(|| encoder.encode(black_box(&parts)).unwrap().len()))
        });
        let encoded = encoder.encode(&parts).unwrap();
        if threads == 1 {
            g.bench_function("parquet-write-10k-cases", |b| {
                b.iter(|| encoder.write(Vec::with_capacity(1 << 22), black_box(&encoded), &(0..10_000)).unwrap().len())
            });
            // Into a file as the sweep writes a part (unbuffered; without its sync).
            let path = std::env::temp_dir().join(format!("rideopt-bench-part-{}.parquet", std::process::id()));
            g.bench_function("parquet-write-10k-cases-file", |b| {
                b.iter(|| {
                    let f = std::fs::File::create(&path).unwrap();
                    encoder.write(f, black_box(&encoded), &(0..10_000)).unwrap().metadata().unwrap().len()
                })
            });
            std::fs::remove_file(&path).ok();
        }
    }
    let pool = rayon::ThreadPoolBuilder::new().num_threads(2).build().unwrap();
    let go = AtomicBool::new(false);
    let csv = Output::Csv(layout.clone());
    let parquet = Output::Parquet(PartEncoder::new(&plan, layout).unwrap());
    for (name, out, enc) in [("run-10k-cases", &csv, None), ("run-10k-cases-parquet", &parquet, Some(&encoder))] {
        g.bench_function(format!("{name}/2-threads"), |b| {
            b.iter(|| {
                let ids = black_box(123_456..133_456);
                let r = rideopt::sweep::run(&plan, out, ids, 2_500, &pool, Count(0, enc), &NoProgress, &go);
                r.unwrap().sink.0
            })
        });
    }
    g.finish();
    let e = Ok(evaluate(&plan.design(0, &v), sc));
    let mut row = String::with_capacity(1024);
    c.bench_function("csv-row/format-only", |b| {
        b.iter(|| {
            row.clear();
            push_csv_row(&mut row, layout, black_box(424_242), &prepared[&0], &v, black_box(&e));
            row.len()
        })
    });
    // The floats of that row alone (shortest round-trip, the same formatter): the bulk of it.
    let floats: Vec<f64> = {
        let mut r = String::new();
        push_csv_row(&mut r, layout, 424_242, &prepared[&0], &v, &e);
        r.pop();
        r.split(',').filter(|f| f.contains(['.', 'e'])).filter_map(|f| f.parse().ok()).collect()
    };
    c.bench_function(&format!("csv-row/{}-floats-only", floats.len()), |b| {
        b.iter(|| {
            row.clear();
            for &x in black_box(&floats) {
                rideopt::sweep::rows::push_f64(&mut row, x);
            }
            row.len()
        })
    });
    // The same floats in one call, as a row writes them (eight at a time where the CPU can), and
    // on the AVX2 path (four at a time; zmij's on a CPU without AVX2).
    use rideopt::sweep::float_text::{push_each, push_each_on, Path};
    c.bench_function(&format!("csv-row/{}-floats-batch", floats.len()), |b| {
        b.iter(|| {
            row.clear();
            push_each(&mut row, black_box(&floats));
            row.len()
        })
    });
    c.bench_function(&format!("csv-row/{}-floats-avx2", floats.len()), |b| {
        b.iter(|| {
            row.clear();
            push_each_on(Path::Avx2, &mut row, black_box(&floats), None);
            row.len()
        })
    });
    let mut cols = ColumnPart::default();
    cols.clear(layout);
    let ev = e.as_ref().ok();
    c.bench_function("columns/push-only", |b| {
        b.iter(|| {
            if cols.len() == 10_000 {
                cols.clear(layout);
            }
            cols.push(layout, black_box(424_242), 0, &v, black_box(ev), None);
            // As a sweep does at the end of each part of CHUNK cases.
            if cols.len() % rideopt::sweep::rows::CHUNK as usize == 0 {
                cols.finish();
            }
        })
    });
    let mut s = String::with_capacity(1024);
    c.bench_function("format_row/one-case", |b| {
        b.iter(|| {
            s.clear();
            format_row(&mut s, &plan, layout, black_box(424_242), &prepared[&0], &mut v);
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
