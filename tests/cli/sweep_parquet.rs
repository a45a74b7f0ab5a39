//! Integration tests of Parquet sweeps, `--columns`, Saltelli plans and the cluster examples
//! through the real binary: a Parquet sweep killed with SIGKILL at random moments and resumed
//! gives exactly the dataset of an uninterrupted run; shards merge into the full sweep; the
//! Parquet rows are the CSV rows; `--columns` keeps the named outputs in both formats; a
//! Saltelli plan writes sensitivity.csv and survives shards, merge and resume; changed plans and
//! bad plans are refused with exit code 2; a damaged dataset is refused and recovers once its
//! damaged parts are removed; the cluster examples run one shard each.

use crate::util::{bin, ok, read, run, stderr, write_file};
use rideopt::sweep::dataset::{read_part, Values};
use std::collections::BTreeMap;
use std::path::Path;
use std::process::Stdio;
use std::time::Instant;

/// About 4·10^4 cases (200 x 200 grid), written in parts of 1000.
const BIG: &str = r#"
name = "big"
trains = ["ice3"]
method = "grid"
points = 200
[vars.c1z]
min = 10e3
max = 100e3
[vars.c2z]
min = 10e3
max = 100e3
"#;

/// Two trains, two speeds, three variables (Sobol).
const SMALL: &str = r#"
name = "small"
trains = ["thalys", "crh2"]
method = "sobol"
points = 128
[vars.k2z]
min = 0.15e6
max = 3e6
[vars.c1z]
min = 10e3
max = 80e3
scale = "linear"
[vars.c2z]
min = 10e3
max = 150e3
[scenario]
speeds_kmh = [200, 300]
points = ["centre", "max"]
"#;

/// A Saltelli plan: N = 64 over three variables, two scenarios (2 x 64 x 5 cases).
const SALTELLI: &str = r#"
name = "sens"
trains = ["thalys"]
method = "saltelli"
points = 64
seed = 5
[vars.k2z]
min = 0.3e6
max = 2e6
[vars.c2z]
min = 10e3
max = 150e3
[vars.k1z]
min = 0.5e6
max = 3e6
[scenario]
speeds_kmh = [250, 300]
"#;

/// The part files of a dataset folder, sorted.
fn part_files(cases: &Path) -> Vec<String> {
    let mut v: Vec<String> =
        std::fs::read_dir(cases).unwrap().map(|e| e.unwrap().file_name().to_string_lossy().into_owned()).collect();
    v.sort();
    v
}

/// A column's values as comparable text: floats by their bits (NaN-safe), nulls as "null".
fn cells(v: &Values) -> Vec<String> {
    match v {
        Values::Int64(x) => x.iter().map(|i| i.to_string()).collect(),
        Values::Double(x) => x.iter().map(|f| f.map_or("null".into(), |f| format!("{:x}", f.to_bits()))).collect(),
        Values::Text(x) => x.clone(),
    }
}

/// Every row of a dataset folder by case id (each id once: a repeated id fails), as the
/// column names and the cells of each row.
fn dataset_rows(cases: &Path) -> (Vec<String>, BTreeMap<i64, Vec<String>>) {
    let mut names = Vec::new();
    let mut rows = BTreeMap::new();
    for f in part_files(cases) {
        assert!(f.starts_with("part-") && f.ends_with(".parquet"), "{f} left in {}", cases.display());
        let p = read_part(std::fs::File::open(cases.join(&f)).unwrap(), None, &f).unwrap();
        names = p.columns.clone();
        let cols: Vec<Vec<String>> = p.values.iter().map(|(_, v)| cells(v)).collect();
        let Some(Values::Int64(ids)) = p.get("case_id") else { panic!("{f}: no case_id") };
        assert_eq!((ids[0] as u64, *ids.last().unwrap() as u64 + 1), (p.cases.start, p.cases.end), "{f}");
        for (i, &id) in ids.iter().enumerate() {
            let row = cols.iter().map(|c| c[i].clone()).collect();
            assert!(rows.insert(id, row).is_none(), "case {id} twice");
        }
    }
    (names, rows)
}

