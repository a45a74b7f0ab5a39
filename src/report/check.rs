//! The text of `rideopt check FILE...` and `rideopt sweep --dry-run`: what each input holds
//! and its plausibility warnings ([`crate::check`]), one indented block per file.

use crate::check::{Estimate, PlanCheck, TrackCheck, VehicleCheck};
use std::fmt::Write as _;

fn warnings(s: &mut String, w: &[String]) {
    for w in w {
        let _ = writeln!(s, "  warning: {w}");
    }
}

/// The first line of a file's block: `NAME: KIND, ok` or `…, N warning(s)`.
pub fn file_line(name: &str, kind: &str, warnings: usize) -> String {
    match warnings {
        0 => format!("{name}: {kind}, ok"),
        1 => format!("{name}: {kind}, 1 warning"),
        n => format!("{name}: {kind}, {n} warnings"),
    }
}

/// One vehicle's facts and warnings (`who`: the train's name and key).
pub fn vehicle_text(who: &str, c: &VehicleCheck) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "  {who}: body bounce {:.3} Hz, bogie modes {:.2}-{:.2} Hz; at {}: W_z centre {:.3}, 3 sigma wheel load / Q0 up to {:.3}",
        c.body_bounce_hz, c.bogie_hz.0, c.bogie_hz.1, c.scenario, c.wz_centre, c.wheel_load_ratio
    );
    warnings(&mut s, &c.warnings);
    s
}

/// `n thing` or `n things`.
pub fn count(n: u64, thing: &str) -> String {
    if n == 1 {
        format!("1 {thing}")
    } else {
        format!("{n} {thing}s")
    }
}

/// A size in B, kB, MB or GB (powers of 1000).
fn bytes(b: f64) -> String {
    let (v, u) = [(1e9, "GB"), (1e6, "MB"), (1e3, "kB")].into_iter().find(|(f, _)| b >= *f).unwrap_or((1.0, "B"));
    format!("{:.1} {u}", b / v)
}

/// A duration in s, min or h.
fn duration(s: f64) -> String {
    if s < 120.0 {
        format!("{s:.2} s")
    } else if s < 7200.0 {
        format!("{:.1} min", s / 60.0)
    } else {
        format!("{:.1} h", s / 3600.0)
    }
}

/// A plan's size, the estimate of its cost (when measured) and its warnings, then each train.
pub fn plan_text(c: &PlanCheck, estimate: Option<&Estimate>) -> String {
    let mut s = String::new();
    // The rows as the estimated run writes them (its format and --columns), else cases.csv.
    let (file, columns) = match estimate {
        Some(Estimate { parts: Some(_), columns, .. }) => ("the Parquet dataset cases/", *columns),
        Some(e) => ("cases.csv", e.columns),
        None => ("cases.csv", c.columns),
    };
    let _ = writeln!(
        s,
        "  {}: {} sampling; {} x {} x {} = {} x {} = {}; {file} has {columns} columns",
        c.name,
        c.method,
        count(c.trains as u64, "train"),
        count(c.speeds as u64, "speed"),
        count(c.tracks as u64, "track"),
        count(c.scenarios as u64, "scenario"),
        count(c.designs, "design"),
        count(c.cases, "case"),
    );
    if let Some(n) = &c.nodes {
        let nodes = if n.min == n.max { n.min.to_string() } else { format!("{}-{}", n.min, n.max) };
        let over = match (c.scenarios, n.counted) {
            (1, _) => String::new(),
            (all, k) if k == all => format!(" over its {all} scenarios"),
            (all, k) => format!(" over the first {k} of its {all} scenarios"),
        };
        let _ = writeln!(
            s,
            "  frequency grid: {nodes} nodes per case{over} (SPEC §4: refined for the designs the plan can produce)"
        );
    }
    if let Some(e) = estimate {
        // A shard's estimate says whose cases it is for.
        let of = if e.cases == c.cases { String::new() } else { format!(" for {}", count(e.cases, "case")) };
        let _ = writeln!(
            s,
            "  estimate{of}: {} on {}, {} (from up to the first 1000 cases, evaluated now)",
            duration(e.seconds),
            count(e.threads as u64, "thread"),
            match e.parts {
                None => format!("cases.csv {}", bytes(e.bytes)),
                Some(n) => format!("cases/ {} in {}", bytes(e.bytes), count(n, "Parquet part")),
            }
        );
    }
    warnings(&mut s, &c.warnings);
    for (key, v) in &c.vehicles {
        s += &vehicle_text(&format!("train {key}"), v);
    }
    s
}

/// A spectrum's or a profile's facts and warnings.
pub fn track_text(c: &TrackCheck) -> String {
    let mut s = String::new();
    for f in &c.facts {
        let _ = writeln!(s, "  {f}");
    }
    warnings(&mut s, &c.warnings);
    s
}

/// Warnings of a plan check, its trains' and its notes' (`warning: …`) included.
pub fn plan_warning_count(c: &PlanCheck) -> usize {
    c.warnings.len() + c.vehicles.iter().map(|(_, v)| v.warnings.len()).sum::<usize>() + c.note_warnings
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sizes_and_durations_pick_a_readable_unit() {
        assert_eq!(bytes(512.0), "512.0 B");
        assert_eq!(bytes(1.25e6), "1.2 MB");
        assert_eq!(duration(0.5), "0.50 s");
        assert_eq!(duration(600.0), "10.0 min");
        assert_eq!(duration(36_000.0), "10.0 h");
    }
}
