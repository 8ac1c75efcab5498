//! `cargo xtask eval`: policy evaluation.

use anyhow::{Result, bail};

/// Arguments of `eval`.
#[derive(clap::Args)]
pub struct EvalArgs {}

/// Runs `eval`.
pub fn run(_a: EvalArgs) -> Result<()> {
    bail!("`eval` is not implemented yet (issue 5)")
}
