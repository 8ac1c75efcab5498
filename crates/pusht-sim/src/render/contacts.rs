//! The collision-point marks of gym-pusht's frames: where the last substep's contacts are.
//!
//! pymunk's `debug_draw` also draws, for every contact of every arbiter of the last step, a short
//! segment from `p1 − 2n` to `p2 + 2n` (`p1` on the agent or wall, `p2` on the block, `n` the
//! normal towards the block), antialiased, in (231, 76, 60) (`docs/reference/gym-pusht.md` §8).
//! The last substep finds its contacts at the positions the step ends with, so they follow from
//! the scene: Chipmunk's narrow phase for the disk against the two block polygons (closest point,
//! one contact within the radius) and for the walls (radius 2) against the polygons (the two
//! support edges clipped against each other, up to two contacts), as the simulator computes
//! them. Marks overlap only where contacts coincide; the blend order (arbiter order) changes a
//! mark there by at most one level.

use crate::geometry::{AGENT_RADIUS, Pose, WALL_RADIUS, WALLS};

/// Local rectangles `[x0, x1, y0, y1]` of the bar and the stem.
const RECTS: [[f64; 4]; 2] = [[-60.0, 60.0, 0.0, 30.0], [-15.0, 15.0, 30.0, 120.0]];
/// Local vertices of the two polygons in pymunk's stored order (counter-clockwise in y-down).
const POLY: [[[f64; 2]; 4]; 2] = [
    [[-60.0, 0.0], [60.0, 0.0], [60.0, 30.0], [-60.0, 30.0]],
    [[-15.0, 30.0], [15.0, 30.0], [15.0, 120.0], [-15.0, 120.0]],
];
/// Local outward normal of the edge ending at vertex `i` (Chipmunk's splitting planes).
const PLANE_N: [[f64; 2]; 4] = [[-1.0, 0.0], [0.0, -1.0], [1.0, 0.0], [0.0, 1.0]];
/// Each wall as (axis of its normal, coordinate of its centre line), in [`WALLS`] order.
const WALL_AXIS: [(usize, f64); 4] = [(0, 5.0), (1, 5.0), (0, 506.0), (1, 506.0)];
/// Half-length of a mark beyond the contact points (`d = 2` in `cpSpaceDebugDraw`).
const MARK: f64 = 2.0;
/// Most marks at once: 2 disk contacts and 2 per wall–polygon pair.
pub(crate) const MAX_MARKS: usize = 2 + 4 * 2 * 2;

/// The marks of one scene, as segment end points in world pixels.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Marks {
    pub segs: [([f64; 2], [f64; 2]); MAX_MARKS],
    pub len: usize,
}

impl Marks {
    fn push(&mut self, p1: [f64; 2], p2: [f64; 2], n: [f64; 2]) {
        self.segs[self.len] = (
            [p1[0] + n[0] * -MARK, p1[1] + n[1] * -MARK],
            [p2[0] + n[0] * MARK, p2[1] + n[1] * MARK],
        );
        self.len += 1;
    }
}

/// The block body's rotation and origin (Chipmunk's `cpTransform` of the pose).
struct Frame {
    cos: f64,
    sin: f64,
    o: [f64; 2],
}

impl Frame {
    fn point(&self, v: [f64; 2]) -> [f64; 2] {
        [
            self.cos * v[0] + -self.sin * v[1] + self.o[0],
            self.sin * v[0] + self.cos * v[1] + self.o[1],
        ]
    }
    fn vect(&self, v: [f64; 2]) -> [f64; 2] {
        [
            self.cos * v[0] + -self.sin * v[1],
            self.sin * v[0] + self.cos * v[1],
        ]
    }
}

fn dot(a: [f64; 2], b: [f64; 2]) -> f64 {
    a[0] * b[0] + a[1] * b[1]
}
fn cross(a: [f64; 2], b: [f64; 2]) -> f64 {
    a[0] * b[1] - a[1] * b[0]
}
fn sub(a: [f64; 2], b: [f64; 2]) -> [f64; 2] {
    [a[0] - b[0], a[1] - b[1]]
}
fn add(a: [f64; 2], b: [f64; 2]) -> [f64; 2] {
    [a[0] + b[0], a[1] + b[1]]
}
fn scale(a: [f64; 2], s: f64) -> [f64; 2] {
    [a[0] * s, a[1] * s]
}

/// The collision marks of the agent at `agent` (left out unless `with_agent`) and the block at
/// `block`.
pub(crate) fn marks(agent: [f64; 2], block: &Pose, with_agent: bool) -> Marks {
    let (sin, cos) = block.angle.sin_cos();
    let f = Frame {
        cos,
        sin,
        o: [block.x, block.y],
    };
    let mut m = Marks {
        segs: [([0.0; 2], [0.0; 2]); MAX_MARKS],
        len: 0,
    };
    if with_agent {
        for k in 0..2 {
            disk_polygon(agent, &f, k, &mut m);
        }
    }
    let verts = POLY.map(|p| p.map(|v| f.point(v)));
    let normals = PLANE_N.map(|n| f.vect(n));
    for w in 0..4 {
        for v in &verts {
            wall_polygon(w, v, &normals, &mut m);
        }
    }
    m
}

