//! [`tvd`]: the total variation distance `TVD(P, Q) = ½ Σ_i |P_i − Q_i|` (paper §3, first equation).
//!
//! For probability vectors it lies in `[0, 1]` (up to one rounding; [`crate::Histogram::tvd`] is exact from
//! counts): 0 for identical distributions, 1 for disjoint supports.
//! It is symmetric and satisfies the triangle inequality (it is half the ℓ1 distance).
//!
//! ```
//! assert_eq!(tvd::tvd(&[0.5, 0.5, 0.0], &[0.0, 0.5, 0.5]), 0.5);
//! assert_eq!(tvd::tvd(&[1.0, 0.0], &[0.0, 1.0]), 1.0);
//! ```

/// `½ Σ_i |p_i − q_i|` for two vectors of the same length (probability vectors, e.g. from
/// [`crate::Histogram::to_probabilities`]). Panics if the lengths differ.
#[track_caller]
pub fn tvd(p: &[f64], q: &[f64]) -> f64 {
    assert_eq!(p.len(), q.len(), "TVD of vectors of different lengths");
    0.5 * p.iter().zip(q).map(|(a, b)| (a - b).abs()).sum::<f64>()
}
