//! Suspension optimisation (SPEC §6): design space, objective, bounded Nelder–Mead, the
//! constrained variant and the tables of optima.
//!
//! One concept per file. A [`DesignSpace`] ([`space`]) names the design variables (any subset
//! of k1z, c1z, k2z, c2z) and their box in SI; the optimiser works in the natural logarithm of
//! the chosen variables, and "scaled" distances divide each log coordinate by its log-bound
//! width (SPEC §6). The objective ([`objective`]) is an index of SPEC §3 at a point of the body,
//! or the maximum over the three standard points, combined over operating conditions by max or
//! mean. A [`Problem`] ([`problem`]) holds the space, the objective, the prepared scenarios (one
//! design across operating conditions) or a time-domain run, and its constraints; every value
//! comes from [`crate::evaluate::evaluate`], the one evaluation path.
//!
//! [`nelder_mead()`] ([`nelder_mead`](mod@nelder_mead)) runs Nelder–Mead from an explicit
//! initial simplex in bounded coordinates, as an argmin solver that owns its simplex, with SPEC
//! §6's termination and restarts. [`optimize()`] ([`run`]) runs several starts ([`starts`]: the
//! baseline, clipped into the box, plus seeded points) in parallel with rayon, collects them in
//! input order (so the result does not depend on the thread count), keeps the best and reports
//! the spread, the active bounds, the sensitivities ∂ln f/∂ln x_i and the objective at every
//! operating condition ([`result`]). Problems with constraints are handed to [`constraints`].
//! [`table()`] ([`mod@table`]) runs one optimisation per train × speed × track.

pub mod constrained;
pub mod nelder_mead;
pub mod objective;
pub mod problem;
pub mod result;
pub mod run;
pub mod space;
pub mod starts;
pub mod table;

/// The constrained variant under its historical path `optimize::constraints`.
pub use constrained as constraints;
pub use nelder_mead::{nelder_mead, BoundedNelderMead};
pub use objective::{time_points, Aggregate, Objective, Point};
pub use problem::{sensitivities, Problem, FD_STEP};
pub use result::{finish_result, ConditionValue, ConstrainedReport, ConstraintRow, OptimizeResult, Phases, RunOutcome};
pub use run::optimize;
pub use space::{active_bounds, DesignSpace, Var, ACTIVE_BOUND_TOL};
pub use starts::{optimizer_settings, start_points, OptimizeOptions};
pub use table::{table, PreparedTable, TableCase, TableEntry, TableError, TableResult, TableSpec, TableStage};
