//! Integration tests of the constrained optimisation (SPEC §6, issue 4): a problem with a
//! known constrained optimum and multiplier (dense scan plus bisection, and re-solving with a
//! perturbed limit), `--constrained --bounds 0.25,4` on every compiled-in train against an
//! independent constrained search written here (grid plus extreme-barrier pattern search), an
//! infeasible problem (least-violating design), several operating conditions, determinism
//! across thread counts, the low-bounce flag, and constraints that cannot be prepared (an
//! error, in the library and through the binary, never a silent fallback). The QP wrapper's hand-solved projections are
//! unit tests in `src/optimize/constrained/qp.rs`.

use rideopt::config::Train;
use rideopt::evaluate::{evaluate, Scenario, ScenarioSpec};
use rideopt::excitation::spectrum::WavelengthBand;
use rideopt::model::modal::modes;
use rideopt::model::Suspension;
use rideopt::optimize::constraints::{
    low_bounce_flag, optimize_constrained, parse_constraints, Constraint, ConstraintKind,
};
use rideopt::optimize::{Aggregate, DesignSpace, Objective, OptimizeOptions, OptimizeResult, Point, Problem, Var};

const ALL_VARS: [Var; 4] = [Var::K1z, Var::C1z, Var::K2z, Var::C2z];

/// A wz problem at the centre on the default scenario at `speeds` [m/s] (service speed when
/// empty), the scenario prepared for the box.
fn problem(key: &str, vars: &[Var], lo: f64, hi: f64, speeds: &[f64], constraints: Vec<Constraint>) -> Problem {
    let t = Train::builtin(key).unwrap();
    let space = DesignSpace::relative(t.baseline(), vars.to_vec(), lo, hi).unwrap();
    let (a, b) = space.box_factors();
    let speeds = if speeds.is_empty() { vec![t.service_speed] } else { speeds.to_vec() };
    let scenarios = speeds
        .iter()
        .map(|&v| {
            let mut spec = ScenarioSpec::default_at(v);
            spec.box_lo = a;
            spec.box_hi = b;
            Scenario::prepare(&t.vehicle, &spec).unwrap()
        })
        .collect();
    Problem::new(space, Objective::Wz, Point::Centre, scenarios, Aggregate::Max)
        .unwrap()
        .with_constraints(constraints)
        .unwrap()
}

/// The extended scenario of SPEC §6 built here independently: λ from λ_min to 300 m.
fn extended(sc: &Scenario) -> Scenario {
    let mut spec = sc.spec.clone();
    spec.band = WavelengthBand::new(spec.band.min_m, spec.band.max_m.max(300.0)).unwrap();
    Scenario::prepare(&sc.vehicle, &spec).unwrap()
}

fn quiet(_: usize, _: usize) {}

fn run(p: &Problem) -> OptimizeResult {
    optimize_constrained(p, &OptimizeOptions::default(), &quiet)
}

