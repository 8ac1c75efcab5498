//! Backward coherence `L_B` (paper §2.3): how far a candidate strays from the previously chosen chunk.
//!
//! `L_B(a) = Σ_{τ=0}^{CH−1} w_τ · d(a_τ, prior_τ)`, with `prior` the previously selected chunk shifted by
//! AH (its last `CH = PH − AH` actions, compared with the candidate's first CH), `d` the per-step
//! distance and `w_τ = ρ^τ` (paper) or `ρ^τ / Σ_{τ'<CH} ρ^τ'` (`normalize = true`, official bid_lerobot).
//!
//! ```
//! use bid::{Distance, backward_coherence};
//! let cands = [[0.0, 0.0], [3.0, 4.0], [9.0, 9.0], /* chunk 1: */ [3.0, 4.0], [3.0, 4.0], [9.0, 9.0]];
//! let cands = tvd::Chunks::new(&cands, 2, 3).unwrap();
//! let prior = [[3.0, 4.0], [3.0, 4.0]]; // CH = 2 (PH = 3, AH = 1)
//! let mut out = [0.0; 2];
//! backward_coherence(cands, &prior, 0.5, false, Distance::Euclidean, &mut out);
//! assert_eq!(out, [5.0, 0.0]); // chunk 0: 1·5 + 0.5·0; chunk 1 continues the prior exactly
//! ```

use crate::Distance;
use crate::kernels::step_distance;
use tvd::Chunks;

/// Writes `L_B` of every candidate into `out` (length N). `prior` has CH ≤ PH steps; an empty prior
/// gives zeros. `decay` is ρ. Panics on shape mismatch (callers validate user input first).
#[track_caller]
pub fn backward_coherence(
    candidates: Chunks<'_>,
    prior: &[[f32; 2]],
    decay: f64,
    normalize: bool,
    distance: Distance,
    out: &mut [f32],
) {
    assert_eq!(out.len(), candidates.n(), "one loss per candidate");
    assert!(prior.len() <= candidates.ph(), "prior longer than a chunk");
    let total: f64 = if normalize {
        (0..prior.len()).map(|t| decay.powi(t as i32)).sum()
    } else {
        1.0
    };
    for (o, chunk) in out.iter_mut().zip(candidates.iter()) {
        let mut acc = 0.0f32;
        for (t, (&a, &p)) in chunk.iter().zip(prior).enumerate() {
            let w = (decay.powi(t as i32) / total) as f32;
            acc += w * step_distance(distance, a, p);
        }
        *o = acc;
    }
}
