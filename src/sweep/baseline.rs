//! The baseline (the train as built) of each scenario of a plan, evaluated as the sweep
//! evaluates its cases: what the Pareto plots mark as "baseline". In a plan that varies the
//! bending frequency the baseline is the train with its body as built
//! ([`Plan::built_bodies`]), on a scenario prepared for that body; a train rigid as built has
//! no comparable baseline there. A plan of more than [`MAX_SCENARIOS`] scenarios is not
//! prepared a second time for its baselines. [`absent`] says why a scenario has none.

use super::outcome::Outcome;
use super::plan::Plan;
use crate::evaluate::{evaluate, evaluate_vehicle, Scenario};
use rayon::prelude::*;

/// Most scenarios prepared a second time for their baselines. Preparing a scenario and
/// evaluating the baseline on it took 6 ms (rigid Thalys and ICE 3, 100 scenarios, one core of a
/// loaded 2-core machine; 4 ms each in parallel on two): at most a few seconds here, no more
/// than the sweep itself spent preparing those scenarios (`merge`, which prepares nothing else,
/// pays it too). Beyond, the Pareto figure says that the baselines are omitted.
pub const MAX_SCENARIOS: usize = 1000;

/// Why scenario `s` of `plan` has no baseline by construction (`None`: it is evaluated, and
/// absent only where that fails or is not finite); the same words for every scenario it
/// applies to.
pub fn absent(plan: &Plan, s: usize) -> Option<String> {
    let n = plan.scenarios.len();
    if n > MAX_SCENARIOS {
        return Some(format!(
            "the plan has {n} scenarios; baselines are evaluated for at most {MAX_SCENARIOS} (each scenario prepared again)"
        ));
    }
    let train = plan.scenarios[s].train;
    (plan.bending_var().is_some() && plan.built_bodies[train].is_none()).then(|| {
        "the body as built has no bending frequency of its own (rigid, or the plan's [body_flex] gives none): \
         not comparable with the flexible bodies of bending_hz"
            .to_string()
    })
}

/// Per scenario (plan order): the baseline's objective at the first ranking point and its
/// largest rms secondary stroke [m]; `None` where it is [`absent`] or is not finite.
pub fn baselines(plan: &Plan) -> Vec<Option<(f64, f64)>> {
    let n = plan.scenarios.len();
    (0..n)
        .into_par_iter()
        .map(|s| {
            if absent(plan, s).is_some() {
                return None;
            }
            let train = plan.train_of(s);
            let mut spec = plan.scenario_spec(s);
            let built;
            let vehicle = match plan.bending_var() {
                // The body as built, on a grid prepared for it alone.
                Some(_) => {
                    spec.bending_hz_range = None;
                    built = train.vehicle.with_flex(plan.built_bodies[plan.scenarios[s].train]);
                    &built
                }
                None => &train.vehicle,
            };
            let sc = Scenario::prepare(vehicle, &spec).ok()?;
            let e =
                if vehicle.flex.is_some() { evaluate_vehicle(vehicle, &sc) } else { evaluate(&train.baseline(), &sc) };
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

    #[test]
    fn beyond_max_scenarios_every_baseline_is_absent_with_the_reason() {
        // 3 trains × 8 tracks × 42 speeds = 1008 scenarios.
        let speeds: Vec<String> = (0..42).map(|i| (100 + 5 * i).to_string()).collect();
        let tracks =
            "\"german-low\", \"german-high\", \"fra-1\", \"fra-2\", \"fra-3\", \"fra-4\", \"fra-5\", \"fra-6\"";
        let text = format!(
            "name = \"n\"\ntrains = [\"thalys\", \"ice3\", \"crh2\"]\nmethod = \"grid\"\npoints = 2\n\
             [vars.c2z]\nmin = 20e3\nmax = 80e3\n[scenario]\nspeeds_kmh = [{}]\ntracks = [{tracks}]\n",
            speeds.join(",")
        );
        let plan = Plan::from_toml_str(&text, "n.toml").unwrap();
        assert_eq!(plan.scenarios.len(), 1008);
        let why = absent(&plan, 0).expect("too many scenarios");
        assert!(why.contains("1008 scenarios") && why.contains("at most 1000"), "{why}");
        assert!(baselines(&plan).iter().all(Option::is_none));
    }
}
