//! Deterministic random streams derived from (seed, episode, purpose), and per-draw generators keyed
//! by (seed, episode, purpose, index).
//!
//! Every random draw of an evaluation comes from a `ChaCha8Rng` keyed by the evaluation seed and the
//! episode index, with a separate ChaCha *stream* per purpose, so results never depend on which thread
//! runs an episode or in which order. [`keyed`] goes one step further for the action noise: a fresh
//! generator per draw index, so draw j is a function of (seed, episode, j) alone, whatever was drawn
//! before it (common random numbers across selectors, [`crate::rollouts::noise`]).
//!
//! ```
//! use eval::rollouts::rng::{stream, EvalPurpose};
//! use rand::RngExt;
//! let a: u64 = stream(1, 7, EvalPurpose::StrongSamples).random();
//! let b: u64 = stream(1, 7, EvalPurpose::StrongSamples).random();
//! let c: u64 = stream(1, 7, EvalPurpose::Noise).random();
//! assert_eq!(a, b);
//! assert_ne!(a, c);
//! let d: u64 = eval::rollouts::rng::keyed(1, 7, EvalPurpose::Noise, 3).random();
//! assert_eq!(d, eval::rollouts::rng::keyed(1, 7, EvalPurpose::Noise, 3).random::<u64>());
//! assert_ne!(d, eval::rollouts::rng::keyed(1, 7, EvalPurpose::Noise, 4).random::<u64>());
//! ```

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use vqbet::rng::splitmix64;

/// What a stream is used for; each purpose gets its own ChaCha stream id.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum EvalPurpose {
    /// Code sampling of the strong policy.
    StrongSamples = 1,
    /// Code sampling of the weak policy.
    WeakSamples = 2,
    /// Action noise.
    Noise = 3,
    /// Random tie-breaking or other selector randomness.
    Selector = 4,
    /// Bootstrap resampling in reports.
    Bootstrap = 5,
}

/// The stream for (`seed`, `episode`, `purpose`).
pub fn stream(seed: u64, episode: u64, purpose: EvalPurpose) -> ChaCha8Rng {
    // SplitMix64 spreads (seed, episode) over the 64-bit key space.
    let mut rng = ChaCha8Rng::seed_from_u64(splitmix64(splitmix64(seed) ^ episode));
    rng.set_stream(purpose as u64);
    rng
}

/// A fresh generator for draw `index` of (`seed`, `episode`, `purpose`). The four values are the
/// 256-bit ChaCha key itself (little-endian words), so distinct tuples never share a key.
pub fn keyed(seed: u64, episode: u64, purpose: EvalPurpose, index: u64) -> ChaCha8Rng {
    let mut key = [0u8; 32];
    for (w, v) in key
        .chunks_exact_mut(8)
        .zip([seed, episode, purpose as u64, index])
    {
        w.copy_from_slice(&v.to_le_bytes());
    }
    ChaCha8Rng::from_seed(key)
}
