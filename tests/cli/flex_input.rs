//! Input of the flexible car body (SPEC §9, issue 9 "Input" and "Bad input") through the real
//! binary: the `[body_flex]` table of a vehicle file, the flags `--bending-hz`, `--bending-zeta`,
//! `--body-length-m` on analyze, optimize, table and simulate, a sweep plan's `[body_flex]` and
//! `[vars.bending_hz]` with its heat map over speed, and every refused input (exit 2, one
//! message naming the key and value, nothing written).

use crate::util::{ok, refused, rideopt, run, stderr, tempdir, write_file};
use std::path::Path;

/// The shipped Thalys file with `extra` appended (a `[body_flex]` table, say).
fn thalys_with(dir: &Path, extra: &str) -> String {
    let base = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/configs/thalys.toml")).unwrap();
    write_file(dir, "thalys-flex.toml", &format!("{base}\n{extra}")).display().to_string()
}

/// The 1-based line of the first line of `path` starting with `prefix` (counted here).
fn line_of(path: &str, prefix: &str) -> usize {
    let text = std::fs::read_to_string(path).unwrap();
    text.lines().position(|l| l.trim_start().starts_with(prefix)).expect("prefix in the file") + 1
}

/// The undamped "body bending" frequency [Hz] of an analyze report.
fn bending_line_hz(report: &str) -> f64 {
    let line = report.lines().find(|l| l.trim_start().starts_with("body bending")).expect("a body bending mode");
    line.split_whitespace().nth(2).unwrap().parse().unwrap()
}

fn stdout(o: &std::process::Output) -> String {
    String::from_utf8_lossy(&o.stdout).into_owned()
}

#[test]
fn the_table_and_the_flags_give_the_same_body_and_say_the_default_length() {
    let d = tempdir();
    let cfg = thalys_with(d.path(), "[body_flex]\nbending_hz = 10.0\n");
    let from_file = rideopt(&["analyze", "--config", &cfg]);
    let err = ok(&from_file);
    // L = 2 l_c + 6.8 m = 18.7 + 6.8 = 25.5 m (SPEC §9), said on stderr.
    assert!(err.contains("body length 25.5 m (default 2 l_c + 6.8 m"), "{err}");
    let from_flag = rideopt(&["analyze", "--train", "thalys", "--bending-hz", "10"]);
    let err = ok(&from_flag);
    assert!(
        err.contains("note: thalys body length 25.5 m (default 2 l_c + 6.8 m; --body-length-m to change)"),
        "{err}"
    );
    // Same vehicle: the reports differ only in the train's source (none here: same name).
    assert_eq!(stdout(&from_file), stdout(&from_flag));
    // SPEC §9 reference: the coupled undamped bending mode of Thalys, L 25.5 m, f_b 10 Hz is at
    // 10.1990 Hz (0.2 %).
    let f = bending_line_hz(&stdout(&from_flag));
    assert!((f / 10.1990 - 1.0).abs() < 2e-3, "{f}");
    // An explicit length silences the note.
    let o = rideopt(&["analyze", "--train", "thalys", "--bending-hz", "10", "--body-length-m", "25.5"]);
    assert!(!ok(&o).contains("body length"));
    assert_eq!(stdout(&o), stdout(&from_flag));
}

