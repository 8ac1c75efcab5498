//! Criterion benches: env steps per second on one thread for the "near" and "push" workloads
//! (resets every 300 steps, coverage every step), for both engines; plus snapshot/restore,
//! coverage and rendering.
//!
//! `cargo bench -p pusht-sim --bench sim` (criterion reports `elem/s` = env steps/s).

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use pusht_sim::workload::{Kind, Workload};
use pusht_sim::{Engine, EnvParams, PushTEnv, coverage};
use std::hint::black_box;

fn env_steps(c: &mut Criterion) {
    let mut g = c.benchmark_group("env_step");
    g.throughput(Throughput::Elements(1));
    let engines = [
        ("chipmunk", EnvParams::default()),
        (
            "rapier",
            EnvParams {
                engine: Engine::Rapier,
                ..EnvParams::default()
            },
        ),
    ];
    for (name, params) in engines {
        for kind in [Kind::Near, Kind::Push] {
            let mut w = Workload::new(kind, params.clone()).expect("valid params");
            g.bench_function(format!("{name}/{}", kind.name()), |b| b.iter(|| w.step()));
            black_box(w.coverage_sum);
        }
    }
    g.finish();
}

fn planning_primitives(c: &mut Criterion) {
    let mut env = PushTEnv::new(EnvParams::default()).expect("valid params");
    env.reset(0);
    let s = env.state();
    for _ in 0..20 {
        env.step([s[2], s[3]]).expect("finite");
    }
    let snap = env.snapshot();
    c.bench_function("snapshot", |b| b.iter(|| black_box(env.snapshot())));
    c.bench_function("restore", |b| b.iter(|| env.restore(black_box(&snap))));
    let pose = env.block_pose();
    c.bench_function("coverage", |b| b.iter(|| coverage(black_box(&pose))));
}

#[cfg(feature = "render")]
fn rendering(c: &mut Criterion) {
    use pusht_sim::render::{Renderer, Scene, render, render_observation};
    let scene = Scene::from_state(&[256.0, 400.0, 300.0, 250.0, 0.7], Some([250.0, 390.0]));
    c.bench_function("render_96", |b| b.iter(|| render(black_box(&scene), 96)));
    c.bench_function("render_observation_96", |b| {
        b.iter(|| render_observation(black_box(&scene), 96))
    });
    // gym-pusht's images with a kept renderer: the 96 x 96 observation (no cross) and render()'s 680.
    let obs = Scene {
        action: None,
        ..scene
    };
    for (size, s) in [(96, obs), (680, scene)] {
        let mut r = Renderer::new(size, size).expect("valid size");
        let mut buf = vec![0u8; r.frame_len()];
        c.bench_function(&format!("renderer_into_{size}"), |b| {
            b.iter(|| {
                r.render_into(black_box(&s), &mut buf)
                    .expect("finite scene")
            })
        });
    }
}

#[cfg(not(feature = "render"))]
fn rendering(_: &mut Criterion) {}

criterion_group!(benches, env_steps, planning_primitives, rendering);
criterion_main!(benches);
