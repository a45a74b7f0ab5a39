//! Sweeps: plans, parallel runs, resume, shards.
