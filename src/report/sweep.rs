//! Sweep reports: `best.csv` (the best designs per scenario and ranking point), `pareto.csv`
//! (the Pareto front of the objective against the largest rms secondary stroke), the Pareto
//! scatter and the heat map of a two-variable grid as SVG strings. Writers take any
//! `io::Write`; nothing here touches a file.

use crate::error::{Error, Result};

use crate::sweep::layout::with_unit;
use crate::sweep::plan::{DesignVar, Plan, Scale};
use crate::sweep::post::{Candidate, Heat, ScenarioSummary};
use plotters::prelude::*;
use std::io::{self, Write};

/// `train,speed_kmh,track` of scenario `s`.
fn scenario_fields(plan: &Plan, s: usize) -> String {
    format!("{},{},{}", plan.train_of(s).key, plan.scenarios[s].speed_kmh, plan.track_of(s))
}

fn candidate_fields(c: &Candidate) -> String {
    let mut s = c.case_id.to_string();
    for v in &c.values {
        s.push_str(&format!(",{v}"));
    }
    s.push_str(&format!(",{},{}", c.objective, c.stroke));
    s
}

/// The header of best.csv and pareto.csv: the variables as cases.csv names them, the
/// objective at the ranking point (`wz`, `aw_wk_m_s2`, …) and the largest rms secondary stroke.
fn head(plan: &Plan, extra: &str) -> String {
    let l = plan.layout();
    let vars: Vec<&str> = (0..plan.vars.len()).map(|k| l.columns()[l.var(k)].name.as_str()).collect();
    format!(
        "train,speed_kmh,track,point,{extra}case_id,{},{},secondary_stroke_rms_max_m",
        vars.join(","),
        with_unit(plan.objective.name(), plan.objective.unit())
    )
}

/// Writes best.csv: per scenario and ranking point the `best` designs, lowest objective first
/// (columns: scenario, point, rank, case id, variables [SI], objective, largest rms secondary
/// stroke [m]; named as cases.csv names them).
pub fn write_best_csv(mut w: impl Write, plan: &Plan, summaries: &[ScenarioSummary]) -> io::Result<()> {
    writeln!(w, "{}", head(plan, "rank,"))?;
    for sum in summaries {
        for (r, rp) in plan.rank_points.iter().enumerate() {
            for (k, c) in sum.best[r].iter().enumerate() {
                writeln!(w, "{},{},{},{}", scenario_fields(plan, sum.scenario), rp.name(), k + 1, candidate_fields(c))?;
            }
        }
    }
    Ok(())
}

/// Writes pareto.csv: per scenario and ranking point the designs no other design beats in both
/// the objective and the largest rms secondary stroke, by ascending objective.
pub fn write_pareto_csv(mut w: impl Write, plan: &Plan, summaries: &[ScenarioSummary]) -> io::Result<()> {
    writeln!(w, "{}", head(plan, ""))?;
    for sum in summaries {
        for (r, rp) in plan.rank_points.iter().enumerate() {
            for c in &sum.front[r] {
                writeln!(w, "{},{},{}", scenario_fields(plan, sum.scenario), rp.name(), candidate_fields(c))?;
            }
        }
    }
    Ok(())
}

const FRONT_COLOURS: [RGBColor; 6] = [
    RGBColor(214, 39, 40),
    RGBColor(31, 119, 180),
    RGBColor(44, 160, 44),
    RGBColor(255, 127, 14),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
];

/// A tick label with three significant digits and a k/M suffix (1.5e5 → "150k", 98 716 →
/// "98.7k").
fn tick(v: f64) -> String {
    let (x, suffix) = if v.abs() >= 1e6 {
        (v / 1e6, "M")
    } else if v.abs() >= 1e3 {
        (v / 1e3, "k")
    } else {
        (v, "")
    };
    let d = if x == 0.0 { 0 } else { (2 - x.abs().log10().floor() as i32).max(0) as usize };
    let t = format!("{x:.d$}");
    let t = if t.contains('.') { t.trim_end_matches('0').trim_end_matches('.').to_string() } else { t };
    format!("{t}{suffix}")
}

