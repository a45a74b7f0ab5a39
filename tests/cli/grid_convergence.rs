//! SPEC §4: every frequency-domain output within 0.1 % of the converged value for every design
//! inside the box the scenario was prepared for — checked at the baseline, the 16 corners and
//! seeded random interior points (different from the ones the grid was refined on), for the
//! default 0.5×–2× box and for 0.25×–4×, against a much finer grid (8-point panels, four
//! times tighter pole spacing, 10⁴ times tighter panel tolerance). The same for the flexible
//! body of SPEC §9 (whose coupled bending resonance is sharp): Thalys and ICE 3 at f_b = 6, 10
//! and 16 Hz, and a scenario prepared for a `bending_hz_range` evaluated at f_b inside it.

use crate::util::outputs;
use rideopt::config::Train;
use rideopt::evaluate::{evaluate, evaluate_vehicle, Evaluation, GridOptions, Scenario, ScenarioSpec};
use rideopt::model::flex::{BodyFlex, DEFAULT_DAMPING_RATIO};
use rideopt::model::{ElementOptions, Vehicle};

/// The much finer reference grid.
const REFERENCE: GridOptions = GridOptions {
    order: 8,
    panel_tol: 1e-8,
    max_ratio: 1.2,
    interior_designs: 48,
    pole_kappa: 0.5,
    pole_designs: 400,
    max_nodes: 2_000_000,
};

fn check_box(lo: f64, hi: f64) {
    let reference = REFERENCE;
    for t in Train::all_builtin() {
        let mut spec = ScenarioSpec::default_at(t.service_speed);
        spec.box_lo = lo;
        spec.box_hi = hi;
        let sc = Scenario::prepare(&t.vehicle, &spec).unwrap();
        let fine = Scenario::prepare_with(&t.vehicle, &spec, &reference).unwrap();
        assert!(fine.node_count() > 3 * sc.node_count());
        let designs = box_designs(lo, hi, 40, 0xC0FFEE ^ (lo.to_bits() >> 12));
        for f in designs {
            let d = t.baseline().scaled(f);
            let what = format!("{} box {lo}-{hi} factors {f:?}", t.key);
            assert_converged(&evaluate(&d, &sc), &evaluate(&d, &fine), &what);
        }
    }
}

#[test]
fn default_box_grid_is_converged_everywhere_in_the_box() {
    check_box(0.5, 2.0);
}

#[test]
fn wide_box_grid_is_converged_everywhere_in_the_box() {
    check_box(0.25, 4.0);
}

#[test]
fn structured_evaluation_equals_general_mck_path() {
    // SPEC §1: the fast path must agree with the general M-C-K path to round-off (1e-9 rel),
    // at the baseline and on randomly perturbed designs.
    let mut state: u64 = 42;
    let mut uniform = || {
        state = state.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        (state >> 11) as f64 / (1u64 << 53) as f64
    };
    for t in Train::all_builtin() {
        let sc = Scenario::prepare(&t.vehicle, &ScenarioSpec::default_at(t.service_speed)).unwrap();
        for k in 0..4 {
            let f = if k == 0 { [1.0; 4] } else { [0, 1, 2, 3].map(|_| 0.5 * 4f64.powf(uniform())) };
            let d = t.baseline().scaled(f);
            let (a, b) = (outputs(&evaluate(&d, &sc)), outputs(&sc.evaluate_general(&d)));
            for (x, y) in a.iter().zip(&b) {
                assert!((x / y - 1.0).abs() < 1e-9, "{}: {x} vs general {y}", t.key);
            }
        }
    }
}

#[test]
fn asymmetric_vehicle_uses_the_general_path_and_stays_consistent() {
    // Breaking the symmetry slightly must move the outputs continuously from the symmetric
    // values (no jump between the two paths).
    let t = Train::builtin("thalys").unwrap();
    let mut v = t.vehicle.clone();
    v.factors.k1z = [1.0, 1.0, 1.0, 1.0 + 1e-7];
    assert!(v.blocks().is_none());
    let spec = ScenarioSpec::default_at(t.service_speed);
    let sym = Scenario::prepare(&t.vehicle, &spec).unwrap();
    let asym = Scenario::prepare(&v, &spec).unwrap();
    let (a, b) = (outputs(&evaluate(&t.baseline(), &sym)), outputs(&evaluate(&t.baseline(), &asym)));
    for (x, y) in a.iter().zip(&b) {
        assert!((x / y - 1.0).abs() < 1e-4, "{x} vs {y}");
    }
}

/// Test designs over the box [lo, hi]: baseline, the 16 corners and `interior` seeded random
/// points (uniform in log space).
fn box_designs(lo: f64, hi: f64, interior: usize, seed: u64) -> Vec<[f64; 4]> {
    let mut state: u64 = seed;
    let mut uniform = || {
        state = state.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        (state >> 11) as f64 / (1u64 << 53) as f64
    };
    let mut designs = vec![[1.0; 4]];
    for mask in 0..16 {
        designs.push([0, 1, 2, 3].map(|i| if mask & (1 << i) != 0 { hi } else { lo }));
    }
    for _ in 0..interior {
        designs.push([0, 1, 2, 3].map(|_| (lo.ln() + (hi.ln() - lo.ln()) * uniform()).exp()));
    }
    designs
}