/// The rows of a cases.csv in the form of [`dataset_rows`] (floats parsed, empty fields null).
fn csv_rows(path: &Path) -> (Vec<String>, BTreeMap<i64, Vec<String>>) {
    let text = String::from_utf8(read(path)).unwrap();
    let mut lines = text.lines();
    let names: Vec<String> = lines.next().unwrap().split(',').map(String::from).collect();
    let text_cols = ["train", "track", "status"];
    let rows = lines
        .map(|l| {
            let f: Vec<&str> = l.split(',').collect();
            let cells = f
                .iter()
                .zip(&names)
                .map(|(x, n)| match (n.as_str(), *x) {
                    ("case_id", x) => x.to_string(),
                    (n, x) if text_cols.contains(&n) => x.to_string(),
                    (_, "") => "null".to_string(),
                    (_, x) => format!("{:x}", x.parse::<f64>().unwrap().to_bits()),
                })
                .collect();
            (f[0].parse().unwrap(), cells)
        })
        .collect();
    (names, rows)
}

#[test]
fn killed_parquet_sweep_resumes_to_the_uninterrupted_dataset() {
    let t = tempfile::tempdir().unwrap();
    let plan = write_file(t.path(), "big.toml", BIG);
    let plan = plan.to_str().unwrap();
    let args = |out: &str| {
        ["sweep", plan, "--out", out, "--quiet", "--format", "parquet", "--batch-rows", "1000"].map(String::from)
    };
    let start = Instant::now();
    ok(&run(&args("full").each_ref().map(String::as_str), t.path()));
    let full_time = start.elapsed();
    let full = t.path().join("full/cases");
    let names = part_files(&full);
    assert_eq!(names.len(), 40);
    // Kill at random moments (seeded) within the time a whole run takes, resuming each time.
    let mut rng = rideopt::rng::SplitMix64::new(14);
    let cases = t.path().join("killed/cases");
    let mut kills = 0;
    for _ in 0..4 {
        let mut child = bin().args(args("killed")).current_dir(t.path()).stderr(Stdio::null()).spawn().unwrap();
        let wait = full_time.mul_f64(0.15 + 0.5 * rng.next_f64());
        std::thread::sleep(wait);
        child.kill().unwrap(); // SIGKILL
        child.wait().unwrap();
        kills += 1;
        // Only whole parts (and at most one temporary file) are left.
        let left = part_files(&cases);
        assert!(left.iter().filter(|n| n.ends_with(".tmp")).count() <= 1, "{left:?}");
        for n in left.iter().filter(|n| n.ends_with(".parquet")) {
            assert_eq!(read(&cases.join(n)), read(&full.join(n)), "{n} differs from the uninterrupted run's");
        }
    }
    assert_eq!(kills, 4);
    let err = ok(&run(&args("killed").each_ref().map(String::as_str), t.path()));
    assert!(err.contains("resuming after") || err.contains("nothing to do"), "{err}");
    assert_eq!(part_files(&cases), names, "the same parts");
    for n in &names {
        assert_eq!(read(&cases.join(n)), read(&full.join(n)), "{n}");
    }
    let (_, a) = dataset_rows(&full);
    let (_, b) = dataset_rows(&cases);
    assert_eq!(a.len(), 200 * 200);
    assert!(a.keys().copied().eq(0..200 * 200), "every id once");
    assert_eq!(a, b, "same rows by case id");
    for f in ["best.csv", "pareto.csv"] {
        assert_eq!(read(&t.path().join("killed").join(f)), read(&t.path().join("full").join(f)), "{f}");
    }
}

