//! Integration tests of `rideopt sweep` and `rideopt merge` through the real binary: a sweep
//! killed with SIGKILL and resumed gives exactly the rows of an uninterrupted run, Ctrl-C
//! stops cleanly and says how to resume, shards merge into the full sweep, `--jobs 1` and
//! `--jobs 2` write the same bytes, a torn last line is repaired, a changed plan is refused,
//! and bad plans exit with code 2 without creating a results folder.

use crate::util::{bin, file_len, ok, read, run, wait_until, write_file};
use std::path::Path;
use std::process::{Command, Stdio};
use std::time::Duration;

/// A small plan with two trains, two speeds and three design variables (LHS).
const SMALL: &str = r#"
name = "small"
trains = ["thalys", "crh2"]
method = "lhs"
points = 300
seed = 3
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

/// About 10^5 cases (316 x 316 grid), so that a kill lands part-way with small batches.
const BIG: &str = r#"
name = "big"
trains = ["ice3"]
method = "grid"
points = 316
[vars.c1z]
min = 10e3
max = 100e3
[vars.c2z]
min = 10e3
max = 100e3
"#;

fn rows(p: &Path) -> usize {
    read(p).iter().filter(|&&b| b == b'\n').count().saturating_sub(1)
}

#[test]
fn jobs_1_and_jobs_2_write_identical_bytes() {
    let t = tempfile::tempdir().unwrap();
    let plan = write_file(t.path(), "small.toml", SMALL);
    let plan = plan.to_str().unwrap();
    ok(&run(&["sweep", plan, "--out", "j1", "--jobs", "1", "--batch-rows", "97"], t.path()));
    ok(&run(&["sweep", plan, "--out", "j2", "--jobs", "2"], t.path()));
    let a = read(&t.path().join("j1/cases.csv"));
    assert_eq!(a, read(&t.path().join("j2/cases.csv")));
    assert_eq!(rows(&t.path().join("j1/cases.csv")), 4 * 300);
    for f in ["best.csv", "pareto.csv", "manifest.json", "pareto.svg"] {
        assert_eq!(read(&t.path().join("j1").join(f)), read(&t.path().join("j2").join(f)), "{f}");
    }
    // Every case ran and is ok; ids are 0..1200 in order.
    let text = String::from_utf8(a).unwrap();
    let header: Vec<&str> = text.lines().next().unwrap().split(',').collect();
    let status = header.iter().position(|c| *c == "status").unwrap();
    for (i, line) in text.lines().skip(1).enumerate() {
        let f: Vec<&str> = line.split(',').collect();
        assert_eq!(f[0], i.to_string());
        assert_eq!(f[status], "ok");
    }
    let manifest = String::from_utf8(read(&t.path().join("j1/manifest.json"))).unwrap();
    assert!(
        manifest.contains("\"plan_hash\": \"sha256:")
            && manifest.contains("SplitMix64")
            && manifest.contains("\"status\": \"complete\"")
    );
}

#[test]
fn killed_sweep_resumes_to_the_uninterrupted_rows() {
    let t = tempfile::tempdir().unwrap();
    let plan = write_file(t.path(), "big.toml", BIG);
    let plan = plan.to_str().unwrap();
    ok(&run(&["sweep", plan, "--out", "full", "--quiet"], t.path()));
    let full = read(&t.path().join("full/cases.csv"));
    let total = 316 * 316;
    assert_eq!(rows(&t.path().join("full/cases.csv")), total);

    let cases = t.path().join("killed/cases.csv");
    let mut child = bin()
        .args(["sweep", plan, "--out", "killed", "--quiet", "--batch-rows", "300"])
        .current_dir(t.path())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    // Kill once a few batches are on disk (well before the end).
    wait_until("the sweep did not start writing", Duration::from_secs(60), Duration::from_millis(2), || {
        file_len(&cases) as usize > full.len() / 20
    });
    child.kill().unwrap(); // SIGKILL
    child.wait().unwrap();
    let partial = read(&cases);
    assert!(partial.len() < full.len(), "the kill landed after the end: make the plan bigger");
    assert_eq!(&full[..partial.len()], &partial[..], "the rows written before the kill are a prefix of the full run");

    let err = ok(&run(&["sweep", plan, "--out", "killed", "--quiet"], t.path()));
    assert!(err.contains("resuming after"), "{err}");
    assert_eq!(read(&cases), full, "resumed rows differ from the uninterrupted run");
    assert_eq!(read(&t.path().join("killed/best.csv")), read(&t.path().join("full/best.csv")));
}

