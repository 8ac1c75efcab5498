//! Expert determinism: a demonstration depends only on (parameters, seed): the same seed gives
//! identical actions, any thread count gives identical batches, and the planning seed matters.

use pusht_sim::expert::{Demo, Expert, ExpertParams, generate};

fn batch(threads: usize, params: ExpertParams) -> Vec<Demo> {
    generate(&params.check().unwrap(), 0..4, threads, &|_| {}).unwrap()
}

#[test]
fn same_seed_same_demonstration() {
    let expert = Expert::new(ExpertParams::default()).unwrap();
    let a = expert.demo(7).unwrap();
    let b = expert.demo(7).unwrap();
    assert!(!a.is_empty());
    assert_eq!(a, b);
}

#[test]
fn thread_count_does_not_change_the_output() {
    let one = batch(1, ExpertParams::default());
    let two = batch(2, ExpertParams::default());
    assert_eq!(one.len(), 4);
    assert_eq!(one, two);
    // In seed order, and each equal to the episode run on its own.
    let expert = Expert::new(ExpertParams::default()).unwrap();
    for (k, d) in one.iter().enumerate() {
        assert_eq!(d.seed, k as u64);
        assert_eq!(*d, expert.demo(k as u32).unwrap());
    }
}

#[test]
fn the_planning_seed_changes_the_demonstrations() {
    let base = batch(2, ExpertParams::default());
    let other = batch(
        2,
        ExpertParams {
            seed: 1,
            ..ExpertParams::default()
        },
    );
    // Same starts (the reset seed decides them), different plans (jitter and tie-breaking).
    for (a, b) in base.iter().zip(&other) {
        assert_eq!(a.state[0], b.state[0]);
    }
    assert!(base.iter().zip(&other).any(|(a, b)| a.action != b.action));
}

#[test]
fn execution_noise_is_deterministic_and_records_clean_targets() {
    let noisy = ExpertParams {
        exec_noise: 4.0,
        ..ExpertParams::default()
    };
    let a = batch(1, noisy.clone());
    let b = batch(2, noisy.clone());
    assert_eq!(a, b, "noise comes from per-episode streams");
    let clean = batch(2, ExpertParams::default());
    assert!(a.iter().zip(&clean).any(|(n, c)| n.state != c.state));
    // Recorded actions are the expert's own targets: they keep the mouse-like step bound even
    // though the executed (noisy) targets would break it now and then.
    let max_step = noisy.max_step as f32 + 1e-3;
    for d in &a {
        assert!(d.success, "seed {} fails with 4 px noise", d.seed);
        for w in d.action.windows(2) {
            let step = ((w[1][0] - w[0][0]).powi(2) + (w[1][1] - w[0][1]).powi(2)).sqrt();
            assert!(step <= max_step, "seed {}: recorded step {step} px", d.seed);
        }
    }
    // The replay of clean targets no longer reproduces a noisy episode.
    let mut env = pusht_sim::PushTEnv::new(noisy.env.clone()).unwrap();
    let r = pusht_sim::expert::replay_episode(&mut env, 0, &a[0].state, &a[0].action).unwrap();
    assert!(!r.exact && r.max_position_error > 0.0);
}

#[test]
fn regime_knobs_are_deterministic_and_each_changes_the_demonstrations() {
    use pusht_sim::expert::NoiseSchedule;
    let base = ExpertParams {
        exec_noise: 8.0,
        ..ExpertParams::default()
    };
    let plain = batch(2, base.clone());
    let variants = [
        ExpertParams {
            exec_noise_schedule: NoiseSchedule::Segments { on: 10, off: 10 },
            ..base.clone()
        },
        ExpertParams {
            exec_noise_schedule: NoiseSchedule::Episodes { fraction: 0.5 },
            ..base.clone()
        },
        ExpertParams {
            exec_noise_schedule: NoiseSchedule::Uniform,
            ..base.clone()
        },
        ExpertParams {
            choice_temperature: 0.5,
            ..base.clone()
        },
        ExpertParams {
            style_spread: 0.4,
            ..base.clone()
        },
        ExpertParams {
            pause_prob: 0.3,
            ..base.clone()
        },
    ];
    for v in variants {
        let one = batch(1, v.clone());
        assert_eq!(one, batch(2, v.clone()), "{v:?}");
        assert!(one != plain, "{v:?} changed nothing");
        // Same starts: the knobs act on the plan, not on the reset.
        assert!(
            one.iter()
                .zip(&plain)
                .all(|(a, b)| a.state[0] == b.state[0])
        );
    }
}

#[test]
fn episode_schedule_fraction_zero_is_the_clean_expert() {
    use pusht_sim::expert::NoiseSchedule;
    let off = ExpertParams {
        exec_noise: 8.0,
        exec_noise_schedule: NoiseSchedule::Episodes { fraction: 0.0 },
        ..ExpertParams::default()
    };
    let clean = batch(2, ExpertParams::default());
    let none = batch(2, off);
    assert!(
        none.iter()
            .zip(&clean)
            .all(|(a, b)| a.state == b.state && a.action == b.action)
    );
}
