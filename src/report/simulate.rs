//! The report of one time-domain run (`rideopt simulate`): what was run, `indices.json` as a JSON
//! value, the notes, the printed summary and the SVG plots. Nothing here touches a file.

use crate::comfort::iso::nmv_label;
use crate::comfort::sperling::sperling_scale_label;
use crate::comfort::time_domain::{StepMetrics, TimeIndices};
use crate::config::Train;
use crate::error::Result;
use crate::excitation::inputs::{SeedSignal, SEED_AMPLITUDE_M};
use crate::excitation::spectrum::WavelengthBand;
use crate::report::svg::{render, Chart};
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
        "notes": notes(ix),
    })
}

/// The notes of `indices.json`: what the indices mean and what the run is too short for.
pub fn notes(ix: &TimeIndices) -> Vec<String> {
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
        crate::report::analysis::elements_text(&train.vehicle)
    );
    let _ = writeln!(
        s,
        "  {:<8} {:>7} {:>9} {:>9} {:>8} {:>10} {:>9} {:>9} {:>7}",
        "point", "wz", "wz-lines", "wz_seed", "a_rms", "a_peak", "aw_wk", "aw_wb", "nmv-z"
    );
    for (name, p) in ["centre", "front", "rear"].iter().zip(&ix.points) {
        let lines = p.wz_lines.map(|l| format!("{:.3}", l.mean)).unwrap_or_else(|| "-".into());
        let nmv = p.nmv_z.map(|l| format!("{:.2}", l.value)).unwrap_or_else(|| "-".into());
        let _ = writeln!(
            s,
            "  {:<8} {:>7.3} {:>9} {:>9.3} {:>8.4} {:>10.4} {:>9.4} {:>9.4} {:>7}",
            name, p.wz, lines, p.wz_seed, p.a_rms, p.acc_peak, p.aw_wk, p.aw_wb, nmv
        );
    }
    let _ = writeln!(s, "  (a in m/s²) centre wz: {}", sperling_scale_label(ix.points[0].wz));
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

/// The plots of a run (evaluation window only) as `(file name, SVG)` pairs: displacement,
/// pitch, acceleration, strokes, wheel loads.
pub fn plots(h: &History) -> Result<Vec<(&'static str, String)>> {
    let s = h.eval_start;
    let t: Vec<f64> = (s..h.len()).map(|k| (k - s) as f64 * h.dt).collect();
    let mm = |c: &[f64]| c[s..].iter().map(|x| x * 1e3).collect::<Vec<f64>>();
    let zc = mm(&h.zc);
    let th = mm(&h.thc);
    let plots = [
        ("displacement.svg", render(&Chart::new("Body bounce", "t [s]", "z_c [mm]").line("z_c", &t, &zc))?),
        ("pitch.svg", render(&Chart::new("Body pitch", "t [s]", "θ_c [mrad]").line("θ_c", &t, &th))?),
        (
            "acceleration.svg",
            render(
                &Chart::new("Body vertical acceleration", "t [s]", "a [m/s²]")
                    .line("centre", &t, &h.acc[0][s..])
                    .line("front", &t, &h.acc[1][s..])
                    .line("rear", &t, &h.acc[2][s..]),
            )?,
        ),
    ];
    let sec: Vec<Vec<f64>> = h.secondary_stroke.iter().map(|c| mm(c)).collect();
    let pri: Vec<Vec<f64>> = h.primary_stroke.iter().map(|c| mm(c)).collect();
    let kn: Vec<Vec<f64>> = h.primary_force.iter().map(|c| c[s..].iter().map(|x| x * 1e-3).collect()).collect();
    let strokes = render(
        &Chart::new("Suspension strokes (positive in compression)", "t [s]", "stroke [mm]")
            .line("secondary front", &t, &sec[0])
            .line("secondary rear", &t, &sec[1])
            .line("primary 1", &t, &pri[0])
            .line("primary 4", &t, &pri[3]),
    )?;
    let loads = render(
        &Chart::new("Dynamic wheel load (primary force)", "t [s]", "force [kN]")
            .line("wheelset 1", &t, &kn[0])
            .line("wheelset 2", &t, &kn[1])
            .line("wheelset 3", &t, &kn[2])
            .line("wheelset 4", &t, &kn[3]),
    )?;
    let mut files = Vec::from(plots);
    files.extend([("strokes.svg", strokes), ("wheel_loads.svg", loads)]);
    Ok(files)
}