#[test]
fn ctrl_c_and_sigterm_finish_the_batch_and_say_how_to_resume() {
    // SIGTERM is what a cluster sends on preemption or at the time limit: handled as Ctrl-C.
    let t = tempfile::tempdir().unwrap();
    let plan = write_file(t.path(), "big.toml", BIG);
    let plan = plan.to_str().unwrap();
    for (signal, out_dir) in [("-INT", "int"), ("-TERM", "term")] {
        let cases = t.path().join(out_dir).join("cases.csv");
        let child = bin()
            .args(["sweep", plan, "--out", out_dir, "--quiet", "--batch-rows", "300", "--jobs", "1"])
            .current_dir(t.path())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap();
        wait_until("the sweep did not start writing", Duration::from_secs(60), Duration::from_millis(2), || {
            file_len(&cases) >= 1_000_000
        });
        let st = Command::new("kill").args([signal, &child.id().to_string()]).status().unwrap();
        assert!(st.success());
        let out = child.wait_with_output().unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(130), "{signal}: {err}");
        assert!(err.contains("finishing the current batch"), "{signal}: {err}");
        assert!(err.contains("to resume run:") && err.contains(&format!("--out {out_dir}")), "{signal}: {err}");
        let n = rows(&cases);
        assert!(n > 0 && n < 316 * 316 && n.is_multiple_of(300), "{signal}: a whole number of batches: {n}");
        let bytes = read(&cases);
        assert_eq!(bytes.last(), Some(&b'\n'));
        let manifest = read(&t.path().join(out_dir).join("manifest.json"));
        assert!(String::from_utf8_lossy(&manifest).contains("\"status\": \"interrupted\""), "{signal}");
        ok(&run(&["sweep", plan, "--out", out_dir, "--quiet"], t.path()));
        assert_eq!(rows(&cases), 316 * 316);
    }
}

#[test]
fn a_signal_ignored_at_start_stays_ignored() {
    // `nohup rideopt sweep …` ignores SIGHUP: the sweep's handler must not take it back (a
    // hang-up stopped such a run with exit 130).
    let t = tempfile::tempdir().unwrap();
    let plan = write_file(t.path(), "big.toml", BIG);
    let cases = t.path().join("nohup/cases.csv");
    let child = Command::new("nohup")
        .arg(env!("CARGO_BIN_EXE_rideopt"))
        .args(["sweep", plan.to_str().unwrap(), "--out", "nohup", "--quiet", "--batch-rows", "300", "--jobs", "1"])
        .current_dir(t.path())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    wait_until("the sweep did not start writing", Duration::from_secs(60), Duration::from_millis(2), || {
        file_len(&cases) >= 1_000_000
    });
    assert!(Command::new("kill").args(["-HUP", &child.id().to_string()]).status().unwrap().success());
    let out = child.wait_with_output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{err}");
    assert!(!err.contains("interrupted"), "{err}");
    assert_eq!(rows(&cases), 316 * 316);
}

/// Whether process `pid` holds `file` open (Linux: its `/proc/PID/fd` links).
#[cfg(target_os = "linux")]
fn holds_open(pid: u32, file: &Path) -> bool {
    let Ok(fds) = std::fs::read_dir(format!("/proc/{pid}/fd")) else { return false };
    fds.flatten().any(|fd| std::fs::read_link(fd.path()).is_ok_and(|l| l == file))
}

