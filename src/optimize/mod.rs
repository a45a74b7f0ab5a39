//! Suspension optimisation (SPEC §6): design space, objective, bounded Nelder–Mead, and the
//! constrained variant.

pub mod constraints;