#[test]
fn known_optimum_one_variable_lands_on_the_stroke_limit_with_the_closed_form_multiplier() {
    // Thalys, k2z alone in 0.25–4× the baseline, minimise wz subject to rms secondary stroke
    // ≤ 3.0 mm (the baseline has 2.54 mm on the extended band; softer springs lower wz and raise
    // the stroke, so the limit binds). Reference, independent of the optimiser: a dense scan of
    // 2001 points in ln k2z shows wz increasing and the stroke decreasing along the box, so
    // the constrained optimum is the root of stroke(k2z) = L, found by bisection on the
    // scan's bracket; its multiplier is μ = −df*/dL (SPEC §6), by re-solving the reference
    // with L(1 ± 1e-3) (central difference).
    let limit = 0.003;
    let p = problem("thalys", &[Var::K2z], 0.25, 4.0, &[], vec![Constraint::at_most(ConstraintKind::SecStroke, limit)]);
    let ext = extended(&p.scenarios[0]);
    let stroke = |y: f64| evaluate(&p.space.design_unclipped(&[y]), &ext).max_secondary_stroke_rms();
    let wz = |y: f64| p.objective_value(&p.space.design_unclipped(&[y]));
    let (lo, hi) = p.space.log_bounds();
    let ys: Vec<f64> = (0..=2000).map(|k| lo[0] + (hi[0] - lo[0]) * k as f64 / 2000.0).collect();
    let (w, s): (Vec<f64>, Vec<f64>) = ys.iter().map(|&y| (wz(y), stroke(y))).unzip();
    assert!(w.windows(2).all(|v| v[1] > v[0]), "wz is not increasing in k2z over the box");
    assert!(s.windows(2).all(|v| v[1] < v[0]), "the stroke is not decreasing in k2z");
    let reference = |l: f64| -> f64 {
        let k = s.iter().position(|&v| v <= l).expect("feasible somewhere");
        assert!(k > 0, "limit not binding");
        let (mut a, mut b) = (ys[k - 1], ys[k]);
        for _ in 0..100 {
            let m = 0.5 * (a + b);
            if stroke(m) <= l {
                b = m;
            } else {
                a = m;
            }
        }
        b
    };
    let y_star = reference(limit);
    let dl = 1e-3 * limit;
    let mu_ref = -(wz(reference(limit + dl)) - wz(reference(limit - dl))) / (2.0 * dl);

    let r = run(&p);
    let c = r.constrained.as_ref().unwrap();
    assert!(c.feasible);
    let row = &c.constraints[0];
    assert_eq!(row.name, "secondary_stroke_rms<=0.003");
    assert!((r.optimum.k2z / y_star.exp() - 1.0).abs() < 1e-3, "k2z {} vs reference {}", r.optimum.k2z, y_star.exp());
    assert!(
        row.optimum <= limit && (row.optimum / limit - 1.0).abs() < 1e-3,
        "stroke {} vs limit {limit}",
        row.optimum
    );
    assert!(row.active);
    assert!((r.optimum_objective / wz(y_star) - 1.0).abs() < 1e-3);
    let mu = row.multiplier.expect("active constraint has a multiplier");
    eprintln!(
        "k2z {} (reference {}), stroke {}, multiplier {mu} (closed form {mu_ref})",
        r.optimum.k2z,
        y_star.exp(),
        row.optimum
    );
    assert!((mu / mu_ref - 1.0).abs() < 0.01, "multiplier {mu} vs closed form {mu_ref}");
    assert!(r.active_bounds.is_empty());
}