#[test]
#[cfg(target_os = "linux")]
fn a_signal_during_the_read_back_of_a_resume_stops_it_with_the_resume_hint() {
    // A resume reads back every row of cases.csv before its first batch (10^5 rows: a good part
    // of a second). A Ctrl-C or SIGTERM then killed the run at once, without the resume hint; now it stops
    // the run before its first batch. The signal is sent while the resume holds cases.csv open,
    // which it does from the read-back on.
    let t = tempfile::tempdir().unwrap();
    let plan = write_file(t.path(), "big.toml", BIG);
    let plan = plan.to_str().unwrap();
    ok(&run(&["sweep", plan, "--out", "r", "--quiet"], t.path()));
    let cases = t.path().join("r/cases.csv").canonicalize().unwrap();
    let full = read(&cases);
    let cut = full[..full.len() * 2 / 3].iter().rposition(|&b| b == b'\n').unwrap() + 1;
    std::fs::write(&cases, &full[..cut]).unwrap();
    let kept = rows(&cases);
    let child = bin()
        .args(["sweep", plan, "--out", "r", "--quiet", "--jobs", "1"])
        .current_dir(t.path())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    wait_until("the resume did not open cases.csv", Duration::from_secs(60), Duration::from_micros(200), || {
        holds_open(child.id(), &cases)
    });
    assert!(Command::new("kill").args(["-TERM", &child.id().to_string()]).status().unwrap().success());
    let out = child.wait_with_output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(130), "{err}");
    assert!(err.contains("interrupted (Ctrl-C, SIGTERM or SIGHUP)") && err.contains("to resume run:"), "{err}");
    assert!(rows(&cases) >= kept, "{err}");
    let m: serde_json::Value = serde_json::from_slice(&read(&t.path().join("r/manifest.json"))).unwrap();
    assert_eq!(m["status"], "interrupted", "{err}");
    ok(&run(&["sweep", plan, "--out", "r", "--quiet"], t.path()));
    assert_eq!(read(&cases), full);
}

#[test]
fn a_resumed_complete_folder_is_not_marked_complete_until_it_is() {
    // Resuming a folder marked complete (here with its last rows cut off) changes its files, so
    // it is marked running before: a kill or a full disk during the resume left "complete" over
    // a cases.csv with rows missing. The post-processing's failure (best.csv made a folder)
    // stands for any stop after the rows were touched.
    let t = tempfile::tempdir().unwrap();
    let plan = write_file(t.path(), "small.toml", SMALL);
    let plan = plan.to_str().unwrap();
    ok(&run(&["sweep", plan, "--out", "r", "--quiet"], t.path()));
    let dir = t.path().join("r");
    let status = || {
        let m: serde_json::Value = serde_json::from_slice(&read(&dir.join("manifest.json"))).unwrap();
        m["status"].as_str().unwrap().to_string()
    };
    assert_eq!(status(), "complete");
    let full = read(&dir.join("cases.csv"));
    std::fs::write(dir.join("cases.csv"), &full[..full.len() / 2]).unwrap();
    std::fs::remove_file(dir.join("best.csv")).unwrap();
    std::fs::create_dir(dir.join("best.csv")).unwrap();
    let out = run(&["sweep", plan, "--out", "r", "--quiet"], t.path());
    assert_eq!(out.status.code(), Some(2), "{}", String::from_utf8_lossy(&out.stderr));
    assert_eq!(status(), "running");
    assert_eq!(read(&dir.join("cases.csv")), full, "the rows were completed before the post-processing failed");
    std::fs::remove_dir(dir.join("best.csv")).unwrap();
    ok(&run(&["sweep", plan, "--out", "r", "--quiet"], t.path()));
    assert_eq!(status(), "complete");
}

