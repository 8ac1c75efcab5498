//! Fidelity against gym-pusht 0.1.8: the golden rollouts and the wall/corner/overlap fixture.
//!
//! Reference data: `tests/data/golden_rollouts.json` (6 rollouts × 300 scripted steps of
//! gym-pusht with pymunk 6.11.1, see `tests/data/README.md`) and `tests/data/reference_rollouts.json` (7 × 120 steps, made by
//! `scripts/pusht_reference_rollouts.py`). Block errors are the distance between body origins (px)
//! and the wrapped angle difference (rad).

mod common;

use common::*;
use pusht_sim::{ContactTiming, Engine, EnvParams, Pose, PushTEnv, ResetOrder, coverage, vertices};
use serde_json::Value;

struct Replay {
    /// Per step: block position error (px), angle error (rad), our and their contact counts.
    errors: Vec<(f64, f64)>,
    contacts: Vec<(u32, u64)>,
    agent_max: f64,
    init_err: f64,
}

fn replay(params: EnvParams, r: &Value) -> Replay {
    let mut env = PushTEnv::new(params).unwrap();
    let order = if r["order"] == "exact" {
        ResetOrder::Exact
    } else {
        ResetOrder::Legacy
    };
    let init = env.reset_to_state(f64s::<5>(&r["init"]), order).unwrap();
    let want_init = f64s::<5>(r["result"].get("init_state").unwrap_or(&r["init_state"]));
    let init_err = (0..5)
        .map(|i| (init.state[i] - want_init[i]).abs())
        .fold(0.0, f64::max);
    let mut out = Replay {
        errors: vec![],
        contacts: vec![],
        agent_max: 0.0,
        init_err,
    };
    for (a, g) in actions(r).iter().zip(steps(r)) {
        let st = env.step(*a).unwrap();
        let s = st.obs.state;
        let gs = f64s::<5>(&g["state"]);
        out.errors
            .push(((s[2] - gs[2]).hypot(s[3] - gs[3]), angle_diff(s[4], gs[4])));
        out.contacts
            .push((st.n_contacts, g["n_contacts_raw"].as_u64().unwrap()));
        out.agent_max = out
            .agent_max
            .max((s[0] - gs[0]).abs())
            .max((s[1] - gs[1]).abs());
    }
    out
}

fn max_err(e: &[(f64, f64)]) -> (f64, f64) {
    e.iter()
        .fold((0.0, 0.0), |m, &(p, a)| (m.0.max(p), m.1.max(a)))
}

#[test]
fn chipmunk_engine_matches_golden_rollouts() {
    for r in golden() {
        let rep = replay(EnvParams::default(), &r);
        // The agent is pure kinematics in f64 with pymunk's operation order: bit-identical.
        assert_eq!(rep.agent_max, 0.0, "seed {}: agent differs", r["seed"]);
        assert!(
            rep.init_err < 1e-9,
            "seed {}: first observation off by {}",
            r["seed"],
            rep.init_err
        );
        let (px20, rad20) = max_err(&rep.errors[..20]);
        assert!(
            px20 < 1e-4 && rad20 < 1e-6,
            "seed {}: first 20 steps {px20} px {rad20} rad",
            r["seed"]
        );
        let (px, rad) = max_err(&rep.errors);
        assert!(
            px < 1e-3 && rad < 1e-5,
            "seed {}: 300 steps {px} px {rad} rad",
            r["seed"]
        );
        // Contact points of the solved arbiters, as gym-pusht's post-solve callback counts them.
        let same = rep
            .contacts
            .iter()
            .filter(|(a, b)| u64::from(*a) == *b)
            .count();
        assert!(
            same >= 299,
            "seed {}: n_contacts agree on {same}/300 steps",
            r["seed"]
        );
    }
}

