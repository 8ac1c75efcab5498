//! Rust errors → Python exceptions: invalid values are `ValueError`s carrying the crate's message.

use pyo3::PyErr;
use pyo3::exceptions::PyValueError;

/// A `ValueError` with the `Display` message of a crate error.
pub fn value_error(e: impl std::fmt::Display) -> PyErr {
    PyValueError::new_err(e.to_string())
}
