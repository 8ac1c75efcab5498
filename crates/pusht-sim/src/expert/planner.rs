//! The planner: picks the next push primitive by simulation, in two stages, from a snapshot.
//!
//! 1. **Screening.** Every candidate (contact, direction) × push speed is simulated cheaply: the
//!    agent is teleported to the pre-contact point already moving at the push speed
//!    ([`PushTEnv::set_agent`]), the target runs ahead of it at that speed, and after each of up to
//!    `push_steps` steps the cost `C` (mean distance of the T's 8 outline vertices to the goal's)
//!    is read. The approach is not simulated; its length comes from the route
//!    ([`super::route`]). Score of a push of `k` steps: `(C_now − C_k) / (steps + step_penalty)`,
//!    `steps` = estimated approach + `k`; a push that reaches coverage > 0.95 scores above every
//!    other, the shortest first.
//! 2. **Exact re-simulation.** The `top_k` best are re-simulated from the real state with the full
//!    smooth path ([`super::curve`]): departure turn, route, run-in and push, every target rounded
//!    to `f32` as it will be recorded. The best by the same score (now with exact steps and cost)
//!    is the plan. Because the planner's model is the environment itself, executing the plan
//!    reproduces the simulation bit for bit.
//!
//! Ties are broken by a random key per candidate, drawn from the episode's stream. With a
//! `choice_temperature` the plan is drawn among the exactly simulated primitives that make progress
//! instead of always the best; with a style ([`super::style`]) speeds are scaled and each edge's
//! progress weighted.

use super::candidates::{Candidate, candidates};
use super::curve::{self, Spec, Speeds, Turn};
use super::params::ValidExpertParams;
use super::route::{Router, Via};
use super::shape::Frame;
use super::style::Style;
use super::vec2::{angle_between, axpy, cross, dist, dot, sub, unit};
use crate::env::{PushTEnv, Snapshot};
use crate::error::Result;
use crate::geometry::{AGENT_RADIUS, GOAL_POSE, Pose, WORLD_SIZE, vertices};
use rand::{Rng, RngExt};
use std::sync::LazyLock;

/// Score of a primitive that reaches the goal, minus its steps.
const SUCCESS_SCORE: f64 = 1e6;

/// Steps of the next departure simulated when scoring the end of a push.
const LOOK_AHEAD: usize = 3;

static GOAL_VERTICES: LazyLock<[[f64; 2]; 8]> = LazyLock::new(|| vertices(&GOAL_POSE));

/// The planner's cost of a block pose: mean distance of its 8 outline vertices to the goal's (px).
pub fn pose_cost(pose: &Pose) -> f64 {
    let v = vertices(pose);
    v.iter()
        .zip(GOAL_VERTICES.iter())
        .map(|(a, b)| dist(*a, *b))
        .sum::<f64>()
        / 8.0
}

/// Where the target is and how it moves (the previous action and the move that led to it).
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Cursor {
    /// Last target (or the agent, before the first action).
    pub pos: [f64; 2],
    /// Direction of the last target move, if any.
    pub heading: Option<[f64; 2]>,
    /// Length of the last target move (px/step).
    pub speed: f64,
}

/// A chosen primitive: the targets to apply, in order.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct Plan {
    /// Targets (already clamped to the world and rounded to `f32`).
    pub targets: Vec<[f64; 2]>,
    /// Whether the last target reaches the goal.
    pub success: bool,
}

/// A screened (candidate, speed) with the score of its best push length.
#[derive(Clone, Copy, Debug)]
struct Item {
    cand: usize,
    speed: usize,
    score: f64,
    key: u64,
}

/// Orders by score (descending), then by the random key.
fn better(a: (f64, u64), b: (f64, u64)) -> bool {
    a.0 > b.0 || (a.0 == b.0 && a.1 > b.1)
}

/// The target as it will be recorded: inside the window and representable in `f32`.
pub(crate) fn quantize(t: [f64; 2]) -> [f64; 2] {
    t.map(|x| f64::from(x.clamp(0.0, WORLD_SIZE) as f32))
}

fn in_world(p: [f64; 2]) -> bool {
    p.iter().all(|x| (0.0..=WORLD_SIZE).contains(x))
}

/// Planner state reused across the plans of an episode (scratch environment, buffers).
pub(crate) struct Planner {
    p: ValidExpertParams,
    style: Style,
    router: Router,
    cands: Vec<Candidate>,
    items: Vec<Item>,
    scratch: PushTEnv,
    corners: Vec<(Turn, [f64; 2])>,
}

