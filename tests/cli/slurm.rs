//! The Slurm example runs as written (issue 12): `tests/slurm/one-task.sh` starts one task of
//! `configs/sweeps/slurm-array.sh` as Slurm would (spool copy, submit folder of a fresh clone,
//! only Slurm's variables) with this build's binary in the place of target/release/rideopt.

use crate::util::{read_json, tempdir};
use std::process::Command;

#[test]
fn one_array_task_writes_its_shard() {
    let d = tempdir();
    let script = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/slurm/one-task.sh");
    let o = Command::new("bash")
        .args([script, env!("CARGO_BIN_EXE_rideopt"), d.path().to_str().unwrap()])
        .output()
        .expect("bash runs");
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{}{err}", String::from_utf8_lossy(&o.stdout));
    let m = read_json(&d.path().join("clone/results/all-trains-sobol/shard-3-of-16/manifest.json"));
    // The shard rule: ids [floor((I-1) T / N), floor(I T / N)) with T = 4 x 3 x 2 x 4096 = 98304.
    let t: u64 = 4 * 3 * 2 * 4096;
    assert_eq!(m["cases"], serde_json::json!([2 * t / 16, 3 * t / 16]));
    assert_eq!(m["completed_cases"], t / 16);
    // The job ran with the task's CPUs and wrote no log folder of its own.
    assert!(!d.path().join("clone/logs").exists());
}

#[test]
fn a_missing_binary_is_named_with_the_build_command() {
    let d = tempdir();
    let script = concat!(env!("CARGO_MANIFEST_DIR"), "/configs/sweeps/slurm-array.sh");
    let o = Command::new("bash")
        .arg(script)
        .current_dir(d.path())
        .env_clear()
        .env("PATH", "/usr/bin:/bin")
        .env("SLURM_SUBMIT_DIR", d.path())
        .env("SLURM_ARRAY_TASK_ID", "1")
        .env("SLURM_ARRAY_TASK_COUNT", "16")
        .output()
        .expect("bash runs");
    assert_eq!(o.status.code(), Some(2));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("target/release/rideopt not found") && err.contains("cargo build --release"), "{err}");
}
