//! The target's path for one primitive: a smooth curve of arcs and lines, and its speed profile.
//!
//! The curve is a chain of directed circles joined by common tangents (the construction of
//! Dubins paths): a *departure* circle of radius `turn_radius` tangent to the target's current
//! heading (the back-off that curves out of the last push instead of reversing), the rounded
//! hull corners the route passes (radius `hull_margin`, centred on the T's hull corners), and an
//! *arrival* circle tangent to the run-in line. Then the straight run-in to the pre-contact point
//! and the push. Each side of the departure and arrival circles is tried; the shortest valid
//! chain wins, and a chain without tangents degrades to the route's polyline.
//!
//! Speeds: `cruise_speed` on lines, `max_turn · radius` on arcs (so consecutive moves turn by at
//! most `max_turn`), `entry_speed` on the run-in and the push speed on the push, with ramps of
//! `accel` px/step² before every slower part.

use super::vec2::{add, axpy, dist, norm, perp, scale, sub};
use std::f64::consts::TAU;

/// A directed circle: centre and signed radius (`rho > 0` turns towards [`perp`] of the heading,
/// `rho < 0` the other way, `rho = 0` is a point).
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Turn {
    /// Centre.
    pub c: [f64; 2],
    /// Signed radius.
    pub rho: f64,
}

impl Turn {
    /// A point (zero radius).
    pub(crate) fn point(c: [f64; 2]) -> Self {
        Self { c, rho: 0.0 }
    }

    /// The circle of signed radius `rho` tangent to heading `h` at `p`.
    pub(crate) fn tangent_at(p: [f64; 2], h: [f64; 2], rho: f64) -> Self {
        Self {
            c: axpy(p, rho, perp(h)),
            rho,
        }
    }
}

/// The common tangent leaving `a` and entering `b` in their directions: the two touching points.
pub(crate) fn tangent(a: Turn, b: Turn) -> Option<([f64; 2], [f64; 2])> {
    let d = sub(b.c, a.c);
    let len = norm(d);
    if len < 1e-9 {
        return None;
    }
    let u = scale(d, 1.0 / len);
    let w = perp(u);
    let alpha = (b.rho - a.rho) / len;
    if alpha.abs() > 1.0 {
        return None;
    }
    let beta = (1.0 - alpha * alpha).sqrt();
    // m is the left normal of the tangent's direction; a circle's centre lies rho·m from its
    // touching point.
    let m = add(scale(u, alpha), scale(w, beta));
    Some((axpy(a.c, -a.rho, m), axpy(b.c, -b.rho, m)))
}

/// One piece of the curve.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Piece {
    Line {
        a: [f64; 2],
        b: [f64; 2],
    },
    Arc {
        c: [f64; 2],
        r: f64,
        a0: f64,
        sweep: f64,
    },
}

impl Piece {
    fn len(&self) -> f64 {
        match *self {
            Piece::Line { a, b } => dist(a, b),
            Piece::Arc { r, sweep, .. } => r * sweep.abs(),
        }
    }

    fn at(&self, s: f64) -> [f64; 2] {
        match *self {
            Piece::Line { a, b } => {
                let l = dist(a, b);
                if l > 0.0 {
                    axpy(a, s / l, sub(b, a))
                } else {
                    a
                }
            }
            Piece::Arc { c, r, a0, sweep } => {
                let t = a0 + sweep.signum() * s / r;
                [c[0] + r * t.cos(), c[1] + r * t.sin()]
            }
        }
    }
}

/// Touching points of the tangents between consecutive turns of a chain.
type Tangents = Vec<([f64; 2], [f64; 2])>;

/// A curve with a speed limit on every piece.
#[derive(Clone, Debug, Default)]
pub(crate) struct Curve {
    pieces: Vec<(Piece, f64)>,
    starts: Vec<f64>,
    total: f64,
    accel: f64,
    push_start: f64,
}

/// Speed limits of a curve.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Speeds {
    /// Lines of the approach.
    pub cruise: f64,
    /// Run-in.
    pub entry: f64,
    /// Push.
    pub push: f64,
    /// Largest turn per step on arcs (rad).
    pub max_turn: f64,
    /// Ramp (px/step²).
    pub accel: f64,
}

