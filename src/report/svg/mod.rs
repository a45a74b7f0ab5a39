//! SVG figures rendered into strings with plotters' `SVGBackend`: a [`Figure`] of one or more
//! [`Panel`]s (a grid, shared title, one legend beside the panels so it never covers data),
//! each with linear or logarithmic axes ([`Scale`], ticks from [`crate::report::ticks`]),
//! line, dashed and marker [`Series`] and annotations ([`Mark`]: shaded bands, dashed
//! reference lines, marked points, rectangles, text) and an optional colour-mapped field
//! ([`Heat`]: cells without outlines, equal neighbours merged, contour lines at the colour
//! bar's 1-2-5 levels labelled with their values, the colour bar in the legend column).
//! [`Chart`] is the one-panel shorthand. No I/O: the caller writes the string.
//!
//! A line series with more points than three per horizontal pixel is drawn as its min/max
//! envelope per pixel column (a filled band), so a 300 s history reads as a band, not a solid
//! block, and its peaks survive; the data passed in is never changed. Colours come from a
//! palette of ten distinct colours, then evenly spread hues, so no two series of a figure
//! share one.

use crate::error::{Error, Result};
use crate::report::ticks;
use plotters::coord::ranged1d::{DefaultFormatting, KeyPointHint, Ranged};
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};
use std::borrow::Cow;

mod heat;
mod well_formed;

use heat::{cell_edges, draw_colour_bar, draw_heat, MISSING};
pub use heat::{ramp, Heat};
pub use well_formed::is_well_formed;

/// Axis scale.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Scale {
    /// Linear, ticks in 1-2-5 steps.
    Linear,
    /// Logarithmic, ticks at 1-2-5 × 10^k or decades; values ≤ 0 are not drawn.
    Log,
}

/// A marker shape.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Marker {
    /// Filled circle.
    Circle,
    /// Filled triangle.
    Triangle,
    /// Filled square.
    Square,
    /// Cross (×).
    Cross,
    /// A white disc with a black rim (readable on any background colour).
    Ring,
}

/// How a series is drawn.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Style {
    /// A polyline (an envelope band when denser than three points per pixel).
    Line,
    /// A dashed polyline.
    Dashed,
    /// A dotted polyline.
    Dotted,
    /// Markers only.
    Markers(Marker),
    /// A polyline with a marker at each point.
    LineMarkers(Marker),
}

/// One data series: `x[i]`, `y[i]` in the panel's units.
#[derive(Debug, Clone, PartialEq)]
pub struct Series<'a> {
    /// Legend label ("" for none).
    pub label: String,
    /// Abscissae (same length as `y`).
    pub x: Cow<'a, [f64]>,
    /// Ordinates.
    pub y: Cow<'a, [f64]>,
    /// Line, dashes or markers.
    pub style: Style,
    /// Palette index of the colour (see [`colour`]).
    pub colour: usize,
    /// Line width [px].
    pub width: u32,
    /// Marker size [px] (markers styles).
    pub marker_size: u32,
}

/// An annotation in data coordinates.
#[derive(Debug, Clone, PartialEq)]
pub enum Mark {
    /// A shaded vertical band from `x0` to `x1` over the whole height.
    Span {
        /// Left edge.
        x0: f64,
        /// Right edge.
        x1: f64,
        /// Legend label.
        label: String,
        /// RGB fill (drawn translucent).
        rgb: (u8, u8, u8),
    },
    /// A vertical line at `x`.
    VLine {
        /// Position.
        x: f64,
        /// Legend label.
        label: String,
        /// RGB colour.
        rgb: (u8, u8, u8),
        /// Dashed or solid.
        dashed: bool,
    },
    /// A horizontal line at `y`.
    HLine {
        /// Position.
        y: f64,
        /// Legend label.
        label: String,
        /// Palette index.
        colour: usize,
        /// Dashed or solid.
        dashed: bool,
    },
    /// A marked point.
    Point {
        /// Position.
        x: f64,
        /// Position.
        y: f64,
        /// Shape.
        marker: Marker,
        /// Size [px].
        size: u32,
        /// RGB colour.
        rgb: (u8, u8, u8),
        /// Legend label.
        label: String,
    },
    /// A filled rectangle (bars).
    Rect {
        /// Corner.
        x0: f64,
        /// Corner.
        y0: f64,
        /// Opposite corner.
        x1: f64,
        /// Opposite corner.
        y1: f64,
        /// RGB fill.
        rgb: (u8, u8, u8),
        /// Legend label.
        label: String,
    },
    /// Text whose left end is at (`x`, `y`).
    Text {
        /// Position.
        x: f64,
        /// Position.
        y: f64,
        /// The text.
        text: String,
    },
}

/// A line of more than this many points per horizontal pixel is drawn as its min/max envelope.
const ENVELOPE_PER_PIXEL: usize = 3;

/// One plot: axes, series and annotations.
#[derive(Debug, Clone, PartialEq)]
pub struct Panel<'a> {
    /// Caption above the plot ("" for none).
    pub title: String,
    /// x-axis label with unit, e.g. "f [Hz]".
    pub x_label: String,
    /// y-axis label with unit.
    pub y_label: String,
    /// x scale.
    pub x_scale: Scale,
    /// y scale.
    pub y_scale: Scale,
    /// x range (default: the data and marks, padded).
    pub x_range: Option<(f64, f64)>,
    /// y range (default: the data and marks, padded).
    pub y_range: Option<(f64, f64)>,
    /// Named ticks instead of numbers on the y axis (categories of a bar chart).
    pub y_names: Option<Vec<(f64, String)>>,
    /// Named ticks instead of numbers on the x axis.
    pub x_names: Option<Vec<(f64, String)>>,
    /// Tick labels with a k/M suffix ("20k", "1.5M") on the x axis (design values).
    pub x_si: bool,
    /// Tick labels with a k/M suffix on the y axis.
    pub y_si: bool,
    /// A colour-mapped field drawn under everything else.
    pub heat: Option<Heat>,
    /// The series, drawn in order.
    pub series: Vec<Series<'a>>,
    /// The annotations, drawn under the series (text and points above them).
    pub marks: Vec<Mark>,
}

