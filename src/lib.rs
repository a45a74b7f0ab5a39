//! # rideopt
//!
//! Vertical ride-comfort analysis and suspension parameter optimisation for railway vehicles,
//! on the 6-DOF half-car model of SPEC.md (body bounce and pitch, two bogies in bounce and
//! pitch, four wheelsets following the track).
//!
//! The data flow:
//! config → validated parameters and scenario → linear model → response spectrum or time
//! history → comfort index → objective → optimiser / sweep → report.
//!
//! * [`config`]: TOML vehicle files, validated once into [`model::Vehicle`].
//! * [`model`]: M-C-K assembly, state space, block structure, modal analysis.
//! * [`excitation`]: track spectra and time-domain inputs.
//! * [`response`]: frequency-domain and time-domain responses.
//! * [`comfort`]: Sperling, ISO 2631-1 / EN 12299 weightings and scales.
//! * [`evaluate`]: `evaluate(design, scenario) -> Evaluation`, the one path every command uses.
//! * [`optimize`]: design space, objective, bounded Nelder–Mead, constraints with the clarabel
//!   projection step, multipliers.
//! * [`sweep`]: plans (grid, Latin hypercube, Sobol, Saltelli), rows, resume and shard logic.
//! * [`report`]: text, JSON, CSV and SVG writers; [`check`]: plausibility checks of the inputs.
//! * [`rng`]: the one seeded generator (SplitMix64); [`util`]: small shared helpers.
//! * [`limits`]: the documented input ranges; [`budget`]: memory and disk estimates of a run
//!   from its inputs, so the command line can refuse an oversized run before any work.
//!
//! The library does no I/O: it takes values and returns values; writers take any `io::Write`.
#![warn(missing_docs)]
#![deny(clippy::float_cmp)]
#![allow(clippy::needless_range_loop)]
// Units are written in brackets in doc comments (`/// [m/s²]`), not links.
#![allow(rustdoc::broken_intra_doc_links)]

pub mod budget;
pub mod check;
pub mod comfort;
pub mod config;
pub mod error;
pub mod evaluate;
pub mod excitation;
pub mod limits;
pub mod model;
pub mod optimize;
pub mod report;
pub mod response;
pub mod rng;
pub mod settings;
pub mod sweep;
pub mod util;

pub use error::{Error, Result};
