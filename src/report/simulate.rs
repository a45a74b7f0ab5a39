//! The report of one time-domain run (`rideopt simulate`): what was run, `indices.json` as a JSON
//! value, the notes, the printed summary and the SVG plots. Nothing here touches a file.

use crate::comfort::iso::nmv_label;
use crate::comfort::sperling::sperling_scale_label;
use crate::comfort::time_domain::{StepMetrics, TimeIndices};
use crate::config::Train;
use crate::error::Result;
use crate::excitation::inputs::{SeedSignal, SEED_AMPLITUDE_M};
use crate::excitation::spectrum::WavelengthBand;
use crate::report::svg::{render, render_figure, Chart, Figure, Panel, Style};
use crate::response::history::History;
use serde_json::{json, Value};
use std::fmt::Write as _;

/// What was run, for `indices.json` and the printout.
#[derive(Debug, Clone, PartialEq)]
pub struct RunInfo {
    /// The input in words.
    pub input: String,
    /// `zero-order` or `first-order` hold of the input.
    pub hold: &'static str,
    /// `rest` or `static equilibrium`.
    pub start: &'static str,
    /// Speed [m/s] (track and profile runs).
    pub speed: Option<f64>,
    /// Track spectrum name or profile file (track and profile runs).
    pub track: Option<String>,
    /// Wavelength band (track and profile runs).
    pub band: Option<WavelengthBand>,
    /// Run-in discarded before the evaluation window [s].
    pub run_in_s: f64,
    /// Evaluated duration [s].
    pub duration: f64,
}

impl RunInfo {
    /// A seed-paper input (SPEC §2.3) from rest, `duration` [s].
    pub fn seed(signal: SeedSignal, duration: f64) -> RunInfo {
        RunInfo {
            input: format!(
                "{} (seed paper, SPEC §2.3): {} m on wheelsets 1 and 2, no delay{}",
                signal.name(),
                SEED_AMPLITUDE_M,
                if let SeedSignal::Random { seed } = signal { format!(", seed {seed}") } else { String::new() }
            ),
            hold: if signal == SeedSignal::Sine { "first-order" } else { "zero-order" },
            start: "rest",
            speed: None,
            track: None,
            band: None,
            run_in_s: 0.0,
            duration,
        }
    }

    /// A synthetic track profile of spectrum `track` (`bins` harmonics, `seed`) at `speed` [m/s].
    pub fn track(
        track: String,
        band: WavelengthBand,
        bins: usize,
        seed: u64,
        speed: f64,
        run_in_s: f64,
        duration: f64,
    ) -> RunInfo {
        RunInfo {
            input: format!(
                "synthetic {track} profile, λ {}–{} m, {bins} bins, seed {seed}, all four wheelsets with the wheelbase delays",
                band.min_m, band.max_m,
            ),
            hold: "first-order",
            start: "static equilibrium",
            speed: Some(speed),
            track: Some(track),
            band: Some(band),
            run_in_s,
            duration,
        }
    }

    /// A measured profile read from `source` (a file name) at `speed` [m/s].
    pub fn profile(source: String, band: WavelengthBand, speed: f64, run_in_s: f64, duration: f64) -> RunInfo {
        RunInfo {
            input: format!(
                "measured profile {source} (linear between points), all four wheelsets with the wheelbase delays"
            ),
            hold: "first-order",
            start: "static equilibrium",
            speed: Some(speed),
            track: Some(source),
            band: Some(band),
            run_in_s,
            duration,
        }
    }
}

/// `indices.json` of a run.
pub fn indices_json(train: &Train, h: &History, info: &RunInfo, ix: &TimeIndices, step: Option<&StepMetrics>) -> Value {
    json!({
        "tool": "rideopt",
        "version": env!("CARGO_PKG_VERSION"),
        "domain": "time",
        "train": { "key": train.key, "name": train.name, "vehicle": train.vehicle },
        "elements": crate::report::analysis::elements_json(&train.vehicle),
        "input": info.input,
        "hold": info.hold,
        "start": info.start,
        "speed_m_s": info.speed,
        "speed_kmh": info.speed.map(|s| s * 3.6),
        "track": info.track,
        "wavelength_m": info.band.map(|b| [b.min_m, b.max_m]),
        "dt_s": h.dt,
        "duration_s": info.duration,
        "run_in_s": info.run_in_s,
        "samples": h.len() - h.eval_start,
        "indices": ix,
        "step": step,
        "notes": notes(ix, info.duration),
    })
}

/// The warning for an evaluation window of `window_s` [s] shorter than
/// [`crate::limits::MIN_WINDOW_S`] (`None` otherwise).
pub fn short_window(window_s: f64) -> Option<String> {
    (window_s < crate::limits::MIN_WINDOW_S).then(|| {
        format!(
            "the evaluation window of {} s is shorter than {} s (one period of 0.5 Hz, the lowest frequency the \
             comfort weightings count): its comfort indices do not stand for the ride",
            crate::limits::num(window_s),
            crate::limits::MIN_WINDOW_S
        )
    })
}

