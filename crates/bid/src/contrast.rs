//! Forward contrast `L_F` (paper §2.3): close to the strong policy's samples, far from the weak one's.
//!
//! `L_F(a_i) = mean_{a⁺ ∈ A⁺} D(a_i, a⁺) − mean_{a⁻ ∈ A⁻} D(a_i, a⁻)`, `D(a, b) = Σ_τ d(a_τ, b_τ)` over the
//! PH steps. A⁺ are the strong samples, i.e. the candidates themselves with `a_i` excluded; A⁻ are the
//! weak policy's samples. Options (official bid_lerobot): means over the k nearest only ([`Knn`]: the
//! positive term over the k − 1 nearest other candidates, `topk(k)` minus self; the negative over the
//! k nearest weak samples) and per-step averages `D/PH` (`step_mean`). An empty mean (N = 1, no weak
//! samples, k = 1 for the positives) counts as 0.
//!
//! ```
//! use bid::{ContrastScratch, Distance, Knn, forward_contrast};
//! use tvd::Chunks;
//! // Three 1-step candidates on a line at x = 0, 1, 10; one weak sample at x = 10.
//! let c = [[0.0, 0.0], [1.0, 0.0], [10.0, 0.0]];
//! let w = [[10.0, 0.0]];
//! let mut out = [0.0; 3];
//! let mut scratch = ContrastScratch::default();
//! forward_contrast(
//!     Chunks::new(&c, 3, 1).unwrap(), Chunks::new(&w, 1, 1).unwrap(),
//!     Distance::Euclidean, Knn::All, false, &mut scratch, &mut out,
//! );
//! // x=0: (1+10)/2 − 10; x=1: (1+9)/2 − 9; x=10: (10+9)/2 − 0
//! assert_eq!(out, [-4.5, -4.0, 9.5]);
//! ```

use crate::kernels::{Soa, k_smallest};
use crate::{Distance, Knn};
use tvd::Chunks;

/// Scratch buffers of [`forward_contrast`], reused across calls (no allocation once grown).
#[derive(Clone, Debug, Default)]
pub struct ContrastScratch {
    strong: Soa,
    weak: Soa,
    row: Vec<f32>,
}

/// Writes `L_F` of every candidate into `out` (length N). Panics on shape mismatch (the weak set, when
/// not empty, must have the candidates' PH; callers validate user input first).
#[track_caller]
pub fn forward_contrast(
    candidates: Chunks<'_>,
    weak: Chunks<'_>,
    distance: Distance,
    knn: Knn,
    step_mean: bool,
    scratch: &mut ContrastScratch,
    out: &mut [f32],
) {
    let (n, m) = (candidates.n(), weak.n());
    assert_eq!(out.len(), n, "one loss per candidate");
    assert!(m == 0 || weak.ph() == candidates.ph(), "weak PH mismatch");
    let s = scratch;
    s.strong.load(candidates, None, distance);
    if m > 0 {
        s.weak.load(weak, None, distance);
    }
    s.row.resize(n.max(m), 0.0);
    let k = knn.k(n);
    let scale = if step_mean {
        candidates.ph() as f32
    } else {
        1.0
    };
    for (i, o) in out.iter_mut().enumerate() {
        let query = candidates.chunk(i);
        let row = &mut s.row[..n];
        s.strong.row(query, distance, row);
        let pos = match k {
            None if n > 1 => {
                // Exclude self: adding +0 leaves the sum unchanged.
                row[i] = 0.0;
                row.iter().sum::<f32>() / (n - 1) as f32
            }
            None => 0.0,
            Some(k) => {
                let k = k.min(n);
                let head = k_smallest(row, k);
                // Official: topk(k) includes the self-distance 0 and drops the first value.
                if k > 1 {
                    head[1..].iter().sum::<f32>() / (k - 1) as f32
                } else {
                    0.0
                }
            }
        };
        let neg = if m == 0 {
            0.0
        } else {
            let row = &mut s.row[..m];
            s.weak.row(query, distance, row);
            match k {
                None => row.iter().sum::<f32>() / m as f32,
                Some(k) => {
                    let k = k.min(m);
                    k_smallest(row, k).iter().sum::<f32>() / k as f32
                }
            }
        };
        *o = (pos - neg) / scale;
    }
}
