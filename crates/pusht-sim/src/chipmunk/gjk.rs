//! Chipmunk's GJK / EPA closest points between a wall segment and a block polygon.
//!
//! A wall is a capsule (its centre segment plus radius 2), so the direction in which it pushes
//! the block is the closest-point direction between the segment and the polygon. Away from the
//! wall's ends that is the wall's normal; where a T corner has been squeezed past the end of a
//! wall (into a corner of the world, beyond the neighbouring wall's centre line) it is the radial
//! direction from the segment's end point, and where the polygon has crossed the centre line it is
//! the minimum translation that EPA finds on the Minkowski difference. This module follows
//! `cpCollision.c` (Chipmunk 7.0.3 as pymunk 6.11 builds it) operation for operation, including
//! the starting simplex cached from the previous step (`cpCollisionID`), so that the normal, the
//! distance and hence the contacts are Chipmunk's, rounding included (an axis-aligned normal
//! comes out as 1 − ε where Chipmunk's does; `docs/reference/gym-pusht.md` §3).

use super::bbtree::BB;
use super::vec2::{add, dot, fmax, fmin, scale, sub};

const MAX_GJK_ITERATIONS: u32 = 30;
const MAX_EPA_ITERATIONS: u32 = 30;
/// EPA hull capacity: it inserts at most one point per iteration into a starting triangle.
const HULL: usize = 3 + MAX_EPA_ITERATIONS as usize;

/// A point of the Minkowski difference polygon − segment and the ids of its support points
/// (Chipmunk also keeps the support points; only their difference matters here).
#[derive(Clone, Copy, Debug, Default)]
struct Minkowski {
    ab: [f64; 2],
    id: u32,
}

/// Closest points of the two shapes (Chipmunk's `ClosestPoints`): `d` is their signed distance
/// along `n` (negative when they overlap), `id` the simplex to start from next step.
#[derive(Clone, Copy, Debug)]
pub(super) struct ClosestPoints {
    pub n: [f64; 2],
    pub d: f64,
    pub id: u32,
}

/// The segment (end points `ta`, `tb`) and the polygon's world vertices.
struct Shapes<'a> {
    ta: [f64; 2],
    tb: [f64; 2],
    verts: &'a [[f64; 2]; 4],
}

#[inline]
fn neg(a: [f64; 2]) -> [f64; 2] {
    [-a[0], -a[1]]
}
#[inline]
fn perp(a: [f64; 2]) -> [f64; 2] {
    [-a[1], a[0]]
}
#[inline]
fn rperp(a: [f64; 2]) -> [f64; 2] {
    [a[1], -a[0]]
}
/// `cpvnormalize`: the `DBL_MIN` guard makes an axis-aligned normal come out as 1 − ε at times.
#[inline]
fn normalize(v: [f64; 2]) -> [f64; 2] {
    scale(v, 1.0 / (dot(v, v).sqrt() + f64::MIN_POSITIVE))
}

impl Shapes<'_> {
    /// `SegmentSupportPoint`.
    #[inline]
    fn seg_support(&self, n: [f64; 2]) -> ([f64; 2], u32) {
        if dot(self.ta, n) > dot(self.tb, n) {
            (self.ta, 0)
        } else {
            (self.tb, 1)
        }
    }
    /// `PolySupportPoint` (`PolySupportPointIndex`: the first vertex of maximal projection).
    #[inline]
    fn poly_support(&self, n: [f64; 2]) -> ([f64; 2], u32) {
        let mut max = f64::NEG_INFINITY;
        let mut index = 0;
        for (i, v) in self.verts.iter().enumerate() {
            let d = dot(*v, n);
            if d > max {
                max = d;
                index = i;
            }
        }
        (self.verts[index], index as u32)
    }
    /// `ShapePoint` of the segment: end point `i` (any `i > 0` is the second end).
    #[inline]
    fn seg_point(&self, i: u32) -> ([f64; 2], u32) {
        (if i == 0 { self.ta } else { self.tb }, i)
    }
    /// `ShapePoint` of the polygon: vertex `i`, or vertex 0 for an index past the count.
    #[inline]
    fn poly_point(&self, i: u32) -> ([f64; 2], u32) {
        let i = if i < 4 { i } else { 0 };
        (self.verts[i as usize], i)
    }
    /// `Support`: the Minkowski point farthest along `n`.
    #[inline]
    fn support(&self, n: [f64; 2]) -> Minkowski {
        minkowski(self.seg_support(neg(n)), self.poly_support(n))
    }
}

/// `MinkowskiPointNew`.
#[inline]
fn minkowski(a: ([f64; 2], u32), b: ([f64; 2], u32)) -> Minkowski {
    Minkowski {
        ab: sub(b.0, a.0),
        id: (a.1 & 0xFF) << 8 | (b.1 & 0xFF),
    }
}

/// `cpCheckPointGreater`.
#[inline]
fn point_greater(a: [f64; 2], b: [f64; 2], c: [f64; 2]) -> bool {
    (b[1] - a[1]) * (a[0] + b[0] - 2.0 * c[0]) > (b[0] - a[0]) * (a[1] + b[1] - 2.0 * c[1])
}

