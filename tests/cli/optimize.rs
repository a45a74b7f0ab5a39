//! Acceptance tests of the optimisation (issue 3), at library level and through the binary.
//!
//! The project has no independent optimiser to compare with (SPEC §7 says the optima are
//! checked by an implementation the project does not have). What these tests use instead, each
//! independent of the code under test except for the one evaluation path `evaluate`:
//! * dense grid searches over the same box (the true bounded optimum up to the grid spacing);
//! * for the seed trains, a coarse 4-D grid refined by a compass (coordinate pattern) search
//!   written here, a different algorithm from Nelder–Mead;
//! * the first-order optimality (KKT) conditions of a box-constrained minimum: ∂f/∂x ≥ 0 at an
//!   active lower bound, ≤ 0 at an active upper bound, ≈ 0 inside, checked with central
//!   differences computed here.

use crate::util::{bin, ok, read_json, run, tempdir, without_wall_time};
use rideopt::config::Train;
use rideopt::evaluate::{evaluate, Scenario, ScenarioSpec};
use rideopt::model::Suspension;
use rideopt::optimize::*;

fn problem(key: &str, vars: Vec<Var>, lo: f64, hi: f64) -> Problem {
    let t = Train::builtin(key).unwrap();
    let space = DesignSpace::relative(t.baseline(), vars, lo, hi).unwrap();
    let (blo, bhi) = space.box_factors();
    let spec = ScenarioSpec { box_lo: blo, box_hi: bhi, ..ScenarioSpec::default_at(t.service_speed) };
    let sc = Scenario::prepare(&t.vehicle, &spec).unwrap();
    Problem::new(space, Objective::Wz, Point::Centre, vec![sc], Aggregate::Max).unwrap()
}

/// Wz at the body centre straight from `evaluate` (not through `Problem`).
fn wz(p: &Problem, s: &Suspension) -> f64 {
    evaluate(s, &p.scenarios[0]).points[0].wz
}

/// Minimum of Wz over an `n`-point-per-axis grid, uniform in log space, over the box of `p`.
fn grid_min(p: &Problem, n: usize) -> (f64, Vec<f64>) {
    let (llo, lhi) = p.space.log_bounds();
    let d = p.space.dim();
    let mut best = (f64::INFINITY, vec![]);
    let mut idx = vec![0usize; d];
    loop {
        let y: Vec<f64> = (0..d).map(|i| llo[i] + (lhi[i] - llo[i]) * idx[i] as f64 / (n - 1) as f64).collect();
        let f = wz(p, &p.space.design(&y));
        if f < best.0 {
            best = (f, y);
        }
        let mut k = 0;
        loop {
            if k == d {
                return best;
            }
            idx[k] += 1;
            if idx[k] < n {
                break;
            }
            idx[k] = 0;
            k += 1;
        }
    }
}

/// Compass search from `y` inside the box of `p`, steps halved down to 1e-7 in log space.
fn compass(p: &Problem, mut y: Vec<f64>, mut step: f64) -> f64 {
    let (llo, lhi) = p.space.log_bounds();
    let mut f = wz(p, &p.space.design(&y));
    while step > 1e-7 {
        let mut moved = false;
        for i in 0..y.len() {
            for dir in [1.0, -1.0] {
                let mut t = y.clone();
                t[i] = (t[i] + dir * step).clamp(llo[i], lhi[i]);
                let ft = wz(p, &p.space.design(&t));
                if ft < f {
                    f = ft;
                    y = t;
                    moved = true;
                }
            }
        }
        if !moved {
            step /= 2.0;
        }
    }
    f
}

fn inside_box(p: &Problem, s: &Suspension) -> bool {
    let a = s.to_array();
    p.space.vars.iter().enumerate().all(|(i, v)| a[v.index()] >= p.space.lo[i] && a[v.index()] <= p.space.hi[i])
}

