//! One demonstration: reset, escape an overlapping spawn, then plan and execute primitives until
//! the goal is covered, recording every step in the dataset's layout.
//!
//! Recording follows diffusion_policy's `demo_pusht.py`: row `t` holds the state *before* action
//! `t` (raw block angle), the 9 keypoints of that state, the action, and `n_contacts` =
//! `ceil(contact points / 10)` of the step that led to that state (0 for the first row). The episode
//! ends with the first step whose coverage exceeds 0.95, that step's action included.
//!
//! The first state is rounded to `f32` and the episode restarts from it with
//! [`ResetOrder::Exact`], so that replaying the recorded actions from the recorded first state
//! reproduces the episode bit for bit.

use super::params::ValidExpertParams;
use super::planner::{Cursor, Planner, quantize};
use super::schedule::NoiseSchedule;
use super::shape::{Frame, exit_direction};
use super::style::{Style, std_normal};
use super::vec2::{axpy, dist, norm, sub, unit};
use crate::env::{Obs, PushTEnv, ResetOrder};
use crate::error::{Result, SimError};
use crate::geometry::{AGENT_RADIUS, keypoints};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// Most steps spent moving the agent out of an overlapping spawn.
const MAX_ESCAPE_STEPS: usize = 40;

/// One recorded demonstration.
#[derive(Clone, Debug, PartialEq)]
pub struct Demo {
    /// The reset seed (diffusion_policy legacy reset) or, for [`Expert::demo_from_state`], the
    /// stream number given.
    pub seed: u64,
    /// `[agent_x, agent_y, block_x, block_y, block_angle]` before each action (raw angle).
    pub state: Vec<[f32; 5]>,
    /// diffusion_policy's 9 block keypoints of each state.
    pub keypoint: Vec<[[f32; 2]; 9]>,
    /// Target position of each step.
    pub action: Vec<[f32; 2]>,
    /// `ceil(contact points / 10)` of the step that led to each state.
    pub n_contacts: Vec<f32>,
    /// Whether the goal was covered (> 0.95) within the step limit.
    pub success: bool,
    /// Coverage after the last action.
    pub coverage: f64,
    /// Push primitives executed.
    pub primitives: u32,
    /// Whether the agent spawned overlapping the block and was moved out first.
    pub escaped: bool,
}

impl Demo {
    /// Number of steps (actions).
    pub fn len(&self) -> usize {
        self.action.len()
    }

    /// Whether the demonstration has no steps.
    pub fn is_empty(&self) -> bool {
        self.action.is_empty()
    }
}

/// The planning expert. Cheap to clone; [`Expert::demo`] is deterministic given the parameters
/// and the seed, and independent of any other episode.
#[derive(Clone, Debug)]
pub struct Expert {
    params: ValidExpertParams,
}

/// Episode state while recording.
struct Recorder {
    env: PushTEnv,
    demo: Demo,
    cursor: Cursor,
    contacts: u32,
    done: bool,
    /// This episode's execution noise (px, after the schedule's per-episode draw) and its own
    /// stream, so noise never changes the planning randomness.
    noise: f64,
    noise_rng: ChaCha8Rng,
    /// `Some((on, off, phase))`: noise only on the first `on` steps of each `on + off` cycle.
    segments: Option<(u32, u32, u32)>,
}

fn state_f32(o: &Obs) -> [f32; 5] {
    [
        o.state[0] as f32,
        o.state[1] as f32,
        o.state[2] as f32,
        o.state[3] as f32,
        o.angle_raw as f32,
    ]
}

/// This episode's noise level and segment cycle under `schedule`; draws from `rng` only for the
/// schedules that need it (`always` draws nothing, as without a schedule).
fn episode_noise(
    level: f64,
    schedule: NoiseSchedule,
    rng: &mut ChaCha8Rng,
) -> (f64, Option<(u32, u32, u32)>) {
    if level == 0.0 {
        return (0.0, None);
    }
    match schedule {
        NoiseSchedule::Always => (level, None),
        NoiseSchedule::Episodes { fraction } => {
            let noisy = rng.random::<f64>() < fraction;
            (if noisy { level } else { 0.0 }, None)
        }
        NoiseSchedule::Uniform => (level * rng.random::<f64>(), None),
        NoiseSchedule::Segments { on, off } => {
            let phase = rng.random_range(0..on + off);
            (level, Some((on, off, phase)))
        }
    }
}

impl Recorder {
    /// Records the current state, applies `target` and records it; returns whether the episode
    /// is over (success or step limit).
    fn act(&mut self, target: [f64; 2]) -> Result<bool> {
        let obs = self.env.obs();
        self.demo.state.push(state_f32(&obs));
        self.demo
            .keypoint
            .push(keypoints(&obs.block()).map(|k| [k[0] as f32, k[1] as f32]));
        self.demo.action.push([target[0] as f32, target[1] as f32]);
        self.demo.n_contacts.push(self.contacts.div_ceil(10) as f32);
        let step = self.demo.action.len() as u32 - 1;
        let in_segment = self
            .segments
            .is_none_or(|(on, off, phase)| (step + phase) % (on + off) < on);
        let executed = if self.noise > 0.0 && in_segment {
            let mut e = target;
            for v in &mut e {
                *v += self.noise * std_normal(&mut self.noise_rng);
            }
            e
        } else {
            target
        };
        let r = self.env.step(executed)?;
        self.contacts = r.n_contacts;
        let d = dist(target, self.cursor.pos);
        if let Some(h) = unit(sub(target, self.cursor.pos)) {
            self.cursor.heading = Some(h);
        }
        self.cursor.speed = d;
        self.cursor.pos = target;
        self.demo.success = r.success;
        self.demo.coverage = r.coverage;
        self.done = r.success || self.env.steps() >= self.env.max_episode_steps();
        Ok(self.done)
    }
}

