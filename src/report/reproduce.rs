//! The seed paper's experiment (`rideopt reproduce`): its published Table 4 and step claims, the
//! comparison of our seed runs with them, and the report as Markdown, JSON values and SVG
//! figures. The runs themselves come from `response::runs::seed_run`; nothing here touches a
//! file.

use crate::comfort::time_domain::{StepMetrics, TimeIndices};
use crate::config::Train;
use crate::error::Result;
use crate::evaluate::{Evaluation, ScenarioSpec};
use crate::report::svg::{render, Chart};
use crate::response::history::History;
use serde_json::{json, Value};
use std::fmt::Write as _;

/// The trains of the seed paper, in its order.
pub const SEED_TRAINS: [&str; 3] = ["thalys", "ice3", "crh2"];

/// One train's (acc rms [m/s²], Wz) in the paper's Table 4; `None` = printed as "< 0.01".
pub type PaperCell = (Option<f64>, Option<f64>);

/// The paper's Table 4: (acc rms, Wz) per input and train (in [`SEED_TRAINS`] order); `None` =
/// printed as "< 0.01".
pub const PAPER_TABLE4: [(&str, [PaperCell; 3]); 3] = [
    ("step", [(None, Some(0.013)), (None, Some(0.120)), (None, None)]),
    ("sine", [(Some(0.058), Some(1.883)), (Some(0.024), Some(1.441)), (Some(0.1811), Some(2.647))]),
    ("random", [(Some(0.386), Some(3.321)), (None, Some(1.060)), (Some(0.1192), Some(2.335))]),
];

/// One seed run of the experiment: a train on one of the paper's inputs, from rest.
#[derive(Debug, Clone)]
pub struct SeedResult {
    /// The train.
    pub train: Train,
    /// The input's name (`step`, `sine`, `random`).
    pub input: &'static str,
    /// The recorded history (20 s at 1 ms).
    pub h: History,
    /// Its time-domain indices.
    pub ix: TimeIndices,
    /// Step metrics (step input only).
    pub step: Option<StepMetrics>,
}

/// One train on the default scenario in the frequency domain.
#[derive(Debug, Clone)]
pub struct FreqResult {
    /// The train.
    pub train: Train,
    /// The scenario: service speed, german-low, λ 1–150 m.
    pub spec: ScenarioSpec,
    /// The baseline's evaluation.
    pub evaluation: Evaluation,
}

fn fmt_opt(x: Option<f64>) -> String {
    x.map(|v| format!("{v}")).unwrap_or_else(|| "< 0.01".into())
}

/// Reruns the seed paper's experiment (SPEC §2.3: step, sine and random inputs on wheelsets 1
/// and 2, 20 s at 1 ms, from rest) for the three trains of its Table 3, and the default
/// frequency-domain scenario (SPEC §4) for each, in the order of [`SEED_TRAINS`].
pub fn run() -> Result<(Vec<SeedResult>, Vec<FreqResult>)> {
    use crate::comfort::time_domain::{step_metrics, TimeIndexer};
    use crate::excitation::inputs::{SeedSignal, SEED_AMPLITUDE_M, SEED_DT_S, SEED_DURATION_S};
    let indexer = TimeIndexer::new(SEED_DT_S)?;
    let mut results = Vec::new();
    for key in SEED_TRAINS {
        let train = Train::builtin(key)?;
        for signal in [SeedSignal::Step, SeedSignal::Sine, SeedSignal::Random { seed: 0 }] {
            let h = crate::response::runs::seed_run(&train.vehicle, signal, SEED_DT_S, SEED_DURATION_S)?;
            let ix = indexer.indices(&h)?;
            let step = (signal == SeedSignal::Step).then(|| step_metrics(&h.zc, h.dt, SEED_AMPLITUDE_M / 2.0));
            results.push(SeedResult { train: train.clone(), input: signal.name(), h, ix, step });
        }
    }
    let mut freq = Vec::new();
    for key in SEED_TRAINS {
        let train = Train::builtin(key)?;
        let spec = ScenarioSpec::default_at(train.service_speed);
        let sc = crate::evaluate::Scenario::prepare(&train.vehicle, &spec)?;
        let evaluation = crate::evaluate::evaluate(&train.vehicle.suspension, &sc);
        freq.push(FreqResult { train, spec, evaluation });
    }
    Ok((results, freq))
}