#[test]
fn grid_search_over_c1z_c2z_agrees_with_the_optimiser() {
    // ICE 3, (c1z, c2z) in 0.5x-2x: the optimum is interior in both. A 161 x 161 log grid
    // over the same box bounds the true minimum from above; the optimiser must be at least as
    // good (up to round-off) and within 0.1 % of it (issue 3 acceptance).
    let p = problem("ice3", vec![Var::C1z, Var::C2z], 0.5, 2.0);
    let r = optimize(&p, &OptimizeOptions::default(), &|_, _| {});
    let (g, _) = grid_min(&p, 161);
    let opt = wz(&p, &r.optimum);
    eprintln!("ice3 (c1z, c2z): optimiser {opt:.10}, 161^2 grid {g:.10}");
    assert!(opt <= g * (1.0 + 1e-12), "optimiser {opt} worse than the grid {g}");
    assert!((g - opt) / g <= 1e-3, "grid {g} vs optimiser {opt}");
    assert!((opt - r.optimum_objective).abs() <= 1e-12 * opt);
    assert!(inside_box(&p, &r.optimum));
    assert!(r.active_bounds.is_empty(), "{:?}", r.active_bounds);
    assert!(r.starts.iter().all(|s| s.converged));
}

#[test]
fn optimum_on_a_bound_is_inside_the_box_and_reported_active() {
    // Thalys, (k2z, c2z) in 0.5x-2x. SPEC §6: soft springs always look good when travel is
    // free, so k2z goes to its lower bound. The grid confirms the bounded minimum; the optimum
    // lies inside the box (exactly, in SI) and k2z:lower is reported active.
    let p = problem("thalys", vec![Var::K2z, Var::C2z], 0.5, 2.0);
    let r = optimize(&p, &OptimizeOptions::default(), &|_, _| {});
    let (g, gy) = grid_min(&p, 161);
    let (llo, _) = p.space.log_bounds();
    assert!((gy[0] - llo[0]).abs() < 1e-12, "the grid minimum is on the k2z lower bound");
    let opt = wz(&p, &r.optimum);
    eprintln!("thalys (k2z, c2z): optimiser {opt:.10}, 161^2 grid {g:.10}");
    assert!(opt <= g * (1.0 + 1e-12) && (g - opt) / g <= 1e-3, "grid {g} vs optimiser {opt}");
    assert!(inside_box(&p, &r.optimum), "{:?}", r.optimum);
    assert_eq!(r.active_bounds, vec!["k2z:lower".to_string()]);
    assert!((r.optimum.k2z.ln() - llo[0]).abs() <= 1e-6);
}

#[test]
fn box_that_excludes_the_baseline_clips_it_and_says_so() {
    // Box 1.2x-2x: the baseline lies outside; start 0 is the baseline clipped onto the lower
    // face (exactly 1.2x), and every returned point is inside.
    let p = problem("crh2", vec![Var::C1z, Var::C2z], 1.2, 2.0);
    let opts = OptimizeOptions { starts: 3, ..OptimizeOptions::default() };
    let (starts, clipped) = start_points(&p.space, &opts);
    assert!(clipped);
    let s0 = p.space.design(&starts[0]);
    assert!((s0.c1z / p.space.baseline.c1z - 1.2).abs() < 1e-12);
    let r = optimize(&p, &opts, &|_, _| {});
    assert!(r.baseline_clipped && inside_box(&p, &r.optimum));
    for s in &r.starts {
        assert!(inside_box(&p, &p.space.design(&s.best_y)));
    }
}

#[test]
fn seed_trains_match_an_independent_grid_and_compass_search() {
    // (The three seed trains of SPEC §1.1 and the Manchester coach, which has two local minima
    // in this box: k1z at its lower or its upper bound.)
    // Issue 3: with default settings the optimum is at most 0.5 % above an independent
    // optimiser on the same problem. The independent one here: an 11^4 log grid over the box,
    // then a compass search from its best point (a different algorithm, written in this test).
    for key in ["thalys", "ice3", "crh2", "manchester"] {
        let p = problem(key, Var::ALL.to_vec(), 0.5, 2.0);
        let r = optimize(&p, &OptimizeOptions::default(), &|_, _| {});
        let (_, gy) = grid_min(&p, 11);
        let step = (p.space.log_widths()[0]) / 10.0 / 2.0;
        let independent = compass(&p, gy, step);
        let opt = wz(&p, &r.optimum);
        eprintln!("{key}: optimiser {opt:.10}, grid + compass {independent:.10}, baseline {:.6}", r.baseline_objective);
        assert!(opt <= independent * 1.005, "{key}: optimiser {opt}, independent {independent}");
        assert!(inside_box(&p, &r.optimum));
        assert!(r.improvement_pct > 0.0, "{key}: the optimum cannot be worse than the baseline start");
    }
}

