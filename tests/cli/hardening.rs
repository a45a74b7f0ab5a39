//! Issue 11 through the real binary: nothing lost, nothing hung, no panic. One test (or a few)
//! per finding of the adversarial probe: output paths written, not replaced; concurrent runs;
//! killed runs rerun; broken pipes and full disks; unbounded work refused up front; non-finite
//! results refused; strict input; messages that name the real key, value, line and file.

use crate::util::{bin, file_len, ok, read, refused, run, stderr, tempdir, wait_until, write_file};
use std::os::unix::fs::FileTypeExt;
use std::path::Path;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

/// The shipped Thalys file with `from` replaced by `to` (checked present).
fn thalys_with(from: &str, to: &str) -> String {
    let base = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/configs/thalys.toml")).unwrap();
    assert!(base.contains(from), "{from}");
    base.replacen(from, to, 1)
}

/// A small grid plan over c2z (3 cases).
const PLAN: &str =
    "name = \"h\"\ntrains = [\"thalys\"]\nmethod = \"grid\"\npoints = 3\n[vars.c2z]\nmin = 10e3\nmax = 100e3\n";

/// Asserts exit code 2 with one `error:` line containing every needle, no panic, and that
/// nothing was printed on stdout.
fn refused_in(args: &[&str], cwd: &Path, needles: &[&str]) {
    let o = run(args, cwd);
    let err = stderr(&o);
    assert_eq!(o.status.code(), Some(2), "{args:?}: {err}");
    assert!(err.starts_with("error: ") && !err.contains("panicked"), "{args:?}: {err}");
    for n in needles {
        assert!(err.contains(n), "{args:?}: message should mention '{n}': {err}");
    }
    assert!(o.stdout.is_empty(), "{args:?} printed a report");
}

/// A folder written completely by a run: the marker, and no temporary left.
fn assert_complete(dir: &Path) {
    assert!(dir.join(".complete").is_file(), "{} has no .complete", dir.display());
    for e in std::fs::read_dir(dir).unwrap() {
        let n = e.unwrap().file_name().to_string_lossy().into_owned();
        assert!(!n.starts_with(".rideopt-tmp-"), "{}: temporary {n} left", dir.display());
    }
}

// --- Output paths are written, not replaced ---------------------------------------------------

#[test]
fn psd_csv_to_stdout_a_link_a_fifo_and_a_full_device() {
    let t = tempdir();
    // /dev/stdout: the table goes to the process's stdout, before the report.
    let o = run(&["analyze", "--train", "thalys", "--psd-csv", "/dev/stdout"], t.path());
    ok(&o);
    let text = String::from_utf8(o.stdout).unwrap();
    assert!(text.starts_with("f_hz,") && text.contains("rideopt analyze:"), "{}", &text[..200]);
    assert_eq!(text.lines().filter(|l| l.starts_with(|c: char| c.is_ascii_digit())).count(), 400);
    // A symbolic link (dangling at first): its target is written, the link stays a link.
    std::os::unix::fs::symlink("target.csv", t.path().join("link.csv")).unwrap();
    for _ in 0..2 {
        ok(&run(&["analyze", "--train", "thalys", "--psd-csv", "link.csv"], t.path()));
        let link = std::fs::symlink_metadata(t.path().join("link.csv")).unwrap();
        assert!(link.file_type().is_symlink(), "the link was replaced");
        let target = String::from_utf8(read(&t.path().join("target.csv"))).unwrap();
        assert!(target.starts_with("f_hz,") && target.lines().count() > 400);
    }
    // A FIFO: written into (a reader gets the table), still a FIFO afterwards.
    let fifo = t.path().join("fifo");
    assert!(Command::new("mkfifo").arg(&fifo).status().unwrap().success());
    let reader = {
        let fifo = fifo.clone();
        std::thread::spawn(move || std::fs::read(&fifo).unwrap())
    };
    ok(&run(&["analyze", "--train", "thalys", "--psd-csv", fifo.to_str().unwrap()], t.path()));
    let got = reader.join().unwrap();
    assert!(got.starts_with(b"f_hz,") && got.len() > 100_000, "{} bytes", got.len());
    assert!(std::fs::metadata(&fifo).unwrap().file_type().is_fifo(), "the FIFO was replaced");
    // A full device: an error naming it, exit 2, no panic.
    let o = run(&["analyze", "--train", "thalys", "--psd-csv", "/dev/full"], t.path());
    assert_eq!(o.status.code(), Some(2));
    let err = stderr(&o);
    assert!(err.contains("cannot write /dev/full") && err.contains("No space left"), "{err}");
    assert!(Path::new("/dev/full").metadata().unwrap().file_type().is_char_device());
}

// --- Concurrent runs --------------------------------------------------------------------------

/// Starts two runs of `args` at once into `--out out` (in `cwd`) and asserts that one exits 0
/// and the other 2 (the folder is being written, or already complete), and that the folder is
/// complete.
fn two_at_once(args: &[&str], out: &str, cwd: &Path) {
    let spawn = || {
        bin()
            .args(args)
            .args(["--out", out])
            .current_dir(cwd)
            .stdout(Stdio::null())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap()
    };
    let (a, b) = (spawn(), spawn());
    let (a, b) = (a.wait_with_output().unwrap(), b.wait_with_output().unwrap());
    let mut codes = [a.status.code(), b.status.code()];
    codes.sort();
    assert_eq!(codes, [Some(0), Some(2)], "{args:?}: {} / {}", stderr(&a), stderr(&b));
    let loser = if a.status.success() { &b } else { &a };
    let err = stderr(loser);
    assert!(err.contains("another rideopt run is writing") || err.contains("complete earlier run"), "{args:?}: {err}");
}

#[test]
fn two_runs_into_one_out_give_one_refusal_and_one_complete_folder() {
    let t = tempdir();
    for trial in 0..3 {
        let out = format!("same{trial}");
        two_at_once(&["--train", "thalys", "--starts", "3", "--quiet"], &out, t.path());
        let dir = t.path().join(&out);
        assert_complete(&dir);
        let s: serde_json::Value = serde_json::from_slice(&read(&dir.join("summary.json"))).unwrap();
        assert_eq!(s["train"], "thalys");
    }
    // The same for a table and a simulation.
    let table = ["table", "--trains", "thalys", "--speeds-kmh", "300", "--tracks", "german-low", "--starts", "2"];
    two_at_once(&[&table[..], &["--quiet"]].concat(), "table", t.path());
    assert_complete(&t.path().join("table"));
    assert!(read(&t.path().join("table/table.json")).starts_with(b"{"));
    two_at_once(&["simulate", "--train", "thalys", "--input", "step", "--duration", "5"], "sim", t.path());
    assert_complete(&t.path().join("sim"));
    assert!(read(&t.path().join("sim/history.csv")).starts_with(b"t_s,"));
}

#[test]
fn a_running_sweep_refuses_a_second_run_and_two_merges_give_one_folder() {
    let t = tempdir();
    // 200 x 200 cases in small batches: seconds of work, so the second run meets the first.
    let big = PLAN
        .replace("points = 3", "points = 200")
        .replace("[vars.c2z]", "[vars.c1z]\nmin = 10e3\nmax = 100e3\n[vars.c2z]");
    let plan = write_file(t.path(), "big.toml", &big);
    let p = plan.to_str().unwrap();
    let mut child = bin()
        .args(["sweep", p, "--out", "w", "--quiet", "--jobs", "1", "--batch-rows", "200"])
        .current_dir(t.path())
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let cases = t.path().join("w/cases.csv");
    wait_until("the sweep did not start writing", Duration::from_secs(60), Duration::from_millis(2), || {
        file_len(&cases) >= 10_000
    });
    refused_in(&["sweep", p, "--out", "w", "--quiet"], t.path(), &["another rideopt run is writing to w"]);
    assert!(child.try_wait().unwrap().is_none(), "the sweep ended before the second run: give it more work");
    child.kill().unwrap(); // SIGKILL
    child.wait().unwrap();
    // The rerun resumes, with a note, and completes the folder.
    let err = ok(&run(&["sweep", p, "--out", "w", "--quiet"], t.path()));
    assert!(err.contains("resuming after"), "{err}");
    assert!(String::from_utf8(read(&t.path().join("w/manifest.json"))).unwrap().contains("\"status\": \"complete\""));
    // Two merges of the same shards into one folder: one writes it, the other is refused.
    write_file(t.path(), "p.toml", PLAN);
    for i in 1..=2 {
        ok(&run(&["sweep", "p.toml", "--shard", &format!("{i}/2"), "--quiet"], t.path()));
    }
    let merge = ["merge", "results/h/shard-1-of-2", "results/h/shard-2-of-2"];
    let spawn = || {
        bin()
            .args(merge)
            .args(["--out", "m"])
            .current_dir(t.path())
            .stdout(Stdio::null())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap()
    };
    let (a, b) = (spawn(), spawn());
    let (a, b) = (a.wait_with_output().unwrap(), b.wait_with_output().unwrap());
    let mut codes = [a.status.code(), b.status.code()];
    codes.sort();
    assert_eq!(codes, [Some(0), Some(2)], "{} / {}", stderr(&a), stderr(&b));
    let loser = stderr(if a.status.success() { &b } else { &a });
    assert!(
        loser.contains("another rideopt run is writing to m") || loser.contains("m already holds a sweep"),
        "{loser}"
    );
    assert_eq!(String::from_utf8(read(&t.path().join("m/cases.csv"))).unwrap().lines().count(), 4);
    assert!(String::from_utf8(read(&t.path().join("m/manifest.json"))).unwrap().contains("\"status\": \"complete\""));
}

