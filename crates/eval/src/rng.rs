//! Deterministic random streams derived from (seed, episode, purpose).
//!
//! Every random draw of an evaluation comes from a `ChaCha8Rng` keyed by the evaluation seed and the
//! episode index, with a separate ChaCha *stream* per purpose, so results never depend on which thread
//! runs an episode or in which order.
//!
//! ```
//! use eval::rng::{stream, Purpose};
//! use rand::RngExt;
//! let a: u64 = stream(1, 7, Purpose::StrongSamples).random();
//! let b: u64 = stream(1, 7, Purpose::StrongSamples).random();
//! let c: u64 = stream(1, 7, Purpose::Noise).random();
//! assert_eq!(a, b);
//! assert_ne!(a, c);
//! ```

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

/// What a stream is used for; each purpose gets its own ChaCha stream id.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Purpose {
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

/// SplitMix64 finaliser: spreads (seed, episode) over the 64-bit key space.
fn mix(mut z: u64) -> u64 {
    z = z.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// The stream for (`seed`, `episode`, `purpose`).
pub fn stream(seed: u64, episode: u64, purpose: Purpose) -> ChaCha8Rng {
    let mut rng = ChaCha8Rng::seed_from_u64(mix(mix(seed) ^ episode));
    rng.set_stream(purpose as u64);
    rng
}