impl<'a> Panel<'a> {
    /// An empty panel with linear axes.
    pub fn new(title: impl Into<String>, x_label: impl Into<String>, y_label: impl Into<String>) -> Self {
        Panel {
            title: title.into(),
            x_label: x_label.into(),
            y_label: y_label.into(),
            x_scale: Scale::Linear,
            y_scale: Scale::Linear,
            x_range: None,
            y_range: None,
            y_names: None,
            x_names: None,
            x_si: false,
            y_si: false,
            heat: None,
            series: Vec::new(),
            marks: Vec::new(),
        }
    }

    /// Both axes logarithmic.
    pub fn log_log(mut self) -> Self {
        self.x_scale = Scale::Log;
        self.y_scale = Scale::Log;
        self
    }

    /// Adds a series of `style` in palette colour `colour`.
    pub fn add(
        mut self,
        label: impl Into<String>,
        x: impl Into<Cow<'a, [f64]>>,
        y: impl Into<Cow<'a, [f64]>>,
        style: Style,
        colour: usize,
    ) -> Self {
        self.series.push(Series {
            label: label.into(),
            x: x.into(),
            y: y.into(),
            style,
            colour,
            width: 2,
            marker_size: 3,
        });
        self
    }

    /// Adds a solid line in the next free palette colour.
    pub fn line(self, label: impl Into<String>, x: impl Into<Cow<'a, [f64]>>, y: impl Into<Cow<'a, [f64]>>) -> Self {
        let c = self.series.len();
        self.add(label, x, y, Style::Line, c)
    }

    /// Adds markers in the next free palette colour.
    pub fn points(self, label: impl Into<String>, x: impl Into<Cow<'a, [f64]>>, y: impl Into<Cow<'a, [f64]>>) -> Self {
        let c = self.series.len();
        self.add(label, x, y, Style::Markers(Marker::Circle), c)
    }

    /// Adds an annotation.
    pub fn mark(mut self, m: Mark) -> Self {
        self.marks.push(m);
        self
    }
}

/// A figure: a title over a grid of panels and one legend on the right.
#[derive(Debug, Clone, PartialEq)]
pub struct Figure<'a> {
    /// Title over everything.
    pub title: String,
    /// The panels, row by row.
    pub panels: Vec<Panel<'a>>,
    /// Panels per row.
    pub cols: usize,
    /// Width and height [px] (the height grows by the notes' lines).
    pub size: (u32, u32),
    /// Notes printed under the panels (wrapped to the width).
    pub notes: Vec<String>,
}

impl<'a> Figure<'a> {
    /// A figure of `panels` in `cols` columns, sized for them (about 480 × 330 px a panel plus
    /// the legend).
    pub fn grid(title: impl Into<String>, panels: Vec<Panel<'a>>, cols: usize) -> Self {
        let cols = cols.clamp(1, panels.len().max(1));
        let rows = panels.len().div_ceil(cols).max(1);
        let w = (cols as u32 * 480).max(760);
        Figure { title: title.into(), panels, cols, size: (w + 240, 60 + rows as u32 * 330), notes: Vec::new() }
    }
}

/// A one-panel figure (the shorthand for simple line and scatter charts).
pub type Chart<'a> = Panel<'a>;

/// The ten base colours (Tableau 10), then hues spread by the golden angle.
pub fn colour(i: usize) -> RGBColor {
    const BASE: [(u8, u8, u8); 10] = [
        (31, 119, 180),
        (214, 39, 40),
        (44, 160, 44),
        (255, 127, 14),
        (148, 103, 189),
        (140, 86, 75),
        (227, 119, 194),
        (127, 127, 127),
        (188, 189, 34),
        (23, 190, 207),
    ];
    if let Some(&(r, g, b)) = BASE.get(i) {
        return RGBColor(r, g, b);
    }
    let h = ((i - BASE.len()) as f64 * 137.507_764 + 15.0) % 360.0;
    let (s, l) = (0.65, if i.is_multiple_of(2) { 0.42 } else { 0.55 });
    let c = (1.0 - (2.0 * l - 1.0f64).abs()) * s;
    let x = c * (1.0 - ((h / 60.0) % 2.0 - 1.0).abs());
    let (r, g, b) = match (h / 60.0) as u32 {
        0 => (c, x, 0.0),
        1 => (x, c, 0.0),
        2 => (0.0, c, x),
        3 => (0.0, x, c),
        4 => (x, 0.0, c),
        _ => (c, 0.0, x),
    };
    let m = l - c / 2.0;
    let u = |v: f64| ((v + m) * 255.0).round().clamp(0.0, 255.0) as u8;
    RGBColor(u(r), u(g), u(b))
}

fn rgb((r, g, b): (u8, u8, u8)) -> RGBColor {
    RGBColor(r, g, b)
}

fn fail(e: impl std::fmt::Display) -> Error {
    Error::Unsupported(format!("SVG rendering failed: {e}"))
}