#[test]
#[cfg(unix)]
fn a_merge_that_failed_after_writing_its_folder_merges_again_there() {
    // A merge that fails after it wrote into the folder it made (a full disk) keeps the folder's
    // lock file, the mark of an incomplete merge: the same command, rerun, writes into it again.
    // Without the lock the rerun refused the merge's own cases.csv as another run's files. The
    // failure: a 16 KiB file-size limit (RLIMIT_FSIZE), over the 9-case cases.csv (6 kB) and
    // under the heat map (26 kB), which is written after it.
    use std::os::unix::process::CommandExt;
    let t = tempfile::tempdir().unwrap();
    let text = "name = \"tiny\"\ntrains = [\"thalys\"]\nmethod = \"grid\"\npoints = 3\n\
                [vars.c1z]\nmin = 20e3\nmax = 80e3\n[vars.c2z]\nmin = 20e3\nmax = 80e3\n";
    let plan = write_file(t.path(), "tiny.toml", text);
    let plan = plan.to_str().unwrap();
    for shard in ["1/2", "2/2"] {
        ok(&run(&["sweep", plan, "--shard", shard, "--quiet"], t.path()));
    }
    let merge = ["merge", "results/tiny/shard-1-of-2", "results/tiny/shard-2-of-2", "--out", "merged", "--quiet"];
    let mut limited = bin();
    limited.args(merge).current_dir(t.path());
    // SAFETY: setrlimit is async-signal-safe; nothing else runs between fork and exec.
    unsafe {
        limited.pre_exec(|| {
            let lim = libc::rlimit { rlim_cur: 16 * 1024, rlim_max: 16 * 1024 };
            match libc::setrlimit(libc::RLIMIT_FSIZE, &lim) {
                0 => Ok(()),
                _ => Err(std::io::Error::last_os_error()),
            }
        });
    }
    let out = limited.output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(err.contains("cannot write"), "{err}");
    let dir = t.path().join("merged");
    assert!(dir.join(".lock").exists() && dir.join("cases.csv").exists(), "{err}");
    assert!(!dir.join("manifest.json").exists());
    let out = run(&merge, t.path());
    ok(&out);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("holds an incomplete earlier merge"), "{err}");
    assert!(dir.join("manifest.json").exists() && dir.join("heatmap-thalys-300kmh-german-low.svg").exists());
    assert_eq!(rows(&dir.join("cases.csv")), 9);
}

#[test]
fn shards_merge_into_the_full_sweep() {
    let t = tempfile::tempdir().unwrap();
    let text = SMALL.replace("\"lhs\"", "\"sobol\"").replace("points = 300", "points = 256");
    let plan = write_file(t.path(), "sobol.toml", &text);
    let plan = plan.to_str().unwrap();
    ok(&run(&["sweep", plan, "--out", "full", "--quiet"], t.path()));
    for i in 1..=3 {
        let err = ok(&run(&["sweep", plan, "--shard", &format!("{i}/3"), "--quiet"], t.path()));
        assert!(err.contains("rideopt merge"), "{err}");
    }
    let shard = |i: u32| format!("results/small/shard-{i}-of-3");
    // Missing and duplicated shards are refused.
    let out = run(&["merge", &shard(1), &shard(3), "--out", "m"], t.path());
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("missing"));
    let out = run(&["merge", &shard(1), &shard(2), &shard(2), &shard(3), "--out", "m"], t.path());
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("present twice"));
    assert!(!t.path().join("m/cases.csv").exists());
    ok(&run(&["merge", &shard(3), &shard(1), &shard(2)], t.path()));
    let merged = t.path().join("results/small");
    assert_eq!(read(&merged.join("cases.csv")), read(&t.path().join("full/cases.csv")));
    assert_eq!(read(&merged.join("best.csv")), read(&t.path().join("full/best.csv")));
    assert_eq!(read(&merged.join("pareto.csv")), read(&t.path().join("full/pareto.csv")));
    // The merged folder is a complete sweep: rerunning the sweep there finds nothing to do.
    let err = ok(&run(&["sweep", plan, "--quiet"], t.path()));
    assert!(err.contains("nothing to do: all"), "{err}");
}

