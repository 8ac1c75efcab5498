//! `cargo xtask policy`: policy server.

use anyhow::{Result, bail};

/// `policy` subcommands.
#[derive(clap::Subcommand)]
pub enum PolicyCmd {
    /// Serve a checkpoint over JSON lines.
    Serve,
}

/// Runs a `policy` subcommand.
pub fn run(_c: PolicyCmd) -> Result<()> {
    bail!("`policy serve` is not implemented yet (issue 6)")
}