/// The coordinate of `v` on an axis of `scale` (log10 for a log axis; NaN when not drawable).
fn to(scale: Scale, v: f64) -> f64 {
    match scale {
        Scale::Linear if v.is_finite() => v,
        Scale::Log if v > 0.0 && v.is_finite() => v.log10(),
        _ => f64::NAN,
    }
}

/// The data range of a panel's axis (`pick` 0 = x, 1 = y), transformed, padded.
fn axis_range(p: &Panel, scale: Scale, fixed: Option<(f64, f64)>, pick: usize) -> (f64, f64) {
    if let Some((a, b)) = fixed {
        let (a, b) = (to(scale, a), to(scale, b));
        if a.is_finite() && b.is_finite() && b > a {
            return (a, b);
        }
    }
    if let Some(h) = &p.heat {
        // A heat map fills its axes exactly.
        let c: Vec<f64> = if pick == 0 { &h.x } else { &h.y }.iter().map(|v| to(scale, *v)).collect();
        let e = cell_edges(&c);
        if let (Some(a), Some(b)) = (e.first(), e.last()) {
            if a.is_finite() && b.is_finite() && b > a {
                return (*a, *b);
            }
        }
    }
    let mut vals: Vec<f64> = Vec::new();
    for s in &p.series {
        vals.extend(if pick == 0 { s.x.iter() } else { s.y.iter() }.map(|v| to(scale, *v)));
    }
    for m in &p.marks {
        match (m, pick) {
            (Mark::Span { x0, x1, .. }, 0) => vals.extend([to(scale, *x0), to(scale, *x1)]),
            (Mark::VLine { x, .. }, 0) => vals.push(to(scale, *x)),
            (Mark::HLine { y, .. }, 1) => vals.push(to(scale, *y)),
            (Mark::Point { x, y, .. } | Mark::Text { x, y, .. }, _) => {
                vals.push(to(scale, if pick == 0 { *x } else { *y }))
            }
            (Mark::Rect { x0, y0, x1, y1, .. }, _) => {
                vals.extend(if pick == 0 { [*x0, *x1] } else { [*y0, *y1] }.map(|v| to(scale, v)))
            }
            _ => {}
        }
    }
    let (lo, hi) = vals
        .iter()
        .filter(|v| v.is_finite())
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &v| (a.min(v), b.max(v)));
    if !lo.is_finite() {
        return (0.0, 1.0);
    }
    if hi - lo <= 1e-12 * hi.abs().max(1e-300) {
        let pad = if scale == Scale::Log {
            0.5
        } else if hi.abs() > 0.0 {
            0.05 * hi.abs()
        } else {
            1.0
        };
        return (lo - pad, hi + pad);
    }
    let pad = 0.04 * (hi - lo);
    (lo - pad, hi + pad)
}

/// Labelled and minor tick coordinates of an axis over the transformed range `r`.
fn axis_ticks(
    scale: Scale,
    r: (f64, f64),
    names: Option<&Vec<(f64, String)>>,
    target: usize,
) -> (Vec<f64>, Vec<f64>, f64) {
    if let Some(n) = names {
        return (n.iter().map(|(v, _)| to(scale, *v)).collect(), Vec::new(), 1.0);
    }
    match scale {
        Scale::Linear => {
            let (t, step) = ticks::linear(r.0, r.1, target);
            (t, Vec::new(), step)
        }
        Scale::Log => {
            let (bold, light) = ticks::log(10f64.powf(r.0), 10f64.powf(r.1));
            (bold.iter().map(|v| v.log10()).collect(), light.iter().map(|v| v.log10()).collect(), 0.0)
        }
    }
}

/// The label of a tick at transformed coordinate `t` (`si`: with a k/M suffix).
fn tick_label(scale: Scale, t: f64, step: f64, names: Option<&Vec<(f64, String)>>, si: bool) -> String {
    if let Some(n) = names {
        return n.iter().find(|(v, _)| (to(scale, *v) - t).abs() < 1e-9).map_or(String::new(), |(_, s)| s.clone());
    }
    match (scale, si) {
        (Scale::Linear, false) => ticks::label_linear(t, step),
        (Scale::Linear, true) if t.abs() < step * 1e-9 => "0".into(),
        (Scale::Linear, true) => ticks::label_si(t),
        (Scale::Log, false) => ticks::label_log(10f64.powf(t)),
        (Scale::Log, true) => ticks::label_si(10f64.powf(t)),
    }
}

/// Splits a series into runs of drawable points (transformed), breaking at gaps and where
/// the series leaves the axes' ranges `xr`, `yr` (transformed; the whole plane when `None`).
fn runs(s: &Series, xs: Scale, ys: Scale, clip: Option<((f64, f64), (f64, f64))>) -> Vec<Vec<(f64, f64)>> {
    let inside = |tx: f64, ty: f64| {
        clip.is_none_or(|(xr, yr)| {
            let (ex, ey) = (1e-9 * (xr.1 - xr.0), 1e-9 * (yr.1 - yr.0));
            tx >= xr.0 - ex && tx <= xr.1 + ex && ty >= yr.0 - ey && ty <= yr.1 + ey
        })
    };
    let mut out = vec![Vec::new()];
    for (x, y) in s.x.iter().zip(s.y.iter()) {
        let (tx, ty) = (to(xs, *x), to(ys, *y));
        if tx.is_finite() && ty.is_finite() && inside(tx, ty) {
            out.last_mut().expect("one run").push((tx, ty));
        } else if !out.last().expect("one run").is_empty() {
            out.push(Vec::new());
        }
    }
    out.retain(|r| !r.is_empty());
    out
}

