//! Chipmunk's narrow phase for Push-T's shape pairs, and the box helpers it shares with the solver:
//! disk–polygon (`CircleToPoly`) and wall–polygon (`SegmentToPoly` + `ContactPoints`).

use super::bbtree::BB;
use super::gjk;
use super::vec2::{add, cross, dot, fmax, fmin, scale, sub};
use crate::geometry::{AGENT_RADIUS, WALL_RADIUS, WALLS};

/// Local rectangles of the two block polygons: `[x0, x1, y0, y1]` (bar, stem).
pub(super) const RECTS: [[f64; 4]; 2] = [[-60.0, 60.0, 0.0, 30.0], [-15.0, 15.0, 30.0, 120.0]];

/// Local vertices of the two polygons in pymunk's stored order (positive orientation).
pub(super) const POLY: [[[f64; 2]; 4]; 2] = [
    [[-60.0, 0.0], [60.0, 0.0], [60.0, 30.0], [-60.0, 30.0]],
    [[-15.0, 30.0], [15.0, 30.0], [15.0, 120.0], [-15.0, 120.0]],
];

/// Local outward normals of the polygon planes: plane `i` is the edge from vertex `i − 1` to `i`
/// (Chipmunk's `cpSplittingPlane` layout; the same for both rectangles).
pub(super) const PLANE_N: [[f64; 2]; 4] = [[-1.0, 0.0], [0.0, -1.0], [1.0, 0.0], [0.0, 1.0]];

/// The walls' normals `tn = rperp(normalize(b − a))` as Chipmunk stores them (`x · (1/x)` is
/// 1 − ε for x = 501); a unit test checks them against [`wall_tn`].
pub(super) const WALL_TN: [[f64; 2]; 4] = [
    [-0.9999999999999999, -0.0],
    [0.0, -0.9999999999999999],
    [0.9999999999999999, -0.0],
    [0.0, -0.9999999999999999],
];

/// A wall segment's normal `tn = rperp(normalize(b − a))`, computed as `cpSegmentShapeInit` does.
#[cfg(test)]
pub(super) fn wall_tn(w: usize) -> [f64; 2] {
    let (a, b) = WALLS[w];
    let d = sub(b, a);
    let u = scale(d, 1.0 / (dot(d, d).sqrt() + f64::MIN_POSITIVE));
    [u[1], -u[0]]
}

/// A wall segment's bounding box (segment ± radius).
pub(super) fn wall_bb(w: usize) -> BB {
    let (a, b) = WALLS[w];
    BB {
        l: a[0].min(b[0]) - WALL_RADIUS,
        b: a[1].min(b[1]) - WALL_RADIUS,
        r: a[0].max(b[0]) + WALL_RADIUS,
        t: a[1].max(b[1]) + WALL_RADIUS,
    }
}

/// Bounding box of world vertices (Chipmunk's `cpPolyShapeCacheData`, radius 0).
pub(super) fn poly_bb(v: &[[f64; 2]; 4]) -> BB {
    let (mut l, mut r, mut b, mut t) = (
        f64::INFINITY,
        f64::NEG_INFINITY,
        f64::INFINITY,
        f64::NEG_INFINITY,
    );
    for p in v {
        l = fmin(l, p[0]);
        r = fmax(r, p[0]);
        b = fmin(b, p[1]);
        t = fmax(t, p[1]);
    }
    BB {
        l: l - 0.0,
        b: b - 0.0,
        r: r + 0.0,
        t: t + 0.0,
    }
}

/// Bounding box of the agent disk (`cpBBNewForCircle`).
pub(super) fn circle_bb(c: [f64; 2]) -> BB {
    BB {
        l: c[0] - AGENT_RADIUS,
        b: c[1] - AGENT_RADIUS,
        r: c[0] + AGENT_RADIUS,
        t: c[1] + AGENT_RADIUS,
    }
}