/// The notes of `indices.json`: what the indices mean and what the run is too short for.
pub fn notes(ix: &TimeIndices, window_s: f64) -> Vec<String> {
    let mut n = vec![
        "wz = 4.42 · rms(B_v-filtered a)^0.3 (SPEC §3.1); wz_seed uses the unweighted rms (the paper's eq. (1), exponent 0.3)".to_string(),
        "wz-lines depends on the 5 s window for broadband signals and differs from Sperling's law for a pure tone (leakage)".to_string(),
        "nmv-z is only the vertical part of EN 12299's N_MV".to_string(),
        "wheel loads are the primary suspension forces (suspension part of the dynamic wheel load; no wheelset inertia in the time domain)".to_string(),
        "rms of accelerations = sqrt(mean(a^2)); sigma of strokes and wheel loads = sample standard deviation".to_string(),
    ];
    if ix.points[0].nmv_z.is_some_and(|x| x.shorter_than_5_min) {
        n.push("the run is shorter than the 5 minutes EN 12299 needs for N_MV".to_string());
    }
    if ix.points[0].wz_lines.is_none() {
        n.push("wz-lines and nmv-z need at least one 5 s window".to_string());
    }
    n.extend(short_window(window_s));
    n
}

/// The printed summary of a run: indices per body point, peaks, strokes, wheel loads, step
/// metrics.
pub fn summary(train: &Train, info: &RunInfo, ix: &TimeIndices, step: Option<&StepMetrics>) -> String {
    let mut s = String::new();
    let _ = writeln!(s, "{} — time domain, {}", train.name, info.input);
    let _ = writeln!(
        s,
        "  {} s evaluated (run-in {:.2} s discarded), start: {}, hold: {}, {}, {}",
        info.duration,
        info.run_in_s,
        info.start,
        info.hold,
        crate::report::analysis::vehicle_body_text(&train.vehicle),
        train.vehicle.elements.describe()
    );
    // The point column fits "front_end" when the body ends are listed.
    let pw = if ix.ends.is_some() { 9 } else { 8 };
    let _ = writeln!(
        s,
        "  {:<pw$} {:>7} {:>9} {:>9} {:>8} {:>10} {:>9} {:>9} {:>7}",
        "point", "wz", "wz-lines", "wz_seed", "a_rms", "a_peak", "aw_wk", "aw_wb", "nmv-z"
    );
    let ends = ix.ends.iter().flatten();
    for (name, p) in ["centre", "front", "rear", "front_end", "rear_end"].iter().zip(ix.points.iter().chain(ends)) {
        let lines = p.wz_lines.map(|l| format!("{:.3}", l.mean)).unwrap_or_else(|| "-".into());
        let nmv = p.nmv_z.map(|l| format!("{:.2}", l.value)).unwrap_or_else(|| "-".into());
        let _ = writeln!(
            s,
            "  {:<pw$} {:>7.3} {:>9} {:>9.3} {:>8.4} {:>10.4} {:>9.4} {:>9.4} {:>7}",
            name, p.wz, lines, p.wz_seed, p.a_rms, p.acc_peak, p.aw_wk, p.aw_wb, nmv
        );
    }
    let _ = writeln!(s, "  (a in m/s²) centre wz: {}", sperling_scale_label(ix.points[0].wz));
    if let Some(w) = short_window(info.duration) {
        let _ = writeln!(s, "  warning: {w}");
    }
    if let Some(n) = ix.points[0].nmv_z {
        let _ = writeln!(
            s,
            "  centre nmv-z {:.2}: {} (vertical part only{})",
            n.value,
            nmv_label(n.value),
            if n.shorter_than_5_min { "; run < 5 min" } else { "" }
        );
    }
    let _ = writeln!(s, "  peaks: z_c {:.3} mm, θ_c {:.3} mrad", ix.zc_peak_m * 1e3, ix.thc_peak_rad * 1e3);
    let mm = |a: &[f64]| a.iter().map(|x| format!("{:.3}", x * 1e3)).collect::<Vec<_>>().join(", ");
    let _ = writeln!(
        s,
        "  σ secondary stroke [mm] {}; primary [mm] {}",
        mm(&ix.secondary_stroke_sigma),
        mm(&ix.primary_stroke_sigma)
    );
    let _ = writeln!(
        s,
        "  3σ wheel load / Q0: {} (suspension part)",
        ix.wheel_load_ratio_3sigma.iter().map(|x| format!("{x:.4}")).collect::<Vec<_>>().join(", ")
    );
    if let Some(m) = step {
        let _ = writeln!(
            s,
            "  step: final {:.2} mm, overshoot {:.3} mm ({:.1} %), settling (2 %) {}",
            m.zc_final_m * 1e3,
            m.overshoot_m * 1e3,
            m.overshoot_pct,
            m.settling_s.map(|t| format!("{t:.2} s")).unwrap_or_else(|| "not within the run".into())
        );
    }
    s
}