/// The min/max envelope of a run with `buckets` columns: the upper edge left to right, then
/// the lower edge back (a closed polygon).
fn envelope(run: &[(f64, f64)], buckets: usize) -> Vec<(f64, f64)> {
    let per = run.len().div_ceil(buckets.max(1)).max(1);
    let mut upper = Vec::new();
    let mut lower = Vec::new();
    for chunk in run.chunks(per) {
        let (lo, hi) = chunk.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), p| (a.min(p.1), b.max(p.1)));
        let (x0, x1) = (chunk[0].0, chunk[chunk.len() - 1].0);
        upper.extend([(x0, hi), (x1, hi)]);
        lower.extend([(x0, lo), (x1, lo)]);
    }
    lower.reverse();
    upper.extend(lower);
    upper
}

/// The dash pattern of a legend line.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Dash {
    Solid,
    Dashed,
    Dotted,
}

/// One legend entry.
#[derive(Debug, Clone, PartialEq)]
enum Key {
    Line(RGBColor, Dash, Option<Marker>),
    Marker(RGBColor, Marker),
    Fill(RGBColor),
    Cell(RGBColor),
}

fn dash(dashed: bool) -> Dash {
    if dashed {
        Dash::Dashed
    } else {
        Dash::Solid
    }
}

fn legend_entries(fig: &Figure) -> Vec<(String, Key)> {
    let mut out: Vec<(String, Key)> = Vec::new();
    let mut push = |label: &str, key: Key| {
        if !label.is_empty() && !out.iter().any(|(l, _)| l == label) {
            out.push((label.to_string(), key));
        }
    };
    for p in &fig.panels {
        if let Some(h) = &p.heat {
            if h.z.iter().any(|z| !z.is_finite()) {
                push(&h.missing, Key::Cell(MISSING));
            }
        }
        for m in &p.marks {
            match m {
                Mark::Span { label, rgb: c, .. } => push(label, Key::Fill(rgb(*c))),
                Mark::VLine { label, rgb: c, dashed, .. } => push(label, Key::Line(rgb(*c), dash(*dashed), None)),
                Mark::HLine { label, colour: c, dashed, .. } => push(label, Key::Line(colour(*c), dash(*dashed), None)),
                Mark::Point { label, rgb: c, marker, .. } => push(label, Key::Marker(rgb(*c), *marker)),
                Mark::Rect { label, rgb: c, .. } => push(label, Key::Cell(rgb(*c))),
                Mark::Text { .. } => {}
            }
        }
        for s in &p.series {
            let c = colour(s.colour);
            push(
                &s.label,
                match s.style {
                    Style::Line => Key::Line(c, Dash::Solid, None),
                    Style::Dashed => Key::Line(c, Dash::Dashed, None),
                    Style::Dotted => Key::Line(c, Dash::Dotted, None),
                    Style::Markers(m) => Key::Marker(c, m),
                    Style::LineMarkers(m) => Key::Line(c, Dash::Solid, Some(m)),
                },
            );
        }
    }
    out
}

type Area<'b> = DrawingArea<SVGBackend<'b>, plotters::coord::Shift>;

/// A marker at pixel `at` of `area` (legend samples).
fn legend_marker(area: &Area, at: (i32, i32), m: Marker, size: u32, c: RGBColor) -> Result<()> {
    let s = size as i32;
    match m {
        Marker::Circle => area.draw(&Circle::new(at, s, c.filled())),
        Marker::Triangle => area.draw(&TriangleMarker::new(at, s + 1, c.filled())),
        Marker::Square => area.draw(&Rectangle::new([(at.0 - s, at.1 - s), (at.0 + s, at.1 + s)], c.filled())),
        Marker::Cross => area.draw(&Cross::new(at, s, c.stroke_width(2))),
        Marker::Ring => {
            area.draw(&Circle::new(at, s, WHITE.filled())).map_err(fail)?;
            area.draw(&Circle::new(at, s, BLACK.stroke_width(2)))
        }
    }
    .map_err(fail)
}

/// Draws the legend into `area` (entries top-down).
fn draw_legend(area: &Area, entries: &[(String, Key)]) -> Result<()> {
    let font = ("sans-serif", 12).into_font().color(&BLACK);
    for (k, (label, key)) in entries.iter().enumerate() {
        let y = 30 + 20 * k as i32;
        match key {
            Key::Line(c, pattern, m) => {
                let pieces: &[(i32, i32)] = match pattern {
                    Dash::Solid => &[(4, 28)],
                    Dash::Dashed => &[(4, 9), (13, 18), (22, 27)],
                    Dash::Dotted => &[(4, 6), (9, 11), (14, 16), (19, 21), (24, 26)],
                };
                for &(a, b) in pieces {
                    area.draw(&PathElement::new(vec![(a, y), (b, y)], c.stroke_width(2))).map_err(fail)?;
                }
                if let Some(m) = m {
                    legend_marker(area, (16, y), *m, 3, *c)?;
                }
            }
            Key::Marker(c, m) => legend_marker(area, (16, y), *m, 4, *c)?,
            Key::Fill(c) => {
                area.draw(&Rectangle::new([(4, y - 6), (28, y + 6)], c.mix(0.35).filled())).map_err(fail)?
            }
            Key::Cell(c) => area.draw(&Rectangle::new([(4, y - 6), (28, y + 6)], c.filled())).map_err(fail)?,
        }
        area.draw(&Text::new(label.clone(), (34, y - 7), font.clone())).map_err(fail)?;
    }
    Ok(())
}

