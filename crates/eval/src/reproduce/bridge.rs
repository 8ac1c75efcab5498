//! Converts a Push-T dataset (diffusion_policy zarr layout) into VQ-BeT training arrays.
//!
//! The VQ-BeT observation is diffusion_policy's low-dimensional one: the 9 block keypoints (x, y) then the
//! agent position (x, y), in pixels. Keypoints come from `data/keypoint` when the file has it and are
//! recomputed from the block pose in `data/state` otherwise (same formula as the simulator's).

use pusht_sim::dataset::PushTDataset;
use pusht_sim::{Pose, keypoints};

use crate::error::Result;

/// The dataset's observations, actions and episode boundaries as [`vqbet::data::Demonstrations`].
pub fn demonstrations(ds: &PushTDataset) -> Result<vqbet::data::Demonstrations> {
    let mut obs = Vec::with_capacity(ds.state.len());
    for (t, s) in ds.state.iter().enumerate() {
        let mut o = [0f32; 20];
        match &ds.keypoint {
            Some(kp) => {
                for (k, p) in kp[t].iter().enumerate() {
                    o[2 * k] = p[0];
                    o[2 * k + 1] = p[1];
                }
            }
            None => {
                let pose = Pose {
                    x: f64::from(s[2]),
                    y: f64::from(s[3]),
                    angle: f64::from(s[4]),
                };
                for (k, p) in keypoints(&pose).iter().enumerate() {
                    o[2 * k] = p[0] as f32;
                    o[2 * k + 1] = p[1] as f32;
                }
            }
        }
        o[18] = s[0];
        o[19] = s[1];
        obs.push(o);
    }
    let demos = vqbet::data::Demonstrations {
        obs,
        actions: ds.action.clone(),
        episode_ends: ds.episode_ends.clone(),
    };
    demos.validate()?;
    Ok(demos)
}