/// An independent constrained search for the tests: a 9⁴ grid over the log box ranks the
/// points by a quadratic penalty f + W Σ max(0, h_i)² (h: violation relative to the limit);
/// from the five best, a pattern search (coordinate and diagonal directions, step halving to
/// 1e-6 of the box) minimises the penalised function for W = 1e2, 1e4, 1e6, 1e8 in turn.
/// Returns the objective at the best final point and its largest relative violation (a
/// quadratic penalty ends slightly outside, so its objective can only be optimistic).
fn independent_optimum(p: &Problem) -> (f64, f64) {
    let ext: Vec<Scenario> = p.scenarios.iter().map(extended).collect();
    let base = p.space.baseline;
    let worst = |s: &Suspension, f: fn(&rideopt::evaluate::Evaluation) -> f64| {
        ext.iter().map(|sc| f(&evaluate(s, sc))).fold(f64::NEG_INFINITY, f64::max)
    };
    let limits = [
        worst(&base, |e| e.max_secondary_stroke_rms()),
        worst(&base, |e| e.max_primary_stroke_rms()),
        worst(&base, |e| e.max_wheel_load_ratio()),
    ];
    let vehicle = &p.scenarios[0].vehicle;
    let eval = |y: &[f64]| -> (f64, f64) {
        let s = p.space.design(y);
        let v = [
            worst(&s, |e| e.max_secondary_stroke_rms()) / limits[0] - 1.0,
            worst(&s, |e| e.max_primary_stroke_rms()) / limits[1] - 1.0,
            worst(&s, |e| e.max_wheel_load_ratio()) / limits[2] - 1.0,
            1.0 - modes(&vehicle.with_suspension(s)).body_bounce_hz() / 0.5,
        ];
        (p.objective_value(&s), v.iter().map(|x| x.max(0.0)).fold(0.0, f64::max))
    };
    let penalised = |y: &[f64], w: f64| {
        let (f, v) = eval(y);
        f + w * v * v
    };
    let (lo, hi) = p.space.log_bounds();
    let n = lo.len();
    let k = 9usize;
    let mut grid: Vec<(f64, Vec<f64>)> = (0..k.pow(n as u32))
        .map(|idx| {
            let y: Vec<f64> = (0..n)
                .map(|j| lo[j] + (hi[j] - lo[j]) * ((idx / k.pow(j as u32)) % k) as f64 / (k - 1) as f64)
                .collect();
            (penalised(&y, 1e2), y)
        })
        .collect();
    grid.sort_by(|a, b| a.0.total_cmp(&b.0));
    let mut dirs: Vec<Vec<f64>> = Vec::new();
    for j in 0..n {
        for sgn in [1.0, -1.0] {
            let mut d = vec![0.0; n];
            d[j] = sgn;
            dirs.push(d);
        }
    }
    for mask in 0..(1usize << n) {
        dirs.push((0..n).map(|j| if mask & (1 << j) != 0 { 1.0 } else { -1.0 }).collect());
    }
    let mut best = (f64::INFINITY, f64::INFINITY, f64::INFINITY);
    for (_, y0) in grid.iter().take(5) {
        let mut y = y0.clone();
        for w in [1e2, 1e4, 1e6, 1e8] {
            let mut c = penalised(&y, w);
            let mut step = 0.05;
            while step > 1e-6 {
                let mut improved = false;
                for d in &dirs {
                    let t: Vec<f64> =
                        (0..n).map(|j| (y[j] + step * d[j] * (hi[j] - lo[j])).clamp(lo[j], hi[j])).collect();
                    let ct = penalised(&t, w);
                    if ct < c {
                        c = ct;
                        y = t;
                        improved = true;
                        break;
                    }
                }
                if !improved {
                    step *= 0.5;
                }
            }
        }
        let c = penalised(&y, 1e8);
        if c < best.0 {
            let (f, v) = eval(&y);
            best = (c, f, v);
        }
    }
    (best.1, best.2)
}

#[test]
fn default_set_on_every_train_is_feasible_and_matches_an_independent_search() {
    for t in Train::all_builtin() {
        let p = problem(&t.key, &ALL_VARS, 0.25, 4.0, &[], parse_constraints(&[], true).unwrap());
        let r = run(&p);
        let c = r.constrained.as_ref().unwrap();
        assert!(c.feasible, "{}", t.key);
        assert_eq!(c.constraints.len(), 4);
        // Every constraint holds at the reported optimum, checked here on an independently
        // prepared extended scenario (limits: the baseline train's values, 0.5 Hz).
        let ext = extended(&p.scenarios[0]);
        let (eo, eb) = (evaluate(&r.optimum, &ext), evaluate(&r.baseline, &ext));
        assert!(eo.max_secondary_stroke_rms() <= eb.max_secondary_stroke_rms(), "{}", t.key);
        assert!(eo.max_primary_stroke_rms() <= eb.max_primary_stroke_rms(), "{}", t.key);
        assert!(eo.max_wheel_load_ratio() <= eb.max_wheel_load_ratio(), "{}", t.key);
        assert!(modes(&t.vehicle.with_suspension(r.optimum)).body_bounce_hz() >= 0.5, "{}", t.key);
        for row in &c.constraints {
            assert!(row.margin >= 0.0, "{}: {row:?}", t.key);
            assert_eq!(row.multiplier.is_some(), row.active, "{}: {row:?}", t.key);
            if let Some(m) = row.multiplier {
                assert!(m >= 0.0 && m.is_finite());
            }
        }
        assert!(r.optimum_objective < r.baseline_objective, "{}", t.key);
        let (reference, violation) = independent_optimum(&p);
        assert!(violation < 1e-4, "{}: the independent search ended {violation} outside", t.key);
        let active: Vec<String> = c
            .constraints
            .iter()
            .filter(|r| r.active)
            .map(|r| format!("{} mu={:.4}", r.name, r.multiplier.unwrap_or(f64::NAN)))
            .collect();
        eprintln!(
            "{}: wz {:.5} -> {:.5} (independent {:.5}, violation {:.1e}), x/x0 {:?}, active {:?}, bounds {:?}, qp {} fallbacks {} infeasible {}, flag {:?}",
            t.key,
            r.baseline_objective,
            r.optimum_objective,
            reference,
            violation,
            r.optimum.to_array().iter().zip(r.baseline.to_array()).map(|(a, b)| (a / b * 1e4).round() / 1e4).collect::<Vec<_>>(),
            active,
            r.active_bounds,
            c.qp_steps,
            c.qp_fallbacks,
            c.infeasible_candidates,
            c.low_bounce_flag
        );
        assert!(
            r.optimum_objective <= reference * 1.005,
            "{}: optimum {} more than 0.5 % above the independent search {}",
            t.key,
            r.optimum_objective,
            reference
        );
    }
}

