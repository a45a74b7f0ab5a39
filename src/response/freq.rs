//! Frequency-domain response.
