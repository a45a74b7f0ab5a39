//! Sweep reports: `best.csv` (the best designs per scenario and ranking point), `pareto.csv`
//! (the Pareto front of the objective against the largest rms secondary stroke), the Pareto
//! scatter and the heat map of a two-variable grid as SVG strings. Writers take any
//! `io::Write`; nothing here touches a file.

use crate::error::{Error, Result};
use crate::report::svg::{render, Chart};
use crate::sweep::plan::{Plan, Scale, INDEX_NAMES};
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

fn head(plan: &Plan, extra: &str) -> String {
    let vars: Vec<&str> = plan.vars.iter().map(|v| v.name).collect();
    format!(
        "train,speed_kmh,track,point,{extra}case_id,{},{},max_sec_stroke_rms",
        vars.join(","),
        INDEX_NAMES[plan.objective]
    )
}

/// Writes best.csv: per scenario and ranking point the `best` designs, lowest objective first
/// (columns: scenario, point, rank, case id, variables [SI], objective, largest rms secondary
/// stroke [m]).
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

/// The Pareto scatter (first ranking point): a thinned sample of all designs of the first six
/// scenarios in grey-blue, each scenario's front as a line. Strokes in mm.
pub fn pareto_svg(plan: &Plan, summaries: &[ScenarioSummary]) -> Result<String> {
    let shown: Vec<&ScenarioSummary> = summaries.iter().take(5).collect();
    let (mut sx, mut sy) = (Vec::new(), Vec::new());
    for s in &shown {
        for &(o, st) in &s.sample {
            sx.push(st * 1e3);
            sy.push(o);
        }
    }
    let fronts: Vec<(String, Vec<f64>, Vec<f64>)> = shown
        .iter()
        .map(|s| {
            let f = &s.front[0];
            (
                format!("front {}", scenario_fields(plan, s.scenario).replace(',', " ")),
                f.iter().map(|c| c.stroke * 1e3).collect(),
                f.iter().map(|c| c.objective).collect(),
            )
        })
        .collect();
    let more = if summaries.len() > shown.len() { format!(" (first {} of {} scenarios)", shown.len(), summaries.len()) } else { String::new() };
    let obj = INDEX_NAMES[plan.objective];
    let mut chart = Chart::new(
        format!("{}: {obj} at {} vs largest secondary stroke{more}", plan.file.name, plan.rank_points[0].name()),
        "largest rms secondary stroke [mm]",
        obj.to_string(),
    );
    chart = chart.points("designs (sample)", &sx, &sy);
    for (label, x, y) in &fronts {
        chart = chart.line(label.clone(), x, y);
    }
    render(&chart)
}

