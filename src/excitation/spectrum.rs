//! Track irregularity spectra (SPEC §2.2).