#[test]
fn infeasible_limits_give_the_least_violating_design() {
    // No design has a 0.1 mm rms secondary stroke (the baseline has 2.5 mm and the softest
    // and stiffest corners of 0.25–4× stay above 0.5 mm, see the scan above): the result is
    // the least-violating design, feasible false, with the stroke named as conflicting.
    let p = problem("thalys", &ALL_VARS, 0.25, 4.0, &[], vec![Constraint::at_most(ConstraintKind::SecStroke, 1e-4)]);
    let r = run(&p);
    let c = r.constrained.as_ref().unwrap();
    assert!(!c.feasible);
    assert!(c.conflicting.iter().any(|s| s == "secondary_stroke_rms<=0.0001"), "{:?}", c.conflicting);
    assert!(c.constraints[0].margin < 0.0);
    assert!(c.constraints[0].multiplier.is_none());
    // The least-violating design has a smaller stroke than the baseline.
    assert!(c.constraints[0].optimum < c.constraints[0].baseline);
    assert!(r.optimum_objective.is_finite());
}

#[test]
fn a_constraint_holds_at_every_operating_condition() {
    // Two speeds: the reported value is the worst (largest) stroke over both extended scenarios,
    // and it meets the relative limit, which is the worst baseline value.
    let speeds = [200.0 / 3.6, 300.0 / 3.6];
    let cs = parse_constraints(&["sec-stroke<=baseline".to_string()], false).unwrap();
    let p = problem("thalys", &[Var::K2z, Var::C2z], 0.25, 4.0, &speeds, cs);
    let r = run(&p);
    let c = r.constrained.as_ref().unwrap();
    let ext: Vec<Scenario> = p.scenarios.iter().map(extended).collect();
    let worst = |s: &Suspension| ext.iter().map(|sc| evaluate(s, sc).max_secondary_stroke_rms()).fold(0.0, f64::max);
    let row = &c.constraints[0];
    assert!((row.limit / worst(&r.baseline) - 1.0).abs() < 1e-12);
    assert!((row.optimum / worst(&r.optimum) - 1.0).abs() < 1e-12);
    assert!(row.optimum <= row.limit);
    assert_eq!(r.per_condition.len(), 2);
}

#[test]
fn a_box_whose_only_feasible_design_is_the_baseline_is_feasible_with_the_baseline_as_optimum() {
    // CRH2 at 350 km/h, c1z and c2z in 0.5-2x, `--constrained`: every stroke and wheel-load
    // limit is "no worse than the baseline" and the baseline bounces at 0.5216 Hz >= 0.5, so
    // the baseline is feasible by SPEC §6; at it no direction improves all three relative
    // constraints to first order (secondary and primary strokes pull c1z opposite ways), so
    // it is the only feasible design near it. The search evaluates it rebuilt from its
    // logarithms, which missed the limits by about 1e-17: the run was reported "no feasible
    // design" with all three as conflicting.
    let p = problem("crh2", &[Var::C1z, Var::C2z], 0.5, 2.0, &[350.0 / 3.6], parse_constraints(&[], true).unwrap());
    let r = run(&p);
    let c = r.constrained.as_ref().unwrap();
    assert!(c.feasible, "conflicting {:?}", c.conflicting);
    assert!(c.conflicting.is_empty());
    assert!(c.only_baseline_feasible && !c.least_violating);
    // The baseline itself, not its value rebuilt from logarithms (c1z 19600.000000000295).
    assert_eq!(r.optimum, Train::builtin("crh2").unwrap().baseline());
    assert_eq!(r.improvement_pct, 0.0);
    for row in &c.constraints {
        assert!(row.margin >= 0.0, "{} margin {}", row.name, row.margin);
    }
}

