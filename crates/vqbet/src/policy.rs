//! Inference: N sampled action chunks per observation window, batched over environments.
//!
//! Per call: one GPT forward over every window ([`crate::infer`]: matrix-matrix products over all
//! `batch x 5` tokens), the heads on the last token only, then for each window and each of the `N`
//! samples an independent code per residual layer drawn from `softmax(logits_g / T)` (as the official
//! rollout, docs/reference/vqbet.md §1.7), and `chunk = decode(sum_g e_g[c_g]) * act_scale + sum_g offset_g[c_g]`. The decoder
//! is frozen, so `decode(...)` is a precomputed table over the `C^G` code tuples: a sample costs a few
//! additions. Each sample's latent `sum_g e_g[c_g]` is returned for the paper's latent-difference
//! statistic (paper §5.3).
//!
//! Two ways to call it: [`Policy::sample`] draws every window's samples from one generator (order
//! window, sample, layer); [`Policy::prepare`] + [`Policy::draw`] run the batched forward once and then
//! let each window draw from its own generator, which is what lockstep rollouts need. A window's
//! probabilities and offsets are bit-identical whatever other windows share the batch (the products
//! have a fixed per-row rounding, [`crate::rowkernel`]), so with per-window generators its samples do
//! not depend on the batch at all.
//!
//! All buffers belong to the [`Policy`] (workspace) and the caller's [`Samples`]; after the first call
//! with a given batch size and `N`, sampling does not allocate. Results are a deterministic function of
//! the model, the observations and the generator state.

use crate::checkpoint;
use crate::config::{ACT_DIM, OBS_DIM};
use crate::error::{Error, Result};
use crate::infer::{InferCache, gpt_last_tokens, mlp_forward};
use crate::loss::{sample_index, softmax, tuple_index};
use crate::model::VqBet;
use crate::tensor::ensure_len;
use rand::RngExt;
use std::path::Path;

/// A trained (or random) VQ-BeT model ready to sample, with its workspace. `Send`, not `Sync`: give
/// each thread its own `Policy` (cloning is cheap relative to a rollout).
#[derive(Clone, Debug)]
pub struct Policy {
    model: VqBet<f32>,
    decode_table: Vec<f32>,
    gpt: InferCache,
    bin_hidden: [Vec<f32>; 2],
    off_hidden: [Vec<f32>; 2],
    logits: Vec<f32>,
    offsets: Vec<f32>,
    x: Vec<f32>,
    probs: Vec<f32>,
    prepared: usize,
    parallel_heads: bool,
}

/// Sampled chunks of one [`Policy::sample`] call: `batch x n` samples.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Samples {
    /// Observation windows in the call.
    pub batch: usize,
    /// Samples per window.
    pub n: usize,
    /// Actions per chunk.
    pub chunk_len: usize,
    /// Latent width `D`.
    pub latent_dim: usize,
    /// Residual layers `G`.
    pub layers: usize,
    /// Chunks in pixels, `[batch, n, chunk_len]` of `[x, y]`.
    pub chunks: Vec<[f32; ACT_DIM]>,
    /// Latents `sum_g e_g[c_g]`, `[batch, n, D]`.
    pub latents: Vec<f32>,
    /// Sampled codes, `[batch, n, G]`.
    pub codes: Vec<u16>,
}

impl Samples {
    /// Chunk of sample `i` of window `b`.
    pub fn chunk(&self, b: usize, i: usize) -> &[[f32; ACT_DIM]] {
        let k = (b * self.n + i) * self.chunk_len;
        &self.chunks[k..k + self.chunk_len]
    }
    /// All `n` chunks of window `b`, sample-major.
    pub fn chunks_of(&self, b: usize) -> &[[f32; ACT_DIM]] {
        let k = b * self.n * self.chunk_len;
        &self.chunks[k..k + self.n * self.chunk_len]
    }
    /// Latent of sample `i` of window `b`.
    pub fn latent(&self, b: usize, i: usize) -> &[f32] {
        let k = (b * self.n + i) * self.latent_dim;
        &self.latents[k..k + self.latent_dim]
    }
    /// Codes of sample `i` of window `b`.
    pub fn codes_of(&self, b: usize, i: usize) -> &[u16] {
        let k = (b * self.n + i) * self.layers;
        &self.codes[k..k + self.layers]
    }
}

