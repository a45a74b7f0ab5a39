//! `rideopt check FILE...` and `rideopt sweep --dry-run` through the binary (issue 12): what a
//! vehicle file, a sweep plan, a track spectrum and a profile hold, the plausibility warnings
//! for values in the wrong unit, nothing written, and exit code 2 only for files that cannot
//! be read or parsed (every file is still checked).

use crate::util::{run, stderr, tempdir, write_file};
use std::process::Output;

fn stdout(o: &Output) -> String {
    String::from_utf8_lossy(&o.stdout).into_owned()
}

/// The manifest's folder would be results/<name>; a check must leave `dir` as it was.
fn files_in(dir: &std::path::Path) -> Vec<String> {
    let mut v: Vec<String> =
        std::fs::read_dir(dir).unwrap().map(|e| e.unwrap().file_name().to_string_lossy().into_owned()).collect();
    v.sort();
    v
}

#[test]
fn shipped_configs_and_plans_check_clean() {
    let root = env!("CARGO_MANIFEST_DIR");
    let d = tempdir();
    let mut args = vec!["check".to_string()];
    for f in ["thalys", "ice3", "crh2", "manchester"] {
        args.push(format!("{root}/configs/{f}.toml"));
    }
    for f in ["ice3-damping", "bending-speed", "thalys-lhs", "all-trains-sobol"] {
        args.push(format!("{root}/configs/sweeps/{f}.toml"));
    }
    let a: Vec<&str> = args.iter().map(String::as_str).collect();
    let o = run(&a, d.path());
    let out = stdout(&o);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(!out.contains("warning"), "{out}");
    assert_eq!(out.matches(": vehicle file, ok").count(), 4, "{out}");
    assert_eq!(out.matches(": sweep plan, ok").count(), 4, "{out}");
    // The plan's size, as the README's sweep section counts it: 4 trains x 3 speeds x 2 tracks
    // = 24 scenarios x 4096 Sobol designs.
    assert!(out.contains("4 trains x 3 speeds x 2 tracks = 24 scenarios x 4096 designs = 98304 cases"), "{out}");
    assert!(out.contains("estimate: ") && out.contains("cases.csv "), "{out}");
    // SPEC §7: Thalys body bounce 1.6819 Hz, W_z centre 2.5573, wheel load 3 sigma/Q0 0.16387.
    assert!(out.contains("body bounce 1.682 Hz") && out.contains("W_z centre 2.557"), "{out}");
    assert!(out.contains("Q0 up to 0.164"), "{out}");
    assert!(files_in(d.path()).is_empty(), "check wrote {:?}", files_in(d.path()));
}

#[test]
fn a_mass_in_tonnes_and_a_damping_in_kn_are_warned() {
    let d = tempdir();
    let ice3 = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/configs/ice3.toml")).unwrap();
    let line = ice3.lines().find(|l| l.starts_with("m_c =")).unwrap();
    let tonnes = write_file(d.path(), "ice3-t.toml", &ice3.replace(line, "m_c = 49.0"));
    let o = run(&["check", tonnes.to_str().unwrap()], d.path());
    let out = stdout(&o);
    assert!(o.status.success(), "warnings are not errors: {}", stderr(&o));
    assert!(out.contains("ice3-t.toml: vehicle file, 3 warnings"), "{out}");
    assert!(out.contains("warning: vehicle.m_c = 49 kg looks like t typed for kg (49 t = 49000 kg"), "{out}");
    // The body bounce of the 1000 times lighter body: sqrt(1000) x 0.655 Hz = 20.7 Hz at the
    // least (the bogies' own stiffness raises it further).
    let bounce: f64 = out.split("body bounce ").nth(1).unwrap().split(' ').next().unwrap().parse().unwrap();
    assert!(bounce > 20.7, "{out}");
    assert!(out.contains(&format!("warning: body bounce {bounce:.2} Hz is outside the typical 0.4-2.5 Hz")), "{out}");
    let plan = "name = \"kn\"\ntrains = [\"ice3\"]\nmethod = \"grid\"\npoints = 3\n[vars.c1z]\nmin = 60\nmax = 100\n";
    let p = write_file(d.path(), "kn.toml", plan);
    let o = run(&["check", p.to_str().unwrap()], d.path());
    let out = stdout(&o);
    assert!(o.status.success());
    assert!(out.contains("kn.toml: sweep plan, 1 warning"), "{out}");
    assert!(out.contains("warning: vars.c1z = 60-100 N s/m looks like kN s/m typed for N s/m"), "{out}");
    assert!(out.contains("1 train x 1 speed x 1 track = 1 scenario x 3 designs = 3 cases"), "{out}");
}

