//! Times decisions of a checkpoint folder (the one `scripts/lerobot_parity.py bench` times in
//! PyTorch): a new frame through the encoder + the GPT + N samples, median of R calls.
//!
//! `cargo run --release -p lerobot-vqbet --example decision_timing -- DIR [N] [R]`

use std::time::Instant;

use lerobot_vqbet::{Policy, Samples, Window};
use rand::SeedableRng;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1);
    let dir = std::path::PathBuf::from(args.next().ok_or("usage: decision_timing DIR [N] [R]")?);
    let n: usize = args.next().map(|s| s.parse()).transpose()?.unwrap_or(20);
    let reps: usize = args.next().map(|s| s.parse()).transpose()?.unwrap_or(50);
    let mut policy = Policy::load(&dir)?;
    let (h, w) = policy.model().cfg.image_hw;
    let base: Vec<Vec<u8>> = (0..5)
        .map(|i| vec![(40 * i) as u8 + 50; h * w * 3])
        .collect();
    let states = [
        100.0f32, 200.0, 110.0, 210.0, 120.0, 220.0, 130.0, 230.0, 140.0, 240.0,
    ];
    let mut newest = base[4].clone();
    let (mut out, mut rng) = (
        Samples::default(),
        rand_chacha::ChaCha8Rng::seed_from_u64(1),
    );
    let mut time = |label: &str,
                    new_frame: bool,
                    policy: &mut Policy|
     -> Result<(), Box<dyn std::error::Error>> {
        let mut ts = Vec::new();
        for r in 0..reps + 3 {
            if new_frame {
                newest[..8]
                    .copy_from_slice(&(r as u64 + 1_000_000 * new_frame as u64).to_le_bytes());
            }
            let frames: Vec<&[u8]> = base[..4]
                .iter()
                .map(|f| f.as_slice())
                .chain([newest.as_slice()])
                .collect();
            let t0 = Instant::now();
            policy.sample(
                Window {
                    frames: &frames,
                    states: &states,
                },
                n,
                0.5,
                &mut rng,
                &mut out,
            )?;
            if r >= 3 {
                ts.push(t0.elapsed().as_secs_f64() * 1e3);
            }
        }
        ts.sort_by(f64::total_cmp);
        println!(
            "{label}: median {:.2} ms, min {:.2} ms ({reps} calls, {} threads, SIMD {})",
            ts[reps / 2],
            ts[0],
            rayon::current_num_threads(),
            vqbet::simd::current().name()
        );
        Ok(())
    };
    time(
        &format!("decision (new frame + GPT + N = {n})"),
        true,
        &mut policy,
    )?;
    time(
        &format!("decision, all frames cached (GPT + N = {n})"),
        false,
        &mut policy,
    )?;
    Ok(())
}