#[test]
fn ei_gives_the_bending_frequency_and_the_flags_override_the_table() {
    let d = tempdir();
    // SPEC §9: EI = 3.4944e9 N m² is f_b = 10 Hz for the Thalys body of 25.5 m; the coupled
    // undamped bending mode is then 10.1990 Hz (0.2 %; EI is given to 5 digits).
    let cfg = thalys_with(d.path(), "[body_flex]\nlength_m = 25.5\nei_nm2 = 3.4944e9\n");
    let o = rideopt(&["analyze", "--config", &cfg]);
    let err = ok(&o);
    assert!(!err.contains("body length"), "the length is given: {err}");
    let f = bending_line_hz(&stdout(&o));
    assert!((f / 10.1990 - 1.0).abs() < 2e-3, "{f}");
    // --body-length-m keeps a body given by its EI at that EI, as the same length in the table
    // does: f_b = (4.730²/2π) sqrt(EI/(ρA L⁴)) with ρA = m_c/L, so f_b ∝ L^(-3/2) and the body
    // of 24 m bends at 10 · (25.5/24)^1.5 = 10.952 Hz (SPEC §9).
    let json = |args: &[&str]| -> serde_json::Value { serde_json::from_slice(&rideopt(args).stdout).unwrap() };
    let by_flag = json(&["analyze", "--config", &cfg, "--body-length-m", "24", "--json"]);
    let cfg24 = thalys_with(d.path(), "[body_flex]\nlength_m = 24.0\nei_nm2 = 3.4944e9\n");
    let by_table = json(&["analyze", "--config", &cfg24, "--json"]);
    assert_eq!(by_flag["points"], by_table["points"], "--body-length-m must keep the table's EI");
    let fb = by_flag["body_flex"]["bending_hz"].as_f64().unwrap();
    assert!((fb / (10.0 * (25.5f64 / 24.0).powf(1.5)) - 1.0).abs() < 1e-4, "{fb}");
    // --bending-hz overrides the table's frequency, the table's length and damping stay: the
    // same report as a table with bending_hz = 14.
    let cfg2 = thalys_with(d.path(), "[body_flex]\nlength_m = 25.5\nbending_hz = 14.0\ndamping_ratio = 0.05\n");
    let a = rideopt(&["analyze", "--config", &cfg2]);
    let cfg3 = write_file(
        d.path(),
        "other.toml",
        &std::fs::read_to_string(&cfg2).unwrap().replace("bending_hz = 14.0", "bending_hz = 9.0"),
    );
    let b = rideopt(&["analyze", "--config", cfg3.to_str().unwrap(), "--bending-hz", "14"]);
    ok(&a);
    ok(&b);
    let (sa, sb) = (stdout(&a), stdout(&b));
    let drop_head = |s: &str| s.lines().skip(1).collect::<Vec<_>>().join("\n");
    assert_eq!(drop_head(&sa), drop_head(&sb));
    // --bending-zeta alone modifies a table's body (no frequency flag needed then).
    let c = rideopt(&["analyze", "--config", &cfg2, "--bending-zeta", "0.02"]);
    ok(&c);
    assert_ne!(drop_head(&stdout(&c)), drop_head(&sa), "the damping ratio must change the damped modes");
    // inf = rigid: the report of the rigid train.
    let rigid = rideopt(&["analyze", "--train", "thalys"]);
    let inf = rideopt(&["analyze", "--config", &cfg2, "--bending-hz", "inf"]);
    assert_eq!(drop_head(&stdout(&inf)), drop_head(&stdout(&rigid)));
    let cfg_inf = thalys_with(d.path(), "[body_flex]\nbending_hz = inf\n");
    assert_eq!(drop_head(&stdout(&rideopt(&["analyze", "--config", &cfg_inf]))), drop_head(&stdout(&rigid)));
}

