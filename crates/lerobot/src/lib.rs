//! LeRobot's image VQ-BeT (`lerobot/vqbet_pusht`, the policy of the TV-BID paper) in Rust, for
//! inference on a CPU.
//!
//! A checkpoint folder (`config.json` + `model.safetensors`, in the 2024 hub layout or LeRobot
//! 0.4's, [`config::Layout`]) loads into a [`Model`]: torchvision's ResNet18 (GroupNorm where the
//! configuration asks for it) on the centre-cropped frame, a spatial softmax with 32 keypoints, the
//! image and state projections, the GPT over `[image, state, action query]` tokens, single linear code
//! and offset heads and the residual VQ decoder, with min-max (un)normalisation from the checkpoint's
//! statistics. A [`Policy`] draws `N` chunks from one encoder + GPT pass per window.
//!
//! Frames are plain `H x W x 3` `u8` arrays (gym-pusht's `pixels`), states plain `f32`s: the crate
//! knows nothing of the simulator. Every product runs on `vqbet`'s fixed-order row kernel, so results
//! are bit-identical for any thread count, batch size and SIMD level (`TVBID_SIMD`).
//!
//! ```
//! use std::sync::Arc;
//! use lerobot_vqbet::{Model, Policy, Samples, Window};
//! use lerobot_vqbet::config::{Config, Layout};
//! use lerobot_vqbet::{random::random_tensors, weights::Tensors};
//! use rand::SeedableRng;
//! let mut cfg = Config::pusht(Layout::Y2024);
//! (cfg.gpt_n_layer, cfg.gpt_hidden_dim, cfg.gpt_input_dim, cfg.gpt_output_dim) = (1, 64, 64, 64);
//! let raw = random_tensors(&cfg, 1);
//! let tensors = Tensors::from_bytes(&lerobot_vqbet::random::to_bytes(&raw), "random".as_ref())?;
//! let mut policy = Policy::new(Arc::new(Model::from_tensors(cfg, tensors, None)?));
//! let frame = vec![255u8; 96 * 96 * 3];
//! let frames = [frame.as_slice(); 5];
//! let states = [256.0f32; 10];
//! let mut out = Samples::default();
//! let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(0);
//! policy.sample(Window { frames: &frames, states: &states }, 20, 0.1, &mut rng, &mut out)?;
//! assert_eq!((out.n, out.chunk(19).len()), (20, 10));
//! assert_eq!(policy.frames_encoded(), 1); // five equal frames, one encoder pass
//! # Ok::<(), lerobot_vqbet::Error>(())
//! ```

pub mod config;
pub mod conv;
pub mod dense;
pub mod encoder;
mod error;
pub mod gpt;
pub mod head;
mod model;
pub mod norm;
mod policy;
pub mod random;
pub mod resnet;
pub mod stats;
pub mod weights;

pub use error::{Error, Result};
pub use model::{CONFIG_FILE, Model, Trace, WEIGHTS_FILE};
pub use policy::{Policy, Samples, Window};