/// Colour for t ∈ [0, 1] (viridis-like: dark blue → green → yellow).
fn ramp(t: f64) -> RGBColor {
    let stops = [(68.0, 1.0, 84.0), (59.0, 82.0, 139.0), (33.0, 145.0, 140.0), (94.0, 201.0, 98.0), (253.0, 231.0, 37.0)];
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
    let fail = |e: String| Error::Unsupported(format!("SVG rendering failed: {e}"));
    let (vx, vy) = (&plan.vars[0], &plan.vars[1]);
    let (ex, ey) = (edges(&heat.x, vx.scale), edges(&heat.y, vy.scale));
    let finite: Vec<f64> = heat.z.iter().copied().filter(|z| z.is_finite()).collect();
    let lo = finite.iter().copied().fold(f64::INFINITY, f64::min);
    let hi = finite.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let span = if hi > lo { hi - lo } else { 1.0 };
    let obj = INDEX_NAMES[plan.objective];
    let title = format!("{obj} at {}: {}", plan.rank_points[0].name(), scenario_fields(plan, sum.scenario).replace(',', " "));
    let mut out = String::new();
    {
        let root = SVGBackend::with_string(&mut out, (820, 640)).into_drawing_area();
        root.fill(&WHITE).map_err(|e| fail(e.to_string()))?;
        let (main, bar) = root.split_horizontally(720);
        let xr = ex[0]..ex[ex.len() - 1];
        let yr = ey[0]..ey[ey.len() - 1];
        let mut b = ChartBuilder::on(&main);
        b.caption(&title, ("sans-serif", 16)).margin(12).x_label_area_size(45).y_label_area_size(75);
        let xd = format!("{} [SI]{}", vx.name, if vx.scale == Scale::Log { " (log)" } else { "" });
        let yd = format!("{} [SI]{}", vy.name, if vy.scale == Scale::Log { " (log)" } else { "" });
        let cells = |c: &mut dyn FnMut((f64, f64), (f64, f64), RGBColor) -> Result<()>| -> Result<()> {
            for i in 0..heat.x.len() {
                for j in 0..heat.y.len() {
                    let z = heat.z[i * heat.y.len() + j];
                    let col = if z.is_finite() { ramp((z - lo) / span) } else { RGBColor(200, 200, 200) };
                    c((ex[i], ey[j]), (ex[i + 1], ey[j + 1]), col)?;
                }
            }
            Ok(())
        };
        let best = sum.best.first().and_then(|b| b.first()).map(|c| (c.values[0], c.values[1]));
        macro_rules! draw {
            ($ctx:expr) => {{
                let mut ctx = $ctx.map_err(|e| fail(e.to_string()))?;
                ctx.configure_mesh().x_desc(xd.as_str()).y_desc(yd.as_str()).disable_mesh().draw().map_err(|e| fail(e.to_string()))?;
                let mut rects = Vec::new();
                cells(&mut |a, b, c| {
                    rects.push(Rectangle::new([a, b], c.filled()));
                    Ok(())
                })?;
                ctx.draw_series(rects).map_err(|e| fail(e.to_string()))?;
                if let Some(p) = best {
                    ctx.draw_series(std::iter::once(Cross::new(p, 7, RED.stroke_width(2))))
                        .map_err(|e| fail(e.to_string()))?
                        .label("best grid point");
                }
            }};
        }
        match (vx.scale, vy.scale) {
            (Scale::Log, Scale::Log) => draw!(b.build_cartesian_2d(xr.log_scale(), yr.log_scale())),
            (Scale::Log, Scale::Linear) => draw!(b.build_cartesian_2d(xr.log_scale(), yr)),
            (Scale::Linear, Scale::Log) => draw!(b.build_cartesian_2d(xr, yr.log_scale())),
            (Scale::Linear, Scale::Linear) => draw!(b.build_cartesian_2d(xr, yr)),
        }
        let mut cb = ChartBuilder::on(&bar)
            .margin_top(40)
            .margin_bottom(57)
            .margin_right(50)
            .y_label_area_size(0)
            .right_y_label_area_size(45)
            .build_cartesian_2d(0.0..1.0, lo..(lo + span))
            .map_err(|e| fail(e.to_string()))?;
        cb.configure_mesh().disable_mesh().disable_x_axis().y_desc(obj).draw().map_err(|e| fail(e.to_string()))?;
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

/// File name of a scenario's heat map.
pub fn heatmap_name(plan: &Plan, s: usize) -> String {
    let clean = |x: &str| x.chars().map(|c| if c.is_ascii_alphanumeric() || c == '-' || c == '.' { c } else { '_' }).collect::<String>();
    format!("heatmap-{}-{}kmh-{}.svg", clean(&plan.train_of(s).key), plan.scenarios[s].speed_kmh, clean(plan.track_of(s)))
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
    fn log_edges_are_geometric_midpoints() {
        let e = edges(&[1.0, 100.0], Scale::Log);
        assert!((e[1] - 10.0).abs() < 1e-12 && (e[0] - 0.1).abs() < 1e-12 && (e[2] - 1000.0).abs() < 1e-9);
    }
}