#[test]
fn torn_or_damaged_last_line_is_repaired() {
    let t = tempfile::tempdir().unwrap();
    let plan = write_file(t.path(), "small.toml", SMALL);
    let plan = plan.to_str().unwrap();
    ok(&run(&["sweep", plan, "--out", "full", "--quiet"], t.path()));
    let full = read(&t.path().join("full/cases.csv"));
    // Cut in the middle of a row (as kill -9 during a write leaves it) …
    let cut = full.len() * 2 / 3;
    assert_ne!(full[cut - 1], b'\n');
    // … and a crash that leaves zeros after the last row.
    let mut zeros = full[..full.len() / 2].to_vec();
    while zeros.last() != Some(&b'\n') {
        zeros.pop();
    }
    zeros.extend_from_slice(&[0u8; 700]);
    for (name, bytes) in [("torn", full[..cut].to_vec()), ("zeros", zeros)] {
        let dir = t.path().join(name);
        std::fs::create_dir(&dir).unwrap();
        for f in ["manifest.json", "plan.toml"] {
            std::fs::copy(t.path().join("full").join(f), dir.join(f)).unwrap();
        }
        std::fs::write(dir.join("cases.csv"), bytes).unwrap();
        let err = ok(&run(&["sweep", plan, "--out", name, "--quiet"], t.path()));
        assert!(err.contains("cut off a torn last line") || err.contains("cut off a damaged last line"), "{err}");
        assert_eq!(read(&dir.join("cases.csv")), full, "{name}");
    }
}

#[test]
fn changed_plan_is_refused() {
    let t = tempfile::tempdir().unwrap();
    let plan = write_file(t.path(), "small.toml", SMALL);
    ok(&run(&["sweep", plan.to_str().unwrap(), "--out", "o", "--quiet"], t.path()));
    let before = read(&t.path().join("o/cases.csv"));
    // Layout changes (comments, order) are the same plan …
    let same = write_file(
        t.path(),
        "same.toml",
        &format!("# a comment\n{}", SMALL.replace("seed = 3\n", "")).replace("method", "seed = 3\nmethod"),
    );
    let err = ok(&run(&["sweep", same.to_str().unwrap(), "--out", "o", "--quiet"], t.path()));
    assert!(err.contains("nothing to do: all"), "{err}");
    // … a changed value is not.
    // The message names what changed, as it was and as it is.
    for (changed, what) in [
        (SMALL.replace("seed = 3", "seed = 4"), "seed 3 → 4"),
        (SMALL.replace("max = 80e3", "max = 90e3"), "vars.c1z.max 80000.0 → 90000.0"),
        (SMALL.replace("[200, 300]", "[200, 301]"), "speeds_kmh[1] 300.0 → 301.0"),
    ] {
        let p = write_file(t.path(), "changed.toml", &changed);
        let out = run(&["sweep", p.to_str().unwrap(), "--out", "o", "--quiet"], t.path());
        assert_eq!(out.status.code(), Some(2));
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(err.contains("the plan has changed") && err.contains("plan hash"), "{err}");
        assert!(
            err.contains(&format!("started (with the train and track files it names): {what} (plan hash")),
            "{err}"
        );
        assert_eq!(read(&t.path().join("o/cases.csv")), before);
    }
}

#[test]
fn bad_plans_exit_2_and_create_no_folder() {
    let t = tempfile::tempdir().unwrap();
    let cases = [
        (SMALL.replace("[vars.k2z]", "[vars.k3z]"), "unknown design variable 'k3z'"),
        (SMALL.replace("max = 80e3", "max = 10e3"), "min < max"),
        (SMALL.replace("max = 80e3", "max = 5e3"), "min < max"),
        (SMALL.replace("points = 300", "points = 0"), "points = 0"),
        (SMALL.replace("\"crh2\"", "\"crh3\""), "unknown train 'crh3'"),
        (SMALL.replace("seed = 3", "sead = 3"), "unknown field `sead`"),
        (SMALL.replace("method = \"lhs\"", "method = \"random\""), "unknown variant `random`"),
        (SMALL.replace("points = [\"centre\", \"max\"]", "points = [\"roof\"]"), "unknown point 'roof'"),
    ];
    for (i, (text, want)) in cases.iter().enumerate() {
        let plan = write_file(t.path(), &format!("bad{i}.toml"), text);
        for out_args in [vec!["--out", "o"], vec![]] {
            let mut args = vec!["sweep", plan.to_str().unwrap()];
            args.extend(out_args);
            let out = run(&args, t.path());
            let err = String::from_utf8_lossy(&out.stderr);
            assert_eq!(out.status.code(), Some(2), "{want}: {err}");
            assert!(
                err.starts_with("error: ") && err.contains(want) && err.contains(&format!("bad{i}.toml")),
                "{want}: {err}"
            );
            assert!(!t.path().join("o").exists() && !t.path().join("results").exists(), "{want}: a folder was created");
        }
    }
    let plan = write_file(t.path(), "good.toml", SMALL);
    for bad in [["--shard", "4/3"], ["--jobs", "0"], ["--batch-rows", "0"]] {
        let out = run(&["sweep", plan.to_str().unwrap(), bad[0], bad[1]], t.path());
        assert_eq!(out.status.code(), Some(2));
        assert!(!t.path().join("results").exists());
    }
}

