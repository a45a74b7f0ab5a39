//! The time domain under its former paths (SPEC §2.3): a façade that re-exports the
//! discretisation ([`crate::response::discretise`]), the steppers ([`crate::response::step`]),
//! the history ([`crate::response::history`]), the prepared runs ([`crate::response::runs`])
//! and the time-domain objective ([`crate::evaluate::time`]), so that callers written against
//! `response::time::…` keep working. New code should use those modules directly.

pub use crate::evaluate::time::{time_evaluate, TimeEvaluation, TimeInput, TimeScenario, TimeStatus};
pub use crate::response::discretise::{check_dt, dt_max, step_count};
pub use crate::response::history::{History, HISTORY_COLUMNS};
pub use crate::response::runs::{profile_run, run_in_s, seed_run, synthesize_track, track_run, TrackRun};
pub use crate::response::step::{simulate, simulate_full, simulate_into, simulate_with, Sample, Start};
