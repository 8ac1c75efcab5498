//! Resets: diffusion_policy's legacy sampler and set order, `reset_to_state` orders, bad input.
//!
//! Reference: `tests/data/dp_eval_inits.json` (56 evaluation starts: train seeds 0..5,
//! test seeds 100000..100049; `sampled` = numpy `RandomState(seed)` draw, `obs` = first observation
//! after the legacy set order and one settle substep, computed with diffusion_policy's code).

mod common;

use common::*;
use pusht_sim::{Engine, EnvParams, PushTEnv, ResetOrder, legacy_reset_state, placed_pose};

fn inits() -> Vec<serde_json::Value> {
    let d = load(&reference_path("dp_eval_inits.json"));
    let mut v = d["train"].as_array().unwrap().clone();
    v.extend(d["test"].as_array().unwrap().iter().cloned());
    v
}

#[test]
fn legacy_sampler_reproduces_all_56_eval_starts() {
    let inits = inits();
    assert_eq!(inits.len(), 56);
    for engine in [Engine::Chipmunk, Engine::Rapier] {
        let mut env = PushTEnv::new(EnvParams {
            engine,
            ..EnvParams::default()
        })
        .unwrap();
        for e in &inits {
            let seed = e["seed"].as_u64().unwrap() as u32;
            assert_eq!(
                legacy_reset_state(seed),
                f64s::<5>(&e["sampled"]),
                "seed {seed}: draw"
            );
            let obs = env.reset(seed);
            let want = f64s::<5>(&e["obs"]);
            for i in 0..5 {
                assert!(
                    (obs.state[i] - want[i]).abs() < 1e-9,
                    "{engine:?} seed {seed}: obs[{i}] {} vs {}",
                    obs.state[i],
                    want[i]
                );
            }
            assert_eq!(obs.angle_raw, f64s::<5>(&e["sampled"])[4]);
            assert_eq!(env.steps(), 0);
        }
    }
}

#[test]
fn set_orders_place_the_block_as_the_reference() {
    // gym-pusht's docstring: reset_to_state [0, 10, 20, 30, 1.0] -> obs [0, 10, 57.866, 50.686, 1.0].
    let mut env = PushTEnv::new(EnvParams::default()).unwrap();
    let obs = env
        .reset_to_state([0.0, 10.0, 20.0, 30.0, 1.0], ResetOrder::Legacy)
        .unwrap();
    assert!(
        (obs.state[2] - 57.866).abs() < 1e-3 && (obs.state[3] - 50.686).abs() < 1e-3,
        "{:?}",
        obs.state
    );
    // Exact order: the body origin is where the state says (agent far from the block).
    let obs = env
        .reset_to_state([400.0, 450.0, 200.0, 150.0, -2.0], ResetOrder::Exact)
        .unwrap();
    assert!((obs.state[2] - 200.0).abs() < 1e-12 && (obs.state[3] - 150.0).abs() < 1e-12);
    assert!((obs.state[4] - (-2.0f64).rem_euclid(std::f64::consts::TAU)).abs() < 1e-15);
    assert_eq!(obs.angle_raw, -2.0);
    // Legacy order rotates about the centre of gravity (0, 45): origin = s + c - R(θ)c.
    let p = placed_pose(&[0.0, 0.0, 200.0, 150.0, 0.5], ResetOrder::Legacy);
    assert!((p.x - (200.0 + 45.0 * 0.5f64.sin())).abs() < 1e-12);
    assert!((p.y - (150.0 + 45.0 - 45.0 * 0.5f64.cos())).abs() < 1e-12);
}

#[test]
fn overlapping_agent_pushes_the_block_out_in_the_settle_step() {
    let mut env = PushTEnv::new(EnvParams::default()).unwrap();
    let obs = env
        .reset_to_state([256.0, 310.0, 256.0, 300.0, 0.0], ResetOrder::Exact)
        .unwrap();
    // The block has not moved yet (Chipmunk applies the solved velocity in the next substep)...
    assert_eq!(&obs.state[2..4], &[256.0, 300.0]);
    // ...and is pushed at the first step, even with the agent held still: the agent's centre is
    // 10 px below the bar's top edge, so the block moves down until the agent leaves through it.
    let r = env.step([256.0, 310.0]).unwrap();
    assert!(
        r.obs.state[3] > 301.0 && r.n_contacts > 0,
        "{:?}",
        r.obs.state
    );
    for _ in 0..100 {
        env.step([256.0, 310.0]).unwrap();
    }
    let s = env.state();
    assert!(
        s[3] > 310.0 + 15.0 - 0.5,
        "the agent (r = 15) should end above the bar: {s:?}"
    );
}

#[test]
fn non_finite_input_is_an_error_naming_the_value() {
    let mut env = PushTEnv::new(EnvParams::default()).unwrap();
    let e = env
        .reset_to_state([1.0, 2.0, f64::NAN, 4.0, 0.0], ResetOrder::Legacy)
        .unwrap_err();
    assert!(e.to_string().contains("state[2]"), "{e}");
    env.reset(0);
    let before = env.state();
    let e = env.step([f64::INFINITY, 3.0]).unwrap_err();
    assert!(e.to_string().contains("action[0]"), "{e}");
    assert_eq!(
        env.state(),
        before,
        "a rejected action must not change the state"
    );
    assert!(env.set_agent([1.0, f64::NAN], [0.0, 0.0]).is_err());
}
