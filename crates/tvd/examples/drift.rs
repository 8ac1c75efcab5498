//! TVD as a drift detector: a toy chunked policy predicts straight pushes from the current position;
//! between decisions the state receives random kicks that grow with the noise level, so consecutive
//! predictions of the same timesteps disagree more. The pairwise estimator (AH = 1 and AH = 3) and the
//! sliding window (CQ = 4, AH = 1) pick this up; finer grids (larger b) see more of it.
//!
//! Run: `cargo run --release -p tvd --example drift`

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};
use tvd::{Chunks, Grid, PairwiseTracker, WindowTracker};

const N: usize = 20;
const PH: usize = 5;
const DECISIONS: usize = 60;
const VELOCITY: [f32; 2] = [1.5, 1.0];

/// N chunks of PH actions: step t predicts `pos + (t + 1)·v`, plus per-sample spread.
fn sample(rng: &mut ChaCha8Rng, pos: [f32; 2], spread: f32) -> Vec<[f32; 2]> {
    let jitter = Normal::new(0.0f32, spread).unwrap();
    (0..N * PH)
        .map(|k| {
            let t = (k % PH + 1) as f32;
            [
                pos[0] + VELOCITY[0] * t + jitter.sample(rng),
                pos[1] + VELOCITY[1] * t + jitter.sample(rng),
            ]
        })
        .collect()
}

/// Mean TVD over an episode with decisions every `ah` steps; `window` adds the sliding window.
fn episode(noise: f32, b: usize, ah: usize) -> (f64, Option<f64>) {
    let grid = Grid::pusht(b).unwrap();
    let mut pairwise = PairwiseTracker::new(grid, 0.9, ah).unwrap();
    let mut window = WindowTracker::new(grid, 0.9, 4).unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    let kick = Normal::new(0.0f32, 1.0).unwrap();
    let mut pos = [150.0f32, 150.0];
    let (mut sum_p, mut sum_w, mut count) = (0.0, 0.0, 0);
    for _ in 0..DECISIONS {
        let samples = sample(&mut rng, pos, 8.0);
        let set = Chunks::new(&samples, N, PH).unwrap();
        let p = pairwise.observe(set).unwrap().mean();
        let w = window.observe(set).unwrap().mean();
        if let (Some(p), Some(w)) = (p, w) {
            sum_p += p;
            sum_w += w;
            count += 1;
        }
        // Execute AH steps: the state follows the prediction plus a kick per step; walls keep it
        // inside the workspace (so the histograms never saturate in the edge bins).
        for _ in 0..ah {
            for d in 0..2 {
                pos[d] = (pos[d] + VELOCITY[d] + 15.0 * noise * kick.sample(&mut rng))
                    .clamp(60.0, 440.0);
            }
        }
    }
    let n = f64::from(count);
    (sum_p / n, (ah == 1).then_some(sum_w / n))
}

fn main() {
    println!("mean TVD over {DECISIONS} decisions (N = {N}, PH = {PH}, gamma = 0.9)");
    println!(
        "{:>6} {:>4} {:>10} {:>12} {:>10} {:>12}",
        "noise", "b", "AH=1 pair", "AH=1 window", "AH=3 pair", "σ(AH=1,s=1)"
    );
    for noise in [0.0f32, 1.0, 1.5] {
        for b in [5, 8, 12, 16] {
            let (p1, w1) = episode(noise, b, 1);
            let (p3, _) = episode(noise, b, 3);
            println!(
                "{noise:>6.1} {b:>4} {p1:>10.4} {:>12.4} {p3:>10.4} {:>12.4}",
                w1.unwrap(),
                tvd::sigma(1.0, p1)
            );
        }
    }
}
