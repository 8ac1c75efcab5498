//! The one error type of the crate.
//!
//! User input (configuration files, demonstrations, checkpoints, inference arguments) never reaches an
//! `assert!`: it is checked at the edge and rejected with a variant that names the offending field,
//! tensor or file. Kernels assert shapes, because a mismatch there is a programming error.

use std::path::PathBuf;

/// Everything that can go wrong in `vqbet`.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// A configuration value is out of range or inconsistent with another one.
    #[error("invalid config field `{field}`: {message}")]
    Config {
        /// Dotted field path, e.g. `gpt.n_head`.
        field: String,
        /// What is wrong and what is allowed.
        message: String,
    },
    /// A TOML configuration could not be parsed (unknown or missing field, wrong type).
    #[error("cannot parse config {origin}: {message}")]
    ConfigParse {
        /// File name or `<string>`.
        origin: String,
        /// The parser's message (names the field and line).
        message: String,
    },
    /// The demonstrations are inconsistent or unusable.
    #[error("invalid demonstrations: {0}")]
    Data(String),
    /// A checkpoint file is corrupt, of another model, or does not match the expected layout.
    #[error("checkpoint {path}: {message}")]
    Checkpoint {
        /// The file.
        path: PathBuf,
        /// What is wrong (missing tensor, shape mismatch, bad metadata...).
        message: String,
    },
    /// Bad arguments to an inference or training call.
    #[error("invalid argument `{name}`: {message}")]
    Argument {
        /// Argument name.
        name: &'static str,
        /// What is wrong.
        message: String,
    },
    /// A run folder cannot be resumed (config or data differ from the interrupted run).
    #[error("cannot resume run in {path}: {message}")]
    Resume {
        /// The run folder.
        path: PathBuf,
        /// Why.
        message: String,
    },
    /// Training diverged (a non-finite loss or gradient).
    #[error("training diverged at phase {phase} step {step}: {message}")]
    Diverged {
        /// 1 (RVQ) or 2 (GPT).
        phase: u8,
        /// Step index.
        step: usize,
        /// What became non-finite.
        message: String,
    },
    /// File-system error with the path involved.
    #[error("{action} {path}: {source}")]
    Io {
        /// What was being done ("reading", "writing", ...).
        action: &'static str,
        /// The path.
        path: PathBuf,
        /// The underlying error.
        source: std::io::Error,
    },
}

/// `Result` with [`Error`].
pub type Result<T> = std::result::Result<T, Error>;

impl Error {
    pub(crate) fn config(field: impl Into<String>, message: impl Into<String>) -> Error {
        Error::Config {
            field: field.into(),
            message: message.into(),
        }
    }
    pub(crate) fn ckpt(path: &std::path::Path, message: impl Into<String>) -> Error {
        Error::Checkpoint {
            path: path.to_path_buf(),
            message: message.into(),
        }
    }
    pub(crate) fn io(
        action: &'static str,
        path: &std::path::Path,
        source: std::io::Error,
    ) -> Error {
        Error::Io {
            action,
            path: path.to_path_buf(),
            source,
        }
    }
    pub(crate) fn arg(name: &'static str, message: impl Into<String>) -> Error {
        Error::Argument {
            name,
            message: message.into(),
        }
    }
}
