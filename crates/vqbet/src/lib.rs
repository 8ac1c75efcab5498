//! VQ-BeT (Lee et al. 2024) for state-based Push-T, on faer, with hand-written backward passes.
//!
//! The policy of the TV-BID reproduction: a residual VQ-VAE turns 5-step action chunks into two
//! discrete codes (phase 1), then a causal GPT over the last 5 keypoint observations predicts, for
//! every token, a distribution over codes and per-code offsets (phase 2). A chunk is
//! `decode(sum_g e_g[c_g]) * act_scale + sum_g offset[g, c_g]`.
//!
//! * [`Params`] / [`ValidConfig`]: TOML configuration with the `official` and `cpu` presets.
//! * [`data::Demonstrations`] -> [`train::train`]: both phases, validation, checkpoints, resume, weak/strong.
//! * [`Policy`]: batched inference, one GPT forward per observation window and `N` code samples.
//! * [`checkpoint`]: safetensors files (PyTorch layout and names, config as JSON metadata).
//!
//! ```
//! use vqbet::{Params, Policy, data::ObsStats, model::VqBet, Samples};
//! use rand::SeedableRng;
//! let cfg = Params::tiny().check().unwrap();
//! let model = VqBet::<f32>::random(&cfg, ObsStats { min: [0.0; 20], max: [512.0; 20] }, 0);
//! let mut policy = Policy::new(model);
//! let obs = [[[256.0f32; 20]; 5]; 2]; // two environments
//! let mut out = Samples::default();
//! let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
//! policy.sample(&obs, 16, 1.0, &mut rng, &mut out).unwrap();
//! assert_eq!(out.chunk(1, 15).len(), 5);
//! ```
//!
//! Every layer is generic over [`float::Float`] (`f32` for training, `f64` for gradient checks). Training is
//! data-parallel over fixed batch shards with a fixed-order gradient reduction, so results are
//! bit-identical for any number of threads.

pub mod bench;
pub mod checkpoint;
mod config;
mod config_check;
pub mod data;
mod error;
pub mod files;
pub mod float;
pub mod gpt;
pub mod heads;
pub mod infer;
pub mod init;
pub mod layers;
pub mod loss;
pub mod model;
pub mod optim;
pub mod params;
mod policy;
pub mod prior;
pub mod rng;
pub mod rowkernel;
pub mod rvq;
pub mod schedule;
pub mod simd;
pub mod synthetic;
pub mod tensor;
pub mod train;
pub mod vqvae;

pub use config::*;
pub use error::{Error, Result};
pub use policy::{Policy, Samples};
