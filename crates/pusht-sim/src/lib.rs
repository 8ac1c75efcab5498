//! Push-T, faithful to gym-pusht 0.1.8 / diffusion_policy's `PushTEnv`, and fast.
//!
//! A kinematic disk (the agent, radius 15) pushes a T-shaped block (bar 120 × 30 plus stem 30 × 90,
//! mass 1, inertia 3000, centre of gravity (0, 45): the reference's values) in a 512 × 512 pixel
//! world with four thin walls; the task is to cover the goal T at `[256, 256, π/4]`. Every number
//! comes from the reference code (`docs/reference/gym-pusht.md` §2–9): 100 Hz physics, 10 substeps
//! per 10 Hz action, the PD agent `v += (100·(target − p) − 20·v)·0.01`, a quasi-static block
//! (pymunk `damping = 0` zeroes its velocity before every solve), friction and restitution 0,
//! reward `clip(coverage / 0.95, 0, 1)`, success `coverage > 0.95`, 300-step episodes, and
//! diffusion_policy's legacy reset sampler (numpy `RandomState`, bit for bit).
//!
//! ```
//! use pusht_sim::{EnvParams, PushTEnv};
//!
//! let mut env = PushTEnv::new(EnvParams::default())?;
//! let obs = env.reset(100_000); // diffusion_policy's first test seed
//! assert_eq!(obs.state[..2], [235.0, 124.0]);
//! let snap = env.snapshot(); // cheap copy for planning
//! let r = env.step([250.0, 140.0])?; // absolute target position of the agent
//! println!("coverage {:.3}, reward {:.3}, success {}", r.coverage, r.reward, r.success);
//! let vqbet_obs: [f32; 20] = r.obs.keypoint_obs(); // 9 block keypoints + agent
//! env.restore(&snap);
//! # Ok::<(), pusht_sim::SimError>(())
//! ```
//!
//! # Engines
//!
//! The block's contacts are solved by one of two engines ([`Engine`]):
//!
//! * **`Chipmunk`** (default): a re-implementation, in `f64`, of the part of Chipmunk 7.0.3 (the
//!   engine under pymunk and hence gym-pusht) that this scene uses: its step order (positions are
//!   integrated *before* contacts are found, so the block moves with the velocity solved in the
//!   previous substep), collision slop 0.1 and bias `1 − 0.9^(60·dt)`, contact persistence and
//!   warm starting, 10 sequential-impulse iterations, and the broad phase (`cpBBTree`) that
//!   decides the order in which simultaneous contacts are solved. It reproduces gym-pusht to
//!   rounding (table below) and is the faster engine.
//! * **`Rapier`**: rapier2d 0.36 solves the contacts (the recipe of `docs/reference/rust-notes.md` §2:
//!   velocity-based kinematic ball, dynamic T of two zero-density cuboids with explicit mass
//!   properties, `can_sleep(false)`, friction 0, velocities zeroed before every step). Two choices
//!   were measured on the golden rollouts: the *timing* ([`ContactTiming::Lagged`], Chipmunk's
//!   one-substep lag, beats `Immediate`: worst first-20-step error 0.56 vs 1.01 px, similar
//!   medians) and rapier's `length_unit`: 1–2 are best (mean median error 0.10 px), 10 gives 0.19,
//!   the "pixel world" 100 gives 1.17 px (its 2 px prediction distance and 0.5 px allowed error
//!   act like a contact skin Chipmunk does not have). Default: lagged, `length_unit = 2`. rapier
//!   agrees with gym-pusht within 1 px for single pushes but not in squeezes against walls
//!   (Chipmunk's ordering and slow bias are not rapier's), and is ~10× slower in contact.
//!
//! # Fidelity
//!
//! Replaying gym-pusht's golden rollouts (`tests/data/golden_rollouts.json`, 6 × 300 scripted
//! steps), the committed wall/corner/overlap rollouts (`scripts/pusht_reference_rollouts.py`) and
//! the wall squeezes (`scripts/pusht_wall_squeezes.py`: the T pressed into each wall by stem and
//! bar, into each corner, noisy pushing, up to 219 px past a wall), block error = distance between
//! body origins (px) and angle difference (rad); reproduce with
//! `cargo run --release -p pusht-sim --example fidelity`:
//!
//! | rollout | first 20 steps, max | all steps, median | all steps, max |
//! |---|---|---|---|
//! | golden seeds 100000–100005 (Chipmunk engine) | ≤ 5.7e-14 px | ≤ 1.1e-13 px | ≤ 1.2e-12 px, 1.1e-14 rad |
//! | walls, corner, slide, overlap, concave corner, exact order (Chipmunk) | ≤ 4.3e-13 px | ≤ 4.2e-13 px | ≤ 1.1e-12 px |
//! | closed-loop random pushing, 120 steps (Chipmunk) | 1.3e-13 px | 2.6e-11 px | 1.0e-7 px |
//! | 18 wall squeezes, 60–150 steps (Chipmunk; the file rounds states to 1e-9) | ≤ 1.6e-9 px | ≤ 1.6e-9 px | ≤ 1.5e-8 px |
//! | golden seeds (rapier engine) | ≤ 0.56 px, 0.003 rad | ≤ 0.29 px | ≤ 2.2 px |
//!
//! The agent is exact (pure kinematics with pymunk's operation order), resets match the 56
//! diffusion_policy evaluation starts exactly, and coverage matches shapely to 3e-15. Pushes
//! through the centre of gravity are unstable equilibria, so rounding-level differences can grow
//! in long closed-loop rollouts: long-horizon agreement is statistical. Measured over 50
//! closed-loop gym-pusht episodes of 300 steps (49 of them pressing the T into a wall), all 50 stay
//! within 1 px of gym-pusht, while gym-pusht replaying its own actions moved by 1e-7 px keeps 49
//! (`crates/py/tests/test_fidelity.py`).
//!
//! # Numbers at the boundary: `f64` in, `f32` for learning
//!
//! States, actions, poses and coverage are `f64`, as in gym-pusht and its reference data; the
//! Chipmunk engine computes in `f64` throughout (rapier is `f32` inside; the rapier engine keeps
//! the state in `f64` and applies rapier's per-substep displacements). The observations that feed
//! a network — [`Obs::keypoint_obs`] (diffusion_policy's 20-d keypoint observation) and
//! [`Obs::vertices`] (gym-pusht's 16-d `environment_state`) — are `f32`, like the datasets.
//!
//! # Speed
//!
//! An env step costs ~1.5–2 µs when the agent moves freely and ~6–8 µs while pushing (one
//! thread, Chipmunk engine; 10 substeps and the coverage included), i.e. 60–200× gym-pusht's
//! ≈3,100–3,700 steps/s on the same machine (the crate README has the side-by-side figures). The exact shortcut skips the contact solve of
//! substeps in which the agent cannot reach the block and the block is at rest away from the
//! walls; it is tested to be bit-identical to always solving.
//!
//! # Determinism
//!
//! One start state and action sequence give a bit-identical trajectory, across clones,
//! [`PushTEnv::snapshot`]/[`PushTEnv::restore`], threads and the shortcut (all tested).
//!
//! # Features
//!
//! * `render` (default): [`render`] — RGB frames at any size in gym-pusht's colours, PNG, GIF.
//! * `zarr` (default): `dataset` — diffusion_policy's zarr v2 dataset layout.

#![warn(missing_docs)]

mod chipmunk;
mod coverage;
mod env;
pub mod episode;
mod error;
pub mod expert;
mod geometry;
mod legacy_rng;
mod params;
mod physics;
mod rapier_engine;
#[cfg(feature = "render")]
pub mod render;
pub mod request;
pub mod workload;

pub use coverage::{SUCCESS_THRESHOLD, coverage, coverage_of_vertices, is_success, reward};
pub use env::{Obs, PushTEnv, ResetOrder, Snapshot, StepResult, legacy_reset_state, placed_pose};
pub use error::{Result, SimError};
pub use geometry::*;
pub use legacy_rng::LegacyRng;
pub use params::{ContactTiming, Engine, EnvParams, ValidEnvParams};
pub use physics::{DT, KP, KV, SUBSTEPS};

#[cfg(feature = "zarr")]
pub mod dataset;
