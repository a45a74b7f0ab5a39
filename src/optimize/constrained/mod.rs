//! Constraints and the clarabel-solved projection step (SPEC §6).
//!
//! This module owns the constrained variant of the optimisation, one concept per file: the
//! constraint types and their parser (`--constrain EXPR`, `--constrained`) in [`constraint`],
//! their evaluation on the extended wavelength band of SPEC §6 in [`prepared`], the small
//! quadratic programme that projects a Nelder–Mead proposal onto the local linearisation of the
//! feasible set (the design's "LQ sub-problem", solved with clarabel) in [`qp`], the Lawson–Hanson
//! NNLS of the Lagrange multipliers in [`nnls`], the projected cost in [`projector`], and the
//! optimiser itself ([`optimize_constrained`], the multipliers, the least-violating design) in
//! [`driver`].
//!
//! The method. Nelder–Mead (the unconstrained optimiser's [`crate::optimize::nelder_mead()`])
//! proposes points in log space. A proposal that violates a constraint is projected: minimise
//! the scaled distance ‖D (x − y)‖ (D = diag(1/log-bound width), SPEC §6) subject to the
//! constraints linearised at the proposal (Jacobian by forward differences, the perturbed
//! designs evaluated in parallel) and the box, solved with clarabel ([`ProjectionQp`]); the true
//! constraints are evaluated at the result and the linearisation's values refreshed there until
//! they hold (a chord iteration). Nelder–Mead sees the objective at the projection plus the
//! squared scaled distance; only points that meet the true nonlinear constraints are recorded as
//! candidates, so infeasible points never win. Two details make this fast and convergent: (1)
//! clarabel's interior-point solution is refined to the exact solution on the active set it
//! identifies (KKT-certified), and later projections first try recent active sets, certified by
//! the same KKT test, so clarabel runs only when the active set changes and every projection is
//! exact (a projection carrying clarabel's 1e-8 tolerance makes the cost noisy and Nelder–Mead
//! never meets SPEC §6's 1e-10 objective spread); (2) the starts explore with loose tolerances
//! and a Jacobian reused within a small scaled distance, then the best two distinct starts are
//! polished with the user's tolerances and a Jacobian at every proposal (a cost that does not
//! depend on the order of evaluations).
//!
//! Conventions. A constraint is `value ≤ limit` or `value ≥ limit`; g = value − limit (≤) or
//! limit − value (≥), so g ≤ 0 is satisfied; the margin is −g (positive = satisfied, in the
//! quantity's unit); the normalised violation is h = g / |limit| (dimensionless), which is
//! what the QP and the least-violating objective use. With several operating conditions a
//! constraint holds at every condition: its value is the worst one (largest for ≤, smallest
//! for ≥). "The secondary stroke" (primary stroke, wheel load) is the largest element.

pub mod constraint;
pub mod driver;
pub mod nnls;
pub mod prepared;
pub mod projector;
pub mod qp;

pub use constraint::{default_constraints, parse_constraints, Constraint, ConstraintKind, Limit, Sense};
pub use driver::{low_bounce_flag, multipliers, optimize_constrained, run_prepared, ConstrainedStats};
pub use nnls::nnls;
pub use prepared::{
    default_set_broken, extended_max_m, extended_scenario, violation_measure, PreparedConstraints,
    ACTIVE_CONSTRAINT_TOL, EXTENDED_LAMBDA_MAX_M,
};
pub use projector::ProjectionSettings;
pub use qp::{ProjectionQp, QpOutcome, QpStatus};
