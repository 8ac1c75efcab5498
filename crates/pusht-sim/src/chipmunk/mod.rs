//! The part of Chipmunk 7 that Push-T uses, re-implemented for one quasi-static block.
//!
//! gym-pusht steps a pymunk (Chipmunk 7.0.3) space with a kinematic disk, a dynamic T of two
//! polygons and four static wall segments. This module reproduces `cpSpaceStep` for exactly that
//! world, in `f64` like Chipmunk (`cpFloat = double`), with the same order of operations:
//!
//! 1. integrate positions: block `p += (v + v_bias)·dt`, `a += (w + w_bias)·dt` (the velocity
//!    solved in the *previous* substep), bias velocities reset; the agent is moved by the caller;
//! 2. narrow phase at the new positions: disk–polygon (closest point, one contact) and
//!    segment–polygon (GJK / EPA between the wall's centre segment and the polygon for the normal,
//!    then the polygon's support edge against a wall of radius 2, up to two contacts);
//! 3. arbiter update: contacts keep the accumulated impulse of the contact with the same feature
//!    key in the cached arbiter (kept for `collision_persistence = 3` steps);
//! 4. pre-step: effective mass `1/k`, bias `−β·min(0, dist + slop)/dt` with `slop = 0.1`,
//!    `β = 1 − collision_bias^dt`;
//! 5. integrate velocities: `damping = 0^dt = 0`, so the block starts every solve at rest;
//! 6. warm start with the cached impulses (not on an arbiter's first collision);
//! 7. 10 sequential-impulse iterations (normal impulse and position-bias impulse; friction is 0).
//!
//! Contact pairs are found and solved in Chipmunk's order, which its `cpBBTree` broad phase
//! determines (see [`bbtree`]); it matters as soon as two contacts are active at once.
//! Disk–polygon closest points are computed in closed form (Chipmunk uses GJK/EPA; the results
//! agree to rounding). Wall contacts run Chipmunk's GJK / EPA ([`gjk`], with the simplex cached
//! per broad-phase pair) and `ContactPoints` clipping operation for operation: a wall is a capsule,
//! and where a T corner is squeezed past a wall's end its normal is radial, not the wall's
//! (`docs/reference/gym-pusht.md` §3).

mod bbtree;
mod collide;
mod gjk;
mod vec2;

use crate::geometry::{BLOCK_COG, BLOCK_INERTIA, BLOCK_MASS, Pose};
use bbtree::{AGENT, BAR, BBTree, STEM};
use collide::{PLANE_N, POLY, Transform, circle_bb, circle_poly, poly_bb, wall_bb, wall_poly};
use vec2::{add, cross, dot, fmax, fmin, perp, scale, sub};

/// Chipmunk's `collisionSlop` as pymunk sets it (`0.1f`, a C float).
const SLOP: f64 = 0.1f32 as f64;
/// Solver iterations (`space.iterations`, pymunk default 10).
const ITERATIONS: usize = 10;
/// Steps an arbiter stays cached after its last contact (`collisionPersistence`).
const PERSISTENCE: u64 = 3;

/// `collisionBias = cpfpow(1.0f - 0.1f, 60.0f)`: the base is a C `float` subtraction (0.9f, not
/// 1 − (double)0.1f), raised to the 60th power in `double` (pymunk reports 0.0017970074436457143).
fn collision_bias() -> f64 {
    f64::from(1.0f32 - 0.1f32).powf(60.0)
}

/// Number of shape pairs that can collide: agent with bar and stem, then 4 walls × 2 polygons.
const PAIRS: usize = 10;

#[derive(Clone, Copy, Debug, Default, PartialEq)]
struct Contact {
    /// Contact point on shape a (agent or wall) relative to its body position.
    r1: [f64; 2],
    /// Contact point on the block relative to its centre of gravity.
    r2: [f64; 2],
    n_mass: f64,
    bias: f64,
    j_bias: f64,
    jn_acc: f64,
    /// Feature key for warm starting (Chipmunk's contact hash).
    key: u8,
}

/// One contact as the solver iterates it: the arbiter's normal and shape-a velocity copied in.
#[derive(Clone, Copy, Debug, Default)]
struct Row {
    r2: [f64; 2],
    n: [f64; 2],
    va: [f64; 2],
    n_mass: f64,
    bias: f64,
    j_bias: f64,
    jn_acc: f64,
}

