//! The optimal-damping table of `rideopt table`: one row per train, speed and track, its CSV,
//! Markdown and JSON forms, the notes that say how it was made, and one SVG per train of the
//! optimal values against speed. Everything is built from the library's [`TableSpec`] and
//! [`TableResult`]; nothing here touches a file.

use crate::error::{Error, Result};
use crate::optimize::{TableResult, TableSpec, Var};
use crate::report::svg::{render_figure, Figure, Marker, Panel, Style};
use crate::sweep::layout::with_unit;
use crate::util::tool_version;
use std::io::{self, Write};

/// Everything `rideopt table` writes, as values.
#[derive(Debug, Clone)]
pub struct TableReport {
    /// The objective's label (e.g. `wz`).
    pub label: String,
    /// The objective's table.csv columns without the `_baseline`/`_optimal` part: the index's
    /// cases.csv name, the point and the unit suffix (`wz`, `centre`, ``; `aw_wk`, `max`,
    /// `_m_s2`).
    pub csv_objective: (String, String, String),
    /// The table's title.
    pub title: String,
    /// What the figures' titles add: objective, point and wavelength band.
    pub subtitle: String,
    /// One row per case, in the table's case order.
    pub rows: Vec<TableRow>,
    /// How the table was made (printed under it in table.md).
    pub notes: Vec<String>,
    /// table.json.
    pub json: serde_json::Value,
}

impl TableReport {
    /// The report of `table`, computed from `spec`; `bounds` are the `--bounds` factors when
    /// given (else the configs' `[bounds]` or 0.5x-2x were used).
    pub fn new(spec: &TableSpec, table: &TableResult, vars: &[Var], bounds: Option<(f64, f64)>) -> TableReport {
        let (trains, tracks, constraints, options) = (&spec.trains, &spec.tracks, &spec.constraints, spec.options);
        let (objective, point, band) = (spec.objective, spec.point, spec.band);
        let mut rows = Vec::new();
        let mut details = Vec::new();
        for entry in &table.entries {
            let (c, r) = (&entry.case, &entry.result);
            let t = &trains[c.train].0;
            let mut row = TableRow::new(&t.key, c.speed_kmh, &tracks[c.track].0, r, vars);
            let space = &trains[c.train].1;
            row.bounds = vars
                .iter()
                .map(|v| {
                    space.vars.iter().position(|w| w == v).map_or((f64::NAN, f64::NAN), |i| (space.lo[i], space.hi[i]))
                })
                .collect();
            rows.push(row);
            details.push(serde_json::json!({
                "train": t.key, "speed_kmh": c.speed_kmh, "track": tracks[c.track].0, "result": r,
            }));
        }
        let label = objective.label();
        let names = vars.iter().map(|v| v.name()).collect::<Vec<_>>();
        let constraint_names = constraints.iter().map(|c| c.name()).collect::<Vec<_>>();
        let mut notes = vec![format!(
            "Objective {label} at {}; design variables {} in log space, box {}; {} starts (seed {}), Nelder-Mead with SPEC 6 termination; {}; {} tool.",
            point.name(),
            names.join(", "),
            match bounds { Some((lo, hi)) => format!("{lo}x-{hi}x the baseline"), None => "the config's [bounds] or 0.5x-2x the baseline".into() },
            options.starts,
            options.seed,
            if constraints.is_empty() { "unconstrained".to_string() } else { format!("constraints {}", constraint_names.join(", ")) },
            tool_version()
        )];
        notes.push(format!(
            "Wavelengths {}-{} m; improvement = 100 (baseline - optimum) / baseline, positive = better.",
            band.min_m, band.max_m
        ));
        notes.push(body_note(trains.iter().map(|(t, _)| t)));
        notes.push(elements_note(trains.iter().map(|(t, _)| t)));
        notes.extend(same_optima_note(&rows));
        notes.push(crate::report::analysis::LIMITATIONS.to_string());
        let title = format!("Optimal {} by train, speed and track ({label})", names.join(" and "));
        let json = serde_json::json!({
            "tool": tool_version(),
            "settings": {
                "trains": trains.iter().map(|(t, _)| &t.key).collect::<Vec<_>>(), "vars": vars, "speeds_kmh": spec.speeds_kmh,
                "tracks": tracks.iter().map(|t| &t.0).collect::<Vec<_>>(), "wavelength_m": [band.min_m, band.max_m],
                "objective": label, "point": point.name(), "bounds": bounds.map(|(lo, hi)| [lo, hi]), "constraints": constraint_names,
                "options": options,
                "elements": trains.iter().map(|(t, _)| (t.key.clone(), crate::report::analysis::elements_json(&t.vehicle))).collect::<serde_json::Map<_, _>>(),
                // Each train's body as run: null for a rigid one.
                "body_flex": trains.iter().map(|(t, _)| (t.key.clone(), t.vehicle.flex.map_or(serde_json::Value::Null, |f| serde_json::json!({
                    "length_m": f.length_m, "bending_hz": f.bending_hz, "damping_ratio": f.damping_ratio, "ei_nm2": f.ei(t.vehicle.m_c),
                })))).collect::<serde_json::Map<_, _>>(),
            },
            "rows": rows,
            "results": details,
        });
        let index = crate::sweep::Index::of_objective(objective);
        let csv_objective = (
            index.map_or_else(|| label.replace('-', "_"), |i| i.name().to_string()),
            point.name().to_string(),
            index.map_or(String::new(), |i| with_unit("", i.unit())),
        );
        let subtitle = format!("{label} at {}, λ {}–{} m", point.name(), band.min_m, band.max_m);
        TableReport { label, csv_objective, title, subtitle, rows, notes, json }
    }
}

