//! Replays gym-pusht's golden rollouts (and the committed wall/corner/overlap and wall-squeeze
//! rollouts) and prints the block error table: per rollout, the largest error over the first 20 steps, and the median
//! and largest error over all steps (position of the body origin in px, angle in rad).
//!
//! `cargo run --release -p pusht-sim --example fidelity [-- PATH/golden_rollouts.json]`
//!
//! `FIDELITY_SWEEP=1` adds the rapier engine under both contact timings and several
//! `length_unit`s (the measurement behind the rapier defaults).

use pusht_sim::{ContactTiming, Engine, EnvParams, PushTEnv, ResetOrder};
use serde_json::Value;

fn angle_diff(a: f64, b: f64) -> f64 {
    let d = (a - b).rem_euclid(std::f64::consts::TAU);
    d.min(std::f64::consts::TAU - d)
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    let n = v.len();
    if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    }
}

fn max(v: &[f64]) -> f64 {
    v.iter().copied().fold(0.0, f64::max)
}

/// Per-step block position and angle errors of one replayed rollout.
fn replay(params: &EnvParams, r: &Value) -> (Vec<f64>, Vec<f64>) {
    let init: Vec<f64> = serde_json::from_value(r["init"].clone()).expect("init");
    let actions: Vec<[f64; 2]> = serde_json::from_value(r["actions"].clone()).expect("actions");
    let steps = r["result"]["steps"]
        .as_array()
        .or(r["steps"].as_array())
        .expect("steps");
    let mut env = PushTEnv::new(params.clone()).expect("valid params");
    let order = if r["order"] == "exact" {
        ResetOrder::Exact
    } else {
        ResetOrder::Legacy
    };
    env.reset_to_state(init.try_into().expect("5 numbers"), order)
        .expect("finite init");
    let (mut px, mut rad) = (Vec::new(), Vec::new());
    for (a, g) in actions.iter().zip(steps) {
        let s = env.step(*a).expect("finite action").obs.state;
        let gs: Vec<f64> = serde_json::from_value(g["state"].clone()).expect("state");
        px.push((s[2] - gs[2]).hypot(s[3] - gs[3]));
        rad.push(angle_diff(s[4], gs[4]));
    }
    (px, rad)
}

fn table(title: &str, params: &EnvParams, rollouts: &[Value]) {
    println!("\n{title}\n");
    println!(
        "| rollout | steps | first 20: max px | first 20: max rad | median px | max px | median rad | max rad |"
    );
    println!("|---|---|---|---|---|---|---|---|");
    for r in rollouts {
        let name = r["seed"]
            .as_u64()
            .map(|s| format!("seed {s}"))
            .unwrap_or_else(|| r["name"].as_str().unwrap_or("?").into());
        let (px, rad) = replay(params, r);
        let k = px.len().min(20);
        println!(
            "| {name} | {} | {:.1e} | {:.1e} | {:.1e} | {:.1e} | {:.1e} | {:.1e} |",
            px.len(),
            max(&px[..k]),
            max(&rad[..k]),
            median(px.clone()),
            max(&px),
            median(rad.clone()),
            max(&rad)
        );
    }
}

fn load(path: &str) -> Vec<Value> {
    let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{path}: {e}"));
    let v: Value = serde_json::from_str(&text).unwrap_or_else(|e| panic!("{path}: {e}"));
    v["rollouts"].as_array().expect("rollouts").clone()
}

fn main() {
    let golden = std::env::args().nth(1).unwrap_or_else(|| {
        concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/tests/data/golden_rollouts.json"
        )
        .into()
    });
    let mut rollouts = load(&golden);
    rollouts.extend(load(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/tests/data/reference_rollouts.json"
    )));
    rollouts.extend(load(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/tests/data/wall_squeezes.json"
    )));
    let base = EnvParams::default();
    table("engine = chipmunk (default)", &base, &rollouts);
    let rapier = EnvParams {
        engine: Engine::Rapier,
        ..base
    };
    table(
        "engine = rapier (lagged timing, length_unit 2)",
        &rapier,
        &rollouts,
    );
    if std::env::var_os("FIDELITY_SWEEP").is_some() {
        for timing in [ContactTiming::Lagged, ContactTiming::Immediate] {
            for length_unit in [1.0, 2.0, 4.0, 10.0, 30.0, 100.0] {
                let p = EnvParams {
                    timing,
                    length_unit,
                    ..rapier.clone()
                };
                table(
                    &format!("rapier, {timing:?} timing, length_unit {length_unit}"),
                    &p,
                    &rollouts[..6],
                );
            }
        }
    }
}
