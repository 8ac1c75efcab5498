//! `cargo xtask bench`: micro-benchmarks.

use anyhow::{Result, bail};

/// `bench` subcommands.
#[derive(clap::Subcommand)]
pub enum BenchCmd {
    /// Policy decision and training-step timings.
    Policy,
}

/// Runs a `bench` subcommand.
pub fn run(_c: BenchCmd) -> Result<()> {
    bail!("`bench` is not implemented yet (issue 5)")
}
