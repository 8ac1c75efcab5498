//! A synthetic toy task for examples, tests and benchmarks: no simulator needed.
//!
//! An "agent" moves from a random start towards one of two goals with constant speed; which goal is a
//! function of the observation (a flag in one observation dimension), so a policy can reach a low loss
//! only by reading the observation. Observations and actions are in the pixel range of Push-T.

use crate::config::OBS_DIM;
use crate::data::Demonstrations;
use crate::rng::{Purpose, stream};
use rand::RngExt;

/// `episodes` toy episodes of `len` steps, deterministic in `seed`.
pub fn toy_demonstrations(episodes: usize, len: usize, seed: u64) -> Demonstrations {
    let mut d = Demonstrations::default();
    for e in 0..episodes {
        let mut rng = stream(seed, Purpose::Split, 1000 + e as u64, 0);
        let goal_right = rng.random::<bool>();
        let goal = if goal_right {
            [400.0f32, 300.0]
        } else {
            [100.0f32, 150.0]
        };
        let mut pos = [
            rng.random_range(150.0f32..350.0),
            rng.random_range(150.0f32..350.0),
        ];
        for _ in 0..len {
            let dx = goal[0] - pos[0];
            let dy = goal[1] - pos[1];
            let dist = (dx * dx + dy * dy).sqrt().max(1e-3);
            let speed = dist.min(12.0);
            let action = [pos[0] + dx / dist * speed, pos[1] + dy / dist * speed];
            let mut o = [0.0f32; OBS_DIM];
            // Block keypoints: a fixed square around the goal; agent position last.
            for k in 0..9 {
                o[2 * k] = goal[0] + 10.0 * (k % 3) as f32;
                o[2 * k + 1] = goal[1] + 10.0 * (k / 3) as f32;
            }
            o[18] = pos[0];
            o[19] = pos[1];
            d.obs.push(o);
            d.actions.push(action);
            pos = action;
        }
        d.episode_ends.push(d.obs.len());
    }
    d
}