impl Policy {
    /// Wraps a model (precomputes the decoded-chunk table).
    pub fn new(model: VqBet<f32>) -> Policy {
        let decode_table = model.vqvae.decode_table();
        Policy {
            decode_table,
            gpt: InferCache::default(),
            bin_hidden: Default::default(),
            off_hidden: Default::default(),
            logits: Vec::new(),
            offsets: Vec::new(),
            x: Vec::new(),
            probs: Vec::new(),
            prepared: 0,
            parallel_heads: false,
            model,
        }
    }

    /// Evaluates the two heads concurrently (`rayon::join` on the current pool) instead of one after the
    /// other. At batch 1 a decision is bound by streaming the head weights from memory, so two threads
    /// reading one head each cut its latency; results are identical either way. Off by default (rollouts
    /// usually parallelise over environments instead).
    pub fn set_parallel_heads(&mut self, on: bool) {
        self.parallel_heads = on;
    }

    /// Loads a checkpoint (see [`checkpoint::load`]).
    pub fn load(path: &Path) -> Result<Policy> {
        Ok(Policy::new(checkpoint::load(path)?.model))
    }

    /// The model.
    pub fn model(&self) -> &VqBet<f32> {
        &self.model
    }

    /// Observations per window the model expects.
    pub fn obs_window(&self) -> usize {
        self.model.cfg.data.obs_window
    }

    /// Actions per chunk.
    pub fn chunk_len(&self) -> usize {
        self.model.cfg.data.chunk_len
    }

    /// Latent width.
    pub fn latent_dim(&self) -> usize {
        self.model.cfg.vqvae.latent_dim
    }

    /// Code probabilities `[batch, G, C]` (at the temperature) of the last [`sample`](Self::sample) call.
    pub fn code_probabilities(&self) -> &[f32] {
        &self.probs
    }

    /// Samples `n` chunks for each observation window (raw pixels, oldest first) at temperature
    /// `temperature`, drawing from `rng` in the order window, sample, residual layer.
    ///
    /// Windows are built as in training: at the start of an episode, repeat the first observation to
    /// fill the window. Chunk `k` of a sample is the action for the step of the window's last
    /// observation plus `k`.
    pub fn sample<const W: usize, R: rand::Rng + ?Sized>(
        &mut self,
        obs_windows: &[[[f32; OBS_DIM]; W]],
        n: usize,
        temperature: f32,
        rng: &mut R,
        out: &mut Samples,
    ) -> Result<()> {
        check_n(n)?;
        self.prepare(obs_windows, temperature)?;
        let batch = obs_windows.len();
        self.shape_samples(out, batch, n);
        for b in 0..batch {
            self.draw_into(b, b, n, rng, out);
        }
        Ok(())
    }

    /// The batched forward of a [`draw`](Self::draw) round: GPT and heads for every window, code
    /// probabilities at `temperature`. Window `b`'s results are bit-identical whatever the other
    /// windows are.
    pub fn prepare<const W: usize>(
        &mut self,
        obs_windows: &[[[f32; OBS_DIM]; W]],
        temperature: f32,
    ) -> Result<()> {
        if W != self.obs_window() {
            return Err(Error::arg(
                "obs_windows",
                format!(
                    "windows of {W} observations, the model expects {}",
                    self.obs_window()
                ),
            ));
        }
        if !(temperature.is_finite() && temperature > 0.0) {
            return Err(Error::arg(
                "temperature",
                format!("must be finite and > 0, got {temperature}"),
            ));
        }
        if let Some(b) = obs_windows
            .iter()
            .position(|w| w.iter().flatten().any(|v| !v.is_finite()))
        {
            return Err(Error::arg(
                "obs_windows",
                format!("window {b} contains a non-finite value"),
            ));
        }
        self.prepared = 0;
        if !obs_windows.is_empty() {
            self.forward(obs_windows, temperature);
        }
        self.prepared = obs_windows.len();
        Ok(())
    }

    /// Draws `n` samples for window `b` of the last [`prepare`](Self::prepare) from `rng` (order
    /// sample, residual layer) into `out`, laid out as a batch of one.
    pub fn draw<R: rand::Rng + ?Sized>(
        &self,
        b: usize,
        n: usize,
        rng: &mut R,
        out: &mut Samples,
    ) -> Result<()> {
        check_n(n)?;
        if b >= self.prepared {
            return Err(Error::arg(
                "window",
                format!("window {b} of a prepared batch of {}", self.prepared),
            ));
        }
        self.shape_samples(out, 1, n);
        self.draw_into(b, 0, n, rng, out);
        Ok(())
    }

