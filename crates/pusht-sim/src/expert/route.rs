//! Approach routing: the shortest path for the target around the T, in a visibility graph.
//!
//! Nodes are the corners of the T's convex hull inflated by `hull_margin` (each corner rounded by
//! a few nodes), the route's start (the current target) and end (the start of the run-in), and
//! the points of the inflated hull nearest to the start and to the end (so that a start close to
//! the middle of a long face can step straight out). An edge is usable when every point on it
//! keeps `route_clearance` px from the T; near an endpoint that is itself closer (a target that
//! just pushed, a run-in point inside a concave corner) the required clearance grows from that
//! endpoint's at half the distance travelled, so a route may leave the block at an angle but not
//! slide along it. Dijkstra on the dense graph (about 20 nodes) gives the route.

use super::shape::{Frame, HULL, HullNode, inflated_hull};
use super::vec2::{axpy, dist, dot, sub};

/// Spacing of the clearance samples along an edge (px).
const SAMPLE: f64 = 3.0;
/// Rate at which the required clearance grows away from a close endpoint.
const SLOPE: f64 = 0.5;
/// Largest angle between two nodes of a rounded corner (rad).
const MAX_ARC: f64 = 0.55;

/// A point a route passes through.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Via {
    /// World position.
    pub pos: [f64; 2],
    /// The hull corner (index into the hull, and its world position) that the node rounds, or
    /// `None` for a point on a face of the inflated hull.
    pub corner: Option<(usize, [f64; 2])>,
}

/// A route from the start to an end point.
#[derive(Clone, Debug, Default)]
pub(crate) struct Route {
    /// Points visited between start and end, in order.
    pub via: Vec<Via>,
    /// Length of the polyline start → via → end (px).
    pub length: f64,
}

/// The visibility graph of one block pose and one start point.
pub(crate) struct Router {
    local: Vec<HullNode>,
    frame: Frame,
    clearance: f64,
    /// Node positions: ring `0..n`, start projection `n`, end projection `n + 1`, start `n + 2`,
    /// end `n + 3`.
    pos: Vec<[f64; 2]>,
    sd: Vec<f64>,
    /// Hull corners in world coordinates.
    corners: [[f64; 2]; 6],
    /// `m × m` edge lengths (`INFINITY` when blocked), `m = n + 4`.
    adj: Vec<f64>,
    best: Vec<f64>,
    prev: Vec<usize>,
    done: Vec<bool>,
}

impl Router {
    /// A router for hull margin `margin` and edge clearance `clearance`.
    pub(crate) fn new(margin: f64, clearance: f64) -> Self {
        let local = inflated_hull(margin, MAX_ARC);
        let m = local.len() + 4;
        Self {
            local,
            frame: Frame::new(&crate::geometry::Pose::default()),
            clearance,
            pos: vec![[0.0; 2]; m],
            sd: vec![0.0; m],
            corners: [[0.0; 2]; 6],
            adj: vec![f64::INFINITY; m * m],
            best: vec![0.0; m],
            prev: vec![0; m],
            done: vec![false; m],
        }
    }

    fn ring(&self) -> usize {
        self.local.len()
    }

    fn set_edge(&mut self, i: usize, j: usize) {
        let m = self.pos.len();
        let d = self.edge(self.pos[i], self.sd[i], self.pos[j], self.sd[j]);
        self.adj[i * m + j] = d;
        self.adj[j * m + i] = d;
    }

    /// The point of the inflated hull's boundary nearest to world point `w`.
    fn projection(&self, w: [f64; 2]) -> [f64; 2] {
        let l = self.frame.to_local(w);
        let n = self.ring();
        let mut best = (f64::INFINITY, l);
        for i in 0..n {
            let (a, b) = (self.local[i].pos, self.local[(i + 1) % n].pos);
            let d = sub(b, a);
            let len2 = dot(d, d);
            let t = if len2 > 0.0 {
                (dot(sub(l, a), d) / len2).clamp(0.0, 1.0)
            } else {
                0.0
            };
            let q = axpy(a, t, d);
            let e = dist(q, l);
            if e < best.0 {
                best = (e, q);
            }
        }
        self.frame.to_world(best.1)
    }

    /// Prepares the graph for a block frame and a start point.
    pub(crate) fn prepare(&mut self, frame: Frame, start: [f64; 2]) {
        self.frame = frame;
        let n = self.ring();
        for i in 0..n {
            self.pos[i] = frame.to_world(self.local[i].pos);
        }
        for (c, h) in self.corners.iter_mut().zip(HULL) {
            *c = frame.to_world(h);
        }
        self.pos[n] = self.projection(start);
        self.pos[n + 2] = start;
        for i in [n, n + 2] {
            self.sd[i] = frame.signed_distance(self.pos[i]);
        }
        for i in 0..n {
            self.sd[i] = frame.signed_distance(self.pos[i]);
        }
        self.adj.fill(f64::INFINITY);
        for i in 0..n {
            for j in (i + 1)..n {
                self.set_edge(i, j);
            }
        }
        for i in (0..n).chain([n]) {
            self.set_edge(n + 2, i);
        }
        for i in 0..n {
            self.set_edge(n, i);
        }
    }

