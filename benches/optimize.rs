//! Benchmarks of the optimisation (issue 3's speed targets): one full default optimisation of
//! one train (8 starts, default termination) on the machine's cores, the same on one thread
//! (the `--jobs 1` run, whose time per evaluation is compared with one `evaluate`), and the
//! `evaluate` call itself on the same scenario, and a back-to-back pair in one group that makes
//! the optimiser's per-evaluation overhead measurable: a fixed-iteration Nelder–Mead start and
//! the same number of bare `evaluate` calls. Throughput is in evaluations, so criterion prints
//! evaluations per second. Run with `cargo bench --bench optimize`.

use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use rideopt::config::Train;
use rideopt::evaluate::{evaluate, Scenario, ScenarioSpec};
use rideopt::optimize::{
    nelder_mead, optimize, Aggregate, DesignSpace, Objective, OptimizeOptions, Point, Problem, Var,
};
use std::hint::black_box;

fn bench(c: &mut Criterion) {
    let opts = OptimizeOptions::default();
    // The 7-DOF model (SPEC §9): flexible Thalys, L = 25.5 m, f_b = 10 Hz, ζ_b = 0.02, the same
    // default optimisation (issue 9's target: ≤ 12 ms for 8 starts).
    {
        let t = Train::builtin("thalys").unwrap();
        let body = rideopt::model::BodyFlex { length_m: 25.5, bending_hz: 10.0, damping_ratio: 0.02 };
        let v = t.vehicle.with_flex(Some(body));
        let space = DesignSpace::relative(t.baseline(), Var::ALL.to_vec(), 0.5, 2.0).unwrap();
        let sc = Scenario::prepare(&v, &ScenarioSpec::default_at(t.service_speed)).unwrap();
        let problem = Problem::new(space, Objective::Wz, Point::Centre, vec![sc], Aggregate::Max).unwrap();
        let evals = optimize(&problem, &opts, &|_, _| {}).evaluations as u64;
        let mut g = c.benchmark_group("optimize/thalys-flex-10hz");
        g.throughput(Throughput::Elements(evals));
        g.bench_function(format!("default-8-starts/{}threads/{evals}evals", rayon::current_num_threads()), |b| {
            b.iter(|| optimize(black_box(&problem), &opts, &|_, _| {}))
        });
        g.finish();
    }
    for key in ["thalys", "crh2"] {
        let t = Train::builtin(key).unwrap();
        let space = DesignSpace::relative(t.baseline(), Var::ALL.to_vec(), 0.5, 2.0).unwrap();
        let sc = Scenario::prepare(&t.vehicle, &ScenarioSpec::default_at(t.service_speed)).unwrap();
        let problem = Problem::new(space, Objective::Wz, Point::Centre, vec![sc.clone()], Aggregate::Max).unwrap();
        let evals = optimize(&problem, &opts, &|_, _| {}).evaluations as u64;
        let mut g = c.benchmark_group(format!("optimize/{key}"));
        g.throughput(Throughput::Elements(evals));
        g.bench_function(format!("default-8-starts/{}threads/{evals}evals", rayon::current_num_threads()), |b| {
            b.iter(|| optimize(black_box(&problem), &opts, &|_, _| {}))
        });
        let one = rayon::ThreadPoolBuilder::new().num_threads(1).build().unwrap();
        g.bench_function(format!("default-8-starts/1thread/{evals}evals"), |b| {
            b.iter(|| one.install(|| optimize(black_box(&problem), &opts, &|_, _| {})))
        });
        g.finish();
        let mut g = c.benchmark_group(format!("optimize/{key}"));
        g.throughput(Throughput::Elements(1));
        let design = t.baseline().scaled([1.1, 0.9, 1.2, 0.8]);
        g.bench_function("evaluate-same-scenario", |b| b.iter(|| evaluate(black_box(&design), black_box(&sc))));
        g.bench_function("objective_value", |b| b.iter(|| problem.objective_value(black_box(&design))));
        g.finish();
        // The optimiser's overhead per evaluation, measured against `evaluate` in one group:
        // one start of a fixed 300 iterations (tolerances that are never met) and the same
        // number of bare `evaluate` calls, both with throughput in evaluations, so the
        // difference of the two per-element times is what the optimiser adds per evaluation.
        let fixed =
            OptimizeOptions { starts: 1, max_iters: 300, x_tol: f64::MIN_POSITIVE, f_tol: f64::MIN_POSITIVE, ..opts };
        let y0 = problem.space.to_log(&problem.space.baseline);
        let cost = |y: &[f64]| problem.log_cost(y);
        let n = nelder_mead(&cost, &y0, &problem.space, &fixed).evaluations;
        let mut g = c.benchmark_group(format!("optimize/overhead-vs-evaluate/{key}"));
        g.throughput(Throughput::Elements(n as u64));
        g.bench_function(format!("nelder_mead-300iters/{n}evals"), |b| {
            b.iter(|| nelder_mead(&cost, black_box(&y0), &problem.space, &fixed))
        });
        g.bench_function(format!("evaluate-x{n}"), |b| {
            b.iter(|| {
                for _ in 0..n {
                    black_box(evaluate(black_box(&design), &sc));
                }
            })
        });
        g.finish();
    }
    // Issue 4: one constrained optimisation (SPEC §6 default set, box 0.25x-4x) per train,
    // including the preparation of the extended-band constraint scenarios.
    for t in Train::all_builtin() {
        let space = DesignSpace::relative(t.baseline(), Var::ALL.to_vec(), 0.25, 4.0).unwrap();
        let (a, b) = space.box_factors();
        let spec = ScenarioSpec { box_lo: a, box_hi: b, ..ScenarioSpec::default_at(t.service_speed) };
        let sc = Scenario::prepare(&t.vehicle, &spec).unwrap();
        let p = Problem::new(space, Objective::Wz, Point::Centre, vec![sc], Aggregate::Max).unwrap();
        let set = rideopt::optimize::constraints::parse_constraints(&[], true).unwrap();
        c.bench_function(&format!("optimize_constrained/{}/box0.25-4", t.key), |bch| {
            bch.iter(|| {
                let q = black_box(&p).clone().with_constraints(set.clone()).unwrap();
                rideopt::optimize::constraints::optimize_constrained(&q, &opts, &|_, _| {})
            })
        });
    }
    // The optimiser's own cost per evaluation: one start on a 4-D quadratic (no model).
    let t = Train::builtin("thalys").unwrap();
    let space = DesignSpace::relative(t.baseline(), Var::ALL.to_vec(), 0.5, 2.0).unwrap();
    let centre: Vec<f64> = space.to_log(&t.baseline().scaled([0.7, 1.3, 0.9, 1.1]));
    let quad = move |y: &[f64]| 1.0 + y.iter().zip(&centre).map(|(a, b)| (a - b).powi(2)).sum::<f64>();
    let y0 = space.to_log(&t.baseline());
    let n = nelder_mead(&quad, &y0, &space, &opts).evaluations as u64;
    let mut g = c.benchmark_group("optimize/overhead");
    g.throughput(Throughput::Elements(n));
    g.bench_function(format!("nelder_mead-quadratic-4d/{n}evals"), |b| {
        b.iter(|| nelder_mead(&quad, black_box(&y0), &space, &opts))
    });
    g.finish();
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(20).measurement_time(std::time::Duration::from_secs(3)).warm_up_time(std::time::Duration::from_millis(500));
    targets = bench
}
criterion_main!(benches);