#[test]
fn optimum_satisfies_the_box_kkt_conditions() {
    // First-order optimality of a box-constrained minimum (closed form): with central
    // differences (step 1e-4 in ln x, computed here from `evaluate`), ∂f/∂ln x ≥ 0 at an active
    // lower bound, ≤ 0 at an active upper bound and ≈ 0 (|∂ln f/∂ln x| < 1e-4) inside.
    for t in Train::all_builtin() {
        let p = problem(&t.key, Var::ALL.to_vec(), 0.5, 2.0);
        let r = optimize(&p, &OptimizeOptions::default(), &|_, _| {});
        let y = p.space.to_log(&r.optimum);
        let (llo, lhi) = p.space.log_bounds();
        for (i, v) in p.space.vars.iter().enumerate() {
            let h = 1e-4;
            let (mut a, mut b) = (y.clone(), y.clone());
            a[i] += h;
            b[i] -= h;
            let d =
                (wz(&p, &p.space.design_unclipped(&a)).ln() - wz(&p, &p.space.design_unclipped(&b)).ln()) / (2.0 * h);
            let at_lo = (y[i] - llo[i]).abs() <= 1e-6;
            let at_hi = (lhi[i] - y[i]).abs() <= 1e-6;
            let what = format!("{} {}: d ln f/d ln x = {d}, active {:?}", t.key, v.name(), r.active_bounds);
            if at_lo {
                assert!(d >= -1e-6, "{what}");
                assert!(r.active_bounds.contains(&format!("{}:lower", v.name())), "{what}");
            } else if at_hi {
                assert!(d <= 1e-6, "{what}");
                assert!(r.active_bounds.contains(&format!("{}:upper", v.name())), "{what}");
            } else {
                assert!(d.abs() < 1e-4, "{what}");
            }
            // The reported sensitivity against a different formula: the five-point stencil
            // (−g(2k) + 8 g(k) − 8 g(−k) + g(−2k)) / 12k of g = ln f with k = 1e-3 (truncation
            // error k⁴/30 · g⁽⁵⁾ ≈ 3e-14 for g⁽⁵⁾ of order one, round-off ≈ 1e-13), whereas
            // the code's central difference with step 1e-4 is off by h²/6 · g''' ≈ 2e-9:
            // agreement to 1e-8 checks the step, the factor and the logarithms.
            let k = 1e-3;
            let g = |t: f64| {
                let mut z = y.clone();
                z[i] += t;
                wz(&p, &p.space.design_unclipped(&z)).ln()
            };
            let d5 = (-g(2.0 * k) + 8.0 * g(k) - 8.0 * g(-k) + g(-2.0 * k)) / (12.0 * k);
            let rep = r.sensitivities.iter().find(|(w, _)| w == v).unwrap().1;
            assert!((rep - d5).abs() < 1e-8, "{what}, reported {rep}, five-point {d5}");
        }
    }
}

#[test]
fn thread_count_does_not_change_the_result() {
    // STYLE.md habit 9: starts are collected in input order, so 1 and 2 threads agree exactly.
    let p = problem("crh2", Var::ALL.to_vec(), 0.5, 2.0);
    let run = |n: usize| {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(n).build().unwrap();
        let mut r = pool.install(|| optimize(&p, &OptimizeOptions::default(), &|_, _| {}));
        r.wall_s = 0.0;
        r
    };
    assert_eq!(run(1), run(2));
}

