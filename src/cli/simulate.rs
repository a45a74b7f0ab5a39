//! `rideopt simulate` and `rideopt reproduce`: time-domain runs and the seed paper's experiment.

use clap::Args;

/// Arguments of `rideopt simulate`.
#[derive(Debug, Args)]
pub struct SimulateArgs {}

/// Arguments of `rideopt reproduce`.
#[derive(Debug, Args)]
pub struct ReproduceArgs {}

/// Runs `rideopt simulate`.
pub fn run_simulate(_args: &SimulateArgs) -> anyhow::Result<()> {
    anyhow::bail!("simulate is not available yet")
}

/// Runs `rideopt reproduce`.
pub fn run_reproduce(_args: &ReproduceArgs) -> anyhow::Result<()> {
    anyhow::bail!("reproduce is not available yet")
}