#[test]
fn parquet_shards_merge_into_the_full_sweep_and_hold_the_csv_rows() {
    let t = tempfile::tempdir().unwrap();
    let plan = write_file(t.path(), "small.toml", SMALL);
    let plan = plan.to_str().unwrap();
    ok(&run(&["sweep", plan, "--out", "csv", "--quiet"], t.path()));
    ok(&run(&["sweep", plan, "--out", "full", "--quiet", "--format", "parquet", "--batch-rows", "100"], t.path()));
    for i in 1..=3 {
        let sh = format!("{i}/3");
        ok(&run(&["sweep", plan, "--shard", &sh, "--quiet", "--format", "parquet", "--batch-rows", "77"], t.path()));
    }
    let shard = |i: u32| format!("results/small/shard-{i}-of-3");
    let out = run(&["merge", &shard(1), &shard(3), "--out", "m"], t.path());
    assert_eq!(out.status.code(), Some(2));
    assert!(stderr(&out).contains("missing") && !t.path().join("m/cases").exists());
    // A CSV shard does not join Parquet shards.
    ok(&run(&["sweep", plan, "--shard", "2/3", "--out", "csv2", "--quiet"], t.path()));
    let out = run(&["merge", &shard(1), "csv2", &shard(3), "--out", "m"], t.path());
    assert_eq!(out.status.code(), Some(2));
    let err = stderr(&out);
    assert!(err.contains("csv2 holds cases.csv with 36 columns") && err.contains("Parquet dataset"), "{err}");
    assert!(err.contains("(the shards of one sweep have one --format and --columns)"), "{err}");
    ok(&run(&["merge", &shard(3), &shard(1), &shard(2), "--quiet"], t.path()));
    let merged = t.path().join("results/small");
    let (names, rows) = dataset_rows(&merged.join("cases"));
    assert_eq!(rows.len(), 4 * 128);
    assert_eq!(dataset_rows(&t.path().join("full/cases")), (names.clone(), rows.clone()), "merged = full");
    assert_eq!(csv_rows(&t.path().join("csv/cases.csv")), (names, rows), "the Parquet rows are the CSV rows");
    for f in ["best.csv", "pareto.csv"] {
        assert_eq!(read(&merged.join(f)), read(&t.path().join("csv").join(f)), "{f}");
    }
    let manifest = String::from_utf8(read(&merged.join("manifest.json"))).unwrap();
    assert!(manifest.contains("\"cases_format\": \"parquet\"") && manifest.contains("\"status\": \"complete\""));
    // The merged folder is a complete sweep: rerunning it finds nothing to do.
    let err = ok(&run(&["sweep", plan, "--quiet", "--format", "parquet"], t.path()));
    assert!(err.contains("nothing to do: all"), "{err}");
}

