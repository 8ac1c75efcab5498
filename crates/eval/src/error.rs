//! The error type of the `eval` crate.

use std::path::{Path, PathBuf};

/// Everything that can go wrong while evaluating, storing or reporting.
#[derive(Debug, thiserror::Error)]
pub enum EvalError {
    /// A configuration field is invalid; the message names it.
    #[error("invalid evaluation config: {0}")]
    Config(String),
    /// A selector, its parameters or its candidate chunks were rejected (the `bid` crate).
    #[error("selector: {0}")]
    Selector(#[from] bid::Error),
    /// Candidate chunks or TVD settings were rejected (the `tvd` crate).
    #[error("TVD: {0}")]
    Tvd(#[from] tvd::Error),
    /// The simulator rejected its parameters or failed during a rollout (the `pusht-sim` crate).
    #[error("simulator: {0}")]
    Sim(#[from] pusht_sim::SimError),
    /// A demonstrations dataset could not be read or used.
    #[error("dataset: {0}")]
    Dataset(#[from] pusht_sim::dataset::DatasetError),
    /// The policy failed while sampling, or its inputs were rejected (the `vqbet` crate).
    #[error("policy: {0}")]
    Policy(#[from] vqbet::Error),
    /// A checkpoint could not be loaded (the `vqbet` message names the file; `path` keeps it for callers).
    #[error("{source}")]
    Checkpoint {
        /// The checkpoint file.
        path: PathBuf,
        /// The cause.
        source: vqbet::Error,
    },
    /// A configuration file is not valid TOML for its schema.
    #[error("config TOML: {0}")]
    Toml(#[from] toml::de::Error),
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
