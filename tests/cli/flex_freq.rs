//! The frequency domain of the flexible car body (SPEC §9): the structured flexible-body kernel
//! (bounce triple in closed form) against the general 7×7 M-C-K path, to round-off (1e-9
//! relative on every output), over random designs and random bending data on every compiled-in
//! train; and the general path of an asymmetric flexible vehicle (element factors) against the
//! symmetric fast path.

use crate::util::outputs;
use rideopt::config::Train;
use rideopt::evaluate::{evaluate, Scenario, ScenarioSpec};
use rideopt::model::flex::BodyFlex;

fn uniform_from(seed: u64) -> impl FnMut() -> f64 {
    let mut state = seed;
    move || {
        state = state.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        (state >> 11) as f64 / (1u64 << 53) as f64
    }
}

#[test]
fn flexible_kernel_equals_general_7x7_path() {
    // SPEC §9 "Structure": the fast path (one 3×3 per frequency) must equal the general 7×7
    // path to round-off. Random f_b 5–25 Hz, ζ_b 0.005–0.2, L from 2 l_c + 1 to 2 l_c + 12 m.
    let mut u = uniform_from(9);
    for t in Train::all_builtin() {
        for _ in 0..2 {
            let body = BodyFlex {
                length_m: 2.0 * t.vehicle.l_c + 1.0 + 11.0 * u(),
                bending_hz: 5.0 * 5f64.powf(u()),
                damping_ratio: 0.005 * 40f64.powf(u()),
            };
            let v = t.vehicle.with_flex(Some(body.validated(t.vehicle.l_c).unwrap()));
            assert!(v.blocks_flex().is_some());
            let sc = Scenario::prepare(&v, &ScenarioSpec::default_at(t.service_speed)).unwrap();
            for k in 0..3 {
                let f = if k == 0 { [1.0; 4] } else { [0, 1, 2, 3].map(|_| 0.5 * 4f64.powf(u())) };
                let d = t.baseline().scaled(f);
                let (fast, general) = (evaluate(&d, &sc), sc.evaluate_general(&d));
                assert!(fast.ends.is_some() && general.ends.is_some());
                let (a, b) = (outputs(&fast), outputs(&general));
                assert_eq!(a.len(), b.len());
                for (i, (x, y)) in a.iter().zip(&b).enumerate() {
                    assert!((x / y - 1.0).abs() < 1e-9, "{} {body:?} {f:?} output {i}: {x} vs general {y}", t.key);
                }
            }
        }
    }
}

#[test]
fn asymmetric_flexible_vehicle_uses_the_general_path_and_stays_consistent() {
    // Breaking the symmetry slightly (element factors) moves the general 7×7 path's outputs
    // continuously from the symmetric fast path's (no jump between the two paths).
    let t = Train::builtin("thalys").unwrap();
    let body = BodyFlex { length_m: 25.5, bending_hz: 10.0, damping_ratio: 0.02 };
    let v = t.vehicle.with_flex(Some(body));
    let mut w = v.clone();
    w.factors.k2z = [1.0, 1.0 + 1e-7];
    assert!(w.blocks_flex().is_none() && w.mck7().is_some());
    let spec = ScenarioSpec::default_at(t.service_speed);
    let (sym, asym) = (Scenario::prepare(&v, &spec).unwrap(), Scenario::prepare(&w, &spec).unwrap());
    let (a, b) = (outputs(&evaluate(&t.baseline(), &sym)), outputs(&evaluate(&t.baseline(), &asym)));
    for (x, y) in a.iter().zip(&b) {
        assert!((x / y - 1.0).abs() < 1e-4, "{x} vs {y}");
    }
}
