//! SVG plots (plotters) rendered into strings.