#[test]
fn several_conditions_are_aggregated_by_max_and_mean() {
    // Closed form of the aggregation: max (mean) of the per-condition values of `evaluate`.
    let t = Train::builtin("thalys").unwrap();
    let space = DesignSpace::relative(t.baseline(), vec![Var::C1z, Var::C2z], 0.5, 2.0).unwrap();
    let scenarios: Vec<Scenario> = [200.0, 300.0]
        .iter()
        .map(|v| Scenario::prepare(&t.vehicle, &ScenarioSpec::default_at(v / 3.6)).unwrap())
        .collect();
    let s = t.baseline().scaled([1.0, 1.3, 1.0, 0.8]);
    let each: Vec<f64> = scenarios.iter().map(|sc| evaluate(&s, sc).points[0].wz).collect();
    let pmax = Problem::new(space.clone(), Objective::Wz, Point::Centre, scenarios.clone(), Aggregate::Max).unwrap();
    let pmean = Problem::new(space, Objective::Wz, Point::Centre, scenarios, Aggregate::Mean).unwrap();
    assert!((pmax.objective_value(&s) - each[0].max(each[1])).abs() < 1e-14);
    assert!((pmean.objective_value(&s) - 0.5 * (each[0] + each[1])).abs() < 1e-14);
    let opts = OptimizeOptions { starts: 2, ..OptimizeOptions::default() };
    let r = optimize(&pmax, &opts, &|_, _| {});
    assert_eq!(r.per_condition.len(), 2);
    let worst = r.per_condition.iter().map(|c| c.optimum).fold(f64::NEG_INFINITY, f64::max);
    assert!((worst - r.optimum_objective).abs() < 1e-14);
}

#[test]
fn point_max_is_the_largest_of_the_three_points() {
    // Definition (SPEC §6): the maximum over the three standard points.
    let p = problem("ice3", vec![Var::C2z], 0.5, 2.0);
    let s = p.space.baseline;
    let e = evaluate(&s, &p.scenarios[0]);
    let want = e.points.iter().map(|x| x.wz).fold(f64::NEG_INFINITY, f64::max);
    assert!((Point::Max.value(&Objective::Wz, &e) - want).abs() < 1e-15);
    assert!(
        (Point::Front.value(&Objective::Iso2631(rideopt::comfort::iso::Weighting::Wb), &e) - e.points[1].aw_wb).abs()
            < 1e-15
    );
}

#[test]
fn library_refuses_bad_input() {
    let b = Train::builtin("thalys").unwrap().baseline();
    assert!(DesignSpace::relative(b, vec![Var::K1z], 2.0, 1.0).is_err());
    assert!(DesignSpace::relative(b, vec![Var::K1z], -1.0, 1.0).is_err());
    assert!(DesignSpace::new(b, vec![Var::K1z, Var::K1z], vec![1.0, 1.0], vec![2.0, 2.0]).is_err());
    assert!(DesignSpace::new(b, vec![], vec![], vec![]).is_err());
    assert!(Var::parse_list("k1z,k9z").is_err());
    // 1 km/h: excited band 0.0019-0.28 Hz misses Sperling's 0.5-30 Hz and ISO's 0.4-100 Hz.
    let band = rideopt::excitation::spectrum::WavelengthBand::default_band();
    assert!(Objective::Wz.check_excited(1.0 / 3.6, &band).is_err());
    assert!(Objective::parse("iso2631", None).unwrap().check_excited(1.0 / 3.6, &band).is_err());
    assert!(Objective::ARms.check_excited(1.0 / 3.6, &band).is_ok());
    assert!(Objective::Wz.check_excited(300.0 / 3.6, &band).is_ok());
}

// ---------------------------------------------------------------------------------------------
// Through the binary
// ---------------------------------------------------------------------------------------------

