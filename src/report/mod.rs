//! Reports: tables, CSV/JSON writers into any `io::Write`, SVG plots.

pub mod analysis;
pub mod optimize;
pub mod svg;
pub mod sweep;
