//! Rollouts: a chunked policy, a selector and action noise, run on Push-T into per-episode records.
//!
//! Takes a [`policy::ChunkPolicy`] (VQ-BeT, LeRobot's image VQ-BeT ([`lerobot`]) or the scripted pusher), a [`spec::RunConfig`] (AH, η,
//! selector) or a list of [`spec::WorkUnit`]s, and checked [`rollout::RolloutParams`]. Gives
//! [`records::EpisodeResult`]s (success, coverage, TVD̄, σ, latent difference, noise size), grouped into
//! [`records::UnitRecord`]s and appended to a crash-safe [`store::Store`] by [`sweep::run_units`].
//! Episodes run in lockstep batches ([`lockstep`]), and an episode's randomness depends only on
//! (evaluation seed, episode) ([`rng`]), so results do not depend on threads or batch sizes.
//! [`serve`] answers decisions for a caller that owns the environment.

pub mod bench;
pub mod diversity;
pub mod lerobot;
pub mod lockstep;
pub mod multimodality;
pub mod noise;
pub mod noise_size;
pub mod policy;
pub mod records;
pub mod rng;
pub mod rollout;
pub mod serve;
mod smoother;
pub mod spec;
pub mod store;
pub mod sweep;
