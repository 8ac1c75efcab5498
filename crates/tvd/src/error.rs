//! The one error type of the `tvd` crate.

/// Everything that can go wrong when building grids, histograms or TVD estimates.
///
/// Every variant names the offending field or value, so a message can be shown to a user as is.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum Error {
    /// The number of bins per axis is zero.
    #[error("bins must be >= 1, got {0}")]
    InvalidBins(usize),
    /// The number of bins per axis is so large that the b x b grid would not fit in memory.
    #[error("bins must be <= {max}, got {bins} (a b x b grid of {bins}^2 bins is too large)")]
    TooManyBins {
        /// The requested bins per axis.
        bins: usize,
        /// The largest accepted value.
        max: usize,
    },
    /// The bounds of one axis are not finite or are empty (`lo >= hi`).
    #[error("bounds of axis {axis} must be finite with lo < hi, got [{lo}, {hi}]")]
    InvalidBounds {
        /// 0 for x, 1 for y.
        axis: usize,
        /// Lower bound given.
        lo: f64,
        /// Upper bound given.
        hi: f64,
    },
    /// The decay factor of the TVD weights is outside `(0, 1]`.
    #[error("gamma must be a finite number in (0, 1], got {0}")]
    InvalidGamma(f64),
    /// The sliding window length CQ is zero.
    #[error("window (CQ) must be >= 1, got {0}")]
    InvalidWindow(usize),
    /// The action horizon is outside `1..=PH`.
    #[error("ah must be in 1..={ph} (the prediction horizon), got {ah}")]
    InvalidAh {
        /// Action horizon given.
        ah: usize,
        /// Prediction horizon of the sample set.
        ph: usize,
    },
    /// Two sample sets that must be compared step by step have different prediction horizons.
    #[error("{what} has PH = {got}, expected PH = {expected} (the current sample set's)")]
    PhMismatch {
        /// Which set is wrong, e.g. "previous sample set 1".
        what: &'static str,
        /// PH of the current set.
        expected: usize,
        /// PH of the offending set.
        got: usize,
    },
    /// A histogram or estimator was given no points.
    #[error("{0}: a histogram needs at least one point, got an empty sample set")]
    EmptySamples(&'static str),
    /// A point has a NaN or infinite coordinate.
    #[error("point {index} = ({x}, {y}) is not finite")]
    NonFinitePoint {
        /// Index of the point (the chunk index when filling from a sample set).
        index: usize,
        /// Its x coordinate.
        x: f32,
        /// Its y coordinate.
        y: f32,
    },
    /// A chunk view was given a buffer whose length is not `n * ph`.
    #[error("sample buffer of {len} points does not hold n = {n} chunks of ph = {ph} steps")]
    ChunkShape {
        /// Points in the buffer.
        len: usize,
        /// Chunks requested.
        n: usize,
        /// Steps per chunk requested.
        ph: usize,
    },
    /// A chunk view was asked for chunks of zero steps.
    #[error("ph (steps per chunk) must be >= 1, got 0")]
    ZeroHorizon,
    /// A flat `f32` buffer has an odd length, so it is not a list of 2-D points.
    #[error("flat sample buffer has odd length {0}; expected (x, y) pairs")]
    OddFlatLength(usize),
}

/// `Result` with this crate's [`Error`].
pub type Result<T> = std::result::Result<T, Error>;