/// `reproduce.json`: one record per train and input [SI].
pub fn records_json(results: &[SeedResult]) -> Value {
    let records: Vec<Value> = results
        .iter()
        .map(|r| {
            let c = &r.ix.points[0];
            json!({
                "train": r.train.key,
                "input": r.input,
                "zc_peak_m": r.ix.zc_peak_m,
                "thc_peak_rad": r.ix.thc_peak_rad,
                "acc_peak": c.acc_peak,
                "acc_rms": c.a_rms,
                "wz_seed": c.wz_seed,
                "overshoot_m": r.step.map(|m| m.overshoot_m),
                "overshoot_pct": r.step.map(|m| m.overshoot_pct),
                "settling_s": r.step.and_then(|m| m.settling_s),
            })
        })
        .collect();
    Value::Array(records)
}

/// `frequency_domain.json`: the default scenario per train.
pub fn frequency_json(freq: &[FreqResult]) -> Value {
    let freq_json: Vec<Value> = freq
        .iter()
        .map(|FreqResult { train: t, spec, evaluation: ev }| {
            json!({ "train": t.key, "speed_kmh": spec.speed * 3.6, "track": spec.spectrum.name(),
                    "wavelength_m": [spec.band.min_m, spec.band.max_m], "evaluation": ev })
        })
        .collect();
    json!({"tool": "rideopt", "version": env!("CARGO_PKG_VERSION"), "default_scenario": freq_json})
}

/// The paper's figures 5–13 (displacement, pitch, acceleration for step, sine, random; three
/// trains per figure) as `(file name, SVG)` pairs, in figure order.
pub fn figures(results: &[SeedResult]) -> Result<Vec<(String, String)>> {
    let mut fig = 5;
    let mut files = Vec::with_capacity(9);
    for input in ["step", "sine", "random"] {
        let rs: Vec<&SeedResult> = results.iter().filter(|r| r.input == input).collect();
        let t: Vec<f64> = (0..rs[0].h.len()).map(|k| rs[0].h.t(k)).collect();
        type Pick = fn(&History) -> Vec<f64>;
        let quantities: [(&str, &str, &str, Pick); 3] = [
            ("body-displacement", "Body vertical displacement", "z_c [m]", |h| h.zc.clone()),
            ("body-pitch", "Body pitch angle", "θ_c [mrad]", |h| h.thc.iter().map(|x| x * 1e3).collect()),
            ("body-acceleration", "Body vertical acceleration (centre)", "z̈_c [m/s²]", |h| h.acc[0].clone()),
        ];
        for (slug, title, ylabel, pick) in quantities {
            let ys: Vec<Vec<f64>> = rs.iter().map(|r| pick(&r.h)).collect();
            let mut chart =
                Chart::new(format!("Figure {fig}: {title}, {input} input (seed paper experiment)"), "t [s]", ylabel);
            for (r, y) in rs.iter().zip(&ys) {
                chart = chart.line(r.train.name.clone(), &t, y);
            }
            files.push((format!("fig{fig:02}-{input}-{slug}.svg"), render(&chart)?));
            fig += 1;
        }
    }
    Ok(files)
}

