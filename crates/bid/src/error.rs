//! The one error type of the `bid` crate.

/// Everything that can go wrong when checking parameters or scoring candidates.
///
/// Each variant names the offending field (as spelled in [`crate::Params`] and the `bid score` JSON
/// schema) and value, so a message can be shown to a user as is.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum Error {
    /// An error of the `tvd` crate: its parameters (γ, b, bounds, CQ), histograms, estimators.
    #[error(transparent)]
    Tvd(#[from] tvd::Error),
    /// `decay` (ρ of backward coherence) outside `(0, 1]`.
    #[error("decay (ρ) must be a finite number in (0, 1], got {0}")]
    InvalidDecay(f64),
    /// `s` (TVD sharpness) negative or not finite.
    #[error("s (TVD sharpness) must be a finite number >= 0, got {0}")]
    InvalidS(f64),
    /// `sigma` (fixed BID mix) outside `[0, 1]`.
    #[error("sigma (fixed mix of the bid selector) must be in [0, 1], got {0}")]
    InvalidSigma(f64),
    /// `knn` is zero.
    #[error("knn must be \"all\", \"half\" or an integer >= 1, got {0}")]
    InvalidKnn(usize),
    /// Unknown selector name.
    #[error("unknown selector {name:?}; valid names: {}", crate::SelectorKind::NAMES.join(", "))]
    UnknownSelector {
        /// Name given.
        name: String,
    },
    /// Unknown distance name.
    #[error("unknown distance {name:?}; valid names: euclidean, cosine")]
    UnknownDistance {
        /// Name given.
        name: String,
    },
    /// `ah` outside `1..=PH`.
    #[error("ah (action horizon) must be in 1..={ph} (PH, the chunk length), got {ah}")]
    InvalidAh {
        /// Value given.
        ah: i64,
        /// Prediction horizon (`0` when not known yet: only `ah >= 1` is checked then).
        ph: usize,
    },
    /// Sliding Window BID is defined for AH = 1 only (paper §3).
    #[error("sw-bid is defined for ah = 1 only (paper §3, Sliding Window BID), got ah = {0}")]
    SlidingWindowAh(usize),
    /// ACT's temporal ensembling needs a chunk at every step, i.e. AH = 1.
    #[error(
        "temporal-ensemble is defined for ah = 1 only (ACT ensembles a new chunk at every step), got ah = {0}"
    )]
    EnsembleAh(usize),
    /// The candidate set is empty.
    #[error("candidates: the candidate set is empty (need N >= 1 chunks)")]
    NoCandidates,
    /// A set of chunks whose PH differs from the candidates'.
    #[error("{field}: chunks have PH = {got} but candidates have PH = {expected}")]
    PhMismatch {
        /// Field, e.g. `weak` or `previous_samples[2]`.
        field: String,
        /// Candidates' PH.
        expected: usize,
        /// PH of the offending set.
        got: usize,
    },
    /// The prior does not have `PH − AH` steps.
    #[error("prior: has {got} steps, expected PH - AH = {expected}")]
    PriorLength {
        /// `PH − AH`.
        expected: usize,
        /// Steps given.
        got: usize,
    },
    /// A NaN or infinite coordinate.
    #[error("{field}: coordinate is not finite")]
    NonFinite {
        /// Path of the offending action, e.g. `candidates[3][1]`.
        field: String,
    },
    /// An inconsistently shaped (ragged) array in a request.
    #[error("{field}: {problem}")]
    Shape {
        /// Path of the offending array, e.g. `candidates[2]`.
        field: String,
        /// What is wrong with it.
        problem: String,
    },
    /// `bid-reference` pairs candidate i with weak sample i, so both sets must have N chunks.
    #[error(
        "weak: bid-reference pairs candidate i with weak sample i (official code), so it needs as many weak samples as candidates: got {weak} weak for {candidates} candidates"
    )]
    ReferenceWeakCount {
        /// Candidates N.
        candidates: usize,
        /// Weak samples M.
        weak: usize,
    },
    /// `m` (temporal-ensemble weight rate) negative or not finite.
    #[error(
        "m (temporal-ensemble weight rate, w_i = exp(-m·i)) must be a finite number >= 0, got {0}"
    )]
    InvalidEnsembleRate(f64),
    /// `beta` (EMA weight of the prior) outside `[0, 1]`.
    #[error("beta (EMA weight of the prior) must be in [0, 1], got {0}")]
    InvalidEmaBeta(f64),
    /// A chunk whose length differs from the PH the smoother was built for.
    #[error("{field}: has {got} steps, expected PH = {expected}")]
    ChunkLength {
        /// Field, e.g. `chunk`.
        field: String,
        /// The PH given at construction.
        expected: usize,
        /// Steps given.
        got: usize,
    },
    /// A loss came out NaN (coordinates so large that distances overflow).
    #[error(
        "candidates[{index}]: its loss is not finite (coordinates too large for f32 distances?)"
    )]
    NonFiniteLoss {
        /// Candidate index.
        index: usize,
    },
}

/// `Result` with this crate's [`Error`].
pub type Result<T> = std::result::Result<T, Error>;
