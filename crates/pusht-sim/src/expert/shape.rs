//! The T as the planner sees it: signed distance, outline edges, convex hull, and the block frame.
//!
//! Everything is in the block's local frame (body origin at the top-centre of the bar, y down, the
//! 8 outline vertices of [`crate::geometry::LOCAL_VERTICES`]) unless a function says otherwise;
//! [`Frame`] maps between local and world coordinates for one block pose.

use super::vec2::{add, dist_to_segment, rotate, sub};
use crate::geometry::Pose;

/// The T's two rectangles `[x0, x1, y0, y1]` (bar, stem), local px.
const RECTS: [[f64; 4]; 2] = [[-60.0, 60.0, 0.0, 30.0], [-15.0, 15.0, 30.0, 120.0]];

/// The T's outline as one polygon (8 vertices, the two concave corners at (±15, 30)).
pub(crate) const OUTLINE: [[f64; 2]; 8] = [
    [-60.0, 0.0],
    [60.0, 0.0],
    [60.0, 30.0],
    [15.0, 30.0],
    [15.0, 120.0],
    [-15.0, 120.0],
    [-15.0, 30.0],
    [-60.0, 30.0],
];

/// Vertices of the T's convex hull, in outline order.
pub(crate) const HULL: [[f64; 2]; 6] = [
    [-60.0, 0.0],
    [60.0, 0.0],
    [60.0, 30.0],
    [15.0, 120.0],
    [-15.0, 120.0],
    [-60.0, 30.0],
];

/// Signed distance from a local point to the T: positive outside, negative inside (minus the
/// distance to the outline).
pub(crate) fn signed_distance(p: [f64; 2]) -> f64 {
    let mut outside = f64::INFINITY;
    let mut inside = false;
    for r in &RECTS {
        let dx = (r[0] - p[0]).max(p[0] - r[1]);
        let dy = (r[2] - p[1]).max(p[1] - r[3]);
        if dx <= 0.0 && dy <= 0.0 {
            inside = true;
            break;
        }
        outside = outside.min(dx.max(0.0).hypot(dy.max(0.0)));
    }
    if !inside {
        return outside;
    }
    // Inside the union: the depth is the distance to the outline (the shared bar/stem edge is not
    // part of it).
    let mut d = f64::INFINITY;
    for i in 0..OUTLINE.len() {
        d = d.min(dist_to_segment(
            p,
            OUTLINE[i],
            OUTLINE[(i + 1) % OUTLINE.len()],
        ));
    }
    -d
}

/// The direction (one of 64) in which a local point gets `clearance` px away from the T in the
/// shortest straight move, and that move's length; for an agent that overlaps the block.
pub(crate) fn exit_direction(p: [f64; 2], clearance: f64) -> ([f64; 2], f64) {
    let mut best = ([0.0, -1.0], f64::INFINITY);
    for k in 0..64 {
        let a = std::f64::consts::TAU * k as f64 / 64.0;
        let d = [a.cos(), a.sin()];
        // 0.5 px steps; the T is 120 px wide, so 300 px always gets out.
        let mut t = 0.0;
        while t < 300.0 && signed_distance([p[0] + t * d[0], p[1] + t * d[1]]) < clearance {
            t += 0.5;
        }
        if t < best.1 {
            best = (d, t);
        }
    }
    best
}

/// A block pose as a rigid transform, with its sine and cosine computed once.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Frame {
    origin: [f64; 2],
    angle: f64,
}

impl Frame {
    /// The frame of a block pose.
    pub(crate) fn new(pose: &Pose) -> Self {
        Self {
            origin: [pose.x, pose.y],
            angle: pose.angle,
        }
    }

    /// Local point → world point.
    #[inline]
    pub(crate) fn to_world(self, l: [f64; 2]) -> [f64; 2] {
        add(self.origin, rotate(l, self.angle))
    }

    /// Local direction → world direction.
    #[inline]
    pub(crate) fn dir_to_world(self, l: [f64; 2]) -> [f64; 2] {
        rotate(l, self.angle)
    }

