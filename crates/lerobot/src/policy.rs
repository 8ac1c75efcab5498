//! Decisions of LeRobot's VQ-BeT: `N` chunks from one encoder + GPT pass.
//!
//! A decision takes a window of `n` observations (frame and agent position, oldest first; LeRobot
//! repeats the first observation of an episode until `n` exist, which the caller does). Each frame's
//! image token is computed once: the policy keeps the tokens of the frames it saw last (compared by
//! content, so a frame reappearing in the next window is not encoded again; the same numbers as
//! recomputing it, `tests/policy.rs`). The GPT runs once per window up to the newest action query,
//! and the `N` samples differ only by their codes, drawn from `softmax(logits_g / T)`, one uniform
//! per residual layer from the caller's generator — in eval mode LeRobot's `N` batched forwards give
//! `N` identical GPT outputs, so this is the same distribution (`docs/reference/vqbet.md` §3).
//!
//! Several windows (a lockstep batch of episodes) share one GPT product ([`Policy::prepare`]); a
//! window's samples are the same bits whatever the batch, the thread count and the SIMD level.

use std::collections::VecDeque;
use std::path::Path;
use std::sync::Arc;

use rand::RngExt;

use crate::config::RVQ_LAYERS;
use crate::error::{Error, Result};
use crate::head::HeadOutputs;
use crate::model::Model;

/// One observation window: `n` frames (`H x W x 3` `u8`) and `n` states, oldest first.
#[derive(Clone, Copy, Debug)]
pub struct Window<'a> {
    /// Frames.
    pub frames: &'a [&'a [u8]],
    /// States, `n x state_dim`.
    pub states: &'a [f32],
}

/// The samples of one decision.
#[derive(Clone, Debug, Default)]
pub struct Samples {
    /// Samples drawn.
    pub n: usize,
    /// Actions per chunk.
    pub chunk_len: usize,
    /// Action width.
    pub action_dim: usize,
    /// `n x chunk_len x action_dim` unnormalised actions.
    pub chunks: Vec<f32>,
    /// `n x 2` codes.
    pub codes: Vec<u16>,
    /// Latent width (codebook width).
    pub latent_dim: usize,
    /// `n x latent_dim` latents `e_0[c_0] + e_1[c_1]`.
    pub latents: Vec<f32>,
}

impl Samples {
    /// Chunk `i` (`chunk_len x action_dim`).
    pub fn chunk(&self, i: usize) -> &[f32] {
        let w = self.chunk_len * self.action_dim;
        &self.chunks[i * w..(i + 1) * w]
    }
}

/// A policy: the shared model and this worker's frame cache and scratch.
#[derive(Clone, Debug)]
pub struct Policy {
    model: Arc<Model>,
    /// Recently seen frames and their image tokens, newest last.
    cache: VecDeque<(Vec<u8>, Vec<f32>)>,
    /// Frames encoded since creation (tests and benchmarks).
    encoded: usize,
    /// Heads at the newest action query of each prepared window.
    heads: HeadOutputs,
    prepared: usize,
}

impl Policy {
    /// A policy over a loaded model.
    pub fn new(model: Arc<Model>) -> Policy {
        Policy {
            model,
            cache: VecDeque::new(),
            encoded: 0,
            heads: HeadOutputs::default(),
            prepared: 0,
        }
    }

    /// Loads a checkpoint folder ([`Model::load`]).
    pub fn load(dir: &Path) -> Result<Policy> {
        Ok(Policy::new(Arc::new(Model::load(dir)?)))
    }

    /// The model.
    pub fn model(&self) -> &Model {
        &self.model
    }

    /// Frames passed through the encoder so far.
    pub fn frames_encoded(&self) -> usize {
        self.encoded
    }

    /// Forgets the cached frame tokens (the next windows encode every frame again).
    pub fn clear_cache(&mut self) {
        self.cache.clear();
    }

    /// The image token of `frame`, from the cache or the encoder.
    fn image_token(&mut self, frame: &[u8]) -> Result<Vec<f32>> {
        if let Some((_, tok)) = self.cache.iter().find(|(f, _)| f.as_slice() == frame) {
            return Ok(tok.clone());
        }
        let tok = self.model.frame_token(frame, None)?;
        self.encoded += 1;
        // Two windows' worth: enough for consecutive decisions of one episode.
        if self.cache.len() == 2 * self.model.cfg.n_obs_steps {
            self.cache.pop_front();
        }
        self.cache.push_back((frame.to_vec(), tok.clone()));
        Ok(tok)
    }