#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
enum ArbState {
    #[default]
    First,
    Normal,
    Cached,
}

#[derive(Clone, Copy, Debug, Default, PartialEq)]
struct Arbiter {
    exists: bool,
    state: ArbState,
    /// Step stamp of the last collision.
    stamp: u64,
    /// Normal from shape a to the block.
    n: [f64; 2],
    contacts: [Contact; 2],
    count: usize,
}

/// The block body in Chipmunk's representation: centre-of-gravity position `p` and angle `a`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Block {
    pub p: [f64; 2],
    pub a: f64,
    v: [f64; 2],
    w: f64,
    v_bias: [f64; 2],
    w_bias: f64,
}

impl Block {
    /// A block at rest with centre of gravity `p` and angle `a`.
    pub fn at_rest(p: [f64; 2], a: f64) -> Self {
        Self {
            p,
            a,
            v: [0.0; 2],
            w: 0.0,
            v_bias: [0.0; 2],
            w_bias: 0.0,
        }
    }

    fn transform(&self) -> Transform {
        let (sin, cos) = self.a.sin_cos();
        let c = BLOCK_COG;
        Transform {
            cos,
            sin,
            tx: self.p[0] - (c[0] * cos - c[1] * sin),
            ty: self.p[1] - (c[0] * sin + c[1] * cos),
        }
    }

    /// The body-origin pose (pymunk's `body.position`, `body.angle`).
    pub fn pose(&self) -> Pose {
        let t = self.transform();
        Pose::new(t.tx, t.ty, self.a)
    }
}

/// The Chipmunk space of one episode: the block, the cached arbiters and the step stamp.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct Space {
    pub block: Block,
    arbiters: [Arbiter; PAIRS],
    /// Pairs with contacts in the last step, in Chipmunk's solve order (`space->arbiters`).
    active: [u8; PAIRS],
    n_active: usize,
    tree: BBTree,
    stamp: u64,
    /// Length of the previous step (0 before the first step: no warm start, `dt_coef = 0`).
    prev_dt: f64,
    bias_coef: f64,
}

impl Space {
    /// A fresh space (no cached contacts) with the block at rest.
    pub fn new(block: Block) -> Self {
        // The broad phase as gym-pusht's `_setup` leaves it: agent at (256, 400), block at
        // (256, 300) with angle 0, both at rest (the reset then moves the bodies without reindexing).
        let t0 = Block::at_rest([256.0, 345.0], 0.0).transform();
        let v0: [[[f64; 2]; 4]; 2] = POLY.map(|poly| poly.map(|v| t0.point(v)));
        let tree = BBTree::new(
            &[wall_bb(0), wall_bb(1), wall_bb(2), wall_bb(3)],
            circle_bb([256.0, 400.0]),
            poly_bb(&v0[0]),
            poly_bb(&v0[1]),
        );
        Self {
            block,
            arbiters: [Arbiter::default(); PAIRS],
            active: [0; PAIRS],
            n_active: 0,
            tree,
            stamp: 0,
            prev_dt: 0.0,
            bias_coef: 1.0 - collision_bias().powf(crate::physics::DT),
        }
    }

    /// No cached arbiter and the block at rest: a step without contact changes nothing but the
    /// stamp (see [`Self::skip_step`]).
    pub fn is_idle(&self) -> bool {
        let b = &self.block;
        b.v == [0.0; 2]
            && b.w == 0.0
            && b.v_bias == [0.0; 2]
            && b.w_bias == 0.0
            && self.arbiters.iter().all(|a| !a.exists)
    }

    /// What [`Self::step`] does when the space is idle and nothing can collide: advance the stamps
    /// and keep the broad phase up to date (its state decides the order of later contacts).
    pub fn skip_step(&mut self, agent: [f64; 2], agent_v: [f64; 2]) {
        self.stamp += 1;
        self.prev_dt = crate::physics::DT;
        self.n_active = 0;
        let t = self.block.transform();
        let verts: [[[f64; 2]; 4]; 2] = POLY.map(|poly| poly.map(|v| t.point(v)));
        let bbs = [circle_bb(agent), poly_bb(&verts[0]), poly_bb(&verts[1])];
        let bv = self.block.v;
        self.tree
            .reindex_query(bbs, [agent_v, bv, bv], &mut |_, _, _| {});
    }

