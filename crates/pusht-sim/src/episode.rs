//! Whole episodes for tools: an action sequence replayed from a state (what `cargo xtask sim rollout`
//! prints, so Python users can diff it against gym-pusht), and the frames of an episode for rendering
//! (from a reset and actions, or as a dataset recorded it).
//!
//! ```
//! use pusht_sim::episode::replay;
//! use pusht_sim::{EnvParams, PushTEnv, ResetOrder};
//! let mut env = PushTEnv::new(EnvParams::default()).unwrap();
//! let r = replay(&mut env, [100.0, 100.0, 300.0, 300.0, 0.5], ResetOrder::Legacy, &[[120.0, 110.0]; 3]).unwrap();
//! assert_eq!(r.steps.len(), 3);
//! ```

use serde::Serialize;

use crate::env::{PushTEnv, ResetOrder};
use crate::error::Result;

/// One step of a [`Replay`].
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ReplayStep {
    /// `[agent_x, agent_y, block_x, block_y, angle mod 2π]` after the action.
    pub state: [f64; 5],
    /// Goal coverage.
    pub coverage: f64,
    /// gym-pusht's reward.
    pub reward: f64,
    /// Coverage above the success threshold.
    pub success: bool,
    /// gym-pusht's `terminated`.
    pub terminated: bool,
}

/// An action sequence replayed from a state: the state after the reset, then one entry per action
/// (the replay does not stop at success).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Replay {
    /// The state after `reset_to_state`.
    pub init_state: [f64; 5],
    /// One entry per action.
    pub steps: Vec<ReplayStep>,
}

/// Resets `env` to `init` (in `order`) and applies `actions`; errors name a non-finite number.
pub fn replay(
    env: &mut PushTEnv,
    init: [f64; 5],
    order: ResetOrder,
    actions: &[[f64; 2]],
) -> Result<Replay> {
    let init_state = env.reset_to_state(init, order)?.state;
    let mut steps = Vec::with_capacity(actions.len());
    for &a in actions {
        let r = env.step(a)?;
        steps.push(ReplayStep {
            state: r.obs.state,
            coverage: r.coverage,
            reward: r.reward,
            success: r.success,
            terminated: r.terminated,
        });
    }
    Ok(Replay { init_state, steps })
}

/// The frames of an episode from the legacy reset of `seed`: the start, then one per action with its
/// target marker.
#[cfg(feature = "render")]
pub fn seed_scenes(
    env: &mut PushTEnv,
    seed: u32,
    actions: &[[f64; 2]],
) -> Result<Vec<crate::render::Scene>> {
    use crate::render::Scene;
    let start = env.reset(seed);
    let mut scenes = vec![Scene::from_state(&start.state, None)];
    for &a in actions {
        let r = env.step(a)?;
        scenes.push(Scene {
            agent: r.obs.agent(),
            block: r.obs.block(),
            action: Some(a),
        });
    }
    Ok(scenes)
}

/// The frames of episode `k` of a dataset: each recorded state (raw angle) with the target of the
/// action taken in it, where the mouse is at that moment; `None` when `k` is out of range.
#[cfg(all(feature = "render", feature = "zarr"))]
pub fn dataset_scenes(
    ds: &crate::dataset::PushTDataset,
    k: usize,
) -> Option<Vec<crate::render::Scene>> {
    let ep = ds.episode(k)?;
    Some(
        ep.state
            .iter()
            .zip(ep.action)
            .map(|(s, a)| {
                crate::render::Scene::from_state(&s.map(f64::from), Some(a.map(f64::from)))
            })
            .collect(),
    )
}
