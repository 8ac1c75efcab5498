//! `BidReference`: the official bid_lerobot BID sampler (Oct-2024 code, `multi.py::bidirectional_sampler`),
//! as described in `docs/reference/bid-official.md` §3–5.
//!
//! 1. **Coherence filter** (skipped when there is no prior: first decision, or AH = PH as in HEAD).
//!    `L_B` with normalised weights `ρ^τ / Σ ρ^τ'` against the prior, for the N candidates **and** the N
//!    weak samples; keep the `n = N / 2` smallest of each, both lists in ascending `L_B` order
//!    (a stable sort: equal losses keep index order; torch's sort order is unspecified there).
//! 2. **Contrast among the kept**, `D` = per-step distance averaged over the PH steps, `k = n / 2`:
//!    `pos(r)` = mean of the k smallest `D(kept_cand_r, kept_cand_·)` after dropping the first (the
//!    self-distance), `neg(r)` = mean of the k smallest `D(kept_cand_·, kept_weak_r)`,
//!    `score(r) = pos(r) − neg(r)`, chosen = the kept candidate with the first minimal score in the
//!    filter's order (torch `min`: first minimum).
//!
//! **Pairing quirk.** `neg(r)` is the distance from **weak sample r** to its k nearest kept candidates,
//! not from candidate r to the weak set: the official code builds `dist_neg[i, j] = D(strong_j, weak_i)`
//! and reduces over j. Candidate r is thus paired with the weak sample of the same rank (same index on
//! the first decision). This is kept on purpose, to reproduce the official numbers; the paper's
//! formula (and this crate's other selectors) compare each candidate with the weak set.
//!
//! Degenerate sizes the official code does not handle (torch would give NaN or crash) are defined here:
//! `n = max(1, N / 2)`, `k = max(1, n / 2)`, and an empty positive mean (k = 1) is 0.

use crate::kernels::{Soa, argmin, k_smallest};
use crate::{Distance, Error, Result, backward_coherence};
use tvd::Chunks;

/// Scratch buffers of the reference sampler, reused across decisions.
#[derive(Clone, Debug, Default)]
pub(crate) struct Scratch {
    order_c: Vec<usize>,
    order_w: Vec<usize>,
    lb_w: Vec<f32>,
    kept: Soa,
    row: Vec<f32>,
    score: Vec<f32>,
}

/// Runs the official algorithm. `lb_c` holds the candidates' normalised `L_B` when `prior` is `Some`.
/// Writes `forward[i]` = score of kept candidate i, `+inf` for filtered ones; returns the chosen index.
pub(crate) fn decide(
    candidates: Chunks<'_>,
    weak: Chunks<'_>,
    prior: Option<&[[f32; 2]]>,
    lb_c: &[f32],
    decay: f64,
    distance: Distance,
    s: &mut Scratch,
    forward: &mut [f32],
) -> Result<usize> {
    let n_all = candidates.n();
    if weak.n() != n_all {
        return Err(Error::ReferenceWeakCount {
            candidates: n_all,
            weak: weak.n(),
        });
    }
    s.order_c.clear();
    s.order_c.extend(0..n_all);
    s.order_w.clear();
    s.order_w.extend(0..n_all);
    let n = match prior {
        Some(prior) => {
            s.lb_w.resize(n_all, 0.0);
            backward_coherence(weak, prior, decay, true, distance, &mut s.lb_w);
            // Stable sorts: equal losses keep index order.
            s.order_c.sort_by(|&a, &b| lb_c[a].total_cmp(&lb_c[b]));
            let lb_w = &s.lb_w;
            s.order_w.sort_by(|&a, &b| lb_w[a].total_cmp(&lb_w[b]));
            (n_all / 2).max(1)
        }
        None => n_all,
    };
    let k = (n / 2).max(1);
    let ph = candidates.ph() as f32;
    s.kept.load(candidates, Some(&s.order_c[..n]), distance);
    s.row.resize(n, 0.0);
    s.score.resize(n, 0.0);
    for r in 0..n {
        let row = &mut s.row[..n];
        s.kept.row(candidates.chunk(s.order_c[r]), distance, row);
        let head = k_smallest(row, k);
        let pos = if k > 1 {
            head[1..].iter().sum::<f32>() / (k - 1) as f32
        } else {
            0.0
        };
        // The official pairing: weak sample of rank r against the kept candidates.
        s.kept.row(weak.chunk(s.order_w[r]), distance, row);
        let neg = k_smallest(row, k).iter().sum::<f32>() / k as f32;
        s.score[r] = pos / ph - neg / ph;
    }
    let best = argmin(&s.score).map_err(|r| Error::NonFiniteLoss {
        index: s.order_c[r],
    })?;
    forward.fill(f32::INFINITY);
    for r in 0..n {
        forward[s.order_c[r]] = s.score[r];
    }
    Ok(s.order_c[best])
}
