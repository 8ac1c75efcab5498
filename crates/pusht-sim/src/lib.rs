//! Push-T on rapier2d, faithful to gym-pusht 0.1.8 / diffusion_policy's `PushTEnv`, and fast.
//!
//! (Crate docs are completed at the end of the issue.)

#![warn(missing_docs)]

pub mod coverage;
pub mod env;
pub mod error;
pub mod geometry;
pub mod legacy_rng;
pub mod params;
#[cfg(feature = "render")]
pub mod render;
mod chipmunk;
mod rapier_engine;
pub mod workload;

pub use coverage::{SUCCESS_THRESHOLD, coverage, coverage_of_vertices, is_success, reward};
pub use env::{
    DT, KP, KV, Obs, PushTEnv, ResetOrder, SUBSTEPS, Snapshot, StepResult, legacy_reset_state,
    placed_pose,
};
pub use error::{Result, SimError};
pub use geometry::{GOAL_POSE, Pose, keypoints, vertices, wrap_angle};
pub use legacy_rng::LegacyRng;
pub use params::{ContactTiming, Engine, EnvParams, ValidEnvParams};

/// Push-T datasets in diffusion_policy's zarr v2 layout (feature `zarr`).
#[cfg(feature = "zarr")]
pub mod dataset;
