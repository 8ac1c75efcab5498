//! One decision of LeRobot's Push-T VQ-BeT at the real sizes (ResNet18 on an 84 x 84 crop, GPT
//! 8 x 8 x 512, N = 20 samples): a new frame through the encoder, the four cached ones reused, the
//! GPT up to the newest action query, the heads and the draws; and the parts alone.
//!
//! `cargo bench -p lerobot-vqbet --bench decision` (`TVBID_SIMD` pins the SIMD level; the crate
//! README has the figures and the PyTorch comparison).

use std::sync::Arc;

use criterion::{Criterion, criterion_group, criterion_main};
use lerobot_vqbet::config::{Config, Layout};
use lerobot_vqbet::random::{random_tensors, to_bytes};
use lerobot_vqbet::weights::Tensors;
use lerobot_vqbet::{Model, Policy, Samples, Window};
use rand::SeedableRng;

fn bench(c: &mut Criterion) {
    let cfg = Config::pusht(Layout::Y2024);
    let t = Tensors::from_bytes(&to_bytes(&random_tensors(&cfg, 2024)), "random".as_ref()).unwrap();
    let model = Arc::new(Model::from_tensors(cfg, t, None).unwrap());
    let base: Vec<Vec<u8>> = (0..5)
        .map(|i| vec![(40 * i) as u8 + 50; 96 * 96 * 3])
        .collect();
    let states = [
        100.0f32, 200.0, 110.0, 210.0, 120.0, 220.0, 130.0, 230.0, 140.0, 240.0,
    ];
    let mut policy = Policy::new(model.clone());
    let mut out = Samples::default();
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
    let mut newest = base[4].clone();
    let mut counter = 0u32;
    c.bench_function("decision: new frame + GPT + N=20", |b| {
        b.iter(|| {
            // A frame never seen before: the encoder runs once, the other four come from the cache.
            counter += 1;
            newest[..4].copy_from_slice(&counter.to_le_bytes());
            let frames: Vec<&[u8]> = base[..4]
                .iter()
                .map(|f| f.as_slice())
                .chain([newest.as_slice()])
                .collect();
            policy
                .sample(
                    Window {
                        frames: &frames,
                        states: &states,
                    },
                    20,
                    0.5,
                    &mut rng,
                    &mut out,
                )
                .unwrap();
        })
    });
    let frames: Vec<&[u8]> = base.iter().map(|f| f.as_slice()).collect();
    c.bench_function("GPT + heads + N=20 (all frames cached)", |b| {
        b.iter(|| {
            policy
                .sample(
                    Window {
                        frames: &frames,
                        states: &states,
                    },
                    20,
                    0.5,
                    &mut rng,
                    &mut out,
                )
                .unwrap()
        })
    });
    c.bench_function("encoder: one frame", |b| {
        b.iter(|| model.frame_token(&base[0], None).unwrap())
    });
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(20);
    targets = bench
}
criterion_main!(benches);
