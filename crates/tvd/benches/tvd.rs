//! Histogram + pairwise TVD estimator (the per-decision work of TV-BID's σ), for the paper's grid:
//! N ∈ {20, 40} samples, PH = 5, AH ∈ {1, 3}, b ∈ {5, 8, 12, 16}; plus the sliding window (CQ = 4).
//!
//! Run: `cargo bench -p tvd` (add `-- --measurement-time 2` for a quick pass).

use criterion::{BenchmarkId, Criterion, criterion_group, criterion_main};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::hint::black_box;
use tvd::{Chunks, Estimator, Grid};

const PH: usize = 5;

/// N chunks of PH actions around a random walk in [0, 512]² (deterministic, seed 0).
fn sample_set(rng: &mut ChaCha8Rng, n: usize) -> Vec<[f32; 2]> {
    let centre = [
        rng.random_range(100.0..400.0f32),
        rng.random_range(100.0..400.0f32),
    ];
    (0..n * PH)
        .map(|k| {
            let t = (k % PH) as f32;
            [
                centre[0] + 8.0 * t + rng.random_range(-30.0..30.0f32),
                centre[1] - 5.0 * t + rng.random_range(-30.0..30.0f32),
            ]
        })
        .collect()
}

fn pairwise(c: &mut Criterion) {
    let mut g = c.benchmark_group("histogram+pairwise");
    let mut rng = ChaCha8Rng::seed_from_u64(0);
    for n in [20, 40] {
        let prev = sample_set(&mut rng, n);
        let curr = sample_set(&mut rng, n);
        let (prev, curr) = (
            Chunks::new(&prev, n, PH).unwrap(),
            Chunks::new(&curr, n, PH).unwrap(),
        );
        for ah in [1, 3] {
            for b in [5, 8, 12, 16] {
                let mut est = Estimator::new(Grid::pusht(b).unwrap(), 0.9).unwrap();
                let id = BenchmarkId::from_parameter(format!("N{n}/AH{ah}/b{b}"));
                g.bench_function(id, |bench| {
                    bench.iter(|| {
                        let e = est
                            .pairwise(Some(black_box(prev)), black_box(curr), ah)
                            .unwrap();
                        black_box(e.mean())
                    })
                });
            }
        }
    }
    g.finish();
}

fn window(c: &mut Criterion) {
    let mut g = c.benchmark_group("histogram+window");
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    let n = 20;
    let sets: Vec<Vec<[f32; 2]>> = (0..5).map(|_| sample_set(&mut rng, n)).collect();
    let views: Vec<Chunks> = sets
        .iter()
        .map(|s| Chunks::new(s, n, PH).unwrap())
        .collect();
    for b in [5, 12] {
        let mut est = Estimator::new(Grid::pusht(b).unwrap(), 0.9).unwrap();
        g.bench_function(
            BenchmarkId::from_parameter(format!("N{n}/CQ4/b{b}")),
            |bench| {
                bench.iter(|| {
                    let e = est
                        .sliding_window(black_box(&views[..4]), black_box(views[4]), 4)
                        .unwrap();
                    black_box(e.mean())
                })
            },
        );
    }
    g.finish();
}

criterion_group!(benches, pairwise, window);
criterion_main!(benches);
