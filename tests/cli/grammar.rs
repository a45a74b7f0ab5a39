//! Issue 12's one command-line grammar, through the binary: `LO,HI` pairs on every command
//! (and in the help's defaults), negative numbers read as values and refused by the check that
//! names the flag, `all` offered only where it works, one seed flag name per meaning (the old
//! `--seed` still accepted, hidden), the same value lists on `optimize` and `table`, and the
//! closed sets listed by clap.

use crate::util::{ok, read, read_json, rideopt, run, tempdir, without_wall_time};

/// The help text of `rideopt <cmd> --help` (`cmd` empty: the top level).
fn help(cmd: &[&str]) -> String {
    let mut args = cmd.to_vec();
    args.push("--help");
    let o = rideopt(&args);
    assert!(o.status.success(), "{args:?}");
    String::from_utf8(o.stdout).unwrap()
}

const COMMANDS: [&[&str]; 6] = [&["optimize"], &["analyze"], &["simulate"], &["table"], &["sweep"], &["merge"]];

#[test]
fn pairs_are_lo_hi_everywhere_and_so_are_the_help_defaults() {
    for cmd in COMMANDS {
        let h = help(cmd);
        // No default is shown as space-separated numbers ("[default: 1 150]").
        for line in h.lines().filter(|l| l.contains("[default: ")) {
            let d = line.split("[default: ").nth(1).unwrap();
            assert!(!d.trim_end_matches(']').contains(' '), "{cmd:?}: {line}");
        }
        for flag in ["--wavelength-m", "--bounds"] {
            if let Some(line) = h.lines().find(|l| l.trim_start().starts_with(flag)) {
                assert!(line.contains(&format!("{flag} <LO,HI>")) && !line.contains("..."), "{cmd:?}: {line}");
            }
        }
    }
    assert!(help(&["analyze"]).contains("[default: 1,150]"));
    assert!(help(&["table"]).contains("[default: 1,150]"));
    // The pairs parse on every command that takes them.
    let d = tempdir();
    ok(&run(&["analyze", "--train", "thalys", "--wavelength-m", "2,120", "--json"], d.path()));
    let fast = ["--vars", "c2z", "--starts", "1", "--quiet", "--bounds", "0.5,2", "--wavelength-m", "1,150"];
    let mut opt = vec!["--train", "thalys", "--out", "o", "--json"];
    opt.extend(fast);
    ok(&run(&opt, d.path()));
    let mut table = vec!["table", "--trains", "thalys", "--speeds-kmh", "300", "--tracks", "german-low", "--out", "t"];
    table.extend(fast);
    ok(&run(&table, d.path()));
    let sim = ["simulate", "--train", "thalys", "--input", "track", "--duration", "1", "--wavelength-m", "2,100"];
    let mut sim = sim.to_vec();
    sim.extend(["--out", "s"]);
    ok(&run(&sim, d.path()));
    // A pair that is not two numbers is refused with the flag's name.
    let o = run(&["analyze", "--train", "thalys", "--wavelength-m", "1,150,300"], d.path());
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).starts_with("error: --wavelength-m takes two numbers LO,HI"));
}

#[test]
fn negative_numbers_are_values_refused_by_their_own_check() {
    let d = tempdir();
    let cases: &[(&[&str], &str)] = &[
        (&["analyze", "--train", "thalys", "--speed-kmh", "-50"], "--speed-kmh = -50 is not allowed"),
        (&["--train", "thalys", "--speed-kmh", "-50", "--quiet"], "--speed-kmh = -50 is not allowed"),
        (&["simulate", "--train", "thalys", "--input", "track", "--speed-kmh", "-50"], "--speed-kmh = -50"),
        (&["--train", "thalys", "--speeds-kmh", "-50,300", "--quiet"], "--speeds-kmh contains -50"),
        (&["table", "--trains", "thalys", "--speeds-kmh", "300,-50", "--quiet"], "--speeds-kmh contains -50"),
        (&["--train", "thalys", "--bounds", "-1,2", "--quiet"], "0 < LO < HI"),
        (&["table", "--bounds", "-1,2", "--quiet"], "0 < LO < HI"),
        (&["analyze", "--train", "thalys", "--wavelength-m", "-1,150"], "wavelength"),
        (&["simulate", "--train", "thalys", "--input", "sine", "--duration", "-3"], "duration"),
        (&["analyze", "--train", "thalys", "--bending-hz", "-3"], "--bending-hz = -3"),
        (&["--train", "thalys", "--starts", "-1", "--quiet"], "invalid value '-1' for '--starts"),
    ];
    for (args, want) in cases {
        let o = run(args, d.path());
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {err}");
        assert!(err.starts_with("error: ") && err.contains(want), "{args:?}: {err}");
        assert!(!err.contains("unexpected argument"), "{args:?} read a number as a flag: {err}");
    }
}

#[test]
fn all_is_offered_only_where_it_works() {
    for cmd in [&["analyze"][..], &["simulate", "--input", "step"]] {
        let h = help(&cmd[..1]);
        let values = h.split("--train <TRAIN>").nth(1).unwrap().split("--config").next().unwrap();
        assert!(values.contains("thalys") && !values.contains("all"), "{cmd:?}: {values}");
        let mut args = cmd.to_vec();
        args.extend(["--train", "all"]);
        let o = rideopt(&args);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2));
        assert!(
            err.contains("invalid value 'all' for '--train") && err.contains("thalys, ice3, crh2, manchester"),
            "{err}"
        );
    }
    let h = help(&["optimize"]);
    let values = h.split("--train <TRAIN>").nth(1).unwrap().split("--config").next().unwrap();
    assert!(values.contains("all") && values.contains("manchester"), "{values}");
    assert!(help(&["table"]).contains("--trains <all|K1,K2,..>"));
}