/// Starts `n` runs of `args` in `dir` at once and requires every one to succeed.
fn run_concurrently(args: &[&str], n: usize, dir: &Path) {
    let children: Vec<_> = (0..n)
        .map(|_| bin().args(args).current_dir(dir).stdout(Stdio::null()).stderr(Stdio::piped()).spawn().unwrap())
        .collect();
    for c in children {
        let o = c.wait_with_output().unwrap();
        assert!(o.status.success(), "{args:?}: {}", stderr(&o));
    }
}

#[test]
fn six_concurrent_default_folder_runs_get_six_complete_folders() {
    let t = tempdir();
    run_concurrently(&["--train", "thalys", "--starts", "2", "--quiet"], 6, t.path());
    let mut dirs: Vec<_> = std::fs::read_dir(t.path().join("results")).unwrap().map(|e| e.unwrap().path()).collect();
    dirs.sort();
    assert_eq!(dirs.len(), 6, "{dirs:?}");
    for d in &dirs {
        assert_complete(d);
        // Each file holds its own kind of content (no shared temporaries).
        let s: serde_json::Value = serde_json::from_slice(&read(&d.join("summary.json"))).unwrap();
        assert_eq!(s["train"], "thalys", "{}", d.display());
        assert!(read(&d.join("summary.md")).starts_with(b"# "), "{}", d.display());
        assert!(read(&d.join("convergence.csv")).starts_with(b"start,evaluation,wz_best_centre\n"));
        assert!(String::from_utf8(read(&d.join("convergence.svg"))).unwrap().contains("<svg"));
    }
    // The same rule for every command: concurrent tables and simulations in default folders.
    let args: [&[&str]; 2] = [
        &["table", "--trains", "thalys", "--speeds-kmh", "300", "--tracks", "german-low", "--starts", "1", "--quiet"],
        &["simulate", "--train", "thalys", "--input", "step", "--duration", "2"],
    ];
    for a in args {
        run_concurrently(a, 3, t.path());
    }
    // Sweeps of one plan: each concurrent run takes the next free name (the rule of every
    // command); a later rerun resumes the first.
    let grid = PLAN
        .replace("points = 3", "points = 150")
        .replace("[vars.c2z]", "[vars.c1z]\nmin = 10e3\nmax = 100e3\n[vars.c2z]");
    write_file(t.path(), "g.toml", &grid);
    run_concurrently(&["sweep", "g.toml", "--quiet", "--jobs", "1"], 6, t.path());
    let first = read(&t.path().join("results/h/cases.csv"));
    assert_eq!(String::from_utf8_lossy(&first).lines().count(), 150 * 150 + 1);
    for d in ["h", "h-2", "h-3", "h-4", "h-5", "h-6"] {
        let d = t.path().join("results").join(d);
        let m = String::from_utf8(read(&d.join("manifest.json"))).unwrap();
        assert!(m.contains("\"status\": \"complete\""), "{}", d.display());
        assert_eq!(read(&d.join("cases.csv")), first, "{}", d.display());
    }
    let err = ok(&run(&["sweep", "g.toml", "--quiet"], t.path()));
    assert!(err.contains("nothing to do: all") && err.contains("results/h/cases.csv"), "{err}");
    for prefix in ["table-wz-", "simulate-thalys-step-"] {
        let dirs: Vec<_> = std::fs::read_dir(t.path().join("results"))
            .unwrap()
            .map(|e| e.unwrap().path())
            .filter(|p| p.file_name().unwrap().to_string_lossy().starts_with(prefix))
            .collect();
        assert_eq!(dirs.len(), 3, "{prefix}: {dirs:?}");
        dirs.iter().for_each(|d| assert_complete(d));
    }
}

// --- Killed runs are rerun ----------------------------------------------------------------------

#[test]
fn a_killed_run_is_rerun_into_its_folder() {
    let t = tempdir();
    let args = ["table", "--trains", "thalys,ice3", "--speeds-kmh", "250,300", "--tracks", "german-low"];
    fn table<'a>(args: &[&'a str], out: &'a str) -> Vec<&'a str> {
        [args, &["--starts", "200", "--quiet", "--out", out]].concat()
    }
    // kill -9 while it writes its files: table.json, the last file, is a FIFO nobody reads
    // (made while the table computes), so the run blocks there with the other files written.
    let mut child = bin()
        .args(table(&args, "k"))
        .current_dir(t.path())
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    wait_until("the table did not open its folder", Duration::from_secs(60), Duration::from_millis(1), || {
        t.path().join("k/.lock").exists()
    });
    let fifo = t.path().join("k/table.json");
    assert!(Command::new("mkfifo").arg(&fifo).status().unwrap().success());
    assert!(!t.path().join("k/table.csv").exists(), "the table was written before the FIFO: give it more work");
    wait_until("the table did not write its files", Duration::from_secs(120), Duration::from_millis(5), || {
        t.path().join("k/table-ice3.svg").exists()
    });
    std::thread::sleep(Duration::from_millis(200));
    assert!(child.try_wait().unwrap().is_none(), "the run ended although table.json could not be written");
    child.kill().unwrap(); // SIGKILL
    child.wait().unwrap();
    std::fs::remove_file(&fifo).unwrap();
    let killed_csv = read(&t.path().join("k/table.csv"));
    assert!(!t.path().join("k/.complete").exists() && !t.path().join("k/table.json").exists());
    // The rerun writes into the folder again, with a note, and completes it (same table),
    // holding only its own files: what the killed run wrote and this run does not is gone.
    write_file(&t.path().join("k"), "table-crh2.svg", "<svg/>");
    let err = ok(&run(&table(&args, "k"), t.path()));
    assert!(err.contains("note: k holds an incomplete earlier run") && err.contains("removed the"), "{err}");
    assert_complete(&t.path().join("k"));
    assert!(!t.path().join("k/table-crh2.svg").exists(), "the killed run's file was kept");
    assert!(read(&t.path().join("k/table.json")).starts_with(b"{"));
    assert_eq!(read(&t.path().join("k/table.csv")), killed_csv);
    // Killed before any file: only the lock is left; the rerun notes it too.
    let d = t.path().join("early");
    std::fs::create_dir(&d).unwrap();
    std::fs::write(d.join(".lock"), b"").unwrap();
    std::fs::write(d.join(".rideopt-tmp-1-0-table.md"), b"half").unwrap();
    let quick = [&args[..], &["--starts", "2", "--quiet", "--out", "early"]].concat();
    let err = ok(&run(&quick, t.path()));
    assert!(err.contains("incomplete earlier run"), "{err}");
    assert_complete(&d);
    // A complete folder, or one with foreign files, is still refused.
    refused_in(&table(&args, "k"), t.path(), &["complete earlier run"]);
    std::fs::create_dir(t.path().join("mine")).unwrap();
    std::fs::write(t.path().join("mine/notes.txt"), b"x").unwrap();
    refused_in(&["--train", "thalys", "--quiet", "--out", "mine"], t.path(), &["exists and is not empty"]);
    assert!(!t.path().join("mine/.lock").exists(), "a lock file was left in a foreign folder");
    // An incomplete run's folder with a file no run writes is refused, the file kept.
    std::fs::write(t.path().join("mine/.lock"), b"").unwrap();
    refused_in(&["--train", "thalys", "--quiet", "--out", "mine"], t.path(), &["files no run writes: notes.txt"]);
    assert!(t.path().join("mine/notes.txt").exists());
}

// --- Broken pipe and full stdout ---------------------------------------------------------------

