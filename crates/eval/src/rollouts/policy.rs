//! Chunked policies as the evaluation sees them: N action chunks (pixels) and latents per observation window.
//!
//! [`ChunkPolicy`] is implemented for VQ-BeT ([`vqbet::Policy`]) and for [`ScriptedPolicy`], a cheap,
//! stochastic, hand-written pusher used by tests and examples to exercise rollouts without a trained
//! model. Each worker thread gets its own clone of a policy (policies own their scratch buffers).

use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};

use crate::error::{EvalError, Result};

/// Observation width: 9 block keypoints (x, y) then the agent (x, y), pixels (diffusion_policy order).
pub const OBS_DIM: usize = 20;
/// Observation window (VQ-BeT's `n_obs_steps`).
pub const OBS_WINDOW: usize = 5;

/// One observation window, oldest observation first.
pub type Window = [[f32; OBS_DIM]; OBS_WINDOW];

/// Samples of one decision: `n` chunks of `chunk_len` actions, and `n` latents of `latent_dim`.
#[derive(Clone, Debug, Default)]
pub struct PolicySamples {
    /// Samples drawn.
    pub n: usize,
    /// Actions per chunk (PH).
    pub chunk_len: usize,
    /// Width of a latent.
    pub latent_dim: usize,
    /// `n × chunk_len` actions, row-major.
    pub chunks: Vec<[f32; 2]>,
    /// `n × latent_dim` latents, row-major.
    pub latents: Vec<f32>,
}

impl PolicySamples {
    /// Chunk `i`.
    pub fn chunk(&self, i: usize) -> &[[f32; 2]] {
        &self.chunks[i * self.chunk_len..(i + 1) * self.chunk_len]
    }

    /// The mean latent over the samples, written into `out` (resized to `latent_dim`).
    pub fn mean_latent(&self, out: &mut Vec<f32>) {
        out.clear();
        out.resize(self.latent_dim, 0.0);
        if self.n == 0 {
            return;
        }
        for i in 0..self.n {
            for (o, v) in out
                .iter_mut()
                .zip(&self.latents[i * self.latent_dim..(i + 1) * self.latent_dim])
            {
                *o += v;
            }
        }
        let inv = 1.0 / self.n as f32;
        out.iter_mut().for_each(|o| *o *= inv);
    }
}

/// A policy that samples action chunks from an observation window.
pub trait ChunkPolicy: Clone + Send {
    /// Actions per chunk (PH).
    fn chunk_len(&self) -> usize;
    /// Width of the latent returned with each sample (0 if none).
    fn latent_dim(&self) -> usize;
    /// Draws `n` chunks for `window` (oldest observation first) at `temperature` into `out`.
    fn sample(
        &mut self,
        window: &[[f32; OBS_DIM]; OBS_WINDOW],
        n: usize,
        temperature: f32,
        rng: &mut ChaCha8Rng,
        out: &mut PolicySamples,
    ) -> Result<()>;

    /// Whether the policy observes frames (LeRobot's image VQ-BeT): the rollout then draws its samples
    /// with [`sample_states`](Self::sample_states), one window at a time.
    fn pixels(&self) -> bool {
        false
    }

    /// Draws `n` chunks for the window of the last simulator states (`[agent x, agent y, block x,
    /// block y, block angle]`, oldest first), from which a pixel policy renders its frames. The
    /// default refuses: keypoint policies are sampled with [`sample`](Self::sample).
    fn sample_states(
        &mut self,
        states: &[[f64; 5]; OBS_WINDOW],
        n: usize,
        temperature: f32,
        rng: &mut ChaCha8Rng,
        out: &mut PolicySamples,
    ) -> Result<()> {
        let _ = (states, n, temperature, rng, out);
        Err(EvalError::invalid(
            "policy",
            "this policy observes keypoints, not simulator states",
        ))
    }

    /// The batched part of a lockstep decision ([`crate::rollouts::lockstep`]): whatever can be shared by all
    /// `windows` at `temperature` (VQ-BeT: one GPT + heads forward over every window). Followed by one
    /// [`draw_prepared`](Self::draw_prepared) per window. The default does nothing.
    fn prepare_batch(
        &mut self,
        windows: &[[[f32; OBS_DIM]; OBS_WINDOW]],
        temperature: f32,
    ) -> Result<()> {
        let _ = (windows, temperature);
        Ok(())
    }

