//! Sensitivity reports of a Saltelli sweep: `sensitivity.csv` (one row per scenario, output and
//! variable: first-order and total indices with their 95 % bootstrap intervals) and
//! `sensitivity.svg` (per scenario and output, the bars of S_i and S_Ti of every variable with
//! their intervals). Writers take any `io::Write`; nothing here touches a file.

use super::sweep::scenario_fields;
use crate::error::{Error, Result};
use crate::sweep::plan::Plan;
use crate::sweep::post::{ScenarioSummary, SENSITIVITY_OUTPUTS};
use crate::sweep::saltelli::Indices;
use plotters::prelude::*;
use std::io::{self, Write};

/// The header of sensitivity.csv.
pub const HEADER: &str = "train,speed_kmh,track,output,var,s1,s1_lo,s1_hi,st,st_lo,st_hi";

/// Writes sensitivity.csv: per scenario (plan order), output ([`SENSITIVITY_OUTPUTS`] order)
/// and variable (plan order) S_i, its interval, S_Ti, its interval (shortest round-trip
/// decimals; NaN when an output has no variance or no complete group of cases).
pub fn write_sensitivity_csv(mut w: impl Write, plan: &Plan, summaries: &[ScenarioSummary]) -> io::Result<()> {
    writeln!(w, "{HEADER}")?;
    for sum in summaries {
        let Some(sens) = &sum.sensitivity else { continue };
        for (o, name) in SENSITIVITY_OUTPUTS.iter().enumerate() {
            for (v, x) in plan.vars.iter().zip(&sens[o]) {
                writeln!(
                    w,
                    "{},{name},{},{},{},{},{},{},{}",
                    scenario_fields(plan, sum.scenario),
                    v.name(),
                    x.s1,
                    x.s1_lo,
                    x.s1_hi,
                    x.st,
                    x.st_lo,
                    x.st_hi
                )?;
            }
        }
    }
    Ok(())
}

/// Scenarios drawn in sensitivity.svg (the first ones; the title says so when there are more).
pub const SVG_SCENARIOS: usize = 4;

const S1_COLOUR: RGBColor = RGBColor(31, 119, 180);
const ST_COLOUR: RGBColor = RGBColor(255, 127, 14);

/// The y range of the panels: [0, 1], widened to every interval.
fn y_range(summaries: &[&ScenarioSummary]) -> (f64, f64) {
    let all = summaries.iter().flat_map(|s| s.sensitivity.iter().flatten().flatten());
    let (mut lo, mut hi) = (0.0f64, 1.0f64);
    for x in all {
        for v in [x.s1, x.s1_lo, x.s1_hi, x.st, x.st_lo, x.st_hi].into_iter().filter(|v| v.is_finite()) {
            lo = lo.min(v);
            hi = hi.max(v);
        }
    }
    let pad = 0.04 * (hi - lo);
    (if lo < 0.0 { lo - pad } else { 0.0 }, hi + pad)
}