#[test]
fn a_closed_pipe_ends_quietly_and_a_full_stdout_is_an_error() {
    // More than a pipe buffer of output and nobody reading: a broken pipe, for certain.
    let mut child = bin()
        .args(["analyze", "--train", "thalys", "--psd-csv", "/dev/stdout"])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    drop(child.stdout.take());
    let o = child.wait_with_output().unwrap();
    assert_eq!(o.status.code(), Some(141), "{}", stderr(&o));
    assert!(o.stderr.is_empty(), "{}", stderr(&o));
    let t = tempdir();
    let commands: [&[&str]; 6] = [
        &["analyze", "--train", "thalys"],
        &["trains"],
        &["analyze", "--train", "ice3", "--json"],
        &["--train", "thalys", "--starts", "1", "--quiet", "--json", "--out", "o"],
        &[
            "table",
            "--trains",
            "thalys",
            "--speeds-kmh",
            "300",
            "--tracks",
            "german-low",
            "--starts",
            "1",
            "--out",
            "t",
        ],
        &["simulate", "--train", "thalys", "--input", "step", "--duration", "2", "--out", "s"],
    ];
    for args in commands {
        let full = std::fs::File::create("/dev/full").unwrap();
        let o = bin().args(args).current_dir(t.path()).stdout(full).output().unwrap();
        let err = stderr(&o);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {err}");
        assert!(err.starts_with("error: cannot write to stdout") && err.contains("No space left"), "{err}");
        assert!(!err.contains("panicked"), "{err}");
    }
    // The results were written before the report: the folders are complete.
    for d in ["o", "t", "s"] {
        assert_complete(&t.path().join(d));
    }
    // A closed pipe after a results folder: quiet, 141, and the folder complete.
    let mut child = bin()
        .args(["--train", "thalys", "--starts", "1", "--quiet", "--json", "--out", "p"])
        .current_dir(t.path())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    drop(child.stdout.take());
    let o = child.wait_with_output().unwrap();
    assert_eq!(o.status.code(), Some(141), "{}", stderr(&o));
    assert!(o.stderr.is_empty(), "{}", stderr(&o));
    assert_complete(&t.path().join("p"));
}

/// `rideopt trains >&-` exited 0 with its table lost: Rust's runtime reopens a closed stdout on
/// /dev/null before `main`. A stdout closed at start is now an error at the first write, exit
/// code 2, for reports and for clap's --help and --version alike (which also ignored a full
/// stdout); `> /dev/null` is still a success.
#[test]
fn a_closed_stdout_is_an_error_and_dev_null_is_not() {
    let t = tempdir();
    let with_stdout = |redirect: &str, args: &[&str]| {
        // The shell closes (or redirects) descriptor 1 and execs the binary with it so.
        let script = format!("exec \"$0\" \"$@\" {redirect}");
        Command::new("/bin/sh")
            .arg("-c")
            .arg(script)
            .arg(env!("CARGO_BIN_EXE_rideopt"))
            .args(args)
            .current_dir(t.path())
            .stderr(Stdio::piped())
            .output()
            .unwrap()
    };
    let commands: [&[&str]; 6] = [
        &["trains"],
        &["analyze", "--train", "thalys"],
        &["check", concat!(env!("CARGO_MANIFEST_DIR"), "/configs/thalys.toml")],
        &["simulate", "--train", "thalys", "--input", "step", "--duration", "2", "--out", "s"],
        &["--help"],
        &["--version"],
    ];
    for args in commands {
        let o = with_stdout(">&-", args);
        let err = stderr(&o);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {err}");
        assert_eq!(err, "error: cannot write to stdout: Bad file descriptor (os error 9)\n", "{args:?}");
        let args: Vec<&str> = args.iter().map(|a| if *a == "s" { "s-null" } else { a }).collect();
        let o = with_stdout(">/dev/null", &args);
        assert!(o.status.success(), "{args:?}: {}", stderr(&o));
    }
    for args in [&["--help"][..], &["trains", "--help"], &["--version"]] {
        let o = with_stdout(">/dev/full", args);
        let err = stderr(&o);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {err}");
        assert!(err.starts_with("error: cannot write to stdout: No space left"), "{args:?}: {err}");
    }
    // The results folder was written before the report, as with a full stdout.
    assert_complete(&t.path().join("s"));
}

// --- Unbounded work is refused before it starts ------------------------------------------------

#[test]
fn oversized_runs_are_refused_up_front_with_their_estimate() {
    let t = tempdir();
    let started = Instant::now();
    // 5·10^8 time steps (more than 10^9 is refused as such: see the time-step test).
    refused_in(
        &["simulate", "--train", "thalys", "--input", "step", "--dt", "1e-5", "--duration", "5000", "--out", "s"],
        t.path(),
        &["this simulation would need about", "samples x 15 columns", "--max-memory"],
    );
    // 10^5 s of track (10^8 steps).
    refused_in(
        &["simulate", "--train", "thalys", "--input", "track", "--duration", "1e5", "--out", "s"],
        t.path(),
        &["--max-memory"],
    );
    // 100 000 starts.
    refused_in(
        &["--train", "thalys", "--starts", "100000", "--out", "o"],
        t.path(),
        &["100000 starts", "--max-memory"],
    );
    // A Latin hypercube of 2^32 - 1 points.
    let lhs = PLAN.replace("\"grid\"", "\"lhs\"").replace("points = 3", "points = 4294967295");
    let plan = write_file(t.path(), "lhs.toml", &lhs);
    refused_in(&["sweep", plan.to_str().unwrap(), "--out", "w"], t.path(), &["this sweep", "--max-memory"]);
    // A plan of 10^12 cases fits the plan limit but not the default disk limit.
    let big = PLAN
        .replace("points = 3", "points = 1000000")
        .replace("[vars.c2z]", "[vars.c1z]\nmin = 10e3\nmax = 100e3\n[vars.c2z]");
    let plan = write_file(t.path(), "big.toml", &big);
    refused_in(&["sweep", plan.to_str().unwrap(), "--out", "w"], t.path(), &["of files", "--max-disk"]);
    assert!(started.elapsed() < Duration::from_secs(30), "refusals must be quick: {:?}", started.elapsed());
    for d in ["s", "o", "w", "results"] {
        assert!(!t.path().join(d).exists(), "{d} was created");
    }
    // The limits can be raised (a small run under a tiny limit is refused, then allowed).
    refused_in(
        &["simulate", "--train", "thalys", "--input", "step", "--max-memory", "1M", "--out", "s"],
        t.path(),
        &["1.0 MiB"],
    );
    ok(&run(
        &["simulate", "--train", "thalys", "--input", "step", "--duration", "2", "--max-memory", "1G", "--out", "s"],
        t.path(),
    ));
    assert_complete(&t.path().join("s"));
}

#[test]
fn boxes_and_element_factors_outside_their_ranges_are_refused() {
    let t = tempdir();
    refused_in(
        &["--train", "thalys", "--bounds", "1e-20,1e20", "--out", "o"],
        t.path(),
        &["--bounds = 1e-20,1e20", "between 0.001 and 1000"],
    );
    refused_in(&["table", "--trains", "thalys", "--bounds", "0.0001,2", "--out", "o"], t.path(), &["--bounds"]);
    let cfg = write_file(
        t.path(),
        "f.toml",
        &format!("{}\n[element_factors]\nk1z = [1e20, 1.0, 1.0, 1.0]\n", thalys_with("", "")),
    );
    refused_in(
        &["analyze", "--config", cfg.to_str().unwrap()],
        t.path(),
        &["element_factors.k1z[0] = 1e20", "between 0.001 and 1000"],
    );
    let cfg = write_file(t.path(), "b.toml", &format!("{}\n[bounds]\nk1z = [1.0, 1e20]\n", thalys_with("", "")));
    refused_in(
        &["--config", cfg.to_str().unwrap(), "--out", "o"],
        t.path(),
        &["b.toml, line 23: bounds.k1z = [1, 1e20]", "0.001x-1000x the baseline vehicle.k1z"],
    );
    // A model that would overflow (the eigen-solvers would never return) is refused at once.
    let started = Instant::now();
    refused_in(
        &["analyze", "--train", "thalys", "--set", "m_b=1e-300"],
        t.path(),
        &["vehicle stiffness over mass (with m_b=1e-300) = 2.29075e307", "at most 1e100"],
    );
    // A bending frequency that large is refused by its own range first (0.01-1e6 Hz).
    refused_in(&["analyze", "--train", "thalys", "--bending-hz", "1e300"], t.path(), &["--bending-hz = 1e300 Hz"]);
    let flex = format!("{PLAN}[body_flex]\nlength_m = 25.5\n[vars.bending_hz]\nmin = 8\nmax = 1e300\n");
    let plan = write_file(t.path(), "f.toml", &flex);
    refused_in(
        &["sweep", plan.to_str().unwrap(), "--out", "o"],
        t.path(),
        &["vars.bending_hz = 1e300 Hz", "1000000 Hz"],
    );
    assert!(started.elapsed() < Duration::from_secs(20), "{:?}", started.elapsed());
    let plan = write_file(t.path(), "p.toml", &PLAN.replace("max = 100e3", "max = 1e20"));
    refused_in(
        &["sweep", plan.to_str().unwrap(), "--out", "o"],
        t.path(),
        &["p.toml, line 5", "vars.c2z", "0.001x-1000x", "thalys"],
    );
    assert!(!t.path().join("o").exists());
}