    /// Draws `n` chunks for window `b` of the last [`prepare_batch`](Self::prepare_batch) (called with
    /// the same `windows` and `temperature`) from `rng`. Must give exactly what
    /// [`sample`](Self::sample) gives for that window and generator state, whatever the other windows:
    /// this is what makes lockstep results independent of the batch. The default calls `sample`.
    fn draw_prepared(
        &mut self,
        windows: &[[[f32; OBS_DIM]; OBS_WINDOW]],
        b: usize,
        n: usize,
        temperature: f32,
        rng: &mut ChaCha8Rng,
        out: &mut PolicySamples,
    ) -> Result<()> {
        self.sample(&windows[b], n, temperature, rng, out)
    }
}

/// The strong policy that proposes the candidates and the weak one forward contrast compares them
/// with (the same policy twice for selectors that do not use the weak one).
pub struct PolicyPair<'a, P> {
    /// Proposes the N candidate chunks.
    pub strong: &'a P,
    /// Early checkpoint of forward contrast.
    pub weak: &'a P,
}

impl<P> Clone for PolicyPair<'_, P> {
    fn clone(&self) -> Self {
        *self
    }
}

impl<P> Copy for PolicyPair<'_, P> {}

/// One window's part of a batched draw ([`draw_batch`]): the window, how many chunks, from which
/// generator, into which samples.
pub struct Draw<'a> {
    /// The observation window.
    pub window: Window,
    /// Chunks to draw.
    pub n: usize,
    /// The generator they come from.
    pub rng: &'a mut ChaCha8Rng,
    /// Where they go.
    pub out: &'a mut PolicySamples,
}

/// One batched forward of `policy` at `temperature` over the windows of `items[group]` (in `group`'s
/// order), then each item's draws: what a lockstep step and a batch of server requests share.
/// `draw` gives an item's part; `windows` is caller-owned scratch. Nothing happens for an empty group.
pub fn draw_batch<P: ChunkPolicy, T>(
    policy: &mut P,
    temperature: f32,
    items: &mut [T],
    group: &[usize],
    windows: &mut Vec<Window>,
    draw: impl Fn(&mut T) -> Draw<'_>,
) -> Result<()> {
    if group.is_empty() {
        return Ok(());
    }
    windows.clear();
    windows.extend(group.iter().map(|&i| draw(&mut items[i]).window));
    policy.prepare_batch(windows, temperature)?;
    for (b, &i) in group.iter().enumerate() {
        let d = draw(&mut items[i]);
        policy.draw_prepared(windows, b, d.n, temperature, d.rng, d.out)?;
    }
    Ok(())
}

/// VQ-BeT: one GPT forward per decision (or per lockstep batch of decisions), then `n` independent
/// code samples.
#[derive(Clone, Debug)]
pub struct VqBetPolicy {
    policy: vqbet::Policy,
    samples: vqbet::Samples,
}

impl VqBetPolicy {
    /// Wraps a loaded VQ-BeT; its observation window must be [`OBS_WINDOW`].
    pub fn new(policy: vqbet::Policy) -> Result<Self> {
        if policy.obs_window() != OBS_WINDOW {
            return Err(EvalError::invalid(
                "checkpoint",
                format!(
                    "observation window is {}, evaluation uses {OBS_WINDOW}",
                    policy.obs_window()
                ),
            ));
        }
        Ok(Self {
            policy,
            samples: vqbet::Samples::default(),
        })
    }

    /// Loads a safetensors checkpoint.
    pub fn load(path: &std::path::Path) -> Result<Self> {
        let p = vqbet::Policy::load(path).map_err(|source| EvalError::Checkpoint {
            path: path.to_path_buf(),
            source,
        })?;
        Self::new(p)
    }
}

impl ChunkPolicy for VqBetPolicy {
    fn chunk_len(&self) -> usize {
        self.policy.chunk_len()
    }

    fn latent_dim(&self) -> usize {
        self.policy.latent_dim()
    }

    fn sample(
        &mut self,
        window: &[[f32; OBS_DIM]; OBS_WINDOW],
        n: usize,
        temperature: f32,
        rng: &mut ChaCha8Rng,
        out: &mut PolicySamples,
    ) -> Result<()> {
        self.policy.sample(
            std::slice::from_ref(window),
            n,
            temperature,
            rng,
            &mut self.samples,
        )?;
        self.copy_out(n, out);
        Ok(())
    }

    fn prepare_batch(
        &mut self,
        windows: &[[[f32; OBS_DIM]; OBS_WINDOW]],
        temperature: f32,
    ) -> Result<()> {
        Ok(self.policy.prepare(windows, temperature)?)
    }

