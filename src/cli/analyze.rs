//! `rideopt analyze` and `rideopt trains`.

use clap::Args;

/// Arguments of `rideopt analyze`.
#[derive(Debug, Args)]
pub struct AnalyzeArgs {}

/// Runs `rideopt analyze`.
pub fn run(_args: &AnalyzeArgs) -> anyhow::Result<()> {
    anyhow::bail!("not yet")
}

/// Runs `rideopt trains`.
pub fn run_trains() -> anyhow::Result<()> {
    anyhow::bail!("not yet")
}