impl Curve {
    fn new(accel: f64) -> Self {
        Self {
            accel,
            ..Self::default()
        }
    }

    fn push_piece(&mut self, p: Piece, limit: f64) {
        let l = p.len();
        if l > 1e-9 {
            self.starts.push(self.total);
            self.total += l;
            self.pieces.push((p, limit));
        }
    }

    fn line(&mut self, a: [f64; 2], b: [f64; 2], limit: f64) {
        self.push_piece(Piece::Line { a, b }, limit);
    }

    /// The arc of `t` from `from` to `to` in `t`'s direction (a point adds nothing).
    fn arc(&mut self, t: Turn, from: [f64; 2], to: [f64; 2], sp: &Speeds) {
        if t.rho == 0.0 {
            return;
        }
        let a0 = (from[1] - t.c[1]).atan2(from[0] - t.c[0]);
        let a1 = (to[1] - t.c[1]).atan2(to[0] - t.c[0]);
        let r = t.rho.abs();
        let sweep = arc_sweep(a0, a1, t.rho);
        self.push_piece(
            Piece::Arc {
                c: t.c,
                r,
                a0,
                sweep,
            },
            sp.cruise.min(sp.max_turn * r),
        );
    }

    /// Arc length at which the push begins (the pre-contact point).
    pub(crate) fn push_start(&self) -> f64 {
        self.push_start
    }

    /// Total length (px).
    pub(crate) fn len(&self) -> f64 {
        self.total
    }

    /// The point at arc length `s` (clamped to the curve).
    pub(crate) fn at(&self, s: f64) -> [f64; 2] {
        let s = s.clamp(0.0, self.total);
        let k = self.starts.partition_point(|&x| x <= s).saturating_sub(1);
        match self.pieces.get(k) {
            Some((p, _)) => p.at(s - self.starts[k]),
            None => [0.0; 2],
        }
    }

    /// The speed allowed at `s`: the current piece's limit, and every later piece's limit plus
    /// the ramp `v² ≤ v_next² + 2·accel·distance`.
    pub(crate) fn limit(&self, s: f64) -> f64 {
        let mut lim = f64::INFINITY;
        for (k, &(p, v)) in self.pieces.iter().enumerate() {
            let (a, b) = (self.starts[k], self.starts[k] + p.len());
            if b <= s {
                continue;
            }
            lim = lim.min(if a <= s {
                v
            } else {
                (v * v + 2.0 * self.accel * (a - s)).sqrt()
            });
        }
        lim
    }
}

/// Angle swept from `a0` to `a1` turning in the direction of `rho`, in `[0, 2π)` or `(−2π, 0]`.
fn arc_sweep(a0: f64, a1: f64, rho: f64) -> f64 {
    let mut d = (a1 - a0).rem_euclid(TAU);
    if d > TAU - 1e-9 {
        d = 0.0;
    }
    if rho > 0.0 {
        d
    } else if d == 0.0 {
        0.0
    } else {
        d - TAU
    }
}

/// What a primitive's path has to join.
#[derive(Clone, Debug)]
pub(crate) struct Spec<'a> {
    /// Current target position.
    pub start: [f64; 2],
    /// Current heading of the target, if it is moving.
    pub heading: Option<[f64; 2]>,
    /// Corners to round on the way (directed circles) and the route point each replaces when the
    /// chain of tangents does not exist.
    pub corners: &'a [(Turn, [f64; 2])],
    /// Start of the run-in.
    pub entry: [f64; 2],
    /// Pre-contact point.
    pub precontact: [f64; 2],
    /// Unit push direction (also the run-in's).
    pub dir: [f64; 2],
    /// Length of the push (px).
    pub push_len: f64,
    /// Radius of the departure turn.
    pub turn_radius: f64,
    /// Radius of the arrival turn.
    pub arrival_radius: f64,
}

