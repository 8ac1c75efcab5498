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
//! distance and hence the contacts agree with pymunk to the last bit
//! (`docs/reference/gym-pusht.md` §3).

use super::collide::{add, dot, fmax, fmin, scale, sub};

const MAX_GJK_ITERATIONS: u32 = 30;
const MAX_EPA_ITERATIONS: u32 = 30;
/// EPA inserts at most one point per iteration into a starting triangle.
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

/// `ClosestPointsNew`: the closest points given the closest Minkowski edge.
fn closest_points(v0: &Minkowski, v1: &Minkowski) -> ClosestPoints {
    let t = closest_t(v0.ab, v1.ab);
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

/// `EPARecurse` as a loop over two hull buffers.
fn epa(ctx: &Shapes, v0: Minkowski, v1: Minkowski, v2: Minkowski) -> ClosestPoints {
    let mut hull = [Minkowski::default(); HULL];
    let mut next = [Minkowski::default(); HULL];
    hull[..3].copy_from_slice(&[v0, v1, v2]);
    let mut count = 3;
    let mut iteration = 1;
    loop {
        let mut mini = 0;
        let mut min_dist = f64::INFINITY;
        let mut i = count - 1;
        for j in 0..count {
            let d = closest_dist(hull[i].ab, hull[j].ab);
            if d < min_dist {
                min_dist = d;
                mini = i;
            }
            i = j;
        }
        let v0 = hull[mini];
        let v1 = hull[(mini + 1) % count];
        let p = ctx.support(perp(sub(v1.ab, v0.ab)));
        let duplicate = p.id == v0.id || p.id == v1.id;
        if duplicate || !point_greater(v0.ab, v1.ab, p.ab) || iteration >= MAX_EPA_ITERATIONS {
            return closest_points(&v0, &v1);
        }
        // Rebuild the convex hull with p inserted after the closest edge.
        next[0] = p;
        let mut count2 = 1;
        for i in 0..count {
            let index = (mini + 1 + i) % count;
            let h0 = next[count2 - 1].ab;
            let h1 = hull[index].ab;
            let h2 = if i + 1 < count {
                hull[(index + 1) % count].ab
            } else {
                p.ab
            };
            if point_greater(h0, h2, h1) {
                next[count2] = hull[index];
                count2 += 1;
            }
        }
        std::mem::swap(&mut hull, &mut next);
        count = count2;
        iteration += 1;
    }
}

/// `GJKRecurse` as a loop.
fn gjk_loop(ctx: &Shapes, mut v0: Minkowski, mut v1: Minkowski) -> ClosestPoints {
    let mut iteration = 1;
    loop {
        if iteration > MAX_GJK_ITERATIONS {
            return closest_points(&v0, &v1);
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
            return closest_points(&v0, &v1);
        }
        if closest_dist(v0.ab, p.ab) < closest_dist(p.ab, v1.ab) {
            v1 = p;
        } else {
            v0 = p;
        }
        iteration += 1;
    }
}

/// `GJK` for segment `ta tb` against the polygon `verts`. `id` is the simplex cached from the
/// last step (0: none, start from the axis between the bounding-box centres `seg_c`, `poly_c`).
pub(super) fn segment_poly(
    ta: [f64; 2],
    tb: [f64; 2],
    verts: &[[f64; 2]; 4],
    seg_c: [f64; 2],
    poly_c: [f64; 2],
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
        let axis = perp(sub(seg_c, poly_c));
        (ctx.support(axis), ctx.support(neg(axis)))
    };
    gjk_loop(&ctx, v0, v1)
}