/// The car body of the table's trains (SPEC §9): "Car body: rigid body" when every train is
/// rigid, else one entry per train (its key and [`crate::report::analysis::vehicle_body_text`]
/// at its baseline suspension).
fn body_note<'a>(trains: impl Iterator<Item = &'a crate::config::Train>) -> String {
    let trains: Vec<_> = trains.collect();
    if trains.iter().all(|t| t.vehicle.flex.is_none()) {
        return "Car body: rigid body.".into();
    }
    let each = trains
        .iter()
        .map(|t| format!("{} {}", t.key, crate::report::analysis::vehicle_body_text(&t.vehicle)))
        .collect::<Vec<_>>();
    format!("Car body (coupled bending at the baseline suspension): {}.", each.join("; "))
}

/// Tracks whose rows give the same optima (within 1e-5, about ten times what SPEC §6's simplex
/// tolerance leaves) and improvements (within 1e-6 percentage points) at every train and speed:
/// said in a note, so that half a table of repeated rows does not read as a mistake. A
/// spectrum that is a constant multiple of another (german-low and german-high, SPEC §2.2)
/// scales every response alike in the linear model: the indices move (W_z by the factor^0.15),
/// the optimum and the improvement do not.
fn same_optima_note(rows: &[TableRow]) -> Option<String> {
    let mut tracks: Vec<&str> = Vec::new();
    for r in rows {
        if !tracks.contains(&r.track.as_str()) {
            tracks.push(&r.track);
        }
    }
    let close = |a: f64, b: f64| (a - b).abs() <= 1e-5 * a.abs().max(b.abs()).max(1e-300);
    let same = |a: &str, b: &str| {
        rows.iter().filter(|r| r.track == a).all(|ra| {
            rows.iter().any(|rb| {
                rb.track == b
                    && rb.train == ra.train
                    && rb.speed_kmh.to_bits() == ra.speed_kmh.to_bits()
                    && ra.optimal_values.iter().zip(&rb.optimal_values).all(|(x, y)| close(*x, *y))
                    && (ra.improvement_pct - rb.improvement_pct).abs() <= 1e-6
            })
        })
    };
    let pairs: Vec<String> = tracks
        .iter()
        .enumerate()
        .flat_map(|(i, a)| {
            tracks[i + 1..].iter().filter(|b| same(a, b) && same(b, a)).map(move |b| format!("{a} and {b}"))
        })
        .collect();
    (!pairs.is_empty()).then(|| {
        format!(
            "Tracks {} give the same optima and improvements at every train and speed, as spectra that are constant \
multiples of each other do (german-low and german-high, SPEC 2.2): a constant factor scales every response alike in \
this linear model, so the indices differ but the optimum does not.",
            pairs.join("; ")
        )
    })
}

