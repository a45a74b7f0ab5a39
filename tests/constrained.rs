//! scratch
use rideopt::config::Train;
use rideopt::evaluate::{Scenario, ScenarioSpec};
use rideopt::optimize::constraints::*;
use rideopt::optimize::*;

fn problem(key: &str, vars: Vec<Var>, lo: f64, hi: f64) -> Problem {
    let t = Train::builtin(key).unwrap();
    let space = DesignSpace::relative(t.baseline(), vars, lo, hi).unwrap();
    let mut spec = ScenarioSpec::default_at(t.service_speed);
    let (a, b) = space.box_factors();
    spec.box_lo = a;
    spec.box_hi = b;
    let sc = Scenario::prepare(&t.vehicle, &spec).unwrap();
    Problem::new(space, Objective::Wz, Point::Centre, vec![sc], Aggregate::Max).unwrap()
}

#[test]
#[ignore]
fn scratch_scan() {
    for v in [Var::K1z, Var::C1z, Var::K2z, Var::C2z] {
        let p = problem("thalys", vec![v], 0.25, 4.0);
        let cs = parse_constraints(&[], true).unwrap();
        let pc = PreparedConstraints::new(&p, &cs).unwrap();
        println!("{v:?} baseline {:?}", pc.baseline_values);
        let (lo, hi) = p.space.log_bounds();
        for k in 0..=16 {
            let y = lo[0] + (hi[0] - lo[0]) * k as f64 / 16.0;
            let s = p.space.design(&[y]);
            let vals = pc.values(&s);
            println!("  f {:.3} wz {:.5} vals {:?}", (y - p.space.to_log(&p.space.baseline)[0]).exp(), p.objective_value(&s), vals.iter().zip(&pc.baseline_values).map(|(a, b)| a / b).collect::<Vec<_>>());
        }
    }
}

#[test]
#[ignore]
fn scratch_trains() {
    for key in ["thalys", "ice3", "crh2", "manchester"] {
        let p = problem(key, vec![Var::K1z, Var::C1z, Var::K2z, Var::C2z], 0.25, 4.0);
        let cs = parse_constraints(&[], true).unwrap();
        let t0 = std::time::Instant::now();
        let r = optimize_with_constraints(&p, &cs, &OptimizeOptions::default(), &|_, _| {}).unwrap();
        let dt = t0.elapsed();
        let c = r.constrained.as_ref().unwrap();
        println!("{key}: {:?} wz {:.5} -> {:.5} feasible {} qp {} fb {} inf {} evals {} wall {:?} spread {}", r.optimum.to_array().iter().zip(r.baseline.to_array()).map(|(a, b)| a / b).collect::<Vec<_>>(), r.baseline_objective, r.optimum_objective, c.feasible, c.qp_steps, c.qp_fallbacks, c.infeasible_candidates, r.evaluations, dt, r.starts_spread);
        for s in &r.starts { print!(" {:.5}/{}/{}/{}", s.best_cost, s.evaluations, s.iterations, s.converged); }
        println!();
        for row in &c.constraints { println!("   {} lim {:.6} base {:.6} opt {:.6} margin {:.3e} active {} mu {:?}", row.name, row.limit, row.baseline, row.optimum, row.margin, row.active, row.multiplier); }
        println!("   bounds {:?} flag {:?}", r.active_bounds, c.low_bounce_flag);
    }
}

#[test]
#[ignore]
fn scratch_qp_timing() {
    let jac = vec![vec![1.0, 2.0, 0.5, -0.3], vec![-0.2, 0.1, 1.0, 0.4], vec![0.3, 0.3, 0.3, 0.3], vec![0.0, 0.0, -1.0, 0.0]];
    let n = 2000;
    let t0 = std::time::Instant::now();
    let mut s = 0.0;
    let mut it = 0;
    for i in 0..n {
        let t = [1.0 + i as f64 * 1e-6, 1.0, 0.5, 0.2];
        let q = ProjectionQp { target: &t, scale: &[0.7; 4], lo: &[-1.0; 4], hi: &[1.0; 4], at: &[0.0; 4], g_at: &[0.1, -0.2, 0.05, -0.5], jac: &jac, backoff: &[] };
        let o = q.solve();
        s += o.x[0];
        it += o.iterations;
    }
    println!("qp {:?} {s} iters {}", t0.elapsed() / n, it as f64 / n as f64);
}

