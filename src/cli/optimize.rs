//! `rideopt [optimize] --train TRAIN --objective OBJ`: the main job.

use clap::Args;

/// Arguments of the optimisation (also accepted without a subcommand).
#[derive(Debug, Args)]
pub struct OptimizeArgs {}

/// Runs the optimisation.
pub fn run(_args: &OptimizeArgs) -> anyhow::Result<()> {
    anyhow::bail!("optimize is not available yet")
}