/// Chipmunk's body transform (`SetTransform`): rotation and the body-origin translation.
#[derive(Clone, Copy, Debug)]
pub(super) struct Transform {
    pub cos: f64,
    pub sin: f64,
    pub tx: f64,
    pub ty: f64,
}

impl Transform {
    #[inline]
    pub(super) fn point(&self, v: [f64; 2]) -> [f64; 2] {
        // cpTransformPoint with a = cos, b = sin, c = −sin, d = cos.
        [
            self.cos * v[0] + -self.sin * v[1] + self.tx,
            self.sin * v[0] + self.cos * v[1] + self.ty,
        ]
    }
    #[inline]
    pub(super) fn vect(&self, v: [f64; 2]) -> [f64; 2] {
        [
            self.cos * v[0] + -self.sin * v[1],
            self.sin * v[0] + self.cos * v[1],
        ]
    }
}

/// Narrow-phase result for one pair: normal (a → block) and up to two contacts
/// `(point on a, point on the block, key)`.
pub(super) struct Collision {
    pub n: [f64; 2],
    pub points: [([f64; 2], [f64; 2], u8); 2],
    pub count: usize,
}

/// Disk (centre `c`, radius 15) against block polygon `k`: Chipmunk's `CircleToPoly`.
pub(super) fn circle_poly(
    c: [f64; 2],
    t: &Transform,
    origin: [f64; 2],
    k: usize,
) -> Option<Collision> {
    let [x0, x1, y0, y1] = RECTS[k];
    // Centre in the block's local frame.
    let d = sub(c, origin);
    let l = [t.cos * d[0] + t.sin * d[1], -t.sin * d[0] + t.cos * d[1]];
    let q = [l[0].clamp(x0, x1), l[1].clamp(y0, y1)];
    let (n, dist, pb);
    if q == l {
        // Centre inside: leave through the nearest edge (EPA's minimum translation).
        let pen = [l[0] - x0, x1 - l[0], l[1] - y0, y1 - l[1]];
        let (mut e, mut m) = (0, pen[0]);
        for (i, &p) in pen.iter().enumerate().skip(1) {
            if p < m {
                e = i;
                m = p;
            }
        }
        let (out, proj) = match e {
            0 => ([-1.0, 0.0], [x0, l[1]]),
            1 => ([1.0, 0.0], [x1, l[1]]),
            2 => ([0.0, -1.0], [l[0], y0]),
            _ => ([0.0, 1.0], [l[0], y1]),
        };
        n = t.vect([-out[0], -out[1]]);
        dist = -m;
        pb = t.point(proj);
    } else {
        pb = t.point(q);
        let clamped_x = q[0] != l[0];
        let clamped_y = q[1] != l[1];
        if clamped_x && clamped_y {
            // Vertex region: the normal points from the centre to the vertex.
            let delta = sub(pb, c);
            let len = dot(delta, delta).sqrt();
            n = scale(delta, 1.0 / (len + f64::MIN_POSITIVE));
            dist = len;
        } else {
            // Edge region: the edge normal, pointing into the polygon.
            let out = if clamped_x {
                if l[0] < x0 { [-1.0, 0.0] } else { [1.0, 0.0] }
            } else if l[1] < y0 {
                [0.0, -1.0]
            } else {
                [0.0, 1.0]
            };
            n = t.vect([-out[0], -out[1]]);
            dist = dot(n, sub(pb, c));
        }
    }
    if dist > AGENT_RADIUS {
        return None;
    }
    let p1 = add(c, scale(n, AGENT_RADIUS));
    Some(Collision {
        n,
        points: [(p1, pb, 0), ([0.0; 2], [0.0; 2], 0)],
        count: 1,
    })
}

