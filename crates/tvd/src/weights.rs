//! [`decay_weights`]: the normalised exponential weights `ρ_x = γ^x / Σ_{j=1}^{K} γ^j` (paper §3).
//!
//! TV-BID averages its per-step TVDs with `ρ_x` for `x = 1..=PH−AH`; Sliding Window BID averages its
//! per-lag TVDs with `ρ_k` for `k = 1..=K`. `γ ∈ (0, 1]` emphasises the first terms (γ = 1: plain mean).
//! The paper gives no value for γ; this crate's callers default to 0.9.
//!
//! ```
//! let mut w = [0.0; 2];
//! tvd::decay_weights(0.5, &mut w).unwrap();
//! // γ = 0.5, K = 2: (0.5, 0.25) / 0.75
//! assert!((w[0] - 2.0 / 3.0).abs() < 1e-15 && (w[1] - 1.0 / 3.0).abs() < 1e-15);
//! ```

use crate::{Error, Result};

/// Checks that `gamma` is a finite number in `(0, 1]`.
pub fn check_gamma(gamma: f64) -> Result<()> {
    if gamma.is_finite() && gamma > 0.0 && gamma <= 1.0 {
        Ok(())
    } else {
        Err(Error::InvalidGamma(gamma))
    }
}

/// Writes `ρ_x = γ^x / Σ_{j=1}^{K} γ^j` for `x = 1..=K` into `out[x − 1]`, with `K = out.len()`.
/// Errors if `gamma` is not in `(0, 1]`. An empty `out` is left as is.
pub fn decay_weights(gamma: f64, out: &mut [f64]) -> Result<()> {
    check_gamma(gamma)?;
    let total = raw_weights(gamma, out);
    for w in out.iter_mut() {
        *w /= total;
    }
    Ok(())
}

/// Writes the unnormalised `γ^x` (x = 1..=K) into `out` and returns their sum.
pub(crate) fn raw_weights(gamma: f64, out: &mut [f64]) -> f64 {
    let mut g = gamma;
    let mut total = 0.0;
    for w in out.iter_mut() {
        *w = g;
        total += g;
        g *= gamma;
    }
    total
}
