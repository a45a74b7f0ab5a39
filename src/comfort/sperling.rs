//! Sperling ride comfort index (SPEC §3.1).
