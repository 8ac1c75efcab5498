//! LeRobot's image VQ-BeT ([`lerobot_vqbet`]) as a [`ChunkPolicy`]: a pixel policy.
//!
//! Its observation is gym-pusht's `pixels_agent_pos`: the 96 x 96 frame and the agent position, for
//! each of the last 5 steps. The rollout hands a pixel policy the window of the last 5 simulator
//! states ([`ChunkPolicy::sample_states`]); the frames are rendered from them by
//! `pusht_sim::render::Renderer` (pixel-identical to gym-pusht's), the agent position is the state's
//! first two values. Frames already seen keep their image tokens in the policy's cache, so each frame
//! goes through the ResNet once. Pixel policies run in the lockstep runner ([`crate::rollouts::lockstep`],
//! what `cargo xtask eval` and the sweeps use); the one-episode path and the policy server take
//! keypoint windows and refuse them.

use std::path::Path;
use std::sync::Arc;

use pusht_sim::render::{Renderer, Scene};
use rand_chacha::ChaCha8Rng;

use crate::error::{EvalError, Result};
use crate::rollouts::policy::{ChunkPolicy, OBS_DIM, OBS_WINDOW, PolicySamples};

/// Side of gym-pusht's pixel observation.
pub const FRAME_SIDE: usize = 96;

/// A LeRobot VQ-BeT checkpoint folder as a chunk policy.
#[derive(Clone, Debug)]
pub struct LerobotPolicy {
    policy: lerobot_vqbet::Policy,
    renderer: Renderer,
    frames: Vec<Vec<u8>>,
    samples: lerobot_vqbet::Samples,
}

impl LerobotPolicy {
    /// Wraps a loaded model; it must take 5 observations of a 96 x 96 frame and a 2-d agent position
    /// and act in 2-d.
    pub fn new(model: Arc<lerobot_vqbet::Model>) -> Result<Self> {
        let c = &model.cfg;
        let bad = |field: &str, reason: String| {
            Err(EvalError::invalid(format!("policy.{field}"), reason))
        };
        if c.n_obs_steps != OBS_WINDOW {
            return bad(
                "n_obs_steps",
                format!("{}, evaluation uses {OBS_WINDOW}", c.n_obs_steps),
            );
        }
        if c.image_hw != (FRAME_SIDE, FRAME_SIDE) {
            return bad(
                "input_features",
                format!("image {:?}, Push-T frames are 96 x 96", c.image_hw),
            );
        }
        if c.state_dim != 2 || c.action_dim != 2 {
            return bad(
                "input_features",
                "Push-T's state (agent position) and action are 2-d".into(),
            );
        }
        Ok(Self {
            policy: lerobot_vqbet::Policy::new(model),
            renderer: Renderer::new(FRAME_SIDE as u32, FRAME_SIDE as u32)?,
            frames: vec![vec![0; FRAME_SIDE * FRAME_SIDE * 3]; OBS_WINDOW],
            samples: lerobot_vqbet::Samples::default(),
        })
    }

    /// Loads a checkpoint folder.
    pub fn load(dir: &Path) -> Result<Self> {
        let model = lerobot_vqbet::Model::load(dir).map_err(|source| EvalError::Lerobot {
            path: dir.to_path_buf(),
            source,
        })?;
        Self::new(Arc::new(model))
    }

    /// A cache key of a checkpoint folder's contents (FNV-1a 64 of `config.json` then
    /// `model.safetensors`, 12 hex digits): results of one checkpoint never mix with another's.
    pub fn folder_key(dir: &Path) -> Result<String> {
        use std::io::Read;
        let mut h = 0xcbf2_9ce4_8422_2325u64;
        let mut buf = vec![0u8; 1 << 20];
        for name in ["config.json", "model.safetensors"] {
            let path = dir.join(name);
            let mut f = std::fs::File::open(&path).map_err(|e| EvalError::io(&path, e))?;
            loop {
                let n = f.read(&mut buf).map_err(|e| EvalError::io(&path, e))?;
                if n == 0 {
                    break;
                }
                for &b in &buf[..n] {
                    h = (h ^ u64::from(b)).wrapping_mul(0x100_0000_01b3);
                }
            }
        }
        Ok(format!("{:012x}", h >> 16))
    }

    /// The wrapped policy.
    pub fn inner(&self) -> &lerobot_vqbet::Policy {
        &self.policy
    }
}

impl ChunkPolicy for LerobotPolicy {
    fn chunk_len(&self) -> usize {
        self.policy.model().cfg.action_chunk_size
    }

    fn latent_dim(&self) -> usize {
        self.policy.model().head.latent_dim()
    }

    fn pixels(&self) -> bool {
        true
    }

    fn sample(
        &mut self,
        _window: &[[f32; OBS_DIM]; OBS_WINDOW],
        _n: usize,
        _temperature: f32,
        _rng: &mut ChaCha8Rng,
        _out: &mut PolicySamples,
    ) -> Result<()> {
        Err(EvalError::invalid(
            "policy",
            "a LeRobot VQ-BeT observes frames: it is sampled from simulator states (sample_states)",
        ))
    }

    fn sample_states(
        &mut self,
        states: &[[f64; 5]; OBS_WINDOW],
        n: usize,
        temperature: f32,
        rng: &mut ChaCha8Rng,
        out: &mut PolicySamples,
    ) -> Result<()> {
        let mut agent = [0.0f32; 2 * OBS_WINDOW];
        for (t, s) in states.iter().enumerate() {
            self.renderer
                .render_into(&Scene::from_state(s, None), &mut self.frames[t])?;
            agent[2 * t] = s[0] as f32;
            agent[2 * t + 1] = s[1] as f32;
        }
        let frames: Vec<&[u8]> = self.frames.iter().map(Vec::as_slice).collect();
        let window = lerobot_vqbet::Window {
            frames: &frames,
            states: &agent,
        };
        self.policy
            .sample(window, n, temperature, rng, &mut self.samples)
            .map_err(|source| EvalError::Lerobot {
                path: "<policy>".into(),
                source,
            })?;
        let s = &self.samples;
        out.n = n;
        out.chunk_len = s.chunk_len;
        out.latent_dim = s.latent_dim;
        out.chunks.clear();
        out.chunks
            .extend(s.chunks.chunks_exact(2).map(|a| [a[0], a[1]]));
        out.latents.clear();
        out.latents.extend_from_slice(&s.latents);
        Ok(())
    }
}
