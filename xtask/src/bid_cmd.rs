//! `cargo xtask bid`: BID selectors driven by JSON.

use anyhow::{Result, bail};

/// `bid` subcommands.
#[derive(clap::Subcommand)]
pub enum BidCmd {
    /// Score candidates (JSON on stdin, JSON on stdout).
    Score,
}

/// Runs a `bid` subcommand.
pub fn run(_c: BidCmd) -> Result<()> {
    bail!("`bid score` is not implemented yet (issue 2)")
}
