//! The error type of the `eval` crate.

use std::path::{Path, PathBuf};

/// Everything that can go wrong while evaluating, storing or reporting.
#[derive(Debug, thiserror::Error)]
pub enum EvalError {
    /// A configuration field is invalid; the message names it.
    #[error("invalid evaluation config: {0}")]
    Config(String),
    /// A file could not be read or written.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The cause.
        source: std::io::Error,
    },
    /// The results store is inconsistent.
    #[error("results store {path}: {msg}")]
    Store {
        /// The store file.
        path: PathBuf,
        /// What is wrong.
        msg: String,
    },
    /// Plotting failed.
    #[error("plotting {path}: {msg}")]
    Plot {
        /// The figure file.
        path: PathBuf,
        /// What failed.
        msg: String,
    },
    /// A SLURM command (`sbatch`, `squeue`, `scontrol`) failed or answered something unexpected; the
    /// message names the command.
    #[error("slurm: {0}")]
    Slurm(String),
}

impl EvalError {
    /// An I/O error on `path`.
    pub fn io(path: &Path, source: std::io::Error) -> Self {
        Self::Io {
            path: path.to_path_buf(),
            source,
        }
    }
}

/// Result with [`EvalError`].
pub type Result<T> = std::result::Result<T, EvalError>;
