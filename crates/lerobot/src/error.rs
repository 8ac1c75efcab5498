//! The one error type of the crate.
//!
//! A checkpoint folder is user input: every problem with it (a missing file, an unsupported
//! configuration value, a missing, unexpected or misshapen tensor) is a variant that names the file,
//! field or tensor. Kernels assert shapes, because a mismatch there is a programming error.

use std::path::PathBuf;

/// Everything that can go wrong in `lerobot-vqbet`.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// A file of the checkpoint folder cannot be read or written.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The operating system's error.
        source: std::io::Error,
    },
    /// A JSON file is not valid JSON.
    #[error("{path}: not valid JSON: {message}")]
    Json {
        /// The file.
        path: PathBuf,
        /// The parser's message.
        message: String,
    },
    /// A configuration value is missing, of the wrong type, or one this implementation does not support.
    #[error("{path}: field `{field}`: {message}")]
    Config {
        /// The configuration file.
        path: PathBuf,
        /// The field as the file spells it.
        field: String,
        /// What is wrong and what is supported.
        message: String,
    },
    /// A tensor file is corrupt, or a tensor is missing, unexpected, of the wrong shape or type.
    #[error("{path}: tensor `{tensor}`: {message}")]
    Tensor {
        /// The safetensors file.
        path: PathBuf,
        /// The tensor's name in the file.
        tensor: String,
        /// What is wrong.
        message: String,
    },
    /// Bad arguments to an inference call (frame size, sample count, temperature...).
    #[error("invalid argument `{name}`: {message}")]
    Argument {
        /// The argument.
        name: &'static str,
        /// What is wrong and what is allowed.
        message: String,
    },
}

impl Error {
    pub(crate) fn config(path: &std::path::Path, field: &str, message: impl Into<String>) -> Error {
        Error::Config {
            path: path.to_path_buf(),
            field: field.to_string(),
            message: message.into(),
        }
    }

    pub(crate) fn tensor(
        path: &std::path::Path,
        tensor: &str,
        message: impl Into<String>,
    ) -> Error {
        Error::Tensor {
            path: path.to_path_buf(),
            tensor: tensor.to_string(),
            message: message.into(),
        }
    }

    pub(crate) fn argument(name: &'static str, message: impl Into<String>) -> Error {
        Error::Argument {
            name,
            message: message.into(),
        }
    }

    pub(crate) fn io(path: &std::path::Path, source: std::io::Error) -> Error {
        Error::Io {
            path: path.to_path_buf(),
            source,
        }
    }
}

/// The crate's result type.
pub type Result<T> = std::result::Result<T, Error>;
