//! `PushTEnv`: the Push-T environment of gym-pusht / diffusion_policy.
//!
//! One `step(action)` runs 10 substeps of 10 ms. Before each substep the agent's velocity follows
//! the PD law `v += (100·(target − p) − 20·v)·0.01` (semi-implicit Euler, the reference's exact
//! operation order in `f64`); the agent is kinematic, so contacts never slow it. The block is
//! quasi-static: pymunk's `damping = 0` zeroes its velocity before every solve, so it only moves
//! while pushed. The action is an absolute target position and is not clipped (as in the reference).
//! The contacts are solved by the engine chosen in [`EnvParams::engine`] (see the crate docs).
//!
//! ```
//! use pusht_sim::{EnvParams, PushTEnv};
//! let mut env = PushTEnv::new(EnvParams::default()).unwrap();
//! let obs = env.reset(100_000);
//! assert_eq!(obs.state[..2], [235.0, 124.0]);
//! let r = env.step([250.0, 140.0]).unwrap();
//! assert!(r.coverage >= 0.0 && !r.truncated);
//! ```

use crate::chipmunk::{Block, Space};
use crate::coverage::{coverage, is_success, reward};
use crate::error::{Result, check_finite};
use crate::geometry::{BLOCK_COG, Pose, keypoints, needs_solve, vertices, wrap_angle};
use crate::legacy_rng::LegacyRng;
use crate::params::{ContactTiming, Engine, EnvParams, ValidEnvParams};
use crate::physics::{DT, KP, KV, SUBSTEPS};
use crate::rapier_engine::{RapierBlock, integration_parameters};
use rapier2d::prelude::{IntegrationParameters, PhysicsPipeline};

/// How `reset_to_state` places the block (`docs/reference/gym-pusht.md` §7).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ResetOrder {
    /// Position, then angle (gym-pusht always; diffusion_policy's evaluation with `legacy=True`):
    /// setting the angle rotates the block about its centre of gravity, so the body origin ends at
    /// `s[2:4] + c − R(s[4])·c` with `c = (0, 45)`.
    #[default]
    Legacy,
    /// Angle, then position: the body origin is exactly `s[2:4]`. This is how a recorded dataset
    /// state is restored.
    Exact,
}

/// An observation: the reference state vector, plus the raw block angle.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Obs {
    /// `[agent_x, agent_y, block_x, block_y, block_angle mod 2π]` (block position = body origin).
    pub state: [f64; 5],
    /// The block angle as integrated, not wrapped (the dataset's `state[4]`).
    pub angle_raw: f64,
}

impl Obs {
    /// Agent position.
    pub fn agent(&self) -> [f64; 2] {
        [self.state[0], self.state[1]]
    }

    /// Block pose with the raw angle.
    pub fn block(&self) -> Pose {
        Pose::new(self.state[2], self.state[3], self.angle_raw)
    }

    /// The 20-d keypoint observation: diffusion_policy's 9 block keypoints (x, y interleaved), then
    /// the agent position. This is VQ-BeT's Push-T observation (`f32`, like the dataset).
    pub fn keypoint_obs(&self) -> [f32; 20] {
        let mut out = [0.0f32; 20];
        for (i, k) in keypoints(&self.block()).iter().enumerate() {
            out[2 * i] = k[0] as f32;
            out[2 * i + 1] = k[1] as f32;
        }
        out[18] = self.state[0] as f32;
        out[19] = self.state[1] as f32;
        out
    }

    /// gym-pusht's `environment_state`: the 8 T outline vertices (x, y interleaved, `f32`).
    pub fn vertices(&self) -> [f32; 16] {
        let mut out = [0.0f32; 16];
        for (i, v) in vertices(&self.block()).iter().enumerate() {
            out[2 * i] = v[0] as f32;
            out[2 * i + 1] = v[1] as f32;
        }
        out
    }
}

