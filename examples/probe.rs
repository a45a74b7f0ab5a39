use rideopt::config::Train;
use rideopt::evaluate::*;
fn main() {
    let args: Vec<f64> = std::env::args().skip(1).map(|a| a.parse().unwrap()).collect();
    let kappas = [args[0]]; let ratio = args[1];
    for kappa in kappas {
    for order in [4usize, 5, 6] {
    for tol in [3e-4, 1e-4] {
    for (lo, hi) in [(0.5, 2.0), (0.25, 4.0)] {
        let mut line = format!("k {kappa} order {order} tol {tol:e} box {lo}-{hi}:");
        let mut worst_all: f64 = 0.0;
        for t in Train::all_builtin() {
            let mut spec = ScenarioSpec::default_at(t.service_speed);
            spec.box_lo = lo; spec.box_hi = hi;
            let t0 = std::time::Instant::now();
            let sc = Scenario::prepare_with(&t.vehicle, &spec, &GridOptions { order, panel_tol: tol, pole_kappa: kappa, max_ratio: ratio, ..Default::default() }).unwrap();
            let prep = t0.elapsed();
            let fine = Scenario::prepare_with(&t.vehicle, &spec, &GridOptions { order: 8, panel_tol: 1e-8, max_ratio: 1.1, interior_designs: 64, pole_kappa: 0.5, pole_designs: 400 }).unwrap();
            // random test designs not in the prep set
            let mut s: u64 = 12345;
            let mut worst: f64 = 0.0;
            for k in 0..200 {
                let mut f = [1.0; 4];
                for i in 0..4 { s = s.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407); let u = (s >> 11) as f64 / (1u64<<53) as f64; f[i] = (lo.ln() + (hi.ln()-lo.ln())*u).exp(); if k < 16 { f[i] = if k & (1<<i) != 0 {hi} else {lo}; } }
                let d = t.baseline().scaled(f);
                let a = evaluate(&d, &sc); let b = evaluate(&d, &fine);
                let fa = flat(&a); let fb = flat(&b);
                for i in 0..fa.len() { worst = worst.max((fa[i]/fb[i]-1.0).abs()); }
            }
            worst_all = worst_all.max(worst);
            line += &format!(" {}:{}n {:.1e} ({:.1}ms, fine {})", t.key, sc.node_count(), worst, prep.as_secs_f64()*1e3, fine.node_count());
        }
        println!("{line} worst {worst_all:.1e}");
    }}}}
}
fn flat(e: &Evaluation) -> Vec<f64> {
    let mut v = vec![];
    for p in &e.points { v.extend([p.a_rms, p.aw_sperling, p.aw_wk, p.aw_wb]); }
    v.extend(e.secondary_stroke_rms); v.extend(e.primary_stroke_rms); v.extend(e.wheel_load_rms);
    v
}
