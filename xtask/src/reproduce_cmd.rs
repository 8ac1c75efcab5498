//! `cargo xtask reproduce-table1`: the end-to-end reproduction.

use anyhow::{Result, bail};

/// Arguments of `reproduce-table1`.
#[derive(clap::Args)]
pub struct ReproduceArgs {}

/// Arguments of `merge`.
#[derive(clap::Args)]
pub struct MergeArgs {}

/// Runs `reproduce-table1`.
pub fn run(_a: ReproduceArgs) -> Result<()> {
    bail!("`reproduce-table1` is not implemented yet (issue 6)")
}

/// Runs `merge`.
pub fn merge(_a: MergeArgs) -> Result<()> {
    bail!("`merge` is not implemented yet (issue 6)")
}
