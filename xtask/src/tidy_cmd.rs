//! `cargo xtask tidy`: the repository hygiene checks of the tidy test, from the command line.

use anyhow::{Result, bail};

/// Lists `.rs` files that do not open with a `//!` line; fails if there are any.
pub fn run() -> Result<()> {
    let root = integration_tests::workspace_root();
    let bad = integration_tests::files_without_module_doc(&root)?;
    if bad.is_empty() {
        println!("tidy: ok");
        return Ok(());
    }
    for p in &bad {
        eprintln!("missing `//!` first line: {}", p.display());
    }
    bail!("{} file(s) without a module doc line", bad.len())
}