    /// Length of the edge `a → b` if it keeps its clearance, else `INFINITY`.
    fn edge(&self, a: [f64; 2], sa: f64, b: [f64; 2], sb: f64) -> f64 {
        let len = dist(a, b);
        let d = sub(b, a);
        let steps = (len / SAMPLE).ceil().max(1.0) as usize;
        for k in 0..=steps {
            let x = len * k as f64 / steps as f64;
            let need = self
                .clearance
                .min(sa + SLOPE * x)
                .min(sb + SLOPE * (len - x));
            let t = if len > 0.0 { x / len } else { 0.0 };
            if self.frame.signed_distance(axpy(a, t, d)) < need - 1e-9 {
                return f64::INFINITY;
            }
        }
        len
    }

    /// Whether the straight edge between two arbitrary points keeps the clearance rule.
    #[cfg(test)]
    pub(crate) fn clear(&self, a: [f64; 2], b: [f64; 2]) -> bool {
        let (sa, sb) = (self.frame.signed_distance(a), self.frame.signed_distance(b));
        self.edge(a, sa, b, sb).is_finite()
    }

    /// The shortest route from the prepared start to `end`, or `None` if `end` is unreachable.
    pub(crate) fn route(&mut self, end: [f64; 2]) -> Option<Route> {
        let n = self.ring();
        let m = self.pos.len();
        let (ep, s, e) = (n + 1, n + 2, n + 3);
        self.pos[ep] = self.projection(end);
        self.pos[e] = end;
        for i in [ep, e] {
            self.sd[i] = self.frame.signed_distance(self.pos[i]);
        }
        for i in 0..=s {
            self.set_edge(e, i);
        }
        for i in 0..=s {
            if i != ep {
                self.set_edge(ep, i);
            }
        }
        self.best.fill(f64::INFINITY);
        self.done.fill(false);
        self.best[s] = 0.0;
        loop {
            let mut u = usize::MAX;
            let mut bu = f64::INFINITY;
            for (k, (&b, &d)) in self.best.iter().zip(&self.done).enumerate() {
                if !d && b < bu {
                    bu = b;
                    u = k;
                }
            }
            if u == usize::MAX || u == e {
                break;
            }
            self.done[u] = true;
            for v in 0..m {
                let w = self.adj[u * m + v];
                if !self.done[v] && bu + w < self.best[v] {
                    self.best[v] = bu + w;
                    self.prev[v] = u;
                }
            }
        }
        if !self.best[e].is_finite() {
            return None;
        }
        let mut via = Vec::new();
        let mut k = self.prev[e];
        while k != s {
            let corner = (k < n).then(|| {
                let c = self.local[k].corner;
                (c, self.corners[c])
            });
            via.push(Via {
                pos: self.pos[k],
                corner,
            });
            k = self.prev[k];
        }
        via.reverse();
        Some(Route {
            via,
            length: self.best[e],
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::Pose;

    #[test]
    fn routes_go_around_the_block() {
        let mut r = Router::new(24.0, 19.0);
        let frame = Frame::new(&Pose::new(256.0, 200.0, 0.0));
        // From above the bar to below the stem: must go around.
        r.prepare(frame, [256.0, 140.0]);
        let route = r.route([256.0, 360.0]).unwrap();
        assert!(!route.via.is_empty());
        assert!(route.length > 220.0 + 40.0, "{}", route.length);
        for v in &route.via {
            assert!(frame.signed_distance(v.pos) >= 24.0 - 1e-9);
        }
        // Two points on the same side: straight.
        let direct = r.route([300.0, 150.0]).unwrap();
        assert!(direct.via.is_empty());
        assert!((direct.length - dist([256.0, 140.0], [300.0, 150.0])).abs() < 1e-9);
    }

    #[test]
    fn a_start_inside_the_block_must_back_out() {
        let mut r = Router::new(24.0, 19.0);
        let frame = Frame::new(&Pose::new(256.0, 200.0, 0.0));
        // Target 5 px inside the top of the bar: sliding along the face is blocked, backing out is not.
        r.prepare(frame, [256.0, 205.0]);
        assert!(!r.clear([256.0, 205.0], [316.0, 204.0]));
        assert!(r.clear([256.0, 205.0], [250.0, 160.0]));
        // And a route to the far end of the face exists (out to the inflated hull, then along it).
        let route = r.route([330.0, 185.0]).unwrap();
        assert!(!route.via.is_empty());
    }

    #[test]
    fn a_start_close_to_a_face_steps_out() {
        // 17 px above the middle of the top face (closer than the clearance): the route to a run-in
        // point at the face's end steps out through the projection node.
        let mut r = Router::new(24.0, 19.0);
        let frame = Frame::new(&Pose::new(256.0, 200.0, 0.0));
        r.prepare(frame, [256.0, 183.0]);
        let route = r.route([320.0, 170.0]).expect("a route");
        assert!(
            route.via.first().is_some_and(|v| v.corner.is_none()),
            "{:?}",
            route.via
        );
    }
}
