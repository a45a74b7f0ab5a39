//! SPEC §10's suspension elements through the binary: the `[vehicle]` keys k1s, k2s, k2r, c2r
//! and `--set KEY=VALUE`, their reports (`elements` in JSON with nulls, the "suspension
//! elements" text), c2r as a design variable, and the bad inputs of issue 10 (exit 2, the key
//! and value named).

use crate::util::{ok, refused, rel, rideopt, tempdir, write_file};
use serde_json::Value;

const THALYS: &str = include_str!("../../configs/thalys.toml");

fn json_of(args: &[&str]) -> Value {
    let o = rideopt(args);
    ok(&o);
    serde_json::from_slice(&o.stdout).unwrap()
}

#[test]
fn set_and_file_keys_give_the_same_vehicle_and_are_reported() {
    let dir = tempdir();
    let text = THALYS.replace("c2z = 40e3", "c2z = 40e3\nk2s = 5e6\nk2r = 1.5e6\nc2r = 60e3");
    assert_ne!(text, THALYS, "the config must have the c2z line");
    let file = write_file(dir.path(), "t.toml", &text);
    let a = json_of(&["analyze", "--config", file.to_str().unwrap(), "--json"]);
    let b = json_of(&[
        "analyze",
        "--train",
        "thalys",
        "--json",
        "--set",
        "k2s=5e6",
        "--set",
        "k2r=1.5e6",
        "--set",
        "c2r=60e3",
    ]);
    assert_eq!(a["elements"], serde_json::json!({"k1s": null, "k2s": 5e6, "k2r": 1.5e6, "c2r": 60e3}));
    assert_eq!(a["elements"], b["elements"]);
    assert_eq!(a["points"], b["points"], "the same vehicle from the file and from --set");
    let ideal = json_of(&["analyze", "--train", "thalys", "--json"]);
    assert_eq!(ideal["elements"], serde_json::json!({"k1s": null, "k2s": null, "k2r": null, "c2r": null}));
    // The wheelset mass is reported when given, null when not; SPEC §1, §3.4: the static wheel
    // load Q0 = (m_c/4 + m_b/2 + m_w) g then includes m_w g.
    let heavy = json_of(&["analyze", "--train", "thalys", "--json", "--set", "m_w=1500"]);
    assert_eq!((heavy["wheelset_mass_kg"].as_f64(), ideal["wheelset_mass_kg"].is_null()), (Some(1500.0), true));
    let q0 = |j: &Value| j["static_wheel_load_n"].as_f64().unwrap();
    assert!((q0(&heavy) - q0(&ideal) - 1500.0 * 9.81).abs() < 1e-6 * q0(&heavy), "{} {}", q0(&heavy), q0(&ideal));
    assert_ne!(ideal["points"]["centre"]["wz"], a["points"]["centre"]["wz"]);
    // Text: the scenario line names what is present; the soft bush is warned about (SPEC §10).
    let o = rideopt(&["analyze", "--train", "thalys", "--set", "k2s=5e6"]);
    let err = ok(&o);
    assert!(err.contains("warning: k2s = 5000000 N/m is below 10 x k2z"), "{err}");
    let text = String::from_utf8_lossy(&o.stdout);
    let line = text.lines().find(|l| l.starts_with("Scenario:")).unwrap();
    assert!(line.ends_with("suspension elements: secondary damper end stiffness k2s 5.000e6 N/m"), "{line}");
    // SPEC §10: the undamped table keeps the static stiffnesses and says so; the damped table
    // holds every root of the first-order system: 12 states for the 6 DOF, one more per series
    // branch (two secondary dampers on bushes, two reservoirs: 16), a real root counted once.
    assert!(text.contains("static stiffnesses k1z, k2z"), "{text}");
    assert!(a["modes"]["undamped_note"].as_str().unwrap().contains("static stiffnesses k1z, k2z"));
    assert!(ideal["modes"].get("undamped_note").is_none(), "no note with ideal dampers");
    let roots = |j: &Value| -> usize {
        let d = j["modes"]["damped"].as_array().unwrap();
        d.iter().map(|m| if m["overdamped"].as_bool().unwrap() { 1 } else { 2 }).sum()
    };
    assert_eq!((roots(&ideal), roots(&a)), (12, 16));
}

