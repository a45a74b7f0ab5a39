//! The colour-mapped field of a panel ([`Heat`]): its cells (centred on the grid values, edges
//! at the midpoints, neighbours of one colour step drawn as one rectangle, grey where a value
//! is missing), its contour lines at the colour bar's 1-2-5 levels with their labels placed clear
//! of each other, of the marked points and of the plot's edges, and the colour bar drawn in the
//! legend column.

use super::{fail, to, Area, Ctx, Scale};
use crate::error::{Error, Result};
use crate::report::ticks;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

/// A colour-mapped field over a grid: one cell per grid value, centred on it (edges at the
/// midpoints, geometric on a log axis), grey where the value is missing; contour lines at the
/// colour bar's labelled levels; the colour bar drawn in the legend column.
#[derive(Debug, Clone, PartialEq)]
pub struct Heat {
    /// Grid values along x (increasing).
    pub x: Vec<f64>,
    /// Grid values along y (increasing).
    pub y: Vec<f64>,
    /// The field, `z[i * y.len() + j]` at (`x[i]`, `y[j]`); NaN for no value.
    pub z: Vec<f64>,
    /// The colour bar's label with unit.
    pub label: String,
    /// Legend label of the grey cells (shown only when some value is missing).
    pub missing: String,
}

impl Heat {
    /// The finite range of the field (lo, hi), `None` when no value is finite.
    fn range(&self) -> Option<(f64, f64)> {
        let (lo, hi) = self
            .z
            .iter()
            .filter(|z| z.is_finite())
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &z| (a.min(z), b.max(z)));
        lo.is_finite().then_some((lo, hi))
    }

    /// The contour levels: 1-2-5 steps strictly inside the range, with the step.
    pub fn levels(&self) -> (Vec<f64>, f64) {
        match self.range() {
            Some((lo, hi)) if hi > lo => {
                let (t, step) = ticks::linear(lo, hi, 7);
                (t.into_iter().filter(|v| *v > lo && *v < hi).collect(), step)
            }
            _ => (Vec::new(), 1.0),
        }
    }
}

/// Cell edges of grid coordinates `c` (already transformed): midpoints, the outer cells as
/// wide as their neighbours (one unit wide for a single value).
pub(super) fn cell_edges(c: &[f64]) -> Vec<f64> {
    match c {
        [] => Vec::new(),
        [v] => vec![v - 0.5, v + 0.5],
        _ => {
            let n = c.len();
            let mut e = Vec::with_capacity(n + 1);
            e.push(c[0] - (c[1] - c[0]) / 2.0);
            e.extend(c.windows(2).map(|w| (w[0] + w[1]) / 2.0));
            e.push(c[n - 1] + (c[n - 1] - c[n - 2]) / 2.0);
            e
        }
    }
}

/// The colour of t ∈ [0, 1] on the heat maps' ramp (viridis-like: dark blue → green → yellow).
pub fn ramp(t: f64) -> RGBColor {
    let stops =
        [(68.0, 1.0, 84.0), (59.0, 82.0, 139.0), (33.0, 145.0, 140.0), (94.0, 201.0, 98.0), (253.0, 231.0, 37.0)];
    let t = if t.is_finite() { t.clamp(0.0, 1.0) } else { 0.0 };
    let x = t * (stops.len() - 1) as f64;
    let i = (x.floor() as usize).min(stops.len() - 2);
    let f = x - i as f64;
    let (a, b) = (stops[i], stops[i + 1]);
    let mix = |p: f64, q: f64| (p + f * (q - p)).round() as u8;
    RGBColor(mix(a.0, b.0), mix(a.1, b.1), mix(a.2, b.2))
}

/// Colour steps of the heat map's cells (neighbours of one step are drawn as one rectangle).
const HEAT_STEPS: usize = 96;

/// The grey of a missing value.
pub(super) const MISSING: RGBColor = RGBColor(200, 200, 200);

/// Pixel size of a contour label's font and the width of one of its characters.
const CONTOUR_FONT: u32 = 12;
const CONTOUR_CHAR_PX: i32 = 6;