    fn draw_prepared(
        &mut self,
        _windows: &[[[f32; OBS_DIM]; OBS_WINDOW]],
        b: usize,
        n: usize,
        _temperature: f32,
        rng: &mut ChaCha8Rng,
        out: &mut PolicySamples,
    ) -> Result<()> {
        self.policy.draw(b, n, rng, &mut self.samples)?;
        self.copy_out(n, out);
        Ok(())
    }
}

impl VqBetPolicy {
    fn copy_out(&self, n: usize, out: &mut PolicySamples) {
        out.n = n;
        out.chunk_len = self.samples.chunk_len;
        out.latent_dim = self.samples.latent_dim;
        out.chunks.clear();
        out.chunks.extend_from_slice(self.samples.chunks_of(0));
        out.latents.clear();
        out.latents
            .extend_from_slice(&self.samples.latents[..n * self.samples.latent_dim]);
    }
}

/// A hand-written stochastic pusher for tests and demos: each sample aims at a point behind the block
/// (relative to the goal) with Gaussian jitter of `jitter_px · temperature`, moving `speed_px` per step.
/// Its latent is the sample's aim offset (2-D).
#[derive(Clone, Debug)]
pub struct ScriptedPolicy {
    /// Actions per chunk.
    pub chunk_len: usize,
    /// Pixels moved per action.
    pub speed_px: f32,
    /// Jitter of the aim point at temperature 1.
    pub jitter_px: f32,
}

impl Default for ScriptedPolicy {
    fn default() -> Self {
        Self {
            chunk_len: 5,
            speed_px: 12.0,
            jitter_px: 25.0,
        }
    }
}

impl ChunkPolicy for ScriptedPolicy {
    fn chunk_len(&self) -> usize {
        self.chunk_len
    }

    fn latent_dim(&self) -> usize {
        2
    }

    fn sample(
        &mut self,
        window: &[[f32; OBS_DIM]; OBS_WINDOW],
        n: usize,
        temperature: f32,
        rng: &mut ChaCha8Rng,
        out: &mut PolicySamples,
    ) -> Result<()> {
        let obs = &window[OBS_WINDOW - 1];
        let agent = [obs[18], obs[19]];
        let (mut cx, mut cy) = (0.0f32, 0.0f32);
        for k in 0..9 {
            cx += obs[2 * k] / 9.0;
            cy += obs[2 * k + 1] / 9.0;
        }
        // Aim 40 px behind the block's centre on the line from the goal (256, 256).
        let (dx, dy) = (cx - 256.0, cy - 256.0);
        let norm = (dx * dx + dy * dy).sqrt().max(1e-3);
        let base = [cx + 40.0 * dx / norm, cy + 40.0 * dy / norm];
        out.n = n;
        out.chunk_len = self.chunk_len;
        out.latent_dim = 2;
        out.chunks.clear();
        out.latents.clear();
        for _ in 0..n {
            let jx: f32 = StandardNormal.sample(rng);
            let jy: f32 = StandardNormal.sample(rng);
            let aim = [
                base[0] + jx * self.jitter_px * temperature,
                base[1] + jy * self.jitter_px * temperature,
            ];
            let mut p = agent;
            for _ in 0..self.chunk_len {
                let (ex, ey) = (aim[0] - p[0], aim[1] - p[1]);
                let d = (ex * ex + ey * ey).sqrt();
                let step = self.speed_px.min(d);
                if d > 1e-6 {
                    p = [p[0] + ex / d * step, p[1] + ey / d * step];
                }
                out.chunks.push(p);
            }
            out.latents
                .extend_from_slice(&[aim[0] - base[0], aim[1] - base[1]]);
        }
        Ok(())
    }
}

/// [`ScriptedPolicy`] as a pixel policy, for tests of the pixel path without a network: it is sampled
/// from simulator states ([`ChunkPolicy::sample_states`]), aiming from the block's position and the
/// agent's as the scripted pusher aims from the keypoints' centre.
#[derive(Clone, Debug, Default)]
pub struct ScriptedPixelPolicy(pub ScriptedPolicy);

impl ChunkPolicy for ScriptedPixelPolicy {
    fn chunk_len(&self) -> usize {
        self.0.chunk_len
    }

    fn latent_dim(&self) -> usize {
        2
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
            "a pixel policy is sampled from simulator states (sample_states)",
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
        let mut window = [[0f32; OBS_DIM]; OBS_WINDOW];
        for (w, s) in window.iter_mut().zip(states) {
            for k in 0..9 {
                w[2 * k] = s[2] as f32;
                w[2 * k + 1] = s[3] as f32;
            }
            w[18] = s[0] as f32;
            w[19] = s[1] as f32;
        }
        self.0.sample(&window, n, temperature, rng, out)
    }
}
