//! Track excitation: spatial spectra (SPEC §2.2) and time-domain inputs (SPEC §2.3).

pub mod inputs;
pub mod spectrum;
