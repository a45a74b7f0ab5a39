//! Responses of the linear model: frequency domain (SPEC §2.1) and time domain (SPEC §2.3).

pub mod freq;
pub mod time;