#[test]
fn dry_run_prints_the_check_and_writes_nothing() {
    let d = tempdir();
    let plan = "name = \"kn\"\ntrains = [\"ice3\"]\nmethod = \"grid\"\npoints = 3\n[vars.c1z]\nmin = 60\nmax = 100\n";
    let p = write_file(d.path(), "kn.toml", plan);
    let check = stdout(&run(&["check", "kn.toml"], d.path()));
    let o = run(&["sweep", "kn.toml", "--dry-run", "--shard", "2/3"], d.path());
    assert!(o.status.success(), "{}", stderr(&o));
    let dry = stdout(&o);
    let no_estimate =
        |s: &str| s.lines().filter(|l| !l.trim_start().starts_with("estimate")).map(str::to_string).collect::<Vec<_>>();
    let (c, r) = (no_estimate(&check), no_estimate(&dry));
    assert_eq!(&r[..c.len()], &c[..], "the dry run prints the check's report");
    assert!(
        dry.contains("dry run: shard 2-of-3 would write case 1 to results/kn/shard-2-of-3; nothing written"),
        "{dry}"
    );
    assert_eq!(files_in(d.path()), vec!["kn.toml".to_string()]);
    drop(p);
}

/// A plan whose train is beyond the model's numerical range (every stiffness and damping 1e100
/// in its [vehicle] table, or in the train file it names): check refused it, but sweep
/// --dry-run printed "W_z centre NaN, 3 sigma wheel load / Q0 up to NaN" and exit code 0. Both
/// now give the same error, exit code 2, and print no report: the stiffness limit of
/// src/limits.rs (1e14 N/m), with the file, line and key of k1z.
#[test]
fn dry_run_of_a_plan_whose_train_is_not_finite_is_the_checks_error() {
    let d = tempdir();
    write_file(d.path(), "stiff.toml", &stiff_thalys());
    let vars = "[vars.c2z]\nmin = 1e100\nmax = 2e100\n";
    let table = "[vehicle]\nk1z = 1e100\nc1z = 1e100\nk2z = 1e100\nc2z = 1e100\n";
    write_file(
        d.path(),
        "table.toml",
        &format!("name = \"vt\"\ntrains = [\"thalys\"]\nmethod = \"grid\"\npoints = 3\n{table}{vars}"),
    );
    write_file(
        d.path(),
        "file.toml",
        &format!("name = \"vf\"\ntrains = [\"stiff.toml\"]\nmethod = \"grid\"\npoints = 3\n{vars}"),
    );
    let k1z = stiff_thalys().lines().position(|l| l.starts_with("k1z =")).unwrap() + 1;
    let limit = "= 1e100 N/m is not allowed: a stiffness > 0 and at most 1e14 N/m";
    for (plan, source) in [
        ("table.toml", "table.toml, line 6: vehicle.k1z (from the plan's [vehicle] table)".to_string()),
        ("file.toml", format!("file.toml, line 2: stiff.toml, line {k1z}: vehicle.k1z")),
    ] {
        let check = run(&["check", plan], d.path());
        let dry = run(&["sweep", plan, "--dry-run"], d.path());
        let want = format!("error: {source} {limit}\n");
        for o in [&check, &dry] {
            assert_eq!(o.status.code(), Some(2), "{plan}: {}", stdout(o));
            assert!(stderr(o).starts_with(&want), "{plan}: want {want}{}", stderr(o));
            assert!(stdout(o).is_empty(), "{plan}: {}", stdout(o));
        }
    }
    assert!(!d.path().join("results").exists());
}