#[test]
fn optimiser_matches_or_beats_the_best_point_of_a_fine_grid() {
    // SPEC §6 objective (wz at the centre) on the 0.5x-2x box: the sweep's rows (the same
    // evaluate) on a 61 x 61 log grid, against the optimiser on the same prepared scenario.
    use rideopt::config::Train;
    use rideopt::optimize::{optimize, Aggregate, DesignSpace, Objective, OptimizeOptions, Point, Problem, Var};
    use rideopt::sweep::rows::{format_batch, PreparedScenario};
    use rideopt::sweep::Index;
    use rideopt::sweep::Plan;
    use std::collections::HashMap;
    let n = 61;
    for key in ["thalys", "ice3", "crh2"] {
        let base = Train::builtin(key).unwrap().baseline();
        let text = format!(
            "name='g'\ntrains=['{key}']\nmethod='grid'\npoints={n}\n[scenario]\nspeeds_kmh=[250]\n\
             [vars.c1z]\nmin={}\nmax={}\n[vars.c2z]\nmin={}\nmax={}\n",
            0.5 * base.c1z,
            2.0 * base.c1z,
            0.5 * base.c2z,
            2.0 * base.c2z
        );
        let plan = Plan::from_toml_str(&text, "grid.toml").unwrap();
        let prepared: HashMap<usize, PreparedScenario> =
            [(0, PreparedScenario::prepare(&plan, 0))].into_iter().collect();
        let bytes = format_batch(&plan, &prepared, 0..plan.total(), &|_| {});
        let l = plan.layout();
        let (mut best, mut at) = (f64::INFINITY, (0.0, 0.0));
        for line in String::from_utf8(bytes).unwrap().lines() {
            let f: Vec<&str> = line.split(',').collect();
            let wz: f64 = f[l.index(0, Index::Wz).unwrap()].parse().unwrap();
            if wz < best {
                best = wz;
                at = (f[l.var(0)].parse().unwrap(), f[l.var(1)].parse().unwrap());
            }
        }
        let sc = prepared[&0].scenario.as_ref().unwrap().clone();
        let space = DesignSpace::relative(base, vec![Var::C1z, Var::C2z], 0.5, 2.0).unwrap();
        assert_eq!((sc.spec.box_lo, sc.spec.box_hi), space.box_factors(), "same scenario box as the optimiser");
        let problem = Problem::new(space, Objective::Wz, Point::Centre, vec![sc], Aggregate::Max).unwrap();
        let r = optimize(&problem, &OptimizeOptions::default(), &|_, _| {});
        let opt = r.optimum_objective;
        assert!(opt <= best * (1.0 + 1e-9), "{key}: optimiser {opt} worse than the grid's best {best}");
        let step = 4f64.ln() / (n - 1) as f64;
        let near = |g: f64, o: f64| (g.ln() - o.ln()).abs() <= step * (1.0 + 1e-9);
        let close = near(at.0, r.optimum.c1z) && near(at.1, r.optimum.c2z);
        assert!(
            close || (best - opt) / opt < 1e-3,
            "{key}: grid best {at:?} ({best}) vs optimum ({}, {}) ({opt})",
            r.optimum.c1z,
            r.optimum.c2z
        );
    }
}