#[test]
fn rapier_engine_is_within_the_issue_tolerance() {
    // The acceptance bound for the rapier backend with its chosen (lagged) timing: first 20 steps
    // within 1 px / 0.02 rad. (Immediate timing reaches 1.01 px on seed 100001; see the crate docs.)
    for timing in [ContactTiming::Lagged] {
        for r in golden() {
            let params = EnvParams {
                engine: Engine::Rapier,
                timing,
                ..EnvParams::default()
            };
            let rep = replay(params, &r);
            assert_eq!(rep.agent_max, 0.0);
            let (px, rad) = max_err(&rep.errors[..20]);
            assert!(
                px < 1.0 && rad < 0.02,
                "{timing:?} seed {}: {px} px {rad} rad",
                r["seed"]
            );
        }
    }
}

#[test]
fn chipmunk_engine_matches_wall_corner_and_overlap_cases() {
    for r in reference_rollouts() {
        let name = r["name"].as_str().unwrap().to_string();
        let rep = replay(EnvParams::default(), &r);
        assert_eq!(rep.agent_max, 0.0, "{name}");
        assert!(
            rep.init_err < 1e-9,
            "{name}: first observation off by {}",
            rep.init_err
        );
        // All steps, closed-loop random pushing included (it parted by 0.9 px before the walls got
        // Chipmunk's capsule normals and collision bias, docs/reference/gym-pusht.md §3).
        let n = rep.errors.len();
        let (px, rad) = max_err(&rep.errors[..n]);
        assert!(
            px < 1e-3 && rad < 1e-5,
            "{name}: {n} steps {px} px {rad} rad"
        );
        // A block resting on a wall keeps a contact at distance ~0, where rounding decides
        // whether it is counted: counts agree on most, not all, steps there.
        let same = rep.contacts[..n]
            .iter()
            .filter(|(a, b)| u64::from(*a) == *b)
            .count();
        assert!(
            same * 10 >= n * 9,
            "{name}: n_contacts agree on {same}/{n} steps"
        );
    }
}

#[test]
fn coverage_matches_shapely_on_golden_states() {
    let mut worst: f64 = 0.0;
    for r in golden() {
        for g in steps(&r) {
            let s = f64s::<5>(&g["state"]);
            let c = coverage(&Pose::new(s[2], s[3], s[4]));
            worst = worst.max((c - g["coverage"].as_f64().unwrap()).abs());
            let reward = (c / 0.95).clamp(0.0, 1.0);
            assert!((reward - g["reward"].as_f64().unwrap()).abs() < 1e-12);
        }
    }
    assert!(worst < 1e-12, "coverage differs from shapely by {worst}");
}

#[test]
fn vertices_match_gym_pusht_keypoints() {
    // gym-pusht's 16-d `environment_state`: the 8 outline vertices in pymunk's stored order.
    for r in golden() {
        for g in steps(&r).iter().step_by(7) {
            let s = f64s::<5>(&g["state"]);
            let want = f64s::<16>(&g["keypoints"]);
            let got = vertices(&Pose::new(s[2], s[3], g["angle_raw"].as_f64().unwrap()));
            for i in 0..8 {
                assert!(
                    (got[i][0] - want[2 * i]).abs() < 1e-9
                        && (got[i][1] - want[2 * i + 1]).abs() < 1e-9
                );
            }
        }
    }
}

#[test]
fn step_flags_follow_coverage() {
    let r = &golden()[1];
    let mut env = PushTEnv::new(EnvParams {
        max_episode_steps: 250,
        ..EnvParams::default()
    })
    .unwrap();
    env.reset_to_state(f64s::<5>(&r["init"]), ResetOrder::Legacy)
        .unwrap();
    for (k, a) in actions(r).iter().enumerate() {
        let st = env.step(*a).unwrap();
        assert_eq!(st.coverage, coverage(&st.obs.block()));
        assert_eq!(st.reward, (st.coverage / 0.95).clamp(0.0, 1.0));
        assert_eq!(st.success, st.coverage > 0.95);
        assert_eq!(st.terminated, st.success);
        assert_eq!(st.truncated, k + 1 >= 250, "step {k}");
    }
}
