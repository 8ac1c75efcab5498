//! Hyper-parameters: [`Params`] (plain, serde/TOML) -> [`Params::check`] -> [`ValidConfig`].
//!
//! Two presets ship as TOML files in `configs/` and as constructors here (a test keeps them equal):
//!
//! * [`Params::official`]: the official VQ-BeT state-based Push-T sizes (docs/reference/vqbet.md §0–1):
//!   GPT 6 layers / 6 heads / 120, heads 256->1024->1024, RVQ 2 x 16 x 512, AdamW 5.5e-5, batch 512.
//! * [`Params::cpu`]: the recipe that reached 90 % on a 2-core CPU in the feasibility study
//!   (docs/reference/vqbet.md §5): GPT 4 / 4 / 128, heads 256->256->256, AdamW 3e-4 with warm-up and cosine,
//!   batch 256.
//!
//! Unknown or missing TOML keys are errors that name the key; [`Params::check`] rejects out-of-range or
//! inconsistent values with [`Error::Config`] naming the dotted field.
//!
//! ```
//! let cfg = vqbet::Params::cpu().check().unwrap();
//! assert_eq!(cfg.gpt.n_embd, 128);
//! let mut bad = vqbet::Params::cpu();
//! bad.gpt.n_head = 3;
//! assert!(bad.check().unwrap_err().to_string().contains("gpt.n_head"));
//! ```

use crate::error::{Error, Result};
use serde::{Deserialize, Serialize};
use std::path::Path;

/// Observation width: 9 T-block keypoints (x, y) + agent (x, y), pixels (diffusion_policy keypoint obs).
pub const OBS_DIM: usize = 20;
/// Action width: agent target (x, y), pixels.
pub const ACT_DIM: usize = 2;

/// All hyper-parameters of a VQ-BeT run.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Params {
    /// Run seed: every random stream derives from it.
    pub seed: u64,
    /// Windows and normalisation.
    pub data: DataParams,
    /// Residual VQ-VAE architecture.
    pub vqvae: VqVaeParams,
    /// Phase 1: RVQ training.
    pub phase1: Phase1Params,
    /// GPT architecture.
    pub gpt: GptParams,
    /// Code and offset heads.
    pub heads: HeadParams,
    /// Phase-2 loss.
    pub loss: LossParams,
    /// Phase 2: GPT + heads training.
    pub phase2: Phase2Params,
}

/// Observation windows, action chunks, validation split.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DataParams {
    /// Observations per window (GPT tokens), left-padded by repeating the first frame.
    pub obs_window: usize,
    /// Actions per chunk predicted by each token, padded past the episode end with the last action.
    pub chunk_len: usize,
    /// Fraction of episodes held out for the validation loss.
    pub val_fraction: f64,
    /// Actions are divided by this before the VQ-VAE encoder (and the decoder output multiplied).
    pub act_scale: f64,
    /// Training-time shift of the 9 block keypoints (px): each phase-2 training window moves them by
    /// one offset drawn uniformly from `[-obs_shift_px, obs_shift_px]²`, the agent and the actions
    /// unchanged. The keypoint analogue of the official policy's random-crop image augmentation
    /// (the crop moves the scene in the image, the agent state and the actions stay). Default 0.
    #[serde(default)]
    pub obs_shift_px: f64,
    /// Training-time Gaussian jitter (px, per coordinate and frame) of every observation of a
    /// phase-2 training window. Default 0.
    #[serde(default)]
    pub obs_jitter_px: f64,
}

/// Residual VQ-VAE (docs/reference/vqbet.md §1.3).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct VqVaeParams {
    /// Latent (code vector) width `D`.
    pub latent_dim: usize,
    /// Encoder hidden widths (`chunk_len * 2 -> hidden... -> D`).
    pub encoder_hidden: Vec<usize>,
    /// Decoder hidden widths (`D -> hidden... -> chunk_len * 2`).
    pub decoder_hidden: Vec<usize>,
    /// Residual quantiser layers (`vqvae_groups` of the reference).
    pub layers: usize,
    /// Codes per layer.
    pub codes: usize,
    /// EMA decay of the codebook statistics.
    pub ema_decay: f64,
    /// Laplace smoothing epsilon of the cluster sizes.
    pub ema_eps: f64,
    /// Multiplier of the summed commitment losses (5 in the reference).
    pub commitment_weight: f64,
    /// Multiplier of the L1 reconstruction loss (`encoder_loss_multiplier`, 1).
    pub recon_weight: f64,
}