#[test]
fn results_do_not_depend_on_the_thread_count() {
    let p = problem("crh2", &ALL_VARS, 0.5, 2.0, &[], parse_constraints(&[], true).unwrap());
    let one = rayon::ThreadPoolBuilder::new().num_threads(1).build().unwrap().install(|| run(&p));
    let two = rayon::ThreadPoolBuilder::new().num_threads(2).build().unwrap().install(|| run(&p));
    assert_eq!(one.optimum, two.optimum);
    assert_eq!(one.constrained, two.constrained);
    assert_eq!(one.evaluations, two.evaluations);
}

#[test]
fn low_bounce_is_flagged_below_the_excited_band() {
    // v/λ_max = 83.33/150 = 0.556 Hz at 300 km/h. Thalys as built bounces at 1.68 Hz (SPEC §7).
    // Estimate with the body on the series stiffness of one secondary (k2) and two primary
    // (2 k1) elements per bogie, f ∝ √k_series: 2.45e6 ‖ 4.18e6 = 1.545e6 N/m; with k2/4 it is
    // 0.52e6 (f ≈ 0.98 Hz, not flagged), with k2/16 0.148e6 (f ≈ 0.52 Hz < 0.556, flagged).
    let p = problem("thalys", &ALL_VARS, 0.25, 4.0, &[], parse_constraints(&[], true).unwrap());
    let b = p.space.baseline;
    assert!(low_bounce_flag(&p, &b).is_none());
    assert!(low_bounce_flag(&p, &b.scaled([1.0, 1.0, 0.25, 1.0])).is_none());
    let flag = low_bounce_flag(&p, &b.scaled([1.0, 1.0, 1.0 / 16.0, 1.0])).expect("flagged");
    assert!(flag.contains("below"), "{flag}");
}

// ---------------------------------------------------------------------------------------------
// Through the binary
// ---------------------------------------------------------------------------------------------

/// Runs `optimize ARGS --json --quiet --out o` in a new folder; checks exit 0 and that stdout
/// and `summary.json` agree; returns the summary.
fn optimize_cli(args: &[&str]) -> serde_json::Value {
    let d = crate::util::tempdir();
    let mut a = vec!["optimize"];
    a.extend_from_slice(args);
    a.extend(["--json", "--quiet", "--out", "o"]);
    let o = crate::util::run(&a, d.path());
    assert_eq!(o.status.code(), Some(0), "{a:?}: {}", crate::util::stderr(&o));
    let file = crate::util::read_json(&d.path().join("o").join("summary.json"));
    let stdout: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(crate::util::without_wall_time(stdout), crate::util::without_wall_time(file.clone()));
    file
}

#[test]
fn the_baseline_as_only_feasible_design_is_reported_in_finite_numbers() {
    // The CRH2 case above through the binary: the starts that found no feasible point have no
    // convergence rows (they were `inf`) and no best objective, and the spread is over the
    // start that found one (it was inf).
    let d = crate::util::tempdir();
    let args =
        ["optimize", "--train", "crh2", "--speed-kmh", "350", "--vars", "c1z,c2z", "--constrained", "--out", "o"];
    let o = crate::util::run(&args, d.path());
    assert_eq!(o.status.code(), Some(0), "{}", crate::util::stderr(&o));
    let dir = d.path().join("o");
    let v = crate::util::read_json(&dir.join("summary.json"));
    assert_eq!(v["feasible"], true);
    assert_eq!(v["constrained"]["only_baseline_feasible"], true);
    assert_eq!(v["starts_spread"].as_f64(), Some(0.0));
    assert_eq!(v["improvement_pct"].as_f64(), Some(0.0));
    let csv = String::from_utf8(crate::util::read(&dir.join("convergence.csv"))).unwrap();
    assert!(csv.lines().skip(1).all(|l| l.starts_with("0,") && !l.contains("inf")), "{csv}");
    let md = String::from_utf8(crate::util::read(&dir.join("summary.md"))).unwrap();
    assert!(md.contains("none found a feasible point; the baseline itself meets every constraint"), "{md}");
    assert!(!md.contains(" inf") && !md.contains("-0.000e0"), "{md}");
}

