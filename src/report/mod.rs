//! Reports: tables, CSV/JSON writers into any `io::Write`, SVG plots.

pub mod analysis;
pub mod check;
pub mod contour;
pub mod figures;
pub mod optimize;
pub mod reproduce;
pub mod sensitivity;
pub mod simulate;
pub mod svg;
pub mod sweep;
pub mod table;
pub mod ticks;
