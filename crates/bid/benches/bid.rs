//! One full selector decision (validation, losses, TVD, σ, argmin, history update) at the paper's
//! size: N = 20 strong + 20 weak samples, PH = 5, AH = 1, b = 12 — for `tv-bid` (the acceptance
//! figure, target ≤ 10 µs) and, for context, the other BID variants.
//!
//! Run: `cargo bench -p bid` (add `-- --measurement-time 2` for a quick pass).

use bid::{Input, Knn, Losses, Params, SelectorKind};
use criterion::{BenchmarkId, Criterion, criterion_group, criterion_main};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::hint::black_box;
use tvd::Chunks;

const PH: usize = 5;
const N: usize = 20;

fn sample_set(rng: &mut ChaCha8Rng, n: usize, centre: [f32; 2]) -> Vec<[f32; 2]> {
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

fn decisions(c: &mut Criterion) {
    let mut rng = ChaCha8Rng::seed_from_u64(0);
    // Two alternating candidate sets so the TVD is not trivially 0.
    let cands = [
        sample_set(&mut rng, N, [250.0, 250.0]),
        sample_set(&mut rng, N, [260.0, 240.0]),
    ];
    let weak = sample_set(&mut rng, N, [300.0, 200.0]);
    let prior: Vec<[f32; 2]> = cands[0][1..PH].to_vec();
    let w = Chunks::new(&weak, N, PH).unwrap();
    let mut g = c.benchmark_group("decision N20+20 PH5 b12");
    let configs = [
        ("tv-bid", SelectorKind::TvBid, Params::default()),
        ("sw-bid CQ4", SelectorKind::SwBid, Params::default()),
        ("bid", SelectorKind::Bid, Params::default()),
        (
            "tv-bid knn-half",
            SelectorKind::TvBid,
            Params {
                knn: Knn::Half,
                ..Params::default()
            },
        ),
        (
            "bid-reference",
            SelectorKind::BidReference,
            Params::default(),
        ),
    ];
    for (name, kind, params) in configs {
        let params = params.check().unwrap();
        let mut sel = kind.build(&params, 1).unwrap();
        let mut losses = Losses::with_capacity(N);
        let mut i = 0usize;
        g.bench_function(BenchmarkId::from_parameter(name), |b| {
            b.iter(|| {
                i += 1;
                let c = Chunks::new(&cands[i % 2], N, PH).unwrap();
                let input = Input::new(black_box(c), black_box(w), Some(black_box(&prior[..])));
                black_box(sel.decide(&input, &mut losses).unwrap())
            })
        });
    }
    g.finish();
}

criterion_group!(benches, decisions);
criterion_main!(benches);
