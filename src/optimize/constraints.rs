//! Constraints and the clarabel-solved projection step (SPEC §6).