/// An axis in transformed coordinates with our own labelled and minor ticks.
#[derive(Debug, Clone)]
struct Axis {
    lo: f64,
    hi: f64,
    bold: Vec<f64>,
    light: Vec<f64>,
}

impl Ranged for Axis {
    type FormatOption = DefaultFormatting;
    type ValueType = f64;

    fn map(&self, v: &f64, limit: (i32, i32)) -> i32 {
        let t = (v - self.lo) / (self.hi - self.lo);
        limit.0 + (t * (limit.1 - limit.0) as f64).round() as i32
    }

    fn key_points<H: KeyPointHint>(&self, hint: H) -> Vec<f64> {
        if hint.weight().allow_light_points() {
            self.light.clone()
        } else {
            self.bold.clone()
        }
    }

    fn range(&self) -> std::ops::Range<f64> {
        self.lo..self.hi
    }
}

type Ctx<'b, 'c> = ChartContext<'c, SVGBackend<'b>, Cartesian2d<Axis, Axis>>;

/// Draws one panel into `area`.
fn draw_panel(area: &Area, p: &Panel) -> Result<()> {
    let (xr, yr) = (axis_range(p, p.x_scale, p.x_range, 0), axis_range(p, p.y_scale, p.y_range, 1));
    let (w, h) = area.dim_in_pixel();
    let (xb, xl, xstep) = axis_ticks(p.x_scale, xr, p.x_names.as_ref(), ((w / 90) as usize).max(3));
    let (yb, yl, ystep) = axis_ticks(p.y_scale, yr, p.y_names.as_ref(), ((h / 55) as usize).max(3));
    let inside = |v: &f64, r: (f64, f64)| *v >= r.0 - 1e-12 && *v <= r.1 + 1e-12;
    let xb: Vec<f64> = xb.into_iter().filter(|v| inside(v, xr)).collect();
    let yb: Vec<f64> = yb.into_iter().filter(|v| inside(v, yr)).collect();
    let y_label_width = 30
        + 7 * yb
            .iter()
            .map(|t| tick_label(p.y_scale, *t, ystep, p.y_names.as_ref(), p.y_si).chars().count())
            .max()
            .unwrap_or(3) as u32;
    let mut b = ChartBuilder::on(area);
    b.margin(8).margin_right(16).x_label_area_size(42).y_label_area_size(y_label_width.min(140));
    if !p.title.is_empty() {
        b.caption(&p.title, ("sans-serif", 14));
    }
    let mut ctx: Ctx = b
        .build_cartesian_2d(
            Axis { lo: xr.0, hi: xr.1, bold: xb, light: xl },
            Axis { lo: yr.0, hi: yr.1, bold: yb, light: yl },
        )
        .map_err(fail)?;
    let xf = |t: &f64| tick_label(p.x_scale, *t, xstep, p.x_names.as_ref(), p.x_si);
    let yf = |t: &f64| tick_label(p.y_scale, *t, ystep, p.y_names.as_ref(), p.y_si);
    ctx.configure_mesh()
        .x_desc(p.x_label.as_str())
        .y_desc(p.y_label.as_str())
        .x_label_formatter(&xf)
        .y_label_formatter(&yf)
        .bold_line_style(RGBColor(215, 215, 215))
        .light_line_style(RGBColor(240, 240, 240))
        .label_style(("sans-serif", 12))
        .axis_desc_style(("sans-serif", 13))
        .draw()
        .map_err(fail)?;
    let (xs, ys) = (p.x_scale, p.y_scale);
    if let Some(h) = &p.heat {
        // The contour labels keep clear of the marked points (baseline, best design).
        let points: Vec<(f64, f64)> = p
            .marks
            .iter()
            .filter_map(|m| match m {
                Mark::Point { x, y, .. } => Some((to(xs, *x), to(ys, *y))),
                _ => None,
            })
            .collect();
        draw_heat(&mut ctx, h, xs, ys, &points)?;
    }
    for m in &p.marks {
        match m {
            Mark::Span { x0, x1, rgb: c, .. } => {
                let (a, b) = (to(xs, *x0).max(xr.0), to(xs, *x1).min(xr.1));
                if a < b {
                    ctx.draw_series(std::iter::once(Rectangle::new(
                        [(a, yr.0), (b, yr.1)],
                        rgb(*c).mix(0.13).filled(),
                    )))
                    .map_err(fail)?;
                }
            }
            Mark::VLine { x, rgb: c, dashed, .. } => {
                let t = to(xs, *x);
                if inside(&t, xr) {
                    line(&mut ctx, vec![(t, yr.0), (t, yr.1)], rgb(*c), *dashed, 1)?;
                }
            }
            Mark::HLine { y, colour: c, dashed, .. } => {
                let t = to(ys, *y);
                if inside(&t, yr) {
                    line(&mut ctx, vec![(xr.0, t), (xr.1, t)], colour(*c), *dashed, 2)?;
                }
            }
            Mark::Rect { x0, y0, x1, y1, rgb: c, .. } => {
                let r = [(to(xs, *x0), to(ys, *y0)), (to(xs, *x1), to(ys, *y1))];
                ctx.draw_series(std::iter::once(Rectangle::new(r, rgb(*c).filled()))).map_err(fail)?;
            }
            _ => {}
        }
    }
    let plot_w = w.saturating_sub(y_label_width + 24).max(50) as usize;
    for s in &p.series {
        let c = colour(s.colour);
        for run in runs(s, xs, ys, Some((xr, yr))) {
            match s.style {
                Style::Line if run.len() > ENVELOPE_PER_PIXEL * plot_w => {
                    let mut e = envelope(&run, plot_w);
                    ctx.draw_series(std::iter::once(Polygon::new(e.clone(), c.mix(0.75).filled()))).map_err(fail)?;
                    // The outline keeps a quiet stretch (a band one pixel high) as visible as a line.
                    e.push(e[0]);
                    ctx.draw_series(std::iter::once(PathElement::new(e, c.stroke_width(1)))).map_err(fail)?;
                }
                Style::Line | Style::LineMarkers(_) => line(&mut ctx, run.clone(), c, false, s.width)?,
                Style::Dashed => line(&mut ctx, run.clone(), c, true, s.width)?,
                Style::Dotted => {
                    ctx.draw_series(DashedLineSeries::new(run.clone(), 2, 4, c.stroke_width(s.width))).map_err(fail)?;
                }
                Style::Markers(_) => {}
            }
            if let Style::Markers(m) | Style::LineMarkers(m) = s.style {
                draw_markers(&mut ctx, &run, m, s.marker_size, c)?;
            }
        }
    }
    for m in &p.marks {
        match m {
            Mark::Point { x, y, marker, size, rgb: c, .. } => {
                // Only inside the axes (a heat map's axes are its cells, not its marks).
                let t = (to(xs, *x), to(ys, *y));
                let near = |v: f64, r: (f64, f64)| v >= r.0 - 1e-9 * (r.1 - r.0) && v <= r.1 + 1e-9 * (r.1 - r.0);
                if t.0.is_finite() && t.1.is_finite() && near(t.0, xr) && near(t.1, yr) {
                    draw_markers(&mut ctx, &[t], *marker, *size, rgb(*c))?;
                }
            }
            Mark::Text { x, y, text } => {
                let t = (to(xs, *x), to(ys, *y));
                if t.0.is_finite() && t.1.is_finite() {
                    ctx.draw_series(std::iter::once(Text::new(text.clone(), t, ("sans-serif", 12)))).map_err(fail)?;
                }
            }
            _ => {}
        }
    }
    Ok(())
}