#[test]
fn table_writes_markdown_csv_and_plots() {
    let t = tempfile::tempdir().unwrap();
    let out = run(
        &[
            "table",
            "--trains",
            "thalys,ice3",
            "--speeds-kmh",
            "250,300",
            "--tracks",
            "german-low",
            "--starts",
            "2",
            "--out",
            "tab",
            "--quiet",
        ],
        t.path(),
    );
    ok(&out);
    let csv = String::from_utf8(read(&t.path().join("tab/table.csv"))).unwrap();
    let lines: Vec<&str> = csv.lines().collect();
    assert_eq!(
        lines[0],
        "train,speed_kmh,track,c1z_baseline_n_s_per_m,c1z_optimal_n_s_per_m,c2z_baseline_n_s_per_m,c2z_optimal_n_s_per_m,wz_baseline_centre,wz_optimal_centre,improvement_pct,active,feasible"
    );
    assert_eq!(lines.len(), 5);
    assert!(lines[1].starts_with("thalys,250,german-low,40000,"));
    for l in &lines[1..] {
        let f: Vec<&str> = l.split(',').collect();
        let (b, o): (f64, f64) = (f[7].parse().unwrap(), f[8].parse().unwrap());
        assert!(o <= b, "the optimum is never worse than the baseline: {l}");
        // `active` says "none" as table.md does, never an empty field.
        assert!(f[10] == "none" || f[10].contains(":lower") || f[10].contains(":upper"), "{l}");
    }
    let md = String::from_utf8(read(&t.path().join("tab/table.md"))).unwrap();
    assert!(md.contains("## thalys") && md.contains("## ice3") && md.contains("improvement [%]"));
    for f in ["table-thalys.svg", "table-ice3.svg", "table.json"] {
        assert!(t.path().join("tab").join(f).exists(), "{f}");
    }
    // Unknown names are refused before any folder is made.
    let out = run(&["table", "--trains", "ice4", "--out", "bad"], t.path());
    assert_eq!(out.status.code(), Some(2));
    assert!(!t.path().join("bad").exists());
}

/// A folder or shard whose cases were computed on frequency grids of another rule (a manifest
/// without `grid_rule` is rule 1, before sweeps refined each parameter over its own range) is
/// neither resumed nor merged: its outputs differ from this run's in the 5th digit.
#[test]
fn a_folder_of_another_grid_rule_is_neither_resumed_nor_merged() {
    let t = tempfile::tempdir().unwrap();
    let plan = write_file(t.path(), "small.toml", SMALL);
    let plan = plan.to_str().unwrap();
    for i in 1..=2 {
        ok(&run(&["sweep", plan, "--shard", &format!("{i}/2"), "--quiet"], t.path()));
    }
    let shard = |i: u32| t.path().join(format!("results/small/shard-{i}-of-2"));
    let manifest = shard(1).join("manifest.json");
    let mut m: serde_json::Value = serde_json::from_slice(&read(&manifest)).unwrap();
    assert_eq!(m["grid_rule"], rideopt::evaluate::GRID_RULE);
    m.as_object_mut().unwrap().remove("grid_rule");
    std::fs::write(&manifest, serde_json::to_vec_pretty(&m).unwrap()).unwrap();
    let before = read(&shard(1).join("cases.csv"));
    let s1 = shard(1);
    let out = run(&["sweep", plan, "--shard", "1/2", "--out", s1.to_str().unwrap(), "--quiet"], t.path());
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("frequency grids of rule 1") && err.contains("rule 2") && err.contains("another --out"),
        "{err}"
    );
    assert_eq!(read(&shard(1).join("cases.csv")), before);
    let (a, b) = (shard(1), shard(2));
    let out = run(&["merge", a.to_str().unwrap(), b.to_str().unwrap(), "--out", "m"], t.path());
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("frequency grids of rules 1 and 2") && err.contains("rerun the older shards"), "{err}");
    assert!(!t.path().join("m/cases.csv").exists());
}

