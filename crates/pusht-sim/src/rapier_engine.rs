//! The rapier2d engine: a rapier world solves the contacts of each 10 ms substep.
//!
//! The environment keeps its state in `f64` (agent position and velocity, block pose) and uses a
//! rapier world only to solve contacts: for each substep that needs it, the block pose and the agent
//! position and velocity are written into the world, rapier steps once, and the block's
//! displacement is read back. Everything else (the PD agent, which is kinematic, the quasi-static
//! block's zero velocity, the order of integration) is done by the environment exactly as pymunk does.
//!
//! World recipe (`docs/reference/rust-notes.md` §2, `docs/reference/gym-pusht.md` §12): four fixed
//! capsule walls of radius 2, a velocity-based kinematic ball of radius 15 (rapier, like Chipmunk, does
//! not collide kinematic with fixed bodies, so the agent passes through walls), a dynamic T of two
//! cuboids with zero density and explicit mass properties (mass 1, CoG (0, 45), inertia 3000), friction
//! and restitution 0 on every collider, sleeping disabled (sleep state would make results depend on
//! history), no gravity, `dt = 0.01`.

use crate::geometry::{
    AGENT_RADIUS, BLOCK_COG, BLOCK_INERTIA, BLOCK_MASS, Pose, WALL_RADIUS, WALLS, needs_solve,
};
use crate::params::{ContactTiming, EnvParams};
use crate::physics::DT;
use rapier2d::glamx::{Pose2, Rot2, Vec2};
use rapier2d::prelude::*;

/// Block half-extents and local centres of its two cuboids (bar, stem).
const BAR: ([f32; 2], [f32; 2]) = ([60.0, 15.0], [0.0, 15.0]);
const STEM: ([f32; 2], [f32; 2]) = ([15.0, 45.0], [0.0, 75.0]);

/// The rapier sets of one Push-T world. `Clone` is the cheap physics snapshot (~2 µs).
#[derive(Clone)]
pub(crate) struct World {
    bodies: RigidBodySet,
    colliders: ColliderSet,
    impulse_joints: ImpulseJointSet,
    multibody_joints: MultibodyJointSet,
    soft_bodies: SoftBodySet,
    islands: IslandManager,
    broad_phase: BroadPhaseBvh,
    narrow_phase: NarrowPhase,
    ccd: CCDSolver,
    agent: RigidBodyHandle,
    block: RigidBodyHandle,
}

/// What one contact solve did to the block.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub(crate) struct Solve {
    /// Displacement of the block origin `(dx, dy)` and rotation `dθ` over the substep.
    pub delta: [f64; 3],
    /// Contact points with a positive normal impulse this substep (agent–block and block–wall).
    pub contacts: u32,
}

#[inline]
fn v2(p: [f64; 2]) -> Vec2 {
    Vec2::new(p[0] as f32, p[1] as f32)
}

/// The rapier pose of a block pose: `f32` translation, rotation from the `f64` sine and cosine
/// (keeps full `f32` precision of the rotation whatever the size of the raw angle).
#[inline]
fn pose32(p: &Pose) -> Pose2 {
    let (s, c) = p.angle.sin_cos();
    Pose2::from_parts(
        v2([p.x, p.y]),
        Rot2 {
            re: c as f32,
            im: s as f32,
        },
    )
}

impl World {
    /// A fresh world with the agent at `agent` and the block at `block`, nothing moving.
    pub fn new(agent: [f64; 2], block: &Pose) -> Self {
        let mut bodies = RigidBodySet::new();
        let mut colliders = ColliderSet::new();
        for (a, b) in WALLS {
            colliders.insert(
                ColliderBuilder::capsule_from_endpoints(v2(a), v2(b), WALL_RADIUS as f32)
                    .friction(0.0)
                    .restitution(0.0),
            );
        }
        let agent_h = bodies.insert(
            RigidBodyBuilder::kinematic_velocity_based()
                .translation(v2(agent))
                .can_sleep(false),
        );
        colliders.insert_with_parent(
            ColliderBuilder::ball(AGENT_RADIUS as f32)
                .friction(0.0)
                .restitution(0.0),
            agent_h,
            &mut bodies,
        );
        let block_h = bodies.insert(
            RigidBodyBuilder::dynamic()
                .pose(pose32(block))
                .can_sleep(false)
                .additional_mass_properties(MassProperties::new(
                    v2(BLOCK_COG),
                    BLOCK_MASS as f32,
                    BLOCK_INERTIA as f32,
                )),
        );
        for (half, centre) in [BAR, STEM] {
            colliders.insert_with_parent(
                ColliderBuilder::cuboid(half[0], half[1])
                    .translation(Vec2::new(centre[0], centre[1]))
                    .density(0.0)
                    .friction(0.0)
                    .restitution(0.0),
                block_h,
                &mut bodies,
            );
        }
        Self {
            bodies,
            colliders,
            impulse_joints: ImpulseJointSet::new(),
            multibody_joints: MultibodyJointSet::new(),
            soft_bodies: SoftBodySet::new(),
            islands: IslandManager::new(),
            broad_phase: BroadPhaseBvh::new(),
            narrow_phase: NarrowPhase::new(),
            ccd: CCDSolver::new(),
            agent: agent_h,
            block: block_h,
        }
    }