/// Wall `w` against a block polygon with world vertices `v`, world plane normals `pn` and bounding
/// box `bb`: Chipmunk's `SegmentToPoly` (segment radius 2, polygon radius 0) and `ContactPoints`.
/// `id` is the GJK simplex cached for this shape pair; it is updated whether or not they touch.
pub(super) fn wall_poly(
    w: usize,
    v: &[[f64; 2]; 4],
    pn: &[[f64; 2]; 4],
    bb: &BB,
    id: &mut u32,
) -> Option<Collision> {
    let (a, b) = WALLS[w];
    // The closest points of the wall's centre segment and the polygon decide the normal: the
    // wall's normal along its length, the radial direction past its end points, EPA's minimum
    // translation once the polygon crosses the centre line (docs/reference/gym-pusht.md §3).
    let cp = gjk::segment_poly(a, b, v, &wall_bb(w), bb, *id);
    *id = cp.id;
    let n = cp.n;
    if cp.d - WALL_RADIUS - 0.0 > 0.0 {
        return None;
    }
    // Support edge of the segment along n (Chipmunk's SupportEdgeForSegment), with endpoint ids.
    let ((e1a, ka), (e1b, kb)) = if dot(WALL_TN[w], n) > 0.0 {
        ((a, 0u8), (b, 1u8))
    } else {
        ((b, 1), (a, 0))
    };
    // Support edge of the polygon along −n (SupportEdgeForPoly).
    let m = [-n[0], -n[1]];
    let mut i1 = 0;
    let mut max = f64::NEG_INFINITY;
    for (i, p) in v.iter().enumerate() {
        let dd = dot(*p, m);
        if dd > max {
            max = dd;
            i1 = i;
        }
    }
    let (i0, i2) = ((i1 + 3) % 4, (i1 + 1) % 4);
    let (ea, eb) = if dot(m, pn[i1]) > dot(m, pn[i2]) {
        (i0, i1)
    } else {
        (i1, i2)
    };
    let (e2a, e2b) = (v[ea], v[eb]);
    // ContactPoints: project each edge's endpoints onto the other, clamped, and keep the
    // overlapping pairs.
    let r1 = WALL_RADIUS;
    let d_e1_a = cross(e1a, n);
    let d_e1_b = cross(e1b, n);
    let d_e2_a = cross(e2a, n);
    let d_e2_b = cross(e2b, n);
    let e1_denom = 1.0 / (d_e1_b - d_e1_a + f64::MIN_POSITIVE);
    let e2_denom = 1.0 / (d_e2_b - d_e2_a + f64::MIN_POSITIVE);
    let clamp01 = |f: f64| fmax(0.0, fmin(f, 1.0));
    let lerp = |p: [f64; 2], q: [f64; 2], t: f64| add(scale(p, 1.0 - t), scale(q, t));
    let mut c = Collision {
        n,
        points: [([0.0; 2], [0.0; 2], 0); 2],
        count: 0,
    };
    let candidates = [
        (d_e2_b, d_e1_a, kb_key(ka, eb)),
        (d_e2_a, d_e1_b, kb_key(kb, ea)),
    ];
    for (d2, d1, key) in candidates {
        let t1 = (d2 - d_e1_a) * e1_denom;
        let t2 = (d1 - d_e2_a) * e2_denom;
        let p1 = add(scale(n, r1), lerp(e1a, e1b, clamp01(t1)));
        let p2 = add(scale(n, -0.0), lerp(e2a, e2b, clamp01(t2)));
        if dot(sub(p2, p1), n) <= 0.0 {
            c.points[c.count] = (p1, p2, key);
            c.count += 1;
        }
    }
    (c.count > 0).then_some(c)
}

/// Contact key of a wall contact: (segment endpoint id, polygon vertex id), Chipmunk's
/// `CP_HASH_PAIR` of the two feature hashes.
pub(super) fn kb_key(seg_end: u8, vertex: usize) -> u8 {
    seg_end * 8 + vertex as u8
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn wall_normal_table_is_chipmunks() {
        for w in 0..4 {
            let (got, want) = (WALL_TN[w], wall_tn(w));
            assert_eq!(got.map(f64::to_bits), want.map(f64::to_bits), "wall {w}");
        }
    }
}
