//! Deterministic random streams: one `ChaCha8Rng` per `(seed, purpose, a, b)`.
//!
//! Training never threads one generator through the step loop. Every consumer derives its own stream
//! from the run seed, a [`Purpose`] and up to two indices (step, shard, epoch...). Results therefore do
//! not depend on the number of threads or on the order in which shards run, and a resumed run draws
//! exactly what the uninterrupted run would have drawn.

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

/// What a random stream is used for (part of its derivation key).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[repr(u64)]
pub enum Purpose {
    /// Train/validation split of the episodes.
    Split = 1,
    /// Weight initialisation.
    Init = 2,
    /// Phase-1 batch order (one permutation per epoch).
    Phase1Batches = 3,
    /// Phase-2 batch order (one permutation per epoch).
    Phase2Batches = 4,
    /// Code sampling and dropout inside a phase-2 shard.
    Phase2Shard = 5,
    /// Code sampling for the validation loss.
    Validation = 6,
    /// Observation augmentation of a phase-2 shard.
    Augment = 7,
}

/// The SplitMix64 finaliser: a bijective 64-bit mixer, so distinct keys give distinct seeds. The one
/// stream-derivation mixer of the workspace (`eval`'s evaluation streams use it too).
pub fn splitmix64(mut z: u64) -> u64 {
    z = z.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// The generator for `(seed, purpose, a, b)`.
pub fn stream(seed: u64, purpose: Purpose, a: u64, b: u64) -> ChaCha8Rng {
    let mut key = [0u8; 32];
    let parts = [
        splitmix64(seed),
        splitmix64(seed ^ splitmix64(purpose as u64)),
        splitmix64(a ^ splitmix64(purpose as u64 + 17)),
        splitmix64(b ^ splitmix64(a)),
    ];
    for (i, p) in parts.iter().enumerate() {
        key[i * 8..i * 8 + 8].copy_from_slice(&p.to_le_bytes());
    }
    ChaCha8Rng::from_seed(key)
}

/// A standard normal draw (Box-Muller on two `f64` uniforms).
pub fn normal<R: rand::Rng + ?Sized>(rng: &mut R) -> f64 {
    use rand::RngExt;
    let u1: f64 = 1.0 - rng.random::<f64>(); // (0, 1]
    let u2: f64 = rng.random::<f64>();
    (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::RngExt;

    #[test]
    fn streams_are_reproducible_and_distinct() {
        let a: u64 = stream(1, Purpose::Init, 0, 0).random();
        let b: u64 = stream(1, Purpose::Init, 0, 0).random();
        let c: u64 = stream(1, Purpose::Init, 0, 1).random();
        let d: u64 = stream(1, Purpose::Split, 0, 0).random();
        let e: u64 = stream(2, Purpose::Init, 0, 0).random();
        assert_eq!(a, b);
        assert!(a != c && a != d && a != e && c != d);
    }

    #[test]
    fn normal_draws_have_unit_variance() {
        let mut rng = stream(7, Purpose::Init, 0, 0);
        let n = 20_000;
        let xs: Vec<f64> = (0..n).map(|_| normal(&mut rng)).collect();
        let mean = xs.iter().sum::<f64>() / n as f64;
        let var = xs.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / n as f64;
        assert!(mean.abs() < 0.03, "{mean}");
        assert!((var - 1.0).abs() < 0.05, "{var}");
    }
}
