//! `cargo xtask demos`: expert demonstrations.

use anyhow::{Result, bail};

/// Arguments of `demos`.
#[derive(clap::Args)]
pub struct DemosArgs {}

/// Runs `demos`.
pub fn run(_a: DemosArgs) -> Result<()> {
    bail!("`demos` is not implemented yet (issue 4)")
}
