//! LeRobot's `VQBeTModel` at evaluation, loaded from a checkpoint folder.
//!
//! The GPT input of a window of `n` observations (`docs/reference/vqbet.md` §2.1) is, per step `t`,
//! `[rgb_feature_projector(encoder(image_t)), state_projector(norm(state_t)), action_token]`, then
//! `n_action_pred_token - 1` more `action_token`s. The chunk executed at a rollout is the one of the
//! action query of the newest step (position `3 (n - 1) + 2`); with a causal GPT it needs only the
//! tokens up to that position, which [`Model::query_window`] computes.

use std::path::Path;

use crate::config::{Config, Layout, RVQ_LAYERS};
use crate::dense::Dense;
use crate::encoder::{EncoderTrace, RgbEncoder};
use crate::error::{Error, Result};
use crate::gpt::Gpt;
use crate::head::{Head, HeadOutputs};
use crate::stats::{FeatureStats, Stats};
use crate::weights::Tensors;

/// The network and its statistics.
#[derive(Clone, Debug)]
pub struct Model {
    /// The checked configuration.
    pub cfg: Config,
    /// The normalisation statistics.
    pub stats: Stats,
    /// Image encoder.
    pub encoder: RgbEncoder,
    rgb_projector: Dense,
    state_projector: Dense,
    action_token: Vec<f32>,
    /// The GPT.
    pub gpt: Gpt,
    /// Heads and decoder.
    pub head: Head,
}

/// Every intermediate output of one window through the full token sequence (parity checks).
#[derive(Clone, Debug, Default)]
pub struct Trace {
    /// Per frame.
    pub frames: Vec<EncoderTrace>,
    /// GPT outputs of every token (`tokens x out_dim`).
    pub gpt: Vec<f32>,
    /// Heads on the `n + p - 1` query tokens (LeRobot's order: one per step, then the future ones).
    pub heads: HeadOutputs,
}

/// Model file of a checkpoint folder.
pub const WEIGHTS_FILE: &str = "model.safetensors";
/// Configuration file of a checkpoint folder.
pub const CONFIG_FILE: &str = "config.json";

impl Model {
    /// Loads a checkpoint folder (`config.json`, `model.safetensors`, and with LeRobot 0.4 the
    /// `policy_preprocessor.json` / `policy_postprocessor.json` processors and their statistics).
    pub fn load(dir: &Path) -> Result<Model> {
        let cpath = dir.join(CONFIG_FILE);
        let text = std::fs::read_to_string(&cpath).map_err(|e| Error::io(&cpath, e))?;
        let cfg = Config::parse(&text, &cpath)?;
        let tensors = Tensors::read(&dir.join(WEIGHTS_FILE))?;
        let stats = match cfg.layout {
            Layout::V04 => Some(Stats::from_processors(&cfg, dir)?),
            Layout::Y2024 => None,
        };
        Model::from_tensors(cfg, tensors, stats)
    }

    /// Builds the model from its tensors; `stats` for the 0.4 layout, `None` to take the 2024
    /// buffers out of `t`. Every tensor of `t` must be used or known.
    pub fn from_tensors(cfg: Config, mut t: Tensors, stats: Option<Stats>) -> Result<Model> {
        let stats = match stats {
            Some(s) => s,
            None => Stats::from_buffers(&cfg, &mut t)?,
        };
        let state_in = match cfg.layout {
            // The 2024 code sized the state projector by the action's width.
            Layout::Y2024 if cfg.state_dim != cfg.action_dim => {
                return Err(Error::config(
                    Path::new(CONFIG_FILE),
                    "input_shapes.observation.state",
                    "the 2024 layout needs the state and the action of the same width",
                ));
            }
            _ => cfg.state_dim,
        };
        let d = cfg.gpt_input_dim;
        let k2 = 2 * cfg.keypoints;
        let encoder = RgbEncoder::load(
            &mut t,
            "vqbet.rgb_encoder",
            cfg.image_hw,
            cfg.crop,
            cfg.keypoints,
            cfg.use_group_norm,
            stats.image.clone(),
        )?;
        let lin = |t: &mut Tensors, name: &str, din: usize| -> Result<Dense> {
            let w = t.take(&format!("{name}.0.weight"), &[d, din])?;
            let b = t.take(&format!("{name}.0.bias"), &[d])?;
            Ok(Dense::from_torch(&w, Some(&b), din, d))
        };
        let rgb_projector = lin(&mut t, "vqbet.rgb_feature_projector", k2)?;
        let state_projector = lin(&mut t, "vqbet.state_projector", state_in)?;
        let action_token = t.take("vqbet.action_token", &[1, 1, d])?;
        let gpt = Gpt::load(
            &mut t,
            "vqbet.policy",
            (d, cfg.gpt_hidden_dim, cfg.gpt_output_dim),
            cfg.gpt_n_layer,
            cfg.gpt_n_head,
            cfg.gpt_block_size,
        )?;
        let head = Head::load(&mut t, "vqbet.action_head", &cfg)?;
        let targets = cfg.n_obs_steps + cfg.n_action_pred_token - 1;
        t.skip(
            "vqbet.select_target_actions_indices",
            &[targets, cfg.action_chunk_size],
        )?;
        t.finish()?;
        Ok(Model {
            cfg,
            stats,
            encoder,
            rgb_projector,
            state_projector,
            action_token,
            gpt,
            head,
        })
    }

