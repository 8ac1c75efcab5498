//! A Push-T episode from diffusion_policy's first test seed with a simple scripted pusher, printing
//! coverage as it goes and, with the `render` feature, writing `rollout.gif`.
//!
//! `cargo run --release -p pusht-sim --example rollout`

use pusht_sim::{EnvParams, GOAL_POSE, PushTEnv};

fn main() -> Result<(), pusht_sim::SimError> {
    let mut env = PushTEnv::new(EnvParams::default())?;
    let mut obs = env.reset(100_000);
    println!("start: {:?}", obs.state);
    #[cfg(feature = "render")]
    let mut frames = Vec::new();
    let mut best: f64 = 0.0;
    for t in 0..env.max_episode_steps() {
        // Push the block's centre of gravity towards the goal from behind, 20 px at a time.
        let block = obs.block();
        let cog = block.to_world([0.0, 45.0]);
        let to_goal = [GOAL_POSE.x - cog[0], GOAL_POSE.y - cog[1]];
        let d = to_goal[0].hypot(to_goal[1]).max(1e-9);
        let behind = [
            cog[0] - 50.0 * to_goal[0] / d,
            cog[1] - 50.0 * to_goal[1] / d,
        ];
        let agent = obs.agent();
        let (dx, dy) = (behind[0] - agent[0], behind[1] - agent[1]);
        let step = 20.0 / dx.hypot(dy).max(20.0);
        let target = [agent[0] + dx * step, agent[1] + dy * step];
        let r = env.step(target)?;
        obs = r.obs;
        best = best.max(r.coverage);
        #[cfg(feature = "render")]
        frames.push((obs, target));
        if t % 50 == 0 {
            println!("step {t:3}: coverage {:.3}", r.coverage);
        }
        if r.terminated {
            println!("success at step {t}");
            break;
        }
    }
    println!(
        "best coverage {best:.3}; keypoint observation {:?}",
        &env.keypoint_obs()[..4]
    );
    #[cfg(feature = "render")]
    {
        use pusht_sim::render::{Scene, encode_gif};
        let scenes: Vec<Scene> = frames
            .iter()
            .map(|(o, a)| Scene {
                agent: o.agent(),
                block: o.block(),
                action: Some(*a),
            })
            .collect();
        let gif = encode_gif(&scenes, 192, 10)?;
        std::fs::write("rollout.gif", gif).map_err(|e| pusht_sim::SimError::Io {
            path: "rollout.gif".into(),
            source: e,
        })?;
        println!("wrote rollout.gif ({} frames)", scenes.len());
    }
    Ok(())
}
