//! `rideopt check FILE...`: reads each file, lets the library recognise and check it
//! ([`rideopt::check`]; a plan's report, with its timed estimate, is the one of `sweep
//! --dry-run`) and prints the report (`rideopt::report::check`). Nothing is written.
//! Every file is checked even after a bad one; a file that cannot be read or parsed is an
//! `error:` line (with the library's file, line and key) and makes the exit code 2, as does
//! one whose figures are not finite (an input beyond the model's numerical range).

use super::output::{errln, out};
use super::read_file;
use super::sweep::{load_plan, plan_report, threads};
use anyhow::{bail, Context};
use clap::Args;
use rideopt::check::{self, FileKind};
use rideopt::config::Train;
use rideopt::excitation::inputs::Profile;
use rideopt::excitation::spectrum::TrackSpectrum;
use rideopt::report::check::{file_line, track_text, vehicle_text};
use rideopt::sweep::run::Output;
use std::path::{Path, PathBuf};

/// Arguments of `rideopt check`.
#[derive(Debug, Args)]
pub struct CheckArgs {
    /// Vehicle files (.toml with [vehicle]), sweep plans (.toml with [vars]), tabulated track
    /// spectra (.csv with the `# omega_unit` header) or measured profiles (.csv).
    #[arg(required = true, value_name = "FILE")]
    pub files: Vec<PathBuf>,
    /// Threads the sweep estimate assumes (default: all cores).
    #[arg(long, value_name = "N", allow_negative_numbers = true)]
    pub jobs: Option<usize>,
}

/// Checks one file and returns its report.
fn check_file(path: &Path, jobs: Option<usize>) -> anyhow::Result<String> {
    let name = path.display().to_string();
    let text = read_file(path)?;
    let Some(kind) = FileKind::detect(&name, &text) else {
        bail!("{name}: not a vehicle file (.toml with [vehicle]), a sweep plan (.toml with [vars]), a track spectrum or a profile (.csv)");
    };
    Ok(match kind {
        FileKind::Vehicle => {
            let train = Train::from_toml_str(&text, &name)?;
            let c = check::vehicle(&train, "vehicle.").with_context(|| name.clone())?;
            c.require_finite(&format!("train {}", train.key)).with_context(|| name.clone())?;
            let mut s = file_line(&name, kind.name(), c.warnings.len() + check::warning_notes(&train.notes)) + "\n";
            for n in &train.notes {
                s += &format!("  {n}\n");
            }
            s + &vehicle_text(&format!("{} ({})", train.name, train.key), &c)
        }
        FileKind::Plan => {
            let (plan, _) = load_plan(path)?;
            let c = check::plan(&plan).with_context(|| format!("plan {name}"))?;
            let max_memory = super::budget::parse_size(super::budget::DEFAULT_MAX_MEMORY).expect("a valid size");
            let output = Output::Csv(plan.layout().clone());
            let mut s = plan_report(&name, &plan, &c, jobs, &output, 1, 0..plan.total(), max_memory)?;
            for n in &plan.notes {
                s += &format!("  {n}\n");
            }
            s
        }
        FileKind::Spectrum => {
            let ts = TrackSpectrum::from_csv_str(&text, &name)?;
            let c = check::spectrum(&ts).with_context(|| name.clone())?;
            format!("{}\n{}", file_line(&name, kind.name(), c.warnings.len()), track_text(&c))
        }
        FileKind::Profile => {
            let c = check::profile(&Profile::from_csv_str(&text, &name)?).with_context(|| name.clone())?;
            format!("{}\n{}", file_line(&name, kind.name(), c.warnings.len()), track_text(&c))
        }
    })
}

/// Runs `rideopt check`: every file, then exit code 2 if any could not be read or parsed.
pub fn run_check(args: &CheckArgs) -> anyhow::Result<()> {
    threads(args.jobs)?;
    let mut failed = 0;
    for path in &args.files {
        match check_file(path, args.jobs) {
            Ok(report) => out!("{report}")?,
            Err(e) => {
                errln!("error: {e:#}");
                failed += 1;
            }
        }
    }
    if failed > 0 {
        bail!("{failed} of {} files could not be checked", args.files.len());
    }
    Ok(())
}