/// "Thalys (PBKA) [thalys], 300 km/h, track german-low (λ 1–150 m), <input>": what every
/// time-history title names.
pub fn run_title(train: &Train, info: &RunInfo) -> String {
    let mut s = format!("{} [{}]", train.name, train.key);
    if let Some(v) = info.speed {
        s += &format!(", {} km/h", crate::util::round_sig(v * 3.6, 4));
    }
    if let Some(t) = &info.track {
        s += &format!(", track {t}");
        if let Some(b) = &info.band {
            s += &format!(" (λ {}–{} m)", b.min_m, b.max_m);
        }
    }
    s + &format!(", input: {}", info.input)
}

/// The plots of a run (evaluation window only) as `(file name, SVG)` pairs: displacement,
/// pitch, acceleration (one panel per body point), strokes (one panel per element),
/// wheel loads (one panel per wheelset, so traces that coincide — wheelsets 1 and 2 of the
/// seed inputs — stay visible). Long histories are drawn as min/max envelopes
/// ([`crate::report::svg`]); every title names the train, speed, track and input.
pub fn plots(train: &Train, info: &RunInfo, h: &History) -> Result<Vec<(&'static str, String)>> {
    let s = h.eval_start;
    let t: Vec<f64> = (s..h.len()).map(|k| (k - s) as f64 * h.dt).collect();
    let mm = |c: &[f64]| c[s..].iter().map(|x| x * 1e3).collect::<Vec<f64>>();
    let what = run_title(train, info);
    let tl = "t [s] (evaluation window)";
    let one = |title: &str, y: &str, label: &str, data: Vec<f64>| {
        render(&Chart::new(format!("{title}: {what}"), tl, y).add(label, t.clone(), data, Style::Line, 0))
    };
    let mut files = vec![
        ("displacement.svg", one("Body bounce", "z_c [mm]", "z_c", mm(&h.zc))?),
        ("pitch.svg", one("Body pitch", "θ_c [mrad]", "θ_c", mm(&h.thc))?),
    ];
    let mut acc: Vec<(String, &[f64])> = vec![
        ("centre (x = 0)".into(), &h.acc[0][s..]),
        ("front (x = +l_c)".into(), &h.acc[1][s..]),
        ("rear (x = −l_c)".into(), &h.acc[2][s..]),
    ];
    if h.body_length_m.is_some() && h.acc_ends[0].len() == h.len() {
        acc.push(("front end (x = +L/2)".into(), &h.acc_ends[0][s..]));
        acc.push(("rear end (x = −L/2)".into(), &h.acc_ends[1][s..]));
    }
    let panels: Vec<Panel> = acc
        .iter()
        .enumerate()
        .map(|(k, (name, y))| Panel::new(name.clone(), tl, "a [m/s²]").add(name.clone(), t.clone(), *y, Style::Line, k))
        .collect();
    let n = panels.len();
    files.push((
        "acceleration.svg",
        render_figure(&Figure::grid(format!("Body vertical acceleration: {what}"), panels, if n > 3 { 2 } else { 1 }))?,
    ));
    let sec: Vec<Vec<f64>> = h.secondary_stroke.iter().map(|c| mm(c)).collect();
    let pri: Vec<Vec<f64>> = h.primary_stroke.iter().map(|c| mm(c)).collect();
    let mut panels = Vec::new();
    for (i, (name, y)) in
        ["secondary front (body to front bogie)", "secondary rear (body to rear bogie)"].iter().zip(&sec).enumerate()
    {
        panels.push(Panel::new(*name, tl, "stroke [mm]").add(*name, t.clone(), y.clone(), Style::Line, i));
    }
    for (j, y) in pri.iter().enumerate() {
        let name = format!("primary {} (bogie to wheelset {})", j + 1, j + 1);
        panels.push(Panel::new(name.clone(), tl, "stroke [mm]").add(name, t.clone(), y.clone(), Style::Line, 2 + j));
    }
    files.push((
        "strokes.svg",
        render_figure(&Figure::grid(format!("Suspension strokes (positive in compression): {what}"), panels, 2))?,
    ));
    let kn: Vec<Vec<f64>> = h.primary_force.iter().map(|c| c[s..].iter().map(|x| x * 1e-3).collect()).collect();
    let panels: Vec<Panel> = kn
        .iter()
        .enumerate()
        .map(|(j, y)| {
            Panel::new(format!("wheelset {}", j + 1), tl, "force [kN]").add(
                format!("wheelset {}", j + 1),
                t.clone(),
                y.clone(),
                Style::Line,
                j,
            )
        })
        .collect();
    files.push((
        "wheel_loads.svg",
        render_figure(&Figure::grid(
            format!(
                "Dynamic wheel load (primary force, static load {:.1} kN not included): {what}",
                h.static_wheel_load * 1e-3
            ),
            panels,
            2,
        ))?,
    ));
    Ok(files)
}
