//! Issue 12's naming scheme of the output columns, through the binary: every CSV the commands
//! write (cases.csv, best.csv, pareto.csv, history.csv, psd.csv, table.csv, convergence.csv) has one header line
//! and no comment lines (so `pd.read_csv` needs no options), every name is built as
//! `QUANTITY[_WEIGHTING][_STATISTIC][_LOCATION][_UNIT]` with the unit in the name of every
//! dimensioned column, and a quantity has one name in every file and in the constraints.

use crate::util::{ok, read_json, run, tempdir, write_file};
use std::path::Path;

/// The header of a CSV file, after checking it is one header line and rows of as many fields,
/// no comment lines.
fn header(path: &Path) -> Vec<String> {
    let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    assert!(!text.lines().any(|l| l.starts_with('#')), "{}: a comment line", path.display());
    let mut lines = text.lines();
    let head: Vec<String> = lines.next().unwrap().split(',').map(str::to_string).collect();
    for (i, l) in lines.enumerate() {
        assert_eq!(l.split(',').count(), head.len(), "{} line {}: {l}", path.display(), i + 2);
    }
    head
}

/// Columns without a unit: names, ids, flags, and the dimensionless quantities.
fn dimensionless(c: &str) -> bool {
    ["case_id", "train", "track", "status", "point", "rank", "active", "feasible", "start", "evaluation"].contains(&c)
        || c.starts_with("wz")
        || c.starts_with("wheel_load_ratio")
}

const UNITS: [&str; 14] = [
    "_m",
    "_rad",
    "_s",
    "_n",
    "_hz",
    "_kmh",
    "_pct",
    "_m_s2",
    "_n_per_m",
    "_n_s_per_m",
    "_m_per_m",
    "_m_s2_per_m",
    "_m2_per_hz",
    "_m2_s4_per_hz",
];

fn check_scheme(file: &str, cols: &[String]) {
    for c in cols {
        assert!(c.chars().all(|ch| ch.is_ascii_lowercase() || ch.is_ascii_digit() || ch == '_'), "{file}: {c}");
        assert!(dimensionless(c) || UNITS.iter().any(|u| c.ends_with(u)), "{file}: {c} carries no unit");
        // One name per quantity: strokes and wheel loads always spelled out.
        for old in ["sec_", "prim_", "pri_", "h_", "g_", "max_"] {
            assert!(!c.starts_with(old), "{file}: {c} uses a name of before issue 12");
        }
    }
}

const PLAN: &str = r#"
name = "cols"
trains = ["thalys"]
method = "grid"
points = 2
[vars.c1z]
min = 20e3
max = 80e3
[vars.k2z]
min = 1.2e6
max = 4.9e6
"#;

#[test]
fn every_csv_follows_the_one_naming_scheme() {
    let d = tempdir();
    let dir = d.path();
    ok(&run(&["analyze", "--train", "thalys", "--psd-csv", "psd.csv"], dir));
    let sim = ["simulate", "--train", "thalys", "--input", "sine", "--duration", "1", "--bending-hz", "10"];
    ok(&run(&[&sim[..], &["--out", "sim"]].concat(), dir));
    write_file(dir, "plan.toml", PLAN);
    ok(&run(&["sweep", "plan.toml", "--out", "sw", "--quiet"], dir));
    let table = ["table", "--trains", "thalys", "--speeds-kmh", "300", "--tracks", "german-low", "--starts", "1"];
    ok(&run(&[&table[..], &["--constrained", "--quiet", "--out", "tab"]].concat(), dir));
    ok(&run(&["--train", "thalys", "--vars", "c2z", "--starts", "1", "--quiet", "--out", "opt"], dir));
    let iso = ["--train", "thalys", "--vars", "c2z", "--starts", "1", "--objective", "iso2631", "--point", "max"];
    ok(&run(&[&iso[..], &["--quiet", "--out", "iso"]].concat(), dir));
    let files = [
        "psd.csv",
        "sim/history.csv",
        "sw/cases.csv",
        "sw/best.csv",
        "sw/pareto.csv",
        "tab/table.csv",
        "opt/convergence.csv",
        "iso/convergence.csv",
    ];
    let heads: Vec<Vec<String>> = files.iter().map(|f| header(&dir.join(f))).collect();
    for (f, h) in files.iter().zip(&heads) {
        check_scheme(f, h);
    }
    let has = |k: usize, c: &str| assert!(heads[k].iter().any(|x| x == c), "{}: no {c} in {:?}", files[k], heads[k]);
    // The secondary stroke at the front bogie: instantaneous, rms, per unit track amplitude.
    has(1, "secondary_stroke_front_m");
    has(2, "secondary_stroke_rms_front_m");
    has(0, "secondary_stroke_frf_front_m_per_m");
    has(1, "primary_stroke_1_m");
    has(2, "primary_stroke_rms_1_m");
    has(0, "primary_stroke_frf_1_m_per_m");
    has(1, "primary_force_1_n");
    has(0, "primary_force_frf_1_n_per_m");
    has(2, "wheel_load_ratio_3sigma_1");
    has(1, "acc_centre_m_s2");
    has(1, "acc_front_end_m_s2");
    has(0, "acc_frf_centre_m_s2_per_m");
    has(0, "acc_bv_psd_centre_m2_s4_per_hz");
    has(2, "aw_wk_front_m_s2");
    has(2, "wz_centre");
    for k in [2, 3, 4] {
        has(k, "c1z_n_s_per_m");
        has(k, "k2z_n_per_m");
    }
    has(3, "secondary_stroke_rms_max_m");
    has(5, "c1z_optimal_n_s_per_m");
    has(5, "wz_optimal_centre");
    // convergence.csv: the objective named as table.csv names it, with its unit.
    has(6, "wz_best_centre");
    has(7, "aw_wk_best_max_m_s2");
    // The constraints are the same quantities, named as the columns without location and unit.
    let t = read_json(&dir.join("tab/table.json"));
    let names: Vec<&str> =
        t["settings"]["constraints"].as_array().unwrap().iter().map(|c| c.as_str().unwrap()).collect();
    assert_eq!(
        names,
        [
            "secondary_stroke_rms<=baseline",
            "primary_stroke_rms<=baseline",
            "wheel_load_ratio_3sigma<=baseline",
            "body_bounce_hz>=0.5"
        ]
    );
    // The manifest's units describe the new names.
    let m = read_json(&dir.join("sw/manifest.json"));
    assert!(m["units"]["secondary_stroke_rms_*_m, primary_stroke_rms_*_m"].is_string(), "{}", m["units"]);
    assert_eq!(m["format"], 2);
}

#[test]
fn a_folder_of_the_old_column_format_is_not_resumed() {
    let d = tempdir();
    write_file(d.path(), "plan.toml", PLAN);
    ok(&run(&["sweep", "plan.toml", "--out", "sw", "--quiet"], d.path()));
    let m = d.path().join("sw/manifest.json");
    let text = std::fs::read_to_string(&m).unwrap().replace("\"format\": 2", "\"format\": 1");
    std::fs::write(&m, text).unwrap();
    let o = run(&["sweep", "plan.toml", "--out", "sw", "--quiet"], d.path());
    assert_eq!(o.status.code(), Some(2));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("(format 1)") && err.contains("(format 2)"), "{err}");
}