    fn shape_samples(&self, out: &mut Samples, batch: usize, n: usize) {
        let cfg = &self.model.cfg;
        let (g_n, d, l) = (cfg.vqvae.layers, cfg.vqvae.latent_dim, cfg.data.chunk_len);
        out.batch = batch;
        out.n = n;
        out.chunk_len = l;
        out.latent_dim = d;
        out.layers = g_n;
        out.chunks.resize(batch * n * l, [0.0; ACT_DIM]);
        ensure_len(&mut out.latents, batch * n * d);
        out.codes.resize(batch * n * g_n, 0);
    }

    /// Samples of prepared window `b` into window slot `slot` of `out` (already shaped).
    fn draw_into<R: rand::Rng + ?Sized>(
        &self,
        b: usize,
        slot: usize,
        n: usize,
        rng: &mut R,
        out: &mut Samples,
    ) {
        let cfg = &self.model.cfg;
        let (g_n, c_n, d, l) = (
            cfg.vqvae.layers,
            cfg.vqvae.codes,
            cfg.vqvae.latent_dim,
            cfg.data.chunk_len,
        );
        let cd = l * ACT_DIM;
        let offsets = &self.offsets;
        let rvq = &self.model.vqvae.rvq;
        let mut codes = [0u16; 16];
        for i in 0..n {
            let s = slot * n + i;
            for g in 0..g_n {
                let p = &self.probs[(b * g_n + g) * c_n..(b * g_n + g + 1) * c_n];
                codes[g] = sample_index(p, rng.random::<f64>()) as u16;
            }
            let codes = &codes[..g_n];
            out.codes[s * g_n..(s + 1) * g_n].copy_from_slice(codes);
            let dec = &self.decode_table[tuple_index(codes, c_n) * cd..][..cd];
            let chunk = &mut out.chunks[s * l..(s + 1) * l];
            for k in 0..l {
                for a in 0..ACT_DIM {
                    let e = k * ACT_DIM + a;
                    let mut v = dec[e];
                    for (g, &c) in codes.iter().enumerate() {
                        v += offsets[((b * g_n + g) * c_n + c as usize) * cd + e];
                    }
                    chunk[k][a] = v;
                }
            }
            rvq.decode_codes(codes, &mut out.latents[s * d..(s + 1) * d]);
        }
    }

    /// GPT over all windows, heads on the last token, code probabilities at `temperature`.
    fn forward<const W: usize>(&mut self, obs_windows: &[[[f32; OBS_DIM]; W]], temperature: f32) {
        let batch = obs_windows.len();
        let m = &self.model;
        let arch = &m.prior;
        let (g_n, c_n) = (arch.heads.layers, arch.heads.codes);
        ensure_len(&mut self.x, batch * W * OBS_DIM);
        for (b, w) in obs_windows.iter().enumerate() {
            for (t, o) in w.iter().enumerate() {
                m.stats.normalize(
                    o,
                    &mut self.x[(b * W + t) * OBS_DIM..(b * W + t + 1) * OBS_DIM],
                );
            }
        }
        let p = &m.prior_params;
        gpt_last_tokens(&arch.gpt, p, &self.x, batch, W, &mut self.gpt);
        let last = &self.gpt.out;
        let (bh, oh) = (&mut self.bin_hidden, &mut self.off_hidden);
        let (logits, offsets) = (&mut self.logits, &mut self.offsets);
        if self.parallel_heads {
            rayon::join(
                || mlp_forward(&arch.heads.bin, p, last, batch, bh, logits),
                || mlp_forward(&arch.heads.offset, p, last, batch, oh, offsets),
            );
        } else {
            mlp_forward(&arch.heads.bin, p, last, batch, bh, logits);
            mlp_forward(&arch.heads.offset, p, last, batch, oh, offsets);
        }
        ensure_len(&mut self.probs, batch * g_n * c_n);
        for r in 0..batch * g_n {
            softmax(
                &self.logits[r * c_n..(r + 1) * c_n],
                temperature,
                &mut self.probs[r * c_n..(r + 1) * c_n],
            );
        }
    }
}

fn check_n(n: usize) -> Result<()> {
    if n == 0 {
        return Err(Error::arg("n_samples", "must be > 0"));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn assert_send<T: Send>() {}

    #[test]
    fn policy_and_samples_are_send() {
        assert_send::<Policy>();
        assert_send::<Samples>();
    }
}