#[test]
fn jobs_1_and_2_give_identical_summaries() {
    let d = tempfile::tempdir().unwrap();
    let summary = |jobs: &str, out: &str| {
        let o =
            run(&["--train", "crh2", "--objective", "wz", "--jobs", jobs, "--json", "--quiet", "--out", out], d.path());
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
        let file: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(d.path().join(out).join("summary.json")).unwrap()).unwrap();
        assert_eq!(without_wall_time(v.clone()), without_wall_time(file));
        v
    };
    let a = summary("1", "j1");
    let b = summary("2", "j2");
    assert_eq!(without_wall_time(a.clone()), without_wall_time(b));
    // The shape issue 3 asks for.
    for key in [
        "train",
        "objective",
        "point",
        "scenario",
        "baseline",
        "optimum",
        "improvement_pct",
        "active_bounds",
        "starts_spread",
        "evaluations",
        "wall_s",
    ] {
        assert!(a.get(key).is_some(), "summary.json lacks {key}");
    }
    for key in ["params", "objective", "evaluation"] {
        assert!(a["optimum"].get(key).is_some(), "optimum lacks {key}");
    }
    assert_eq!(a["scenario"]["speed_kmh"], serde_json::json!(250.0));
    for f in ["summary.json", "summary.md", "convergence.csv", "resolved-config.toml", "psd.svg", "convergence.svg"] {
        assert!(d.path().join("j1").join(f).is_file(), "missing {f}");
    }
    // The resolved config names the tool version and the train file can be read back.
    let toml_text = std::fs::read_to_string(d.path().join("j1").join("resolved-config.toml")).unwrap();
    assert!(toml_text.contains(&format!("rideopt {}", env!("CARGO_PKG_VERSION"))));
    let doc: toml::Value = toml::from_str(&toml_text).unwrap();
    let train_text = toml::to_string(doc.get("train").unwrap()).unwrap();
    let t = Train::from_toml_str(&train_text, "resolved").unwrap();
    assert_eq!(t.vehicle, Train::builtin("crh2").unwrap().vehicle);
}

#[test]
fn the_text_tables_line_up_and_read_as_they_are_headed() {
    let d = tempfile::tempdir().unwrap();
    let o = run(&["--train", "all", "--quiet", "--out", "all"], d.path());
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let text = String::from_utf8_lossy(&o.stdout).to_string();
    // The comparison's rows as wide as its header, whatever the active bounds (ICE 3 has all
    // four active: 39 characters in a 36-character column pushed its evals 3 to the right).
    let table: Vec<&str> = text
        .lines()
        .skip_while(|l| !l.starts_with("Comparison"))
        .skip(1)
        .take_while(|l| !l.trim().is_empty())
        .collect();
    assert_eq!(table.len(), 5, "{text}");
    let width = table[0].chars().count();
    assert!(table.iter().all(|l| l.chars().count() == width), "{table:#?}");
    assert!(table.iter().any(|l| l.contains("k1z:lower,c1z:lower,k2z:lower,c2z:lower")), "{table:#?}");
    // An interior optimum's sensitivity of −1e-9 reads 0.0000, not −0.0000.
    assert!(!text.contains("-0.0000"), "{text}");
    assert!(text.contains(" 0.0000\n"), "{text}");
    // Several conditions: the per-condition column is the improvement (positive = better);
    // the point max is named in words.
    let o = run(
        &["--train", "thalys", "--vars", "c2z", "--point", "max", "--speeds-kmh", "250,300", "--quiet", "--out", "m"],
        d.path(),
    );
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let text = String::from_utf8_lossy(&o.stdout).to_string();
    assert!(text.contains("at the largest of the body centre, front and rear, max over 2 conditions"), "{text}");
    let head = text.lines().find(|l| l.contains("speed km/h")).unwrap();
    assert!(head.ends_with("improvement %"), "{head}");
    let row = text.lines().find(|l| l.trim_start().starts_with("250.0")).unwrap();
    let pct: f64 = row.split_whitespace().last().unwrap().parse().unwrap();
    let (b, o): (f64, f64) = (
        row.split_whitespace().nth(2).unwrap().parse().unwrap(),
        row.split_whitespace().nth(3).unwrap().parse().unwrap(),
    );
    assert!((pct - 100.0 * (b - o) / b).abs() < 0.01, "{row}");
}