/// Optimisation of phase 1 (Adam with L2 weight decay, as `torch.optim.Adam(weight_decay=...)`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Phase1Params {
    /// Optimiser steps.
    pub steps: usize,
    /// Chunks per step.
    pub batch_size: usize,
    /// Learning rate.
    pub lr: f64,
    /// L2 weight decay (added to the gradient).
    pub weight_decay: f64,
    /// Adam betas.
    pub betas: [f64; 2],
    /// Adam epsilon.
    pub eps: f64,
    /// Rows per shard: the batch is split into fixed shards processed in parallel (results do not
    /// depend on the thread count, but do depend on this value).
    pub shard_size: usize,
    /// Save a resumable checkpoint every this many steps.
    pub checkpoint_every: usize,
}

/// GPT (nanoGPT, docs/reference/vqbet.md §1.4).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GptParams {
    /// Transformer blocks.
    pub n_layer: usize,
    /// Attention heads.
    pub n_head: usize,
    /// Model width.
    pub n_embd: usize,
    /// Positional-embedding rows (>= `data.obs_window`; 30 in the reference).
    pub block_size: usize,
    /// Width of the output projection `lm_head` (input of the heads; 256 in the reference).
    pub output_dim: usize,
    /// Dropout on embeddings, attention, residual and MLP outputs (training only).
    pub dropout: f64,
}

/// Code and offset heads (docs/reference/vqbet.md §1.5).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct HeadParams {
    /// Hidden widths of both ReLU MLPs (`[1024, 1024]` in the reference; empty = a single linear layer).
    pub hidden: Vec<usize>,
}

/// Where the offset loss reads the predicted offsets.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum OffsetCodes {
    /// At codes sampled from the predicted distribution, as the official code (docs/reference/vqbet.md
    /// §1.5): the offsets learn to correct whatever code the policy will actually draw at rollout.
    Sampled,
    /// At the ground-truth codes of the target chunk (teacher forcing).
    GroundTruth,
    /// Per row, at the ground-truth codes with probability [`LossParams::gt_fraction`], else at
    /// sampled ones: the offsets learn partly where each code decodes, partly to correct a wrong draw.
    Mixed,
}

/// Phase-2 loss: `w_p focal(primary) + w_s focal(secondary) + w_o L1(offsets)`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LossParams {
    /// Weight of the focal loss of residual layer 0.
    pub primary_weight: f64,
    /// Weight of the focal loss of each further residual layer.
    pub secondary_weight: f64,
    /// Weight of the L1 action loss in pixels (10 in the Push-T reference).
    pub offset_weight: f64,
    /// Focal-loss exponent gamma.
    pub focal_gamma: f64,
    /// Codes at which the offsets are read for the L1 loss.
    pub offset_codes: OffsetCodes,
    /// Softmax temperature when sampling those codes during training.
    pub sample_temperature: f64,
    /// Share of rows whose offsets are read at the ground-truth codes when `offset_codes = "mixed"`.
    #[serde(default, skip_serializing_if = "is_zero")]
    pub gt_fraction: f64,
    /// Label smoothing ε of the code head: each layer's focal loss becomes `(1 − ε) FL + ε H(u, p)`,
    /// `H(u, p)` the cross-entropy against the uniform distribution over the codes, which keeps some
    /// mass on every code (an entropy floor). 0: the reference loss.
    #[serde(default, skip_serializing_if = "is_zero")]
    pub label_smoothing: f64,
}

/// Serde: the optional loss terms are left out of a file (and of the cache keys) while zero, so
/// configurations without them keep their keys.
fn is_zero(x: &f64) -> bool {
    *x == 0.0
}

/// Learning-rate schedule of phase 2.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ScheduleKind {
    /// Linear warm-up, then constant.
    Constant,
    /// Linear warm-up, then cosine decay to `min_lr_fraction * lr`.
    Cosine,
}

