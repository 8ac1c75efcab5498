//! The crate's error type.

/// Errors of the Push-T simulator: invalid parameters or inputs, and I/O of rendered output.
#[derive(Debug, thiserror::Error)]
pub enum SimError {
    /// A parameter is outside its valid range.
    #[error("invalid parameter `{name}` = {value}: {reason}")]
    InvalidParam {
        /// Parameter name.
        name: &'static str,
        /// The offending value, formatted.
        value: String,
        /// What is expected.
        reason: &'static str,
    },
    /// An input number is NaN or infinite.
    #[error("{what}[{index}] must be finite, got {value}")]
    NonFinite {
        /// Which input (e.g. `action`, `state`).
        what: &'static str,
        /// Index of the number inside that input.
        index: usize,
        /// The value.
        value: f64,
    },
    /// An input has the wrong number of elements.
    #[error("{what} must have {expected} numbers, got {got}")]
    WrongLength {
        /// Which input.
        what: &'static str,
        /// Expected length.
        expected: usize,
        /// Actual length.
        got: usize,
    },
    /// A field of a request (e.g. `sim rollout`'s JSON) is wrong: the field as the request spells it.
    #[error("{field} {reason}")]
    Input {
        /// The field, with its index (`actions[3]`).
        field: String,
        /// What is wrong.
        reason: String,
    },
    /// Encoding an image or animation failed.
    #[error("encoding {what}: {reason}")]
    Encode {
        /// What was being encoded (`PNG`, `GIF`).
        what: &'static str,
        /// The encoder's message.
        reason: String,
    },
    /// Reading or writing a file failed.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: String,
        /// The underlying error.
        #[source]
        source: std::io::Error,
    },
}

/// Result with [`SimError`].
pub type Result<T> = std::result::Result<T, SimError>;

/// Checks that every number of `values` is finite, naming `what` and the index otherwise.
pub(crate) fn check_finite(what: &'static str, values: &[f64]) -> Result<()> {
    match values.iter().position(|v| !v.is_finite()) {
        Some(index) => Err(SimError::NonFinite {
            what,
            index,
            value: values[index],
        }),
        None => Ok(()),
    }
}