/// `cpCheckAxis`.
#[inline]
fn check_axis(v0: [f64; 2], v1: [f64; 2], p: [f64; 2], n: [f64; 2]) -> bool {
    dot(p, n) <= fmax(dot(v0, n), dot(v1, n))
}

/// `ClosestT`: the parameter in [−1, 1] of the point of segment `a b` closest to the origin.
#[inline]
fn closest_t(a: [f64; 2], b: [f64; 2]) -> f64 {
    let delta = sub(b, a);
    let d2 = dot(delta, delta);
    if d2 != 0.0 {
        -fmin(fmax(dot(delta, add(a, b)) / d2, -1.0), 1.0)
    } else {
        0.0
    }
}

/// `LerpT`: `a` at t = −1, `b` at t = 1.
#[inline]
fn lerp_t(a: [f64; 2], b: [f64; 2], t: f64) -> [f64; 2] {
    let ht = 0.5 * t;
    add(scale(a, 0.5 - ht), scale(b, 0.5 + ht))
}

/// `ClosestDist`: squared distance from the origin to segment `v0 v1`.
#[inline]
fn closest_dist(v0: [f64; 2], v1: [f64; 2]) -> f64 {
    let p = lerp_t(v0, v1, closest_t(v0, v1));
    dot(p, p)
}

/// `ClosestPointsNew`: the closest points given the closest Minkowski edge and its
/// `t = closest_t(v0.ab, v1.ab)`.
fn closest_points(v0: &Minkowski, v1: &Minkowski, t: f64) -> ClosestPoints {
    let p = lerp_t(v0.ab, v1.ab, t);
    let id = (v0.id & 0xFFFF) << 16 | (v1.id & 0xFFFF);
    let n = normalize(rperp(sub(v1.ab, v0.ab)));
    let d = dot(n, p);
    if d <= 0.0 || (-1.0 < t && t < 1.0) {
        ClosestPoints { n, d, id }
    } else {
        // Vertex–vertex: the separating axis is the direction of the closest point itself.
        let d2 = dot(p, p).sqrt();
        ClosestPoints {
            n: scale(p, 1.0 / (d2 + f64::MIN_POSITIVE)),
            d: d2,
            id,
        }
    }
}

/// `EPARecurse` as a loop. The hull is kept as indices `k` into the eight Minkowski points
/// (segment end `k / 4`, polygon vertex `k % 4`), whose differences are computed once, exactly as
/// `MinkowskiPointNew` computes them.
#[inline(never)]
fn epa(ctx: &Shapes, v0: Minkowski, v1: Minkowski, v2: Minkowski) -> ClosestPoints {
    let mut mk = [Minkowski::default(); 8];
    for (k, m) in mk.iter_mut().enumerate() {
        *m = minkowski(
            ctx.seg_point((k / 4) as u32),
            ctx.poly_point((k % 4) as u32),
        );
    }
    let index = |m: &Minkowski| ((m.id >> 8) * 4 + (m.id & 0xFF)) as u8;
    let mut bufs = [[0u8; HULL]; 2];
    bufs[0][..3].copy_from_slice(&[index(&v0), index(&v1), index(&v2)]);
    let mut count = 3;
    let mut iteration = 1;
    let mut cur = 0;
    loop {
        let [a, b] = &mut bufs;
        let (hull, next) = if cur == 0 { (a, b) } else { (b, a) };
        let ab = |i: usize| mk[hull[i] as usize].ab;
        let mut mini = 0;
        let mut min_dist = f64::INFINITY;
        let mut i = count - 1;
        for j in 0..count {
            let d = closest_dist(ab(i), ab(j));
            if d < min_dist {
                min_dist = d;
                mini = i;
            }
            i = j;
        }
        let v0 = mk[hull[mini] as usize];
        let v1 = mk[hull[(mini + 1) % count] as usize];
        let p = ctx.support(perp(sub(v1.ab, v0.ab)));
        let duplicate = p.id == v0.id || p.id == v1.id;
        if duplicate || !point_greater(v0.ab, v1.ab, p.ab) || iteration >= MAX_EPA_ITERATIONS {
            return closest_points(&v0, &v1, closest_t(v0.ab, v1.ab));
        }
        // Rebuild the convex hull with p inserted after the closest edge.
        next[0] = index(&p);
        let mut count2 = 1;
        for i in 0..count {
            let at = (mini + 1 + i) % count;
            let h0 = mk[next[count2 - 1] as usize].ab;
            let h1 = ab(at);
            let h2 = if i + 1 < count {
                ab((at + 1) % count)
            } else {
                p.ab
            };
            if point_greater(h0, h2, h1) {
                next[count2] = hull[at];
                count2 += 1;
            }
        }
        count = count2;
        iteration += 1;
        cur ^= 1;
    }
}

