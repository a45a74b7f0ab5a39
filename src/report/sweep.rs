//! Sweep reports: `best.csv` (the best designs per scenario and ranking point), `pareto.csv`
//! (the Pareto front of the objective against the largest rms secondary stroke), the Pareto
//! plots (one panel per scenario) and the heat maps (two-variable grids; one variable over
//! speed) as SVG strings. Writers take any
//! `io::Write`; nothing here touches a file.

use crate::error::Result;

use crate::report::svg::{self, render_figure, Figure, Mark, Marker, Panel, Style};
use crate::sweep::layout::with_unit;
use crate::sweep::plan::{DesignVar, Plan, Scale};
use crate::sweep::post::{Candidate, Heat, ScenarioSummary};
use std::io::{self, Write};

/// `train,speed_kmh,track` of scenario `s`.
pub fn scenario_fields(plan: &Plan, s: usize) -> String {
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

/// The baseline of each scenario as the Pareto plot marks it: (objective at the first
/// ranking point, largest rms secondary stroke [m]); `None` where it was not evaluated.
pub type Baselines = [Option<(f64, f64)>];

/// "thalys 300 km/h german-low": a scenario in a panel title.
fn scenario_words(plan: &Plan, s: usize) -> String {
    format!("{} {} km/h {}", plan.train_of(s).key, plan.scenarios[s].speed_kmh, plan.track_of(s))
}

/// The objective at the first ranking point with its unit, for axis labels ("Sperling W_z at
/// centre [-]", "aw_wk at max [m/s²]").
fn objective_axis(plan: &Plan) -> String {
    let u = plan.objective.unit();
    let name = if plan.objective == crate::sweep::Index::Wz { "Sperling W_z" } else { plan.objective.name() };
    format!(
        "{name} at {} [{}]",
        plan.rank_points[0].name(),
        if u.is_empty() { "-".to_string() } else { u.replace("^2", "²") }
    )
}

/// The baseline (the train as built) as the figures mark it: a black ring of `size`.
fn baseline_mark(x: f64, y: f64, size: u32, label: impl Into<String>) -> Mark {
    Mark::Point { x, y, marker: Marker::Ring, size, rgb: (0, 0, 0), label: label.into() }
}

/// The Pareto plots (first ranking point), one panel per scenario: a thinned sample of all
/// designs (grey), the Pareto front of the objective against the largest rms secondary stroke,
/// the baseline and the chosen design (lowest objective) marked. Strokes in mm. In a plan that
/// varies `bending_hz` the baseline is the train with its body as built (its f_b in the
/// legend); a panel without a baseline says so in its title, and a note under the panels says
/// why ([`crate::sweep::baseline::absent`], or that its evaluation failed).
pub fn pareto_svg(plan: &Plan, summaries: &[ScenarioSummary], baselines: &Baselines) -> Result<String> {
    let mut panels = Vec::new();
    let mut reasons: Vec<(String, Vec<String>)> = Vec::new(); // why, the trains it applies to
    let mut failed: Vec<String> = Vec::new();
    for sum in summaries {
        let s = sum.scenario;
        let mut p = Panel::new(scenario_words(plan, s), "largest rms secondary stroke [mm]", objective_axis(plan));
        let (sx, sy): (Vec<f64>, Vec<f64>) =
            sum.sample.iter().filter(|(o, st)| o.is_finite() && st.is_finite()).map(|&(o, st)| (st * 1e3, o)).unzip();
        let designs = if sum.thinned { "designs (thinned sample)" } else { "designs" };
        p = p.add(designs, sx, sy, Style::Markers(Marker::Circle), 7);
        if let Some(last) = p.series.last_mut() {
            last.marker_size = 2;
        }
        let (fx, fy): (Vec<f64>, Vec<f64>) = sum.front[0].iter().map(|c| (c.stroke * 1e3, c.objective)).unzip();
        p = p.add("Pareto front", fx, fy, Style::LineMarkers(Marker::Circle), 1);
        if let Some(&Some((o, st))) = baselines.get(s) {
            let label = match (plan.bending_var(), plan.built_bodies[plan.scenarios[s].train]) {
                (Some(_), Some(f)) => {
                    format!("baseline (body as built, f_b = {} Hz)", crate::util::round_sig(f.bending_hz, 4))
                }
                _ => "baseline".to_string(),
            };
            p = p.mark(baseline_mark(st * 1e3, o, 6, label));
        } else {
            p.title.push_str(", no baseline");
            let key = &plan.train_of(s).key;
            match crate::sweep::baseline::absent(plan, s) {
                Some(why) => match reasons.iter_mut().find(|(w, _)| *w == why) {
                    Some((_, keys)) if !keys.contains(key) => keys.push(key.clone()),
                    Some(_) => {}
                    None => reasons.push((why, vec![key.clone()])),
                },
                None => failed.push(scenario_words(plan, s)),
            }
        }
        if let Some(c) = sum.best.first().and_then(|b| b.first()) {
            p = p.mark(Mark::Point {
                x: c.stroke * 1e3,
                y: c.objective,
                marker: Marker::Square,
                size: 5,
                rgb: (44, 160, 44),
                label: format!("chosen design (lowest {})", plan.objective.name()),
            });
        }
        panels.push(p);
    }
    let n = panels.len();
    let cols = match n {
        0..=1 => 1,
        2..=4 => 2,
        _ => 3,
    };
    let title = format!(
        "{}: {} against the largest rms secondary stroke, {} scenario{}, λ {}–{} m",
        plan.file.name,
        objective_axis(plan),
        n,
        if n == 1 { "" } else { "s" },
        plan.band.min_m,
        plan.band.max_m
    );
    let mut fig = Figure::grid(title, panels, cols);
    for (why, keys) in reasons {
        fig.notes.push(format!("No baseline marked ({}): {why}.", keys.join(", ")));
    }
    if !failed.is_empty() {
        fig.notes.push(format!("No baseline marked: its evaluation failed or is not finite in {}.", failed.join(", ")));
    }
    render_figure(&fig)
}

/// A variable's axis label ("c2z [N s/m], log scale").
fn var_axis(v: &DesignVar) -> String {
    format!("{} [{}]{}", v.name(), v.var.unit(), if v.scale == Scale::Log { ", log scale" } else { "" })
}

fn axis_scale(v: &DesignVar) -> svg::Scale {
    if v.scale == Scale::Log {
        svg::Scale::Log
    } else {
        svg::Scale::Linear
    }
}

/// The cells of a heat map as the figure draws them, labelled with the objective.
fn svg_heat(plan: &Plan, heat: &Heat) -> svg::Heat {
    svg::Heat {
        x: heat.x.clone(),
        y: heat.y.clone(),
        z: heat.z.clone(),
        label: objective_axis(plan),
        missing: "failed cases".into(),
    }
}

/// "(each cell the lowest of 5 × 5 grid points)" for an aggregated map, else "".
fn cell_note(heat: &Heat) -> String {
    match heat.per_cell {
        [1, 1] => String::new(),
        [a, b] => format!(" (each cell the lowest of {a} × {b} grid points)"),
    }
}

/// A value of variable `v` to four digits with its unit: "316200 N/m".
fn value_unit(v: &DesignVar, x: f64) -> String {
    format!("{} {}", crate::util::round_sig(x, 4), v.var.unit())
}

/// "; k2z held at 316200 N/m" for each grid variable of one point (the heat maps step through
/// the others), else "".
fn held_note(plan: &Plan) -> String {
    if plan.file.method != crate::sweep::plan::Method::Grid {
        return String::new();
    }
    let axes = plan.grid_axes();
    (0..plan.vars.len())
        .filter(|k| !axes.contains(k))
        .map(|k| {
            let v = &plan.vars[k];
            format!("; {} held at {}", v.name(), value_unit(v, v.grid_value(0)))
        })
        .collect()
}

/// The baseline's value of variable `v` in scenario `s`: the train's suspension value, or for
/// `bending_hz` its body's frequency as built (`None` for a body rigid as built).
fn baseline_value(plan: &Plan, v: &DesignVar, s: usize) -> Option<f64> {
    match v.var.suspension() {
        Some(var) => Some(var.of_design(&plan.train_of(s).baseline())),
        None => plan.built_bodies[plan.scenarios[s].train].map(|f| f.bending_hz),
    }
}

/// The heat map of the objective over a two-variable grid (one scenario): cells without
/// outlines, contour lines at the colour bar's levels, the baseline (with `bending_hz`: the
/// body as built, when it has a frequency of its own) and the best design marked.
pub fn heatmap_svg(plan: &Plan, sum: &ScenarioSummary, heat: &Heat) -> Result<String> {
    let [ax, ay] = plan.heat_axes().unwrap_or([0, 1]);
    let (vx, vy) = (&plan.vars[ax], &plan.vars[ay]);
    let s = sum.scenario;
    let train = plan.train_of(s);
    let note = format!("{}{}", cell_note(heat), held_note(plan));
    let mut p = Panel::new(note.trim().trim_start_matches("; ").to_string(), var_axis(vx), var_axis(vy));
    (p.x_scale, p.y_scale) = (axis_scale(vx), axis_scale(vy));
    (p.x_si, p.y_si) = (true, true);
    p.heat = Some(svg_heat(plan, heat));
    if let (Some(a), Some(b)) = (baseline_value(plan, vx, s), baseline_value(plan, vy, s)) {
        // A baseline outside the grid is named in the panel's title, not drawn on its edge.
        let outside: Vec<String> = [(vx, a), (vy, b)]
            .iter()
            .filter(|(v, x)| !(v.min * (1.0 - 1e-9)..=v.max * (1.0 + 1e-9)).contains(x))
            .map(|(v, x)| format!("{} = {}", v.name(), value_unit(v, *x)))
            .collect();
        if outside.is_empty() {
            p = p.mark(baseline_mark(a, b, 7, "baseline"));
        } else {
            let sep = if p.title.is_empty() { "" } else { "; " };
            p.title = format!("{}{sep}baseline outside the grid ({})", p.title, outside.join(", "));
        }
    }
    if let Some(c) = sum.best.first().and_then(|b| b.first()) {
        p = p.mark(Mark::Point {
            x: c.values[ax],
            y: c.values[ay],
            marker: Marker::Cross,
            size: 8,
            rgb: (214, 39, 40),
            label: format!("best design (lowest {})", plan.objective.name()),
        });
    }
    let title = format!(
        "{} over {} × {}: {} [{}], {} km/h, track {} (λ {}–{} m)",
        objective_axis(plan),
        vx.name(),
        vy.name(),
        train.name,
        train.key,
        plan.scenarios[s].speed_kmh,
        plan.track_of(s),
        plan.band.min_m,
        plan.band.max_m
    );
    let mut fig = Figure::grid(title, vec![p], 1);
    fig.size = (1100, 700);
    render_figure(&fig)
}

/// The heat map of the objective over (the one variable × speed) of a grid plan with one train,
/// one track and several speeds ([`Plan::is_var_speed_grid`]): `heat.x` the variable's grid
/// values, `heat.y` the speeds [km/h] in plan order. The lowest value at each speed is marked,
/// the train's service speed drawn dashed; with `bending_hz` the body's frequency as built
/// (when it has one of its own) drawn dashed.
pub fn speed_heatmap_svg(plan: &Plan, heat: &Heat) -> Result<String> {
    let v = &plan.vars[plan.speed_axis().unwrap_or(0)];
    let train = &plan.trains[0];
    let note = format!("{}{}", cell_note(heat), held_note(plan));
    let mut p = Panel::new(note.trim().trim_start_matches("; ").to_string(), var_axis(v), "speed [km/h]");
    p.x_scale = axis_scale(v);
    p.x_si = v.var.suspension().is_some();
    p.heat = Some(svg_heat(plan, heat));
    let ny = heat.y.len();
    for (j, &speed) in heat.y.iter().enumerate() {
        let best = (0..heat.x.len())
            .filter(|&i| heat.z[i * ny + j].is_finite())
            .min_by(|&a, &b| heat.z[a * ny + j].total_cmp(&heat.z[b * ny + j]));
        if let Some(i) = best {
            p = p.mark(Mark::Point {
                x: heat.x[i],
                y: speed,
                marker: Marker::Cross,
                size: 5,
                rgb: (214, 39, 40),
                label: format!("lowest {} at each speed", plan.objective.name()),
            });
        }
    }
    if let Some(f) = baseline_value(plan, v, 0).filter(|_| v.var.suspension().is_none()) {
        let f = crate::util::round_sig(f, 4);
        p = p.mark(Mark::VLine { x: f, label: format!("body as built, f_b = {f} Hz"), rgb: (0, 0, 0), dashed: true });
    }
    let service = train.service_speed_kmh();
    let (lo, hi) = heat.y.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &y| (a.min(y), b.max(y)));
    if service >= lo && service <= hi {
        p = p.mark(Mark::HLine { y: service, label: format!("service speed {service} km/h"), colour: 7, dashed: true });
    }
    let title = format!(
        "{} over {} × speed: {} [{}], track {} (λ {}–{} m)",
        objective_axis(plan),
        v.name(),
        train.name,
        train.key,
        plan.tracks[0].0,
        plan.band.min_m,
        plan.band.max_m
    );
    let mut fig = Figure::grid(title, vec![p], 1);
    fig.size = (1100, 700);
    render_figure(&fig)
}