/// sensitivity.svg: one row of panels per scenario (the first [`SVG_SCENARIOS`]), one panel
/// per output, in each the first-order (blue) and total (orange) index of every variable as
/// bars with the 95 % bootstrap interval as whiskers.
pub fn sensitivity_svg(plan: &Plan, summaries: &[ScenarioSummary]) -> Result<String> {
    let fail = |e: String| Error::Unsupported(format!("SVG rendering failed: {e}"));
    let shown: Vec<&ScenarioSummary> =
        summaries.iter().filter(|s| s.sensitivity.is_some()).take(SVG_SCENARIOS).collect();
    let names: Vec<&str> = plan.vars.iter().map(|v| v.name()).collect();
    // Wide enough that the variable names under the bars never run together: the plot area
    // (the panel less its y labels and margins, 68 px) gives each name its width at 12 px
    // (about 7 px a character) and a gap.
    let longest = names.iter().map(|n| n.chars().count()).max().unwrap_or(0) as u32;
    let panel_w = 270u32.max(68 + names.len() as u32 * (7 * longest + 14));
    let (panel_h, head, top) = (250u32, 26u32, 64u32);
    let (w, h) = (panel_w * SENSITIVITY_OUTPUTS.len() as u32, top + shown.len().max(1) as u32 * (head + panel_h));
    let (y0, y1) = y_range(&shown);
    let more = if summaries.len() > shown.len() {
        format!(" (first {} of {} scenarios)", shown.len(), summaries.len())
    } else {
        String::new()
    };
    let mut out = String::new();
    {
        let root = SVGBackend::with_string(&mut out, (w, h)).into_drawing_area();
        root.fill(&WHITE).map_err(|e| fail(e.to_string()))?;
        let (title, body) = root.split_vertically(top);
        let caption = format!(
            "{}: Sobol' sensitivity indices with 95 % bootstrap intervals, λ {}–{} m{more}",
            plan.file.name, plan.band.min_m, plan.band.max_m
        );
        title.draw(&Text::new(caption, (12, 8), ("sans-serif", 18).into_font())).map_err(|e| fail(e.to_string()))?;
        let legend = [(S1_COLOUR, "first order S_i", 12), (ST_COLOUR, "total S_Ti", 190)];
        for (c, label, x) in legend {
            title.draw(&Rectangle::new([(x, 38), (x + 16, 52)], c.filled())).map_err(|e| fail(e.to_string()))?;
            title
                .draw(&Text::new(label, (x + 22, 37), ("sans-serif", 14).into_font()))
                .map_err(|e| fail(e.to_string()))?;
        }
        let whisker = "whiskers: 95 % interval (percentile bootstrap)";
        title.draw(&Text::new(whisker, (330, 37), ("sans-serif", 14).into_font())).map_err(|e| fail(e.to_string()))?;
        let rows = body.split_evenly((shown.len().max(1), 1));
        for (row, sum) in rows.iter().zip(&shown) {
            let (label, panels) = row.split_vertically(head);
            let sc = sum.scenario;
            let text =
                format!("{} at {} km/h on {}", plan.train_of(sc).key, plan.scenarios[sc].speed_kmh, plan.track_of(sc));
            label
                .draw(&Text::new(text, (12, 6), ("sans-serif", 15).into_font().style(FontStyle::Bold)))
                .map_err(|e| fail(e.to_string()))?;
            let sens = sum.sensitivity.as_ref().expect("filtered above");
            for (o, panel) in panels.split_evenly((1, SENSITIVITY_OUTPUTS.len())).iter().enumerate() {
                draw_panel(panel, SENSITIVITY_OUTPUTS[o], &names, &sens[o], (y0, y1)).map_err(fail)?;
            }
        }
        root.present().map_err(|e| fail(e.to_string()))?;
    }
    Ok(out)
}

