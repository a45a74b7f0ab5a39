//! `rideopt analyze` (one train, one scenario, frequency domain) and `rideopt trains`: the
//! arguments, the library calls and the output; the texts come from `report::analysis`.

use super::output::{out, outln, write_file, OutDir};
use super::{FlexArgs, OneTrainArgs, ScenarioArgs};
use anyhow::{bail, Context};
use clap::Args;
use rideopt::config::Train;
use rideopt::evaluate::{evaluate, Scenario, ScenarioSpec};
use rideopt::model::modal::modes;
use rideopt::optimize::Objective;
use rideopt::report::analysis::{analysis_json, analysis_text, trains_text, write_psd_csv};
use rideopt::report::figures::{self, Design};
use std::path::PathBuf;

/// Arguments of `rideopt analyze`.
#[derive(Debug, Args)]
pub struct AnalyzeArgs {
    #[command(flatten)]
    train: OneTrainArgs,
    #[command(flatten)]
    scenario: ScenarioArgs,
    #[command(flatten)]
    flex: FlexArgs,
    /// Print one JSON object (SI units) instead of the readable report.
    #[arg(long)]
    json: bool,
    /// Also write the spectra behind the report (f, G_t, |H| of every output, G_a per point).
    #[arg(long, value_name = "FILE")]
    psd_csv: Option<PathBuf>,
    /// Also write the design's figures into DIR (created if needed): psd.svg (body-acceleration
    /// PSDs per point, B_v-weighted and unweighted), frf.svg (|a/z| per point), modes.svg (mode
    /// shapes of the modal table).
    #[arg(long, value_name = "DIR")]
    plots: Option<PathBuf>,
}

/// Builds the scenario the flags describe (default box 0.5x-2x), checking every flag first.
pub fn scenario_for(train: &Train, args: &ScenarioArgs, box_lo: f64, box_hi: f64) -> anyhow::Result<Scenario> {
    let spec = ScenarioSpec {
        speed: args.speed(train)?,
        spectrum: args.spectrum()?,
        band: args.band()?,
        box_lo,
        box_hi,
        param_box: None,
        bending_hz_range: None,
    };
    Ok(Scenario::prepare(&train.vehicle, &spec)?)
}

/// Runs `rideopt analyze`.
pub fn run(args: &AnalyzeArgs) -> anyhow::Result<()> {
    let train = args.flex.apply_one(args.train.load_one()?)?;
    let sc = scenario_for(&train, &args.scenario, 0.5, 2.0)?;
    let design = train.baseline();
    let e = evaluate(&design, &sc);
    if let Some((name, x)) = e.first_non_finite() {
        bail!(
            "the {name} of train {} is {x}: not finite; an input (vehicle parameter, speed or track spectrum) lies beyond the model's numerical range",
            train.key
        );
    }
    let m = modes(&train.vehicle);
    if let Some(path) = &args.psd_csv {
        refuse_foreign_file(path)?;
        let mut buf = Vec::new();
        write_psd_csv(&mut buf, &train.vehicle, &sc, 400).context("formatting the PSD table")?;
        write_file(path, &buf)?;
    }
    if let Some(dir) = &args.plots {
        // Like reproduce's folder: created or reused, the figures replaced (a folder holding
        // anything else is refused).
        let out = OutDir::reuse(dir, "--plots", |n| matches!(n, "psd.svg" | "frf.svg" | "modes.svg"))?;
        let d = [Design { name: "baseline", suspension: design }];
        let files = [
            ("psd.svg", figures::psd_svg(&train, &sc, &Objective::Wz, &d, None)?),
            ("frf.svg", figures::frf_svg(&train, &sc, &Objective::Wz, &d, None)?),
            ("modes.svg", figures::modes_svg(&train, &train.vehicle, "baseline", None)?),
        ];
        for (name, svg) in files {
            out.write(name, svg.as_bytes())?;
        }
        out.finish()?;
    }
    if args.json {
        outln!("{}", serde_json::to_string_pretty(&analysis_json(&train, &sc, &design, &e, &m))?)?;
    } else {
        out!("{}", analysis_text(&train, &sc, &design, &e, &m))?;
        if let Some(path) = &args.psd_csv {
            outln!("spectra written to {}", path.display())?;
        }
        if let Some(dir) = &args.plots {
            outln!("psd.svg, frf.svg and modes.svg written to {}", dir.display())?;
        }
    }
    Ok(())
}

/// Runs `rideopt trains`.
pub fn run_trains() -> anyhow::Result<()> {
    out!("{}", trains_text(&Train::all_builtin()))
}

/// `--psd-csv FILE` replaces an earlier psd.csv, never another file: an existing regular file
/// whose first line is not this table's header is refused (a slip such as `--psd-csv
/// configs/thalys.toml` would lose the file). Streams, devices, FIFOs and new names are fine.
fn refuse_foreign_file(path: &std::path::Path) -> anyhow::Result<()> {
    let Ok(meta) = std::fs::metadata(path) else {
        return Ok(());
    };
    if !meta.is_file() || meta.len() == 0 {
        return Ok(());
    }
    let mut head = [0u8; 32];
    let n = std::io::Read::read(&mut std::fs::File::open(path)?, &mut head).unwrap_or(0);
    if head[..n].starts_with(b"f_hz,track_psd_m2_per_hz") {
        return Ok(());
    }
    anyhow::bail!(
        "--psd-csv {}: the file exists and is not an earlier psd.csv (its first line is not f_hz,track_psd_m2_per_hz,...); \
choose another name or remove it",
        path.display()
    )
}