#[test]
fn absolute_bounds_from_a_config_are_used_and_recorded() {
    // A config's [bounds] (SI) replace the default 0.5x-2x box for those variables; the
    // optimum lies inside them and the resolved config records them.
    let d = tempfile::tempdir().unwrap();
    let text = rideopt::config::BUILTIN[0].1.to_string() + "\n[bounds]\nc2z = [30e3, 120e3]\nk2z = [2.0e6, 3.0e6]\n";
    std::fs::write(d.path().join("t.toml"), text).unwrap();
    let o = run(&["--config", "t.toml", "--vars", "k2z,c2z", "--json", "--quiet", "--out", "o"], d.path());
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["bounds"]["c2z"], serde_json::json!([30e3, 120e3]));
    let (k2z, c2z) = (v["optimum"]["params"]["k2z"].as_f64().unwrap(), v["optimum"]["params"]["c2z"].as_f64().unwrap());
    assert!((2.0e6..=3.0e6).contains(&k2z) && (30e3..=120e3).contains(&c2z), "{k2z} {c2z}");
    // The grid is prepared for the widest factor range the bounds imply (c2z up to 3x).
    assert_eq!(v["scenario"]["box"], serde_json::json!([0.75, 3.0]));
    let doc: toml::Value =
        toml::from_str(&std::fs::read_to_string(d.path().join("o/resolved-config.toml")).unwrap()).unwrap();
    let t = Train::from_toml_str(&toml::to_string(doc.get("train").unwrap()).unwrap(), "resolved").unwrap();
    assert_eq!(t.bounds.c2z, Some([30e3, 120e3]));
}

#[test]
fn default_results_folder_is_created_and_never_overwritten() {
    let d = tempfile::tempdir().unwrap();
    for _ in 0..2 {
        let o = run(&["--train", "ice3", "--vars", "c2z", "--starts", "2", "--quiet"], d.path());
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        assert!(String::from_utf8_lossy(&o.stdout).contains("Active bounds"));
    }
    let names: Vec<String> = std::fs::read_dir(d.path().join("results"))
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    assert_eq!(names.len(), 2, "{names:?}");
    assert!(names.iter().all(|n| n.starts_with("ice3-wz-")), "{names:?}");
    // An existing non-empty --out is refused.
    let o = run(&["--train", "ice3", "--out", &format!("results/{}", names[0])], d.path());
    assert_eq!(o.status.code(), Some(2));
}

#[test]
fn bad_input_exits_with_code_2_a_clear_message_and_no_results_folder() {
    let d = tempfile::tempdir().unwrap();
    std::fs::write(d.path().join("a-file"), b"x").unwrap();
    let cases: &[(&[&str], &str)] = &[
        (&["--train", "thalys", "--vars", "k1z,k3z"], "invalid value 'k3z' for '--vars"),
        (&["--train", "thalys", "--objective", "comfort"], "invalid value 'comfort' for '--objective"),
        (&["--train", "thalys", "--bounds", "2,1"], "0 < LO < HI"),
        (&["--train", "thalys", "--bounds", "0,2"], "0 < LO < HI"),
        (&["--train", "thalys", "--bounds", "-1,2"], "0 < LO < HI"),
        (&["--train", "thalys", "--speed-kmh", "1"], "0.5-30 Hz band of objective wz"),
        (
            &["--train", "thalys", "--objective", "iso2631", "--speed-kmh", "1"],
            "0.4-100 Hz band of objective iso2631-wk",
        ),
        (&["--train", "tgv"], "invalid value 'tgv' for '--train"),
        (&["--train", "thalys", "--point", "roof"], "invalid value 'roof' for '--point"),
        (&["--train", "thalys", "--out", "a-file/sub"], "cannot create output folder"),
    ];
    for (args, want) in cases {
        let mut a = args.to_vec();
        a.push("--quiet");
        let o = run(&a, d.path());
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {err}");
        assert!(err.starts_with("error: ") && err.contains(want), "{args:?}: {err}");
        assert!(o.stdout.is_empty(), "{args:?} printed a report");
        assert!(!d.path().join("results").exists(), "{args:?} created a results folder");
    }
    assert!(!d.path().join("a-file").is_dir());
}