/// Builds the curve of `spec` (see the module docs).
pub(crate) fn build(spec: &Spec<'_>, sp: &Speeds) -> Curve {
    let r = spec.turn_radius;
    let deps: Vec<Turn> = match spec.heading {
        Some(h) => vec![
            Turn::tangent_at(spec.start, h, r),
            Turn::tangent_at(spec.start, h, -r),
        ],
        None => vec![Turn::point(spec.start)],
    };
    let ra = spec.arrival_radius;
    let arrs = [
        Turn::tangent_at(spec.entry, spec.dir, ra),
        Turn::tangent_at(spec.entry, spec.dir, -ra),
    ];
    let mut chain: Vec<Turn> = Vec::with_capacity(spec.corners.len() + 2);
    let mut best: Option<(f64, Vec<Turn>, Tangents)> = None;
    for &d in &deps {
        for &a in &arrs {
            chain.clear();
            chain.push(d);
            chain.extend(spec.corners.iter().map(|c| c.0));
            chain.push(a);
            if let Some((len, tans)) = chain_length(&chain, spec.start, spec.entry)
                && best.as_ref().is_none_or(|b| len < b.0)
            {
                best = Some((len, chain.clone(), tans));
            }
        }
    }
    let mut curve = Curve::new(sp.accel);
    match best {
        Some((_, chain, tans)) => {
            let mut from = spec.start;
            for (k, t) in chain.iter().enumerate() {
                let to = if k < tans.len() {
                    tans[k].0
                } else {
                    spec.entry
                };
                curve.arc(*t, from, to, sp);
                if k < tans.len() {
                    curve.line(tans[k].0, tans[k].1, sp.cruise);
                    from = tans[k].1;
                }
            }
        }
        None => {
            // No chain of tangents (e.g. the start inside a corner circle): the route polyline.
            let mut from = spec.start;
            for &(_, p) in spec.corners {
                curve.line(from, p, sp.cruise);
                from = p;
            }
            curve.line(from, spec.entry, sp.cruise);
        }
    }
    curve.line(spec.entry, spec.precontact, sp.entry);
    curve.push_start = curve.total;
    let end = axpy(spec.precontact, spec.push_len, spec.dir);
    curve.line(spec.precontact, end, sp.push);
    curve
}

/// Length of the chain of tangents and arcs from `start` (on the first turn) to `end` (on the
/// last), or `None` if a tangent is missing or a corner would be wound round the wrong way.
fn chain_length(chain: &[Turn], start: [f64; 2], end: [f64; 2]) -> Option<(f64, Tangents)> {
    let mut tans = Vec::with_capacity(chain.len() - 1);
    for w in chain.windows(2) {
        tans.push(tangent(w[0], w[1])?);
    }
    let mut len = 0.0;
    let mut from = start;
    for (k, t) in chain.iter().enumerate() {
        let to = if k < tans.len() { tans[k].0 } else { end };
        if t.rho != 0.0 {
            let a0 = (from[1] - t.c[1]).atan2(from[0] - t.c[0]);
            let a1 = (to[1] - t.c[1]).atan2(to[0] - t.c[0]);
            let sweep = arc_sweep(a0, a1, t.rho).abs();
            // Corners are rounded by less than a half turn; the end turns by less than 1.75 turns.
            let inner = k > 0 && k + 1 < chain.len();
            if (inner && sweep > std::f64::consts::PI) || sweep > 1.75 * std::f64::consts::PI {
                return None;
            }
            len += t.rho.abs() * sweep;
        }
        if k < tans.len() {
            len += dist(tans[k].0, tans[k].1);
            from = tans[k].1;
        }
    }
    Some((len, tans))
}

/// Walks a curve one control step at a time with its speed profile.
#[derive(Clone, Debug)]
pub(crate) struct Sampler {
    s: f64,
    v: f64,
}

impl Sampler {
    /// Starts at the beginning of a curve with the target's current speed (px/step).
    pub(crate) fn new(speed: f64) -> Self {
        Self { s: 0.0, v: speed }
    }

    /// Length of the last move (px/step).
    pub(crate) fn speed(&self) -> f64 {
        self.v
    }

    /// Arc length reached so far.
    pub(crate) fn position(&self) -> f64 {
        self.s
    }

