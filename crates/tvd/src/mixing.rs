//! [`sigma`]: the loss-mixing coefficient `σ = tanh(s · TVD̄)` (paper §3, "Loss Mixing").
//!
//! TV-BID scores candidates with `L = σ·L_F + (1 − σ)·L_B`: a large TVD (distributions moving between
//! decisions) shifts weight to forward contrast, a small one to backward coherence. For `s ≥ 0` and
//! `TVD̄ ∈ [0, 1]`, σ lies in `[0, tanh(s)]` and is non-decreasing in both `s` and TVD̄.
//!
//! ```
//! assert_eq!(tvd::sigma(1.0, 0.0), 0.0);
//! assert!((tvd::sigma(1.0, 0.6306) - 0.5585).abs() < 1e-4); // paper Table 2, AH = 1, η = 0
//! ```

/// `tanh(s · tvd)`.
pub fn sigma(s: f64, tvd: f64) -> f64 {
    (s * tvd).tanh()
}
