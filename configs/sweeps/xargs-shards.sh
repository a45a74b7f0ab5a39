#!/bin/bash
# One sweep split into shards on one big machine, PARALLEL shard processes at a time (each
# single-threaded; `rideopt sweep PLAN --jobs N` in one process uses the cores as well, this
# keeps shards independent: restart any one of them, spread them over NUMA nodes, stop some).
# Shard I writes results/<name>/shard-I-of-SHARDS/; rerunning resumes; then join them:
#
#   PLAN=configs/sweeps/all-trains-sobol.toml SHARDS=16 PARALLEL=16 bash configs/sweeps/xargs-shards.sh
#   rideopt merge results/all-trains-sobol/shard-*-of-16
#
# The line itself, and the same with GNU parallel:
#
#   seq 1 16 | xargs -P 16 -I{} rideopt sweep PLAN.toml --shard {}/16 --jobs 1 --quiet
#   parallel -j 16 rideopt sweep PLAN.toml --shard {}/16 --jobs 1 --quiet ::: $(seq 1 16)
#
# FIRST and LAST pick a range of shard indices (default all); FORMAT=parquet writes datasets.
set -euo pipefail
PLAN=${PLAN:-configs/sweeps/all-trains-sobol.toml}
SHARDS=${SHARDS:-16}
PARALLEL=${PARALLEL:-$(nproc)}
seq "${FIRST:-1}" "${LAST:-$SHARDS}" \
  | xargs -P "$PARALLEL" -I{} rideopt sweep "$PLAN" --shard "{}/$SHARDS" --jobs 1 --format "${FORMAT:-csv}" --quiet