#[test]
fn a_run_with_no_feasible_design_reports_its_least_violating_searches_in_finite_numbers() {
    // Thalys: no design in 0.5-2x has both a 2 mm rms secondary stroke and a 0.12 3-sigma
    // wheel-load ratio. Each start's outcome is its least-violating search (SPEC §6): the
    // starts' costs, spread and convergence used to be +inf (null in JSON, "inf" rows in
    // convergence.csv, an empty convergence.svg, "spread … inf" in summary.md).
    let d = crate::util::tempdir();
    let args = [
        "optimize",
        "--train",
        "thalys",
        "--constrain",
        "secondary_stroke_rms<=0.002",
        "--constrain",
        "wheel_load_ratio_3sigma<=0.12",
        "--quiet",
        "--out",
        "o",
    ];
    let o = crate::util::run(&args, d.path());
    assert_eq!(o.status.code(), Some(0), "{}", crate::util::stderr(&o));
    let dir = d.path().join("o");
    let v = crate::util::read_json(&dir.join("summary.json"));
    assert_eq!(v["feasible"], false);
    assert_eq!(v["start_cost"], "violation");
    assert!(v["starts_spread"].as_f64().is_some_and(f64::is_finite), "{}", v["starts_spread"]);
    let best = v["best_start"].as_u64().unwrap() as usize;
    let starts = v["starts"].as_array().unwrap();
    let violation = |s: &serde_json::Value| s["violation"].as_f64().expect("a violation measure");
    for s in starts {
        assert!(s["best_objective"].as_f64().is_some_and(f64::is_finite), "{s}");
        assert!(violation(s) > 0.0 && violation(s) >= violation(&starts[best]), "{s}");
    }
    assert_eq!(starts[best]["best_objective"], v["optimum"]["objective"]);
    let csv = String::from_utf8(crate::util::read(&dir.join("convergence.csv"))).unwrap();
    let mut lines = csv.lines();
    assert_eq!(lines.next(), Some("start,evaluation,violation_best"));
    let mut last = (usize::MAX, f64::INFINITY);
    for line in lines {
        let f: Vec<&str> = line.split(',').collect();
        let (start, c): (usize, f64) = (f[0].parse().unwrap(), f[2].parse().unwrap());
        assert!(c.is_finite() && c > 0.0, "{line}");
        if start == last.0 {
            assert!(c <= last.1, "the best so far rose: {line}");
        }
        last = (start, c);
    }
    let md = String::from_utf8(crate::util::read(&dir.join("summary.md"))).unwrap();
    assert!(md.contains("none found a feasible design"), "{md}");
    assert!(!md.contains(" inf") && !md.contains("NaN"), "{md}");
}

/// Every constraint of a summary is satisfied by its own reported values: `optimum` on the
/// right side of `limit` (the operator in its name), `margin` the distance to it; and the
/// result says feasible. Returns the constraint names.
fn check_constraints_hold(v: &serde_json::Value) -> Vec<String> {
    assert_eq!(v["feasible"], true, "{}", v["constrained"]);
    assert_eq!(v["constrained"]["feasible"], true);
    let cs = v["constraints"].as_array().expect("a constraints array");
    assert_eq!(&v["constrained"]["constraints"], &v["constraints"]);
    let mut names = Vec::new();
    for c in cs {
        let name = c["name"].as_str().unwrap().to_string();
        let (opt, limit, margin) =
            (c["optimum"].as_f64().unwrap(), c["limit"].as_f64().unwrap(), c["margin"].as_f64().unwrap());
        let slack = if name.contains("<=") {
            limit - opt
        } else {
            assert!(name.contains(">="), "{name}");
            opt - limit
        };
        assert!(slack >= 0.0, "{name}: optimum {opt} violates limit {limit}");
        assert!((margin - slack).abs() <= 1e-12 * limit.abs().max(1.0), "{name}: margin {margin} vs {slack}");
        if name.starts_with("body_bounce_hz") {
            // The same quantity reported for the optimum itself.
            assert_eq!(c["optimum"], v["optimum"]["body_bounce_hz"], "{name}");
        }
        names.push(name);
    }
    names
}

