#!/bin/bash
# One sweep split over a Slurm job array: one shard per task (not one case per task).
# Each task runs the contiguous block of case ids of its shard and writes its own folder
# results/<name>/shard-I-of-N/; a task that is killed or preempted resumes where it stopped
# when it is started again (same command). When all tasks are done, join them:
#
#   sbatch configs/sweeps/slurm-array.sh                     # 16 tasks
#   rideopt merge results/all-trains-sobol/shard-*-of-16     # -> results/all-trains-sobol/
#
# merge checks that every case is present exactly once (same plan hash in every folder)
# and writes one cases.csv plus best.csv, pareto.csv and the plots.
#SBATCH --job-name=rideopt-sweep
#SBATCH --array=1-16
#SBATCH --cpus-per-task=8
#SBATCH --mem=1G
#SBATCH --time=02:00:00
#SBATCH --requeue
#SBATCH --output=logs/%x-%A_%a.out

set -euo pipefail
PLAN=${PLAN:-configs/sweeps/all-trains-sobol.toml}
N=${SLURM_ARRAY_TASK_COUNT:-16}

rideopt sweep "$PLAN" --shard "${SLURM_ARRAY_TASK_ID}/${N}" --jobs "${SLURM_CPUS_PER_TASK:-1}" --quiet