#[test]
fn columns_keeps_the_named_outputs_in_both_formats() {
    let t = tempfile::tempdir().unwrap();
    let plan = write_file(t.path(), "small.toml", SMALL);
    let plan = plan.to_str().unwrap();
    ok(&run(&["sweep", plan, "--out", "all", "--quiet"], t.path()));
    let keep = "aw_wk_centre_m_s2,wz_front,status";
    let err = ok(&run(&["sweep", plan, "--out", "c", "--quiet", "--columns", keep], t.path()));
    // The objective at centre and max (wz at all three points) and the strokes stay.
    assert!(
        err.contains("also keeping wz_centre, wz_rear, secondary_stroke_rms_front_m, secondary_stroke_rms_rear_m"),
        "{err}"
    );
    ok(&run(&["sweep", plan, "--out", "p", "--quiet", "--columns", keep, "--format", "parquet"], t.path()));
    let want = "case_id,train,speed_kmh,track,c1z_n_s_per_m,k2z_n_per_m,c2z_n_s_per_m,wz_centre,status,\
                aw_wk_centre_m_s2,wz_front,wz_rear,secondary_stroke_rms_front_m,secondary_stroke_rms_rear_m";
    let (names, rows) = csv_rows(&t.path().join("c/cases.csv"));
    assert_eq!(names.join(","), want);
    assert_eq!(dataset_rows(&t.path().join("p/cases")), (names.clone(), rows.clone()));
    // The kept columns hold the full run's values.
    let (all_names, all_rows) = csv_rows(&t.path().join("all/cases.csv"));
    let pick: Vec<usize> = names.iter().map(|n| all_names.iter().position(|a| a == n).unwrap()).collect();
    for (id, row) in &rows {
        let full: Vec<String> = pick.iter().map(|&k| all_rows[id][k].clone()).collect();
        assert_eq!(row, &full, "case {id}");
    }
    for f in ["best.csv", "pareto.csv"] {
        assert_eq!(read(&t.path().join("c").join(f)), read(&t.path().join("all").join(f)), "{f}");
    }
    // Resuming with other columns or another format is refused, naming the flags that continue
    // the folder; those flags do continue it.
    let flags = "--format csv --columns wz_centre,aw_wk_centre_m_s2,wz_front,wz_rear,\
                 secondary_stroke_rms_front_m,secondary_stroke_rms_rear_m";
    for (extra, differs) in [
        (vec!["--columns", "wz_centre"], "holds cases.csv with 14 columns, this run would write cases.csv with 13 columns; only this folder has aw_wk_centre_m_s2 ("),
        (
            vec!["--format", "parquet", "--columns", keep],
            "this run would write a Parquet dataset cases/ with 14 columns (",
        ),
    ] {
        let mut a = vec!["sweep", plan, "--out", "c", "--quiet"];
        a.extend(extra);
        let out = run(&a, t.path());
        let err = stderr(&out);
        assert_eq!(out.status.code(), Some(2), "{err}");
        assert!(
            err.contains("--format and --columns must stay as the folder was started") && err.contains(differs),
            "{err}"
        );
        assert!(err.contains(&format!("continue it with {flags}")), "{err}");
    }
    let mut a = vec!["sweep", plan, "--out", "c", "--quiet"];
    a.extend(flags.split(' '));
    let err = ok(&run(&a, t.path()));
    assert!(err.contains("nothing to do: all"), "{err}");
}

#[test]
fn saltelli_sweeps_write_sensitivity_indices_and_merge_and_resume() {
    let t = tempfile::tempdir().unwrap();
    let plan = write_file(t.path(), "sens.toml", SALTELLI);
    let plan = plan.to_str().unwrap();
    let err = ok(&run(&["sweep", plan, "--out", "full", "--quiet"], t.path()));
    assert!(err.contains("640 cases (2 scenarios x 320 designs, saltelli)"), "{err}");
    let sens = String::from_utf8(read(&t.path().join("full/sensitivity.csv"))).unwrap();
    let lines: Vec<&str> = sens.lines().collect();
    assert_eq!(lines[0], "train,speed_kmh,track,output,var,s1,s1_lo,s1_hi,st,st_lo,st_hi");
    assert_eq!(lines.len(), 1 + 2 * 5 * 3);
    let outputs: Vec<&str> = lines[1..].iter().step_by(3).take(5).map(|l| l.split(',').nth(3).unwrap()).collect();
    assert_eq!(outputs, ["wz_centre", "wz_front", "wz_rear", "sec_stroke_max", "wheel_load_max"]);
    for l in &lines[1..] {
        let f: Vec<&str> = l.split(',').collect();
        assert!(f[0] == "thalys" && (f[1] == "250" || f[1] == "300") && ["k1z", "k2z", "c2z"].contains(&f[4]), "{l}");
        let x: Vec<f64> = f[5..].iter().map(|v| v.parse().unwrap()).collect();
        // Each index inside its interval, the total index at least about the first-order one.
        assert!(x[1] <= x[0] && x[0] <= x[2] && x[4] <= x[3] && x[3] <= x[5], "{l}");
        assert!(x[3] >= x[0] - 0.1 && (-0.2..1.2).contains(&x[0]), "{l}");
    }
    assert!(t.path().join("full/sensitivity.svg").exists());
    // Shards (Parquet) merged, and a killed CSV run (cut mid-row) resumed, give the same indices.
    for i in 1..=2 {
        let sh = format!("{i}/2");
        ok(&run(&["sweep", plan, "--shard", &sh, "--quiet", "--format", "parquet"], t.path()));
    }
    ok(&run(&["merge", "results/sens/shard-1-of-2", "results/sens/shard-2-of-2", "--out", "m"], t.path()));
    let full_csv = read(&t.path().join("full/cases.csv"));
    let dir = t.path().join("torn");
    std::fs::create_dir(&dir).unwrap();
    for f in ["manifest.json", "plan.toml"] {
        std::fs::copy(t.path().join("full").join(f), dir.join(f)).unwrap();
    }
    std::fs::write(dir.join("cases.csv"), &full_csv[..full_csv.len() * 3 / 5]).unwrap();
    ok(&run(&["sweep", plan, "--out", "torn", "--quiet"], t.path()));
    for f in ["sensitivity.csv", "best.csv", "pareto.csv"] {
        let want = read(&t.path().join("full").join(f));
        assert_eq!(read(&t.path().join("m").join(f)), want, "merged {f}");
        assert_eq!(read(&dir.join(f)), want, "resumed {f}");
    }
}