#[test]
fn cli_constrained_default_set_holds_at_the_optimum() {
    // SPEC §6: `--constrained` = strokes and wheel load ≤ baseline, bounce-hz ≥ 0.5.
    let v = optimize_cli(&["--train", "thalys", "--constrained"]);
    let names = check_constraints_hold(&v);
    assert_eq!(
        names,
        [
            "secondary_stroke_rms<=baseline",
            "primary_stroke_rms<=baseline",
            "wheel_load_ratio_3sigma<=baseline",
            "body_bounce_hz>=0.5"
        ]
    );
    for c in v["constraints"].as_array().unwrap() {
        if c["name"].as_str().unwrap().ends_with("<=baseline") {
            assert_eq!(c["limit"], c["baseline"], "{c}");
        }
    }
}

#[test]
fn cli_constrain_expressions_hold_at_the_optimum_and_bad_ones_are_named() {
    // The names before issue 12 still parse; reports write the new ones.
    let v =
        optimize_cli(&["--train", "ice3", "--constrain", "sec-stroke<=0.004", "--constrain", "body_bounce_hz>=0.8"]);
    assert_eq!(check_constraints_hold(&v), ["secondary_stroke_rms<=0.004", "body_bounce_hz>=0.8"]);
    assert_eq!(v["constraints"][0]["limit"].as_f64(), Some(0.004));
    assert_eq!(v["constraints"][1]["limit"].as_f64(), Some(0.8));
    for (expr, needle) in [
        ("sec-strok<=1", "'sec-strok'"),
        ("sec-stroke<0.004", "'sec-stroke<0.004'"),
        ("sec-stroke<=abc", "'sec-stroke<=abc'"),
        ("bounce-hz>=", "'bounce-hz>='"),
    ] {
        let d = crate::util::tempdir();
        let o = crate::util::run(
            &["optimize", "--train", "thalys", "--constrain", expr, "--out", "o", "--quiet"],
            d.path(),
        );
        let err = crate::util::stderr(&o);
        assert_eq!(o.status.code(), Some(2), "{expr}: {err}");
        assert!(err.starts_with("error:") && err.contains(needle), "{expr}: {err}");
        assert!(!d.path().join("o").exists(), "{expr} created a results folder");
    }
}

/// A tabulated track (SPEC §2.2 CSV) from 0.005 to 1.1 cycle/m: it covers the default
/// wavelengths 1–150 m but not the extended band of SPEC §6 (λ up to 300 m = 0.0033 cycle/m).
const SHORT_TRACK: &str = "# omega_unit = cycle/m\n# sided = one\n0.005, 1e-6\n1.1, 1e-9\n";

#[test]
fn constraints_that_cannot_be_prepared_are_an_error() {
    use rideopt::excitation::spectrum::TrackSpectrum;
    let t = Train::builtin("crh2").unwrap();
    let space = DesignSpace::relative(t.baseline(), ALL_VARS.to_vec(), 0.5, 2.0).unwrap();
    let mut spec = ScenarioSpec::default_at(t.service_speed);
    spec.spectrum = TrackSpectrum::from_csv_str(SHORT_TRACK, "short.csv").unwrap();
    let sc = Scenario::prepare(&t.vehicle, &spec).unwrap();
    let p = Problem::new(space, Objective::Wz, Point::Centre, vec![sc], Aggregate::Max).unwrap();
    // A stroke constraint needs the extended band the track does not cover: an error.
    let stroke = p.clone().with_constraints(parse_constraints(&["sec-stroke<=0.004".into()], false).unwrap());
    assert!(stroke.is_err(), "{stroke:?}");
    // The body-bounce constraint needs no response: it is prepared.
    let bounce = p.clone().with_constraints(parse_constraints(&["bounce-hz>=0.5".into()], false).unwrap()).unwrap();
    assert_eq!(bounce.constraints().len(), 1);
    // No constraints: unconstrained.
    assert!(p.with_constraints(Vec::new()).unwrap().prepared_constraints().is_none());
}

