//! `cargo xtask train`: VQ-BeT training.

use anyhow::{Result, bail};

/// Arguments of `train`.
#[derive(clap::Args)]
pub struct TrainArgs {}

/// Runs `train`.
pub fn run(_a: TrainArgs) -> Result<()> {
    bail!("`train` is not implemented yet (issue 5)")
}
