//! Writes the observations of the LeRobot parity fixture: five consecutive 96 x 96 Push-T frames
//! (gym-pusht's `pixels`, rendered by `pusht_sim::render::Renderer`) as PNGs and the agent
//! positions as JSON, from the legacy reset of a seed and a fixed push.
//!
//! `cargo run --release -p pusht-sim --example lerobot_frames -- OUT_DIR [SEED]`

use pusht_sim::render::{Frame, Renderer, Scene, encode_png};
use pusht_sim::{EnvParams, PushTEnv};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1);
    let out = std::path::PathBuf::from(args.next().ok_or("usage: lerobot_frames OUT_DIR [SEED]")?);
    let seed: u32 = args.next().map(|s| s.parse()).transpose()?.unwrap_or(1000);
    std::fs::create_dir_all(&out)?;
    let mut env = PushTEnv::new(EnvParams::default())?;
    env.reset(seed);
    let mut renderer = Renderer::new(96, 96)?;
    let mut states = Vec::new();
    for t in 0..5 {
        if t > 0 {
            // Push from the agent towards the block, then on.
            let (a, b) = (env.agent_pos(), env.block_pose());
            env.step([a[0] + (b.x - a[0]) * 0.3, a[1] + (b.y - a[1]) * 0.3])?;
        }
        let scene = Scene::from_state(&env.state(), None);
        let mut rgb = vec![0u8; renderer.frame_len()];
        renderer.render_into(&scene, &mut rgb)?;
        let png = encode_png(&Frame {
            width: 96,
            height: 96,
            rgb,
        })?;
        std::fs::write(out.join(format!("frame{t}.png")), png)?;
        states.push(env.agent_pos());
    }
    let json = serde_json::json!({ "seed": seed, "agent_pos": states });
    std::fs::write(
        out.join("states.json"),
        serde_json::to_string_pretty(&json)?,
    )?;
    eprintln!("wrote 5 frames and states.json to {}", out.display());
    Ok(())
}
