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
