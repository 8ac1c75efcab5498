//! Replay check: re-simulate a dataset's actions from each episode's first state and compare.
//!
//! Each episode restarts from its recorded `state[0]` with [`ResetOrder::Exact`] (angle, then
//! position: how a recorded state is restored) and applies its actions; after action `t` the
//! simulated state, rounded to `f32` like the dataset, is compared with the recorded `state[t+1]`.
//! The expert's own demonstrations replay bit for bit; human demonstrations recorded in pymunk
//! drift (another engine).

use crate::env::{PushTEnv, ResetOrder};
use crate::error::Result;

/// Replay of one episode.
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize)]
pub struct EpisodeReplay {
    /// Episode index.
    pub episode: usize,
    /// Actions applied.
    pub steps: usize,
    /// Largest distance between simulated and recorded agent or block position (px).
    pub max_position_error: f64,
    /// Largest difference between simulated and recorded block angle (rad).
    pub max_angle_error: f64,
    /// Position error at the last recorded state (px).
    pub final_position_error: f64,
    /// Whether every simulated state equals the recorded one exactly (in `f32`).
    pub exact: bool,
    /// Whether the replay reached coverage > 0.95 at some step.
    pub success: bool,
    /// Coverage after the last action.
    pub final_coverage: f64,
}

/// Replays one episode in `env` (its parameters decide the engine). `state[t]` is the state
/// before `action[t]`; the two slices have the same length.
///
/// # Errors
/// A non-finite state or action.
pub fn replay_episode(
    env: &mut PushTEnv,
    episode: usize,
    state: &[[f32; 5]],
    action: &[[f32; 2]],
) -> Result<EpisodeReplay> {
    let mut out = EpisodeReplay {
        episode,
        steps: action.len(),
        exact: true,
        ..Default::default()
    };
    let Some(first) = state.first() else {
        return Ok(out);
    };
    env.reset_to_state(first.map(f64::from), ResetOrder::Exact)?;
    out.final_coverage = env.coverage();
    for (t, a) in action.iter().enumerate() {
        let r = env.step([f64::from(a[0]), f64::from(a[1])])?;
        out.success |= r.success;
        out.final_coverage = r.coverage;
        let Some(want) = state.get(t + 1) else {
            continue;
        };
        let got = [
            r.obs.state[0],
            r.obs.state[1],
            r.obs.state[2],
            r.obs.state[3],
            r.obs.angle_raw,
        ]
        .map(|x| x as f32);
        out.exact &= got == *want;
        let d = |i: usize| f64::from(got[i]) - f64::from(want[i]);
        let pos = d(0).hypot(d(1)).max(d(2).hypot(d(3)));
        out.max_position_error = out.max_position_error.max(pos);
        out.max_angle_error = out.max_angle_error.max(d(4).abs());
        out.final_position_error = pos;
    }
    Ok(out)
}

/// Replay of a whole dataset.
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize)]
pub struct ReplayReport {
    /// Per episode, in order.
    pub episodes: Vec<EpisodeReplay>,
    /// Largest position error over all episodes (px).
    pub max_position_error: f64,
    /// Largest angle error over all episodes (rad).
    pub max_angle_error: f64,
    /// Episodes whose replay reached the goal.
    pub successes: usize,
    /// Episodes replayed exactly.
    pub exact: usize,
}

impl ReplayReport {
    /// Aggregates per-episode replays.
    pub fn of(episodes: Vec<EpisodeReplay>) -> Self {
        let fold = |f: fn(&EpisodeReplay) -> f64| episodes.iter().map(f).fold(0.0, f64::max);
        Self {
            max_position_error: fold(|e| e.max_position_error),
            max_angle_error: fold(|e| e.max_angle_error),
            successes: episodes.iter().filter(|e| e.success).count(),
            exact: episodes.iter().filter(|e| e.exact).count(),
            episodes,
        }
    }
}

/// Replays every episode of `ds` in parallel (`threads` = 0: rayon's default), in order.
///
/// # Errors
/// Invalid environment parameters, a thread pool that cannot start, or a non-finite value.
#[cfg(feature = "zarr")]
pub fn replay_dataset(
    ds: &crate::dataset::PushTDataset,
    env: &crate::params::EnvParams,
    threads: usize,
) -> Result<ReplayReport> {
    use rayon::prelude::*;
    // Checked once here, so that building each worker's environment cannot fail.
    env.clone().check()?;
    let ranges: Vec<_> = ds.episodes().collect();
    let work = || {
        ranges
            .par_iter()
            .enumerate()
            .map_init(
                || PushTEnv::new(env.clone()),
                |env, (k, r)| {
                    let env = env.as_mut().map_err(|e| crate::SimError::InvalidParam {
                        name: "env",
                        value: e.to_string(),
                        reason: "could not build the environment",
                    })?;
                    replay_episode(env, k, &ds.state[r.clone()], &ds.action[r.clone()])
                },
            )
            .collect::<Result<Vec<_>>>()
    };
    let episodes = if threads == 0 {
        work()?
    } else {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .map_err(|_| crate::SimError::InvalidParam {
                name: "threads",
                value: threads.to_string(),
                reason: "could not start a thread pool of that size",
            })?
            .install(work)?
    };
    Ok(ReplayReport::of(episodes))
}