fn line(ctx: &mut Ctx, pts: Vec<(f64, f64)>, c: RGBColor, dashed: bool, width: u32) -> Result<()> {
    if dashed {
        ctx.draw_series(DashedLineSeries::new(pts, 7, 5, c.stroke_width(width))).map_err(fail)?;
    } else {
        ctx.draw_series(LineSeries::new(pts, c.stroke_width(width))).map_err(fail)?;
    }
    Ok(())
}

fn draw_markers(ctx: &mut Ctx, pts: &[(f64, f64)], m: Marker, size: u32, c: RGBColor) -> Result<()> {
    let s = size as i32;
    let r = match m {
        Marker::Circle => ctx.draw_series(pts.iter().map(|p| Circle::new(*p, s, c.filled()))).map(|_| ()),
        Marker::Triangle => ctx.draw_series(pts.iter().map(|p| TriangleMarker::new(*p, s + 1, c.filled()))).map(|_| ()),
        Marker::Square => ctx
            .draw_series(pts.iter().map(|p| EmptyElement::at(*p) + Rectangle::new([(-s, -s), (s, s)], c.filled())))
            .map(|_| ()),
        Marker::Cross => ctx.draw_series(pts.iter().map(|p| Cross::new(*p, s + 1, c.stroke_width(2)))).map(|_| ()),
        Marker::Ring => {
            ctx.draw_series(pts.iter().map(|p| Circle::new(*p, s, WHITE.filled()))).map_err(fail)?;
            ctx.draw_series(pts.iter().map(|p| Circle::new(*p, s, BLACK.stroke_width(2)))).map(|_| ())
        }
    };
    r.map_err(fail)
}

/// `text` broken into lines of at most `width` characters, at spaces (a word longer than a line
/// stays whole), never beside a number: "300 km/h", "wheelsets 1 and 2", "ζ_b 0.02" stay on one
/// line (after "2," or before a number that follows ": " a break may fall).
fn wrap(text: &str, width: usize) -> Vec<String> {
    // A number, or a word that starts like one: a range "1–150", "0.5×".
    let numeric = |w: &str| {
        let w = w.trim().trim_end_matches([',', ':', ';', ')']);
        w.parse::<f64>().is_ok() || w.starts_with(|c: char| c.is_ascii_digit())
    };
    let punctuated = |w: &str| w.trim_end().ends_with([',', ':', ';']);
    // A short parenthesis, "(λ 1–150 m)", is one group.
    let open = |g: &str| g.matches('(').count() > g.matches(')').count() && g.chars().count() < 24;
    // Groups of words that stay on one line.
    let mut groups: Vec<String> = Vec::new();
    let mut last = "";
    for word in text.split_inclusive(' ') {
        let glued = (numeric(last) && !punctuated(last))
            || (numeric(word) && !punctuated(last))
            || groups.last().is_some_and(|g| open(g));
        match groups.last_mut() {
            Some(g) if glued => g.push_str(word),
            _ => groups.push(word.to_string()),
        }
        last = word;
    }
    let mut lines: Vec<String> = Vec::new();
    let mut cur = String::new();
    for g in groups {
        if !cur.is_empty() && cur.chars().count() + g.trim_end().chars().count() > width {
            lines.push(cur.trim_end().to_string());
            cur.clear();
        }
        cur.push_str(&g);
    }
    if !cur.trim().is_empty() {
        lines.push(cur.trim_end().to_string());
    }
    lines
}

