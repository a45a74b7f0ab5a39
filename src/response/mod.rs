//! Responses of the linear model: frequency domain (SPEC §2.1) and time domain (SPEC §2.3),
//! and the choice of compiled SIMD kernel variant they run.
//!
//! Time domain, lowest first: [`discretise`] (continuous systems, exact discretisation, dt
//! limits) → [`history`] (the recorded outputs) → [`step`] (the steppers) → [`runs`] (seed and
//! track runs). The time-domain objective is [`crate::evaluate::time`].

pub mod discretise;
pub mod freq;
pub mod history;
pub mod runs;
pub mod simd;
pub mod step;
