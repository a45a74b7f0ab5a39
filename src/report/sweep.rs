//! Sweep reports.