#[test]
fn changed_plans_and_bad_plans_exit_2_with_the_key() {
    let t = tempfile::tempdir().unwrap();
    let plan = write_file(t.path(), "small.toml", SMALL);
    ok(&run(&["sweep", plan.to_str().unwrap(), "--out", "o", "--quiet", "--format", "parquet"], t.path()));
    let before = part_files(&t.path().join("o/cases"));
    let changed = write_file(t.path(), "changed.toml", &SMALL.replace("max = 80e3", "max = 90e3"));
    let out = run(&["sweep", changed.to_str().unwrap(), "--out", "o", "--quiet", "--format", "parquet"], t.path());
    assert_eq!(out.status.code(), Some(2));
    assert!(stderr(&out).contains("the plan has changed") && stderr(&out).contains("plan hash"), "{}", stderr(&out));
    assert_eq!(part_files(&t.path().join("o/cases")), before);
    let cases = [
        (SALTELLI.replace("points = 64", "points = 1000"), vec!["points = 1000", "a power of two"]),
        (SALTELLI.replace("points = 64", "points = 1"), vec!["points = 1", "a power of two"]),
        // N = 2: Sobol points 0 and 1 are 0 and 1/2 in every dimension, so A = B and every
        // index would be 0 by construction.
        (SALTELLI.replace("points = 64", "points = 2"), vec!["points = 2", "the same points", "would be 0"]),
        (
            SALTELLI.replace("[vars.c2z]\nmin = 10e3\nmax = 150e3\n[vars.k1z]\nmin = 0.5e6\nmax = 3e6\n", ""),
            vec!["vars = k2z", "at least two"],
        ),
    ];
    for (i, (text, want)) in cases.iter().enumerate() {
        let p = write_file(t.path(), &format!("bad{i}.toml"), text);
        let out = run(&["sweep", p.to_str().unwrap(), "--out", "bad"], t.path());
        let err = stderr(&out);
        assert_eq!(out.status.code(), Some(2), "{err}");
        assert!(err.starts_with("error: ") && want.iter().all(|w| err.contains(w)), "{want:?}: {err}");
        assert!(!t.path().join("bad").exists());
    }
    let out = run(&["sweep", plan.to_str().unwrap(), "--out", "bad", "--columns", "wz_centre,wz_roof"], t.path());
    let err = stderr(&out);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(err.starts_with("error: unknown --columns output 'wz_roof'") && err.contains("aw_wb_rear"), "{err}");
    assert!(!t.path().join("bad").exists());
    // An empty entry (a trailing comma) and a repeated name are refused as such; spaces after
    // the commas are allowed.
    for (list, want) in [
        ("wz_front,", "--columns = 'wz_front,' has an empty entry"),
        ("wz_front,wz_front", "--columns lists wz_front twice"),
    ] {
        let out = run(&["sweep", plan.to_str().unwrap(), "--out", "bad", "--columns", list], t.path());
        let err = stderr(&out);
        assert_eq!(out.status.code(), Some(2), "{err}");
        assert!(err.starts_with(&format!("error: {want}")), "{err}");
        assert!(!t.path().join("bad").exists());
    }
    ok(&run(
        &["sweep", plan.to_str().unwrap(), "--out", "spaced", "--quiet", "--columns", "wz_front, aw_wk_centre_m_s2"],
        t.path(),
    ));
}