impl Planner {
    pub(crate) fn new(p: &ValidExpertParams, style: Style) -> Result<Self> {
        Ok(Self {
            style,
            router: Router::new(p.hull_margin, p.route_clearance),
            cands: Vec::new(),
            items: Vec::new(),
            scratch: PushTEnv::new(p.env.clone())?,
            corners: Vec::new(),
            p: p.clone(),
        })
    }

    fn speeds(&self, push: f64) -> Speeds {
        Speeds {
            cruise: self.cruise_speed(),
            entry: self.p.entry_speed * self.style.speed_scale,
            push,
            max_turn: self.p.max_turn,
            accel: self.p.accel,
        }
    }

    /// Plans the next primitive from `env`'s state with the target at `cursor`; `None` when no
    /// candidate is reachable.
    pub(crate) fn plan<R: Rng + ?Sized>(
        &mut self,
        env: &PushTEnv,
        cursor: &Cursor,
        rng: &mut R,
    ) -> Result<Option<Plan>> {
        let snap = env.snapshot();
        let pose = env.block_pose();
        let frame = Frame::new(&pose);
        let c0 = pose_cost(&pose);
        let remaining = env.max_episode_steps().saturating_sub(env.steps());
        if remaining == 0 {
            return Ok(None);
        }
        candidates(&self.p, rng, &mut self.cands);
        self.router.prepare(frame, cursor.pos);
        self.screen(&snap, frame, c0, cursor, rng)?;

        // Stage 2: exact re-simulation of the best few; if none of them makes progress, the
        // next few (up to three batches).
        self.items
            .sort_by(|a, b| b.score.total_cmp(&a.score).then(b.key.cmp(&a.key)));
        let mut best: Option<((f64, u64), Plan)> = None;
        // Every exactly simulated primitive that makes progress (for the tempered choice).
        let mut options: Vec<(f64, Plan)> = Vec::new();
        let tempered = self.p.choice_temperature > 0.0;
        let k = self.p.top_k;
        for i in 0..self.items.len().min(3 * k) {
            if i % k == 0 && best.as_ref().is_some_and(|b| b.0.0 > 0.0) {
                break;
            }
            let item = self.items[i];
            let Some((score, plan)) = self.exact(&snap, frame, c0, cursor, item, remaining)? else {
                continue;
            };
            if tempered && score > 0.0 {
                options.push((score, plan.clone()));
            }
            if best.as_ref().is_none_or(|b| better((score, item.key), b.0)) {
                best = Some(((score, item.key), plan));
            }
        }
        let Some(((top, _), plan)) = best else {
            return Ok(None);
        };
        if !tempered || top > SUCCESS_SCORE / 2.0 || options.len() < 2 {
            return Ok(Some(plan));
        }
        Ok(Some(self.tempered_choice(top, options, rng)))
    }

    /// Cruise speed of the episode (its style's scale applied).
    fn cruise_speed(&self) -> f64 {
        self.p.cruise_speed * self.style.speed_scale
    }

    /// Push speed `si` of the episode (its style's scale applied).
    fn push_speed(&self, si: usize) -> f64 {
        self.p.push_speeds[si] * self.style.speed_scale
    }

    /// Draws one of `options` (scores > 0, the best `top`) with weight
    /// `exp((s / top − 1) / choice_temperature)`.
    fn tempered_choice<R: Rng + ?Sized>(
        &self,
        top: f64,
        mut options: Vec<(f64, Plan)>,
        rng: &mut R,
    ) -> Plan {
        let t = self.p.choice_temperature;
        let weight = |s: f64| ((s / top - 1.0) / t).exp();
        let mut u = rng.random::<f64>() * options.iter().map(|(s, _)| weight(*s)).sum::<f64>();
        let mut pick = options.len() - 1;
        for (i, (s, _)) in options.iter().enumerate() {
            let w = weight(*s);
            if u < w {
                pick = i;
                break;
            }
            u -= w;
        }
        options.swap_remove(pick).1
    }

    /// The candidate's pre-contact point, push direction and run-in start in world coordinates,
    /// if they lie in the window and the run-in clears the T.
    fn placed(&self, frame: Frame, c: &Candidate) -> Option<([f64; 2], [f64; 2], [f64; 2])> {
        let pw = frame.to_world(c.precontact);
        let dw = frame.dir_to_world(c.dir);
        let ew = axpy(pw, -self.p.entry_length, dw);
        if !in_world(pw) || !in_world(ew) {
            return None;
        }
        let need = AGENT_RADIUS + 0.5 * self.p.contact_gap;
        let n = (self.p.entry_length / 2.0).ceil().max(1.0) as usize;
        let clear = (0..=n).all(|k| {
            frame.signed_distance(axpy(ew, self.p.entry_length * k as f64 / n as f64, dw)) >= need
        });
        clear.then_some((pw, dw, ew))
    }