fn flexible(t: &Train, f_b: f64) -> Vehicle {
    let body = BodyFlex {
        length_m: BodyFlex::default_length(t.vehicle.l_c),
        bending_hz: f_b,
        damping_ratio: DEFAULT_DAMPING_RATIO,
    };
    t.vehicle.with_flex(Some(body.validated(t.vehicle.l_c).unwrap()))
}

fn assert_converged(a: &Evaluation, b: &Evaluation, what: &str) {
    let (a, b) = (outputs(a), outputs(b));
    assert_eq!(a.len(), b.len());
    for (k, (x, y)) in a.iter().zip(&b).enumerate() {
        assert!((x / y - 1.0).abs() < 1e-3, "{what} output {k}: {x} vs converged {y}");
    }
}

/// SPEC §4 and §9 "Numerics": the 0.1 % rule for every design in the box and for the f_b, ζ_b
/// in use. Fewer random interior points than the rigid check (8 per box and body, besides the
/// baseline and the 16 corners) to keep the run time modest.
fn check_flexible_box(lo: f64, hi: f64) {
    for key in ["thalys", "ice3"] {
        let t = Train::builtin(key).unwrap();
        for f_b in [6.0, 10.0, 16.0] {
            let v = flexible(&t, f_b);
            let mut spec = ScenarioSpec::default_at(t.service_speed);
            spec.box_lo = lo;
            spec.box_hi = hi;
            let sc = Scenario::prepare(&v, &spec).unwrap();
            let fine = Scenario::prepare_with(&v, &spec, &REFERENCE).unwrap();
            assert!(fine.node_count() > 3 * sc.node_count());
            for f in box_designs(lo, hi, 8, 0xF1E3 ^ f_b.to_bits()) {
                let d = t.baseline().scaled(f);
                let what = format!("{key} f_b {f_b} box {lo}-{hi} factors {f:?}");
                assert_converged(&evaluate(&d, &sc), &evaluate(&d, &fine), &what);
            }
        }
    }
}

#[test]
fn flexible_body_default_box_grid_is_converged_everywhere_in_the_box() {
    check_flexible_box(0.5, 2.0);
}

#[test]
fn flexible_body_wide_box_grid_is_converged_everywhere_in_the_box() {
    check_flexible_box(0.25, 4.0);
}

#[test]
fn grid_prepared_for_a_bending_range_is_converged_over_that_range() {
    // A scenario prepared with `bending_hz_range` (a sweep over f_b) must meet the 0.1 % rule
    // for bodies inside the range, not only for its nominal body: `evaluate_vehicle` at f_b
    // between the sampled values against a fine grid prepared for that very body.
    let t = Train::builtin("thalys").unwrap();
    let mut spec = ScenarioSpec::default_at(t.service_speed);
    spec.bending_hz_range = Some((6.0, 16.0));
    let sc = Scenario::prepare(&flexible(&t, 10.0), &spec).unwrap();
    let own = ScenarioSpec::default_at(t.service_speed);
    for f_b in [6.9, 8.3, 13.7] {
        let v = flexible(&t, f_b);
        let fine = Scenario::prepare_with(&v, &own, &REFERENCE).unwrap();
        for f in box_designs(0.5, 2.0, 4, 0xB0D1 ^ f_b.to_bits()) {
            let d = t.baseline().scaled(f);
            let what = format!("range 6-16 Hz, f_b {f_b}, factors {f:?}");
            assert_converged(&evaluate_vehicle(&v.with_suspension(d), &sc), &evaluate(&d, &fine), &what);
        }
    }
}

/// `t` with SPEC §10's elements (the README's end bushes and air spring), optionally with the
/// flexible body at 10 Hz.
fn with_elements(t: &Train, flex: bool) -> Vehicle {
    let mut v = if flex { flexible(t, 10.0) } else { t.vehicle.clone() };
    v.elements = ElementOptions { k1s: Some(3e7), k2s: Some(5e6), k2r: Some(1.5e6), c2r: Some(60e3) };
    v.validated().unwrap()
}

#[test]
fn grid_with_suspension_elements_is_converged_everywhere_in_the_box() {
    // Issue 10: SPEC §4's 0.1 % rule with every element of SPEC §10 present, on every train,
    // rigid and combined with the flexible body (baseline, 16 corners, 8 random interior points).
    for t in Train::all_builtin() {
        for flex in [false, true] {
            let v = with_elements(&t, flex);
            let spec = ScenarioSpec::default_at(t.service_speed);
            let sc = Scenario::prepare(&v, &spec).unwrap();
            let fine = Scenario::prepare_with(&v, &spec, &REFERENCE).unwrap();
            for f in box_designs(0.5, 2.0, 8, 0xE1E ^ u64::from(flex)) {
                let d = t.baseline().scaled(f);
                let what = format!("{} elements flex={flex} factors {f:?}", t.key);
                assert_converged(&evaluate(&d, &sc), &evaluate(&d, &fine), &what);
            }
        }
    }
}