/// Renders a figure to an SVG document. Errors when a series has `x` and `y` of different
/// lengths or when plotters fails.
pub fn render_figure(fig: &Figure) -> Result<String> {
    for p in &fig.panels {
        for s in &p.series {
            if s.x.len() != s.y.len() {
                return Err(Error::invalid(
                    format!("series '{}'", s.label),
                    format!("{} x / {} y", s.x.len(), s.y.len()),
                    "equal lengths",
                ));
            }
        }
    }
    let entries = legend_entries(fig);
    let note_lines: Vec<String> =
        fig.notes.iter().flat_map(|n| wrap(n, ((fig.size.0 as usize).saturating_sub(40) / 7).max(20))).collect();
    let size = (fig.size.0, fig.size.1 + if note_lines.is_empty() { 0 } else { 12 + 18 * note_lines.len() as u32 });
    let mut out = String::new();
    {
        let root = SVGBackend::with_string(&mut out, size).into_drawing_area();
        root.fill(&WHITE).map_err(fail)?;
        let lines = wrap(&fig.title, ((fig.size.0 as usize).saturating_sub(40) / 9).max(20));
        let font = ("sans-serif", 17).into_font().color(&BLACK).pos(Pos::new(HPos::Center, VPos::Top));
        for (k, l) in lines.iter().enumerate() {
            root.draw(&Text::new(l.clone(), (fig.size.0 as i32 / 2, 8 + 22 * k as i32), font.clone())).map_err(fail)?;
        }
        let body = if lines.is_empty() { root.clone() } else { root.split_vertically(14 + 22 * lines.len() as u32).1 };
        let body = if note_lines.is_empty() {
            body
        } else {
            let (_, bh) = body.dim_in_pixel();
            let (top, foot) = body.split_vertically(bh.saturating_sub(12 + 18 * note_lines.len() as u32));
            let small = ("sans-serif", 13).into_font().color(&BLACK);
            for (k, l) in note_lines.iter().enumerate() {
                foot.draw(&Text::new(l.clone(), (20, 4 + 18 * k as i32), small.clone())).map_err(fail)?;
            }
            top
        };
        let (w, _) = body.dim_in_pixel();
        let heat = fig.panels.iter().find_map(|p| p.heat.as_ref());
        let widest = entries
            .iter()
            .map(|(l, _)| l.chars().count())
            .chain(heat.map(|h| h.label.chars().count().saturating_sub(5)))
            .max();
        let legend_w = widest.map_or(0, |n| (n as u32 * 7 + 44).clamp(120, 340));
        let (plots, legend) = body.split_horizontally(w.saturating_sub(legend_w));
        let cols = fig.cols.clamp(1, fig.panels.len().max(1));
        let rows = fig.panels.len().div_ceil(cols).max(1);
        let areas = plots.split_evenly((rows, cols));
        for (p, a) in fig.panels.iter().zip(&areas) {
            draw_panel(a, p)?;
        }
        draw_legend(&legend, &entries)?;
        if let Some(h) = heat {
            let (_, lh) = legend.dim_in_pixel();
            draw_colour_bar(&legend, h, 30 + 20 * entries.len() as i32 + 10, lh as i32 - 60)?;
        }
        root.present().map_err(fail)?;
    }
    if fig.panels.iter().any(|p| p.heat.is_some()) {
        // Abutting cells drawn with anti-aliased edges show hairline seams in most renderers
        // (they read as cell outlines): rectangles are drawn with crisp edges instead.
        out = out.replace("<rect ", "<rect shape-rendering=\"crispEdges\" ");
    }
    Ok(out)
}