/// Disk against polygon `k`: the closest point of the rectangle (or, from inside, the nearest
/// edge) and one contact when it lies within the radius.
fn disk_polygon(c: [f64; 2], f: &Frame, k: usize, m: &mut Marks) {
    let [x0, x1, y0, y1] = RECTS[k];
    let d = sub(c, f.o);
    let l = [f.cos * d[0] + f.sin * d[1], -f.sin * d[0] + f.cos * d[1]];
    let q = [l[0].clamp(x0, x1), l[1].clamp(y0, y1)];
    let (n, dist, pb);
    if q == l {
        let depth = [l[0] - x0, x1 - l[0], l[1] - y0, y1 - l[1]];
        let mut e = 0;
        for i in 1..4 {
            if depth[i] < depth[e] {
                e = i;
            }
        }
        let (out, proj) = match e {
            0 => ([-1.0, 0.0], [x0, l[1]]),
            1 => ([1.0, 0.0], [x1, l[1]]),
            2 => ([0.0, -1.0], [l[0], y0]),
            _ => ([0.0, 1.0], [l[0], y1]),
        };
        n = f.vect([-out[0], -out[1]]);
        dist = -depth[e];
        pb = f.point(proj);
    } else {
        pb = f.point(q);
        let (cx, cy) = (q[0] != l[0], q[1] != l[1]);
        if cx && cy {
            let delta = sub(pb, c);
            let len = dot(delta, delta).sqrt();
            n = scale(delta, 1.0 / (len + f64::MIN_POSITIVE));
            dist = len;
        } else {
            let out = if cx {
                if l[0] < x0 { [-1.0, 0.0] } else { [1.0, 0.0] }
            } else if l[1] < y0 {
                [0.0, -1.0]
            } else {
                [0.0, 1.0]
            };
            n = f.vect([-out[0], -out[1]]);
            dist = dot(n, sub(pb, c));
        }
    }
    if dist <= AGENT_RADIUS {
        m.push(add(c, scale(n, AGENT_RADIUS)), pb, n);
    }
}

/// Wall `w` against a polygon with world vertices `v` and plane normals `pn`: the normal of the
/// shallower side, then the wall's and the polygon's support edges clipped against each other.
fn wall_polygon(w: usize, v: &[[f64; 2]; 4], pn: &[[f64; 2]; 4], m: &mut Marks) {
    let (axis, line) = WALL_AXIS[w];
    let lo = v.iter().map(|p| p[axis]).fold(f64::INFINITY, f64::min);
    let hi = v.iter().map(|p| p[axis]).fold(f64::NEG_INFINITY, f64::max);
    let sign = if (line + WALL_RADIUS) - lo <= hi - (line - WALL_RADIUS) {
        1.0
    } else {
        -1.0
    };
    let mut n = [0.0; 2];
    n[axis] = sign;
    let d = v
        .iter()
        .map(|p| (p[axis] - line) * sign)
        .fold(f64::INFINITY, f64::min);
    if d - WALL_RADIUS > 0.0 {
        return;
    }
    // The wall's support edge along n, oriented by its stored normal.
    let (a, b) = WALLS[w];
    let dir = sub(b, a);
    let u = scale(dir, 1.0 / dot(dir, dir).sqrt());
    let (e1a, e1b) = if dot([u[1], -u[0]], n) > 0.0 {
        (a, b)
    } else {
        (b, a)
    };
    // The polygon's support edge along −n: the extreme vertex and its flatter neighbour edge.
    let mn = [-n[0], -n[1]];
    let mut i1 = 0;
    let mut best = f64::NEG_INFINITY;
    for (i, p) in v.iter().enumerate() {
        let s = dot(*p, mn);
        if s > best {
            best = s;
            i1 = i;
        }
    }
    let (i0, i2) = ((i1 + 3) % 4, (i1 + 1) % 4);
    let (ea, eb) = if dot(mn, pn[i1]) > dot(mn, pn[i2]) {
        (i0, i1)
    } else {
        (i1, i2)
    };
    let (e2a, e2b) = (v[ea], v[eb]);
    let (d1a, d1b) = (cross(e1a, n), cross(e1b, n));
    let (d2a, d2b) = (cross(e2a, n), cross(e2b, n));
    let den1 = 1.0 / (d1b - d1a + f64::MIN_POSITIVE);
    let den2 = 1.0 / (d2b - d2a + f64::MIN_POSITIVE);
    // C's `cpfmax(0, cpfmin(t, 1))`.
    let clamp01 = |t: f64| {
        let t = if t < 1.0 { t } else { 1.0 };
        if 0.0 > t { 0.0 } else { t }
    };
    let lerp = |p: [f64; 2], q: [f64; 2], t: f64| add(scale(p, 1.0 - t), scale(q, t));
    for (d2, d1) in [(d2b, d1a), (d2a, d1b)] {
        let t1 = clamp01((d2 - d1a) * den1);
        let t2 = clamp01((d1 - d2a) * den2);
        let p1 = add(scale(n, WALL_RADIUS), lerp(e1a, e1b, t1));
        let p2 = add(scale(n, -0.0), lerp(e2a, e2b, t2));
        if dot(sub(p2, p1), n) <= 0.0 {
            m.push(p1, p2, n);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn marks_only_where_shapes_touch() {
        // Agent pressed 1 px into the bar's top edge, block far from the walls.
        let block = Pose::new(256.0, 300.0, 0.0);
        let m = marks([256.0, 286.0], &block, true);
        assert_eq!(m.len, 1);
        let (a, b) = m.segs[0];
        // From the agent's surface point 2 px back, to the bar's top edge 2 px in (n = +y).
        assert!(
            (a[1] - 299.0).abs() < 1e-9 && (b[1] - 302.0).abs() < 1e-9,
            "{a:?} {b:?}"
        );
        assert_eq!(marks([100.0, 100.0], &block, true).len, 0);
        // The bar's left end pushed into the left wall: two contacts (the edge's two corners).
        let m = marks([400.0, 400.0], &Pose::new(66.0, 200.0, 0.0), true);
        assert_eq!(m.len, 2);
    }
}