#[test]
fn asymmetric_vehicle_with_elements_stays_consistent_with_the_symmetric_one() {
    // Element factors send a vehicle with elements to the general path; a factor 1 + 1e-7 must
    // move every output continuously from the structured (per-node) kernel's values.
    let t = Train::builtin("ice3").unwrap();
    let v = with_elements(&t, false);
    let mut w = v.clone();
    w.factors.c2z = [1.0, 1.0 + 1e-7];
    let spec = ScenarioSpec::default_at(t.service_speed);
    let sym = Scenario::prepare(&v, &spec).unwrap();
    let (a, b) = (outputs(&evaluate(&t.baseline(), &sym)), outputs(&evaluate_vehicle(&w, &sym)));
    for (x, y) in a.iter().zip(&b) {
        assert!((x / y - 1.0).abs() < 1e-6, "{x} vs {y}");
    }
}

/// SPEC §4 for a sweep's grid: every design the plan produces within 0.1 % of the converged
/// value. configs/sweeps/all-trains-sobol.toml varies all four parameters of every train over
/// wide ranges; with 200 pole designs whatever the box (grid rule 1) its CRH2 scenarios had
/// outputs up to 0.49 % off at 2–4 of 4 096 designs (case 63994: c1z 8.85 kN s/m, c2z 10.8 kN
/// s/m, a_rms at the centre 0.42 % off). Checked: the CRH2 scenarios at 250 and 300 km/h and
/// the Thalys at 300 km/h, designs 2, 6, 10, … (1 024 of 4 096: the Sobol designs a fixed 200
/// pole designs failed on are all 2 mod 4, e.g. 78, 1074, 2554, 3870), on the grid the sweep
/// prepares.
#[test]
fn a_wide_sweeps_grid_is_converged_for_the_plans_designs() {
    use rideopt::sweep::plan::Plan;
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/configs/sweeps/all-trains-sobol.toml");
    let plan = Plan::from_toml_str(&std::fs::read_to_string(path).unwrap(), path).unwrap();
    let wanted = [("crh2", 250.0), ("crh2", 300.0), ("thalys", 300.0)];
    let mut values = vec![0.0; plan.vars.len()];
    let mut checked = 0;
    for s in 0..plan.scenarios.len() {
        let sc = &plan.scenarios[s];
        let key = plan.train_of(s).key.as_str();
        if sc.track != 0 || !wanted.contains(&(key, sc.speed_kmh)) {
            continue;
        }
        let v = &plan.train_of(s).vehicle;
        let spec = plan.scenario_spec(s);
        let grid = Scenario::prepare(v, &spec).unwrap();
        let fine = Scenario::prepare_with(v, &spec, &REFERENCE).unwrap();
        for d in (2..plan.designs).step_by(4) {
            plan.design_values(d, &mut values);
            let design = plan.design(s, &values);
            let what = format!("{key} {} km/h design {d} {design:?}", sc.speed_kmh);
            assert_converged(&evaluate(&design, &grid), &evaluate(&design, &fine), &what);
            checked += 1;
        }
    }
    assert_eq!(checked, 3 * 1024);
}

/// A sweep's grid is refined for the designs the plan produces: a plan varying c1z and c2z
/// keeps k1z and k2z at the baseline in its box (grid rule 2), needs fewer nodes than the same
/// ranges over all four parameters, and is still within 0.1 % of the converged value.
#[test]
fn a_sweeps_grid_keeps_the_parameters_it_does_not_vary_at_the_baseline() {
    use rideopt::sweep::plan::Plan;
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/configs/sweeps/million.toml");
    let plan = Plan::from_toml_str(&std::fs::read_to_string(path).unwrap(), path).unwrap();
    let spec = plan.scenario_spec(0);
    let ranges = spec.param_box.expect("a sweep gives each parameter its range");
    let base = plan.train_of(0).baseline();
    assert_eq!((ranges[0], ranges[2], ranges[4]), ((1.0, 1.0), (1.0, 1.0), (1.0, 1.0)));
    assert!((ranges[1].0 - 10e3 / base.c1z).abs() < 1e-12 && (ranges[1].1 - 100e3 / base.c1z).abs() < 1e-12);
    assert!((ranges[3].0 - 10e3 / base.c2z).abs() < 1e-12 && (ranges[3].1 - 100e3 / base.c2z).abs() < 1e-12);
    let v = &plan.train_of(0).vehicle;
    let grid = Scenario::prepare(v, &spec).unwrap();
    let cube = Scenario::prepare(v, &ScenarioSpec { param_box: None, ..spec.clone() }).unwrap();
    assert!(grid.node_count() * 3 < cube.node_count() * 2, "{} vs {}", grid.node_count(), cube.node_count());
    let fine = Scenario::prepare_with(v, &spec, &REFERENCE).unwrap();
    let mut values = vec![0.0; plan.vars.len()];
    for d in (0..plan.designs).step_by(9973) {
        plan.design_values(d, &mut values);
        let design = plan.design(0, &values);
        assert_converged(&evaluate(&design, &grid), &evaluate(&design, &fine), &format!("million design {d}"));
    }
}
