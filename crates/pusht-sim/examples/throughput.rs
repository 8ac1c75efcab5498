//! Prints env steps/s of the "near" and "push" workloads (single thread), as one JSON line each.
//!
//! `cargo run --release -p pusht-sim --example throughput [-- STEPS]`

use pusht_sim::workload::{Kind, Workload};
use pusht_sim::{Engine, EnvParams};
use std::time::Instant;

fn main() {
    let n: u64 = std::env::args()
        .nth(1)
        .map(|s| s.parse().expect("STEPS"))
        .unwrap_or(200_000);
    let configs = [
        ("chipmunk", EnvParams::default()),
        (
            "rapier",
            EnvParams {
                engine: Engine::Rapier,
                ..EnvParams::default()
            },
        ),
        (
            "rapier-no-shortcut",
            EnvParams {
                engine: Engine::Rapier,
                shortcut: false,
                ..EnvParams::default()
            },
        ),
    ];
    for (name, params) in configs {
        for kind in [Kind::Near, Kind::Push] {
            let mut w = Workload::new(kind, params.clone()).expect("valid params");
            let t = Instant::now();
            for _ in 0..n {
                w.step();
            }
            let s = t.elapsed().as_secs_f64();
            println!(
                "{{\"engine\":\"{name}\",\"workload\":\"{}\",\"steps\":{n},\"steps_per_s\":{:.0},\"coverage_sum\":{:.3}}}",
                kind.name(),
                n as f64 / s,
                w.coverage_sum
            );
        }
    }
}
