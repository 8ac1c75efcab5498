//! Open-loop prediction error of a VQ-BeT checkpoint on a dataset: for every step of every episode, the
//! policy sees the demonstration's own observation window and its chunk is compared with the
//! demonstration's next actions (mean absolute error per coordinate, pixels), separately for the
//! training and the held-out episodes of the checkpoint's own split.
//!
//! ```text
//! cargo run --release -p eval --example open_loop_error -- data/pusht_expert.zarr runs/vqbet/strong.safetensors [T]
//! ```

use pusht_sim::dataset::PushTDataset;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().collect();
    if args.len() < 3 {
        return Err(
            "usage: open_loop_error <dataset.zarr> <checkpoint.safetensors> [temperature]".into(),
        );
    }
    let temperature: f32 = args.get(3).map(|s| s.parse()).transpose()?.unwrap_or(1e-3);
    let demos = eval::reproduce::bridge::demonstrations(&PushTDataset::read(&args[1])?)?;
    let mut policy = vqbet::Policy::load(std::path::Path::new(&args[2]))?;
    // The training code's own split, windows and padded target chunks.
    let prep = vqbet::data::Prepared::new(&demos, &policy.model().cfg)?;
    let l = policy.chunk_len();
    let mut rng = ChaCha8Rng::seed_from_u64(0);
    let mut out = vqbet::Samples::default();
    for (name, win, episodes) in [
        ("train", &prep.train, prep.split.train.len()),
        ("val", &prep.val, prep.split.val.len()),
    ] {
        let (mut first, mut chunk) = (0f64, 0f64);
        for (tokens, &t) in win.tokens.chunks_exact(win.obs_window).zip(&win.steps) {
            let mut w = [[0f32; 20]; 5];
            for (slot, &s) in w.iter_mut().zip(tokens) {
                *slot = demos.obs[s as usize];
            }
            policy.sample(std::slice::from_ref(&w), 1, temperature, &mut rng, &mut out)?;
            let target = &prep.chunks[t as usize * prep.chunk_dim..][..prep.chunk_dim];
            for (k, (a, d)) in out
                .chunk(0, 0)
                .iter()
                .zip(target.chunks_exact(2))
                .enumerate()
            {
                let err = f64::from((a[0] - d[0]).abs() + (a[1] - d[1]).abs()) / 2.0;
                chunk += err;
                if k == 0 {
                    first += err;
                }
            }
        }
        let n = win.steps.len();
        println!(
            "{name}: {episodes} episodes, {n} steps, first-action L1 {:.2} px, chunk L1 {:.2} px",
            first / n as f64,
            chunk / (n * l) as f64
        );
    }
    Ok(())
}