/// The summary line counts what the report prints as `warning:`: a plan whose train notes
/// hold a warning (a bending frequency of 30 Hz, outside SPEC §9's 5-25 Hz) said "ok", and a
/// vehicle file counted its "note:" (the defaulted body length) as a warning.
#[test]
fn the_summary_counts_every_warning_line_and_no_note() {
    let d = tempdir();
    let thalys = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/configs/thalys.toml")).unwrap();
    write_file(d.path(), "flex30.toml", &format!("{thalys}\n[body_flex]\nbending_hz = 30\n"));
    let vars = "[vars.c2z]\nmin = 2e4\nmax = 8e4\n";
    write_file(
        d.path(),
        "file.toml",
        &format!("name = \"fw\"\ntrains = [\"flex30.toml\"]\nmethod = \"grid\"\npoints = 3\n{vars}"),
    );
    let table = "[body_flex]\nbending_hz = 30\nlength_m = 25.5\n";
    write_file(
        d.path(),
        "table.toml",
        &format!("name = \"ft\"\ntrains = [\"thalys\"]\nmethod = \"grid\"\npoints = 3\n{table}{vars}"),
    );
    // A plan with a range warning of its own besides the train's.
    write_file(
        d.path(),
        "both.toml",
        "name = \"fb\"\ntrains = [\"flex30.toml\"]\nmethod = \"grid\"\npoints = 3\n[vars.c1z]\nmin = 60\nmax = 100\n",
    );
    let warning_lines = |report: &str| report.lines().filter(|l| l.trim_start().starts_with("warning:")).count();
    for (file, kind, n) in [
        ("flex30.toml", "vehicle file", 1),
        ("file.toml", "sweep plan", 1),
        ("table.toml", "sweep plan", 1),
        ("both.toml", "sweep plan", 2),
    ] {
        let o = run(&["check", file], d.path());
        assert!(o.status.success(), "{file}: {}", stderr(&o));
        let out = stdout(&o);
        let words = if n == 1 { "1 warning".to_string() } else { format!("{n} warnings") };
        assert!(out.starts_with(&format!("{file}: {kind}, {words}\n")), "{file}: {out}");
        assert_eq!(warning_lines(&out), n, "{file}: {out}");
        assert!(out.contains("warning: body bending frequency 30 Hz lies outside the usual 5-25 Hz"), "{out}");
        if kind == "sweep plan" {
            // The dry run's summary says the same (its notes go to stderr).
            let dry = run(&["sweep", file, "--dry-run"], d.path());
            assert!(dry.status.success(), "{file}: {}", stderr(&dry));
            assert!(stdout(&dry).starts_with(&format!("{file}: {kind}, {words}\n")), "{file}: {}", stdout(&dry));
            assert_eq!(warning_lines(&stdout(&dry)) + warning_lines(&stderr(&dry)), n, "{file}");
        }
    }
}

#[test]
fn track_files_report_their_range_and_units() {
    let d = tempdir();
    // A two-row tabulated spectrum S = 1e-6 m^2/(rad/m) flat over Omega 0.01-10 rad/m (wavelengths
    // 0.628-628 m): over 1-150 m (Omega 0.0419-6.283) the variance is 1e-6 x 6.2413 = 6.24e-6 m^2,
    // rms 2.498 mm.
    let s = write_file(d.path(), "flat.csv", "# omega_unit = rad/m\n# sided = one\n0.01, 1e-6\n10, 1e-6\n");
    // A measured profile written in mm (a 3 mm sine as 3.0): rms 2.12 "m".
    let mut prof = String::from("distance_m,elevation_m\n");
    for i in 0..2001 {
        let x = i as f64 * 0.25;
        prof.push_str(&format!("{x},{}\n", 3.0 * (x * 0.5).sin()));
    }
    let p = write_file(d.path(), "mm.csv", &prof);
    let o = run(&["check", s.to_str().unwrap(), p.to_str().unwrap()], d.path());
    let out = stdout(&o);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(out.contains("flat.csv: tabulated track spectrum, ok"), "{out}");
    assert!(
        out.contains("covers the default wavelength band 1-150 m") && out.contains("profile rms 2.498 mm"),
        "{out}"
    );
    assert!(out.contains("mm.csv: measured track profile, 1 warning"), "{out}");
    assert!(out.contains("2001 points over 0-500 m") && out.contains("(values in mm typed for m?)"), "{out}");
}