#[test]
fn bad_element_inputs_are_refused_with_the_key() {
    for (set, needles) in [
        ("k1s=0", &["vehicle.k1s", "k1s=0", "> 0"][..]),
        ("k2s=-5e6", &["vehicle.k2s", "-5000000", "> 0"]),
        ("k2s=inf", &["vehicle.k2s", "inf"]),
        ("k2s=NaN", &["vehicle.k2s", "NaN"]),
        ("k2r=1.5e6", &["vehicle.k2r", "together with c2r"]),
        ("c2r=60e3", &["vehicle.c2r", "together with k2r"]),
        ("k2x=1", &["unknown key for --set 'k2x'", "vehicle.k2s", "body_flex.bending_hz"]),
        ("k2s", &["--set = k2s", "KEY=VALUE"]),
        ("k2s=five", &["--set = k2s=five", "KEY=VALUE"]),
    ] {
        refused(&["analyze", "--train", "thalys", "--set", set], needles);
    }
    refused(&["analyze", "--train", "thalys", "--set", "k2s=5e6", "--set", "vehicle.k2s=6e6"], &["set twice"]);
    // In a file: the file, the line and the key.
    let dir = tempdir();
    let file = write_file(dir.path(), "t.toml", &THALYS.replace("c2z = 40e3", "c2z = 40e3\nk2r = 1.5e6"));
    refused(&["analyze", "--config", file.to_str().unwrap()], &["t.toml, line", "vehicle.k2r", "together with c2r"]);
    let file = write_file(dir.path(), "u.toml", &THALYS.replace("c2z = 40e3", "c2z = 40e3\nk1s = -1.0"));
    refused(&["analyze", "--config", file.to_str().unwrap()], &["u.toml, line", "vehicle.k1s = -1"]);
    // c2r as a design variable needs the air spring.
    refused(&["--train", "thalys", "--vars", "c2z,c2r"], &["c2r", "air-spring reservoir"]);
}

#[test]
fn the_optimize_report_keeps_the_input_warnings_and_explains_the_element_roots() {
    let dir = tempdir();
    let out = dir.path().join("o");
    let o = rideopt(&[
        "--train",
        "thalys",
        "--vars",
        "c2z",
        "--starts",
        "2",
        "--set",
        "k2s=5e6",
        "--set",
        "k2r=1.5e6",
        "--set",
        "c2r=60e3",
        "--quiet",
        "--out",
        out.to_str().unwrap(),
    ]);
    ok(&o);
    let text = String::from_utf8_lossy(&o.stdout).to_string();
    let md = std::fs::read_to_string(out.join("summary.md")).unwrap();
    let json: Value = serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    let warnings: Vec<&str> = json["warnings"].as_array().unwrap().iter().map(|w| w.as_str().unwrap()).collect();
    // SPEC §10's soft bush and SPEC §1's missing wheelset mass, in every output (the bush was on
    // stderr only, the wheel-load caveat in summary.json only).
    for want in
        ["k2s = 5000000 N/m is below 10 x k2z", "no wheelset mass given: the dynamic wheel load is the suspension"]
    {
        assert!(text.contains(&format!("  warning: {want}")), "{want}: {text}");
        assert!(md.contains(&format!("  warning: {want}")), "{want}: {md}");
        assert!(warnings.iter().any(|w| w.starts_with(want)), "{want}: {warnings:?}");
    }
    // SPEC §10: the undamped table says it holds the static stiffnesses; each relaxation root of
    // the damped table is tagged with the element that holds its energy.
    assert!(text.contains("(undamped frequencies with the static stiffnesses k1z, k2z (SPEC 10)"), "{text}");
    for (tag, element) in [("a", "air-spring reservoir (k2r, c2r)"), ("b", "secondary damper bushes (k2s)")] {
        assert!(text.contains(&format!("1.000 real {tag}")), "{tag}: {text}");
        assert!(
            text.contains(&format!("  {tag}: a series element's relaxation root, energy mostly in the {element}")),
            "{tag}: {text}"
        );
    }
    // Ideal dampers: neither the note nor tags.
    let ideal = rideopt(&[
        "--train",
        "thalys",
        "--vars",
        "c2z",
        "--starts",
        "2",
        "--quiet",
        "--out",
        dir.path().join("i").to_str().unwrap(),
    ]);
    let t = String::from_utf8_lossy(&ideal.stdout).to_string();
    assert!(!t.contains("static stiffnesses") && !t.contains("relaxation root"), "{t}");
}

#[test]
fn c2r_is_a_design_variable_with_the_air_spring() {
    let dir = tempdir();
    let out = dir.path().join("o");
    let args = [
        "--train",
        "thalys",
        "--vars",
        "c2z,c2r",
        "--set",
        "k2r=1.5e6",
        "--set",
        "c2r=60e3",
        "--json",
        "--quiet",
        "--out",
        out.to_str().unwrap(),
    ];
    let v = json_of(&args);
    let (base, opt) = (&v["baseline"]["params"], &v["optimum"]["params"]);
    assert_eq!(base["c2r"], 60e3);
    let c2r = opt["c2r"].as_f64().unwrap();
    assert!((30e3..=120e3).contains(&c2r), "c2r inside its default box 0.5x-2x: {c2r}");
    assert_eq!(v["optimum"]["ratio_to_baseline"]["c2r"].as_f64().unwrap(), c2r / 60e3);
    // Each design's elements are its own: the optimum's air spring holds the optimum's c2r.
    assert_eq!(v["optimum"]["elements"]["c2r"].as_f64(), Some(c2r), "{}", v["optimum"]["elements"]);
    assert_eq!(v["baseline"]["elements"]["c2r"].as_f64(), Some(60e3));
    assert!(v["vars"].as_array().unwrap().iter().any(|x| x == "c2r"));
    let best = v["optimum"]["objective"].as_f64().unwrap();
    assert!(best <= v["baseline"]["objective"].as_f64().unwrap());
}

