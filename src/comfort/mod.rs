//! Comfort indices (SPEC §3): Sperling W_z, ISO 2631-1 / EN 12299 weightings and their scales,
//! and the time-domain evaluation of the same indices.

pub mod filter;
pub mod iso;
pub mod sperling;
pub mod time_domain;