/// SPEC §10's suspension elements of the table's trains: "Suspension elements: ideal dampers."
/// when no train has any, else one entry per train.
fn elements_note<'a>(trains: impl Iterator<Item = &'a crate::config::Train>) -> String {
    let trains: Vec<_> = trains.collect();
    if trains.iter().all(|t| t.vehicle.elements.is_ideal()) {
        return "Suspension elements: ideal dampers (no end stiffness, no air-spring reservoir).".into();
    }
    let each = trains.iter().map(|t| format!("{} {}", t.key, t.vehicle.elements.describe())).collect::<Vec<_>>();
    format!("Suspension elements: {}.", each.join("; "))
}

/// One row of the optimal-damping table (`rideopt table`): one train, speed and track.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct TableRow {
    /// Train key.
    pub train: String,
    /// Speed [km/h].
    pub speed_kmh: f64,
    /// Track name.
    pub track: String,
    /// Variable names, in the order of `baseline_values` / `optimal_values`.
    pub vars: Vec<&'static str>,
    /// Baseline values of the variables [SI].
    pub baseline_values: Vec<f64>,
    /// Optimal values [SI].
    pub optimal_values: Vec<f64>,
    /// Objective at the baseline.
    pub baseline_objective: f64,
    /// Objective at the optimum.
    pub optimal_objective: f64,
    /// 100 · (baseline − optimum) / baseline [%].
    pub improvement_pct: f64,
    /// Bounds the optimum sits on ("c2z:upper").
    pub active_bounds: Vec<String>,
    /// Active constraints (constrained tables).
    pub active_constraints: Vec<String>,
    /// False when no design met every constraint (constrained tables; true otherwise).
    pub feasible: bool,
    /// The box of each variable [SI], `[lo, hi]` in the order of `vars` (table.json's `box`;
    /// empty when not known).
    #[serde(rename = "box", skip_serializing_if = "Vec::is_empty")]
    pub bounds: Vec<(f64, f64)>,
}

impl TableRow {
    /// The row of one optimisation result.
    pub fn new(
        train: &str,
        speed_kmh: f64,
        track: &str,
        r: &crate::optimize::OptimizeResult,
        vars: &[crate::optimize::Var],
    ) -> TableRow {
        let (active_constraints, feasible) = match &r.constrained {
            Some(c) => (c.constraints.iter().filter(|x| x.active).map(|x| x.name.clone()).collect(), c.feasible),
            None => (Vec::new(), true),
        };
        TableRow {
            train: train.to_string(),
            speed_kmh,
            track: track.to_string(),
            vars: vars.iter().map(|v| v.name()).collect(),
            baseline_values: vars.iter().map(|v| v.of_design(&r.baseline)).collect(),
            optimal_values: vars.iter().map(|v| v.of_design(&r.optimum)).collect(),
            baseline_objective: r.baseline_objective,
            optimal_objective: r.optimum_objective,
            improvement_pct: r.improvement_pct,
            active_bounds: r.active_bounds.clone(),
            active_constraints,
            feasible,
            bounds: Vec::new(),
        }
    }

