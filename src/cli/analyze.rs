//! `rideopt analyze` (one train, one scenario, frequency domain) and `rideopt trains`.

use super::{write_atomic, ScenarioArgs, TrainArgs};
use anyhow::Context;
use clap::Args;
use rideopt::config::Train;
use rideopt::evaluate::{evaluate, Scenario, ScenarioSpec};
use rideopt::model::modal::modes;
use rideopt::report::analysis::{analysis_json, analysis_text, write_psd_csv};
use std::path::PathBuf;

/// Arguments of `rideopt analyze`.
#[derive(Debug, Args)]
pub struct AnalyzeArgs {
    #[command(flatten)]
    train: TrainArgs,
    #[command(flatten)]
    scenario: ScenarioArgs,
    /// Print one JSON object (SI units) instead of the readable report.
    #[arg(long)]
    json: bool,
    /// Also write the spectra behind the report (f, G_t, |H| of every output, G_a per point).
    #[arg(long, value_name = "FILE")]
    psd_csv: Option<PathBuf>,
}

/// Builds the scenario the flags describe (default box 0.5x-2x), checking every flag first.
pub fn scenario_for(train: &Train, args: &ScenarioArgs, box_lo: f64, box_hi: f64) -> anyhow::Result<Scenario> {
    let spec =
        ScenarioSpec { speed: args.speed(train)?, spectrum: args.spectrum()?, band: args.band()?, box_lo, box_hi };
    Ok(Scenario::prepare(&train.vehicle, &spec)?)
}

/// Runs `rideopt analyze`.
pub fn run(args: &AnalyzeArgs) -> anyhow::Result<()> {
    let train = args.train.load_one()?;
    let sc = scenario_for(&train, &args.scenario, 0.5, 2.0)?;
    let design = train.baseline();
    let e = evaluate(&design, &sc);
    let m = modes(&train.vehicle);
    if let Some(path) = &args.psd_csv {
        let mut buf = Vec::new();
        write_psd_csv(&mut buf, &train.vehicle, &sc, 400).context("formatting the PSD table")?;
        write_atomic(path, &buf)?;
    }
    if args.json {
        println!("{}", serde_json::to_string_pretty(&analysis_json(&train, &sc, &design, &e, &m))?);
    } else {
        print!("{}", analysis_text(&train, &sc, &design, &e, &m));
        if let Some(path) = &args.psd_csv {
            println!("spectra written to {}", path.display());
        }
    }
    Ok(())
}

/// Runs `rideopt trains`.
pub fn run_trains() -> anyhow::Result<()> {
    println!(
        "{:<11} {:<42} {:>8} {:>8} {:>6} {:>9} {:>9} {:>9} {:>9} {:>8} {:>9}",
        "key",
        "name",
        "m_c kg",
        "2l_c m",
        "2l_b m",
        "k1z N/m",
        "c1z Ns/m",
        "k2z N/m",
        "c2z Ns/m",
        "v km/h",
        "bounce Hz"
    );
    for t in Train::all_builtin() {
        let v = &t.vehicle;
        let s = &v.suspension;
        println!(
            "{:<11} {:<42} {:>8.0} {:>8.2} {:>6.2} {:>9.3e} {:>9.3e} {:>9.3e} {:>9.3e} {:>8.0} {:>9.4}",
            t.key,
            t.name,
            v.m_c,
            2.0 * v.l_c,
            2.0 * v.l_b,
            s.k1z,
            s.c1z,
            s.k2z,
            s.c2z,
            t.service_speed_kmh(),
            modes(v).body_bounce_hz()
        );
    }
    println!("(bounce Hz: undamped body bounce frequency; all trains are compiled in and usable with --train KEY or --train all)");
    Ok(())
}