/// The outcome of one [`PushTEnv::step`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StepResult {
    /// Observation after the action.
    pub obs: Obs,
    /// `clip(coverage / 0.95, 0, 1)`.
    pub reward: f64,
    /// Fraction of the goal covered by the block.
    pub coverage: f64,
    /// `coverage > 0.95`.
    pub success: bool,
    /// gym-pusht's `terminated` (= `success`).
    pub terminated: bool,
    /// The episode reached its step limit (`EnvParams::max_episode_steps`); stepping further keeps
    /// simulating and keeps this true.
    pub truncated: bool,
    /// Contact points of the solved contacts (agent–block and block–wall), summed over the 10
    /// substeps. With the Chipmunk engine this is gym-pusht's raw `n_contact_points` (the
    /// `len(arbiter.contact_point_set.points)` of every post-solve callback); with the rapier engine
    /// it counts rapier's points that carried a normal impulse. diffusion_policy stores
    /// `ceil(count / 10)` in `data/n_contacts`.
    pub n_contacts: u32,
}

/// The block and its contact solver.
#[derive(Clone)]
enum Body {
    Chipmunk(Space),
    Rapier(RapierBlock),
}

/// The full mutable state of an episode (cheap to clone).
#[derive(Clone)]
struct SimState {
    agent: [f64; 2],
    agent_vel: [f64; 2],
    body: Body,
    steps: u32,
    last_action: Option<[f64; 2]>,
}

/// A saved episode state for planning: [`PushTEnv::snapshot`] / [`PushTEnv::restore`].
#[derive(Clone)]
pub struct Snapshot(SimState);

/// The Push-T environment. `Clone + Send`; clones continue bit-identically.
pub struct PushTEnv {
    params: ValidEnvParams,
    ip: IntegrationParameters,
    margin: f64,
    pipeline: PhysicsPipeline,
    sim: SimState,
}

impl Clone for PushTEnv {
    fn clone(&self) -> Self {
        // The pipeline only holds scratch buffers: a fresh one gives bit-identical steps.
        Self {
            params: self.params.clone(),
            ip: self.ip,
            margin: self.margin,
            pipeline: PhysicsPipeline::new(),
            sim: self.sim.clone(),
        }
    }
}

impl std::fmt::Debug for PushTEnv {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("PushTEnv")
            .field("params", &*self.params)
            .field("state", &self.state())
            .field("steps", &self.sim.steps)
            .finish()
    }
}

/// The legacy diffusion_policy reset draw for `seed`:
/// `[randint(50,450), randint(50,450), randint(100,400), randint(100,400), randn()·2π − π]`.
pub fn legacy_reset_state(seed: u32) -> [f64; 5] {
    let mut rs = LegacyRng::new(seed);
    let ax = rs.randint(50, 450) as f64;
    let ay = rs.randint(50, 450) as f64;
    let bx = rs.randint(100, 400) as f64;
    let by = rs.randint(100, 400) as f64;
    let th = rs.randn() * 2.0 * std::f64::consts::PI - std::f64::consts::PI;
    [ax, ay, bx, by, th]
}

/// The block after setting `state` in `order`, in Chipmunk's representation (centre-of-gravity
/// position and angle), with Chipmunk's exact operations: a fresh block has angle 0, setting the
/// position stores `R(angle)·c + s`, setting the angle keeps that centre of gravity.
fn placed_block(state: &[f64; 5], order: ResetOrder) -> Block {
    let c = BLOCK_COG;
    let (sx, sy, th) = (state[2], state[3], state[4]);
    // cpTransformVect(R(a), c) = (cos·cx + (−sin)·cy, sin·cx + cos·cy).
    let rot_c = |s: f64, co: f64| [co * c[0] + -s * c[1], s * c[0] + co * c[1]];
    let rc = match order {
        ResetOrder::Legacy => rot_c(0.0, 1.0),
        ResetOrder::Exact => {
            let (s, co) = th.sin_cos();
            rot_c(s, co)
        }
    };
    Block::at_rest([rc[0] + sx, rc[1] + sy], th)
}

/// The body-origin pose after setting `state` in `order` (see [`ResetOrder`]).
///
/// ```
/// use pusht_sim::{placed_pose, ResetOrder};
/// // gym-pusht's docstring example: reset_to_state [0, 10, 20, 30, 1.0] -> obs [0, 10, 57.866, 50.686, 1.0]
/// let p = placed_pose(&[0.0, 10.0, 20.0, 30.0, 1.0], ResetOrder::Legacy);
/// assert!((p.x - 57.866).abs() < 1e-3 && (p.y - 50.686).abs() < 1e-3);
/// assert_eq!(placed_pose(&[0.0, 10.0, 20.0, 30.0, 1.0], ResetOrder::Exact).x, 20.0);
/// ```
pub fn placed_pose(state: &[f64; 5], order: ResetOrder) -> Pose {
    placed_block(state, order).pose()
}

