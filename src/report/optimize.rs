//! Optimisation reports.
