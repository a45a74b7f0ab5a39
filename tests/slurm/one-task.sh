#!/bin/bash
# Runs one task of configs/sweeps/slurm-array.sh as Slurm would, in a copy of what a fresh
# clone holds: the batch script copied to a spool folder and started from there, the working
# folder the submit folder, only Slurm's variables set (no rideopt on PATH), the binary where
# the README's `cargo build --release` puts it. Task 3 of --array=1-16 with 2 CPUs per task.
#
#   tests/slurm/one-task.sh PATH/TO/rideopt [WORK_DIR]
#
# Checks that the log folder of `#SBATCH --output` exists in a clone and that the shard
# folder results/all-trains-sobol/shard-3-of-16/ is complete; WORK_DIR (default: a temporary
# folder, removed) keeps the submit folder for inspection.
set -euo pipefail
repo=$(cd "$(dirname "$0")/../.." && pwd)
bin=$(realpath "${1:?usage: one-task.sh PATH/TO/rideopt [WORK_DIR]}")
if [[ -n ${2:-} ]]; then
  work=$2
  mkdir -p "$work"
else
  work=$(mktemp -d)
  trap 'rm -rf "$work"' EXIT
fi
submit=$work/clone
spool=$work/spool
mkdir -p "$submit/target/release" "$submit/results" "$spool"
# A fresh clone: configs/ and the tracked results/README.md (.gitignore keeps it).
grep -qx '!/results/README.md' "$repo/.gitignore" || { echo "results/README.md is not tracked" >&2; exit 1; }
cp -r "$repo/configs" "$submit/"
cp "$repo/results/README.md" "$submit/results/"
ln -s "$bin" "$submit/target/release/rideopt"
cp "$repo/configs/sweeps/slurm-array.sh" "$spool/slurm_script"
log=$(sed -n 's/^#SBATCH --output=//p' "$spool/slurm_script")
if [[ ! -d $submit/$(dirname "$log") ]]; then
  echo "the log folder $(dirname "$log") of '#SBATCH --output=$log' is not in a clone (Slurm does not create it)" >&2
  exit 1
fi
cd "$submit"
env -i PATH=/usr/bin:/bin HOME="${HOME:-/tmp}" \
  SLURM_SUBMIT_DIR="$submit" SLURM_JOB_NAME=rideopt-sweep SLURM_ARRAY_JOB_ID=1000 \
  SLURM_ARRAY_TASK_ID=3 SLURM_ARRAY_TASK_MIN=1 SLURM_ARRAY_TASK_MAX=16 SLURM_ARRAY_TASK_COUNT=16 \
  SLURM_CPUS_PER_TASK=2 \
  bash "$spool/slurm_script"
manifest=$submit/results/all-trains-sobol/shard-3-of-16/manifest.json
grep -q '"status": "complete"' "$manifest" || { echo "shard 3 of 16 is not complete: $manifest" >&2; exit 1; }
echo "ok: task 3 of 16 wrote $(dirname "$manifest")"
