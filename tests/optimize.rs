use rideopt::config::Train;
use rideopt::evaluate::{Scenario, ScenarioSpec};
use rideopt::optimize::*;

#[test]
fn scratch() {
    for t in Train::all_builtin() {
        let space = DesignSpace::relative(t.baseline(), Var::ALL.to_vec(), 0.5, 2.0).unwrap();
        let sc = Scenario::prepare(&t.vehicle, &ScenarioSpec::default_at(t.service_speed)).unwrap();
        let p = Problem::new(space, Objective::Wz, Point::Centre, vec![sc], Aggregate::Max).unwrap();
        let t0 = std::time::Instant::now();
        let r = optimize(&p, &OptimizeOptions::default(), &|_, _| {});
        println!("{} {:?} base {} opt {} imp {:.3}% spread {:e} evals {} act {:?} sens {:?} {:?} conv {:?} iters {:?} {:?}", t.key, r.optimum.to_array().iter().zip(t.baseline().to_array()).map(|(a,b)| a/b).collect::<Vec<_>>(), r.baseline_objective, r.optimum_objective, r.improvement_pct, r.starts_spread, r.evaluations, r.active_bounds, r.sensitivities, t0.elapsed(), r.starts.iter().map(|s| s.converged).collect::<Vec<_>>(), r.starts.iter().map(|s| s.iterations).collect::<Vec<_>>(), r.starts.iter().map(|s| s.best_cost).collect::<Vec<_>>());
    }
}
