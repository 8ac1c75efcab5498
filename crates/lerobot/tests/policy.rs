//! Decisions: the frame cache, batching and threads change no bit, a prefix of the GPT input gives
//! the full sequence's outputs, and the samples follow the heads.

mod common;

use common::{bits, frames, policy, small};
use lerobot_vqbet::config::Layout;
use lerobot_vqbet::{Samples, Window};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

fn draw(p: &mut lerobot_vqbet::Policy, frames: &[&[u8]], states: &[f32], seed: u64) -> Samples {
    let mut out = Samples::default();
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    p.sample(Window { frames, states }, 20, 0.5, &mut rng, &mut out)
        .unwrap();
    out
}

#[test]
fn cached_frame_tokens_equal_recomputed_ones() {
    let cfg = small(Layout::Y2024);
    let (f, s) = frames();
    let mut p = policy(&cfg, 1);
    // Window 1 = frames 0..5; window 2 shifts by one (frame 4 repeated as the newest).
    let w1: Vec<&[u8]> = f.iter().map(|x| x.as_slice()).collect();
    let w2: Vec<&[u8]> = (1..5).chain([4]).map(|i| f[i].as_slice()).collect();
    let s2: Vec<f32> = (1..5)
        .chain([4])
        .flat_map(|i| [s[2 * i], s[2 * i + 1]])
        .collect();
    draw(&mut p, &w1, &s, 3);
    assert_eq!(p.frames_encoded(), 5);
    let cached = draw(&mut p, &w2, &s2, 4);
    assert_eq!(
        p.frames_encoded(),
        5,
        "every frame of the second window was seen"
    );
    p.clear_cache();
    let fresh = draw(&mut p, &w2, &s2, 4);
    assert_eq!(p.frames_encoded(), 9);
    assert_eq!(bits(&cached.chunks), bits(&fresh.chunks));
    assert_eq!(bits(&cached.latents), bits(&fresh.latents));
}

#[test]
fn batched_windows_and_thread_counts_give_the_same_bits() {
    let cfg = small(Layout::Y2024);
    let (f, s) = frames();
    let windows: Vec<Vec<&[u8]>> = (0..3)
        .map(|k| (0..5).map(|i| f[(i + k) % 5].as_slice()).collect())
        .collect();
    let states: Vec<Vec<f32>> = (0..3)
        .map(|k| {
            (0..5)
                .flat_map(|i| [s[2 * ((i + k) % 5)], s[2 * ((i + k) % 5) + 1] + k as f32])
                .collect()
        })
        .collect();
    let alone: Vec<Samples> = windows
        .iter()
        .zip(&states)
        .map(|(w, st)| draw(&mut policy(&cfg, 2), w, st, 9))
        .collect();
    let run = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        pool.install(|| {
            let mut p = policy(&cfg, 2);
            let ws: Vec<Window> = windows
                .iter()
                .zip(&states)
                .map(|(w, st)| Window {
                    frames: w,
                    states: st,
                })
                .collect();
            p.prepare(&ws).unwrap();
            (0..3)
                .map(|b| {
                    let mut out = Samples::default();
                    p.draw(b, 20, 0.5, &mut ChaCha8Rng::seed_from_u64(9), &mut out)
                        .unwrap();
                    bits(&out.chunks)
                })
                .collect::<Vec<_>>()
        })
    };
    let one = run(1);
    assert_eq!(one, run(2));
    for b in 0..3 {
        assert_eq!(
            one[b],
            bits(&alone[b].chunks),
            "window {b} batched vs alone"
        );
    }
    assert_ne!(one[0], one[1], "different windows give different samples");
}

#[test]
fn the_decision_prefix_equals_the_full_sequence_and_samples_follow_the_heads() {
    let cfg = small(Layout::Y2024);
    let (f, s) = frames();
    let w: Vec<&[u8]> = f.iter().map(|x| x.as_slice()).collect();
    let mut p = policy(&cfg, 5);
    let trace = p.model().trace(&w, &s).unwrap();
    let out = draw(&mut p, &w, &s, 11);
    // Row n - 1 of the trace's heads is the newest action query; every sample must be its chunk at
    // the sample's codes, bit for bit (the decision ran the GPT on a prefix only).
    let m = p.model();
    for i in 0..out.n {
        let codes = [out.codes[2 * i] as usize, out.codes[2 * i + 1] as usize];
        assert_eq!(
            bits(&m.chunk_at(&trace.heads, cfg.n_obs_steps - 1, &codes)),
            bits(out.chunk(i))
        );
    }
    // T = 0.1 on random logits concentrates the draws; T = 50 spreads them.
    let mut distinct = |t: f32| {
        let mut o = Samples::default();
        p.sample(
            Window {
                frames: &w,
                states: &s,
            },
            200,
            t,
            &mut ChaCha8Rng::seed_from_u64(1),
            &mut o,
        )
        .unwrap();
        let mut c: Vec<_> = o.codes.chunks(2).map(|c| (c[0], c[1])).collect();
        c.sort();
        c.dedup();
        c.len()
    };
    assert!(
        distinct(50.0) > distinct(0.1),
        "temperature spreads the codes"
    );
}

#[test]
fn bad_arguments_are_errors() {
    let cfg = small(Layout::Y2024);
    let (f, s) = frames();
    let w: Vec<&[u8]> = f.iter().map(|x| x.as_slice()).collect();
    let mut p = policy(&cfg, 1);
    let mut out = Samples::default();
    let mut rng = ChaCha8Rng::seed_from_u64(0);
    let e = p
        .sample(
            Window {
                frames: &w[..4],
                states: &s[..8],
            },
            20,
            0.5,
            &mut rng,
            &mut out,
        )
        .unwrap_err();
    assert!(e.to_string().contains("window"), "{e}");
    let short = vec![0u8; 10];
    let bad: Vec<&[u8]> = (0..5).map(|_| short.as_slice()).collect();
    let e = p
        .sample(
            Window {
                frames: &bad,
                states: &s,
            },
            20,
            0.5,
            &mut rng,
            &mut out,
        )
        .unwrap_err();
    assert!(e.to_string().contains("frame"), "{e}");
    let e = p
        .sample(
            Window {
                frames: &w,
                states: &s,
            },
            20,
            0.0,
            &mut rng,
            &mut out,
        )
        .unwrap_err();
    assert!(e.to_string().contains("temperature"), "{e}");
    let e = p
        .sample(
            Window {
                frames: &w,
                states: &s,
            },
            0,
            0.5,
            &mut rng,
            &mut out,
        )
        .unwrap_err();
    assert!(e.to_string().contains("`n`"), "{e}");
}
