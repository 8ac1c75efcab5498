//! Errors of the dataset reader and writer; every variant names the array (or file) at fault.

use std::path::PathBuf;

/// What went wrong while reading, validating or writing a Push-T zarr dataset.
#[derive(Debug, thiserror::Error)]
pub enum DatasetError {
    /// A filesystem operation failed.
    #[error("{what} {}: {source}", path.display())]
    Io {
        /// What was being done (e.g. "creating directory").
        what: &'static str,
        /// The path it was done to.
        path: PathBuf,
        /// The operating-system error.
        #[source]
        source: std::io::Error,
    },
    /// The path is not a zarr directory.
    #[error("{} is not a zarr dataset: {reason}", path.display())]
    NotADataset {
        /// The path given.
        path: PathBuf,
        /// Why it was rejected.
        reason: String,
    },
    /// The target of a write already exists (use the replacing writer to overwrite a dataset).
    #[error("{} already exists; refusing to overwrite it", path.display())]
    Exists {
        /// The existing path.
        path: PathBuf,
    },
    /// A required array has no `.zarray` (or `zarr.json`) metadata.
    #[error("missing array `{array}` in {}", path.display())]
    MissingArray {
        /// Array path inside the dataset, e.g. `data/state`.
        array: String,
        /// The dataset path.
        path: PathBuf,
    },
    /// The array metadata could not be parsed or is unsupported.
    #[error("array `{array}`: invalid metadata: {message}")]
    Metadata {
        /// Array path inside the dataset.
        array: String,
        /// zarrs' description of the problem.
        message: String,
    },
    /// The array has an unexpected element type.
    #[error("array `{array}` has data type {found}, expected {expected}")]
    Dtype {
        /// Array path inside the dataset.
        array: String,
        /// The layout's data type.
        expected: &'static str,
        /// The data type found in the file.
        found: String,
    },
    /// The array has an unexpected shape.
    #[error("array `{array}` has shape {}, expected {expected}", shape_text(found))]
    Shape {
        /// Array path inside the dataset.
        array: String,
        /// The layout's shape, e.g. `(T, 5)`.
        expected: &'static str,
        /// The shape found.
        found: Vec<u64>,
    },
    /// A chunk file of an array is absent (a damaged copy: no Push-T writer omits these chunks).
    #[error("array `{array}`: chunk {chunk:?} is missing (file `{key}`)")]
    MissingChunk {
        /// Array path inside the dataset.
        array: String,
        /// Chunk grid indices.
        chunk: Vec<u64>,
        /// The store key of the chunk.
        key: String,
    },
    /// Decoding or encoding chunk data failed (e.g. a truncated chunk file).
    #[error("array `{array}`: {message}")]
    Codec {
        /// Array path inside the dataset.
        array: String,
        /// zarrs' description of the problem.
        message: String,
    },
    /// `meta/episode_ends` is inconsistent.
    #[error("array `meta/episode_ends`: {reason}")]
    EpisodeEnds {
        /// What is wrong, with the offending index and value.
        reason: String,
    },
    /// An array's number of rows differs from the number of steps given by `meta/episode_ends`.
    #[error("array `{array}` has {rows} rows but meta/episode_ends ends at step {steps}")]
    Length {
        /// Array path inside the dataset.
        array: String,
        /// Rows in the array.
        rows: usize,
        /// Last episode end.
        steps: usize,
    },
    /// An optional array is present for some episodes and absent for others.
    #[error("array `{array}`: {reason}")]
    Inconsistent {
        /// Array path inside the dataset.
        array: String,
        /// What is inconsistent.
        reason: String,
    },
    /// An array's metadata claims more than a dataset may hold ([`super::MAX_ARRAY_BYTES`],
    /// [`super::MAX_CHUNKS`]); refused before anything is allocated.
    #[error("array `{array}` is too large to read: {reason}")]
    TooLarge {
        /// Array path inside the dataset.
        array: String,
        /// The size claimed and the limit.
        reason: String,
    },
    /// A value is NaN or infinite.
    #[error("array `{array}` has a non-finite value at row {row}")]
    NonFinite {
        /// Array path inside the dataset.
        array: String,
        /// First offending row.
        row: usize,
    },
}

/// A shape as numpy prints it: `(122, 4)`, `(3,)`.
pub(crate) fn shape_text(v: &[u64]) -> String {
    match v {
        [x] => format!("({x},)"),
        _ => {
            let s: Vec<String> = v.iter().map(u64::to_string).collect();
            format!("({})", s.join(", "))
        }
    }
}

/// Result alias of the dataset module.
pub type Result<T> = std::result::Result<T, DatasetError>;

/// Builds the `Io` variant from a closure-free call site.
pub(crate) fn io_err(
    what: &'static str,
    path: impl Into<PathBuf>,
) -> impl FnOnce(std::io::Error) -> DatasetError {
    let path = path.into();
    move |source| DatasetError::Io { what, path, source }
}