#[test]
fn one_seed_flag_per_meaning_and_the_old_name_still_works() {
    let d = tempdir();
    // simulate: --input-seed (the input's seed); --seed is the older, hidden name.
    let h = help(&["simulate"]);
    assert!(h.contains("--input-seed <N>") && !h.contains("--seed"), "{h}");
    let sim = |out: &str, flag: &str| {
        let args = ["simulate", "--train", "crh2", "--input", "random", flag, "42", "--duration", "2", "--out", out];
        ok(&run(&args, d.path()));
        read(&d.path().join(out).join("history.csv"))
    };
    let new = sim("a", "--input-seed");
    assert_eq!(new, sim("b", "--seed"));
    let zero = ["simulate", "--train", "crh2", "--input", "random", "--duration", "2", "--out", "c"];
    ok(&run(&zero, d.path()));
    assert_ne!(new, read(&d.path().join("c/history.csv")), "the seed must change the input");
    // optimize and table: --start-seed (the start points); --input-seed (the time-domain input).
    for cmd in [&["optimize"][..], &["table"]] {
        let h = help(cmd);
        assert!(h.contains("--start-seed <N>") && !h.contains("--seed "), "{cmd:?}: {h}");
    }
    assert!(help(&["optimize"]).contains("--input-seed <N>"));
    let opt = |out: &str, flag: &str| {
        let args =
            ["--train", "ice3", "--vars", "c1z,c2z", "--starts", "3", flag, "7", "--json", "--quiet", "--out", out];
        without_wall_time(read_json(&d.path().join({
            ok(&run(&args, d.path()));
            format!("{out}/summary.json")
        })))
    };
    let a = opt("o1", "--start-seed");
    assert_eq!(a, opt("o2", "--seed"));
    assert_eq!(a["options"]["seed"], 7);
}

#[test]
fn value_lists_and_closed_sets_read_the_same_on_every_command() {
    let (o, t) = (help(&["optimize"]), help(&["table"]));
    for flag in ["--speeds-kmh <V1,V2,..>", "--tracks <T1,T2,..>", "--vars <VARS>", "--point <POINT>"] {
        assert!(o.contains(flag) && t.contains(flag), "{flag}");
    }
    for h in [&o, &t] {
        for v in ["wz-seed", "iso2631", "a-rms", "centre", "front", "rear", "k1z", "c2z", "wk", "wb"] {
            assert!(h.contains(&format!("- {v}:")), "possible value {v} not listed");
        }
    }
    assert!(o.contains("- mean:") && o.contains("- sine:") && o.contains("- track:"));
    // Names are matched without regard to case; `center` is the American spelling of centre.
    let d = tempdir();
    let base = ["--train", "ice3", "--vars", "C2Z", "--starts", "1", "--json", "--quiet"];
    for (out, point) in [("p1", "CENTRE"), ("p2", "center")] {
        let mut args = base.to_vec();
        args.extend(["--point", point, "--objective", "WZ", "--out", out]);
        ok(&run(&args, d.path()));
        let s = read_json(&d.path().join(out).join("summary.json"));
        assert_eq!((s["point"].as_str(), s["objective"].as_str()), (Some("centre"), Some("wz")));
    }
    // The same lists on optimize and table.
    let list = ["--speeds-kmh", "250,300", "--tracks", "german-low,german-high"];
    let mut args = base.to_vec();
    args.extend(list);
    args.extend(["--out", "l1"]);
    ok(&run(&args, d.path()));
    let s = read_json(&d.path().join("l1/summary.json"));
    assert_eq!(s["per_condition"].as_array().unwrap().len(), 4);
    let mut table = vec!["table", "--trains", "ice3", "--vars", "c2z", "--starts", "1", "--quiet", "--out", "l2"];
    table.extend(list);
    ok(&run(&table, d.path()));
    let rows = std::fs::read_to_string(d.path().join("l2/table.csv")).unwrap();
    assert_eq!(rows.lines().count(), 5, "{rows}");
}

#[test]
fn set_and_c2r_read_the_same_on_every_command() {
    // --set KEY=VALUE on every command that builds a vehicle, shown the same way.
    for cmd in [&["analyze"][..], &["optimize"], &["simulate"], &["table"]] {
        let h = help(cmd);
        assert!(h.contains("--set <KEY=VALUE>"), "{cmd:?}: {h}");
    }
    // A negative value is a value, refused by the key's own check (not read as a flag).
    for cmd in [
        &["analyze", "--train", "thalys"][..],
        &["--train", "thalys", "--quiet"],
        &["table", "--trains", "thalys", "--quiet"],
    ] {
        let o = run(&[cmd, &["--set", "k2s=-5e6"]].concat(), tempdir().path());
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{cmd:?}: {err}");
        assert!(err.contains("k2s") && !err.contains("unexpected argument"), "{cmd:?}: {err}");
    }
    // c2r is one of the closed set of --vars on optimize and table, and works on both.
    for cmd in [&["optimize"][..], &["table"]] {
        assert!(help(cmd).contains("- c2r:"), "{cmd:?}");
    }
    let d = tempdir();
    let air = ["--set", "k2r=1.5e6", "--set", "c2r=60e3", "--vars", "c2z,c2r", "--starts", "1", "--quiet"];
    ok(&run(&[&["--train", "thalys", "--out", "o"][..], &air].concat(), d.path()));
    let table = ["table", "--trains", "thalys", "--speeds-kmh", "300", "--tracks", "german-low", "--out", "t"];
    ok(&run(&[&table[..], &air].concat(), d.path()));
    let csv = std::fs::read_to_string(d.path().join("t/table.csv")).unwrap();
    assert!(csv.lines().next().unwrap().contains("c2r_optimal_n_s_per_m"), "{csv}");
}