    /// The image token of one `u8` frame (`H x W x 3`): encoder then `rgb_feature_projector`.
    pub fn frame_token(&self, frame: &[u8], trace: Option<&mut EncoderTrace>) -> Result<Vec<f32>> {
        let f = self.encoder.encode_u8(frame, trace)?;
        let mut tok = vec![0.0; self.cfg.gpt_input_dim];
        self.rgb_projector.forward(&f, 1, &mut tok);
        Ok(tok)
    }

    /// The state token of one raw state (pixels for Push-T).
    pub fn state_token(&self, state: &[f32]) -> Result<Vec<f32>> {
        if state.len() != self.cfg.state_dim {
            return Err(Error::argument(
                "state",
                format!("{} values, expected {}", state.len(), self.cfg.state_dim),
            ));
        }
        let mut s = state.to_vec();
        self.stats.state.normalize(&mut s);
        let mut tok = vec![0.0; self.cfg.gpt_input_dim];
        self.state_projector.forward(&s, 1, &mut tok);
        Ok(tok)
    }

    /// The first `len` tokens of a window's sequence from its image and state tokens
    /// (`n x input` each), appended to `out`.
    pub fn push_tokens(&self, images: &[f32], states: &[f32], len: usize, out: &mut Vec<f32>) {
        let d = self.cfg.gpt_input_dim;
        for i in 0..len {
            let step = i / 3;
            match (step < self.cfg.n_obs_steps, i % 3) {
                (true, 0) => out.extend_from_slice(&images[step * d..(step + 1) * d]),
                (true, 1) => out.extend_from_slice(&states[step * d..(step + 1) * d]),
                _ => out.extend_from_slice(&self.action_token),
            }
        }
    }

    /// Tokens up to the newest step's action query (all a rollout needs).
    pub fn query_window(&self) -> usize {
        self.cfg.query_position(self.cfg.n_obs_steps - 1) + 1
    }

    /// GPT outputs at the newest step's action query of `seqs` windows given their tokens
    /// (`seqs x query_window() x input`).
    pub fn query_features(&self, tokens: &[f32], seqs: usize) -> Vec<f32> {
        self.gpt.forward_last(tokens, seqs, self.query_window())
    }

    /// Every intermediate output of one window (`frames`: `n` frames `H x W x 3`; `states`: `n x
    /// state_dim`), through the full sequence as LeRobot's forward runs it.
    pub fn trace(&self, frames: &[&[u8]], states: &[f32]) -> Result<Trace> {
        let n = self.cfg.n_obs_steps;
        if frames.len() != n || states.len() != n * self.cfg.state_dim {
            return Err(Error::argument(
                "window",
                format!("expected {n} frames and {n} states"),
            ));
        }
        let mut trace = Trace::default();
        let (mut images, mut st) = (Vec::new(), Vec::new());
        for (i, f) in frames.iter().enumerate() {
            let mut t = EncoderTrace::default();
            images.extend(self.frame_token(f, Some(&mut t))?);
            trace.frames.push(t);
            st.extend(self.state_token(&states[i * self.cfg.state_dim..][..self.cfg.state_dim])?);
        }
        let len = self.cfg.tokens();
        let mut tokens = Vec::new();
        self.push_tokens(&images, &st, len, &mut tokens);
        trace.gpt = self.gpt.forward(&tokens, 1, len);
        let o = self.cfg.gpt_output_dim;
        let mut rows: Vec<f32> = Vec::new();
        for t in 0..n {
            rows.extend_from_slice(&trace.gpt[self.cfg.query_position(t) * o..][..o]);
        }
        for i in 3 * n..len {
            rows.extend_from_slice(&trace.gpt[i * o..][..o]);
        }
        trace.heads = self
            .head
            .forward(&rows, n + self.cfg.n_action_pred_token - 1);
        Ok(trace)
    }

    /// The unnormalised chunk (`W x A`) of query row `row` of `heads` at fixed `codes`.
    pub fn chunk_at(
        &self,
        heads: &HeadOutputs,
        row: usize,
        codes: &[usize; RVQ_LAYERS],
    ) -> Vec<f32> {
        let per = RVQ_LAYERS * self.head.codes * self.head.chunk_values;
        let mut out = vec![0.0; self.head.chunk_values];
        self.head
            .chunk(&heads.offsets[row * per..][..per], codes, &mut out);
        self.stats.action.unnormalize(&mut out);
        out
    }

    /// The action statistics (unnormalisation).
    pub fn action_stats(&self) -> &FeatureStats {
        &self.stats.action
    }
}