#[test]
fn a_damaged_dataset_is_refused_with_the_part_named_and_computed_again_once_its_parts_are_removed() {
    // A kill leaves only whole parts, so a part that does not read, a gap or a foreign file is
    // damage: exit 2, the file named (no "line 0"), nothing removed; after removing the damaged
    // part and those after it, rerunning computes them again into the uninterrupted dataset.
    let t = tempfile::tempdir().unwrap();
    let plan = write_file(t.path(), "small.toml", SMALL);
    let plan = plan.to_str().unwrap();
    let args =
        |out: &'static str| ["sweep", plan, "--out", out, "--quiet", "--format", "parquet", "--batch-rows", "100"];
    ok(&run(&args("full"), t.path()));
    ok(&run(&args("d"), t.path()));
    let (full, cases) = (t.path().join("full/cases"), t.path().join("d/cases"));
    let names = part_files(&full);
    assert_eq!(names.len(), 6, "{names:?}");
    let refused = |want: &[&str]| {
        let before: Vec<(String, Vec<u8>)> =
            part_files(&cases).into_iter().map(|n| (n.clone(), read(&cases.join(&n)))).collect();
        let out = run(&args("d"), t.path());
        let err = stderr(&out);
        assert_eq!(out.status.code(), Some(2), "{err}");
        assert!(
            err.starts_with("error: ") && want.iter().all(|w| err.contains(w)) && !err.contains("line 0"),
            "{want:?}: {err}"
        );
        let after: Vec<(String, Vec<u8>)> =
            part_files(&cases).into_iter().map(|n| (n.clone(), read(&cases.join(&n)))).collect();
        assert!(before == after, "a refused run changes nothing");
    };
    let third = cases.join(&names[2]);
    let bytes = read(&third);
    std::fs::write(&third, &bytes[..bytes.len() / 2]).unwrap();
    refused(&[&names[2], "not a complete Parquet file", "remove it and the parts after it"]);
    // One byte changed inside the column chunks (between the leading magic and the footer,
    // whose length is the little-endian u32 before the trailing magic): the file still
    // decodes, to other values, so only the footer's checksum tells.
    let mut flipped = bytes.clone();
    let n = flipped.len();
    let footer = u32::from_le_bytes(flipped[n - 8..n - 4].try_into().unwrap()) as usize;
    let at = 4 + (n - 8 - footer - 4) / 2;
    flipped[at] ^= 0x5a;
    std::fs::write(&third, &flipped).unwrap();
    refused(&[&names[2], "does not match its checksum", "remove it and the parts after it"]);
    std::fs::remove_file(&third).unwrap();
    refused(&["cases 200 to 299 missing before", &names[3], "changed by hand"]);
    std::fs::write(cases.join("notes.txt"), "mine").unwrap();
    refused(&["'notes.txt' is not a part of this dataset"]);
    std::fs::remove_file(cases.join("notes.txt")).unwrap();
    for n in &names[3..] {
        std::fs::remove_file(cases.join(n)).unwrap();
    }
    let err = ok(&run(&args("d"), t.path()));
    assert!(err.contains("312 cases computed"), "{err}");
    assert_eq!(part_files(&cases), names);
    for n in &names {
        assert_eq!(read(&cases.join(n)), read(&full.join(n)), "{n}");
    }
    for f in ["best.csv", "pareto.csv"] {
        assert_eq!(read(&t.path().join("d").join(f)), read(&t.path().join("full").join(f)), "{f}");
    }
}