impl PushTEnv {
    /// A new environment (agent at (256, 400), block at (256, 300) with angle 0 until reset).
    pub fn new(params: impl TryInto<ValidEnvParams, Error = crate::SimError>) -> Result<Self> {
        let params = params.try_into()?;
        let ip = integration_parameters(params.length_unit, params.solver_iterations);
        // rapier creates contacts within its prediction distance; add it twice plus 1 px of slack.
        let margin = 2.0 * f64::from(ip.prediction_distance()) + 1.0;
        let mut env = Self {
            params,
            ip,
            margin,
            pipeline: PhysicsPipeline::new(),
            sim: SimState {
                agent: [256.0, 400.0],
                agent_vel: [0.0; 2],
                body: Body::Chipmunk(Space::new(Block::at_rest([256.0, 345.0], 0.0))),
                steps: 0,
                last_action: None,
            },
        };
        env.sim.body = env.fresh_body(placed_block(
            &[256.0, 400.0, 256.0, 300.0, 0.0],
            ResetOrder::Exact,
        ));
        Ok(env)
    }

    /// The parameters.
    pub fn params(&self) -> &EnvParams {
        &self.params
    }

    /// Resets to diffusion_policy's legacy start for `seed` (numpy `RandomState(seed)`, legacy set
    /// order, one settle substep) and returns the first observation.
    pub fn reset(&mut self, seed: u32) -> Obs {
        let s = legacy_reset_state(seed);
        self.reset_to_state_unchecked(&s, ResetOrder::Legacy)
    }

    /// Resets to `state = [agent_x, agent_y, block_x, block_y, block_angle]` placed in `order`, then
    /// one settle substep (the agent at rest; an overlapping block is pushed out), as the reference.
    pub fn reset_to_state(&mut self, state: [f64; 5], order: ResetOrder) -> Result<Obs> {
        check_finite("state", &state)?;
        Ok(self.reset_to_state_unchecked(&state, order))
    }

    fn reset_to_state_unchecked(&mut self, state: &[f64; 5], order: ResetOrder) -> Obs {
        let body = self.fresh_body(placed_block(state, order));
        self.sim = SimState {
            agent: [state[0], state[1]],
            agent_vel: [0.0; 2],
            body,
            steps: 0,
            last_action: None,
        };
        self.substep();
        self.obs()
    }

    /// Applies one action (absolute target position of the agent) for 10 substeps.
    ///
    /// Errors only if the action is NaN or infinite.
    pub fn step(&mut self, action: [f64; 2]) -> Result<StepResult> {
        check_finite("action", &action)?;
        let mut contacts = 0;
        for _ in 0..SUBSTEPS {
            let (p, v) = (self.sim.agent, &mut self.sim.agent_vel);
            // pymunk: acceleration = k_p·(action − p) + k_v·((0, 0) − v); v += acceleration·dt.
            let acc = [
                KP * (action[0] - p[0]) + KV * (0.0 - v[0]),
                KP * (action[1] - p[1]) + KV * (0.0 - v[1]),
            ];
            v[0] += acc[0] * DT;
            v[1] += acc[1] * DT;
            contacts += self.substep();
        }
        self.sim.steps = self.sim.steps.saturating_add(1);
        self.sim.last_action = Some(action);
        let obs = self.obs();
        let cov = coverage(&obs.block());
        let success = is_success(cov);
        Ok(StepResult {
            obs,
            reward: reward(cov),
            coverage: cov,
            success,
            terminated: success,
            truncated: self.sim.steps >= self.params.max_episode_steps,
            n_contacts: contacts,
        })
    }

    /// The engine state of a block at rest, with no cached contacts.
    fn fresh_body(&self, block: Block) -> Body {
        match self.params.engine {
            Engine::Chipmunk => Body::Chipmunk(Space::new(block)),
            Engine::Rapier => Body::Rapier(RapierBlock::new(block.pose())),
        }
    }