#[test]
fn unreadable_files_are_errors_and_the_others_still_checked() {
    let d = tempdir();
    write_file(d.path(), "bad.toml", "[vehicle]\nm_c = -1\n");
    write_file(d.path(), "notes.txt", "hello");
    let thalys = concat!(env!("CARGO_MANIFEST_DIR"), "/configs/thalys.toml");
    let o = run(&["check", "missing.toml", "bad.toml", "notes.txt", thalys], d.path());
    assert_eq!(o.status.code(), Some(2));
    let err = stderr(&o);
    assert!(!err.contains("panicked"), "{err}");
    assert!(err.starts_with("error: cannot read missing.toml"), "{err}");
    assert!(err.contains("error: bad.toml, line 1: missing field `i_c`"), "{err}");
    assert!(err.contains("error: notes.txt: not a vehicle file"), "{err}");
    assert!(err.contains("3 of 4 files could not be checked"), "{err}");
    assert!(stdout(&o).contains("thalys.toml: vehicle file, ok"));
}

/// Audit finding: a plan with a `[vehicle]` table (README: it applies to the plan's trains) was
/// read as a vehicle file and refused ("unknown field `method`"); the plan's own keys decide.
#[test]
fn a_plan_with_a_vehicle_table_is_checked_as_a_plan() {
    let d = tempdir();
    let plan = "name = \"vp-ok\"\ntrains = [\"thalys\"]\nmethod = \"grid\"\npoints = 5\n[vehicle]\nk2s = 5e6\n[vars.c2z]\nmin = 10e3\nmax = 100e3\n";
    write_file(d.path(), "vp.toml", plan);
    let o = run(&["check", "vp.toml"], d.path());
    let (out, err) = (stdout(&o), stderr(&o));
    assert_eq!(o.status.code(), Some(0), "{err}");
    assert!(out.starts_with("vp.toml: sweep plan, "), "{out}");
    assert!(out.contains("1 train x 1 speed x 1 track = 1 scenario x 5 designs = 5 cases"), "{out}");
    // The [vehicle] table reached the train: its k2s = 5e6 N/m is below 10 x k2z, and the
    // train's line names the element.
    assert!(out.contains("warning: k2s = 5000000 N/m is below 10 x k2z"), "{out}");
    assert!(out.contains("suspension elements: secondary damper end stiffness k2s 5.000e6 N/m"), "{out}");
    assert!(!err.contains("unknown field"), "{err}");
    // A bad value in that table is the plan parser's error, with its line.
    write_file(d.path(), "vb.toml", &plan.replace("k2s = 5e6", "k2s = -5"));
    let o = run(&["check", "vb.toml"], d.path());
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("error: vb.toml, line 6: vehicle.k2s"), "{}", stderr(&o));
}

/// Audit finding: a .toml that is not valid TOML (or lacks a vehicle's fields) got a generic
/// "not a vehicle file ..." line; now the parser of the kind it was meant to be speaks, with
/// the file and line, as `analyze --config` and `sweep` do.
#[test]
fn a_broken_toml_gets_its_parsers_line_precise_error() {
    let d = tempdir();
    let thalys = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/configs/thalys.toml")).unwrap();
    let k1z = thalys.lines().position(|l| l.starts_with("k1z =")).unwrap();
    let lines: Vec<&str> = thalys.lines().collect();
    let mut syntax = lines.clone();
    let bad = lines[k1z].replacen("k1z = ", "k1z = 2 ", 1);
    syntax[k1z] = &bad;
    write_file(d.path(), "syntax.toml", &syntax.join("\n"));
    let mc = lines.iter().position(|l| l.starts_with("m_c =")).unwrap();
    let mut dup = lines.clone();
    dup.insert(mc + 1, "m_c = 1.0");
    write_file(d.path(), "dup.toml", &dup.join("\n"));
    write_file(d.path(), "empty.toml", "");
    let plan =
        "name = \"p\"\ntrains = [\"thalys\"]\nmethod = \"grid\"\npoints = 3 3\n[vars.c2z]\nmin = 1e4\nmax = 1e5\n";
    write_file(d.path(), "plan.toml", plan);
    let o = run(&["check", "syntax.toml", "dup.toml", "empty.toml", "plan.toml"], d.path());
    assert_eq!(o.status.code(), Some(2));
    let err = stderr(&o);
    assert!(!err.contains("not a vehicle file"), "{err}");
    assert!(err.contains(&format!("error: syntax.toml, line {}: ", k1z + 1)), "{err}");
    assert!(err.contains(&format!("error: dup.toml, line {}: duplicate key", mc + 2)), "{err}");
    assert!(err.contains("error: empty.toml: missing key `key` at the top level (before any [table])"), "{err}");
    assert!(err.contains("error: plan.toml, line 4: "), "{err}");
    assert!(err.contains("4 of 4 files could not be checked"), "{err}");
    assert!(stdout(&o).is_empty(), "{}", stdout(&o));
    // The same lines as analyze --config gives.
    let a = run(&["analyze", "--config", "dup.toml"], d.path());
    assert_eq!(a.status.code(), Some(2));
    assert!(err.contains(stderr(&a).lines().next().unwrap()), "{err}\n{}", stderr(&a));
}

