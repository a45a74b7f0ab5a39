//! The one evaluation path.
