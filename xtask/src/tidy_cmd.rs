//! `cargo xtask tidy`: the repository hygiene checks of the tidy test, from the command line.

use anyhow::{Result, bail};

/// Prints every hygiene problem (module docs, outside paths, import circles, eval's part order, long
/// files, issue citations); fails if there is any.
pub fn run() -> Result<()> {
    let root = integration_tests::workspace_root();
    let problems = integration_tests::problems(&root)?;
    for p in &problems {
        eprintln!("{p}");
    }
    if problems.is_empty() {
        println!("tidy: ok");
        return Ok(());
    }
    bail!("{} tidy problem(s)", problems.len())
}
