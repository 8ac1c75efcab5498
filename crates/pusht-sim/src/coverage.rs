//! Goal coverage: the fraction of the goal T covered by the block, computed exactly.
//!
//! gym-pusht computes `goal.intersection(block).area / goal.area` with shapely on two
//! `MultiPolygon`s of two rectangles each. The bar and the stem of one T share an edge but do not
//! overlap, so the same number is the sum over the 2 × 2 rectangle pairs of the areas of their
//! convex intersections (Sutherland–Hodgman clipping), divided by the T area 6300
//! (`docs/reference/gym-pusht.md` §6; checked against shapely to ~1e-15 on the golden rollouts' 1,800
//! poses in `tests/golden.rs`).
//!
//! ```
//! use pusht_sim::{coverage, reward, Pose, GOAL_POSE};
//! assert!((coverage(&GOAL_POSE) - 1.0).abs() < 1e-12);
//! assert_eq!(coverage(&Pose::new(60.0, 60.0, 0.0)), 0.0);
//! assert_eq!(reward(0.5), 0.5 / 0.95);
//! ```

use crate::geometry::{GOAL_POSE, LOCAL_VERTICES, Pose, T_AREA, vertices};
use std::sync::LazyLock;

/// Coverage above which an episode counts as a success (strict `>`), as in the reference.
pub const SUCCESS_THRESHOLD: f64 = 0.95;

/// World vertices of the goal T, computed once.
static GOAL_VERTICES: LazyLock<[[f64; 2]; 8]> = LazyLock::new(|| vertices(&GOAL_POSE));

/// Most vertices a convex quadrilateral clipped by four half-planes can have (4 + 4), plus slack.
const MAX_CLIP: usize = 10;

/// Signed doubled area of the triangle `(a, b, p)`: positive when `p` is left of `a → b`
/// (the T's rectangles are stored with positive orientation in these coordinates).
#[inline]
fn cross(a: [f64; 2], b: [f64; 2], p: [f64; 2]) -> f64 {
    (b[0] - a[0]) * (p[1] - a[1]) - (b[1] - a[1]) * (p[0] - a[0])
}

/// Axis-aligned bounds `[min x, max x, min y, max y]` of a quadrilateral.
fn bounds(q: &[[f64; 2]]) -> [f64; 4] {
    let mut b = [q[0][0], q[0][0], q[0][1], q[0][1]];
    for p in &q[1..4] {
        b = [
            b[0].min(p[0]),
            b[1].max(p[0]),
            b[2].min(p[1]),
            b[3].max(p[1]),
        ];
    }
    b
}

/// Area of the intersection of two positively oriented convex quadrilaterals.
fn quad_intersection_area(subject: &[[f64; 2]], clip: &[[f64; 2]]) -> f64 {
    // Disjoint bounding boxes: no overlap (exact, and the common case away from the goal).
    let (bs, bc) = (bounds(subject), bounds(clip));
    if bs[1] <= bc[0] || bc[1] <= bs[0] || bs[3] <= bc[2] || bc[3] <= bs[2] {
        return 0.0;
    }
    let mut a = [[0.0; 2]; MAX_CLIP];
    let mut b = [[0.0; 2]; MAX_CLIP];
    a[..4].copy_from_slice(subject);
    let mut n = 4;
    for e in 0..4 {
        let (p0, p1) = (clip[e], clip[(e + 1) % 4]);
        let mut m = 0;
        for i in 0..n {
            let cur = a[i];
            let prev = a[(i + n - 1) % n];
            let dc = cross(p0, p1, cur);
            let dp = cross(p0, p1, prev);
            if (dc >= 0.0) != (dp >= 0.0) {
                // The edge prev → cur crosses the clip line: keep the crossing point.
                let t = dp / (dp - dc);
                b[m] = [
                    prev[0] + t * (cur[0] - prev[0]),
                    prev[1] + t * (cur[1] - prev[1]),
                ];
                m += 1;
            }
            if dc >= 0.0 {
                b[m] = cur;
                m += 1;
            }
        }
        std::mem::swap(&mut a, &mut b);
        n = m;
        if n < 3 {
            return 0.0;
        }
    }
    let mut twice = 0.0;
    for i in 0..n {
        let (p, q) = (a[i], a[(i + 1) % n]);
        twice += p[0] * q[1] - q[0] * p[1];
    }
    (0.5 * twice).max(0.0)
}

/// Fraction of the goal T covered by the block at `pose` (body-origin pose), in `[0, 1]`.
///
/// Exact up to floating-point rounding; the result is clamped to `[0, 1]` so that the goal pose,
/// whose four pair areas sum to 6300 ± 1 ulp, gives at most 1.
pub fn coverage(pose: &Pose) -> f64 {
    coverage_of_vertices(&vertices(pose))
}

/// [`coverage`] from the block's 8 world vertices (order of [`LOCAL_VERTICES`]).
pub fn coverage_of_vertices(block: &[[f64; 2]; 8]) -> f64 {
    debug_assert_eq!(LOCAL_VERTICES.len(), 8);
    let goal = &*GOAL_VERTICES;
    let mut area = 0.0;
    for g in [&goal[..4], &goal[4..]] {
        for s in [&block[..4], &block[4..]] {
            area += quad_intersection_area(s, g);
        }
    }
    (area / T_AREA).clamp(0.0, 1.0)
}

/// The reference reward `clip(coverage / 0.95, 0, 1)`.
pub fn reward(coverage: f64) -> f64 {
    (coverage / SUCCESS_THRESHOLD).clamp(0.0, 1.0)
}

/// The reference success test `coverage > 0.95` (strict).
pub fn is_success(coverage: f64) -> bool {
    coverage > SUCCESS_THRESHOLD
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn unit_squares() {
        let sq = |x: f64, y: f64| [[x, y], [x + 1.0, y], [x + 1.0, y + 1.0], [x, y + 1.0]];
        assert_eq!(quad_intersection_area(&sq(0.0, 0.0), &sq(0.0, 0.0)), 1.0);
        assert_eq!(quad_intersection_area(&sq(0.0, 0.0), &sq(0.5, 0.5)), 0.25);
        assert_eq!(quad_intersection_area(&sq(0.0, 0.0), &sq(2.0, 0.0)), 0.0);
        // Touching along an edge: zero area.
        assert_eq!(quad_intersection_area(&sq(0.0, 0.0), &sq(1.0, 0.0)), 0.0);
    }

    #[test]
    fn rotated_square_octagon() {
        // A unit square and the same square rotated by 45° about its centre overlap in a regular
        // octagon: the square minus four corner triangles with legs 1 − √2/2, i.e. area 2(√2 − 1).
        let h = 0.5;
        let sq = [[-h, -h], [h, -h], [h, h], [-h, h]];
        let r = std::f64::consts::FRAC_1_SQRT_2;
        let rot = [[0.0, -r], [r, 0.0], [0.0, r], [-r, 0.0]];
        let want = 2.0 * (std::f64::consts::SQRT_2 - 1.0);
        assert!((quad_intersection_area(&sq, &rot) - want).abs() < 1e-12);
    }
}
