//! SVG plots rendered into strings with plotters' `SVGBackend`: a small, general line and
//! scatter chart helper ([`Chart`] of [`Series`] → [`render`]) that any command can use for time
//! histories, spectra, sweeps or convergence plots. No I/O: the caller writes the string.
//!
//! Long series are thinned before drawing by keeping, per horizontal pixel-sized bucket, the
//! first, minimum, maximum and last points (in order), so peaks survive and a 60 001-sample
//! history becomes a few thousand points; the data passed in is never changed.

use crate::error::{Error, Result};
use plotters::prelude::*;

/// How a series is drawn.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Mark {
    /// A polyline through the points.
    Line,
    /// A small circle at each point.
    Points,
}

/// One data series: `x[i]`, `y[i]` in the chart's units.
#[derive(Debug, Clone, PartialEq)]
pub struct Series<'a> {
    /// Legend label.
    pub label: String,
    /// Abscissae (same length as `y`).
    pub x: &'a [f64],
    /// Ordinates.
    pub y: &'a [f64],
    /// Line or points.
    pub mark: Mark,
}

/// A chart: title, axis labels (write the unit in them, e.g. "t [s]") and series.
#[derive(Debug, Clone, PartialEq)]
pub struct Chart<'a> {
    /// Title drawn above the plot.
    pub title: String,
    /// x-axis label with unit.
    pub x_label: String,
    /// y-axis label with unit.
    pub y_label: String,
    /// The series, drawn in order with a fixed colour cycle.
    pub series: Vec<Series<'a>>,
    /// Width and height [px].
    pub size: (u32, u32),
    /// Largest number of points drawn per line series (thinning above it; 0 = never thin).
    pub max_points: usize,
}

impl<'a> Chart<'a> {
    /// An 900×480 chart with thinning to 4000 points per series.
    pub fn new(title: impl Into<String>, x_label: impl Into<String>, y_label: impl Into<String>) -> Self {
        Chart {
            title: title.into(),
            x_label: x_label.into(),
            y_label: y_label.into(),
            series: Vec::new(),
            size: (900, 480),
            max_points: 4000,
        }
    }

    /// Adds a line series.
    pub fn line(mut self, label: impl Into<String>, x: &'a [f64], y: &'a [f64]) -> Self {
        self.series.push(Series { label: label.into(), x, y, mark: Mark::Line });
        self
    }

    /// Adds a scatter series.
    pub fn points(mut self, label: impl Into<String>, x: &'a [f64], y: &'a [f64]) -> Self {
        self.series.push(Series { label: label.into(), x, y, mark: Mark::Points });
        self
    }
}

const COLOURS: [RGBColor; 6] = [
    RGBColor(31, 119, 180),
    RGBColor(214, 39, 40),
    RGBColor(44, 160, 44),
    RGBColor(255, 127, 14),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
];

/// Keeps first/min/max/last per bucket of consecutive points (order preserved).
fn thin(x: &[f64], y: &[f64], max_points: usize) -> Vec<(f64, f64)> {
    let n = x.len().min(y.len());
    if max_points == 0 || n <= max_points {
        return (0..n).map(|i| (x[i], y[i])).collect();
    }
    let buckets = (max_points / 4).max(1);
    let per = n.div_ceil(buckets);
    let mut out = Vec::with_capacity(buckets * 4);
    for start in (0..n).step_by(per) {
        let end = (start + per).min(n);
        let (mut imin, mut imax) = (start, start);
        for i in start..end {
            if y[i] < y[imin] {
                imin = i;
            }
            if y[i] > y[imax] {
                imax = i;
            }
        }
        let mut idx = [start, imin, imax, end - 1];
        idx.sort_unstable();
        let mut last = usize::MAX;
        for i in idx {
            if i != last {
                out.push((x[i], y[i]));
                last = i;
            }
        }
    }
    out
}

fn range<'a>(series: &[Series<'a>], pick: impl Fn(&Series<'a>) -> &'a [f64]) -> (f64, f64) {
    let mut lo = f64::INFINITY;
    let mut hi = f64::NEG_INFINITY;
    for s in series {
        for &v in pick(s) {
            if v.is_finite() {
                lo = lo.min(v);
                hi = hi.max(v);
            }
        }
    }
    if !lo.is_finite() {
        return (0.0, 1.0);
    }
    if hi - lo <= f64::EPSILON * hi.abs().max(1e-300) {
        let pad = if hi.abs() > 0.0 { 0.05 * hi.abs() } else { 1.0 };
        return (lo - pad, hi + pad);
    }
    let pad = 0.04 * (hi - lo);
    (lo - pad, hi + pad)
}