#[test]
#[ignore]
fn scratch_settings() {
    let rd: f64 = std::env::var("RD").ok().and_then(|s| s.parse().ok()).unwrap_or(0.0);
    let dw: f64 = std::env::var("DW").ok().and_then(|s| s.parse().ok()).unwrap_or(1.0);
    let xt: f64 = std::env::var("XT").ok().and_then(|s| s.parse().ok()).unwrap_or(0.0);
    for key in ["thalys", "ice3", "crh2", "manchester"] {
        let p = problem(key, vec![Var::K1z, Var::C1z, Var::K2z, Var::C2z], 0.25, 4.0);
        let cs = parse_constraints(&[], true).unwrap();
        let pc = PreparedConstraints::new(&p, &cs).unwrap();
        let env = |k: &str, d: f64| std::env::var(k).ok().and_then(|s| s.parse().ok()).unwrap_or(d);
        let d = ProjectionSettings::default();
        let st = ProjectionSettings { refresh_distance: rd, distance_weight: dw, explore_x_tol: env("EX", d.explore_x_tol), explore_f_tol: env("EF", d.explore_f_tol), explore_max_iters: env("EI", d.explore_max_iters as f64) as usize, polish_max_iters: env("PI", d.polish_max_iters as f64) as usize, polish_starts: env("PS", d.polish_starts as f64) as usize, backoff: env("BO", d.backoff), ..d };
        let opts = OptimizeOptions { x_tol: xt, ..Default::default() };
        let t0 = std::time::Instant::now();
        let (r, stats) = run_prepared(&p, &pc, &opts, &|_, _| {}, &st, t0);
        let c = r.constrained.as_ref().unwrap();
        println!("{key}: wz {:.5} qp {} fb {} inf {} evals {} wall {:?} {stats:?}", r.optimum_objective, c.qp_steps, c.qp_fallbacks, c.infeasible_candidates, r.evaluations, t0.elapsed());
        for s in &r.starts { print!(" {:.5}/{}/{}/{}", s.best_cost, s.evaluations, s.iterations, s.converged); }
        println!();
    }
}

#[test]
#[ignore]
fn scratch_warm() {
    let jac = vec![vec![1.0, 2.0]];
    let q = ProjectionQp { target: &[1.0, 1.0], scale: &[1.0, 1.0], lo: &[-5.0, -5.0], hi: &[5.0, 5.0], at: &[0.0, 0.0], g_at: &[-1.0], jac: &jac, backoff: &[] };
    let o = q.solve();
    println!("{o:?}");
    let o2 = q.solve_warm(&[&o.active]);
    println!("{o2:?}");
}

#[test]
#[ignore]
fn scratch_real_qp() {
    let p = problem("thalys", vec![Var::K1z, Var::C1z, Var::K2z, Var::C2z], 0.25, 4.0);
    let cs = parse_constraints(&[], true).unwrap();
    let pc = PreparedConstraints::new(&p, &cs).unwrap();
    let b = p.space.to_log(&p.space.baseline);
    let yopt: Vec<f64> = b.iter().zip([0.25f64, 1.5006, 0.25, 1.6589]).map(|(a, f)| a + f.ln()).collect();
    let (lo, hi) = p.space.log_bounds();
    let scale: Vec<f64> = p.space.log_widths().iter().map(|w| 1.0 / w).collect();
    for d in [[0.01, 0.02, 0.01, -0.01], [0.001, -0.002, 0.003, 0.001], [0.03, 0.01, 0.05, 0.02]] {
        let y: Vec<f64> = (0..4).map(|j| (yopt[j] + d[j]).clamp(lo[j], hi[j])).collect();
        let h0 = pc.h(&pc.values(&p.space.design(&y)));
        let jac: Vec<Vec<f64>> = (0..4).map(|i| (0..4).map(|j| { let mut yp = y.clone(); yp[j] += 1e-5; (pc.h(&pc.values(&p.space.design_unclipped(&yp)))[i] - h0[i]) / 1e-5 }).collect()).collect();
        let q = ProjectionQp { target: &y, scale: &scale, lo: &lo, hi: &hi, at: &y, g_at: &h0, jac: &jac, backoff: &[1e-6; 4] };
        let o = q.solve();
        println!("h0 {h0:?}\n  {o:?}");
        let o2 = q.solve_warm(&[&o.active]);
        println!("  warm {:?} {:?}", o2.clarabel, o2.x);
    }
}