#[test]
fn a_sweep_over_c2r_evaluates_every_case_with_its_own_c2r_rigid_or_flexible() {
    // Each row of a sweep that varies c2r is `analyze --set c2r=…` of its design (a different
    // code path: one vehicle), with a rigid and with a flexible body (SPEC §9, §10). The rows'
    // frequency grid is the plan's box, analyze's the default box, so they agree to the grid's
    // accuracy (about 4e-7 here); c2r moves these outputs by 0.6-3 % over the range.
    let dir = tempdir();
    let text = THALYS.replace("c2z = 40e3", "c2z = 40e3\nk2r = 1.0e6\nc2r = 60e3");
    let train = write_file(dir.path(), "air.toml", &text);
    for (flex, extra) in [("", &[][..]), ("[body_flex]\nbending_hz = 8.0\n", &["--bending-hz", "8"][..])] {
        let plan = format!(
            "name = \"c2r\"\ntrains = [\"air.toml\"]\nmethod = \"grid\"\npoints = 3\n{flex}\
             [vars.c2r]\nmin = 30e3\nmax = 120e3\n[scenario]\nspeeds_kmh = [300]\n"
        );
        let plan = write_file(dir.path(), "c2r.toml", &plan);
        let out = dir.path().join(if flex.is_empty() { "rigid" } else { "flex" });
        ok(&rideopt(&["sweep", plan.to_str().unwrap(), "--out", out.to_str().unwrap(), "--quiet"]));
        let csv = std::fs::read_to_string(out.join("cases.csv")).unwrap();
        let mut lines = csv.lines();
        let header: Vec<&str> = lines.next().unwrap().split(',').collect();
        let col = |name: &str| header.iter().position(|h| *h == name).unwrap_or_else(|| panic!("{name}"));
        let (c2r, wz, wz_front, stroke) =
            (col("c2r_n_s_per_m"), col("wz_centre"), col("wz_front"), col("secondary_stroke_rms_front_m"));
        let mut seen = Vec::new();
        for line in lines {
            let f: Vec<&str> = line.split(',').collect();
            let num = |i: usize| f[i].parse::<f64>().unwrap();
            let set = format!("c2r={}", f[c2r]);
            let mut args = vec!["analyze", "--config", train.to_str().unwrap(), "--speed-kmh", "300", "--json"];
            args.extend(extra);
            args.extend(["--set", set.as_str()]);
            let a = json_of(&args);
            let want = [
                a["points"]["centre"]["wz"].as_f64().unwrap(),
                a["points"]["front"]["wz"].as_f64().unwrap(),
                a["secondary_stroke_rms_m"][0].as_f64().unwrap(),
            ];
            for (got, want, name) in [
                (num(wz), want[0], "wz_centre"),
                (num(wz_front), want[1], "wz_front"),
                (num(stroke), want[2], "stroke"),
            ] {
                assert!(rel(got, want) < 1e-5, "{flex:?} {set} {name}: sweep {got}, analyze {want}");
            }
            seen.push(num(wz));
        }
        assert_eq!(seen.len(), 3);
        assert!(rel(seen[0], seen[2]) > 1e-3, "{flex:?}: c2r must move wz_centre: {seen:?}");
    }
}

#[test]
fn analyze_json_says_the_element_factors_it_ran_with() {
    // An asymmetric vehicle's multipliers are in the JSON (they change every figure); all 1
    // for a symmetric one.
    let dir = tempdir();
    let text = format!("{THALYS}\n[element_factors]\nk1z = [1.2, 1.0, 1.0, 0.8]\nc2z = [1.0, 1.5]\n");
    let file = write_file(dir.path(), "f.toml", &text);
    let a = json_of(&["analyze", "--config", file.to_str().unwrap(), "--json"]);
    assert_eq!(a["element_factors"]["k1z"], serde_json::json!([1.2, 1.0, 1.0, 0.8]), "{}", a["element_factors"]);
    assert_eq!(a["element_factors"]["c2z"], serde_json::json!([1.0, 1.5]));
    let plain = json_of(&["analyze", "--train", "thalys", "--json"]);
    assert_eq!(plain["element_factors"]["k1z"], serde_json::json!([1.0, 1.0, 1.0, 1.0]));
}
