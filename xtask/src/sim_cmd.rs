//! `cargo xtask sim`: Push-T simulator utilities.

use anyhow::{Result, bail};

/// `sim` subcommands.
#[derive(clap::Subcommand)]
pub enum SimCmd {
    /// Roll out actions from an initial state.
    Rollout,
}

/// Runs a `sim` subcommand.
pub fn run(_c: SimCmd) -> Result<()> {
    bail!("`sim` is not implemented yet (issue 3)")
}