#[test]
fn suspension_elements_and_c2r_bounds_outside_their_ranges_are_refused() {
    let t = tempdir();
    let started = Instant::now();
    // Element keys (SPEC §10) whose model would overflow, from --set and from a file.
    for (sets, needles) in [
        (&["k1s=1e300"][..], &["vehicle.k1s (from k1s=1e300) = 1e300 N/m", "a stiffness > 0 and at most 1e14"][..]),
        (&["k2r=1e6", "c2r=1e300"], &["vehicle.c2r (from c2r=1e300) = 1e300 N s/m", "a damping > 0 and at most 1e12"]),
        // Within those limits, the rates over the masses (a bogie of 1e-300 kg, or of 1e-89 kg
        // under a reservoir orifice of 1e12 N s/m) still overflow and are refused.
        (&["m_b=1e-300"], &["(with m_b=1e-300)", "stiffness over mass", "at most 1e100"]),
        (&["k2r=1e6", "c2r=1e12", "m_b=1e-89"], &["damping over mass (series dampers included)", "at most 1e100"]),
        (&["k2r=1e6", "c2r=1e-300"], &["vehicle k2r/c2r", "1e306 1/s", "between 1e-100 and 1e100"]),
        (&["k1s=1e-300"], &["vehicle k1s/c1z", "2.5e-305 1/s"]),
        (&["k2s=inf"], &["vehicle.k2s (from k2s=inf) = inf", "a finite number > 0"]),
        (&["k2r=nan", "c2r=1"], &["vehicle.k2r", "NaN"]),
    ] {
        let mut args = vec!["analyze", "--train", "thalys"];
        for s in sets {
            args.extend(["--set", s]);
        }
        refused_in(&args, t.path(), needles);
        let mut sim = vec!["simulate", "--train", "thalys", "--input", "step", "--out", "o"];
        sim.extend(args[3..].iter().copied());
        refused_in(&sim, t.path(), &needles[..1]);
    }
    let cfg = write_file(t.path(), "e.toml", &thalys_with("[vehicle]\n", "[vehicle]\nk2r = 1e300\nc2r = 60e3\n"));
    refused_in(
        &["analyze", "--config", cfg.to_str().unwrap()],
        t.path(),
        &["e.toml, line", "vehicle.k2r = 1e300 N/m", "at most 1e14 N/m"],
    );
    let plan = write_file(t.path(), "v.toml", &format!("{PLAN}[vehicle]\nk1s = 1e-300\n"));
    refused_in(&["sweep", plan.to_str().unwrap(), "--out", "o"], t.path(), &["v.toml, line 9", "k1s/c1z"]);
    // The bounds of c2r (a design variable of an air spring) within 1e-3x-1e3x its baseline.
    let air = thalys_with("[vehicle]\n", "[vehicle]\nk2r = 1.5e6\nc2r = 60e3\n");
    let cfg = write_file(t.path(), "b.toml", &format!("{air}\n[bounds]\nc2r = [1.0, 1e20]\n"));
    refused_in(
        &["--config", cfg.to_str().unwrap(), "--vars", "c2z,c2r", "--out", "o"],
        t.path(),
        &["b.toml, line 25: bounds.c2r = [1, 1e20]", "0.001x-1000x the baseline vehicle.c2r = 60000"],
    );
    refused_in(
        &["--train", "thalys", "--set", "k2r=1.5e6", "--set", "c2r=60e3", "--vars", "c2r", "--bounds", "1e-4,2"],
        t.path(),
        &["--bounds = 0.0001,2"],
    );
    let c2r = format!("{PLAN}[vehicle]\nk2r = 1.5e6\nc2r = 60e3\n[vars.c2r]\nmin = 1e3\nmax = 1e20\n");
    let plan = write_file(t.path(), "c.toml", &c2r);
    refused_in(
        &["sweep", plan.to_str().unwrap(), "--out", "o"],
        t.path(),
        &["c.toml, line 11", "vars.c2r = 1000 to 1e20 N s/m", "baseline of train thalys (60000 N s/m)"],
    );
    // Within the ranges the same inputs run.
    let plan = write_file(t.path(), "c.toml", &c2r.replace("max = 1e20", "max = 1e5"));
    ok(&run(&["sweep", plan.to_str().unwrap(), "--out", "ok", "--quiet"], t.path()));
    assert!(started.elapsed() < Duration::from_secs(30), "refusals must be quick: {:?}", started.elapsed());
    assert!(!t.path().join("o").exists());
}

#[test]
fn the_grid_refinement_is_capped_with_an_error_naming_the_box() {
    use rideopt::evaluate::{GridOptions, Scenario, ScenarioSpec};
    let t = rideopt::config::Train::builtin("thalys").unwrap();
    let spec = ScenarioSpec::default_at(t.service_speed);
    // The default grid has 185 nodes (README); a cap of 100 must refuse it, with the box.
    let capped = GridOptions { max_nodes: 100, ..GridOptions::default() };
    let e = Scenario::prepare_with(&t.vehicle, &spec, &capped).unwrap_err().to_string();
    assert!(e.contains("does not converge for the box 0.5x-2x") && e.contains("100 nodes"), "{e}");
    let sc = Scenario::prepare(&t.vehicle, &spec).unwrap();
    assert!(sc.node_count() <= GridOptions::default().max_nodes);
    // The widest documented box still prepares, within the cap.
    let wide = ScenarioSpec { box_lo: 1e-3, box_hi: 1e3, ..spec };
    let sc = Scenario::prepare(&t.vehicle, &wide).unwrap();
    assert!(sc.node_count() <= GridOptions::default().max_nodes);
}

#[test]
fn a_long_simulation_shows_progress_on_a_terminal() {
    // `script` runs the command on a pseudo-terminal (util-linux), so the spinner draws.
    let t = tempdir();
    let cmd = format!("{} simulate --train thalys --input track --duration 120 --out s", env!("CARGO_BIN_EXE_rideopt"));
    let o = Command::new("script").args(["-qec", &cmd, "/dev/null"]).current_dir(t.path()).output().unwrap();
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(o.status.success(), "{text}");
    assert!(text.contains("simulating") && text.contains("samples x 15 columns"), "{text}");
    assert_complete(&t.path().join("s"));
}

// --- Finite or failed -------------------------------------------------------------------------

#[test]
fn non_finite_results_are_errors_not_reports() {
    let t = tempdir();
    let huge_mass = write_file(t.path(), "m.toml", &thalys_with("m_c = 26721.0", "m_c = 1e308"));
    let stiff = write_file(t.path(), "k.toml", &thalys_with("k1z = 2.09e6", "k1z = 1e300"));
    for cfg in [&huge_mass, &stiff] {
        let c = cfg.to_str().unwrap();
        refused_in(&["analyze", "--config", c], t.path(), &[]);
        refused_in(&["--config", c, "--starts", "2", "--quiet", "--out", "o"], t.path(), &[]);
        refused_in(
            &["table", "--trains", c, "--speeds-kmh", "300", "--tracks", "german-low", "--out", "o"],
            t.path(),
            &[],
        );
        refused_in(&["simulate", "--config", c, "--input", "step", "--out", "o"], t.path(), &[]);
        assert!(!t.path().join("o").exists(), "{c}: a results folder was left");
    }
    refused_in(
        &["analyze", "--config", huge_mass.to_str().unwrap()],
        t.path(),
        &["m.toml, line", "vehicle.m_c = 1e308 kg", "at most 1e7 kg"],
    );
    refused_in(
        &["analyze", "--config", stiff.to_str().unwrap()],
        t.path(),
        &["k.toml, line", "vehicle.k1z = 1e300 N/m", "a stiffness > 0 and at most 1e14 N/m"],
    );
    // A spectrum of 1e308 m²/(rad/m): refused before any evaluation by the roughness limit
    // (it was the evaluation's "not finite" error).
    let s = write_file(t.path(), "s.csv", "# omega_unit = rad/m\n# sided = one\n0.01,1e308\n100,1e308\n");
    let rough = ["profile rms of track", "at most 1 m"];
    refused_in(&["analyze", "--train", "thalys", "--track", s.to_str().unwrap()], t.path(), &rough);
    refused_in(&["--train", "thalys", "--track", s.to_str().unwrap(), "--quiet", "--out", "o"], t.path(), &rough);
    // Speeds and bands beyond the documented ranges, named with their magnitude.
    refused_in(
        &["analyze", "--train", "thalys", "--speed-kmh", "1e308"],
        t.path(),
        &["--speed-kmh = 1e308 km/h", "between 0.1 and 1000 km/h"],
    );
    refused_in(&["analyze", "--train", "thalys", "--speed-kmh", "1e-300", "--json"], t.path(), &["1e-300"]);
    refused_in(&["analyze", "--train", "thalys", "--speed-kmh", "5e-324"], t.path(), &["--speed-kmh = 5e-324 km/h"]);
    refused_in(
        &["analyze", "--train", "thalys", "--wavelength-m", "1e-300,1e300"],
        t.path(),
        &["[1e-300, 1e300] m", "between 0.01 and 10000 m"],
    );
    refused_in(&["table", "--trains", "thalys", "--speeds-kmh", "1e308", "--out", "o"], t.path(), &["--speeds-kmh"]);
    let plan = write_file(t.path(), "v.toml", &format!("{PLAN}[scenario]\nspeeds_kmh = [1e308]\n"));
    refused_in(&["sweep", plan.to_str().unwrap(), "--out", "o"], t.path(), &["scenario.speeds_kmh = 1e308 km/h"]);
    assert!(!t.path().join("o").exists());
}