/// Renders the chart to an SVG document. Errors when a series has `x` and `y` of different
/// lengths or when plotters fails.
pub fn render(chart: &Chart) -> Result<String> {
    for s in &chart.series {
        if s.x.len() != s.y.len() {
            return Err(Error::invalid(
                format!("series '{}'", s.label),
                format!("{} x / {} y", s.x.len(), s.y.len()),
                "equal lengths",
            ));
        }
    }
    let (x0, x1) = range(&chart.series, |s| s.x);
    let (y0, y1) = range(&chart.series, |s| s.y);
    let mut out = String::new();
    {
        let fail = |e: String| Error::Unsupported(format!("SVG rendering failed: {e}"));
        let root = SVGBackend::with_string(&mut out, chart.size).into_drawing_area();
        root.fill(&WHITE).map_err(|e| fail(e.to_string()))?;
        let mut ctx = ChartBuilder::on(&root)
            .caption(&chart.title, ("sans-serif", 18))
            .margin(12)
            .x_label_area_size(40)
            .y_label_area_size(70)
            .build_cartesian_2d(x0..x1, y0..y1)
            .map_err(|e| fail(e.to_string()))?;
        ctx.configure_mesh()
            .x_desc(chart.x_label.as_str())
            .y_desc(chart.y_label.as_str())
            .light_line_style(RGBColor(235, 235, 235))
            .draw()
            .map_err(|e| fail(e.to_string()))?;
        for (i, s) in chart.series.iter().enumerate() {
            let colour = COLOURS[i % COLOURS.len()];
            match s.mark {
                Mark::Line => {
                    let pts = thin(s.x, s.y, chart.max_points);
                    ctx.draw_series(LineSeries::new(pts, colour.stroke_width(1)))
                        .map_err(|e| fail(e.to_string()))?
                        .label(s.label.as_str())
                        .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], colour.stroke_width(2)));
                }
                Mark::Points => {
                    let pts: Vec<(f64, f64)> = s.x.iter().cloned().zip(s.y.iter().cloned()).collect();
                    ctx.draw_series(pts.into_iter().map(|p| Circle::new(p, 3, colour.filled())))
                        .map_err(|e| fail(e.to_string()))?
                        .label(s.label.as_str())
                        .legend(move |(x, y)| Circle::new((x + 9, y), 3, colour.filled()));
                }
            }
        }
        if chart.series.len() > 1 || chart.series.iter().any(|s| !s.label.is_empty()) {
            ctx.configure_series_labels()
                .background_style(WHITE.mix(0.85))
                .border_style(BLACK.mix(0.3))
                .position(SeriesLabelPosition::UpperRight)
                .draw()
                .map_err(|e| fail(e.to_string()))?;
        }
        root.present().map_err(|e| fail(e.to_string()))?;
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn renders_lines_and_points_with_labels() {
        let x: Vec<f64> = (0..100).map(|i| i as f64 * 0.1).collect();
        let y: Vec<f64> = x.iter().map(|t| t.sin()).collect();
        let svg = render(&Chart::new("A title", "t [s]", "z [m]").line("sine", &x, &y).points("pts", &x[..5], &y[..5]))
            .unwrap();
        assert!(svg.starts_with("<svg") && svg.contains("A title") && svg.contains("t [s]") && svg.contains("sine"));
    }

    #[test]
    fn thinning_keeps_the_extremes_and_order() {
        let x: Vec<f64> = (0..100_000).map(|i| i as f64).collect();
        let mut y = vec![0.0; 100_000];
        y[54_321] = 5.0;
        y[7] = -3.0;
        let t = thin(&x, &y, 400);
        assert!(t.len() <= 400);
        assert!(t.contains(&(54_321.0, 5.0)) && t.contains(&(7.0, -3.0)));
        assert!(t.windows(2).all(|w| w[0].0 < w[1].0));
    }

    #[test]
    fn mismatched_lengths_are_an_error() {
        let x = [0.0, 1.0];
        let y = [0.0];
        assert!(render(&Chart::new("t", "x", "y").line("s", &x, &y)).is_err());
    }
}