/// A row edited by hand before the last line (an output that is not a number, a variable, a
/// train or a status changed) is refused by resume and by merge, naming the file, the line, the
/// column and what the plan gives; the files are left as they were. Edited on the last line,
/// the row is cut off and computed again, as a torn one.
#[test]
fn hand_edited_rows_are_refused_by_resume_and_merge() {
    let t = tempfile::tempdir().unwrap();
    let plan = write_file(t.path(), "small.toml", SMALL);
    let plan = plan.to_str().unwrap();
    ok(&run(&["sweep", plan, "--out", "full", "--quiet"], t.path()));
    let full = String::from_utf8(read(&t.path().join("full/cases.csv"))).unwrap();
    let lines: Vec<&str> = full.lines().collect();
    let header: Vec<&str> = lines[0].split(',').collect();
    let col = |name: &str| header.iter().position(|h| *h == name).unwrap();
    // Row `row` (0-based, line row + 2) with column `name` set to `value`, the file cut after
    // `keep` rows.
    let edited = |row: usize, name: &str, value: &str, keep: usize| -> String {
        let mut out = String::new();
        for (i, l) in lines[..keep + 1].iter().enumerate() {
            if i == row + 1 {
                let mut f: Vec<&str> = l.split(',').collect();
                f[col(name)] = value;
                out.push_str(&f.join(","));
            } else {
                out.push_str(l);
            }
            out.push('\n');
        }
        out
    };
    let resume_dir = |name: &str, cases: &str| {
        let dir = t.path().join(name);
        std::fs::create_dir(&dir).unwrap();
        for f in ["manifest.json", "plan.toml"] {
            std::fs::copy(t.path().join("full").join(f), dir.join(f)).unwrap();
        }
        std::fs::write(dir.join("cases.csv"), cases).unwrap();
        dir
    };
    let k2z = lines[100].split(',').nth(col("k2z_n_per_m")).unwrap().to_string();
    for (n, (column, value, says)) in [
        (
            "a_rms_front_m_s2",
            "abc",
            "a_rms_front_m_s2 of case 99 is 'abc', not a finite number (status ok)".to_string(),
        ),
        ("k2z_n_per_m", "1000000.0", format!("k2z_n_per_m of case 99 is '1000000.0', the plan gives {k2z}")),
        ("train", "ice3", "train of case 99 is 'ice3', the plan gives 'thalys'".to_string()),
        ("status", "okay", "status 'okay' of case 99 is neither ok nor failed: <reason>".to_string()),
    ]
    .into_iter()
    .enumerate()
    {
        let cases = edited(99, column, value, 400);
        let dir = resume_dir(&format!("edit{n}"), &cases);
        let out = run(&["sweep", plan, "--out", &format!("edit{n}"), "--quiet"], t.path());
        assert_eq!(out.status.code(), Some(2), "{column}");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(err.contains("cases.csv, line 101: damaged row ("), "{column}: {err}");
        assert!(err.contains(&says), "{column}: want {says}: {err}");
        assert_eq!(String::from_utf8(read(&dir.join("cases.csv"))).unwrap(), cases, "{column}: file changed");
    }
    // On the last line: cut off and computed again.
    let dir = resume_dir("last", &edited(399, "wz_centre", "x", 400));
    let err = ok(&run(&["sweep", plan, "--out", "last", "--quiet"], t.path()));
    assert!(err.contains("cut off a damaged last line (line 401: wz_centre of case 399 is 'x'"), "{err}");
    assert_eq!(String::from_utf8(read(&dir.join("cases.csv"))).unwrap(), full);
    // Merge: an edited shard is refused, and no merged file is left.
    for i in 1..=2 {
        ok(&run(&["sweep", plan, "--shard", &format!("{i}/2"), "--quiet"], t.path()));
    }
    let second = t.path().join("results/small/shard-2-of-2/cases.csv");
    let text = String::from_utf8(read(&second)).unwrap();
    let mut rows: Vec<String> = text.lines().map(str::to_string).collect();
    let mut f: Vec<&str> = rows[5].split(',').collect();
    f[col("wz_rear")] = "";
    rows[5] = f.join(",");
    std::fs::write(&second, rows.join("\n") + "\n").unwrap();
    let out = run(&["merge", "results/small/shard-1-of-2", "results/small/shard-2-of-2", "--out", "m"], t.path());
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("shard-2-of-2/cases.csv, line 6: damaged row (wz_rear of case"), "{err}");
    assert!(err.contains("is '', not a finite number (status ok)"), "{err}");
    assert!(!t.path().join("m/cases.csv").exists());
}
