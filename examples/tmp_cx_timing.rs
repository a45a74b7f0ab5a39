use rideopt::config::Train;
use rideopt::evaluate::{evaluate, Scenario, ScenarioSpec};
use rideopt::excitation::spectrum::WavelengthBand;
use rideopt::model::modal::modes;
use std::time::Instant;
fn main() {
    for t in Train::all_builtin() {
        let mut spec = ScenarioSpec::default_at(t.service_speed);
        spec.box_lo = 0.25; spec.box_hi = 4.0;
        let t0 = Instant::now();
        let sc = Scenario::prepare(&t.vehicle, &spec).unwrap();
        let tp = t0.elapsed();
        let mut ext = spec.clone(); ext.band = WavelengthBand::new(1.0, 300.0).unwrap();
        let t0 = Instant::now();
        let sce = Scenario::prepare(&t.vehicle, &ext).unwrap();
        let tpe = t0.elapsed();
        let d = t.baseline().scaled([1.1, 0.9, 1.2, 0.8]);
        let n = 2000;
        let t0 = Instant::now();
        let mut s = 0.0;
        for _ in 0..n { s += evaluate(&d, &sc).points[0].wz; }
        let te = t0.elapsed() / n;
        let t0 = Instant::now();
        for _ in 0..n { s += evaluate(&d, &sce).points[0].wz; }
        let tee = t0.elapsed() / n;
        let t0 = Instant::now();
        for _ in 0..n { s += modes(&t.vehicle.with_suspension(d)).body_bounce_hz(); }
        let tm = t0.elapsed() / n;
        println!("{} prep {:?} prep_ext {:?} nodes {} / {} eval {:?} eval_ext {:?} modes {:?} {s}", t.key, tp, tpe, sc.node_count(), sce.node_count(), te, tee, tm);
    }
}
