//! Time-domain response (SPEC §2.3).
