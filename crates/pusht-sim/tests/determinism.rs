//! Determinism contract: same start and actions give bit-identical trajectories; snapshots,
//! clones and other threads continue bit-identically; the exact shortcut changes nothing.

mod common;

use pusht_sim::workload::{Kind, Workload};
use pusht_sim::{ContactTiming, Engine, EnvParams, LegacyRng, PushTEnv, StepResult};

fn engines() -> Vec<EnvParams> {
    vec![
        EnvParams::default(),
        EnvParams {
            engine: Engine::Rapier,
            ..EnvParams::default()
        },
        EnvParams {
            engine: Engine::Rapier,
            timing: ContactTiming::Immediate,
            ..EnvParams::default()
        },
    ]
}

/// Pushing actions around the block (target = block origin + N(0, 30²)), from numpy's sampler.
fn run(env: &mut PushTEnv, rng: &mut LegacyRng, n: usize) -> Vec<StepResult> {
    (0..n)
        .map(|_| {
            let s = env.state();
            env.step([s[2] + 30.0 * rng.randn(), s[3] + 30.0 * rng.randn()])
                .unwrap()
        })
        .collect()
}

fn bits(r: &[StepResult]) -> Vec<[u64; 6]> {
    r.iter()
        .map(|s| {
            let o = s.obs.state;
            [o[0], o[1], o[2], o[3], s.obs.angle_raw, s.coverage].map(f64::to_bits)
        })
        .collect()
}

#[test]
fn same_seed_and_actions_are_bit_identical() {
    for p in engines() {
        let mut a = PushTEnv::new(p.clone()).unwrap();
        let mut b = PushTEnv::new(p.clone()).unwrap();
        a.reset(7);
        b.reset(7);
        let ra = run(&mut a, &mut LegacyRng::new(1), 150);
        let rb = run(&mut b, &mut LegacyRng::new(1), 150);
        assert_eq!(bits(&ra), bits(&rb), "{:?}", p.engine);
        assert!(
            ra.iter().any(|r| r.n_contacts > 0),
            "the workload must push the block"
        );
    }
}

#[test]
fn snapshot_restore_and_clone_continue_bit_identically() {
    for p in engines() {
        let mut env = PushTEnv::new(p.clone()).unwrap();
        env.reset(3);
        run(&mut env, &mut LegacyRng::new(2), 40);
        let snap = env.snapshot();
        let mut twin = env.clone();
        let rng = LegacyRng::new(9);
        let first = run(&mut env, &mut rng.clone(), 80);
        // Diverge, then come back.
        run(&mut env, &mut LegacyRng::new(5), 30);
        env.restore(&snap);
        let again = run(&mut env, &mut rng.clone(), 80);
        let cloned = run(&mut twin, &mut rng.clone(), 80);
        assert_eq!(bits(&first), bits(&again), "{:?}: restore", p.engine);
        assert_eq!(bits(&first), bits(&cloned), "{:?}: clone", p.engine);
    }
}

#[test]
fn another_thread_gives_the_same_trajectory() {
    let mut env = PushTEnv::new(EnvParams::default()).unwrap();
    env.reset(11);
    let here = run(&mut env.clone(), &mut LegacyRng::new(4), 60);
    let there = std::thread::spawn(move || run(&mut env, &mut LegacyRng::new(4), 60))
        .join()
        .unwrap();
    assert_eq!(bits(&here), bits(&there));
}

#[test]
fn exact_shortcut_is_bit_identical_to_always_solving() {
    for p in engines() {
        for kind in [Kind::Near, Kind::Push] {
            let mut fast = Workload::new(
                kind,
                EnvParams {
                    shortcut: true,
                    ..p.clone()
                },
            )
            .unwrap();
            let mut slow = Workload::new(
                kind,
                EnvParams {
                    shortcut: false,
                    ..p.clone()
                },
            )
            .unwrap();
            for i in 0..1500 {
                fast.step();
                slow.step();
                assert_eq!(fast.last(), slow.last(), "{:?} {kind:?} step {i}", p.engine);
            }
        }
    }
}
