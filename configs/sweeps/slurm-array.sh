#!/bin/bash
# One sweep split over a Slurm job array: one shard per task (not one case per task).
# Each task runs the contiguous block of case ids of its shard and writes its own folder
# results/<name>/shard-I-of-N/; a task that is killed or preempted resumes where it stopped
# when it is started again (same command). From the repository's top folder, after the
# README's `cargo build --release`:
#
#   sbatch configs/sweeps/slurm-array.sh                                  # 16 tasks
#   target/release/rideopt merge results/all-trains-sobol/shard-*-of-16   # -> results/all-trains-sobol/
#
# The binary is $SLURM_SUBMIT_DIR/target/release/rideopt (set RIDEOPT to use another), the
# plan configs/sweeps/all-trains-sobol.toml (set PLAN; paths relative to the submit folder),
# the logs go to results/ (part of every clone). merge checks that every case is present
# exactly once (same plan hash in every folder) and writes one cases.csv plus best.csv,
# pareto.csv and the plots. tests/slurm/one-task.sh runs one task as Slurm would.
# FORMAT=parquet writes Parquet datasets (cases/ folders) instead of cases.csv.
#SBATCH --job-name=rideopt-sweep
#SBATCH --array=1-16
#SBATCH --cpus-per-task=8
#SBATCH --mem=1G
#SBATCH --time=02:00:00
#SBATCH --requeue
#SBATCH --output=results/slurm-%x-%A_%a.out

set -euo pipefail
cd "${SLURM_SUBMIT_DIR:?submit with sbatch from the top folder of the repository}"
RIDEOPT=${RIDEOPT:-$SLURM_SUBMIT_DIR/target/release/rideopt}
if [[ ! -x $RIDEOPT ]]; then
  echo "error: $RIDEOPT not found: run 'cargo build --release' in $SLURM_SUBMIT_DIR first (or set RIDEOPT)" >&2
  exit 2
fi
PLAN=${PLAN:-configs/sweeps/all-trains-sobol.toml}
# Shard I of N from the task id of a contiguous array (--array=1-16 and --array=0-15 alike).
N=${SLURM_ARRAY_TASK_COUNT:?run as a job array: sbatch --array=1-N}
I=$((SLURM_ARRAY_TASK_ID - ${SLURM_ARRAY_TASK_MIN:-1} + 1))

exec "$RIDEOPT" sweep "$PLAN" --shard "$I/$N" --jobs "${SLURM_CPUS_PER_TASK:-1}" --format "${FORMAT:-csv}" --quiet