#[test]
fn time_domain_objective_finds_the_scan_minimum() {
    // Issue 5: the optimiser accepts a deterministic time-domain scenario. Reference: a dense
    // 1-D scan of c2z (uniform in log space) with `time_evaluate` called directly here; the
    // optimiser's objective must be within 0.1 % of the scan's best and never above it by more.
    use rideopt::evaluate::time::{time_evaluate, TimeInput, TimeScenario};
    let t = Train::builtin("crh2").unwrap();
    let ts = TimeScenario::prepare(&t.vehicle, TimeInput::Sine, 20.0, 0.001, 0).unwrap();
    let p = problem("crh2", vec![Var::C2z], 0.5, 2.0).with_time_domain(ts.clone()).unwrap();
    assert!(p.domain_description().contains("time domain"));
    let r = optimize(&p, &OptimizeOptions { starts: 3, ..OptimizeOptions::default() }, &|_, _| {});
    let (llo, lhi) = p.space.log_bounds();
    let n = 201;
    let scan = (0..n)
        .map(|i| {
            let y = llo[0] + (lhi[0] - llo[0]) * i as f64 / (n - 1) as f64;
            time_evaluate(&p.space.design(&[y]), &ts).wz[0]
        })
        .fold(f64::INFINITY, f64::min);
    assert!(r.optimum_objective <= scan * (1.0 + 1e-9), "{} vs scan {scan}", r.optimum_objective);
    assert!(r.optimum_objective >= scan * (1.0 - 1e-3), "{} vs scan {scan}", r.optimum_objective);
    let direct = time_evaluate(&r.optimum, &ts).wz[0];
    assert!((direct - r.optimum_objective).abs() <= 1e-12 * direct);
    // A time-domain run takes one operating condition and only indices it computes.
    let t2 = TimeScenario::prepare(&t.vehicle, TimeInput::Sine, 5.0, 0.001, 0).unwrap();
    let mut wb = problem("crh2", vec![Var::C2z], 0.5, 2.0);
    wb.objective = Objective::Iso2631(rideopt::comfort::iso::Weighting::Wb);
    assert!(wb.with_time_domain(t2).is_err());
}

#[test]
fn time_domain_flags_are_checked() {
    for (args, needle) in [
        (vec!["--train", "thalys", "--input", "bump"], "--input"),
        (vec!["--train", "thalys", "--input", "sine", "--duration", "0"], "--duration"),
        (vec!["--train", "thalys", "--input", "sine", "--dt", "0.5"], "dt"),
        (vec!["--train", "thalys", "--input", "track", "--speeds-kmh", "200,300"], "one operating condition"),
        // A window shorter than one period of 0.5 Hz (a 1 ms window reported a 42 % improvement).
        (vec!["--train", "thalys", "--input", "track", "--duration", "0.001"], "at least 2 s"),
        (vec!["--train", "thalys", "--input", "sine", "--duration", "1.999"], "--duration = 1.999 s"),
        // The time-domain flags without --input (were taken and ignored, --dt nan included).
        (vec!["--train", "thalys", "--dt", "nan"], "--input"),
        (vec!["--train", "thalys", "--dt", "0.002"], "--input"),
        (vec!["--train", "thalys", "--input-seed", "3"], "--input"),
    ] {
        let dir = tempfile::tempdir().unwrap();
        let out = dir.path().join("out");
        let mut a = args.clone();
        a.extend(["--out", out.to_str().unwrap(), "--quiet"]);
        let o = bin().args(&a).output().unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{a:?}: {err}");
        assert!(err.contains(needle), "{a:?}: {err}");
        assert!(!out.exists() || std::fs::read_dir(&out).unwrap().next().is_none(), "{a:?} left files");
    }
}

