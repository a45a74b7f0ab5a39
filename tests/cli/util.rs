//! Helpers shared by the integration tests: running the binary, reading its output and files,
//! temporary folders and small fixtures.

use serde_json::Value;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::time::{Duration, Instant};

/// The `rideopt` binary Cargo built for these tests.
pub fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_rideopt"))
}

/// Runs the binary with `args` in the current folder.
pub fn rideopt(args: &[&str]) -> Output {
    bin().args(args).output().expect("the binary runs")
}

/// Runs the binary with `args` in folder `cwd`.
pub fn run(args: &[&str], cwd: &Path) -> Output {
    bin().args(args).current_dir(cwd).output().expect("the binary runs")
}

/// The binary's stderr as text.
pub fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// Asserts the run succeeded and returns its stderr.
pub fn ok(out: &Output) -> String {
    let err = stderr(out);
    assert!(out.status.success(), "rideopt failed: {err}");
    err
}

/// Runs and asserts exit code 2 with one `error:` line containing every `needle`.
pub fn refused(args: &[&str], needles: &[&str]) {
    let o = rideopt(args);
    let err = stderr(&o);
    assert_eq!(o.status.code(), Some(2), "args {args:?}: stderr {err}");
    assert!(!err.contains("panicked"), "panic for {args:?}: {err}");
    assert!(err.starts_with("error:"), "{args:?}: {err}");
    for n in needles {
        assert!(err.contains(n), "{args:?}: message should mention '{n}': {err}");
    }
}

/// A new temporary folder, removed when dropped.
pub fn tempdir() -> tempfile::TempDir {
    tempfile::tempdir().expect("a temporary folder")
}

/// Writes `text` to `dir/name` and returns the path.
pub fn write_file(dir: &Path, name: &str, text: &str) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap_or_else(|e| panic!("{}: {e}", p.display()));
    p
}

/// The bytes of a file, with its name in the panic.
pub fn read(p: &Path) -> Vec<u8> {
    std::fs::read(p).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
}

/// A JSON file.
pub fn read_json(p: &Path) -> Value {
    serde_json::from_slice(&read(p)).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
}

/// The relative deviation |got/want − 1|.
pub fn rel(got: f64, want: f64) -> f64 {
    (got / want - 1.0).abs()
}

/// A JSON summary without its wall-clock time (the only field that may differ between runs).
pub fn without_wall_time(mut v: Value) -> Value {
    if let Some(m) = v.as_object_mut() {
        m.remove("wall_s");
    }
    v
}

/// Every frequency-domain output of an evaluation as one list (indices at every point, the body
/// ends included when present, strokes, wheel loads), for output-by-output comparisons.
pub fn outputs(e: &rideopt::evaluate::Evaluation) -> Vec<f64> {
    let mut v = Vec::new();
    for p in e.points.iter().chain(e.ends.iter().flatten()) {
        v.extend([p.wz, p.wz_seed, p.a_rms, p.aw_sperling, p.aw_wk, p.aw_wb]);
    }
    v.extend(e.secondary_stroke_rms);
    v.extend(e.primary_stroke_rms);
    v.extend(e.wheel_load_rms);
    v.extend(e.wheel_load_ratio_3sigma);
    v
}

/// Polls `done` every `step` until it holds, failing with `what` after `limit` (a guard against a
/// run that never gets there, not a measure of speed).
pub fn wait_until(what: &str, limit: Duration, step: Duration, mut done: impl FnMut() -> bool) {
    let start = Instant::now();
    while !done() {
        assert!(start.elapsed() < limit, "{what}");
        std::thread::sleep(step);
    }
}

/// The length of file `p` in bytes (0 while it does not exist).
pub fn file_len(p: &Path) -> u64 {
    std::fs::metadata(p).map_or(0, |m| m.len())
}