#[test]
fn cluster_examples_run_one_shard_each() {
    // configs/sweeps/smoke-test.sh fakes each scheduler's index variable (Slurm, Kubernetes
    // Indexed Job, xargs -P) and runs one shard of a tiny plan with the rideopt on PATH, in a
    // folder of its own: run from the top of a clone it must leave the clone's results/ (the
    // tracked reference results and any sweep of the user's) and the folder itself alone.
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let exe = Path::new(env!("CARGO_BIN_EXE_rideopt"));
    let path = format!("{}:{}", exe.parent().unwrap().display(), std::env::var("PATH").unwrap_or_default());
    let t = tempfile::tempdir().unwrap();
    std::fs::create_dir_all(t.path().join("results/seed-paper")).unwrap();
    std::fs::write(t.path().join("results/seed-paper/report.md"), "kept\n").unwrap();
    let out = std::process::Command::new("bash")
        .arg(root.join("configs/sweeps/smoke-test.sh"))
        .env("PATH", path)
        .current_dir(t.path())
        .output()
        .unwrap();
    let (o, e) = (String::from_utf8_lossy(&out.stdout), String::from_utf8_lossy(&out.stderr));
    assert!(out.status.success(), "{o}\n{e}");
    for example in ["slurm", "kubernetes", "xargs"] {
        assert!(o.contains(&format!("ok: {example}")), "{o}\n{e}");
    }
    let kept = std::fs::read_to_string(t.path().join("results/seed-paper/report.md"));
    assert_eq!(kept.ok().as_deref(), Some("kept\n"), "the smoke test removed the folder's results/");
    let left: Vec<_> = std::fs::read_dir(t.path()).unwrap().map(|e| e.unwrap().file_name()).collect();
    assert_eq!(left, vec![std::ffi::OsString::from("results")], "files left in the current folder");
}

/// "12.3 kB" / "1.2 MB" / "512 B" in `text` after `key`, in bytes.
fn size_after(text: &str, key: &str) -> f64 {
    let rest = &text[text.find(key).unwrap_or_else(|| panic!("no '{key}' in {text}")) + key.len()..];
    let mut words = rest.split_whitespace();
    let v: f64 = words.next().unwrap().parse().unwrap();
    v * match words.next().unwrap() {
        "B" => 1.0,
        "kB" => 1e3,
        "MB" => 1e6,
        "GB" => 1e9,
        u => panic!("unit {u}"),
    }
}