    /// The batched part of a decision for every window: tokens, one GPT product, the heads.
    pub fn prepare(&mut self, windows: &[Window<'_>]) -> Result<()> {
        let cfg = &self.model.cfg;
        let (n, sd) = (cfg.n_obs_steps, cfg.state_dim);
        let len = self.model.query_window();
        let mut tokens = Vec::with_capacity(windows.len() * len * cfg.gpt_input_dim);
        for w in windows {
            if w.frames.len() != n || w.states.len() != n * sd {
                return Err(Error::argument(
                    "window",
                    format!(
                        "{} frames and {} state values, expected {n} and {}",
                        w.frames.len(),
                        w.states.len(),
                        n * sd
                    ),
                ));
            }
            let (mut images, mut states) = (Vec::new(), Vec::new());
            for (t, f) in w.frames.iter().enumerate() {
                images.extend(self.image_token(f)?);
                states.extend(self.model.state_token(&w.states[t * sd..(t + 1) * sd])?);
            }
            self.model.push_tokens(&images, &states, len, &mut tokens);
        }
        let features = self.model.query_features(&tokens, windows.len());
        self.heads = self.model.head.forward(&features, windows.len());
        self.prepared = windows.len();
        Ok(())
    }

    /// Draws `n` samples of prepared window `b` at `temperature` from `rng` into `out`.
    pub fn draw<R: rand::Rng + ?Sized>(
        &self,
        b: usize,
        n: usize,
        temperature: f32,
        rng: &mut R,
        out: &mut Samples,
    ) -> Result<()> {
        if b >= self.prepared {
            return Err(Error::argument(
                "b",
                format!("window {b} of {} prepared", self.prepared),
            ));
        }
        if n == 0 || n > 1 << 16 {
            return Err(Error::argument(
                "n",
                format!("{n}: expected 1..=65536 samples"),
            ));
        }
        if !(temperature > 0.0 && temperature.is_finite()) {
            return Err(Error::argument(
                "temperature",
                format!("{temperature}: must be positive and finite"),
            ));
        }
        let m = &self.model;
        let (c, wa, d) = (m.head.codes, m.head.chunk_values, m.head.latent_dim());
        let logits = &self.heads.logits[b * RVQ_LAYERS * c..][..RVQ_LAYERS * c];
        let per = RVQ_LAYERS * c * wa;
        let offsets = &self.heads.offsets[b * per..][..per];
        let probs: Vec<Vec<f64>> = (0..RVQ_LAYERS)
            .map(|g| softmax(&logits[g * c..(g + 1) * c], temperature))
            .collect();
        out.n = n;
        out.chunk_len = m.cfg.action_chunk_size;
        out.action_dim = m.cfg.action_dim;
        out.latent_dim = d;
        out.chunks.resize(n * wa, 0.0);
        out.codes.resize(n * RVQ_LAYERS, 0);
        out.latents.resize(n * d, 0.0);
        for i in 0..n {
            let mut codes = [0usize; RVQ_LAYERS];
            for g in 0..RVQ_LAYERS {
                codes[g] = categorical(&probs[g], rng.random::<f64>());
                out.codes[i * RVQ_LAYERS + g] = codes[g] as u16;
            }
            let chunk = &mut out.chunks[i * wa..(i + 1) * wa];
            m.head.chunk(offsets, &codes, chunk);
            m.action_stats().unnormalize(chunk);
            m.head.latent(&codes, &mut out.latents[i * d..(i + 1) * d]);
        }
        Ok(())
    }

    /// One decision: [`prepare`](Self::prepare) for `window`, then [`draw`](Self::draw).
    pub fn sample<R: rand::Rng + ?Sized>(
        &mut self,
        window: Window<'_>,
        n: usize,
        temperature: f32,
        rng: &mut R,
        out: &mut Samples,
    ) -> Result<()> {
        self.prepare(&[window])?;
        self.draw(0, n, temperature, rng, out)
    }
}

/// `softmax(z / t)` in `f64`.
fn softmax(z: &[f32], t: f32) -> Vec<f64> {
    let t = t as f64;
    let m = z.iter().fold(f64::NEG_INFINITY, |m, &v| m.max(v as f64));
    let e: Vec<f64> = z.iter().map(|&v| ((v as f64 - m) / t).exp()).collect();
    let s: f64 = e.iter().sum();
    e.into_iter().map(|v| v / s).collect()
}

/// The index whose cumulative probability first exceeds `u` in `[0, 1)`.
fn categorical(p: &[f64], u: f64) -> usize {
    let mut acc = 0.0;
    for (i, &q) in p.iter().enumerate() {
        acc += q;
        if u < acc {
            return i;
        }
    }
    p.iter().rposition(|&q| q > 0.0).unwrap_or(0)
}
