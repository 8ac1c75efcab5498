//! Runs the planning expert on a few legacy resets, prints per-episode and summary statistics,
//! and (feature `render`, default) optionally writes one episode as an animated GIF.
//!
//! `cargo run --release -p pusht-sim --example expert_demo -- [EPISODES] [SEED_START] [--threads N] [--gif PATH] [--png-dir DIR] [--trace] [--params JSON]`
//!
//! The GIF shows the first episode; `--png-dir` also writes every 10th frame as a PNG, and
//! `--trace` prints its states and actions.

use pusht_sim::expert::{DemoSummary, ExpertParams, generate, smoothness};
use std::time::Instant;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut pos = Vec::new();
    let (mut threads, mut gif, mut png_dir, mut trace) =
        (0usize, None::<String>, None::<String>, false);
    let mut params = ExpertParams::default();
    let mut args = std::env::args().skip(1);
    while let Some(a) = args.next() {
        match a.as_str() {
            "--threads" => threads = args.next().ok_or("--threads needs a value")?.parse()?,
            "--gif" => gif = Some(args.next().ok_or("--gif needs a path")?),
            "--trace" => trace = true,
            // Overrides as JSON, e.g. `--params '{"cruise_speed": 19.5, "top_k": 8}'`.
            "--params" => {
                params = serde_json::from_str(&args.next().ok_or("--params needs JSON")?)?
            }
            "--png-dir" => png_dir = Some(args.next().ok_or("--png-dir needs a path")?),
            _ => pos.push(a.parse::<u32>().map_err(|_| format!("not a number: {a}"))?),
        }
    }
    let episodes = pos.first().copied().unwrap_or(5);
    let start = pos.get(1).copied().unwrap_or(0);
    let params = params.check()?;
    let t = Instant::now();
    let demos = generate(&params, start..start + episodes, threads, &|_| {})?;
    let secs = t.elapsed().as_secs_f64();
    if demos.len() <= 20 {
        for d in &demos {
            let s = smoothness(&d.state, &d.action);
            println!(
                "seed {:>4}: {} in {:>3} steps, {} primitives, coverage {:.3}, max step {:.1}, max lead {:.1}, turns>90 {}, reversals {}{}",
                d.seed,
                if d.success { "success" } else { "FAILED " },
                d.len(),
                d.primitives,
                d.coverage,
                s.max_step,
                s.max_lead,
                s.sharp,
                s.reversals,
                if d.escaped {
                    ", escaped an overlapping spawn"
                } else {
                    ""
                }
            );
        }
    } else {
        for d in demos.iter().filter(|d| !d.success) {
            println!(
                "seed {} FAILED after {} steps (coverage {:.3})",
                d.seed,
                d.len(),
                d.coverage
            );
        }
    }
    if let (true, Some(d)) = (trace, demos.first()) {
        println!("step   agent_x agent_y   block_x block_y  angle   target_x target_y  contacts");
        for (t, (s, a)) in d.state.iter().zip(&d.action).enumerate() {
            println!(
                "{t:>4}  {:>7.1} {:>7.1}   {:>7.1} {:>7.1} {:>6.3}   {:>7.1} {:>7.1}  {}",
                s[0], s[1], s[2], s[3], s[4], a[0], a[1], d.n_contacts[t]
            );
        }
    }
    println!("{}", DemoSummary::of(&demos));
    println!(
        "time       {secs:.2} s for {episodes} episodes ({:.3} s per episode)",
        secs / f64::from(episodes.max(1))
    );
    #[cfg(feature = "render")]
    if let Some(first) = demos.first() {
        use pusht_sim::render::{Scene, encode_gif, encode_png, render};
        let scenes: Vec<Scene> = first
            .state
            .iter()
            .zip(&first.action)
            .map(|(s, a)| Scene::from_state(&s.map(f64::from), Some(a.map(f64::from))))
            .collect();
        if let Some(path) = gif {
            std::fs::write(&path, encode_gif(&scenes, 256, 10)?)?;
            println!(
                "wrote {path} ({} frames of seed {})",
                scenes.len(),
                first.seed
            );
        }
        if let Some(dir) = png_dir {
            std::fs::create_dir_all(&dir)?;
            for (k, s) in scenes.iter().enumerate().step_by(10) {
                std::fs::write(
                    format!("{dir}/frame_{k:03}.png"),
                    encode_png(&render(s, 256))?,
                )?;
            }
        }
    }
    #[cfg(not(feature = "render"))]
    let _ = (gif, png_dir);
    Ok(())
}
