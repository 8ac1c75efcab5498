//! Shared JSON input/output helpers for the subcommands.

use anyhow::{Context, Result};
use serde::{Serialize, de::DeserializeOwned};
use std::io::Read;
use std::path::Path;

/// Reads all of stdin and parses it as JSON of type `T`, with a message naming what was expected.
pub fn read_stdin_json<T: DeserializeOwned>(what: &str) -> Result<T> {
    let mut buf = String::new();
    std::io::stdin()
        .read_to_string(&mut buf)
        .context("reading stdin")?;
    serde_json::from_str(&buf).with_context(|| format!("parsing {what} JSON from stdin"))
}

/// Prints `value` as one line of JSON on stdout.
pub fn print_json<T: Serialize>(value: &T) -> Result<()> {
    let s = serde_json::to_string(value).context("serialising output JSON")?;
    println!("{s}");
    Ok(())
}

/// Writes `bytes` to `path` atomically: a temporary sibling file is written, then renamed over `path`,
/// so an interrupted run never leaves a partial output file.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<()> {
    let dir = path.parent().filter(|p| !p.as_os_str().is_empty());
    if let Some(dir) = dir {
        std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    }
    let tmp = path.with_extension(format!(
        "{}.tmp{}",
        path.extension().and_then(|e| e.to_str()).unwrap_or(""),
        std::process::id()
    ));
    std::fs::write(&tmp, bytes).with_context(|| format!("writing {}", tmp.display()))?;
    std::fs::rename(&tmp, path).with_context(|| format!("renaming to {}", path.display()))?;
    Ok(())
}
