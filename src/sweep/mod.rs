//! Design sweeps (`rideopt sweep`): plans (full grid, Latin hypercube, Sobol, Saltelli) with stable case
//! ids, the case rows of `cases.csv` formatted in parallel workers, the checks behind resume
//! (torn last line, finished ids), shards and merge, and the post-processing (best designs,
//! Pareto front, heat-map data) computed from the rows as a stream. Everything here works on
//! values, strings and iterators; the command line (`src/cli/sweep.rs`, `merge.rs`) owns the files, the
//! writer thread, Ctrl-C and the progress bar.

pub mod baseline;
pub mod columns;
pub mod dataset;
pub mod float_text;
pub mod layout;
pub mod lhs;
pub mod merge;
pub mod outcome;
pub mod plan;
pub mod post;
pub mod rows;
pub mod run;
pub mod saltelli;
pub mod sobol;

pub use layout::{Index, Layout};
pub use plan::{DesignVar, Method, Plan, PlanFile, Resolver, Scale, Shard};
pub use run::{run, Progress, RunSummary, Sink};
