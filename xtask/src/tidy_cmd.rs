//! `cargo xtask tidy`: the repository hygiene checks of the tidy test, from the command line.

use anyhow::{Result, bail};

/// Lists `.rs` files that do not open with a `//!` line and files that refer to paths outside the
/// repository; fails if there are any.
pub fn run() -> Result<()> {
    let root = integration_tests::workspace_root();
    let bad = integration_tests::files_without_module_doc(&root)?;
    for p in &bad {
        eprintln!("missing `//!` first line: {}", p.display());
    }
    let outside = integration_tests::outside_path_references(&root)?;
    for f in &outside {
        eprintln!(
            "path outside the repository: {}:{}: {}",
            f.file.display(),
            f.line,
            f.found
        );
    }
    if bad.is_empty() && outside.is_empty() {
        println!("tidy: ok");
        return Ok(());
    }
    bail!(
        "{} file(s) without a module doc line, {} reference(s) to paths outside the repository",
        bad.len(),
        outside.len()
    )
}