/// Where to label a contour line: the pixel points `px` of the line, the label's half width and
/// height, the boxes already taken (x0, y0, x1, y1) and the plot's pixel box. The point at
/// the middle of the line's length, else at 1/3, 2/3, 1/6, 5/6 of it, whose label box lies
/// inside the plot and clear of every taken box; `None` for a line shorter than three labels.
fn contour_label_at(
    px: &[(i32, i32)],
    half: (i32, i32),
    taken: &[(i32, i32, i32, i32)],
    plot: (i32, i32, i32, i32),
) -> Option<(usize, (i32, i32, i32, i32))> {
    let mut along = vec![0.0f64];
    for w in px.windows(2) {
        let (dx, dy) = (f64::from(w[1].0 - w[0].0), f64::from(w[1].1 - w[0].1));
        along.push(along.last().copied().unwrap_or(0.0) + dx.hypot(dy));
    }
    let total = *along.last()?;
    if total < f64::from(6 * half.0) {
        return None;
    }
    [0.5, 1.0 / 3.0, 2.0 / 3.0, 1.0 / 6.0, 5.0 / 6.0].into_iter().find_map(|f| {
        let k = along.iter().position(|a| *a >= f * total)?;
        let (x, y) = px[k];
        let b = (x - half.0, y - half.1, x + half.0, y + half.1);
        let inside = b.0 >= plot.0 && b.1 >= plot.1 && b.2 <= plot.2 && b.3 <= plot.3;
        let clear = taken.iter().all(|t| b.2 < t.0 || b.0 > t.2 || b.3 < t.1 || b.1 > t.3);
        (inside && clear).then_some((k, b))
    })
}

/// Draws a heat layer: cells (neighbours of one colour step merged, no outlines, grey where
/// missing), then its contour lines, each labelled with its level in the colour bar's number
/// format (small text on the line, dark on the light part of the ramp and white on the dark;
/// at most one label a line, none where it would overlap another label, a marked `point` or
/// the plot's edge, or on a line too short for it).
pub(super) fn draw_heat(ctx: &mut Ctx, h: &Heat, xs: Scale, ys: Scale, points: &[(f64, f64)]) -> Result<()> {
    let cx: Vec<f64> = h.x.iter().map(|v| to(xs, *v)).collect();
    let cy: Vec<f64> = h.y.iter().map(|v| to(ys, *v)).collect();
    let (ex, ey) = (cell_edges(&cx), cell_edges(&cy));
    let (nx, ny) = (cx.len(), cy.len());
    if nx == 0 || ny == 0 || h.z.len() != nx * ny {
        return Err(Error::invalid("heat map", format!("{} values", h.z.len()), format!("{nx} x {ny} values")));
    }
    let (lo, hi) = h.range().unwrap_or((0.0, 1.0));
    let span = if hi > lo { hi - lo } else { 1.0 };
    // The colour step of each cell (None: missing).
    let step = |i: usize, j: usize| {
        let z = h.z[i * ny + j];
        z.is_finite().then(|| (((z - lo) / span) * (HEAT_STEPS - 1) as f64).round() as usize)
    };
    let mut rects = Vec::new();
    for j in 0..ny {
        let mut i0 = 0;
        while i0 < nx {
            let q = step(i0, j);
            let mut i1 = i0 + 1;
            while i1 < nx && step(i1, j) == q {
                i1 += 1;
            }
            let c = q.map_or(MISSING, |q| ramp(q as f64 / (HEAT_STEPS - 1) as f64));
            rects.push(Rectangle::new([(ex[i0], ey[j]), (ex[i1], ey[j + 1])], c.filled()));
            i0 = i1;
        }
    }
    ctx.draw_series(rects).map_err(fail)?;
    let (levels, step) = h.levels();
    let mut lines = Vec::new();
    for &level in &levels {
        for l in crate::report::contour::lines(&cx, &cy, &h.z, level) {
            ctx.draw_series(std::iter::once(PathElement::new(
                l.clone(),
                RGBColor(20, 20, 20).mix(0.6).stroke_width(1),
            )))
            .map_err(fail)?;
            lines.push((level, l));
        }
    }
    // Labels: the longest lines first, so a crowded level keeps its main line's label.
    let px = |p: &(f64, f64)| ctx.backend_coord(p);
    let (a, b) = (px(&(ex[0], ey[0])), px(&(ex[nx], ey[ny])));
    let plot = (a.0.min(b.0) + 2, a.1.min(b.1) + 2, a.0.max(b.0) - 2, a.1.max(b.1) - 2);
    let mut taken: Vec<(i32, i32, i32, i32)> = points
        .iter()
        .filter(|p| p.0.is_finite() && p.1.is_finite())
        .map(|p| {
            let (x, y) = px(p);
            (x - 10, y - 10, x + 10, y + 10)
        })
        .collect();
    // (level, the line, its pixel points)
    let mut labelled: Vec<_> = lines.iter().map(|(v, l)| (*v, l, l.iter().map(px).collect::<Vec<_>>())).collect();
    let length = |p: &[(i32, i32)]| {
        p.windows(2).map(|w| f64::from(w[1].0 - w[0].0).hypot(f64::from(w[1].1 - w[0].1))).sum::<f64>()
    };
    labelled.sort_by(|p, q| length(&q.2).total_cmp(&length(&p.2)));
    let (lo, hi) = h.range().unwrap_or((0.0, 1.0));
    let centred = Pos::new(HPos::Center, VPos::Center);
    for (level, line, p) in labelled {
        let text = ticks::label_linear(level, step);
        let half = (CONTOUR_CHAR_PX * text.chars().count() as i32 / 2 + 2, CONTOUR_FONT as i32 / 2 + 1);
        let Some((k, bx)) = contour_label_at(&p, half, &taken, plot) else { continue };
        taken.push(bx);
        let light = hi > lo && (level - lo) / (hi - lo) > 0.55;
        let colour = if light { RGBColor(20, 20, 20) } else { WHITE };
        let font = ("sans-serif", CONTOUR_FONT).into_font().color(&colour).pos(centred);
        ctx.draw_series(std::iter::once(Text::new(text, line[k], font))).map_err(fail)?;
    }
    Ok(())
}

