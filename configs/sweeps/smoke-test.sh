#!/bin/bash
# Smoke test of the cluster examples beside this script: for each one, fake its index variable
# and run shard 1 of 4 of a tiny plan in a temporary folder of its own (removed at the end; the
# current folder and its results/ are left alone), then check that the shard folder is complete
# and holds the right case ids. Needs `rideopt` on PATH (the integration tests put the freshly
# built binary there: tests/cli/sweep_parquet.rs).
#
#   slurm       SLURM_ARRAY_TASK_ID=1 SLURM_ARRAY_TASK_COUNT=4 (and SLURM_SUBMIT_DIR, RIDEOPT) bash slurm-array.sh
#   kubernetes  JOB_COMPLETION_INDEX=0 SHARDS=4 and the container command of k8s-indexed-job.yaml
#   xargs       FIRST=1 LAST=1 SHARDS=4 bash xargs-shards.sh
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
cd "$work"
cat > tiny.toml <<'PLAN'
name = "tiny"
trains = ["crh2"]
method = "sobol"
points = 32
[vars.c2z]
min = 10e3
max = 150e3
PLAN
check() { # example, what the shard's cases must be ("cases.csv" or "cases")
  local dir=results/tiny/shard-1-of-4
  grep -q '"status": "complete"' "$dir/manifest.json" || { echo "FAIL: $1: shard not complete" >&2; exit 1; }
  tr -d ' \n' < "$dir/manifest.json" | grep -q '"shard":{"index":1,"count":4}' || { echo "FAIL: $1: not shard 1/4" >&2; exit 1; }
  tr -d ' \n' < "$dir/manifest.json" | grep -q '"cases":\[0,8\]' || { echo "FAIL: $1: not cases 0..8" >&2; exit 1; }
  test -e "$dir/$2" || { echo "FAIL: $1: no $dir/$2" >&2; exit 1; }
  echo "ok: $1"
  rm -rf results
}
rm -rf results
SLURM_SUBMIT_DIR="$PWD" RIDEOPT="$(command -v rideopt)" SLURM_ARRAY_TASK_ID=1 SLURM_ARRAY_TASK_COUNT=4 \
  SLURM_CPUS_PER_TASK=1 PLAN=tiny.toml bash "$here/slurm-array.sh"
check slurm cases.csv
cmd=$(sed -n "s/^ *- '\(exec rideopt sweep .*\)'\$/\1/p" "$here/k8s-indexed-job.yaml")
test -n "$cmd" || { echo "FAIL: kubernetes: no container command in k8s-indexed-job.yaml" >&2; exit 1; }
JOB_COMPLETION_INDEX=0 SHARDS=4 JOBS=1 PLAN=tiny.toml sh -c "$cmd"
check kubernetes cases/part-0000000000000-0000000000008.parquet
FIRST=1 LAST=1 SHARDS=4 PARALLEL=1 PLAN=tiny.toml bash "$here/xargs-shards.sh"
check xargs cases.csv