    /// The active bounds and constraints separated by spaces, "none" when there are none (as
    /// table.md says).
    fn active(&self) -> String {
        let mut a = self.active_bounds.clone();
        a.extend(self.active_constraints.iter().cloned());
        if !self.feasible {
            a.push("infeasible (least-violating design)".into());
        }
        if a.is_empty() {
            return "none".into();
        }
        a.join(" ")
    }
}

/// Writes table.csv (SI, shortest round-trip floats; names by the README's scheme:
/// `c2z_baseline_n_s_per_m`, `wz_optimal_centre`, …; `active` lists active bounds and
/// constraints separated by spaces, or "none").
pub fn write_table_csv(mut w: impl Write, report: &TableReport) -> io::Result<()> {
    let rows = &report.rows;
    let Some(first) = rows.first() else {
        return writeln!(w, "train,speed_kmh,track");
    };
    let mut head = vec!["train".to_string(), "speed_kmh".into(), "track".into()];
    for v in &first.vars {
        let unit = Var::parse(v).map(|v| v.unit()).unwrap_or("");
        head.push(with_unit(&format!("{v}_baseline"), unit));
        head.push(with_unit(&format!("{v}_optimal"), unit));
    }
    let (index, point, unit) = &report.csv_objective;
    head.extend([
        format!("{index}_baseline_{point}{unit}"),
        format!("{index}_optimal_{point}{unit}"),
        "improvement_pct".into(),
        "active".into(),
        "feasible".into(),
    ]);
    writeln!(w, "{}", head.join(","))?;
    for r in rows {
        let mut f = vec![r.train.clone(), r.speed_kmh.to_string(), r.track.clone()];
        for (b, o) in r.baseline_values.iter().zip(&r.optimal_values) {
            f.push(b.to_string());
            f.push(o.to_string());
        }
        f.extend([
            r.baseline_objective.to_string(),
            r.optimal_objective.to_string(),
            r.improvement_pct.to_string(),
            r.active(),
            r.feasible.to_string(),
        ]);
        writeln!(w, "{}", f.join(","))?;
    }
    Ok(())
}

/// Four significant digits, plain.
fn sig4(x: f64) -> String {
    if !x.is_finite() || x == 0.0 {
        return format!("{x}");
    }
    let d = (3 - x.abs().log10().floor() as i32).max(0) as usize;
    format!("{x:.d$}")
}

/// table.md: one Markdown table per train, optimal values in kN s/m (damping) or kN/m
/// (stiffness).
pub fn table_md(title: &str, objective: &str, rows: &[TableRow], notes: &[String]) -> String {
    let mut s = format!("# {title}\n\n");
    let mut trains: Vec<&str> = Vec::new();
    for r in rows {
        if !trains.contains(&r.train.as_str()) {
            trains.push(&r.train);
        }
    }
    for t in trains {
        let rs: Vec<&TableRow> = rows.iter().filter(|r| r.train == t).collect();
        let unit = |v: &str| if v.starts_with('c') { "kN s/m" } else { "kN/m" };
        s.push_str(&format!("## {t}\n\n| speed [km/h] | track |"));
        for v in &rs[0].vars {
            s.push_str(&format!(" {v} optimal [{}] (baseline) |", unit(v)));
        }
        s.push_str(&format!(
            " {objective} baseline | {objective} optimal | improvement [%] | active bounds / constraints |\n|---:|---|"
        ));
        for _ in &rs[0].vars {
            s.push_str("---:|");
        }
        s.push_str("---:|---:|---:|---|\n");
        for r in rs {
            s.push_str(&format!("| {} | {} |", r.speed_kmh, r.track));
            for (b, o) in r.baseline_values.iter().zip(&r.optimal_values) {
                s.push_str(&format!(" {} ({}) |", sig4(o / 1e3), sig4(b / 1e3)));
            }
            s.push_str(&format!(
                " {} | {} | {:.2} | {} |\n",
                sig4(r.baseline_objective),
                sig4(r.optimal_objective),
                r.improvement_pct,
                r.active()
            ));
        }
        s.push('\n');
    }
    for n in notes {
        s.push_str(&format!("{n}\n\n"));
    }
    s
}