/// One panel: bars of S_i and S_Ti per variable with whiskers.
fn draw_panel<DB: DrawingBackend>(
    area: &DrawingArea<DB, plotters::coord::Shift>,
    output: &str,
    names: &[&str],
    ind: &[Indices],
    (y0, y1): (f64, f64),
) -> std::result::Result<(), String> {
    let e = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
    let d = names.len();
    let mut ctx = ChartBuilder::on(area)
        .caption(output, ("sans-serif", 14))
        .margin(8)
        .x_label_area_size(28)
        .y_label_area_size(52)
        .build_cartesian_2d(-0.5..d as f64 - 0.5, y0..y1)
        .map_err(e)?;
    ctx.configure_mesh()
        .disable_x_mesh()
        .x_labels(d)
        .x_label_formatter(&|x| {
            let i = x.round();
            if (x - i).abs() < 1e-6 && i >= 0.0 && (i as usize) < names.len() {
                names[i as usize].to_string()
            } else {
                String::new()
            }
        })
        .y_labels(6)
        .y_label_formatter(&|v| format!("{v:.1}"))
        .y_desc("index [-]")
        .max_light_lines(1)
        .light_line_style(RGBColor(240, 240, 240))
        .label_style(("sans-serif", 12))
        .draw()
        .map_err(e)?;
    for (i, x) in ind.iter().enumerate() {
        let c = i as f64;
        for (value, lo, hi, left, colour) in
            [(x.s1, x.s1_lo, x.s1_hi, c - 0.36, S1_COLOUR), (x.st, x.st_lo, x.st_hi, c + 0.02, ST_COLOUR)]
        {
            if !value.is_finite() {
                continue;
            }
            let (a, b) = (left, left + 0.34);
            ctx.draw_series(std::iter::once(Rectangle::new([(a, 0.0), (b, value)], colour.mix(0.85).filled())))
                .map_err(e)?;
            if lo.is_finite() && hi.is_finite() {
                let m = (a + b) / 2.0;
                let cap = [(m - 0.07, lo), (m + 0.07, lo), (m, lo), (m, hi), (m - 0.07, hi), (m + 0.07, hi)];
                ctx.draw_series(std::iter::once(PathElement::new(cap.to_vec(), BLACK.stroke_width(1)))).map_err(e)?;
            }
        }
    }
    ctx.draw_series(std::iter::once(PathElement::new(vec![(-0.5, 0.0), (d as f64 - 0.5, 0.0)], BLACK.mix(0.6))))
        .map_err(e)?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_y_range_covers_zero_to_one_and_every_interval() {
        let i = |lo: f64, hi: f64| Indices { s1: 0.5, s1_lo: lo, s1_hi: hi, st: 0.5, st_lo: 0.4, st_hi: 0.6 };
        let s = |x: Indices| ScenarioSummary {
            scenario: 0,
            best: vec![],
            front: vec![],
            sample: vec![],
            thinned: false,
            heat: None,
            sensitivity: Some(vec![vec![x]]),
            cases: 0,
            failed: 0,
        };
        let (lo, hi) = y_range(&[&s(i(0.1, 0.9))]);
        assert!(lo.to_bits() == 0f64.to_bits() && (hi - 1.04).abs() < 1e-12, "{lo} {hi}");
        let (lo, hi) = y_range(&[&s(i(-0.1, 1.2))]);
        assert!((lo + 0.1 + 0.052).abs() < 1e-12 && (hi - 1.2 - 0.052).abs() < 1e-12, "{lo} {hi}");
    }

    #[test]
    fn the_variable_names_under_the_bars_never_run_together() {
        // Six variables, bending_hz among them: each name's text, about 7 px a character at
        // 12 px, keeps a gap to its neighbours in every panel.
        let text = "name = \"six\"\ntrains = [\"thalys\"]\nmethod = \"saltelli\"\npoints = 8\n[body_flex]\n\
            [vehicle]\nk2r = 1.5e6\nc2r = 60e3\n[vars.k1z]\nmin = 1e6\nmax = 3e6\n[vars.c1z]\nmin = 2e4\nmax = 8e4\n\
            [vars.k2z]\nmin = 1e6\nmax = 4e6\n[vars.c2z]\nmin = 2e4\nmax = 8e4\n[vars.bending_hz]\nmin = 8.0\nmax = 14.0\n\
            [vars.c2r]\nmin = 3e4\nmax = 9e4\n";
        let plan = Plan::from_toml_str(text, "six.toml").unwrap();
        let x = Indices { s1: 0.3, s1_lo: 0.2, s1_hi: 0.4, st: 0.4, st_lo: 0.3, st_hi: 0.5 };
        let sum = ScenarioSummary {
            scenario: 0,
            best: vec![],
            front: vec![],
            sample: vec![],
            thinned: false,
            heat: None,
            sensitivity: Some(vec![vec![x; 6]; SENSITIVITY_OUTPUTS.len()]),
            cases: 0,
            failed: 0,
        };
        let svg = sensitivity_svg(&plan, &[sum]).unwrap();
        let names: Vec<&str> = plan.vars.iter().map(|v| v.name()).collect();
        let mut labels: Vec<(f64, &str)> = Vec::new();
        for t in svg.split("<text").skip(1) {
            let body = t.split_once('>').map(|(_, b)| b.split('<').next().unwrap_or("").trim()).unwrap_or("");
            if let Some(n) = names.iter().find(|n| **n == body) {
                let x: f64 = t.split("x=\"").nth(1).unwrap().split('"').next().unwrap().parse().unwrap();
                labels.push((x, n));
            }
        }
        assert_eq!(labels.len(), 6 * SENSITIVITY_OUTPUTS.len(), "{svg}");
        labels.sort_by(|a, b| a.0.total_cmp(&b.0));
        for w in labels.windows(2) {
            let room = 7.0 * (w[0].1.len() + w[1].1.len()) as f64 / 2.0 + 6.0;
            assert!(w[1].0 - w[0].0 >= room, "{:?} and {:?} run together", w[0], w[1]);
        }
    }
}