/// File name of the (variable × speed) heat map: `heatmap-<train>-<track>-<var>-speed.svg`.
pub fn speed_heatmap_name(plan: &Plan) -> String {
    let clean = crate::util::file_safe;
    format!(
        "heatmap-{}-{}-{}-speed.svg",
        clean(&plan.trains[0].key),
        clean(&plan.tracks[0].0),
        plan.vars[plan.speed_axis().unwrap_or(0)].name()
    )
}

/// File name of a scenario's heat map.
pub fn heatmap_name(plan: &Plan, s: usize) -> String {
    let clean = crate::util::file_safe;
    format!(
        "heatmap-{}-{}kmh-{}.svg",
        clean(&plan.train_of(s).key),
        plan.scenarios[s].speed_kmh,
        clean(plan.track_of(s))
    )
}

/// Where a sweep's time went besides the workers' own work, for [`writer_note`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WriterTime {
    /// The run, from its first batch to the last written [s].
    pub elapsed: f64,
    /// The workers idle, waiting for the writer thread to free a set of batch buffers [s].
    pub waited: f64,
    /// The writer thread in the sink (writing the files, syncing them, post-processing) [s].
    pub writing: f64,
    /// Of `writing`, the writer thread's CPU time [s], where the platform tells it.
    pub cpu: Option<f64>,
}

