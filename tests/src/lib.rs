//! Repository hygiene checks shared by the tidy test and `cargo xtask tidy`.
//!
//! Cross-crate integration tests live in `tests/tests/`; this library holds only what they and the CLI share.

use std::path::{Path, PathBuf};

/// Returns every `.rs` file under `root` (skipping `target/` and hidden folders) whose first line is not a
/// `//!` module doc comment, as paths relative to `root`.
pub fn files_without_module_doc(root: &Path) -> std::io::Result<Vec<PathBuf>> {
    let mut bad = Vec::new();
    let mut stack = vec![root.to_path_buf()];
    while let Some(dir) = stack.pop() {
        for entry in std::fs::read_dir(&dir)? {
            let entry = entry?;
            let path = entry.path();
            let name = entry.file_name();
            let name = name.to_string_lossy();
            if entry.file_type()?.is_dir() {
                if name != "target" && !name.starts_with('.') {
                    stack.push(path);
                }
            } else if name.ends_with(".rs") {
                let text = std::fs::read_to_string(&path)?;
                if !text.starts_with("//!") {
                    bad.push(path.strip_prefix(root).unwrap_or(&path).to_path_buf());
                }
            }
        }
    }
    bad.sort();
    Ok(bad)
}

/// The workspace root (the parent of this crate's folder).
pub fn workspace_root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .expect("tests/ has a parent")
        .to_path_buf()
}