/// Audit finding: check printed "W_z centre NaN", "body bounce inf Hz" and "rms inf mm" with
/// exit code 0 for inputs analyze and simulate refuse; such a file is an error, and the other
/// files are still checked. (A vehicle whose every stiffness and damping is 1e100 passed the
/// rate limit of 1e100 against its bogies' masses, yet its spectrum overflowed: check made the
/// non-finite figure an error; since the stiffness limit, 1e14 N/m, the file is refused with
/// the key's line before any figure is computed.)
#[test]
fn figures_that_are_not_finite_make_the_file_an_error() {
    let d = tempdir();
    write_file(d.path(), "stiff.toml", &stiff_thalys());
    let plan = "name = \"vp\"\ntrains = [\"thalys\"]\nmethod = \"grid\"\npoints = 3\n[vehicle]\nk1z = 1e100\nc1z = 1e100\nk2z = 1e100\nc2z = 1e100\n[vars.c2z]\nmin = 1e100\nmax = 2e100\n";
    write_file(d.path(), "plan.toml", plan);
    let good = concat!(env!("CARGO_MANIFEST_DIR"), "/configs/thalys.toml");
    let o = run(&["check", "stiff.toml", "plan.toml", good], d.path());
    assert_eq!(o.status.code(), Some(2));
    let (out, err) = (stdout(&o), stderr(&o));
    assert!(!err.contains("panicked"), "{err}");
    let k1z = stiff_thalys().lines().position(|l| l.starts_with("k1z =")).unwrap() + 1;
    let limit = "= 1e100 N/m is not allowed: a stiffness > 0 and at most 1e14 N/m";
    for want in [
        format!("error: stiff.toml, line {k1z}: vehicle.k1z {limit}\n"),
        format!("error: plan.toml, line 6: vehicle.k1z (from the plan's [vehicle] table) {limit}\n"),
    ] {
        assert!(err.contains(&want), "want {want}{err}");
    }
    assert!(err.contains("2 of 3 files could not be checked"), "{err}");
    // Only the good file is reported, and no figure of the others.
    assert!(out.starts_with(&format!("{good}: vehicle file, ok")), "{out}");
    assert!(!out.contains("NaN") && !out.contains("inf"), "{out}");
}

