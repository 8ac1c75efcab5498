//! `cargo xtask dataset`: zarr datasets in the diffusion_policy layout.

use std::io::Write;
use std::path::PathBuf;

use anyhow::{Context, Result};

use crate::io;

/// `dataset` subcommands.
#[derive(clap::Subcommand)]
pub enum DatasetCmd {
    /// Print a dataset's layout (arrays, shapes, dtypes, chunks, compressors), counts and statistics
    /// (episode lengths, per-column min/max/mean of state and action, action step sizes).
    ///
    /// Reads and validates the whole dataset: a damaged or inconsistent file is an error naming the
    /// array at fault.
    Inspect {
        /// The `.zarr` directory, e.g. `data/pusht/pusht_cchi_v7_replay.zarr`.
        path: PathBuf,
        /// Print one line of JSON instead of the human-readable summary.
        #[arg(long)]
        json: bool,
    },
}

/// Runs a `dataset` subcommand.
pub fn run(c: DatasetCmd) -> Result<()> {
    match c {
        DatasetCmd::Inspect { path, json } => {
            // The library's errors already name the path or the array at fault.
            let info = pusht_sim::dataset::inspect(&path)?;
            if json {
                return io::print_json(&info);
            }
            let mut out = std::io::stdout().lock();
            match write!(out, "{info}").and_then(|()| out.flush()) {
                // `inspect ... | head` closes the pipe early; that is not an error.
                Err(e) if e.kind() == std::io::ErrorKind::BrokenPipe => Ok(()),
                r => r.context("writing to stdout"),
            }
        }
    }
}