    /// Stage 1: fills `self.items` with the best push length of every candidate × speed.
    fn screen<R: Rng + ?Sized>(
        &mut self,
        snap: &Snapshot,
        frame: Frame,
        c0: f64,
        cursor: &Cursor,
        rng: &mut R,
    ) -> Result<()> {
        self.items.clear();
        for ci in 0..self.cands.len() {
            let Some((pw, dw, ew)) = self.placed(frame, &self.cands[ci]) else {
                continue;
            };
            let Some(route) = self.router.route(ew) else {
                continue;
            };
            let first = route.via.first().map_or(ew, |v| v.pos);
            let turn = match (cursor.heading, unit(sub(first, cursor.pos))) {
                (Some(h), Some(d)) => angle_between(h, d) / self.p.max_turn,
                _ => 0.0,
            };
            let approach = (route.length + self.p.entry_length) / self.cruise_speed() + turn;
            let edge = self.cands[ci].edge;
            for si in 0..self.p.push_speeds.len() {
                let v = self.push_speed(si);
                self.scratch.restore(snap);
                // Moving at the push speed, with the target two steps ahead (the PD's lag).
                self.scratch
                    .set_agent(pw, [dw[0] * v * 10.0, dw[1] * v * 10.0])?;
                let mut best = f64::NEG_INFINITY;
                for k in 1..=self.p.push_steps[si] {
                    let r = self.scratch.step(axpy(pw, v * f64::from(k + 2), dw))?;
                    let steps = approach + f64::from(k);
                    let score = if r.success {
                        SUCCESS_SCORE - steps
                    } else {
                        let gain = (c0 - pose_cost(&r.obs.block())) / (steps + self.p.step_penalty);
                        self.style.weigh(gain, edge)
                    };
                    best = best.max(score);
                    if r.success {
                        break;
                    }
                }
                self.items.push(Item {
                    cand: ci,
                    speed: si,
                    score: best,
                    key: rng.next_u64(),
                });
            }
        }
        Ok(())
    }

    /// Stage 2 for one item: the full path simulated from the real state. Every step of the push
    /// is a possible end of the primitive; each is scored after a short look-ahead of the next
    /// primitive's departure turn (the agent lags its target, so the block keeps moving for a
    /// step or two after the push), and the best end is kept.
    fn exact(
        &mut self,
        snap: &Snapshot,
        frame: Frame,
        c0: f64,
        cursor: &Cursor,
        item: Item,
        remaining: u32,
    ) -> Result<Option<(f64, Plan)>> {
        let Some((pw, dw, ew)) = self.placed(frame, &self.cands[item.cand]) else {
            return Ok(None);
        };
        let Some(route) = self.router.route(ew) else {
            return Ok(None);
        };
        self.corner_turns(&route.via, cursor.pos, ew);
        let v = self.push_speed(item.speed);
        let edge = self.cands[item.cand].edge;
        let kmax = self.p.push_steps[item.speed];
        let spec = Spec {
            start: cursor.pos,
            heading: cursor.heading,
            corners: &self.corners,
            entry: ew,
            precontact: pw,
            dir: dw,
            // Long enough for the agent, which lags the target, to push its `kmax` steps.
            push_len: v * f64::from(kmax + 12),
            turn_radius: self.p.turn_radius,
            arrival_radius: self.p.arrival_radius,
        };
        let path = curve::build(&spec, &self.speeds(v));
        self.scratch.restore(snap);
        let mut sampler = curve::Sampler::new(cursor.speed);
        let mut targets = Vec::new();
        // Best end so far: (score, number of targets, look-ahead targets that reach the goal).
        let mut best: Option<(f64, usize, Vec<[f64; 2]>)> = None;
        let mut look = Vec::new();
        while (targets.len() as u32) < remaining {
            let agent = self.scratch.agent_pos();
            let Some(t) =
                sampler.next(&path, agent, self.p.accel, self.p.max_step, self.p.max_lead)
            else {
                break;
            };
            let t = quantize(t);
            let r = self.scratch.step(t)?;
            targets.push(t);
            let n = targets.len();
            if r.success {
                best = Some((SUCCESS_SCORE - n as f64, n, Vec::new()));
                break;
            }
            if sampler.position() < path.push_start() {
                continue;
            }
            let progress = dot(sub(self.scratch.agent_pos(), pw), dw);
            let left = remaining as usize - n;
            let (cost, reached) = self.look_ahead(t, dw, sampler.speed(), left, &mut look)?;
            let score = match reached {
                Some(m) => SUCCESS_SCORE - (n + m) as f64,
                None => self
                    .style
                    .weigh((c0 - cost) / (n as f64 + self.p.step_penalty), edge),
            };
            if best.as_ref().is_none_or(|b| score > b.0) {
                let tail = if reached.is_some() {
                    look.clone()
                } else {
                    Vec::new()
                };
                best = Some((score, n, tail));
            }
            if reached.is_some() || progress >= v * f64::from(kmax) {
                break;
            }
        }
        let Some((score, n, tail)) = best else {
            return Ok(None);
        };
        targets.truncate(n);
        let success = score > SUCCESS_SCORE / 2.0;
        targets.extend(tail);
        Ok(Some((score, Plan { targets, success })))
    }

