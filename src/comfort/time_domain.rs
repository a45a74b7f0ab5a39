//! Time-domain comfort indices (SPEC §3 on sampled signals).