impl Expert {
    /// An expert with the given parameters.
    pub fn new(params: impl TryInto<ValidExpertParams, Error = SimError>) -> Result<Self> {
        Ok(Self {
            params: params.try_into()?,
        })
    }

    /// An expert with parameters that are already checked.
    pub fn from_valid(params: ValidExpertParams) -> Self {
        Self { params }
    }

    /// The parameters.
    pub fn params(&self) -> &ValidExpertParams {
        &self.params
    }

    /// A demonstration from diffusion_policy's legacy reset of `seed` (the evaluation's starts).
    pub fn demo(&self, seed: u32) -> Result<Demo> {
        let mut env = PushTEnv::new(self.params.env.clone())?;
        let obs = env.reset(seed);
        self.record(env, obs, u64::from(seed))
    }

    /// A demonstration from `state = [agent_x, agent_y, block_x, block_y, angle]` placed in
    /// `order`; `stream` selects the planning randomness (use a distinct value per episode).
    pub fn demo_from_state(&self, state: [f64; 5], order: ResetOrder, stream: u64) -> Result<Demo> {
        let mut env = PushTEnv::new(self.params.env.clone())?;
        let obs = env.reset_to_state(state, order)?;
        self.record(env, obs, stream)
    }

    fn record(&self, mut env: PushTEnv, obs: Obs, stream: u64) -> Result<Demo> {
        let p = &self.params;
        // Restart from the f32 state that will be recorded, so that a replay is exact.
        let s0 = state_f32(&obs).map(f64::from);
        env.reset_to_state(s0, ResetOrder::Exact)?;
        let mut rng = ChaCha8Rng::seed_from_u64(p.seed);
        rng.set_stream(stream);
        let mut noise_rng = ChaCha8Rng::seed_from_u64(p.seed ^ 0x6e6f_6973_6500_0000);
        noise_rng.set_stream(stream);
        let (noise, segments) = episode_noise(p.exec_noise, p.exec_noise_schedule, &mut noise_rng);
        // Style and pauses draw from a third stream: without them nothing is drawn from it.
        let mut style_rng = ChaCha8Rng::seed_from_u64(p.seed ^ 0x7374_796c_6500_0000);
        style_rng.set_stream(stream);
        let style = Style::draw(p.style_spread, &mut style_rng);
        let mut rec = Recorder {
            cursor: Cursor {
                pos: env.agent_pos(),
                heading: None,
                speed: 0.0,
            },
            env,
            demo: Demo {
                seed: stream,
                state: Vec::new(),
                keypoint: Vec::new(),
                action: Vec::new(),
                n_contacts: Vec::new(),
                success: false,
                coverage: 0.0,
                primitives: 0,
                escaped: false,
            },
            contacts: 0,
            done: false,
            noise,
            noise_rng,
            segments,
        };
        rec.demo.coverage = rec.env.coverage();
        self.escape(&mut rec)?;
        let mut planner = Planner::new(p, style)?;
        while !rec.done {
            if p.pause_prob > 0.0 && style_rng.random::<f64>() < p.pause_prob {
                let steps = style_rng.random_range(1..=p.pause_steps);
                let hold = rec.cursor.pos;
                for _ in 0..steps {
                    if rec.act(hold)? {
                        break;
                    }
                }
                if rec.done {
                    break;
                }
            }
            let Some(plan) = planner.plan(&rec.env, &rec.cursor, &mut rng)? else {
                break;
            };
            rec.demo.primitives += 1;
            for &t in &plan.targets {
                if rec.act(t)? {
                    break;
                }
            }
            debug_assert!(
                !plan.success || rec.demo.success || rec.noise > 0.0,
                "execution diverged from the plan"
            );
        }
        Ok(rec.demo)
    }

    /// Moves an agent that overlaps the block straight out of it, the shortest way, until its
    /// disk clears the T by `escape_clearance`.
    fn escape(&self, rec: &mut Recorder) -> Result<()> {
        let p = &self.params;
        let frame = Frame::new(&rec.env.block_pose());
        let a0 = rec.env.agent_pos();
        let sd = frame.signed_distance(a0);
        if sd >= AGENT_RADIUS + 0.5 {
            return Ok(());
        }
        rec.demo.escaped = true;
        // Closed loop: the target heads for the nearest point where the disk clears the T (the
        // shortest straight way out from the agent's current position; a deep overlap has no
        // useful gradient), at the escape speed, until the agent itself is out.
        let mut target = a0;
        let mut v = 0.0f64;
        for _ in 0..MAX_ESCAPE_STEPS {
            let fr = Frame::new(&rec.env.block_pose());
            let agent = rec.env.agent_pos();
            if fr.signed_distance(agent) >= AGENT_RADIUS + 0.5 * p.escape_clearance {
                break;
            }
            let (out, len) = exit_direction(fr.to_local(agent), AGENT_RADIUS + p.escape_clearance);
            let aim = axpy(agent, len, fr.dir_to_world(out));
            v = (v + p.accel).min(p.escape_speed).min(p.max_step);
            let d = sub(aim, target);
            let step = v.min(norm(d));
            if let Some(u) = unit(d) {
                target = axpy(target, step, u);
            }
            if rec.act(quantize(target))? {
                break;
            }
            target = rec.cursor.pos;
        }
        Ok(())
    }
}