#[test]
fn the_dry_run_estimates_the_dataset_it_would_write() {
    // The estimate comes from the first 1000 cases written the same way (format, columns, part
    // size); a dataset of 4·10^4 cases in 40 parts is within 25 % of it, and so are the CSV and
    // a shard's dataset.
    let t = tempfile::tempdir().unwrap();
    let plan = write_file(t.path(), "big.toml", BIG);
    let plan = plan.to_str().unwrap();
    let size = |dir: &str| -> f64 {
        std::fs::read_dir(t.path().join(dir)).unwrap().map(|e| e.unwrap().metadata().unwrap().len() as f64).sum()
    };
    // A shard's estimate is for its own cases (a quarter), in its format and columns.
    for (format, batch, columns, shard) in [
        ("parquet", "1000", None, None),
        ("parquet", "20000", Some("wz_centre"), None),
        ("csv", "1000", None, None),
        ("parquet", "1000", Some("wz_front"), Some("2/4")),
    ] {
        let mut args = vec!["sweep", plan, "--out", "o", "--quiet", "--format", format, "--batch-rows", batch];
        if let Some(c) = columns {
            args.extend(["--columns", c]);
        }
        if let Some(sh) = shard {
            args.extend(["--shard", sh]);
        }
        let mut dry = args.clone();
        dry.push("--dry-run");
        let out = run(&dry, t.path());
        let text = String::from_utf8_lossy(&out.stdout).into_owned();
        assert!(out.status.success(), "{}", stderr(&out));
        let cases = if shard.is_some() { 10_000 } else { 40_000 };
        assert_eq!(text.contains(&format!("estimate for {cases} cases:")), shard.is_some(), "{text}");
        // The limits the run is refused by refuse the dry run too.
        let mut small = dry.clone();
        small.extend(["--max-disk", "1K"]);
        let o = run(&small, t.path());
        assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
        assert!(stderr(&o).contains("raise the limit with --max-disk"), "{}", stderr(&o));
        let (estimate, actual) = if format == "parquet" {
            let parts = cases / batch.parse::<usize>().unwrap();
            assert!(text.contains(&format!("in {parts} Parquet parts")), "{text}");
            ok(&run(&args, t.path()));
            (size_after(&text, ", cases/ "), size("o/cases"))
        } else {
            ok(&run(&args, t.path()));
            (size_after(&text, ", cases.csv "), std::fs::metadata(t.path().join("o/cases.csv")).unwrap().len() as f64)
        };
        assert!(
            (estimate / actual - 1.0).abs() < 0.25,
            "{format} {columns:?}: estimate {estimate} B, wrote {actual} B"
        );
        // The report names the columns this run wrote.
        let (file, n) = if format == "parquet" {
            ("the Parquet dataset cases/", dataset_rows(&t.path().join("o/cases")).0.len())
        } else {
            ("cases.csv", csv_rows(&t.path().join("o/cases.csv")).0.len())
        };
        assert!(text.contains(&format!("; {file} has {n} columns")), "{text}");
        std::fs::remove_dir_all(t.path().join("o")).unwrap();
    }
}

#[test]
fn a_killed_parquet_merge_is_merged_again_into_its_folder() {
    // A merge killed before its rename leaves its lock and the partial folder of linked parts;
    // the next merge into that folder removes them and merges again (as a killed CSV merge).
    let t = tempfile::tempdir().unwrap();
    let plan = write_file(t.path(), "small.toml", SMALL);
    let plan = plan.to_str().unwrap();
    for i in 1..=2 {
        let sh = format!("{i}/2");
        ok(&run(&["sweep", plan, "--shard", &sh, "--quiet", "--format", "parquet", "--batch-rows", "100"], t.path()));
    }
    ok(&run(&["sweep", plan, "--out", "full", "--quiet", "--format", "parquet"], t.path()));
    let shard = |i: u32| format!("results/small/shard-{i}-of-2");
    let m = t.path().join("m");
    std::fs::create_dir_all(m.join(".cases.partial")).unwrap();
    write_file(&m, ".lock", "");
    let first = part_files(&t.path().join(shard(1)).join("cases"))[0].clone();
    std::fs::copy(t.path().join(shard(1)).join("cases").join(&first), m.join(".cases.partial").join(&first)).unwrap();
    let err = ok(&run(&["merge", &shard(2), &shard(1), "--out", "m"], t.path()));
    assert!(err.contains("holds an incomplete earlier merge"), "{err}");
    assert!(!m.join(".cases.partial").exists(), "the partial folder is gone");
    assert_eq!(dataset_rows(&m.join("cases")), dataset_rows(&t.path().join("full/cases")), "merged = full");
    assert!(String::from_utf8(read(&m.join("manifest.json"))).unwrap().contains("\"status\": \"complete\""));
    // A shard holding another shard's part is refused with that part named, and the folder
    // the refused merge made is removed again.
    let stray = t.path().join(shard(2)).join("cases").join(&first);
    std::fs::copy(t.path().join(shard(1)).join("cases").join(&first), &stray).unwrap();
    let out = run(&["merge", &shard(1), &shard(2), "--out", "m2"], t.path());
    assert_eq!(out.status.code(), Some(2));
    assert!(
        stderr(&out).contains(&format!("{first} holds cases 0 to")) && stderr(&out).ends_with("remove it\n"),
        "{}",
        stderr(&out)
    );
    assert!(!t.path().join("m2").exists(), "the refused merge left its folder");
}