/// Optimisation of phase 2 (AdamW, decoupled weight decay on matrices only).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Phase2Params {
    /// Optimiser steps.
    pub steps: usize,
    /// Observation windows per step.
    pub batch_size: usize,
    /// Peak learning rate.
    pub lr: f64,
    /// Adam betas.
    pub betas: [f64; 2],
    /// Adam epsilon.
    pub eps: f64,
    /// Decoupled weight decay (linear weights only; biases, LayerNorm, embeddings excluded).
    pub weight_decay: f64,
    /// Global gradient-norm clip; 0 disables clipping.
    pub grad_clip: f64,
    /// Learning-rate schedule.
    pub schedule: ScheduleKind,
    /// Linear warm-up steps.
    pub warmup_steps: usize,
    /// Final learning rate of the cosine schedule as a fraction of `lr`.
    pub min_lr_fraction: f64,
    /// Windows per shard (see [`Phase1Params::shard_size`]).
    pub shard_size: usize,
    /// Save a resumable checkpoint every this many steps.
    pub checkpoint_every: usize,
    /// Compute the validation loss every this many steps (and at the end).
    pub val_every: usize,
    /// At most this many validation windows are scored.
    pub val_windows: usize,
    /// The weak policy (BID forward contrast) is the checkpoint after this fraction of the steps.
    pub weak_fraction: f64,
    /// Periodic checkpoints kept on disk, both phases together (older ones are deleted; `rvq`, `weak` and
    /// `strong` are always kept).
    pub keep_checkpoints: usize,
}

impl Params {
    /// The official VQ-BeT Push-T (state) configuration (docs/reference/vqbet.md §1).
    ///
    /// Deviations, all documented in the crate README: one AdamW with the nanoGPT decay split instead
    /// of the two optimisers (whose bin-head group inherits wd 0.01), no freezing of GPT and bin head in
    /// the second half, dropout 0 (the reference configures 0.1 but trains in `eval()` mode).
    pub fn official() -> Params {
        Params {
            seed: 0,
            data: DataParams {
                obs_window: 5,
                chunk_len: 5,
                val_fraction: 0.1,
                act_scale: 500.0,
                obs_shift_px: 0.0,
                obs_jitter_px: 0.0,
            },
            vqvae: VqVaeParams {
                latent_dim: 512,
                encoder_hidden: vec![128, 128],
                decoder_hidden: vec![128, 128],
                layers: 2,
                codes: 16,
                ema_decay: 0.8,
                ema_eps: 1e-5,
                commitment_weight: 5.0,
                recon_weight: 1.0,
            },
            phase1: Phase1Params {
                steps: 23_000,
                batch_size: 1024,
                lr: 1e-3,
                weight_decay: 1e-4,
                betas: [0.9, 0.999],
                eps: 1e-8,
                shard_size: 256,
                checkpoint_every: 1000,
            },
            gpt: GptParams {
                n_layer: 6,
                n_head: 6,
                n_embd: 120,
                block_size: 30,
                output_dim: 256,
                dropout: 0.0,
            },
            heads: HeadParams {
                hidden: vec![1024, 1024],
            },
            loss: LossParams {
                primary_weight: 5.0,
                secondary_weight: 0.5,
                offset_weight: 10.0,
                focal_gamma: 2.0,
                offset_codes: OffsetCodes::Sampled,
                sample_temperature: 1.0,
                gt_fraction: 0.0,
                label_smoothing: 0.0,
            },
            phase2: Phase2Params {
                steps: 215_000,
                batch_size: 512,
                lr: 5.5e-5,
                betas: [0.9, 0.999],
                eps: 1e-8,
                weight_decay: 2e-4,
                grad_clip: 0.0,
                schedule: ScheduleKind::Constant,
                warmup_steps: 0,
                min_lr_fraction: 1.0,
                shard_size: 128,
                checkpoint_every: 5000,
                val_every: 1000,
                val_windows: 4096,
                weak_fraction: 0.1,
                keep_checkpoints: 3,
            },
        }
    }