#[test]
fn every_command_but_reproduce_takes_the_flags() {
    let d = tempdir();
    let out = d.path().join("opt");
    let o = rideopt(&[
        "--train",
        "thalys",
        "--vars",
        "c2z",
        "--starts",
        "1",
        "--bending-hz",
        "10",
        "--quiet",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(ok(&o).contains("body length 25.5 m"));
    let t = d.path().join("table");
    let o = rideopt(&[
        "table",
        "--trains",
        "thalys",
        "--speeds-kmh",
        "300",
        "--tracks",
        "german-low",
        "--vars",
        "c2z",
        "--bending-hz",
        "10",
        "--quiet",
        "--out",
        t.to_str().unwrap(),
    ]);
    assert!(ok(&o).contains("body length 25.5 m"));
    // table.json says the body each train ran with.
    let j: serde_json::Value = serde_json::from_slice(&std::fs::read(t.join("table.json")).unwrap()).unwrap();
    let body = &j["settings"]["body_flex"]["thalys"];
    assert_eq!((body["bending_hz"].as_f64(), body["length_m"].as_f64()), (Some(10.0), Some(25.5)), "{body}");
    let s = d.path().join("sim");
    let o = rideopt(&[
        "simulate",
        "--train",
        "thalys",
        "--input",
        "step",
        "--duration",
        "1",
        "--bending-hz",
        "10",
        "--out",
        s.to_str().unwrap(),
    ]);
    assert!(ok(&o).contains("body length 25.5 m"));
    // reproduce stays the seed paper's rigid model: the flag is not known there.
    let o = rideopt(&["reproduce", "--bending-hz", "10", "--out", d.path().join("rep").to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("--bending-hz"));
    assert!(!d.path().join("rep").exists());
}

#[test]
fn bad_flags_are_refused_with_the_flag_and_its_value() {
    refused(&["analyze", "--train", "thalys", "--bending-zeta", "0.05"], &["--bending-zeta = 0.05", "--bending-hz"]);
    refused(&["analyze", "--train", "thalys", "--body-length-m", "26"], &["--body-length-m = 26", "--bending-hz"]);
    refused(&["analyze", "--train", "thalys", "--bending-hz", "0"], &["--bending-hz = 0", "> 0 Hz"]);
    refused(&["analyze", "--train", "thalys", "--bending-hz", "-3"], &["--bending-hz = -3"]);
    refused(&["analyze", "--train", "thalys", "--bending-hz", "nan"], &["--bending-hz = NaN"]);
    // One key as a flag and as --set: refused (the flag used to win silently).
    refused(
        &["analyze", "--train", "thalys", "--bending-hz", "12", "--set", "body_flex.bending_hz=8"],
        &["--bending-hz and --set body_flex.bending_hz=8 give body_flex.bending_hz twice"],
    );
    refused(&["analyze", "--train", "thalys", "--bending-hz", "10", "--bending-zeta", "0"], &["--bending-zeta = 0"]);
    refused(
        &["analyze", "--train", "thalys", "--bending-hz", "10", "--bending-zeta", "0.25"],
        &["--bending-zeta = 0.25", "0.2"],
    );
    // 2 l_c = 18.7 m for Thalys: a body of 18.7 m is refused.
    refused(
        &["analyze", "--train", "thalys", "--bending-hz", "10", "--body-length-m", "18.7"],
        &["--body-length-m = 18.7", "2 l_c = 18.7 m"],
    );
    // A rigid body by `inf` still has its other flags checked (they were taken unchecked).
    refused(
        &["analyze", "--train", "thalys", "--bending-hz", "inf", "--bending-zeta", "0.9"],
        &["--bending-zeta = 0.9", "0.2"],
    );
    refused(
        &["analyze", "--train", "thalys", "--bending-hz", "inf", "--body-length-m", "5"],
        &["--body-length-m = 5", "2 l_c = 18.7 m"],
    );
    refused(
        &["analyze", "--train", "thalys", "--set", "body_flex.bending_hz=inf", "--set", "body_flex.damping_ratio=7"],
        &["body_flex.damping_ratio", "= 7"],
    );
    // The frequency and the stiffness are one quantity: both given is refused (the flag won).
    refused(
        &["analyze", "--train", "thalys", "--bending-hz", "10", "--set", "body_flex.ei_nm2=3e9"],
        &["--bending-hz and --set body_flex.ei_nm2=3e9", "exactly one of bending_hz and ei_nm2"],
    );
    // Outside the documented 0.01-1e6 Hz (1e-300 Hz gave EI = 0, a body without stiffness).
    refused(
        &["analyze", "--train", "thalys", "--bending-hz", "1e-300"],
        &["--bending-hz = 1e-300 Hz", "0.01 and 1000000 Hz"],
    );
    // Given by EI, the EI is named, with the frequency it gives (it named a bending_hz never given).
    refused(
        &["analyze", "--train", "thalys", "--set", "body_flex.ei_nm2=1e-300"],
        &["body_flex.ei_nm2", "= 1e-300", "between 0.01 and 1000000 Hz (here 1.69166e-154 Hz at L = 25.5 m)"],
    );
    let d = tempdir();
    let cfg = thalys_with(d.path(), "[body_flex]\nei_nm2 = 3e19\nlength_m = 30.0\n");
    refused(
        &["analyze", "--config", &cfg, "--body-length-m", "19"],
        &["--body-length-m = 19", "here 1440630 Hz at L = 19 m"],
    );
    // Nothing is written: the optimisation's folder does not exist after a refusal.
    let d = tempdir();
    let out = d.path().join("opt");
    let o = rideopt(&["--train", "thalys", "--bending-zeta", "0.05", "--out", out.to_str().unwrap(), "--quiet"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(!out.exists());
    let o = rideopt(&["table", "--trains", "thalys", "--body-length-m", "30", "--out", out.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(!out.exists());
}

#[test]
fn bad_tables_are_refused_at_the_line_of_the_key() {
    let d = tempdir();
    let check = |extra: &str, key_prefix: &str, needles: &[&str]| {
        let cfg = thalys_with(d.path(), extra);
        let want = format!("{cfg}, line {}:", line_of(&cfg, key_prefix));
        let mut all = vec![want.as_str()];
        all.extend_from_slice(needles);
        refused(&["analyze", "--config", &cfg], &all);
    };
    check(
        "[body_flex]\nlength_m = 15.0\nbending_hz = 10.0\n",
        "length_m",
        &["body_flex.length_m = 15", "2 l_c = 18.7 m"],
    );
    check("[body_flex]\nbending_hz = 0.0\n", "bending_hz", &["body_flex.bending_hz = 0"]);
    check("[body_flex]\nbending_hz = -2.0\n", "bending_hz", &["body_flex.bending_hz = -2"]);
    check("[body_flex]\nbending_hz = nan\n", "bending_hz", &["body_flex.bending_hz = NaN"]);
    check("[body_flex]\nbending_hz = 10.0\ndamping_ratio = 0.0\n", "damping_ratio", &["body_flex.damping_ratio = 0"]);
    check(
        "[body_flex]\nbending_hz = 10.0\ndamping_ratio = 0.3\n",
        "damping_ratio",
        &["body_flex.damping_ratio = 0.3", "0.2"],
    );
    check("[body_flex]\nbending_hz = 10.0\nei_nm2 = 3.5e9\n", "ei_nm2", &["body_flex.ei_nm2 = 3500000000", "not both"]);
    check("[body_flex]\ndamping_ratio = 0.02\n", "[body_flex]", &["body_flex.bending_hz = missing", "ei_nm2"]);
    check("[body_flex]\nei_nm2 = -1.0\n", "ei_nm2", &["body_flex.ei_nm2 = -1"]);
    // A rigid body by its table (inf) keeps the table's other keys checked.
    check(
        "[body_flex]\nbending_hz = inf\ndamping_ratio = 0.9\n",
        "damping_ratio",
        &["body_flex.damping_ratio = 0.9", "0.2"],
    );
    check("[body_flex]\nbending_hz = inf\nlength_m = 5.0\n", "length_m", &["body_flex.length_m = 5", "18.7 m"]);
    // An unknown key is a parse error at its line, naming it.
    check("[body_flex]\nbending_hz = 10.0\nzeta = 0.02\n", "zeta", &["zeta"]);
}

#[test]
fn implausible_bending_frequencies_are_warned_not_refused() {
    for (f, flag) in [("3", true), ("30", true), ("4.5", false)] {
        let o = if flag {
            rideopt(&["analyze", "--train", "thalys", "--bending-hz", f])
        } else {
            let d = tempdir();
            let cfg = thalys_with(d.path(), &format!("[body_flex]\nbending_hz = {f}\n"));
            rideopt(&["analyze", "--config", &cfg])
        };
        let err = ok(&o);
        assert!(err.contains(&format!("warning: body bending frequency {f} Hz")) && err.contains("5-25 Hz"), "{err}");
    }
    let o = rideopt(&["analyze", "--train", "thalys", "--bending-hz", "10"]);
    assert!(!ok(&o).contains("warning"));
}

const BENDING_PLAN: &str = r#"
name = "bend"
trains = ["thalys"]
method = "grid"
points = 5
[body_flex]
damping_ratio = 0.02
[vars.bending_hz]
min = 6.0
max = 16.0
scale = "linear"
[scenario]
speeds_kmh = [200, 275, 350]
"#;

#[test]
fn a_plan_varies_the_bending_frequency_and_draws_it_against_speed() {
    let d = tempdir();
    write_file(d.path(), "plan.toml", BENDING_PLAN);
    ok(&run(&["sweep", "plan.toml", "--out", "r", "--quiet"], d.path()));
    let cases = std::fs::read_to_string(d.path().join("r/cases.csv")).unwrap();
    let mut lines = cases.lines();
    assert!(lines.next().unwrap().starts_with("case_id,train,speed_kmh,track,bending_hz,wz_centre,status,"));
    // 3 speeds × 5 frequencies 6, 8.5, 11, 13.5, 16 Hz (linear), frequency fastest.
    let rows: Vec<Vec<&str>> = lines.map(|l| l.split(',').collect()).collect();
    assert_eq!(rows.len(), 15);
    for (i, r) in rows.iter().enumerate() {
        let want = 6.0 + 2.5 * (i % 5) as f64;
        assert_eq!(r[4].parse::<f64>().unwrap(), want, "row {i}");
        assert_eq!(r[6], "ok");
    }
    let m: serde_json::Value =
        serde_json::from_slice(&std::fs::read(d.path().join("r/manifest.json")).unwrap()).unwrap();
    assert!(m["units"]["bending_hz"].as_str().unwrap().starts_with("Hz"));
    let svg = std::fs::read_to_string(d.path().join("r/heatmap-thalys-german-low-bending_hz-speed.svg")).unwrap();
    for label in ["bending_hz [Hz]", "speed [km/h]", "Sperling W_z at centre"] {
        assert!(svg.contains(label), "heat map lacks '{label}'");
    }
    // The plan hash changes with the body.
    write_file(d.path(), "plan2.toml", &BENDING_PLAN.replace("damping_ratio = 0.02", "damping_ratio = 0.03"));
    ok(&run(&["sweep", "plan2.toml", "--out", "r2", "--quiet"], d.path()));
    let m2: serde_json::Value =
        serde_json::from_slice(&std::fs::read(d.path().join("r2/manifest.json")).unwrap()).unwrap();
    assert_ne!(m["plan_hash"], m2["plan_hash"]);
    assert!(m["plan_hash"].as_str().is_some_and(|h| h.starts_with("sha256:")), "{}", m["plan_hash"]);
}

#[test]
fn the_shipped_study_plan_is_valid() {
    let plan =
        std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/configs/sweeps/bending-speed.toml")).unwrap();
    let p = rideopt::sweep::plan::Plan::from_toml_str(&plan, "bending-speed.toml").unwrap();
    assert!(p.is_var_speed_grid());
    let v = p.bending_var().expect("bending_hz varies");
    assert_eq!((v.min, v.max, v.points), (6.0, 16.0, 41));
    assert_eq!(p.scenarios.len(), 13);
    assert_eq!((p.scenarios[0].speed_kmh, p.scenarios[12].speed_kmh), (200.0, 350.0));
    let f = p.trains[0].vehicle.flex.expect("a flexible body");
    // L = 2 l_c + 6.8 m = 25.5 m, ζ = 0.02 (SPEC §9 defaults).
    assert!((f.length_m - 25.5).abs() < 1e-12 && f.damping_ratio == 0.02);
}

#[test]
fn bad_plans_are_refused_and_write_nothing() {
    let d = tempdir();
    let bad = |name: &str, text: &str, needles: &[&str]| {
        write_file(d.path(), name, text);
        let o = run(&["sweep", name, "--out", "r", "--quiet"], d.path());
        let err = stderr(&o);
        assert_eq!(o.status.code(), Some(2), "{name}: {err}");
        for n in needles {
            assert!(err.contains(n), "{name}: should mention '{n}': {err}");
        }
        assert!(!d.path().join("r").exists(), "{name}: a results folder was created");
    };
    let rigid = BENDING_PLAN.replace("[body_flex]\ndamping_ratio = 0.02\n", "");
    bad("rigid.toml", &rigid, &["vars.bending_hz", "6 to 16 Hz", "[body_flex]"]);
    bad(
        "zeta.toml",
        &BENDING_PLAN.replace("damping_ratio = 0.02", "damping_ratio = 0.5"),
        &["body_flex.damping_ratio = 0.5"],
    );
    bad(
        "len.toml",
        &BENDING_PLAN.replace("damping_ratio = 0.02", "length_m = 10.0"),
        &["body_flex.length_m = 10", "line 7"],
    );
    bad("min.toml", &BENDING_PLAN.replace("min = 6.0", "min = 0.0"), &["vars.bending_hz.min = 0"]);
    bad(
        "noflex.toml",
        &rigid.replace(
            "[vars.bending_hz]\nmin = 6.0\nmax = 16.0",
            "[body_flex]\nlength_m = 25.5\n[vars.c2z]\nmin = 20e3\nmax = 80e3",
        ),
        &["body_flex.bending_hz = missing"],
    );
}

#[test]
fn a_plan_body_flex_overrides_a_train_files_table_key_by_key() {
    // The plan's [body_flex] gives only a damping ratio: the train file's length and frequency
    // stay, as with `--set body_flex.damping_ratio`. Each row is analyze of that vehicle (to the
    // grid's accuracy; a 24 m body against the default 25.5 m moves W_z by about 2 %).
    let d = tempdir();
    let cfg = thalys_with(d.path(), "[body_flex]\nlength_m = 24.0\nbending_hz = 10.0\ndamping_ratio = 0.05\n");
    let plan = "name = \"bf\"\ntrains = [\"thalys-flex.toml\"]\nmethod = \"grid\"\npoints = 2\n[body_flex]\n\
                damping_ratio = 0.03\n[vars.c2z]\nmin = 30e3\nmax = 50e3\n";
    write_file(d.path(), "bf.toml", plan);
    let err = ok(&run(&["sweep", "bf.toml", "--out", "o", "--quiet"], d.path()));
    assert!(!err.contains("body length"), "the file's length is used: {err}");
    let csv = std::fs::read_to_string(d.path().join("o/cases.csv")).unwrap();
    let header: Vec<&str> = csv.lines().next().unwrap().split(',').collect();
    let col = |n: &str| header.iter().position(|h| *h == n).unwrap();
    for line in csv.lines().skip(1) {
        let f: Vec<&str> = line.split(',').collect();
        let set = format!("c2z={}", f[col("c2z_n_s_per_m")]);
        let o =
            rideopt(&["analyze", "--config", &cfg, "--set", "body_flex.damping_ratio=0.03", "--set", &set, "--json"]);
        let a: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
        let want = a["points"]["centre"]["wz"].as_f64().unwrap();
        let got: f64 = f[col("wz_centre")].parse().unwrap();
        assert!((got / want - 1.0).abs() < 1e-5, "{set}: sweep {got}, analyze {want}");
    }
}
