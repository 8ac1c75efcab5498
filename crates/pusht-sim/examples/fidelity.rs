//! Replays gym-pusht's golden rollouts and prints the block error table (pixels and radians).
//!
//! `cargo run --release -p pusht-sim --example fidelity [-- PATH/golden_rollouts.json]`
//! Set `FIDELITY_SWEEP=1` to compare the timing models and rapier settings side by side.

use pusht_sim::{ContactTiming, Engine, EnvParams, PushTEnv, ResetOrder};
use serde_json::Value;

fn angle_diff(a: f64, b: f64) -> f64 {
    let d = (a - b).rem_euclid(std::f64::consts::TAU);
    d.min(std::f64::consts::TAU - d)
}

struct Row {
    seed: String,
    first20_px: f64,
    first20_rad: f64,
    median_px: f64,
    max_px: f64,
    median_rad: f64,
    max_rad: f64,
    final_px: f64,
    agent_max: f64,
}

fn median(v: &mut [f64]) -> f64 {
    v.sort_by(f64::total_cmp);
    let n = v.len();
    if n % 2 == 1 { v[n / 2] } else { 0.5 * (v[n / 2 - 1] + v[n / 2]) }
}

fn replay(params: &EnvParams, r: &Value) -> Row {
    let init: Vec<f64> = serde_json::from_value(r["init"].clone()).unwrap();
    let actions: Vec<[f64; 2]> = serde_json::from_value(r["actions"].clone()).unwrap();
    let steps = r["result"]["steps"].as_array().or(r["steps"].as_array()).unwrap();
    let max_steps = actions.len();
    let mut env = PushTEnv::new(params.clone()).unwrap();
    let order = if r["order"] == "exact" { ResetOrder::Exact } else { ResetOrder::Legacy };
    env.reset_to_state(init.try_into().unwrap(), order).unwrap();
    let (mut px, mut rad) = (Vec::new(), Vec::new());
    let mut agent_max: f64 = 0.0;
    for (a, g) in actions.iter().zip(steps) {
        let s = env.step(*a).unwrap().obs.state;
        let gs: Vec<f64> = serde_json::from_value(g["state"].clone()).unwrap();
        px.push((s[2] - gs[2]).hypot(s[3] - gs[3]));
        rad.push(angle_diff(s[4], gs[4]));
        agent_max = agent_max.max((s[0] - gs[0]).abs().max((s[1] - gs[1]).abs()));
    }
    let first = |v: &[f64]| v[..20.min(v.len())].iter().cloned().fold(0.0, f64::max);
    let maxv = |v: &[f64]| v.iter().cloned().fold(0.0, f64::max);
    Row {
        seed: r["seed"].as_u64().map(|s| s.to_string()).unwrap_or_else(|| r["name"].as_str().unwrap().to_string()),
        first20_px: first(&px),
        first20_rad: first(&rad),
        final_px: *px.last().unwrap(),
        max_px: maxv(&px),
        max_rad: maxv(&rad),
        median_px: median(&mut px.clone()),
        median_rad: median(&mut rad.clone()),
        agent_max,
    }
}

fn table(name: &str, params: &EnvParams, rollouts: &[Value]) {
    println!("\n{name}");
    println!("| seed | first 20: max px | first 20: max rad | all: median px | all: max px | all: median rad | all: max rad | final px | agent max |");
    println!("|---|---|---|---|---|---|---|---|---|");
    let mut meds = Vec::new();
    for r in rollouts {
        let row = replay(params, r);
        meds.push(row.median_px);
        println!(
            "| {} | {:.1e} | {:.1e} | {:.1e} | {:.1e} | {:.1e} | {:.1e} | {:.1e} | {:.1e} |",
            row.seed, row.first20_px, row.first20_rad, row.median_px, row.max_px, row.median_rad,
            row.max_rad, row.final_px, row.agent_max
        );
    }
    println!("mean of medians: {:.3} px", meds.iter().sum::<f64>() / meds.len() as f64);
}

fn main() {
    let path = std::env::args().nth(1).unwrap_or_else(|| {
        concat!(env!("CARGO_MANIFEST_DIR"), "/../../../shared/reference/data/golden_rollouts.json").into()
    });
    let text = std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{path}: {e}"));
    let golden: Value = serde_json::from_str(&text).unwrap();
    let mut rollouts = golden["rollouts"].as_array().unwrap().clone();
    if std::env::args().nth(1).is_none() {
        let extra = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/data/reference_rollouts.json");
        let v: Value = serde_json::from_str(&std::fs::read_to_string(extra).unwrap()).unwrap();
        rollouts.extend(v["rollouts"].as_array().unwrap().iter().cloned());
    }
    let rollouts = &rollouts[..];
    let base = EnvParams::default();
    table("engine = chipmunk (default)", &base, rollouts);
    let rapier = EnvParams { engine: Engine::Rapier, ..base.clone() };
    table("engine = rapier, lagged timing, length_unit = 2 (rapier defaults)", &rapier, rollouts);
    if std::env::var_os("FIDELITY_SWEEP").is_some() {
        for timing in if std::env::var_os("LAGGED_ONLY").is_some() { vec![ContactTiming::Lagged] } else { vec![ContactTiming::Lagged, ContactTiming::Immediate] } {
            for lu in std::env::var("LU").map(|s| s.split(",").map(|x| x.parse::<f32>().unwrap()).collect::<Vec<_>>()).unwrap_or(vec![1.0, 10.0, 30.0, 100.0]) {
                for it in [4] {
                    let p = EnvParams { timing, length_unit: lu, solver_iterations: it, ..rapier.clone() };
                    table(&format!("{timing:?} length_unit={lu} iterations={it}"), &p, rollouts);
                }
            }
        }
    }
}