    /// World point → local point.
    #[inline]
    pub(crate) fn to_local(self, w: [f64; 2]) -> [f64; 2] {
        rotate(sub(w, self.origin), -self.angle)
    }

    /// Signed distance from a world point to the T at this pose.
    #[inline]
    pub(crate) fn signed_distance(self, w: [f64; 2]) -> f64 {
        signed_distance(self.to_local(w))
    }
}

/// A node of the inflated convex hull: a point `margin / cos(half step)` away from hull corner
/// `corner`, so that the polygon through the nodes encloses the hull's disk-offset by `margin`.
#[derive(Clone, Copy, Debug)]
pub(crate) struct HullNode {
    /// Local position.
    pub pos: [f64; 2],
    /// Index into [`HULL`] of the corner the node rounds.
    pub corner: usize,
}

/// The nodes of the convex hull inflated by `margin`, in hull order; each corner is rounded by
/// nodes at most `max_arc` radians apart.
pub(crate) fn inflated_hull(margin: f64, max_arc: f64) -> Vec<HullNode> {
    let n = HULL.len();
    let outward = |i: usize| {
        // Outward normal of edge i → i+1: the hull is traversed with its interior on the +perp side.
        let e = sub(HULL[(i + 1) % n], HULL[i]);
        let len = e[0].hypot(e[1]);
        [e[1] / len, -e[0] / len]
    };
    let mut nodes = Vec::new();
    for i in 0..n {
        let a = outward((i + n - 1) % n);
        let b = outward(i);
        let a0 = a[1].atan2(a[0]);
        let mut sweep = b[1].atan2(b[0]) - a0;
        while sweep < 0.0 {
            sweep += std::f64::consts::TAU;
        }
        let pieces = (sweep / max_arc).ceil().max(1.0);
        let r = margin / (sweep / (2.0 * pieces)).cos();
        for j in 0..=(pieces as usize) {
            let t = a0 + sweep * j as f64 / pieces;
            nodes.push(HullNode {
                pos: [HULL[i][0] + r * t.cos(), HULL[i][1] + r * t.sin()],
                corner: i,
            });
        }
    }
    nodes
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn signed_distance_of_known_points() {
        assert_eq!(signed_distance([0.0, -10.0]), 10.0);
        assert_eq!(signed_distance([70.0, 40.0]), 10.0f64.hypot(10.0));
        assert_eq!(signed_distance([0.0, 60.0]), -15.0);
        assert_eq!(signed_distance([-37.5, 75.0]), 22.5);
        // Just above the shared bar/stem edge (not part of the outline) the depth is to the
        // concave corners.
        assert_eq!(signed_distance([0.0, 25.0]), -(15.0f64.hypot(5.0)));
        // From the centre of gravity, 20 px clear: sideways and a little down, away from the bar
        // (straight sideways stays 15 px under it); 35 px would be enough without the bar.
        let (d, t) = exit_direction([0.0, 45.0], 20.0);
        assert!(
            d[0].abs() > 0.95 && d[1] > 0.0 && (35.0..=40.0).contains(&t),
            "{d:?} {t}"
        );
    }

    #[test]
    fn inflated_hull_keeps_its_distance() {
        let nodes = inflated_hull(24.0, 0.5);
        for w in nodes.windows(2) {
            // Every point on the polygon is at least `margin` from the T.
            for k in 0..=10 {
                let t = k as f64 / 10.0;
                let p = [
                    w[0].pos[0] + t * (w[1].pos[0] - w[0].pos[0]),
                    w[0].pos[1] + t * (w[1].pos[1] - w[0].pos[1]),
                ];
                assert!(signed_distance(p) >= 24.0 - 1e-9, "{p:?}");
            }
        }
        let f = Frame::new(&Pose::new(100.0, 50.0, 0.7));
        let w = f.to_world([10.0, 20.0]);
        let l = f.to_local(w);
        assert!((l[0] - 10.0).abs() < 1e-12 && (l[1] - 20.0).abs() < 1e-12);
    }
}