// --- Strict input -----------------------------------------------------------------------------

#[test]
fn arrays_of_the_wrong_length_are_refused_naming_key_and_line() {
    let t = tempdir();
    let b = write_file(t.path(), "b.toml", &format!("{}\n[bounds]\nc2z = [20e3, 40e3, 80e3]\n", thalys_with("", "")));
    let line = read(&b).iter().filter(|&&c| c == b'\n').count();
    refused_in(
        &["analyze", "--config", b.to_str().unwrap()],
        t.path(),
        &[&format!("b.toml, line {line}: bounds.c2z: 3 values given, exactly 2 expected")],
    );
    let f =
        write_file(t.path(), "f.toml", &format!("{}\n[element_factors]\nk1z = [1, 1, 1, 1, 1]\n", thalys_with("", "")));
    refused_in(
        &["analyze", "--config", f.to_str().unwrap()],
        t.path(),
        &["element_factors.k1z: 5 values given, exactly 4 expected"],
    );
    let f = write_file(t.path(), "g.toml", &format!("{}\n[element_factors]\nc2z = [1]\n", thalys_with("", "")));
    refused_in(
        &["analyze", "--config", f.to_str().unwrap()],
        t.path(),
        &["element_factors.c2z: 1 values given, exactly 2 expected"],
    );
    let plan = write_file(t.path(), "w.toml", &format!("{PLAN}[scenario]\nwavelength_m = [1, 150, 9999]\n"));
    refused_in(
        &["sweep", plan.to_str().unwrap(), "--out", "o"],
        t.path(),
        &["w.toml, line 9: scenario.wavelength_m: 3 values"],
    );
    assert!(!t.path().join("o").exists());
}

#[test]
fn profiles_follow_the_header_rule_and_refuse_extra_columns() {
    let t = tempdir();
    let sim = |name: &str, text: &str| {
        let p = write_file(t.path(), name, text);
        run(
            &[
                "simulate",
                "--train",
                "thalys",
                "--input",
                &format!("profile={}", p.display()),
                "--speed-kmh",
                "36",
                "--duration",
                "1",
                "--out",
                &format!("{name}.out"),
            ],
            t.path(),
        )
    };
    // 10 m/s for 1 s after a run-in of at most 25 s: 300 m of profile after the wheelbase.
    let rows =
        |from: usize| (from..=60).map(|i| format!("{},{}\n", i * 10, 0.001 * (i % 3) as f64)).collect::<String>();
    // An unparsable first row is no longer dropped as a header.
    let o = sim("bad.csv", &format!("0,zero\n{}", rows(1)));
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("bad.csv, line 1") && stderr(&o).contains("'0,zero'"), "{}", stderr(&o));
    // A header must name its columns.
    let o = sim("named.csv", &format!("x,z\n{}", rows(0)));
    assert!(
        stderr(&o).contains("named.csv, line 1") && stderr(&o).contains("distance_m,elevation_m"),
        "{}",
        stderr(&o)
    );
    // A third column is refused, as in spectra.
    let o = sim("three.csv", &format!("distance_m,elevation_m\n0,0,1\n{}", rows(1)));
    assert!(stderr(&o).contains("three.csv, line 2") && stderr(&o).contains("3 columns"), "{}", stderr(&o));
    // A byte-order mark is not part of the header, and a numeric first row is data: with the
    // mark the file parses the same as without it.
    ok(&sim("bom.csv", &format!("\u{feff}distance_m,elevation_m\n{}", rows(0))));
    ok(&sim("plain.csv", &format!("distance_m,elevation_m\n{}", rows(0))));
    assert_eq!(read(&t.path().join("bom.csv.out/history.csv")), read(&t.path().join("plain.csv.out/history.csv")));
    ok(&sim("bomdata.csv", &format!("\u{feff}{}", rows(0))));
    assert_eq!(read(&t.path().join("bomdata.csv.out/history.csv")), read(&t.path().join("plain.csv.out/history.csv")));
    // Too few rows name a real line, never line 0.
    let o = sim("short.csv", "distance_m,elevation_m\n0,0\n");
    assert!(stderr(&o).contains("short.csv, line 2") && !stderr(&o).contains("line 0"), "{}", stderr(&o));
}

#[test]
fn a_byte_order_mark_is_dropped_from_every_file_read() {
    let t = tempdir();
    let cfg = thalys_with("", "");
    let spectrum = "# omega_unit = rad/m\n# sided = one\n0.001,1e-3\n0.1,1e-5\n10,1e-9\n";
    write_file(t.path(), "plain.toml", &cfg);
    write_file(t.path(), "bom.toml", &format!("\u{feff}{cfg}"));
    write_file(t.path(), "plain.csv", spectrum);
    write_file(t.path(), "bom.csv", &format!("\u{feff}{spectrum}"));
    let json = |c: &str, s: &str| {
        let o = run(&["analyze", "--config", c, "--track", s, "--json"], t.path());
        ok(&o);
        let mut v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
        // Only the file name of the track differs.
        v["scenario"]["track"] = serde_json::Value::Null;
        v
    };
    assert_eq!(json("bom.toml", "bom.csv"), json("plain.toml", "plain.csv"));
    let plan = write_file(t.path(), "p.toml", &format!("\u{feff}{PLAN}"));
    ok(&run(&["sweep", plan.to_str().unwrap(), "--out", "w", "--quiet"], t.path()));
}

#[test]
fn json_never_holds_null_for_a_number_that_was_given() {
    let t = tempdir();
    // Every optional number given (elements, wheelset mass, flexible body), at the corners of
    // the documented speed and wavelength ranges: each is reported as a number, none as null.
    let sets = ["k1s=5e7", "k2s=5e6", "k2r=1.5e6", "c2r=60e3", "m_w=1500"];
    let nulls = |v: &serde_json::Value| {
        fn walk(v: &serde_json::Value, at: String, out: &mut Vec<String>) {
            match v {
                serde_json::Value::Null => out.push(at),
                serde_json::Value::Object(m) => m.iter().for_each(|(k, x)| walk(x, format!("{at}.{k}"), out)),
                serde_json::Value::Array(a) => {
                    a.iter().enumerate().for_each(|(i, x)| walk(x, format!("{at}[{i}]"), out))
                }
                _ => {}
            }
        }
        let mut out = Vec::new();
        walk(v, String::new(), &mut out);
        out
    };
    for (speed, band) in [("0.1", "0.01,10000"), ("1000", "0.01,0.02"), ("0.1", "9000,10000"), ("1000", "1,150")] {
        let mut args = vec!["analyze", "--train", "thalys", "--json", "--speed-kmh", speed, "--wavelength-m", band];
        args.extend(["--bending-hz", "10"]);
        for s in &sets {
            args.extend(["--set", s]);
        }
        let o = run(&args, t.path());
        ok(&o);
        let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
        assert_eq!(nulls(&v), Vec::<String>::new(), "{speed} km/h, {band} m");
        assert_eq!(v["scenario"]["speed_kmh"].as_f64(), Some(speed.parse().unwrap()));
        assert_eq!(v["elements"]["c2r"].as_f64(), Some(60e3));
        assert_eq!(v["body_flex"]["bending_hz"].as_f64(), Some(10.0), "{}", v["body_flex"]);
    }
    // The speed that gave "speed_kmh": null is refused with its value.
    refused_in(&["analyze", "--train", "thalys", "--speed-kmh", "1e-300", "--json"], t.path(), &["1e-300 km/h"]);
}

#[test]
fn plan_messages_name_the_line_of_the_offending_key() {
    let t = tempdir();
    let cases = [
        (
            PLAN.replace("trains = [\"thalys\"]", "trains = [\n  \"thalys\",\n  \"thalys\",\n]"),
            "line 4",
            "each train once",
        ),
        (format!("{PLAN}[scenario]\npoints = [\"centre\", \"centre\"]\n"), "line 9", "each point once"),
        (format!("{PLAN}[scenario]\ntracks = [\"fra-5\", \"fra-5\"]\n"), "line 9", "each track once"),
        (format!("{PLAN}[scenario]\nspeeds_kmh = [\n200,\n200,\n]\n"), "line 11", "each speed once"),
        (PLAN.replace("max = 100e3", "max = inf"), "line 7", "vars.c2z.max = inf"),
    ];
    for (text, line, what) in cases {
        let p = write_file(t.path(), "l.toml", &text);
        refused_in(&["sweep", p.to_str().unwrap(), "--out", "o"], t.path(), &[&format!("l.toml, {line}"), what]);
    }
}

