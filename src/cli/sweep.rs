//! `rideopt sweep`, `rideopt merge` and `rideopt table`.

use clap::Args;

/// Arguments of `rideopt sweep`.
#[derive(Debug, Args)]
pub struct SweepArgs {}

/// Arguments of `rideopt merge`.
#[derive(Debug, Args)]
pub struct MergeArgs {}

/// Arguments of `rideopt table`.
#[derive(Debug, Args)]
pub struct TableArgs {}

/// Runs `rideopt sweep`.
pub fn run_sweep(_args: &SweepArgs) -> anyhow::Result<()> {
    anyhow::bail!("sweep is not available yet")
}

/// Runs `rideopt merge`.
pub fn run_merge(_args: &MergeArgs) -> anyhow::Result<()> {
    anyhow::bail!("merge is not available yet")
}

/// Runs `rideopt table`.
pub fn run_table(_args: &TableArgs) -> anyhow::Result<()> {
    anyhow::bail!("table is not available yet")
}