    /// One `cpSpaceStep(dt)`. The agent has already been moved to `agent` (kinematic position
    /// integration) and moves with `agent_v`. Returns the number of solved contact points
    /// (pymunk's per-substep `len(arbiter.contact_point_set.points)` summed over arbiters).
    pub fn step(&mut self, agent: [f64; 2], agent_v: [f64; 2]) -> u32 {
        let dt = crate::physics::DT;
        // Arbiters solved in the previous step become NORMAL (Chipmunk resets the active list).
        for a in self.arbiters.iter_mut() {
            if a.exists && a.stamp == self.stamp && a.state != ArbState::Cached {
                a.state = ArbState::Normal;
            }
        }
        self.stamp += 1;
        let prev_dt = std::mem::replace(&mut self.prev_dt, dt);

        // 1. Integrate the block's position with the velocity of the last solve.
        let b = &mut self.block;
        b.p = add(b.p, scale(add(b.v, b.v_bias), dt));
        b.a += (b.w + b.w_bias) * dt;
        b.v_bias = [0.0; 2];
        b.w_bias = 0.0;
        let t = b.transform();
        let origin = [t.tx, t.ty];
        let verts: [[[f64; 2]; 4]; 2] = POLY.map(|poly| poly.map(|v| t.point(v)));

        // 2.–3. Broad phase in Chipmunk's order, narrow phase, arbiter update.
        let bbs = [circle_bb(agent), poly_bb(&verts[0]), poly_bb(&verts[1])];
        let bv = self.block.v;
        let mut visits = [(0u8, 0u8, 0u8); 32];
        let mut n_visits = 0;
        self.tree
            .reindex_query(bbs, [agent_v, bv, bv], &mut |x, y, slot| {
                if n_visits < visits.len() {
                    visits[n_visits] = (x, y, slot);
                    n_visits += 1;
                }
            });
        let planes: [[[f64; 2]; 4]; 2] = [PLANE_N.map(|n| t.vect(n)); 2];
        let shape_bb = |id: u8| match id {
            AGENT => bbs[0],
            BAR => bbs[1],
            STEM => bbs[2],
            w => wall_bb(w as usize),
        };
        self.n_active = 0;
        for &(x, y, slot) in &visits[..n_visits] {
            let (lo, hi) = (x.min(y), x.max(y));
            // Agent–wall pairs have two infinite masses and bar–stem share a body: never solved.
            let pair = match (lo, hi) {
                (AGENT, BAR) => 0,
                (AGENT, STEM) => 1,
                (w, p) if w < AGENT && (p == BAR || p == STEM) => {
                    2 + 2 * w as usize + (p - BAR) as usize
                }
                _ => continue,
            };
            if !shape_bb(x).intersects(&shape_bb(y))
                || self.active[..self.n_active].contains(&(pair as u8))
            {
                continue;
            }
            let hit = if pair < 2 {
                circle_poly(agent, &t, origin, pair)
            } else {
                let k = (pair - 2) % 2;
                let mut id = self.tree.pair_id(slot);
                let hit = wall_poly((pair - 2) / 2, &verts[k], &planes[k], &bbs[1 + k], &mut id);
                self.tree.set_pair_id(slot, id);
                hit
            };
            let Some(hit) = hit else { continue };
            let a_pos = if pair < 2 { agent } else { [0.0; 2] };
            let arb = &mut self.arbiters[pair];
            let mut contacts = [Contact::default(); 2];
            for (i, &(p1, p2, key)) in hit.points[..hit.count].iter().enumerate() {
                let mut jn = 0.0;
                if arb.exists {
                    for old in &arb.contacts[..arb.count] {
                        if old.key == key {
                            jn = old.jn_acc;
                        }
                    }
                }
                contacts[i] = Contact {
                    r1: sub(p1, a_pos),
                    r2: sub(p2, self.block.p),
                    jn_acc: jn,
                    key,
                    ..Contact::default()
                };
            }
            if !arb.exists || arb.state == ArbState::Cached {
                arb.state = ArbState::First;
            }
            arb.exists = true;
            arb.stamp = self.stamp;
            arb.n = hit.n;
            arb.contacts = contacts;
            arb.count = hit.count;
            self.active[self.n_active] = pair as u8;
            self.n_active += 1;
        }
        // Cache filter: arbiters without contact this step are cached, then dropped.
        for a in self
            .arbiters
            .iter_mut()
            .filter(|a| a.exists && a.stamp != self.stamp)
        {
            a.state = ArbState::Cached;
            if self.stamp - a.stamp >= PERSISTENCE {
                *a = Arbiter::default();
            }
        }

        // 4. Pre-step.
        let i_inv = 1.0 / BLOCK_INERTIA;
        let m_inv = 1.0 / BLOCK_MASS;
        let bp = self.block.p;
        for &pair in &self.active[..self.n_active] {
            let pair = pair as usize;
            let arb = &mut self.arbiters[pair];
            let a_pos = if pair < 2 { agent } else { [0.0; 2] };
            let body_delta = sub(bp, a_pos);
            let n = arb.n;
            for con in &mut arb.contacts[..arb.count] {
                let rcn = cross(con.r2, n);
                let k = 0.0 + (m_inv + i_inv * rcn * rcn);
                con.n_mass = 1.0 / k;
                let dist = dot(add(sub(con.r2, con.r1), body_delta), n);
                con.bias = -self.bias_coef * fmin(0.0, dist + SLOP) / dt;
                con.j_bias = 0.0;
            }
        }

        // 5. Integrate velocities: damping 0 stops the block.
        let b = &mut self.block;
        b.v = [0.0; 2];
        b.w = 0.0;

        // 6. Warm start.
        let dt_coef = if prev_dt == 0.0 { 0.0 } else { dt / prev_dt };
        for &pair in &self.active[..self.n_active] {
            let arb = &self.arbiters[pair as usize];
            if arb.state == ArbState::First {
                continue;
            }
            for con in &arb.contacts[..arb.count] {
                let j = scale(scale(arb.n, con.jn_acc), dt_coef);
                b.v = add(b.v, scale(j, m_inv));
                b.w += i_inv * cross(con.r2, j);
            }
        }

        // 7. Sequential impulses over the active contacts gathered in solve order into one flat
        // list (the block's velocities live in locals; same operations and order as Chipmunk).
        let mut rows = [Row::default(); 2 * PAIRS];
        let mut n_rows = 0;
        for &pair in &self.active[..self.n_active] {
            let pair = pair as usize;
            let arb = &self.arbiters[pair];
            let va = if pair < 2 { agent_v } else { [0.0; 2] };
            for con in &arb.contacts[..arb.count] {
                rows[n_rows] = Row {
                    r2: con.r2,
                    n: arb.n,
                    va,
                    n_mass: con.n_mass,
                    bias: con.bias,
                    j_bias: con.j_bias,
                    jn_acc: con.jn_acc,
                };
                n_rows += 1;
            }
        }
        let rows = &mut rows[..n_rows];
        let (mut v, mut w, mut v_bias, mut w_bias) = (b.v, b.w, b.v_bias, b.w_bias);
        let mut n_points = 0u32;
        for _ in 0..ITERATIONS {
            for con in rows.iter_mut() {
                let n = con.n;
                let vb2 = add(v_bias, scale(perp(con.r2), w_bias));
                let vr = sub(add(v, scale(perp(con.r2), w)), con.va);
                let vbn = dot(vb2, n);
                let vrn = dot(vr, n);
                let jbn = (con.bias - vbn) * con.n_mass;
                let jbn_old = con.j_bias;
                con.j_bias = fmax(jbn_old + jbn, 0.0);
                let jn = -vrn * con.n_mass;
                let jn_old = con.jn_acc;
                con.jn_acc = fmax(jn_old + jn, 0.0);
                let jb = scale(n, con.j_bias - jbn_old);
                v_bias = add(v_bias, scale(jb, m_inv));
                w_bias += i_inv * cross(con.r2, jb);
                let j = scale(n, con.jn_acc - jn_old);
                v = add(v, scale(j, m_inv));
                w += i_inv * cross(con.r2, j);
            }
        }
        let mut k = 0;
        for &pair in &self.active[..self.n_active] {
            let arb = &mut self.arbiters[pair as usize];
            for con in &mut arb.contacts[..arb.count] {
                (con.j_bias, con.jn_acc) = (rows[k].j_bias, rows[k].jn_acc);
                k += 1;
            }
        }
        (b.v, b.w, b.v_bias, b.w_bias) = (v, w, v_bias, w_bias);
        for &pair in &self.active[..self.n_active] {
            let pair = pair as usize;
            let arb = &self.arbiters[pair];
            {
                n_points += arb.count as u32;
            }
        }
        n_points
    }
}