/// Masses, inertias and lengths of 1e300 (and a profile's elevation or distance of 1e300) passed
/// validation and came out as "the centre wz ... is NaN: ... an input lies beyond the model's
/// numerical range", naming no key: each is now refused with its file, line, key, value and the
/// limit of src/limits.rs, by check and by the commands alike, exit code 2.
#[test]
fn masses_inertias_lengths_and_profile_values_beyond_their_limits_name_the_key() {
    let d = tempdir();
    let thalys = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/configs/thalys.toml")).unwrap();
    let line_of = |text: &str, prefix: &str| text.lines().position(|l| l.starts_with(prefix)).unwrap() + 1;
    let mut cases = Vec::new();
    for (key, allowed) in [
        ("m_c", "kg is not allowed: a mass > 0 and at most 1e7 kg"),
        ("i_c", "kg m^2 is not allowed: an inertia > 0 and at most 1e10 kg m^2"),
        ("m_b", "kg is not allowed: a mass > 0 and at most 1e7 kg"),
        ("i_b", "kg m^2 is not allowed: an inertia > 0 and at most 1e10 kg m^2"),
        ("bogie_spacing_m", "m is not allowed: a length > 0 and at most 1000 m"),
        ("wheelbase_m", "m is not allowed: a length > 0 and at most 1000 m"),
    ] {
        let old = thalys.lines().find(|l| l.starts_with(&format!("{key} ="))).unwrap();
        let text = thalys.replace(old, &format!("{key} = 1e300"));
        let file = format!("{key}.toml");
        write_file(d.path(), &file, &text);
        cases.push((file.clone(), format!("{file}, line {}: vehicle.{key} = 1e300 {allowed}", line_of(&text, key))));
    }
    let text = thalys.replace("[vehicle]\n", "[vehicle]\nm_w = 1e300\n");
    write_file(d.path(), "m_w.toml", &text);
    cases.push((
        "m_w.toml".into(),
        format!(
            "m_w.toml, line {}: vehicle.m_w = 1e300 kg is not allowed: a mass > 0 and at most 1e7 kg",
            line_of(&text, "m_w")
        ),
    ));
    let text = format!("{thalys}\n[body_flex]\nbending_hz = 10\nlength_m = 1e300\n");
    write_file(d.path(), "long.toml", &text);
    cases.push((
        "long.toml".into(),
        format!(
            "long.toml, line {}: body_flex.length_m = 1e300 m is not allowed: a length > 0 and at most 1000 m",
            line_of(&text, "length_m")
        ),
    ));
    for (name, bad_row, what) in [
        ("elev.csv", "250,1e300", "elevation = 1e300 m is not allowed: an elevation between -1e4 and 1e4 m"),
        ("dist.csv", "1e300,0.001", "distance = 1e300 m is not allowed: a distance between -1e8 and 1e8 m"),
    ] {
        let mut prof = String::from("distance_m,elevation_m\n");
        for i in 0..1000 {
            prof.push_str(&format!("{},{}\n", i as f64 * 0.25, 1e-3 * (i as f64 * 0.1).sin()));
        }
        prof.push_str(bad_row);
        prof.push('\n');
        write_file(d.path(), name, &prof);
        cases.push((name.into(), format!("{name}, line 1002: {what}")));
    }
    let files: Vec<&str> = cases.iter().map(|(f, _)| f.as_str()).collect();
    let o = run(&[&["check"][..], &files].concat(), d.path());
    assert_eq!(o.status.code(), Some(2));
    let err = stderr(&o);
    for (_, want) in &cases {
        assert!(err.contains(&format!("error: {want}\n")), "want {want}\n{err}");
    }
    assert!(err.contains(&format!("{n} of {n} files could not be checked", n = cases.len())), "{err}");
    assert!(!err.contains("NaN") && !err.contains("not finite") && stdout(&o).is_empty(), "{err}");
    // The commands refuse the same inputs the same way, also from --set and the flags.
    for (args, want) in [
        (&["analyze", "--config", "m_c.toml"][..], cases[0].1.as_str()),
        (
            &["analyze", "--train", "thalys", "--set", "m_c=1e300"],
            "vehicle.m_c (from m_c=1e300) = 1e300 kg is not allowed: a mass > 0 and at most 1e7 kg",
        ),
        (
            &["analyze", "--train", "ice3", "--set", "i_b=1e300"],
            "vehicle.i_b (from i_b=1e300) = 1e300 kg m^2 is not allowed",
        ),
        (
            &["analyze", "--train", "thalys", "--bending-hz", "10", "--body-length-m", "1e300"],
            "--body-length-m = 1e300 m is not allowed: a length > 0 and at most 1000 m",
        ),
        (
            &["simulate", "--train", "thalys", "--input", "profile=elev.csv", "--duration", "1", "--out", "s"],
            cases[cases.len() - 2].1.as_str(),
        ),
    ] {
        let o = run(args, d.path());
        let err = stderr(&o);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {err}");
        assert!(err.contains(want) && !err.contains("not finite"), "{args:?}: want {want}\n{err}");
        assert!(o.stdout.is_empty(), "{args:?}");
    }
    assert!(!d.path().join("s").exists());
}