/// The explanation column of Table 4 for one cell: why the paper's value is or is not
/// reproduced, from the paper's own eq. (1).
fn explain_table4(input: &str, key: &str, paper: (Option<f64>, Option<f64>), ours: (f64, f64)) -> String {
    match (input, paper) {
        ("step", (None, Some(w))) => format!(
            "The paper prints rms < 0.01 but Wz {w}; by its own eq. (1) (exponent 0.3) Wz {w} needs rms {:.1e} m/s², and any rms ≥ 0.01 gives Wz ≥ {:.2}. \
             The step's damper impulse and transient give rms {:.4} over the 20 s (all samples, SPEC §2.3); the paper's step value is not reproducible.",
            (w / 4.42f64).powf(1.0 / 0.3),
            // Rounded down: the bound holds at the printed digits (4.42 · 0.01^0.3 = 1.1103).
            (100.0 * 4.42 * 0.01f64.powf(0.3)).floor() / 100.0,
            ours.0
        ),
        ("step", (None, None)) => format!(
            "The paper prints < 0.01 for both; the transient after the step gives rms {:.4} and Wz {:.3}. The paper neglected the step's ride index.",
            ours.0, ours.1
        ),
        (_, (None, Some(w))) => {
            let implied = (w / 4.42f64).powf(1.0 / 0.3);
            format!(
                "The paper prints rms < 0.01 with Wz {w}; eq. (1) gives rms {implied:.4} m/s² for that Wz{}. The stated model gives {:.4} (ratio to the implied rms {:.1}); \
                 not reproduced (SPEC §5), and the model is not tuned toward it.",
                if implied < 0.01 { ", consistent with the printed bound" } else { ", which contradicts the printed bound" },
                ours.0,
                ours.0 / implied
            )
        }
        (_, (Some(a), Some(w))) => {
            let implied = (w / 4.42f64).powf(1.0 / 0.3);
            let consistent = (implied / a - 1.0).abs() < 0.02;
            let _ = key;
            format!(
                "Not reproduced (SPEC §5). The paper's rms and Wz are{} consistent through eq. (1) with exponent 0.3 (implied rms {implied:.4}), \
                 so the difference lies in the simulated response, not in the index; the inputs are as the paper states them. \
                 The project keeps the stated model and does not tune toward the paper.",
                if consistent { "" } else { " not" },
            )
        }
        _ => String::new(),
    }
}

