//! Rollout GIFs for the report: one recorded episode rendered with the simulator's gym-pusht colours.

use pusht_sim::render::{Scene, encode_gif};

use crate::error::Result;
use crate::rollouts::records::Recording;

/// Encodes a recorded episode as an animated GIF of `size`² pixels at 10 frames per second (the
/// control rate), one frame per state with the action that led to it.
pub fn episode_gif(rec: &Recording, size: u32) -> Result<Vec<u8>> {
    let scenes: Vec<Scene> = rec
        .states
        .iter()
        .enumerate()
        .map(|(t, s)| {
            Scene::from_state(
                s,
                t.checked_sub(1).and_then(|i| rec.actions.get(i).copied()),
            )
        })
        .collect();
    Ok(encode_gif(&scenes, size, 10)?)
}