#[test]
fn a_plan_varying_the_bending_frequency_says_which_body_its_trains_were_checked_with() {
    // bending-speed.toml varies bending_hz over 6-16 Hz: its train is checked at the lowest.
    let o = crate::util::rideopt(&["check", "configs/sweeps/bending-speed.toml"]);
    assert!(o.status.success());
    let text = String::from_utf8(o.stdout).unwrap();
    assert!(text.contains("1-150 m, flexible body f_b 6 Hz: W_z centre"), "{text}");
    // A rigid train file says nothing of a body.
    let o = crate::util::rideopt(&["check", "configs/thalys.toml"]);
    assert!(!String::from_utf8(o.stdout).unwrap().contains("flexible body"));
}

/// configs/thalys.toml with every stiffness and damping 1e100: within the rate limit of 1e100
/// against its bogies' masses, yet beyond the model's numerical range.
fn stiff_thalys() -> String {
    let thalys = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/configs/thalys.toml")).unwrap();
    let mut stiff = thalys.clone();
    for key in ["k1z", "c1z", "k2z", "c2z"] {
        let line = thalys.lines().find(|l| l.starts_with(&format!("{key} ="))).unwrap();
        stiff = stiff.replace(line, &format!("{key} = 1e100"));
    }
    stiff
}

/// A range written in kN s/m (10 to 100 for ICE 3's c1z of 54000 N s/m, SPEC §1.1) is refused with the
/// range, its unit and what it would be in SI units; the plan's file is named once.
#[test]
fn a_range_in_kilo_units_is_refused_with_its_si_reading() {
    let d = tempdir();
    write_file(
        d.path(),
        "kn.toml",
        "name = \"kn\"\ntrains = [\"ice3\"]\nmethod = \"grid\"\npoints = 3\n[vars.c1z]\nmin = 10\nmax = 100\n",
    );
    for args in [&["check", "kn.toml"][..], &["sweep", "kn.toml", "--dry-run"]] {
        let o = run(args, d.path());
        assert_eq!(o.status.code(), Some(2), "{args:?}");
        let want = "error: kn.toml, line 5: vars.c1z = 10 to 100 N s/m is not allowed: a range within \
                    0.001x-1000x the baseline of train ice3 (54000 N s/m); values are in SI units (N s/m): \
                    10000 to 100000 N s/m would be 0.19x-1.9x\n";
        assert!(stderr(&o).starts_with(want), "{args:?}: {}", stderr(&o));
    }
    assert_eq!(files_in(d.path()), vec!["kn.toml".to_string()]);
}

#[test]
fn a_plan_too_big_to_sample_is_checked_without_its_cost_estimate() {
    // An LHS of 2^32 - 1 points (the documented maximum) draws 16 GiB of permutations before its
    // first case: `check` took minutes, or panicked under a memory limit, to time its sample.
    let t = tempdir();
    let plan = "name = \"big\"\ntrains = [\"thalys\"]\nmethod = \"lhs\"\npoints = 4294967295\n\
                [vars.c2z]\nmin = 20e3\nmax = 80e3\n";
    write_file(t.path(), "big.toml", plan);
    let o = run(&["check", "big.toml"], t.path());
    let out = stdout(&o);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(out.contains("4294967295 cases") && !out.contains("  estimate:"), "{out}");
    assert!(
        out.contains("note: no cost estimate: the sweep needs about 16.0 GiB of memory")
            && out.contains("--dry-run --max-memory 17G --max-disk 4T"),
        "{out}"
    );
    // The limits it names admit the plan (the hint lacked --max-disk, and its command was refused):
    // the dry run's own budget check, stopped before it samples (16 GiB) by a smaller --max-memory.
    let o = run(&["sweep", "big.toml", "--dry-run", "--max-memory", "16G", "--max-disk", "4T"], t.path());
    let err = stderr(&o);
    assert!(err.contains("more than the limit of 16.0 GiB") && err.contains("--max-memory 17G"), "{err}");
    assert!(!err.contains("--max-disk"), "the disk limit it names is enough: {err}");
}