/// Shortest wait worth a note [s] (a short run is not worth tuning).
pub const WRITER_NOTE_MIN_S: f64 = 1.0;
/// Smallest share of the run the workers must have waited for a note.
pub const WRITER_NOTE_MIN_SHARE: f64 = 0.1;

/// A note when the writer thread held the workers up (they waited at least
/// [`WRITER_NOTE_MIN_S`] and [`WRITER_NOTE_MIN_SHARE`] of the run): where its time went over
/// the `batches` it wrote (on the CPU and waiting for the disk, where the platform tells the CPU
/// time) and the three remedies: larger batches (fewer writes and syncs), a faster
/// local disk, several shards with fewer workers each (one writer per process).
pub fn writer_note(t: &WriterTime, batches: u64, batch_rows: u64) -> Option<String> {
    if t.waited < WRITER_NOTE_MIN_S || t.waited < WRITER_NOTE_MIN_SHARE * t.elapsed {
        return None;
    }
    let split = t
        .cpu
        .map(|cpu| format!(" ({cpu:.1} s on the CPU, {:.1} s waiting for the disk)", (t.writing - cpu).max(0.0)))
        .unwrap_or_default();
    Some(format!(
        "note: the workers waited {:.1} s ({:.0} % of the run) for the writer thread, which spent {:.1} s writing \
         {batches} batches of up to {batch_rows} cases and post-processing{split}. A larger --batch-rows \
         makes fewer, larger writes and syncs; a faster local disk shortens the waits; on a machine with many cores, \
         several shards (--shard I/N, as configs/sweeps/xargs-shards.sh runs them) with fewer --jobs each share \
         the writing (one writer per process)",
        t.waited,
        100.0 * t.waited / t.elapsed,
        t.writing
    ))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sweep::post::PostProcessor;

    /// A 3 × 3 grid plan over c1z and c2z on Thalys.
    fn plan() -> Plan {
        let text = "name = \"t\"\ntrains = [\"thalys\"]\nmethod = \"grid\"\npoints = 3\n\
                    [vars.c1z]\nmin = 20e3\nmax = 80e3\nscale = \"log\"\n\
                    [vars.c2z]\nmin = 20e3\nmax = 80e3\nscale = \"log\"\n\
                    [scenario]\nspeeds_kmh = [300]\ntracks = [\"german-low\"]\npoints = [\"centre\"]\n";
        Plan::from_toml_str(text, "t.toml").unwrap()
    }

    #[test]
    fn heat_maps_and_pareto_plots_are_svg_with_their_marks() {
        let plan = plan();
        let mut pp = PostProcessor::new(&plan, plan.layout());
        // A bowl with its minimum at the grid's centre (case 4); strokes rising with the id.
        for id in 0..9u64 {
            let (i, j) = ((id / 3) as f64 - 1.0, (id % 3) as f64 - 1.0);
            let o = crate::sweep::post::Outcome {
                case_id: id,
                ok: true,
                objective: [2.0 + i * i + j * j, f64::NAN, f64::NAN, f64::NAN],
                stroke: 1e-3 * (1.0 + id as f64),
                sensitivity: [f64::NAN; 5],
            };
            assert!(pp.add(&o).is_none());
        }
        let sum = pp.finish().expect("one scenario");
        let heat = sum.heat.clone().expect("a two-variable grid");
        let svg = heatmap_svg(&plan, &sum, &heat).unwrap();
        svg::is_well_formed(&svg).unwrap();
        for want in
            ["baseline", "best design (lowest wz)", "Sperling W_z at centre [-]", "Thalys", "300 km/h", "german-low"]
        {
            assert!(svg.contains(want), "{want}");
        }
        let svg = pareto_svg(&plan, &[sum], &[Some((2.5, 2e-3))]).unwrap();
        svg::is_well_formed(&svg).unwrap();
        assert!(
            svg.contains("chosen design") && svg.contains("baseline") && svg.contains("thalys 300 km/h german-low")
        );
    }

    #[test]
    fn a_baseline_outside_the_grid_is_named_not_drawn_on_the_edge() {
        // Thalys's c2z (40 kN s/m) lies below a 50-80 kN s/m grid: the ring was drawn on the
        // map's edge as if it were a grid point.
        let text = "name = \"t\"\ntrains = [\"thalys\"]\nmethod = \"grid\"\npoints = 3\n\
                    [vars.c1z]\nmin = 20e3\nmax = 80e3\n[vars.c2z]\nmin = 50e3\nmax = 80e3\n";
        let plan = Plan::from_toml_str(text, "t.toml").unwrap();
        let mut pp = PostProcessor::new(&plan, plan.layout());
        for id in 0..9u64 {
            let objective = [2.0 + id as f64, f64::NAN, f64::NAN, f64::NAN];
            let o = crate::sweep::post::Outcome {
                case_id: id,
                ok: true,
                objective,
                stroke: 1e-3,
                sensitivity: [f64::NAN; 5],
            };
            pp.add(&o);
        }
        let sum = pp.finish().unwrap();
        let svg = heatmap_svg(&plan, &sum, sum.heat.as_ref().unwrap()).unwrap();
        svg::is_well_formed(&svg).unwrap();
        assert!(svg.contains("baseline outside the grid (c2z = 40000 N s/m)"), "{svg}");
        let legend = |svg: &str| svg.lines().any(|l| l.trim() == "baseline");
        assert!(!legend(&svg));
        // Inside the grid, the ring and its legend entry.
        let svg = heatmap_svg(&self::plan(), &sum, sum.heat.as_ref().unwrap()).unwrap();
        assert!(legend(&svg) && !svg.contains("outside the grid"));
    }

    #[test]
    fn the_writer_note_says_where_the_writers_time_went_and_stays_quiet_when_it_kept_up() {
        let t = |elapsed, waited, writing, cpu| WriterTime { elapsed, waited, writing, cpu };
        // Kept up, a short wait or a small share of a long run: no note.
        assert_eq!(writer_note(&t(100.0, 0.0, 10.0, None), 10, 10_000), None);
        assert_eq!(writer_note(&t(5.0, 0.9, 4.0, None), 10, 10_000), None);
        assert_eq!(writer_note(&t(100.0, 9.0, 60.0, Some(1.0)), 10, 10_000), None);
        // At the thresholds (1 s and 10 % of the run): a note.
        assert!(writer_note(&t(10.0, 1.0, 9.0, None), 10, 10_000).is_some());
        // The CPU time and the rest, waiting for the disk.
        let n = writer_note(&t(20.0, 12.0, 19.0, Some(3.0)), 2000, 50).unwrap();
        assert!(n.contains("12.0 s (60 % of the run)") && n.contains("spent 19.0 s writing 2000 batches"), "{n}");
        assert!(n.contains("up to 50 cases") && n.contains("(3.0 s on the CPU, 16.0 s waiting for the disk)"), "{n}");
        for remedy in ["--batch-rows", "faster local disk", "--shard I/N", "fewer --jobs"] {
            assert!(n.contains(remedy), "{remedy}: {n}");
        }
        // Without the CPU time: the writer's time alone.
        let n = writer_note(&t(20.0, 12.0, 19.0, None), 2000, 50).unwrap();
        assert!(n.contains("19.0 s writing 2000 batches of up to 50 cases and post-processing. A larger"), "{n}");
    }
}
