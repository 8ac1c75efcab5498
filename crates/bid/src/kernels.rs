//! Distance kernels shared by the losses: per-step distances and chunk-to-set distance rows.
//!
//! The chunk distance of paper §2.3 is `D(a, b) = Σ_τ d(a_τ, b_τ)` with `d` Euclidean (or cosine,
//! see [`Distance`]). To compute one chunk against a whole set quickly, the set is copied once per
//! decision into a structure-of-arrays layout ([`Soa`]: x, y and norms per step, contiguous over the
//! set), so the inner loop over the set vectorises. All loops run in a fixed order (deterministic).

use crate::Distance;
use tvd::Chunks;

/// ε of `torch.nn.functional.cosine_similarity`: each norm is clamped to at least ε.
pub(crate) const COSINE_EPS: f32 = 1e-8;

/// `d(a, b)` for one step.
#[inline]
pub(crate) fn step_distance(distance: Distance, a: [f32; 2], b: [f32; 2]) -> f32 {
    match distance {
        Distance::Euclidean => {
            let (dx, dy) = (a[0] - b[0], a[1] - b[1]);
            (dx * dx + dy * dy).sqrt()
        }
        Distance::Cosine => {
            let na = (a[0] * a[0] + a[1] * a[1]).sqrt().max(COSINE_EPS);
            let nb = (b[0] * b[0] + b[1] * b[1]).sqrt().max(COSINE_EPS);
            1.0 - (a[0] * b[0] + a[1] * b[1]) / (na * nb)
        }
    }
}

/// A set of chunks in structure-of-arrays layout: `x[t * n + j]` is step `t` of chunk `j`.
#[derive(Clone, Debug, Default)]
pub(crate) struct Soa {
    x: Vec<f32>,
    y: Vec<f32>,
    norm: Vec<f32>,
    n: usize,
    ph: usize,
}

impl Soa {
    /// Loads chunks `order[0], order[1], ...` of `set` (all chunks in index order when `order` is `None`).
    pub(crate) fn load(&mut self, set: Chunks<'_>, order: Option<&[usize]>, distance: Distance) {
        let n = order.map_or(set.n(), <[usize]>::len);
        let ph = set.ph();
        self.n = n;
        self.ph = ph;
        self.x.resize(n * ph, 0.0);
        self.y.resize(n * ph, 0.0);
        for j in 0..n {
            let c = set.chunk(order.map_or(j, |o| o[j]));
            for (t, p) in c.iter().enumerate() {
                self.x[t * n + j] = p[0];
                self.y[t * n + j] = p[1];
            }
        }
        if distance == Distance::Cosine {
            self.norm.resize(n * ph, 0.0);
            for k in 0..n * ph {
                let (x, y) = (self.x[k], self.y[k]);
                self.norm[k] = (x * x + y * y).sqrt().max(COSINE_EPS);
            }
        }
    }

    /// `out[j] = Σ_{t < ph} d(query[t], set_j[t])` for every loaded chunk j. `out.len()` must be `n`.
    pub(crate) fn row(&self, query: &[[f32; 2]], distance: Distance, out: &mut [f32]) {
        let n = self.n;
        assert_eq!(out.len(), n, "row buffer length");
        assert_eq!(query.len(), self.ph, "query chunk length");
        out.fill(0.0);
        for (t, q) in query.iter().enumerate() {
            let xs = &self.x[t * n..(t + 1) * n];
            let ys = &self.y[t * n..(t + 1) * n];
            match distance {
                Distance::Euclidean => {
                    for ((o, &x), &y) in out.iter_mut().zip(xs).zip(ys) {
                        let (dx, dy) = (q[0] - x, q[1] - y);
                        *o += (dx * dx + dy * dy).sqrt();
                    }
                }
                Distance::Cosine => {
                    let qn = (q[0] * q[0] + q[1] * q[1]).sqrt().max(COSINE_EPS);
                    let ns = &self.norm[t * n..(t + 1) * n];
                    for (((o, &x), &y), &nb) in out.iter_mut().zip(xs).zip(ys).zip(ns) {
                        *o += 1.0 - (q[0] * x + q[1] * y) / (qn * nb);
                    }
                }
            }
        }
    }
}

/// The `k` smallest values of `v` in ascending order (like `torch.topk(largest=False)`), reordering `v`.
/// `k` must be in `1..=v.len()`.
pub(crate) fn k_smallest(v: &mut [f32], k: usize) -> &[f32] {
    debug_assert!(k >= 1 && k <= v.len());
    // Small rows (the usual N = 20..40): a full sort beats selection + sort.
    if v.len() <= 64 {
        v.sort_unstable_by(f32::total_cmp);
        return &v[..k];
    }
    v.select_nth_unstable_by(k - 1, f32::total_cmp);
    let head = &mut v[..k];
    head.sort_unstable_by(f32::total_cmp);
    head
}

/// Index of the first minimum of `v` (ties: the lowest index wins); `Err(i)` if `v[i]` is NaN.
pub(crate) fn argmin(v: &[f32]) -> Result<usize, usize> {
    let mut best = 0;
    for (i, &x) in v.iter().enumerate() {
        if x.is_nan() {
            return Err(i);
        }
        if x < v[best] {
            best = i;
        }
    }
    Ok(best)
}
