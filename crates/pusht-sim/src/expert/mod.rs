//! The planning expert: privileged, simulation-based demonstrations of Push-T.
//!
//! The expert knows the true state and plans in the very simulator that records the
//! demonstrations (and evaluates policies): [`PushTEnv`](crate::PushTEnv)'s
//! `snapshot`/`restore`. It pushes the T with *primitives* — go to a contact point on the T's
//! outline, push for a few steps in a chosen direction at a chosen speed — chosen by simulating
//! them, closed loop: after every primitive it replans from the real state.
//!
//! * **Candidates** ([`candidates`](self)): contact points every `contact_spacing` px along the 8
//!   outline edges (jittered), a pre-contact point `15 + contact_gap` px out along the normal
//!   (dropped where the agent disk would touch the T, next to the concave corners), push
//!   directions at `push_angles` from the inward normal, speeds `push_speeds` for up to
//!   `push_steps` steps.
//! * **Two stages** (planner): every candidate is screened by a cheap simulation of its push alone
//!   (agent teleported to the pre-contact point), scored by progress per step
//!   `(C − C') / (steps + step_penalty)` with `C` the mean distance of the T's 8 outline vertices to
//!   the goal's and the approach length taken from the route; a push that reaches coverage > 0.95
//!   beats everything, the fastest first. The `top_k` best are then re-simulated exactly, with
//!   their full path, from the real state, and the best of those is executed. The real episode
//!   replays the plan bit for bit, so a demonstration ends at the first step with coverage > 0.95.
//! * **Approach** (route, curve): the target's path goes around the T's convex hull inflated by
//!   `hull_margin` (shortest path in a visibility graph of the rounded hull corners), then a
//!   straight run-in of `entry_length` px into the push. It is smoothed into arcs and lines:
//!   hull corners become arcs of radius `hull_margin`, and instead of reversing after a push, the
//!   target leaves along a turn of radius `turn_radius` that curves into the next approach, with
//!   an arrival turn into the run-in. Speeds: `cruise_speed` on lines, at most `max_turn` radians
//!   of turn per step on arcs, `entry_speed` on the run-in, ramps of `accel` px/step².
//! * **Mouse-like actions**: a target moves at most `max_step` px per step and stays within
//!   `max_lead` px of the agent (it waits for the agent otherwise), and stays in the window.
//! * An agent that **spawns overlapping** the block is first moved straight out of it.
//! * **Determinism**: the planning randomness (contact and angle jitter, tie-breaking) comes from a
//!   `ChaCha8Rng` seeded with `ExpertParams::seed` on the stream of the episode's reset seed, so
//!   a demonstration depends only on (parameters, seed); [`generate`] runs episodes in parallel
//!   and returns them in seed order, identical for any thread count.
//!
//! Why not sampling MPC: optimising short target sequences (10–16 steps) against a pose cost
//! solved at most ~60 % of the starts in a prototype, with jerky targets; the horizon is too
//! short to plan going around the block. Primitives chosen by simulation solved all of them.
//!
//! ```
//! use pusht_sim::expert::{Expert, ExpertParams, smoothness};
//! let expert = Expert::new(ExpertParams::default())?;
//! let demo = expert.demo(3)?;
//! assert!(demo.success && demo.len() < 300);
//! let s = smoothness(&demo.state, &demo.action);
//! assert!(s.max_step <= 20.0 + 1e-3 && s.max_lead <= 60.0 + 1e-3);
//! # Ok::<(), pusht_sim::SimError>(())
//! ```

mod candidates;
mod curve;
mod episode;
mod generate;
mod params;
mod planner;
mod replay;
mod route;
mod shape;
mod stats;
mod vec2;

pub use episode::{Demo, Expert};
pub use generate::generate;
#[cfg(feature = "zarr")]
pub use generate::to_dataset;
pub use params::{ExpertParams, ValidExpertParams};
pub use planner::pose_cost;
#[cfg(feature = "zarr")]
pub use replay::replay_dataset;
pub use replay::{EpisodeReplay, ReplayReport, replay_episode};
pub use stats::{DemoSummary, MOVING_EPS, Quantiles, REVERSAL, SHARP_TURN, Smoothness, smoothness};
