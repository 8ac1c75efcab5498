//! The planning expert: privileged, simulation-based demonstrations of Push-T.
//!
//! The expert knows the true state and plans in the very simulator that records the
//! demonstrations (and evaluates policies): [`PushTEnv`](crate::PushTEnv)'s
//! `snapshot`/`restore`. It pushes the T with *primitives* — go to a contact point on the T's
//! outline, push for a few steps in a chosen direction at a chosen speed — chosen by simulating
//! them, closed loop: after every primitive it replans from the real state.
//!
//! * **Candidates**: contact points every `contact_spacing` px along the 8 outline edges
//!   (jittered), a pre-contact point `15 + contact_gap` px out along the normal (dropped where the
//!   agent disk would touch the T, next to the concave corners), push directions at `push_angles`
//!   from the inward normal, speeds `push_speeds` for up to `push_steps` steps.
//! * **Two stages**: every candidate × speed is screened by a cheap simulation of its push alone
//!   (agent teleported to the pre-contact point, already moving), scored by progress per step
//!   `(C − C') / (steps + step_penalty)` with `C` the mean distance of the T's 8 outline vertices
//!   to the goal's and the approach length taken from the route; a push that reaches a coverage
//!   above 0.95 beats everything, the fastest first. The `top_k` best are re-simulated exactly from
//!   the real state with their full path; every step of the push is a possible end, scored after
//!   a 3-step look-ahead of the next departure (the agent lags its target, so the block keeps
//!   moving briefly), and the best (candidate, end) is executed. If none of them makes progress,
//!   the next `top_k` are tried. The planner's model *is* the environment, so executing the plan
//!   reproduces its simulation bit for bit, and a demonstration ends at the first step with
//!   coverage > 0.95 in the very simulator that evaluates policies.
//! * **Approach**: the target's path goes around the T's convex hull inflated by `hull_margin`
//!   (shortest path in a visibility graph of the rounded hull corners and the hull points
//!   nearest the start and end), then a straight run-in of `entry_length` px into the push. It is
//!   built from arcs and lines like a Dubins path: hull corners become arcs of radius
//!   `hull_margin`; instead of reversing after a push, the target leaves along a turn of radius
//!   `turn_radius` that curves into the next approach (the back-off); an arrival turn of radius
//!   `arrival_radius` leads into the run-in. Speeds: `cruise_speed` on lines, at most `max_turn`
//!   radians of turn per step on arcs, `entry_speed` on the run-in, the push speed on the push,
//!   ramps of `accel` px/step².
//! * **Mouse-like actions**: a target moves at most `max_step` px per step (every speed is capped
//!   by it), stays within `max_lead` px of the agent (it waits for the agent otherwise), and
//!   inside the 512 × 512 window; targets are rounded to `f32` before they are simulated, as they
//!   are recorded.
//! * **Execution noise** (`exec_noise`, default 0): Gaussian noise of that many px is added to
//!   every executed target while the clean target is recorded (DART, Laskey et al. 2017). The
//!   noise-free expert's states follow its own plans exactly, so a policy that drifts off them
//!   has never seen a correction; with noise, every replan starts from a perturbed state and the
//!   demonstrations show how to recover. A replay of a noisy demonstration is no longer exact.
//! * An agent that **spawns overlapping** the block is first moved out of it, closed loop, along
//!   the shortest straight way out (the escape is part of the recorded demonstration).
//! * **Determinism**: the planning randomness (contact and angle jitter, tie-breaking) comes from a
//!   `ChaCha8Rng` seeded with `ExpertParams::seed` on the stream of the episode's reset seed, so
//!   a demonstration depends only on (parameters, seed); [`generate`] runs episodes in parallel
//!   (rayon) and returns them in seed order, identical for any thread count.
//! * **Replay**: a demonstration starts from its first state rounded to `f32` and restored in the
//!   exact order, so replaying written demonstrations (`replay_dataset`) gives zero error.
//!
//! # Measured (default parameters, Chipmunk engine, seeds 0..999, legacy resets)
//!
//! `cargo xtask demos --episodes 1000 --seed-start 0 --threads 2` (release, 2-core machine
//! shared with other jobs): 1000/1000 successes; length p50 91, p90 126, max 205, mean 91.7
//! steps (the human demonstrations average 124.5); 6.0 primitives per episode; target moves
//! p50 16, max 19.5 px per step; target-to-agent distance p50 34.7, max 47.9 px; of 91,618 moving
//! steps 1.97 % turn by more than 90° and 0.54 % by more than 150°; 79 spawns overlapped the block;
//! 25.5 s wall (50.5 CPU-s, about 0.05 s per episode and core). `cargo xtask dataset replay` of
//! the result: 1000/1000 bit-identical. Replayed open loop with the rapier engine instead, 821 of
//! the 1000 still reach the goal (engines differ by a few px, the threshold tolerates 2–3).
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
mod diversity;
mod episode;
mod generate;
mod params;
mod planner;
mod replay;
mod route;
mod schedule;
mod shape;
mod stats;
mod style;
mod vec2;

pub use diversity::{Diversity, PART_PX, diversity};
pub use episode::{Demo, Expert};
pub use generate::generate;
#[cfg(feature = "zarr")]
pub use generate::to_dataset;
pub use params::{ExpertOverrides, ExpertParams, ValidExpertParams};
pub use planner::pose_cost;
#[cfg(feature = "zarr")]
pub use replay::replay_dataset;
pub use replay::{EpisodeReplay, ReplayReport, replay_episode};
pub use schedule::NoiseSchedule;
pub use stats::{DemoSummary, MOVING_EPS, Quantiles, REVERSAL, SHARP_TURN, Smoothness, smoothness};