    /// The smaller CPU recipe of the feasibility study (docs/reference/vqbet.md §5, "small" model).
    pub fn cpu() -> Params {
        let mut p = Params::official();
        p.phase1.steps = 3000;
        p.phase1.checkpoint_every = 1000;
        p.gpt = GptParams {
            n_layer: 4,
            n_head: 4,
            n_embd: 128,
            block_size: 5,
            output_dim: 256,
            dropout: 0.0,
        };
        p.heads.hidden = vec![256, 256];
        p.phase2 = Phase2Params {
            steps: 14_000,
            batch_size: 256,
            lr: 3e-4,
            betas: [0.9, 0.999],
            eps: 1e-8,
            weight_decay: 2e-4,
            grad_clip: 0.0,
            schedule: ScheduleKind::Cosine,
            warmup_steps: 100,
            min_lr_fraction: 0.05,
            shard_size: 64,
            checkpoint_every: 1000,
            val_every: 500,
            val_windows: 4096,
            weak_fraction: 0.1,
            keep_checkpoints: 3,
        };
        p
    }

    /// A model small enough for unit tests and the `overfit_tiny` example (seconds of training).
    pub fn tiny() -> Params {
        let mut p = Params::cpu();
        p.vqvae.latent_dim = 16;
        p.vqvae.encoder_hidden = vec![32, 32];
        p.vqvae.decoder_hidden = vec![32, 32];
        p.vqvae.codes = 8;
        p.phase1 = Phase1Params {
            steps: 300,
            batch_size: 128,
            shard_size: 32,
            checkpoint_every: 100,
            ..p.phase1
        };
        p.gpt = GptParams {
            n_layer: 2,
            n_head: 2,
            n_embd: 32,
            block_size: 5,
            output_dim: 32,
            dropout: 0.0,
        };
        p.heads.hidden = vec![64];
        p.phase2 = Phase2Params {
            steps: 400,
            batch_size: 64,
            lr: 1e-3,
            warmup_steps: 20,
            shard_size: 16,
            checkpoint_every: 100,
            val_every: 100,
            val_windows: 256,
            ..p.phase2
        };
        p
    }

    /// A named preset: `official`, `cpu` or `tiny`.
    pub fn preset(name: &str) -> Result<Params> {
        match name {
            "official" => Ok(Params::official()),
            "cpu" => Ok(Params::cpu()),
            "tiny" => Ok(Params::tiny()),
            other => Err(Error::arg(
                "preset",
                format!("unknown preset `{other}` (expected official, cpu or tiny)"),
            )),
        }
    }

    /// Parses TOML text; `origin` names the source in error messages.
    pub fn from_toml_str(text: &str, origin: &str) -> Result<Params> {
        toml::from_str(text).map_err(|e| Error::ConfigParse {
            origin: origin.to_string(),
            message: e.to_string(),
        })
    }

    /// Reads and parses a TOML file.
    pub fn load(path: &Path) -> Result<Params> {
        let text = std::fs::read_to_string(path).map_err(|e| Error::io("reading", path, e))?;
        Params::from_toml_str(&text, &path.display().to_string())
    }

    /// Serialises to TOML.
    pub fn to_toml(&self) -> String {
        toml::to_string(self).expect("Params serialise to TOML")
    }
}

/// Parameters that passed [`Params::check`]; the only form the model and trainer accept.
#[derive(Clone, Debug, PartialEq)]
pub struct ValidConfig(pub(crate) Params);

impl std::ops::Deref for ValidConfig {
    type Target = Params;
    fn deref(&self) -> &Params {
        &self.0
    }
}

impl ValidConfig {
    /// The validated parameters.
    pub fn params(&self) -> &Params {
        &self.0
    }
    /// Unwraps the parameters (e.g. to modify and re-check them).
    pub fn into_params(self) -> Params {
        self.0
    }
    /// Width of one flattened action chunk (`chunk_len * 2`).
    pub fn chunk_dim(&self) -> usize {
        self.data.chunk_len * ACT_DIM
    }
    /// `codes^layers`: number of distinct code tuples (rows of the decoded-chunk table).
    pub fn code_tuples(&self) -> usize {
        self.vqvae.codes.pow(self.vqvae.layers as u32)
    }
    /// Phase-2 step at which the weak checkpoint is written (at least 1).
    pub fn weak_step(&self) -> usize {
        ((self.phase2.steps as f64 * self.phase2.weak_fraction).round() as usize)
            .clamp(1, self.phase2.steps)
    }
}