/// Draws the colour bar of `h` into the legend column from pixel row `top` down to `bottom`:
/// the label, the ramp, the contour levels as lines across it with their values.
pub(super) fn draw_colour_bar(area: &Area, h: &Heat, top: i32, bottom: i32) -> Result<()> {
    let font = ("sans-serif", 12).into_font().color(&BLACK);
    area.draw(&Text::new(h.label.clone(), (4, top), font.clone())).map_err(fail)?;
    let (y0, y1) = (top + 22, bottom.max(top + 80));
    let Some((lo, hi)) = h.range() else { return Ok(()) };
    let span = if hi > lo { hi - lo } else { 1.0 };
    let n = 120;
    for k in 0..n {
        let a = y1 - (y1 - y0) * k / n;
        let b = y1 - (y1 - y0) * (k + 1) / n;
        area.draw(&Rectangle::new([(8, b), (30, a)], ramp((k as f64 + 0.5) / n as f64).filled())).map_err(fail)?;
    }
    let at = |v: f64| y1 - (((v - lo) / span) * (y1 - y0) as f64).round() as i32;
    let (levels, step) = h.levels();
    let mut marks: Vec<(f64, bool)> = vec![(lo, false), (hi, false)];
    marks.extend(levels.iter().map(|v| (*v, true)));
    for (v, is_level) in marks {
        let y = at(v);
        if is_level {
            area.draw(&PathElement::new(vec![(8, y), (30, y)], RGBColor(20, 20, 20).stroke_width(1))).map_err(fail)?;
        }
        let label = if is_level { ticks::label_linear(v, step) } else { ticks::label_linear(v, step / 5.0) };
        let gap = levels.iter().map(|l| (at(*l) - y).abs()).filter(|d| *d > 0).min().unwrap_or(99);
        if is_level || gap >= 14 {
            area.draw(&Text::new(label, (36, y - 7), font.clone())).map_err(fail)?;
        }
    }
    Ok(())
}
