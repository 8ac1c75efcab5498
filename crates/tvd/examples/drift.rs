//! TVD as a drift detector: a toy chunked policy whose predictions jitter more between decisions as
//! the "noise" grows; the pairwise (AH = 1, 3) and sliding-window (CQ = 4) estimators pick it up.
//!
//! Run: `cargo run --release -p tvd --example drift`

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};
use tvd::{Chunks, Grid, PairwiseTracker, WindowTracker};

const N: usize = 20;
const PH: usize = 5;
const DECISIONS: usize = 60;

/// N chunks of PH actions: a straight push from `start` with per-sample spread.
fn sample(rng: &mut ChaCha8Rng, start: [f32; 2], spread: f32) -> Vec<[f32; 2]> {
    let jitter = Normal::new(0.0f32, spread).unwrap();
    (0..N * PH)
        .map(|k| {
            let t = (k % PH) as f32;
            [
                start[0] + 12.0 * t + jitter.sample(rng),
                start[1] + 6.0 * t + jitter.sample(rng),
            ]
        })
        .collect()
}

fn main() {
    println!("mean TVD over {DECISIONS} decisions (N = {N}, PH = {PH}, gamma = 0.9)");
    println!(
        "{:>6} {:>4} {:>12} {:>12} {:>12} {:>10}",
        "noise", "b", "pair AH=1", "pair AH=3", "window CQ=4", "tanh(AH1)"
    );
    for noise in [0.0f32, 1.0, 1.5] {
        for b in [5, 12] {
            let grid = Grid::pusht(b).unwrap();
            let mut ah1 = PairwiseTracker::new(grid, 0.9, 1).unwrap();
            let mut ah3 = PairwiseTracker::new(grid, 0.9, 3).unwrap();
            let mut win = WindowTracker::new(grid, 0.9, 4).unwrap();
            let mut rng = ChaCha8Rng::seed_from_u64(7);
            let kick = Normal::new(0.0f32, 1.0).unwrap();
            let mut pos = [100.0f32, 150.0];
            let (mut s1, mut s3, mut sw, mut count) = (0.0, 0.0, 0.0, 0);
            for _ in 0..DECISIONS {
                // The state advances one step and gets a random kick proportional to the noise level.
                pos = [
                    pos[0] + 12.0 + 25.0 * noise * kick.sample(&mut rng),
                    pos[1] + 6.0 + 25.0 * noise * kick.sample(&mut rng),
                ];
                let samples = sample(&mut rng, pos, 10.0);
                let set = Chunks::new(&samples, N, PH).unwrap();
                let e1 = ah1.observe(set).unwrap().mean();
                let e3 = ah3.observe(set).unwrap().mean();
                let ew = win.observe(set).unwrap().mean();
                if let (Some(a), Some(c), Some(w)) = (e1, e3, ew) {
                    s1 += a;
                    s3 += c;
                    sw += w;
                    count += 1;
                }
            }
            let n = count as f64;
            println!(
                "{noise:>6.1} {b:>4} {:>12.4} {:>12.4} {:>12.4} {:>10.4}",
                s1 / n,
                s3 / n,
                sw / n,
                tvd::sigma(1.0, s1 / n)
            );
        }
    }
    println!("(AH = 3 here compares sets drawn one decision apart, with 3 steps of offset.)");
}
