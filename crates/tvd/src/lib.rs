//! Total variation distance between the action distributions of consecutive chunk predictions (TV-BID).
//!
//! A chunked policy samples N action chunks of PH 2-D actions per decision ([`Chunks`]). For each
//! timestep, the N actions predicted for it are binned on a fixed b x b [`Grid`] (default bounds
//! `[0, 512]²`, the pixel space of Push-T) into a [`Histogram`], a probability vector on Δ^{b²}.
//! Paper (Khan & Tanimura, "Test-Time Stochasticity Estimation for Adaptive Action Chunk Selection") §3:
//!
//! * [`tvd`]: `TVD(P, Q) = ½ Σ_i |P_i − Q_i|`, in `[0, 1]`, symmetric (exact from counts in [`Histogram::tvd`]);
//! * [`Estimator::pairwise`] (TV-BID): per-step TVDs over the PH − AH timesteps two consecutive decisions
//!   share, averaged with `ρ_x = γ^x / Σ_j γ^j`;
//! * [`Estimator::sliding_window`] (Sliding Window BID, AH = 1): the current step against the predictions
//!   of the last `K = min(CQ, PH − 1, available)` sets, averaged with `ρ_k = γ^k / Σ_j γ^j`;
//! * [`sigma`]: the mixing coefficient `σ = tanh(s · TVD̄)`;
//! * [`PairwiseTracker`] / [`WindowTracker`]: the same estimators remembering past sets in a [`History`].
//!
//! Conventions (the paper leaves them open): the bin of coordinate x is `floor((x − lo)/(hi − lo)·b)`
//! clamped to `[0, b − 1]`, so out-of-bounds points fall into the edge bins and NaN/inf points are errors;
//! γ (paper: "a decay factor", no value given) is a parameter, 0.9 by convention in the `bid` crate;
//! "no overlap" (first decision, PH = AH) is reported as [`Estimate::NoOverlap`], never as 0.
//!
//! ```
//! use tvd::{Chunks, Estimator, Grid};
//! // N = 2 chunks of PH = 2 steps drawn at t and t + 1 (AH = 1): they share one timestep.
//! let prev = [[0.0, 0.0], [10.0, 10.0], [0.0, 0.0], [10.0, 10.0]];
//! let curr = [[10.0, 10.0], [20.0, 20.0], [400.0, 400.0], [400.0, 400.0]];
//! let mut est = Estimator::new(Grid::pusht(12).unwrap(), 0.9).unwrap();
//! let e = est
//!     .pairwise(Some(Chunks::new(&prev, 2, 2).unwrap()), Chunks::new(&curr, 2, 2).unwrap(), 1)
//!     .unwrap();
//! assert_eq!(e.mean(), Some(0.5)); // one of the two predictions for t + 1 moved to another bin
//! assert!((tvd::sigma(1.0, 0.5) - 0.5f64.tanh()).abs() < 1e-15);
//! ```
//!
//! Buffers are reused: filling a histogram or running an estimator does not allocate once its buffers
//! have grown to the problem size. Everything is deterministic (no randomness, fixed summation order).

mod chunks;
mod divergence;
mod error;
mod estimator;
mod grid;
mod histogram;
mod history;
mod mixing;
mod tracker;
mod weights;

pub use chunks::Chunks;
pub use divergence::tvd;
pub use error::{Error, Result};
pub use estimator::{Estimate, Estimator, NoOverlap, Overlap, check_window};
pub use grid::{Grid, MAX_BINS, PUSHT_HI, PUSHT_LO};
pub use histogram::Histogram;
pub use history::{History, PastSamples};
pub use mixing::sigma;
pub use tracker::{PairwiseTracker, WindowTracker};
pub use weights::{check_gamma, decay_weights};

/// The README's usage snippet, compiled and run as a doctest.
#[cfg(doctest)]
#[doc = include_str!("../README.md")]
pub struct ReadmeDoctests;
