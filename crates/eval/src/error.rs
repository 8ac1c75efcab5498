//! The error type of the `eval` crate.

use std::path::{Path, PathBuf};

/// Everything that can go wrong while evaluating, storing or reporting.
#[derive(Debug, thiserror::Error)]
pub enum EvalError {
    /// A parameter the user gave is invalid; `field` names it as the configuration spells it (e.g.
    /// `eval.rollout.ah`, `protocol.test.episodes`, `shard`).
    #[error("{field}: {reason}")]
    Invalid {
        /// The field at fault, dotted from the configuration's root.
        field: String,
        /// What is wrong with its value.
        reason: String,
    },
    /// A request to the policy server is malformed; the message names the part at fault.
    #[error("request: {0}")]
    Request(String),
    /// Records do not fit the protocol (wrong stage's start states, a configuration missing a noise
    /// level, a tuned configuration without test episodes, unpaired episodes); the message says which.
    #[error("records: {0}")]
    Records(String),
    /// The expert's demonstrations cannot be used (none solved, too few to hold one out).
    #[error("demonstrations: {0}")]
    Demonstrations(String),
    /// An artifact a stage needs is missing (`--cached-only` runs never make them).
    #[error(
        "{what} missing at {path} (--cached-only runs only with cached demonstrations and checkpoints)"
    )]
    Missing {
        /// What is missing (`demonstrations`, `checkpoints`).
        what: &'static str,
        /// Where it was looked for.
        path: PathBuf,
    },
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
    /// A LeRobot VQ-BeT checkpoint folder could not be loaded or sampled (the `lerobot_vqbet` message
    /// names the file, field or tensor).
    #[error("LeRobot policy {}: {source}", path.display())]
    Lerobot {
        /// The checkpoint folder.
        path: PathBuf,
        /// The cause.
        source: lerobot_vqbet::Error,
    },
    /// A configuration file is not valid TOML for its schema.
    #[error("config TOML: {0}")]
    Toml(#[from] toml::de::Error),
    /// A file could not be read or written.
    #[error("{}: {source}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// The cause.
        source: std::io::Error,
    },
    /// The results store is inconsistent.
    #[error("results store {}: {msg}", path.display())]
    Store {
        /// The store file.
        path: PathBuf,
        /// What is wrong.
        msg: String,
    },
    /// Plotting failed.
    #[error("plotting {}: {msg}", path.display())]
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

    /// An invalid `field`, with the reason.
    pub fn invalid(field: impl Into<String>, reason: impl Into<String>) -> Self {
        Self::Invalid {
            field: field.into(),
            reason: reason.into(),
        }
    }

    /// The same error with `prefix.` put before an invalid field's name (nested parameter sets report
    /// their own field names; the caller knows where they sit in the configuration).
    pub fn within(self, prefix: &str) -> Self {
        match self {
            Self::Invalid { field, reason } => Self::Invalid {
                field: format!("{prefix}.{field}"),
                reason,
            },
            Self::Selector(e) => Self::invalid(prefix, e.to_string()),
            other => other,
        }
    }
}

/// Result with [`EvalError`].
pub type Result<T> = std::result::Result<T, EvalError>;