#[test]
fn repeated_list_entries_are_refused() {
    refused(&["table", "--speeds-kmh", "200,200", "--out", "/nonexistent/x"], &["--speeds-kmh lists 200 twice"]);
    refused(&["table", "--trains", "thalys,thalys", "--out", "/nonexistent/x"], &["--trains lists thalys twice"]);
    refused(
        &["table", "--tracks", "german-low,german-low", "--out", "/nonexistent/x"],
        &["--tracks lists german-low twice"],
    );
    refused(
        &["--train", "thalys", "--speeds-kmh", "250,250", "--out", "/nonexistent/x"],
        &["--speeds-kmh lists 250 twice"],
    );
    refused(
        &["--train", "thalys", "--tracks", "fra-5,fra-5", "--out", "/nonexistent/x"],
        &["--tracks lists fra-5 twice"],
    );
    // Track names are case-insensitive: one track in two spellings is a repeat too.
    refused(
        &["--train", "thalys", "--tracks", "german-low,GERMAN-LOW", "--out", "/nonexistent/x"],
        &["--tracks lists german-low twice"],
    );
    refused(
        &["table", "--trains", "THALYS", "--tracks", "german-low,German-Low", "--out", "/nonexistent/x"],
        &["--tracks lists german-low twice"],
    );
}

// --- Messages name the real key, value, line and file ----------------------------------------

#[test]
fn messages_name_the_offending_key_value_and_file() {
    let t = tempdir();
    let plan = write_file(t.path(), "m.toml", &PLAN.replace("max = 100e3", "max = inf"));
    refused_in(&["sweep", plan.to_str().unwrap(), "--out", "o"], t.path(), &["m.toml, line 7", "vars.c2z.max = inf"]);
    let plan = write_file(t.path(), "n.toml", &PLAN.replace("min = 10e3", "min = nan"));
    refused_in(&["sweep", plan.to_str().unwrap(), "--out", "o"], t.path(), &["vars.c2z.min = NaN"]);
    // merge: a file it cannot write is named (best.csv is a link to a full device, in the
    // folder of a merge that was killed: its lock, no manifest).
    write_file(t.path(), "p.toml", PLAN);
    for i in 1..=2 {
        ok(&run(&["sweep", "p.toml", "--shard", &format!("{i}/2"), "--quiet"], t.path()));
    }
    std::fs::create_dir(t.path().join("m")).unwrap();
    write_file(&t.path().join("m"), ".lock", "");
    std::os::unix::fs::symlink("/dev/full", t.path().join("m/best.csv")).unwrap();
    let o = run(&["merge", "results/h/shard-1-of-2", "results/h/shard-2-of-2", "--out", "m"], t.path());
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("cannot write m/best.csv: No space left"), "{}", stderr(&o));
    assert!(!t.path().join("m/manifest.json").exists(), "a failed merge was marked complete");
    // A shard whose cases.csv cannot be read is named.
    std::fs::remove_file(t.path().join("results/h/shard-2-of-2/cases.csv")).unwrap();
    std::fs::create_dir(t.path().join("results/h/shard-2-of-2/cases.csv")).unwrap();
    let o = run(&["merge", "results/h/shard-1-of-2", "results/h/shard-2-of-2", "--out", "m2"], t.path());
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("results/h/shard-2-of-2/cases.csv"), "{}", stderr(&o));
}

#[test]
fn an_edited_or_removed_plan_toml_is_refused_on_resume() {
    let t = tempdir();
    let plan = write_file(t.path(), "p.toml", PLAN);
    let p = plan.to_str().unwrap();
    ok(&run(&["sweep", p, "--out", "o", "--quiet"], t.path()));
    let saved = t.path().join("o/plan.toml");
    // Edited: a different plan hash than the manifest's.
    std::fs::write(&saved, PLAN.replace("points = 3", "points = 4")).unwrap();
    refused_in(&["sweep", p, "--out", "o", "--quiet"], t.path(), &["o/plan.toml was changed", "plan hash"]);
    // Comments only: the same plan, accepted.
    std::fs::write(&saved, format!("# a note\n{PLAN}")).unwrap();
    assert!(ok(&run(&["sweep", p, "--out", "o", "--quiet"], t.path())).contains("nothing to do: all"));
    // Removed.
    std::fs::remove_file(&saved).unwrap();
    refused_in(&["sweep", p, "--out", "o", "--quiet"], t.path(), &["o/plan.toml is missing"]);
    // A different plan of the same name in the default folder goes to the next name.
    ok(&run(&["sweep", p, "--quiet"], t.path()));
    let other = write_file(t.path(), "q.toml", &PLAN.replace("points = 3", "points = 2"));
    let err = ok(&run(&["sweep", other.to_str().unwrap(), "--quiet"], t.path()));
    assert!(err.contains("results/h holds another sweep") && err.contains("results/h-2"), "{err}");
    assert!(ok(&run(&["sweep", p, "--quiet"], t.path())).contains("nothing to do: all"));
}

#[test]
fn minus_inf_and_minus_nan_are_values_of_every_float_option_refused_as_not_finite() {
    // clap reads "-inf" as the short flags -i -n -f unless the option takes hyphen values: every
    // float option does, so the value reaches the check that names the option.
    let t = tempdir();
    let analyze = ["analyze", "--train", "thalys"];
    for (flag, value, needle) in [
        ("--speed-kmh", "-inf", "--speed-kmh = -inf"),
        ("--speed-kmh", "-nan", "--speed-kmh = NaN"),
        ("--bending-hz", "-inf", "--bending-hz = -inf"),
        ("--bending-hz", "-nan", "--bending-hz = NaN"),
        ("--wavelength-m", "-inf,150", "--wavelength-m: wavelength band = [-inf, 150] m"),
    ] {
        refused_in(&[&analyze[..], &[flag, value]].concat(), t.path(), &[needle]);
    }
    let flexible = [&analyze[..], &["--bending-hz", "10"]].concat();
    refused_in(&[&flexible[..], &["--bending-zeta", "-inf"]].concat(), t.path(), &["--bending-zeta", "-inf"]);
    refused_in(&[&flexible[..], &["--body-length-m", "-inf"]].concat(), t.path(), &["--body-length-m", "-inf"]);
    let optimize = ["--train", "thalys", "--quiet", "--out", "o"];
    refused_in(&[&optimize[..], &["--speeds-kmh", "250,-inf"]].concat(), t.path(), &["--speeds-kmh contains -inf"]);
    refused_in(&[&optimize[..], &["--bounds", "-inf,2"]].concat(), t.path(), &["--bounds = -inf,2"]);
    let timed = [&optimize[..], &["--input", "sine"]].concat();
    refused_in(&[&timed[..], &["--duration", "-inf"]].concat(), t.path(), &["--duration = -inf"]);
    refused_in(&[&timed[..], &["--dt", "-nan"]].concat(), t.path(), &["dt = NaN"]);
    let simulate = ["simulate", "--train", "thalys", "--input", "sine"];
    refused_in(&[&simulate[..], &["--duration", "-inf"]].concat(), t.path(), &["--duration", "duration = -inf"]);
    refused_in(&[&simulate[..], &["--dt", "-inf"]].concat(), t.path(), &["--dt: dt = -inf"]);
    let table = ["table", "--trains", "thalys", "--quiet", "--out", "t"];
    refused_in(&[&table[..], &["--speeds-kmh", "-nan"]].concat(), t.path(), &["--speeds-kmh contains NaN"]);
    refused_in(&[&table[..], &["--wavelength-m", "1,-nan"]].concat(), t.path(), &["--wavelength-m", "NaN"]);
    assert!(!t.path().join("o").exists() && !t.path().join("t").exists());
}