    /// One 10 ms substep with the agent velocity already set; returns the solved contact points.
    fn substep(&mut self) -> u32 {
        let sim = &mut self.sim;
        let v = sim.agent_vel;
        // Kinematic agent: p += (v + v_bias)·dt with v_bias = 0, i.e. p + v·dt.
        let moved = [sim.agent[0] + v[0] * DT, sim.agent[1] + v[1] * DT];
        match &mut sim.body {
            Body::Chipmunk(space) => {
                sim.agent = moved;
                let travel = (v[0] * v[0] + v[1] * v[1]).sqrt() * DT;
                // Exact shortcut: nothing cached, block at rest, agent and walls out of reach:
                // the narrow phase would find no contact and nothing but the stamp would change.
                if self.params.shortcut
                    && space.is_idle()
                    && !needs_solve(moved, travel, &space.block.pose(), 1.0)
                {
                    space.skip_step(moved, v);
                    0
                } else {
                    space.step(moved, v)
                }
            }
            Body::Rapier(r) => {
                let before = sim.agent;
                if let ContactTiming::Lagged = self.params.timing {
                    sim.agent = moved;
                }
                let contacts = r.substep(
                    &mut self.pipeline,
                    &self.ip,
                    &self.params,
                    self.margin,
                    before,
                    v,
                );
                sim.agent = moved;
                contacts
            }
        }
    }

    /// The current observation.
    pub fn obs(&self) -> Obs {
        let b = &self.block_pose();
        Obs {
            state: [
                self.sim.agent[0],
                self.sim.agent[1],
                b.x,
                b.y,
                wrap_angle(b.angle),
            ],
            angle_raw: b.angle,
        }
    }

    /// `[agent_x, agent_y, block_x, block_y, block_angle mod 2π]`.
    pub fn state(&self) -> [f64; 5] {
        self.obs().state
    }

    /// The 20-d keypoint observation (see [`Obs::keypoint_obs`]).
    pub fn keypoint_obs(&self) -> [f32; 20] {
        self.obs().keypoint_obs()
    }

    /// The 8 outline vertices (see [`Obs::vertices`]).
    pub fn vertices(&self) -> [f32; 16] {
        self.obs().vertices()
    }

    /// Block pose (raw angle).
    pub fn block_pose(&self) -> Pose {
        match &self.sim.body {
            Body::Chipmunk(space) => space.block.pose(),
            Body::Rapier(r) => r.block,
        }
    }

    /// Agent position.
    pub fn agent_pos(&self) -> [f64; 2] {
        self.sim.agent
    }

    /// Agent velocity (px/s).
    pub fn agent_vel(&self) -> [f64; 2] {
        self.sim.agent_vel
    }

    /// Coverage of the goal at the current state.
    pub fn coverage(&self) -> f64 {
        coverage(&self.block_pose())
    }

    /// Moves the agent to `pos` with velocity `vel` without simulating (e.g. a planner's
    /// "teleport to the pre-contact point"). The block is untouched; contacts are re-detected.
    pub fn set_agent(&mut self, pos: [f64; 2], vel: [f64; 2]) -> Result<()> {
        check_finite("agent position", &pos)?;
        check_finite("agent velocity", &vel)?;
        self.sim.agent = pos;
        self.sim.agent_vel = vel;
        if let Body::Rapier(r) = &mut self.sim.body {
            r.stale = true;
        }
        Ok(())
    }

    /// Actions applied since the last reset.
    pub fn steps(&self) -> u32 {
        self.sim.steps
    }

    /// The episode step limit.
    pub fn max_episode_steps(&self) -> u32 {
        self.params.max_episode_steps
    }

    /// The last action applied since the reset, if any (for rendering the target marker).
    pub fn last_action(&self) -> Option<[f64; 2]> {
        self.sim.last_action
    }

    /// A copy of the full episode state (physics included) to return to with [`Self::restore`].
    pub fn snapshot(&self) -> Snapshot {
        Snapshot(self.sim.clone())
    }

    /// Returns to a snapshot; continuing from it is bit-identical to continuing from where it was
    /// taken.
    pub fn restore(&mut self, snap: &Snapshot) {
        self.sim.clone_from(&snap.0);
    }
}
