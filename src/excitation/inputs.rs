//! Time-domain wheelset inputs (SPEC §2.3).
