//! Reports: tables, CSV/JSON writers into any `io::Write`, SVG plots.

pub mod analysis;
pub mod optimize;
pub mod sweep;
pub mod svg;