/// Runs `args` and waits at most `limit` for it (a guard against a command that never returns,
/// not a measure of speed): its output, or a failure naming the command.
fn finishes_within(args: &[&str], limit: Duration) -> std::process::Output {
    let mut child = bin().args(args).stdout(Stdio::piped()).stderr(Stdio::piped()).spawn().unwrap();
    let t0 = Instant::now();
    while child.try_wait().unwrap().is_none() {
        if t0.elapsed() > limit {
            child.kill().unwrap();
            panic!("rideopt {} did not return within {limit:?}", args.join(" "));
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    child.wait_with_output().unwrap()
}

#[test]
fn the_modal_analysis_returns_for_end_bushes_far_stiffer_or_softer_than_their_dampers() {
    // SPEC §10 end stiffness: a bush stiff against its damper puts four equal roots at
    // −k1s/c1z far above the body modes, a soft one makes the damper ineffective; the QR
    // iteration of the modal analysis (every scenario samples the modes over its box) cycled
    // forever on such state matrices. Each run must finish and give a finite W_z: the stiff
    // bush on a near-zero damper and the soft bush both leave the primary stage undamped.
    for set in [
        &["--set", "k1s=1e8", "--set", "c1z=100"][..],
        &["--set", "k1s=1e13"],
        &["--set", "k1s=1e3"],
        &["--set", "k1s=1e5", "--set", "c1z=4e6"],
    ] {
        let mut args = vec!["analyze", "--train", "thalys"];
        args.extend_from_slice(set);
        let o = finishes_within(&args, Duration::from_secs(300));
        ok(&o);
        let text = String::from_utf8(o.stdout).unwrap();
        let wz: f64 = text
            .lines()
            .find(|l| l.trim_start().starts_with("centre "))
            .and_then(|l| l.split_whitespace().nth(1))
            .and_then(|w| w.parse().ok())
            .unwrap_or_else(|| panic!("{set:?}: no centre row in {text}"));
        assert!(wz.is_finite() && wz > 1.0 && wz < 5.0, "{set:?}: W_z {wz}");
    }
    let o = finishes_within(&["analyze", "--train", "ice3", "--set", "k1s=1e12"], Duration::from_secs(300));
    ok(&o);
}

#[test]
fn folders_of_other_runs_and_of_the_user_are_refused_by_every_writer_and_left_as_they_were() {
    let dir = tempdir();
    let d = dir.path();
    let snapshot = |p: &Path| {
        let mut v: Vec<(String, Vec<u8>)> = std::fs::read_dir(p)
            .unwrap()
            .map(|e| e.unwrap())
            .filter(|e| e.file_type().unwrap().is_file())
            .map(|e| (e.file_name().to_string_lossy().into_owned(), read(&e.path())))
            .collect();
        v.sort();
        v
    };
    // A complete optimisation: analyze --plots would replace its figures with another train's.
    ok(&run(&["--train", "thalys", "--vars", "c2z", "--quiet", "--out", "opt"], d));
    let before = snapshot(&d.join("opt"));
    refused_in(&["analyze", "--train", "ice3", "--plots", "opt"], d, &["opt", "does not write", "--plots"]);
    assert_eq!(snapshot(&d.join("opt")), before);
    // analyze --plots into its own folder again: replaced, as documented.
    ok(&run(&["analyze", "--train", "ice3", "--plots", "figs"], d));
    ok(&run(&["analyze", "--train", "thalys", "--plots", "figs"], d));
    // reproduce into a folder holding the user's notes.
    std::fs::create_dir(d.join("mine")).unwrap();
    write_file(&d.join("mine"), "report.md", "my own report\n");
    write_file(&d.join("mine"), "notes.txt", "keep me\n");
    let mine = snapshot(&d.join("mine"));
    refused_in(&["reproduce", "--out", "mine"], d, &["mine", "notes.txt", "--out"]);
    assert_eq!(snapshot(&d.join("mine")), mine);
    // A finished sweep: optimize, simulate and merge do not write into it.
    write_file(
        d,
        "p.toml",
        "name = \"p\"\ntrains = [\"thalys\"]\nmethod = \"sobol\"\npoints = 16\n[vars.c2z]\nmin = 10e3\nmax = 100e3\n",
    );
    ok(&run(&["sweep", "p.toml", "--out", "sw", "--quiet"], d));
    let sw = snapshot(&d.join("sw"));
    refused_in(&["--train", "thalys", "--quiet", "--out", "sw"], d, &["sw", "manifest.json"]);
    refused_in(&["simulate", "--train", "thalys", "--input", "step", "--out", "sw"], d, &["sw", "manifest.json"]);
    assert_eq!(snapshot(&d.join("sw")), sw);
    // merge into the user's folder and into a complete optimisation.
    for i in 1..=2 {
        ok(&run(&["sweep", "p.toml", "--shard", &format!("{i}/2"), "--out", &format!("s{i}"), "--quiet"], d));
    }
    std::fs::create_dir(d.join("user")).unwrap();
    write_file(&d.join("user"), "cases.csv", "my measured cases\n");
    let user = snapshot(&d.join("user"));
    refused_in(&["merge", "s1", "s2", "--out", "user", "--quiet"], d, &["user", "not an earlier merge"]);
    assert_eq!(snapshot(&d.join("user")), user);
    assert!(!d.join("user").join(".lock").exists());
    refused_in(&["merge", "s1", "s2", "--out", "opt", "--quiet"], d, &["opt", "not an earlier merge"]);
    assert_eq!(snapshot(&d.join("opt")), before);
    ok(&run(&["merge", "s1", "s2", "--out", "merged", "--quiet"], d));
}

#[test]
fn a_zero_or_tiny_time_step_is_refused_as_such_before_any_estimate_even_with_the_limits_raised() {
    let t = tempdir();
    let raised = ["--max-memory", "99999999T", "--max-disk", "99999999T"];
    let mut a = vec!["simulate", "--train", "thalys", "--input", "step", "--dt", "1e-300", "--out", "s"];
    a.extend(raised);
    refused_in(&a, t.path(), &["dt = 1e-300", "at most 1e9 time steps"]);
    let mut a = vec!["--train", "thalys", "--input", "sine", "--dt", "1e-300", "--quiet", "--out", "o"];
    a.extend(raised);
    refused_in(&a, t.path(), &["dt = 1e-300", "at most 1e9 time steps"]);
    refused_in(
        &["--train", "thalys", "--input", "sine", "--dt", "0", "--quiet", "--out", "o"],
        t.path(),
        &["dt = 0", "> 0 s"],
    );
    assert!(!t.path().join("s").exists() && !t.path().join("o").exists());
}

#[test]
fn thread_counts_shard_counts_and_negative_sizes_are_refused_with_the_flag() {
    let t = tempdir();
    write_file(t.path(), "p.toml", PLAN);
    refused_in(
        &["--train", "thalys", "--jobs", "5000", "--quiet", "--out", "o"],
        t.path(),
        &["--jobs = 5000", "1 to 1024"],
    );
    refused_in(&["table", "--jobs", "1025", "--quiet"], t.path(), &["--jobs = 1025", "1 to 1024"]);
    refused_in(&["sweep", "p.toml", "--jobs", "2000", "--quiet"], t.path(), &["--jobs = 2000", "1 to 1024"]);
    refused_in(&["sweep", "p.toml", "--shard", "1/100000", "--quiet"], t.path(), &["--shard 1/100000", "at most"]);
    refused_in(&["sweep", "p.toml", "--shard", "-1/2", "--quiet"], t.path(), &["--shard = -1/2", "1 <= I <= N"]);
    let o = run(&["--train", "thalys", "--max-memory", "-1G", "--quiet", "--out", "o"], t.path());
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("'-1G' for '--max-memory"), "{}", stderr(&o));
    assert!(!t.path().join("o").exists() && !t.path().join("results").exists());
}

#[test]
fn the_grid_returns_for_a_suspension_that_puts_a_pole_on_the_axis() {
    // Secondary stiffness and damping of 1e100 against a 1e7 kg body pass the rate limit
    // (k/m, c/m ≤ 1e100) but leave the modal analysis only round-off for the slow modes: a
    // pole at (or next to) σ = 0 inside the band split its panel every round, one panel more
    // each time, and the pole-aware refinement ran for max_nodes rounds (over 10 minutes).
    // It now stops after as many rounds as the error-driven refinement and says the grid does
    // not converge (or, where it does, reports as usual): exit 0 or 2, never a panic or a hang.
    let o = finishes_within(
        &["analyze", "--train", "thalys", "--set", "m_c=1e7", "--set", "k2z=1e100", "--set", "c2z=1e100"],
        Duration::from_secs(300),
    );
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(matches!(o.status.code(), Some(0) | Some(2)), "{err}");
    assert!(!err.contains("panicked"), "{err}");
}

/// `analyze --set k2z=1e100` printed W_z 4.43 at all three body points with exit code 0: the
/// model loses precision long before it overflows (the rate limit of 1e100 against the masses
/// let it through). Thalys's figures stay put up to k2z = 1e20 N/m and are wrong from 1e25 to
/// 1e30. Stiffnesses above 1e14 N/m and dampings above 1e12 N s/m (src/limits.rs) are refused
/// with their key, from --set and from a vehicle file; at the limits the figures are those of
/// a rigid link (k2z, c2z = 1e9: the model is rigid in effect from there).
#[test]
fn stiffnesses_and_dampings_beyond_their_limits_are_refused_not_reported() {
    let t = tempdir();
    for (set, want) in [
        ("k2z=1e100", "vehicle.k2z (from k2z=1e100) = 1e100 N/m is not allowed: a stiffness > 0 and at most 1e14 N/m"),
        ("k1z=2e14", "vehicle.k1z (from k1z=2e14) = 2e14 N/m is not allowed: a stiffness > 0 and at most 1e14 N/m"),
        ("c2z=1e20", "vehicle.c2z (from c2z=1e20) = 1e20 N s/m is not allowed: a damping > 0 and at most 1e12 N s/m"),
        ("c1z=2e12", "vehicle.c1z (from c1z=2e12) = 2e12 N s/m is not allowed: a damping > 0 and at most 1e12 N s/m"),
        ("k2s=1e15", "vehicle.k2s (from k2s=1e15) = 1e15 N/m is not allowed: a stiffness > 0 and at most 1e14 N/m"),
    ] {
        refused_in(&["analyze", "--train", "thalys", "--set", set], t.path(), &[want]);
    }
    let cfg = write_file(t.path(), "c.toml", &thalys_with("c2z = 40e3 ", "c2z = 1e20 "));
    refused_in(
        &["analyze", "--config", cfg.to_str().unwrap()],
        t.path(),
        &["c.toml, line 20: vehicle.c2z = 1e20 N s/m is not allowed: a damping > 0 and at most 1e12 N s/m"],
    );
    let wz = |sets: &[&str]| -> Vec<f64> {
        let mut args = vec!["analyze", "--train", "thalys", "--json"];
        for s in sets {
            args.extend(["--set", s]);
        }
        let o = run(&args, t.path());
        ok(&o);
        let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
        ["centre", "front", "rear"].iter().map(|p| v["points"][p]["wz"].as_f64().unwrap()).collect()
    };
    let (rigid, limit) = (wz(&["k2z=1e9", "c2z=1e9"]), wz(&["k2z=1e14", "c2z=1e12"]));
    for (r, l) in rigid.iter().zip(&limit) {
        assert!((l / r - 1.0).abs() < 1e-3, "W_z at the limits {limit:?}, rigid {rigid:?}");
    }
}

/// A tabulated spectrum with an absurd value (one row of 1e308 m²/(rad/m)) gave W_z of 4.8e36
/// and strokes of 1e120 mm with exit code 0. Every command that takes a track now refuses a
/// spectrum whose profile rms over the band is above 1 m, naming the track, the band and the
/// rms; a plan naming it is refused by check with its line.
#[test]
fn a_track_spectrum_of_absurd_roughness_is_refused() {
    let d = tempdir();
    write_file(
        d.path(),
        "big.csv",
        "# omega_unit = rad/m\n# sided = one\n0.001,1e-3\n0.01,1e308\n10,1e-9\n100,1e-12\n",
    );
    let says = ["profile rms of track 'big.csv' over wavelengths 1 to 150 m", "is not allowed: at most 1 m"];
    refused_in(&["analyze", "--train", "thalys", "--track", "big.csv"], d.path(), &says);
    refused_in(&["optimize", "--train", "thalys", "--track", "big.csv"], d.path(), &says);
    write_file(
        d.path(),
        "p.toml",
        "name = \"p\"\ntrains = [\"thalys\"]\nmethod = \"grid\"\npoints = 3\n[scenario]\ntracks = [\"big.csv\"]\n\
         [vars.c2z]\nmin = 1e4\nmax = 1e5\n",
    );
    refused_in(&["check", "p.toml"], d.path(), &["p.toml, line 6: ", says[0]]);
    refused_in(&["sweep", "p.toml"], d.path(), &["p.toml, line 6: ", says[0]]);
    assert!(!d.path().join("results").exists());
}

#[test]
fn temporaries_a_killed_sweep_left_are_removed_when_its_folder_is_opened_again() {
    // A kill between writing a file's temporary and renaming it leaves `.rideopt-tmp-*` (e.g.
    // pareto.svg during the post-processing); the next run into the folder, which holds its
    // lock, removes them: in a complete folder, in one killed mid-sweep, and in one killed
    // before its manifest, in both formats.
    let t = tempdir();
    write_file(t.path(), "p.toml", PLAN);
    let plant = |dir: &Path| {
        for n in ["pareto.svg", "manifest.json", "cases.csv"] {
            write_file(dir, &format!(".rideopt-tmp-99999-0-{n}"), "half a file");
        }
    };
    let temporaries = |dir: &Path| -> Vec<String> {
        std::fs::read_dir(dir)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .filter(|n| n.starts_with(".rideopt-tmp-"))
            .collect()
    };
    for format in ["csv", "parquet"] {
        let o = t.path().join(format);
        let args = ["sweep", "p.toml", "--out", format, "--quiet", "--format", format];
        ok(&run(&args, t.path()));
        plant(&o);
        ok(&run(&args, t.path()));
        assert_eq!(temporaries(&o), Vec::<String>::new(), "{format}: complete folder");
        // Killed mid-sweep: the manifest says running.
        let m = std::fs::read_to_string(o.join("manifest.json")).unwrap();
        std::fs::write(o.join("manifest.json"), m.replace("\"status\": \"complete\"", "\"status\": \"running\""))
            .unwrap();
        plant(&o);
        ok(&run(&args, t.path()));
        assert_eq!(temporaries(&o), Vec::<String>::new(), "{format}: folder of a killed sweep");
        // Killed before its manifest: the lock, the plan and the temporaries.
        let k = t.path().join(format!("{format}-k"));
        std::fs::create_dir(&k).unwrap();
        write_file(&k, ".lock", "");
        write_file(&k, "plan.toml", PLAN);
        plant(&k);
        let dir = format!("{format}-k");
        ok(&run(&["sweep", "p.toml", "--out", &dir, "--quiet", "--format", format], t.path()));
        assert_eq!(temporaries(&k), Vec::<String>::new(), "{format}: folder killed before its manifest");
        assert!(std::fs::read_to_string(k.join("manifest.json")).unwrap().contains("\"status\": \"complete\""));
    }
}

#[test]
fn a_changed_train_or_track_file_is_named_value_by_value_and_not_blamed_on_the_plan() {
    let t = tempdir();
    let thalys = include_str!("../../configs/thalys.toml");
    write_file(t.path(), "car.toml", thalys);
    let mut track = String::from("# omega_unit = rad/m\n# sided = one\n");
    for i in 0..40 {
        let omega = 0.01 * 1.2f64.powi(i);
        track += &format!("{omega}, {}\n", 1e-6 / (omega * omega + 0.01));
    }
    write_file(t.path(), "trk.csv", &track);
    let plan =
        PLAN.replace("trains = [\"thalys\"]", "trains = [\"car.toml\"]") + "[scenario]\ntracks = [\"trk.csv\"]\n";
    write_file(t.path(), "p.toml", &plan);
    ok(&run(&["sweep", "p.toml", "--out", "o", "--quiet"], t.path()));
    // One value of the track file changed: named by its position, the plan not blamed.
    let lines: Vec<&str> = track.lines().collect();
    let mut edited: Vec<String> = lines.iter().map(|l| l.to_string()).collect();
    edited[11] = format!("{}, 2e-6", lines[11].split(',').next().unwrap());
    write_file(t.path(), "trk.csv", &(edited.join("\n") + "\n"));
    let o = run(&["sweep", "p.toml", "--out", "o", "--quiet"], t.path());
    let err = stderr(&o);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(err.contains(".s[9] ") && err.contains(" → 2e-6"), "{err}");
    assert!(err.lines().next().unwrap().len() < 600, "the message lists the changed values only: {err}");
    assert!(err.contains("The plan itself is unchanged, so a train or track file it names has changed"), "{err}");
    assert!(!err.contains("restore the plan"), "{err}");
    // A vehicle value: named by the train's key.
    write_file(t.path(), "trk.csv", &track);
    write_file(t.path(), "car.toml", &thalys.replace("m_c = 26721.0", "m_c = 30000.0"));
    let o = run(&["sweep", "p.toml", "--out", "o", "--quiet"], t.path());
    let err = stderr(&o);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(err.contains("trains.thalys.vehicle.m_c 26721.0 → 30000.0"), "{err}");
    assert!(err.contains("The plan itself is unchanged"), "{err}");
}

#[test]
fn plan_and_folder_messages_say_what_is_wrong_in_words() {
    let t = tempdir();
    write_file(t.path(), "p.toml", PLAN);
    // A file on the way to the output folder is named.
    write_file(t.path(), "afile", "");
    refused_in(&["sweep", "p.toml", "--out", "afile/sub"], t.path(), &["afile is a file, not a folder"]);
    // A variable's own points outside a grid: the value and why.
    let lhs = PLAN.replace("\"grid\"", "\"lhs\"") + "points = 3\n";
    write_file(t.path(), "l.toml", &lhs);
    refused_in(
        &["sweep", "l.toml", "--dry-run"],
        t.path(),
        &["vars.c2z.points = 3", "method = \"lhs\" takes the plan's points"],
    );
    // A grid too large: the designs its points make.
    let huge = PLAN.replace("points = 3", "points = 100000")
        + "[vars.k2z]\nmin = 1e6\nmax = 3e6\n[vars.c1z]\nmin = 1e4\nmax = 9e4\n";
    write_file(t.path(), "h.toml", &huge);
    refused_in(&["sweep", "h.toml", "--dry-run"], t.path(), &["points = 100000", "here 1.000e15 designs per scenario"]);
}

#[test]
fn a_file_size_limit_is_an_error_naming_the_file_not_a_killed_process() {
    // Under `ulimit -f` a write past the limit raises SIGXFSZ, which would kill the process
    // and leave its temporary file; ignored, the write fails and is reported as a full disk is.
    let t = tempdir();
    let cmd = format!(
        "ulimit -f 100; exec {} simulate --train thalys --input track --duration 20 --out uf",
        env!("CARGO_BIN_EXE_rideopt")
    );
    let o = Command::new("sh").arg("-c").arg(&cmd).current_dir(t.path()).output().unwrap();
    let err = stderr(&o);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(err.contains("uf/history.csv") && err.contains("File too large"), "{err}");
    if let Ok(rd) = std::fs::read_dir(t.path().join("uf")) {
        for e in rd {
            let n = e.unwrap().file_name().to_string_lossy().into_owned();
            assert!(!n.starts_with(".rideopt-tmp-") && n != ".complete", "{n} left");
        }
    }
}