/// `table-<train>.svg`: the optimal value of each variable against speed, one panel per
/// variable [kN s/m or kN/m]: one line with markers per track (shapes and sizes differ, so
/// identical optima stay visible), the baseline dotted and the box's bounds dashed.
pub fn table_svg(train: &crate::config::Train, report: &TableReport) -> Result<String> {
    let rs: Vec<&TableRow> = report.rows.iter().filter(|r| r.train == train.key).collect();
    let Some(first) = rs.first() else {
        return Err(Error::invalid("train", &train.key, "a train of the table"));
    };
    let mut tracks: Vec<&str> = Vec::new();
    for r in &rs {
        if !tracks.contains(&r.track.as_str()) {
            tracks.push(&r.track);
        }
    }
    const MARKERS: [Marker; 4] = [Marker::Circle, Marker::Triangle, Marker::Square, Marker::Cross];
    let mut speeds: Vec<f64> = rs.iter().map(|r| r.speed_kmh).collect();
    speeds.sort_by(f64::total_cmp);
    speeds.dedup();
    let mut panels = Vec::new();
    for (k, v) in first.vars.iter().enumerate() {
        let unit = if v.starts_with('c') { "kN s/m" } else { "kN/m" };
        let mut p = Panel::new(v.to_string(), "speed [km/h]", format!("{v} [{unit}]"));
        for (n, t) in tracks.iter().enumerate() {
            let mut pts: Vec<(f64, f64)> =
                rs.iter().filter(|r| r.track == *t).map(|r| (r.speed_kmh, r.optimal_values[k] / 1e3)).collect();
            pts.sort_by(|a, b| a.0.total_cmp(&b.0));
            let (x, y): (Vec<f64>, Vec<f64>) = pts.into_iter().unzip();
            p = p.add(format!("optimal, {t}"), x, y, Style::LineMarkers(MARKERS[n % MARKERS.len()]), n);
            if let Some(s) = p.series.last_mut() {
                s.marker_size = 7u32.saturating_sub(2 * n as u32).max(3);
            }
        }
        // The baseline and the box at each speed (rows of one speed share them).
        let at_speed = |f: &dyn Fn(&TableRow) -> f64| -> Vec<f64> {
            speeds
                .iter()
                .map(|s| rs.iter().find(|r| r.speed_kmh.to_bits() == s.to_bits()).map_or(f64::NAN, |r| f(r) / 1e3))
                .collect()
        };
        let baseline = at_speed(&|r: &TableRow| r.baseline_values[k]);
        let lo = at_speed(&|r: &TableRow| r.bounds.get(k).map_or(f64::NAN, |b| b.0));
        let hi = at_speed(&|r: &TableRow| r.bounds.get(k).map_or(f64::NAN, |b| b.1));
        p = p.add("baseline", speeds.clone(), baseline, Style::Dotted, 7);
        p = p.add("bounds of the box", speeds.clone(), lo, Style::Dashed, 7);
        p = p.add("bounds of the box", speeds.clone(), hi, Style::Dashed, 7);
        panels.push(p);
    }
    // A flexible body says so (a rigid title stays as it was): a copied figure must not pass
    // for a rigid-body result.
    let body = train.vehicle.flex.map_or(String::new(), |f| {
        format!(
            "; flexible body, f_b {} Hz, ζ_b {}",
            crate::limits::num(f.bending_hz),
            crate::limits::num(f.damping_ratio)
        )
    });
    let title = format!(
        "{} [{}]: optimal values against speed ({}; tracks {}{body})",
        train.name,
        train.key,
        report.subtitle,
        tracks.join(", ")
    );
    render_figure(&Figure::grid(title, panels, 2))
}