#[test]
fn the_binary_refuses_constraints_that_cannot_be_prepared_before_any_results_folder() {
    let d = tempfile::tempdir().unwrap();
    std::fs::write(d.path().join("short.csv"), SHORT_TRACK).unwrap();
    let cases: [(&[&str], &str); 2] = [
        (&["--train", "crh2", "--track", "short.csv", "--constrained", "--out", "o"], "constraints of train crh2"),
        (
            &[
                "table",
                "--trains",
                "crh2",
                "--speeds-kmh",
                "300",
                "--tracks",
                "short.csv",
                "--constrained",
                "--out",
                "o",
            ],
            "--constrained/--constrain",
        ),
    ];
    for (args, want) in cases {
        let o = std::process::Command::new(env!("CARGO_BIN_EXE_rideopt"))
            .current_dir(d.path())
            .args(args)
            .arg("--quiet")
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {err}");
        assert!(err.starts_with("error: ") && err.contains(want) && err.contains("300 m"), "{args:?}: {err}");
        assert!(!d.path().join("o").exists(), "{args:?} left a results folder");
    }
}

#[test]
fn the_default_set_check_behind_the_bound_hint_agrees_with_the_constrained_run() {
    // The hint of an unconstrained optimum on the box says which constraints of the default
    // `--constrained` set (SPEC §6) it breaks. Checked here against the set evaluated
    // independently (this file's extended band, the train's baseline) and against what the
    // constrained run then does: nothing broken → the same optimum; something broken → a
    // worse objective. On the default box (0.5x-2x) the Thalys optimum has less travel and
    // lower wheel loads than the baseline; the ICE 3 and CRH2 optima do not.
    use rideopt::optimize::constraints::default_set_broken;
    for key in ["thalys", "ice3", "crh2", "manchester"] {
        let free = problem(key, &ALL_VARS, 0.5, 2.0, &[], Vec::new());
        let r = rideopt::optimize::optimize(&free, &OptimizeOptions::default(), &quiet);
        let broken = default_set_broken(&free.scenarios, &r.baseline, &r.optimum).unwrap();
        let ext = extended(&free.scenarios[0]);
        let (eb, eo) = (evaluate(&r.baseline, &ext), evaluate(&r.optimum, &ext));
        let t = Train::builtin(key).unwrap();
        let mut expected = Vec::new();
        if eo.max_secondary_stroke_rms() > eb.max_secondary_stroke_rms() * (1.0 + 1e-3) {
            expected.push("secondary_stroke_rms<=baseline");
        }
        if eo.max_primary_stroke_rms() > eb.max_primary_stroke_rms() * (1.0 + 1e-3) {
            expected.push("primary_stroke_rms<=baseline");
        }
        if eo.max_wheel_load_ratio() > eb.max_wheel_load_ratio() * (1.0 + 1e-3) {
            expected.push("wheel_load_ratio_3sigma<=baseline");
        }
        if modes(&t.vehicle.with_suspension(r.optimum)).body_bounce_hz() < 0.5 * (1.0 - 1e-3) {
            expected.push("body_bounce_hz>=0.5");
        }
        assert_eq!(broken, expected, "{key}");
        let constrained = run(&problem(key, &ALL_VARS, 0.5, 2.0, &[], parse_constraints(&[], true).unwrap()));
        if broken.is_empty() {
            let rel = (constrained.optimum_objective - r.optimum_objective).abs() / r.optimum_objective;
            assert!(rel < 1e-6, "{key}: {} against {}", constrained.optimum_objective, r.optimum_objective);
        } else {
            assert!(constrained.optimum_objective > r.optimum_objective * (1.0 + 1e-4), "{key}");
        }
        if key == "thalys" {
            assert!(broken.is_empty(), "{broken:?}");
        }
        if key == "ice3" || key == "crh2" {
            assert!(broken.contains(&"secondary_stroke_rms<=baseline".to_string()), "{key}: {broken:?}");
        }
    }
}