    /// The next target, or `None` once the end was reached. The target advances by at most the
    /// speed profile and `max_step`, and is held back so that it stays within `max_lead` of `agent`.
    pub(crate) fn next(
        &mut self,
        c: &Curve,
        agent: [f64; 2],
        accel: f64,
        max_step: f64,
        max_lead: f64,
    ) -> Option<[f64; 2]> {
        if self.s >= c.len() - 1e-9 {
            return None;
        }
        let mut v = (self.v + accel).min(c.limit(self.s)).min(max_step);
        v = v.min(c.limit(self.s + v).max(0.0));
        let mut s1 = (self.s + v).min(c.len());
        if dist(c.at(s1), agent) > max_lead {
            // The largest advance that keeps the lead (bisection; none: wait for the agent).
            let (mut lo, mut hi) = (self.s, s1);
            for _ in 0..12 {
                let mid = 0.5 * (lo + hi);
                if dist(c.at(mid), agent) > max_lead {
                    hi = mid
                } else {
                    lo = mid
                }
            }
            s1 = lo;
        }
        self.v = s1 - self.s;
        self.s = s1;
        Some(c.at(s1))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::expert::vec2::{angle_between, dot};

    fn speeds() -> Speeds {
        Speeds {
            cruise: 18.0,
            entry: 14.0,
            push: 4.0,
            max_turn: 1.0,
            accel: 6.0,
        }
    }

    #[test]
    fn tangent_touches_both_circles() {
        let a = Turn {
            c: [0.0, 0.0],
            rho: 5.0,
        };
        let b = Turn {
            c: [40.0, 10.0],
            rho: -8.0,
        };
        let (p, q) = tangent(a, b).unwrap();
        assert!((dist(p, a.c) - 5.0).abs() < 1e-9 && (dist(q, b.c) - 8.0).abs() < 1e-9);
        // Perpendicular to both radii.
        let t = sub(q, p);
        assert!(dot(t, sub(p, a.c)).abs() < 1e-9 && dot(t, sub(q, b.c)).abs() < 1e-9);
    }

    #[test]
    fn a_reversal_becomes_a_loop_with_bounded_turns() {
        // Heading +x at the origin; the run-in starts behind, pointing +x again.
        let spec = Spec {
            start: [0.0, 0.0],
            heading: Some([1.0, 0.0]),
            corners: &[],
            entry: [-30.0, 12.0],
            precontact: [-18.0, 12.0],
            dir: [1.0, 0.0],
            push_len: 16.0,
            turn_radius: 6.0,
            arrival_radius: 6.0,
        };
        let c = build(&spec, &speeds());
        let mut s = Sampler::new(4.0);
        let mut pts = vec![[-4.0, 0.0], [0.0, 0.0]];
        let agent = [0.0, 0.0];
        while let Some(p) = s.next(&c, agent, 6.0, 20.0, 1e9) {
            pts.push(p);
        }
        assert_eq!(*pts.last().unwrap(), [-2.0, 12.0]);
        let moves: Vec<[f64; 2]> = pts
            .windows(2)
            .map(|w| sub(w[1], w[0]))
            .filter(|d| norm(*d) > 1e-6)
            .collect();
        for m in moves.windows(2) {
            assert!(angle_between(m[0], m[1]) < 1.2, "{:?}", m);
            assert!(norm(m[1]) <= 20.0 + 1e-9);
        }
    }

    #[test]
    fn sampler_keeps_the_lead() {
        let spec = Spec {
            start: [0.0, 0.0],
            heading: None,
            corners: &[],
            entry: [200.0, 0.0],
            precontact: [212.0, 0.0],
            dir: [1.0, 0.0],
            push_len: 8.0,
            turn_radius: 6.0,
            arrival_radius: 6.0,
        };
        let c = build(&spec, &speeds());
        let mut s = Sampler::new(0.0);
        let mut last = [0.0, 0.0];
        let mut n = 0;
        while let Some(p) = s.next(&c, [0.0, 0.0], 6.0, 20.0, 50.0) {
            assert!(dist(p, [0.0, 0.0]) <= 50.0 + 1e-9);
            last = p;
            n += 1;
            if n > 50 {
                break;
            }
        }
        // The agent never moves here, so the target waits at the lead limit.
        assert!((dist(last, [0.0, 0.0]) - 50.0).abs() < 0.1, "{last:?}");
    }
}