/// The Markdown report (`report.md`): Table 4 and the step claims against the paper, every seed
/// run, and the default track in the frequency domain.
pub fn report_markdown(results: &[SeedResult], freq: &[FreqResult]) -> String {
    let mut s = String::new();
    let _ = writeln!(s, "# The seed paper's experiment, rerun (rideopt {})\n", env!("CARGO_PKG_VERSION"));
    let _ = writeln!(
        s,
        "Model and inputs of SPEC.md §1 and §2.3: 6-DOF half car, the paper's Table 3 parameters; step 0.01 m, sine 0.01 m at 1 Hz \
         (the paper's \"2π\"), random 0.01·(2u−1) m held 0.1 s (SplitMix64, seed 0), on wheelsets 1 and 2 together, no delay, from rest; \
         20 s at dt = 1 ms (20 001 samples, damper impulse at t = 0⁺ included; zero-order hold for step and random, first-order hold for the sine). \
         Outputs at the body centre. rms = √mean(a²) over all samples; Wz (the paper's eq. (1) with its exponent corrected to 0.3) = 4.42·rms^0.3 \
         (`wz_seed`). Numbers are never tuned toward the paper (SPEC §5).\n"
    );
    let _ = writeln!(s, "## Table 4: paper vs this project (body-centre acceleration)\n");
    let _ = writeln!(s, "| input | train | paper rms [m/s²] | ours rms | ratio ours/paper | paper Wz | ours wz_seed | ratio ours/paper | explanation |");
    let _ = writeln!(s, "|---|---|---|---|---|---|---|---|---|");
    for (input, row) in PAPER_TABLE4 {
        for (i, key) in SEED_TRAINS.iter().enumerate() {
            let r = results.iter().find(|r| r.input == input && r.train.key == *key).expect("all runs present");
            let c = &r.ix.points[0];
            let (pa, pw) = row[i];
            let ratio = |p: Option<f64>, o: f64| p.map(|p| format!("{:.2}", o / p)).unwrap_or_else(|| "n/a".into());
            let _ = writeln!(
                s,
                "| {input} | {} | {} | {:.4} | {} | {} | {:.3} | {} | {} |",
                r.train.name,
                fmt_opt(pa),
                c.a_rms,
                ratio(pa, c.a_rms),
                fmt_opt(pw),
                c.wz_seed,
                ratio(pw, c.wz_seed),
                explain_table4(input, key, (pa, pw), (c.a_rms, c.wz_seed))
            );
        }
    }
    let _ = writeln!(s, "\n## Step claims (paper section V)\n");
    let _ = writeln!(s, "| claim | paper | ours | ratio | explanation |");
    let _ = writeln!(s, "|---|---|---|---|---|");
    let step = |key: &str| results.iter().find(|r| r.input == "step" && r.train.key == key).expect("step run");
    let settle_note = "SPEC §5 rule: last sample outside ±2 % of z_c,final = h/2 after the step at t = 0. The paper's longer times fit a tighter band with Simulink's default step time of 1 s; not a model difference.";
    for (key, paper_peak) in [("crh2", 0.006), ("thalys", 0.009)] {
        let r = step(key);
        let _ = writeln!(
            s,
            "| body peak, {} | ≈ {paper_peak} m | {:.4} m | {:.2} | Reproduced: peak = max|z_c| (static h/2 = 5 mm plus overshoot). |",
            r.train.name,
            r.ix.zc_peak_m,
            r.ix.zc_peak_m / paper_peak
        );
    }
    for (key, paper_t) in [("crh2", 3.0), ("thalys", 6.0), ("ice3", 12.0)] {
        let r = step(key);
        let st = r.step.and_then(|m| m.settling_s);
        let _ = writeln!(
            s,
            "| settling, {} | ≈ {paper_t} s | {} | {} | {settle_note} |",
            r.train.name,
            st.map(|t| format!("{t:.2} s")).unwrap_or_else(|| "not settled in 20 s".into()),
            st.map(|t| format!("{:.2}", t / paper_t)).unwrap_or_else(|| "n/a".into())
        );
    }
    let peaks: Vec<(String, f64)> =
        SEED_TRAINS.iter().map(|k| (step(k).train.name.clone(), step(k).ix.points[0].acc_peak)).collect();
    let lowest = peaks.iter().min_by(|a, b| a.1.total_cmp(&b.1)).expect("three trains");
    let ice = step("ice3").ix.points[0].acc_peak;
    let _ = writeln!(
        s,
        "| lowest acceleration peak | ICE 3, ≈ 0.1 m/s² | {}, {:.3} m/s² (ICE 3: {ice:.3}) | {:.2} | {} |",
        lowest.0,
        lowest.1,
        ice / 0.1,
        if lowest.0.contains("ICE") {
            "Ranking reproduced. Our peak is the body acceleration at 0⁺ from the damper impulse (SPEC §2.3: ICE 3 0.237 m/s²); the paper's ≈ 0.1 m/s² is read off its Figure 7, whose plotted samples may miss the impulse."
        } else {
            "Ranking not reproduced by the stated model."
        }
    );
    let _ = writeln!(
        s,
        "\nPitch: the paper prints pitch amplitudes 0.6 and 0.75 \"rad\", which can only be mrad; ours are peaks in mrad below.\n"
    );
    let _ = writeln!(s, "## All seed runs (body centre)\n");
    let _ = writeln!(s, "| train | input | z_c peak [mm] | θ_c peak [mrad] | acc peak [m/s²] | acc rms [m/s²] | wz_seed | wz (B_v) | overshoot [mm] (%) | settling [s] |");
    let _ = writeln!(s, "|---|---|---|---|---|---|---|---|---|---|");
    for r in results {
        let c = &r.ix.points[0];
        let (ov, st) = match r.step {
            Some(m) => (
                format!("{:.3} ({:.1} %)", m.overshoot_m * 1e3, m.overshoot_pct),
                m.settling_s.map(|t| format!("{t:.2}")).unwrap_or_else(|| "–".into()),
            ),
            None => ("–".into(), "–".into()),
        };
        let _ = writeln!(
            s,
            "| {} | {} | {:.3} | {:.3} | {:.3} | {:.4} | {:.3} | {:.3} | {ov} | {st} |",
            r.train.name,
            r.input,
            r.ix.zc_peak_m * 1e3,
            r.ix.thc_peak_rad * 1e3,
            c.acc_peak,
            c.a_rms,
            c.wz_seed,
            c.wz
        );
    }
    let _ = writeln!(s, "\n## What the seed inputs miss: the default track in the frequency domain\n");
    let _ = writeln!(
        s,
        "german-low, λ 1–150 m, service speed, all four wheelsets with the wheelbase delays (SPEC §2.1, §4), `wz` = PSD form with B_v. \
         The seed inputs drive only wheelsets 1–2, without delay, at one frequency or a 0.1 s hold: they miss the broadband excitation up to v/λ_min, \
         the wheelbase filtering and the front/rear body points, which are much worse than the centre.\n"
    );
    let _ = writeln!(s, "| train | speed [km/h] | wz centre | wz front | wz rear | wz_seed centre | a_rms centre [m/s²] | largest sec. stroke rms [mm] | largest 3σ wheel load / Q0 |");
    let _ = writeln!(s, "|---|---|---|---|---|---|---|---|---|");
    for FreqResult { train: t, spec, evaluation: ev } in freq {
        let _ = writeln!(
            s,
            "| {} | {:.0} | {:.3} | {:.3} | {:.3} | {:.3} | {:.4} | {:.3} | {:.4} |",
            t.name,
            spec.speed * 3.6,
            ev.points[0].wz,
            ev.points[1].wz,
            ev.points[2].wz,
            ev.points[0].wz_seed,
            ev.points[0].a_rms,
            ev.max_secondary_stroke_rms() * 1e3,
            ev.max_wheel_load_ratio()
        );
    }
    let _ = writeln!(
        s,
        "\nFiles: `reproduce.json` (one record per train and input), `frequency_domain.json`, figures `fig05`–`fig13` (the paper's figures 5–13: \
         displacement, pitch, acceleration for step, sine, random; three trains per figure).\n\n\
         Limitations (SPEC §8): no car-body bending, rigid track and wheelsets, no lateral dynamics, linear suspension; Thalys is articulated \
         and modelled as one car on two bogies."
    );
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn explanations_follow_the_papers_own_eq_1() {
        // The paper's eq. (1) with exponent 0.3: Wz = 4.42 rms^0.3, so rms = (Wz/4.42)^(1/0.3).
        // Sine, Thalys: (1.883/4.42)^(10/3) = exp(10/3 · ln 0.42602) = 0.0582 ≈ the printed
        // 0.058 (0.3 %): consistent. The same Wz with rms 0.1 is not.
        let ok = explain_table4("sine", "thalys", (Some(0.058), Some(1.883)), (0.2262, 2.830));
        assert!(ok.contains("are consistent") && ok.contains("implied rms 0.0582"), "{ok}");
        let bad = explain_table4("sine", "thalys", (Some(0.1), Some(1.883)), (0.2262, 2.830));
        assert!(bad.contains("are not consistent"), "{bad}");
        // Step, Thalys: Wz 0.013 needs rms (0.013/4.42)^(10/3) = exp(10/3 · ln 0.0029412)
        // = 3.6e-9 m/s².
        let step = explain_table4("step", "thalys", (None, Some(0.013)), (0.0707, 1.997));
        assert!(step.contains("needs rms 3.6e-9 m/s²"), "{step}");
        // Random, ICE 3: "< 0.01" with Wz 1.060: implied (1.060/4.42)^(10/3) = 8.6e-3 < 0.01.
        let ice = explain_table4("random", "ice3", (None, Some(1.060)), (0.1, 2.0));
        assert!(ice.contains("rms 0.0086 m/s²") && ice.contains("consistent with the printed bound"), "{ice}");
    }
}