    /// Simulates, from the scratch environment's state, the first steps of the departure turn
    /// that will follow a push ending at target `last` with heading `h` and speed `speed`, and
    /// restores the state. Returns the cost after them and, if the goal was reached, after how
    /// many steps (its targets are left in `out`).
    fn look_ahead(
        &mut self,
        last: [f64; 2],
        h: [f64; 2],
        speed: f64,
        left: usize,
        out: &mut Vec<[f64; 2]>,
    ) -> Result<(f64, Option<usize>)> {
        let saved = self.scratch.snapshot();
        out.clear();
        let r = self.p.turn_radius;
        let step = (speed + self.p.accel)
            .min(r * self.p.max_turn)
            .min(self.p.max_step);
        let theta = step / r;
        // Turn away from the block's centre of gravity, like most departures.
        let cog = Frame::new(&self.scratch.block_pose()).to_world(crate::geometry::BLOCK_COG);
        let side = if cross(h, sub(cog, last)) > 0.0 {
            -1.0
        } else {
            1.0
        };
        let m = super::vec2::scale(super::vec2::perp(h), side);
        let mut reached = None;
        for i in 1..=LOOK_AHEAD.min(left) {
            let a = theta * i as f64;
            let t = quantize(axpy(axpy(last, r * a.sin(), h), r * (1.0 - a.cos()), m));
            out.push(t);
            if self.scratch.step(t)?.success {
                reached = Some(i);
                break;
            }
        }
        let cost = pose_cost(&self.scratch.block_pose());
        self.scratch.restore(&saved);
        Ok((cost, reached))
    }

    /// The turns of a route: one circle of radius `hull_margin` per hull corner the route's
    /// nodes round (turning the way the route goes around it), and a fillet of radius
    /// `arrival_radius` at a point on a face.
    fn corner_turns(&mut self, via: &[Via], start: [f64; 2], end: [f64; 2]) {
        self.corners.clear();
        let r = self.p.hull_margin;
        let mut k = 0;
        while k < via.len() {
            let before = if k == 0 { start } else { via[k - 1].pos };
            let Some((corner, c)) = via[k].corner else {
                let w = via[k].pos;
                let after = via.get(k + 1).map_or(end, |v| v.pos);
                let turn = match (unit(sub(w, before)), unit(sub(after, w))) {
                    (Some(a), Some(b)) if cross(a, b).abs() > 0.05 => {
                        Turn::tangent_at(w, a, self.p.arrival_radius.copysign(cross(a, b)))
                    }
                    _ => Turn::point(w),
                };
                self.corners.push((turn, w));
                k += 1;
                continue;
            };
            let mut last = k;
            while via
                .get(last + 1)
                .is_some_and(|v| v.corner.map(|x| x.0) == Some(corner))
            {
                last += 1;
            }
            let after = via.get(last + 1).map_or(end, |v| v.pos);
            let mid = via[(k + last) / 2].pos;
            // A start or end inside the corner's circle has no tangent to it: keep the route point.
            let turn = if dist(start, c) < r + 1e-6 || dist(end, c) < r + 1e-6 {
                Turn::point(mid)
            } else {
                let d = sub(after, before);
                let rho = if cross(d, sub(c, mid)) > 0.0 { r } else { -r };
                Turn { c, rho }
            };
            self.corners.push((turn, mid));
            k = last + 1;
        }
    }
}
