//! Criterion bench of one batched lockstep decision: strong + weak `prepare_batch` over B windows, then
//! N = 20 + 20 draws per window from per-window generators (`cpu` preset, random weights).
//!
//! `cargo bench -p eval --bench lockstep`. Divide by B for the cost per episode-decision.

use criterion::{Criterion, criterion_group, criterion_main};
use eval::rollouts::policy::{ChunkPolicy, PolicySamples, VqBetPolicy};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use std::hint::black_box;

fn batched_decision(c: &mut Criterion) {
    let cfg = vqbet::Params::cpu().check().unwrap();
    let mut strong = VqBetPolicy::new(vqbet::bench::random_policy(&cfg, 0)).unwrap();
    let mut weak = VqBetPolicy::new(vqbet::bench::random_policy(&cfg, 1)).unwrap();
    let mut g = c.benchmark_group("lockstep_decision");
    for batch in [1usize, 8, 32, 64] {
        let windows = vqbet::bench::obs_windows(batch);
        let mut rngs: Vec<ChaCha8Rng> = (0..2 * batch as u64)
            .map(ChaCha8Rng::seed_from_u64)
            .collect();
        let mut out = vec![PolicySamples::default(); 2 * batch];
        g.bench_function(format!("cpu/batch{batch}/strong20+weak20"), |b| {
            b.iter(|| {
                for (p, half) in [(&mut strong, 0), (&mut weak, batch)] {
                    p.prepare_batch(black_box(&windows), 1.0).unwrap();
                    for k in 0..batch {
                        p.draw_prepared(
                            &windows,
                            k,
                            20,
                            1.0,
                            &mut rngs[half + k],
                            &mut out[half + k],
                        )
                        .unwrap();
                    }
                }
            })
        });
    }
    g.finish();
}

criterion_group!(benches, batched_decision);
criterion_main!(benches);
