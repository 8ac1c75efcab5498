//! `cargo xtask dataset`: zarr datasets.

use anyhow::{Result, bail};

/// `dataset` subcommands.
#[derive(clap::Subcommand)]
pub enum DatasetCmd {
    /// Print layout, counts and statistics.
    Inspect,
}

/// Runs a `dataset` subcommand.
pub fn run(_c: DatasetCmd) -> Result<()> {
    bail!("`dataset` is not implemented yet (issue 4)")
}