/// The Pareto scatter (first ranking point): a thinned sample of all designs of the first six
/// scenarios as light grey dots, each scenario's front as a coloured line with markers.
/// Strokes in mm.
pub fn pareto_svg(plan: &Plan, summaries: &[ScenarioSummary]) -> Result<String> {
    let fail = |e: String| Error::Unsupported(format!("SVG rendering failed: {e}"));
    let shown: Vec<&ScenarioSummary> = summaries.iter().take(FRONT_COLOURS.len()).collect();
    let sample: Vec<(f64, f64)> = shown
        .iter()
        .flat_map(|s| s.sample.iter().map(|&(o, st)| (st * 1e3, o)))
        .filter(|p| p.0.is_finite() && p.1.is_finite())
        .collect();
    let fronts: Vec<Vec<(f64, f64)>> =
        shown.iter().map(|s| s.front[0].iter().map(|c| (c.stroke * 1e3, c.objective)).collect()).collect();
    let all = sample.iter().chain(fronts.iter().flatten());
    let (mut x0, mut x1, mut y0, mut y1) = (f64::INFINITY, f64::NEG_INFINITY, f64::INFINITY, f64::NEG_INFINITY);
    for &(x, y) in all {
        x0 = x0.min(x);
        x1 = x1.max(x);
        y0 = y0.min(y);
        y1 = y1.max(y);
    }
    if !(x0.is_finite() && y0.is_finite()) {
        (x0, x1, y0, y1) = (0.0, 1.0, 0.0, 1.0);
    }
    let pad = |a: f64, b: f64| {
        let p = if b > a { 0.04 * (b - a) } else { 0.5 * a.abs().max(1e-9) };
        (a - p, b + p)
    };
    let ((x0, x1), (y0, y1)) = (pad(x0, x1), pad(y0, y1));
    let more = if summaries.len() > shown.len() {
        format!(" (first {} of {} scenarios)", shown.len(), summaries.len())
    } else {
        String::new()
    };
    let obj = plan.objective.name();
    let title =
        format!("{}: {obj} at {} vs largest secondary stroke{more}", plan.file.name, plan.rank_points[0].name());
    let mut out = String::new();
    {
        let root = SVGBackend::with_string(&mut out, (900, 520)).into_drawing_area();
        root.fill(&WHITE).map_err(|e| fail(e.to_string()))?;
        let mut ctx = ChartBuilder::on(&root)
            .caption(&title, ("sans-serif", 17))
            .margin(12)
            .x_label_area_size(42)
            .y_label_area_size(60)
            .build_cartesian_2d(x0..x1, y0..y1)
            .map_err(|e| fail(e.to_string()))?;
        ctx.configure_mesh()
            .x_desc("largest rms secondary stroke [mm]")
            .y_desc(obj)
            .light_line_style(RGBColor(238, 238, 238))
            .draw()
            .map_err(|e| fail(e.to_string()))?;
        ctx.draw_series(sample.iter().map(|&p| Circle::new(p, 2, RGBColor(185, 185, 185).filled())))
            .map_err(|e| fail(e.to_string()))?
            .label("designs (thinned sample)")
            .legend(|(x, y)| Circle::new((x + 9, y), 3, RGBColor(185, 185, 185).filled()));
        for (k, (s, f)) in shown.iter().zip(&fronts).enumerate() {
            let c = FRONT_COLOURS[k];
            ctx.draw_series(LineSeries::new(f.iter().copied(), c.stroke_width(2))).map_err(|e| fail(e.to_string()))?;
            ctx.draw_series(f.iter().map(|&p| Circle::new(p, 3, c.filled())))
                .map_err(|e| fail(e.to_string()))?
                .label(format!("Pareto front, {}", scenario_fields(plan, s.scenario).replace(',', " ")))
                .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], c.stroke_width(3)));
        }
        ctx.configure_series_labels()
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK.mix(0.3))
            .position(SeriesLabelPosition::UpperRight)
            .draw()
            .map_err(|e| fail(e.to_string()))?;
        root.present().map_err(|e| fail(e.to_string()))?;
    }
    Ok(out)
}