#[test]
fn a_design_with_its_body_bounce_below_the_excited_band_is_flagged() {
    // SPEC §6: the report flags any design whose undamped body bounce lies below v/λ_max
    // (ICE 3 at 300 km/h, λ_max 150 m: 83.33/150 = 0.5556 Hz).
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("o");
    let o = bin().args(["--train", "ice3", "--json", "--quiet", "--out", out.to_str().unwrap()]).output().unwrap();
    assert!(o.status.success());
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let p = &v["optimum"]["params"];
    let t = Train::builtin("ice3").unwrap();
    let s = Suspension {
        k1z: p["k1z"].as_f64().unwrap(),
        c1z: p["c1z"].as_f64().unwrap(),
        k2z: p["k2z"].as_f64().unwrap(),
        c2z: p["c2z"].as_f64().unwrap(),
        c2r: None,
    };
    let f = rideopt::model::modal::modes(&t.vehicle.with_suspension(s)).body_bounce_hz();
    let edge = 300.0 / 3.6 / 150.0;
    let flagged = v["warnings"]
        .as_array()
        .unwrap()
        .iter()
        .any(|w| w.as_str().unwrap().starts_with("optimum: undamped body bounce"));
    assert_eq!(flagged, f < edge, "bounce {f} Hz, edge {edge} Hz");
    let base_flagged = v["warnings"].as_array().unwrap().iter().any(|w| w.as_str().unwrap().starts_with("baseline:"));
    assert!(!base_flagged, "ICE 3's baseline bounce (0.655 Hz) is above the edge");
}

#[test]
fn reports_say_what_the_hint_the_constraints_and_the_starts_rest_on() {
    let dir = tempdir();
    let stdout = |args: &[&str]| {
        let o = run(args, dir.path());
        ok(&o);
        String::from_utf8(o.stdout).unwrap()
    };
    // Thalys on the default box: the optimum already meets --constrained (see
    // constrained.rs), so the hint sends the user to --bounds.
    let free = stdout(&["--train", "thalys", "--out", "free"]);
    assert!(free.contains("and already meets --constrained"), "{free}");
    assert!(free.contains("widen --bounds"), "{free}");
    // ICE 3: the soft corner breaks the stroke constraints, and the hint names them.
    let ice = stdout(&["--train", "ice3", "--out", "ice"]);
    assert!(ice.contains("breaks --constrained's secondary_stroke_rms<=baseline"), "{ice}");
    // Constrained: a unit column, the band the constraints are evaluated on, and the two
    // phases of the starts with the limits they ran at (also in summary.json).
    let con = stdout(&["--train", "ice3", "--constrained", "--out", "con"]);
    assert!(con.contains("constraint                           unit       limit"), "{con}");
    assert!(con.contains("secondary_stroke_rms<=baseline       m "), "{con}");
    assert!(con.contains("body_bounce_hz>=0.5                  Hz "), "{con}");
    assert!(con.contains("over wavelengths 1-300 m (SPEC 6)"), "{con}");
    assert!(con.contains("Starts: 8 explored (at most 100 iterations, x_tol 1e-3, f_tol 1e-6)"), "{con}");
    let j = read_json(&dir.path().join("con/summary.json"));
    let phases = &j["constrained"]["phases"];
    assert_eq!(phases["explore_max_iters"], 100);
    assert_eq!(phases["polish_max_iters"], 300);
    let polished: Vec<usize> =
        phases["polished"].as_array().unwrap().iter().map(|v| v.as_u64().unwrap() as usize).collect();
    assert!(!polished.is_empty() && polished.len() <= 2, "{polished:?}");
    for s in j["starts"].as_array().unwrap() {
        let i = s["start"].as_u64().unwrap() as usize;
        let cap = if polished.contains(&i) { 400 } else { 100 };
        assert!(s["iterations"].as_u64().unwrap() <= cap, "{s}");
    }
    // A time-domain objective: the comfort tables are frequency-domain and say so.
    let td = stdout(&["--train", "thalys", "--input", "sine", "--vars", "c2z", "--out", "td"]);
    assert!(td.contains("Comfort indices, baseline (frequency domain on the scenario above"), "{td}");
    assert!(!free.contains("not the objective's time-domain input"), "{free}");
}
