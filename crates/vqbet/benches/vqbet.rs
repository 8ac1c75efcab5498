//! Criterion benches of the VQ-BeT policy: one decision (GPT forward + N samples) and one phase-2
//! training step, for the `official` and `cpu` presets with random weights.
//!
//! `cargo bench -p vqbet` (set `VQBET_BENCH_TRAIN=0` to skip the slow training-step group).
//! Reference (docs/reference/vqbet.md §6, PyTorch 2.15 on the same 2-core machine, official architecture):
//! N = 16 "shared" decision 2.2 ms (1 thread) / 1.9 ms (2 threads); training step at batch 512:
//! 406 ms (2 threads).

use criterion::{Criterion, criterion_group, criterion_main};
use std::hint::black_box;
use vqbet::bench::{TrainStepBench, obs_windows, random_policy};
use vqbet::{Params, Samples};

fn decisions(c: &mut Criterion) {
    let mut g = c.benchmark_group("decision");
    for preset in ["official", "cpu"] {
        let cfg = Params::preset(preset).unwrap().check().unwrap();
        let mut strong = random_policy(&cfg, 0);
        let mut weak = random_policy(&cfg, 1);
        let mut rng = <rand_chacha::ChaCha8Rng as rand::SeedableRng>::seed_from_u64(0);
        let mut out = Samples::default();
        let mut out_w = Samples::default();
        for (batch, n) in [(1usize, 16usize), (1, 40), (8, 16)] {
            let obs = obs_windows(batch);
            g.bench_function(format!("{preset}/batch{batch}/N{n}"), |b| {
                b.iter(|| {
                    strong
                        .sample(black_box(&obs), n, 1.0, &mut rng, &mut out)
                        .unwrap()
                })
            });
        }
        let obs = obs_windows(1);
        g.bench_function(format!("{preset}/batch1/strong20+weak20"), |b| {
            b.iter(|| {
                strong
                    .sample(black_box(&obs), 20, 1.0, &mut rng, &mut out)
                    .unwrap();
                weak.sample(black_box(&obs), 20, 1.0, &mut rng, &mut out_w)
                    .unwrap();
            })
        });
    }
    g.finish();
}

fn train_steps(c: &mut Criterion) {
    if std::env::var("VQBET_BENCH_TRAIN").is_ok_and(|v| v == "0") {
        return;
    }
    let mut g = c.benchmark_group("train_step");
    g.sample_size(10);
    for (preset, threads) in [("cpu", 1usize), ("cpu", 2), ("official", 2)] {
        let cfg = Params::preset(preset).unwrap().check().unwrap();
        let mut tb = TrainStepBench::new(&cfg, threads).unwrap();
        tb.step().unwrap();
        g.bench_function(
            format!("{preset}/batch{}/threads{threads}", cfg.phase2.batch_size),
            |b| b.iter(|| tb.step().unwrap()),
        );
    }
    g.finish();
}

criterion_group!(benches, decisions, train_steps);
criterion_main!(benches);