/// Colour for t ∈ [0, 1] (viridis-like: dark blue → green → yellow).
fn ramp(t: f64) -> RGBColor {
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

/// Cell edges of grid values (midpoints, in log or linear space).
fn edges(v: &[f64], scale: Scale) -> Vec<f64> {
    let t = |x: f64| if scale == Scale::Log { x.ln() } else { x };
    let back = |x: f64| if scale == Scale::Log { x.exp() } else { x };
    let n = v.len();
    if n == 1 {
        return vec![back(t(v[0]) - 0.5), back(t(v[0]) + 0.5)];
    }
    let mut e = Vec::with_capacity(n + 1);
    e.push(back(t(v[0]) - (t(v[1]) - t(v[0])) / 2.0));
    for i in 0..n - 1 {
        e.push(back((t(v[i]) + t(v[i + 1])) / 2.0));
    }
    e.push(back(t(v[n - 1]) + (t(v[n - 1]) - t(v[n - 2])) / 2.0));
    e
}

/// The heat map of the objective over a two-variable grid (one scenario), with the best grid
/// point marked and a colour bar.
pub fn heatmap_svg(plan: &Plan, sum: &ScenarioSummary, heat: &Heat) -> Result<String> {
    let (vx, vy) = (&plan.vars[0], &plan.vars[1]);
    let obj = plan.objective.name();
    let title =
        format!("{obj} at {}: {}", plan.rank_points[0].name(), scenario_fields(plan, sum.scenario).replace(',', " "));
    let desc = |v: &DesignVar| {
        format!("{} [{}]{}", v.name(), v.var.unit(), if v.scale == Scale::Log { ", log scale" } else { "" })
    };
    let best = sum.best.first().and_then(|b| b.first()).map(|c| (c.values[0], c.values[1]));
    let axes = HeatAxes { title, x: desc(vx), y: desc(vy), x_scale: vx.scale, y_scale: vy.scale, bar: obj.to_string() };
    draw_heat(&axes, heat, best, "(x: best)")
}

/// The heat map of the objective over (the one variable × speed) of a grid plan with one train,
/// one track and several speeds ([`Plan::is_var_speed_grid`]): `heat.x` the variable's grid
/// values, `heat.y` the speeds [km/h] in plan order. The lowest value at each speed is marked.
pub fn speed_heatmap_svg(plan: &Plan, heat: &Heat) -> Result<String> {
    let v = &plan.vars[0];
    let point = plan.rank_points[0].name();
    let obj = plan.objective.name();
    let label = if obj == "wz" { format!("Sperling W_z at {point} [-]") } else { format!("{obj} at {point}") };
    let title = format!("{label}: {} on {}", plan.trains[0].key, plan.tracks[0].0);
    let x = format!("{} [{}]{}", v.name(), v.var.unit(), if v.scale == Scale::Log { ", log scale" } else { "" });
    let axes =
        HeatAxes { title, x, y: "speed [km/h]".into(), x_scale: v.scale, y_scale: Scale::Linear, bar: label.clone() };
    let mut marks = Vec::new();
    for (j, &speed) in heat.y.iter().enumerate() {
        let best = (0..heat.x.len())
            .filter(|&i| heat.z[i * heat.y.len() + j].is_finite())
            .min_by(|&a, &b| heat.z[a * heat.y.len() + j].total_cmp(&heat.z[b * heat.y.len() + j]));
        marks.extend(best.map(|i| (heat.x[i], speed)));
    }
    draw_heat_marks(&axes, heat, &marks, 4, "(x: lowest per speed)")
}

/// Titles and scales of a heat map.
struct HeatAxes {
    title: String,
    x: String,
    y: String,
    x_scale: Scale,
    y_scale: Scale,
    bar: String,
}

fn draw_heat(axes: &HeatAxes, heat: &Heat, best: Option<(f64, f64)>, bar_caption: &str) -> Result<String> {
    draw_heat_marks(axes, heat, best.as_slice(), 8, bar_caption)
}

/// Draws `heat` (cells centred on its grid values, colour bar on the right), a red cross of
/// `size` px at each of `marks`.
fn draw_heat_marks(axes: &HeatAxes, heat: &Heat, marks: &[(f64, f64)], size: i32, bar_caption: &str) -> Result<String> {
    let fail = |e: String| Error::Unsupported(format!("SVG rendering failed: {e}"));
    // Drawn in the plan's coordinates (ln x on a log scale), ticks labelled with the values.
    let to = |scale: Scale| move |x: f64| if scale == Scale::Log { x.ln() } else { x };
    let back = |scale: Scale| move |t: f64| if scale == Scale::Log { t.exp() } else { t };
    let (tx, ty) = (to(axes.x_scale), to(axes.y_scale));
    let (bx, by) = (back(axes.x_scale), back(axes.y_scale));
    let ex: Vec<f64> = edges(&heat.x, axes.x_scale).into_iter().map(tx).collect();
    let ey: Vec<f64> = edges(&heat.y, axes.y_scale).into_iter().map(ty).collect();
    let finite: Vec<f64> = heat.z.iter().copied().filter(|z| z.is_finite()).collect();
    let lo = finite.iter().copied().fold(f64::INFINITY, f64::min);
    let hi = finite.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let (lo, span) = if lo.is_finite() && hi > lo {
        (lo, hi - lo)
    } else if lo.is_finite() {
        (lo, 1.0)
    } else {
        (0.0, 1.0)
    };
    let mut out = String::new();
    {
        let root = SVGBackend::with_string(&mut out, (840, 640)).into_drawing_area();
        root.fill(&WHITE).map_err(|e| fail(e.to_string()))?;
        let (main, bar) = root.split_horizontally(710);
        let mut ctx = ChartBuilder::on(&main)
            .caption(&axes.title, ("sans-serif", 16))
            .margin(12)
            .x_label_area_size(45)
            .y_label_area_size(70)
            .build_cartesian_2d(ex[0]..ex[ex.len() - 1], ey[0]..ey[ey.len() - 1])
            .map_err(|e| fail(e.to_string()))?;
        ctx.configure_mesh()
            .x_desc(axes.x.as_str())
            .y_desc(axes.y.as_str())
            .x_labels(7)
            .y_labels(9)
            .x_label_formatter(&|v| tick(bx(*v)))
            .y_label_formatter(&|v| tick(by(*v)))
            .label_style(("sans-serif", 13))
            .disable_mesh()
            .draw()
            .map_err(|e| fail(e.to_string()))?;
        let mut rects = Vec::with_capacity(heat.z.len());
        for i in 0..heat.x.len() {
            for j in 0..heat.y.len() {
                let z = heat.z[i * heat.y.len() + j];
                let col = if z.is_finite() { ramp((z - lo) / span) } else { RGBColor(200, 200, 200) };
                rects.push(Rectangle::new([(ex[i], ey[j]), (ex[i + 1], ey[j + 1])], col.filled()));
            }
        }
        ctx.draw_series(rects).map_err(|e| fail(e.to_string()))?;
        for &(x, y) in marks {
            ctx.draw_series(std::iter::once(Cross::new((tx(x), ty(y)), size, RED.stroke_width(2))))
                .map_err(|e| fail(e.to_string()))?;
        }
        let mut cb = ChartBuilder::on(&bar)
            .caption(bar_caption, ("sans-serif", 12))
            .margin_top(14)
            .margin_bottom(57)
            .margin_right(4)
            .margin_left(6)
            .y_label_area_size(0)
            .right_y_label_area_size(75)
            .build_cartesian_2d(0.0..1.0, lo..(lo + span))
            .map_err(|e| fail(e.to_string()))?;
        cb.configure_mesh()
            .disable_mesh()
            .disable_x_axis()
            .y_labels(8)
            .y_label_formatter(&|v| format!("{v:.3}"))
            .label_style(("sans-serif", 13))
            .y_desc(axes.bar.as_str())
            .draw()
            .map_err(|e| fail(e.to_string()))?;
        let n = 100;
        cb.draw_series((0..n).map(|k| {
            let (a, b) = (lo + span * k as f64 / n as f64, lo + span * (k + 1) as f64 / n as f64);
            Rectangle::new([(0.0, a), (1.0, b)], ramp(k as f64 / (n - 1) as f64).filled())
        }))
        .map_err(|e| fail(e.to_string()))?;
        root.present().map_err(|e| fail(e.to_string()))?;
    }
    Ok(out)
}

/// File name of the (variable × speed) heat map: `heatmap-<train>-<track>-<var>-speed.svg`.
pub fn speed_heatmap_name(plan: &Plan) -> String {
    let clean = |x: &str| {
        x.chars().map(|c| if c.is_ascii_alphanumeric() || c == '-' || c == '.' { c } else { '_' }).collect::<String>()
    };
    format!("heatmap-{}-{}-{}-speed.svg", clean(&plan.trains[0].key), clean(&plan.tracks[0].0), plan.vars[0].name())
}

/// File name of a scenario's heat map.
pub fn heatmap_name(plan: &Plan, s: usize) -> String {
    let clean = |x: &str| {
        x.chars().map(|c| if c.is_ascii_alphanumeric() || c == '-' || c == '.' { c } else { '_' }).collect::<String>()
    };
    format!(
        "heatmap-{}-{}kmh-{}.svg",
        clean(&plan.train_of(s).key),
        plan.scenarios[s].speed_kmh,
        clean(plan.track_of(s))
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ramp_ends_are_the_palette_ends() {
        assert_eq!(ramp(0.0), RGBColor(68, 1, 84));
        assert_eq!(ramp(1.0), RGBColor(253, 231, 37));
    }

    #[test]
    fn ticks_have_three_significant_digits() {
        assert_eq!(tick(98_716.0), "98.7k");
        assert_eq!(tick(150_000.0), "150k");
        assert_eq!(tick(2.45e6), "2.45M");
        assert_eq!(tick(5.5), "5.5");
    }

    #[test]
    fn log_edges_are_geometric_midpoints() {
        let e = edges(&[1.0, 100.0], Scale::Log);
        assert!((e[1] - 10.0).abs() < 1e-12 && (e[0] - 0.1).abs() < 1e-12 && (e[2] - 1000.0).abs() < 1e-9);
    }
}
