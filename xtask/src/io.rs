//! Shared JSON input/output helpers for the subcommands.

use anyhow::{Context, Result};
use serde::{Serialize, de::DeserializeOwned};
use std::io::Read;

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
