//! The baseline (the train as built) of each scenario of a plan, evaluated as the sweep
//! evaluates its cases: what the Pareto plots mark as "baseline". A plan that varies the
//! bending frequency has no baseline body, and a plan of more than [`MAX_SCENARIOS`]
//! scenarios is not re-prepared for it (`None` then).

use super::outcome::Outcome;
use super::plan::Plan;
use crate::evaluate::{evaluate, evaluate_vehicle, Scenario};
use rayon::prelude::*;

/// Most scenarios prepared a second time for their baselines.
pub const MAX_SCENARIOS: usize = 100;

/// Per scenario (plan order): the baseline's objective at the first ranking point and its
/// largest rms secondary stroke [m]; `None` where it was not evaluated or is not finite.
pub fn baselines(plan: &Plan) -> Vec<Option<(f64, f64)>> {
    let n = plan.scenarios.len();
    if n > MAX_SCENARIOS || plan.bending_var().is_some() {
        return vec![None; n];
    }
    (0..n)
        .into_par_iter()
        .map(|s| {
            let train = plan.train_of(s);
            let sc = Scenario::prepare(&train.vehicle, &plan.scenario_spec(s)).ok()?;
            let e = if train.vehicle.flex.is_some() {
                evaluate_vehicle(&train.vehicle, &sc)
            } else {
                evaluate(&train.baseline(), &sc)
            };
            let o = Outcome::of(plan, 0, &e);
            (o.ok && o.objective[0].is_finite()).then_some((o.objective[0], o.stroke))
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_baseline_of_the_default_scenario_is_spec_7() {
        // SPEC §7: Thalys at 300 km/h on german-low, W_z at the centre 2.5573, secondary strokes
        // 2.3105 / 2.5382 mm (the largest: the rear).
        let text = "name = \"b\"\ntrains = [\"thalys\"]\nmethod = \"grid\"\npoints = 2\n\
                    [vars.c2z]\nmin = 20e3\nmax = 80e3\nscale = \"log\"\n\
                    [scenario]\nspeeds_kmh = [300]\ntracks = [\"german-low\"]\npoints = [\"centre\"]\n";
        let plan = Plan::from_toml_str(text, "b.toml").unwrap();
        let b = baselines(&plan);
        let (wz, stroke) = b[0].unwrap();
        assert!((wz / 2.5573 - 1.0).abs() < 2e-3, "{wz}");
        assert!((stroke / 2.5382e-3 - 1.0).abs() < 2e-3, "{stroke}");
    }
}