    /// One rapier step of `params.dt` with the block at rest at `block` and the agent at `agent`
    /// moving with `agent_vel`; returns the block's displacement over the step.
    ///
    /// The block's velocity is zeroed before the step (pymunk `damping = 0`: quasi-static block).
    /// If the solve leaves the block at rest the displacement is exactly zero, so a substep without
    /// contact never moves the block by rounding.
    pub fn solve(
        &mut self,
        pipeline: &mut PhysicsPipeline,
        params: &IntegrationParameters,
        agent: [f64; 2],
        agent_vel: [f64; 2],
        block: &Pose,
    ) -> Solve {
        let start = pose32(block);
        {
            let b = &mut self.bodies[self.block];
            if *b.position() != start {
                b.set_position(start, false);
            }
            b.set_linvel(Vec2::ZERO, false);
            b.set_angvel(0.0, false);
        }
        {
            let a = &mut self.bodies[self.agent];
            let t = v2(agent);
            if a.translation() != t {
                a.set_translation(t, false);
            }
            a.set_linvel(v2(agent_vel), false);
        }
        pipeline.step(
            Vector::ZERO,
            params,
            &mut self.islands,
            &mut self.broad_phase,
            &mut self.narrow_phase,
            &mut self.bodies,
            &mut self.colliders,
            &mut self.impulse_joints,
            &mut self.multibody_joints,
            &mut self.soft_bodies,
            &mut self.ccd,
            &(),
            &(),
        );
        // Without any contact point the block had no constraint and stays exactly where it was
        // (rapier may still round its pose when re-composing it about the centre of mass).
        let (points, contacts) = self.contact_points();
        if points == 0 {
            return Solve::default();
        }
        let end = self.bodies[self.block].position();
        let (r0, r1) = (start.rotation, end.rotation);
        let (c0, s0, c1, s1) = (r0.re as f64, r0.im as f64, r1.re as f64, r1.im as f64);
        let dtheta = (c0 * s1 - s0 * c1).atan2(c0 * c1 + s0 * s1);
        Solve {
            delta: [
                end.translation.x as f64 - start.translation.x as f64,
                end.translation.y as f64 - start.translation.y as f64,
                dtheta,
            ],
            contacts,
        }
    }

    /// Contact points of the last step: all of them (speculative ones included), and those that
    /// carried a positive normal impulse.
    fn contact_points(&self) -> (u32, u32) {
        let (mut all, mut active) = (0, 0);
        for pair in self.narrow_phase.contact_pairs() {
            if let PairContacts::Rigid(rigid) = &pair.contacts {
                for m in rigid.solver_manifolds() {
                    all += m.points.len() as u32;
                    active += m.points.iter().filter(|p| p.data.impulse > 0.0).count() as u32;
                }
            }
        }
        (all, active)
    }
}

/// rapier integration parameters for the pixel world.
pub(crate) fn integration_parameters(
    length_unit: f32,
    solver_iterations: usize,
) -> IntegrationParameters {
    IntegrationParameters {
        dt: DT as f32,
        length_unit,
        num_solver_iterations: solver_iterations,
        ..IntegrationParameters::default()
    }
}

/// The rapier engine's block state: `f64` pose plus the rapier world used for contact solves.
#[derive(Clone)]
pub(crate) struct RapierBlock {
    pub block: Pose,
    /// Block displacement solved in the last substep and not yet applied (lagged timing).
    pending: [f64; 3],
    /// The rapier world, `None` when it must be rebuilt from the poses before the next solve.
    world: Option<World>,
    /// The contact state is stale: the block was out of reach, or the state was set from outside.
    pub stale: bool,
}

impl RapierBlock {
    /// A block at rest at `block`, its world to be built at the first solve.
    pub fn new(block: Pose) -> Self {
        Self {
            block,
            pending: [0.0; 3],
            world: None,
            stale: true,
        }
    }

    /// One substep. `before` is the agent position at the start of the substep, `v` its velocity.
    pub fn substep(
        &mut self,
        pipeline: &mut PhysicsPipeline,
        ip: &IntegrationParameters,
        params: &EnvParams,
        margin: f64,
        before: [f64; 2],
        v: [f64; 2],
    ) -> u32 {
        let travel = (v[0] * v[0] + v[1] * v[1]).sqrt() * DT;
        let moved = [before[0] + v[0] * DT, before[1] + v[1] * DT];
        let detect_at = match params.timing {
            ContactTiming::Lagged => {
                // Chipmunk's order: positions first (the block with the displacement solved in the
                // previous substep, the agent with its new velocity), then contacts.
                let d = std::mem::take(&mut self.pending);
                if d != [0.0; 3] {
                    self.block.x += d[0];
                    self.block.y += d[1];
                    self.block.angle += d[2];
                }
                moved
            }
            ContactTiming::Immediate => before,
        };
        let near = needs_solve(detect_at, travel, &self.block, margin);
        let mut contacts = 0;
        if near || !params.shortcut {
            if near && self.stale {
                self.world = None;
            }
            let block = self.block;
            let world = self
                .world
                .get_or_insert_with(|| World::new(detect_at, &block));
            let solve = world.solve(pipeline, ip, detect_at, v, &block);
            contacts = solve.contacts;
            match params.timing {
                ContactTiming::Lagged => self.pending = solve.delta,
                ContactTiming::Immediate => {
                    self.block.x += solve.delta[0];
                    self.block.y += solve.delta[1];
                    self.block.angle += solve.delta[2];
                }
            }
        } else {
            // Out of reach: no contact is possible and the block stays at rest. The world is
            // rebuilt from the poses when contact becomes possible again.
            self.world = None;
        }
        self.stale = !near;
        contacts
    }
}
