//! The one integration-test binary (as ripgrep does): every test of the real `rideopt` binary
//! and of the library's public API across modules, one module per area, with the shared
//! helpers in `util`. One executable links faster than one per file and runs the tests in one
//! process (each binary run is still its own process).

mod analyze;
mod check;
mod columns;
mod constrained;
mod elements_input;
mod elements_time;
mod figures;
mod flex_freq;
mod flex_input;
mod flex_reports;
mod flex_time;
mod fuzz;
mod grammar;
mod grid_convergence;
mod hardening;
mod optimize;
mod reproduce;
mod simulate;
mod slurm;
mod sweep;
mod sweep_parquet;
mod time_domain;
mod util;