/// Renders a one-panel chart (900 × 480 px plus the legend).
pub fn render(chart: &Chart) -> Result<String> {
    let mut f = Figure::grid(String::new(), vec![chart.clone()], 1);
    f.size = (1000, 480);
    if !chart.title.is_empty() {
        f.title = chart.title.clone();
        f.panels[0].title = String::new();
    }
    render_figure(&f)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn titles_wrap_at_spaces_but_never_beside_a_number() {
        // Each break the plain rule would make lands between a number and its unit or word.
        assert_eq!(wrap("abc, def 300 km/h", 11), ["abc,", "def 300 km/h"]);
        assert_eq!(wrap("on wheelsets 1 and 2, no delay", 22), ["on wheelsets 1 and 2,", "no delay"]);
        assert_eq!(
            wrap("tracks a; flexible body, f_b 10 Hz, ζ_b 0.02)", 40),
            ["tracks a; flexible body, f_b 10 Hz,", "ζ_b 0.02)"]
        );
        assert_eq!(wrap("alpha beta gamma", 10), ["alpha beta", "gamma"]);
        for line in wrap("French Thalys (PBKA) [thalys], 300 km/h, track german-low (λ 1–150 m)", 30) {
            assert!(!line.ends_with(" 300") && !line.starts_with("km/h"), "{line}");
        }
        // Nor beside a range: a Pareto title broke "λ 1–150 m" after "λ" or before "m".
        for width in 20..110 {
            let lines = wrap(
                "thalys-lhs: Sperling W_z at centre [-] against the largest rms secondary stroke, 1 scenario, λ 1–150 m",
                width,
            );
            assert!(lines.iter().any(|l| l.ends_with("λ 1–150 m")), "{width}: {lines:?}");
        }
        // Nor inside a short parenthesis (a heat map's title broke "(λ 1–150 m)" after "(λ").
        for width in 20..80 {
            let lines =
                wrap("Sperling W_z at centre [-] over c1z × c2z: French Thalys, track german-low (λ 1–150 m)", width);
            assert!(lines.iter().any(|l| l.ends_with("(λ 1–150 m)")), "{width}: {lines:?}");
        }
    }

    #[test]
    fn renders_lines_and_points_with_labels() {
        let x: Vec<f64> = (0..100).map(|i| i as f64 * 0.1).collect();
        let y: Vec<f64> = x.iter().map(|t| t.sin()).collect();
        let svg = render(&Chart::new("A title", "t [s]", "z [m]").line("sine", &x[..], &y[..]).points(
            "pts",
            &x[..5],
            &y[..5],
        ))
        .unwrap();
        assert!(svg.starts_with("<svg") && svg.contains("A title") && svg.contains("t [s]") && svg.contains("sine"));
        is_well_formed(&svg).unwrap();
        assert!(!svg.contains(">-0<") && !svg.contains(">-0.0<"), "a negative zero tick");
    }

    #[test]
    fn long_lines_become_an_envelope_that_keeps_the_extremes() {
        let x: Vec<f64> = (0..100_000).map(|i| i as f64).collect();
        let mut y = vec![0.0; 100_000];
        y[54_321] = 5.0;
        y[7] = -3.0;
        let run: Vec<(f64, f64)> = x.iter().copied().zip(y.iter().copied()).collect();
        let e = envelope(&run, 400);
        assert!(e.len() <= 1600);
        assert!(
            e.iter().any(|p| p.1.to_bits() == 5f64.to_bits()) && e.iter().any(|p| p.1.to_bits() == (-3f64).to_bits())
        );
        let svg = render(&Chart::new("t", "t [s]", "a").line("a", &x[..], &y[..])).unwrap();
        assert!(svg.len() < 200_000, "{} bytes", svg.len());
    }

    #[test]
    fn log_axes_skip_what_they_cannot_draw_and_colours_stay_distinct() {
        let x = [0.0, 0.5, 1.0, 10.0, 100.0];
        let y = [1.0, -1.0, 1e-3, 1e-2, 1e-1];
        let p = Panel::new("", "f [Hz]", "G").log_log().line("g", &x[..], &y[..]);
        assert_eq!(runs(&p.series[0], Scale::Log, Scale::Log, None), vec![vec![(0.0, -3.0), (1.0, -2.0), (2.0, -1.0)]]);
        is_well_formed(&render(&p).unwrap()).unwrap();
        let c: Vec<RGBColor> = (0..40).map(colour).collect();
        for i in 0..c.len() {
            for j in 0..i {
                assert_ne!(c[i], c[j], "colours {i} and {j}");
            }
        }
    }

    #[test]
    fn the_legend_sits_right_of_every_panel() {
        let x: Vec<f64> = (0..50).map(f64::from).collect();
        let panels = vec![
            Panel::new("a", "x", "y").line("LEGEND-ONE", &x[..], &x[..]),
            Panel::new("b", "x", "y").line("LEGEND-TWO", &x[..], &x[..]),
        ];
        let fig = Figure::grid("t", panels, 2);
        let svg = render_figure(&fig).unwrap();
        // Every series line ends left of the legend column (which starts 34 px before its
        // first label); only the legend's own samples are drawn in it.
        let label_x = |label: &str| -> i32 {
            let at = svg.find(&format!(">\n{label}\n<")).unwrap();
            let tag = &svg[svg[..at].rfind("<text").unwrap()..at];
            tag.split("x=\"").nth(1).unwrap().split('"').next().unwrap().parse().unwrap()
        };
        let column = label_x("LEGEND-ONE").min(label_x("LEGEND-TWO")) - 34;
        let mut in_legend = 0;
        for poly in svg.split("<polyline").skip(1) {
            let pts = poly.split("points=\"").nth(1).unwrap().split('"').next().unwrap();
            let xs: Vec<i32> = pts.split_whitespace().map(|p| p.split(',').next().unwrap().parse().unwrap()).collect();
            if xs.iter().all(|x| *x >= column) {
                in_legend += 1;
            } else {
                assert!(xs.iter().all(|x| *x < column), "a line from the plots reaches the legend at {column}: {xs:?}");
            }
        }
        assert_eq!(in_legend, 2, "the two legend samples");
    }

    #[test]
    fn long_titles_wrap_at_spaces() {
        assert_eq!(wrap("a bb ccc dddd", 6), ["a bb", "ccc", "dddd"]);
        assert_eq!(wrap("", 6), Vec::<String>::new());
        let t = "x".repeat(30);
        assert_eq!(wrap(&format!("{t} y"), 10), [t.as_str(), "y"]);
    }

    #[test]
    fn mismatched_lengths_are_an_error_and_broken_svg_is_caught() {
        let (x, y) = ([0.0, 1.0], [0.0]);
        assert!(render(&Chart::new("t", "x", "y").line("s", &x[..], &y[..])).is_err());
        let ns = "<svg xmlns=\"http://www.w3.org/2000/svg\"";
        assert!(is_well_formed(&format!("{ns}><g></svg>")).is_err());
        assert!(is_well_formed(&format!("{ns}><rect x=\"1/></svg>")).is_err());
        assert!(is_well_formed(&format!("{ns}><text>a & b</text></svg>")).is_err());
        assert!(is_well_formed(&format!("{ns}><rect x=\"1\" x=\"2\"/></svg>")).is_err());
        assert!(is_well_formed(&format!("{ns}><rect x=1/></svg>")).is_err());
        assert!(is_well_formed("<svg><g/></svg>").is_err(), "no namespace");
        assert!(is_well_formed(&format!("{ns}><g><rect/></g><text>a &amp; b &#916;</text></svg>")).is_ok());
    }
}