/// `GJKRecurse` as a loop.
fn gjk_loop(ctx: &Shapes, mut v0: Minkowski, mut v1: Minkowski) -> ClosestPoints {
    let mut iteration = 1;
    loop {
        if iteration > MAX_GJK_ITERATIONS {
            return closest_points(&v0, &v1, closest_t(v0.ab, v1.ab));
        }
        if point_greater(v1.ab, v0.ab, [0.0; 2]) {
            // The origin is behind the axis: flip and try again.
            std::mem::swap(&mut v0, &mut v1);
            continue;
        }
        let t = closest_t(v0.ab, v1.ab);
        let n = if -1.0 < t && t < 1.0 {
            perp(sub(v1.ab, v0.ab))
        } else {
            neg(lerp_t(v0.ab, v1.ab, t))
        };
        let p = ctx.support(n);
        if point_greater(p.ab, v0.ab, [0.0; 2]) && point_greater(v1.ab, p.ab, [0.0; 2]) {
            // The triangle v0, p, v1 contains the origin: the shapes overlap.
            return epa(ctx, v0, p, v1);
        }
        if check_axis(v0.ab, v1.ab, p.ab, n) {
            return closest_points(&v0, &v1, t);
        }
        if closest_dist(v0.ab, p.ab) < closest_dist(p.ab, v1.ab) {
            v1 = p;
        } else {
            v0 = p;
        }
        iteration += 1;
    }
}

/// `cpBBCenter`.
fn centre(bb: &BB) -> [f64; 2] {
    [bb.l * 0.5 + bb.r * 0.5, bb.b * 0.5 + bb.t * 0.5]
}

/// `GJK` for segment `ta tb` against the polygon `verts`. `id` is the simplex cached from the
/// last step (0: none, start from the axis between the centres of the boxes `seg_bb`, `poly_bb`).
pub(super) fn segment_poly(
    ta: [f64; 2],
    tb: [f64; 2],
    verts: &[[f64; 2]; 4],
    seg_bb: &BB,
    poly_bb: &BB,
    id: u32,
) -> ClosestPoints {
    let ctx = Shapes { ta, tb, verts };
    let (v0, v1) = if id != 0 {
        (
            minkowski(
                ctx.seg_point((id >> 24) & 0xFF),
                ctx.poly_point((id >> 16) & 0xFF),
            ),
            minkowski(ctx.seg_point((id >> 8) & 0xFF), ctx.poly_point(id & 0xFF)),
        )
    } else {
        let axis = perp(sub(centre(seg_bb), centre(poly_bb)));
        (ctx.support(axis), ctx.support(neg(axis)))
    };
    gjk_loop(&ctx, v0, v1)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn bb(v: &[[f64; 2]]) -> BB {
        let f = |i: usize, m: fn(f64, f64) -> f64, s: f64| v.iter().fold(s, |a, p| m(a, p[i]));
        BB {
            l: f(0, f64::min, f64::INFINITY),
            b: f(1, f64::min, f64::INFINITY),
            r: f(0, f64::max, f64::NEG_INFINITY),
            t: f(1, f64::max, f64::NEG_INFINITY),
        }
    }

    fn closest(ta: [f64; 2], tb: [f64; 2], verts: &[[f64; 2]; 4], id: u32) -> ClosestPoints {
        let seg = bb(&[ta, tb]);
        segment_poly(ta, tb, verts, &seg, &bb(verts), id)
    }

    #[test]
    fn past_a_walls_end_the_normal_is_radial() {
        // Right wall (506, 5)–(506, 506); a diamond whose corner (505, 507) is past its lower end.
        let verts = [
            [485.0, 507.0],
            [495.0, 497.0],
            [505.0, 507.0],
            [495.0, 517.0],
        ];
        let cp = closest([506.0, 5.0], [506.0, 506.0], &verts, 0);
        let h = std::f64::consts::FRAC_1_SQRT_2;
        assert!(
            (cp.n[0] + h).abs() < 1e-12 && (cp.n[1] - h).abs() < 1e-12,
            "{:?}",
            cp.n
        );
        assert!((cp.d - 2f64.sqrt()).abs() < 1e-12, "{}", cp.d);
    }

    #[test]
    fn across_the_centre_line_epa_gives_the_wall_normal_and_the_depth() {
        // Left wall (5, 506)–(5, 5); a square reaching 5 px past its centre line.
        let verts = [[0.0, 200.0], [30.0, 200.0], [30.0, 230.0], [0.0, 230.0]];
        let cp = closest([5.0, 506.0], [5.0, 5.0], &verts, 0);
        assert!(cp.n[0] > 1.0 - 1e-15 && cp.n[1] == 0.0, "{:?}", cp.n);
        assert!((cp.d + 5.0).abs() < 1e-12, "{}", cp.d);
    }

    #[test]
    fn the_cached_simplex_restarts_at_the_same_answer() {
        let cases = [
            [[8.0, 100.0], [60.0, 90.0], [70.0, 140.0], [15.0, 150.0]],
            [[2.0, 300.0], [40.0, 290.0], [50.0, 330.0], [9.0, 340.0]],
        ];
        for verts in cases {
            let fresh = closest([5.0, 506.0], [5.0, 5.0], &verts, 0);
            assert_ne!(fresh.id, 0);
            let again = closest([5.0, 506.0], [5.0, 5.0], &verts, fresh.id);
            assert_eq!((again.n, again.d, again.id), (fresh.n, fresh.d, fresh.id));
        }
    }
}
