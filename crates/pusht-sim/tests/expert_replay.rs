//! The expert's demonstrations written as a zarr dataset replay exactly: re-simulating each
//! episode's actions from its recorded first state reproduces every recorded state bit for bit.

#![cfg(feature = "zarr")]

use pusht_sim::EnvParams;
use pusht_sim::dataset::PushTDataset;
use pusht_sim::expert::{ExpertParams, generate, replay_dataset, to_dataset};
use pusht_sim::{Pose, keypoints};

#[test]
fn generated_demonstrations_replay_with_zero_error() {
    let params = ExpertParams::default().check().unwrap();
    let demos = generate(&params, 30..33, 2, &|_| {}).unwrap();
    let ds = to_dataset(&demos).unwrap();
    assert_eq!(ds.num_episodes(), 3);
    assert_eq!(ds.len(), demos.iter().map(|d| d.len()).sum::<usize>());
    // Keypoints are those of the recorded state.
    let s = ds.state[5].map(f64::from);
    let k = keypoints(&Pose::new(s[2], s[3], s[4]));
    let kp = ds.keypoint.as_ref().unwrap()[5];
    for (a, b) in k.iter().zip(kp) {
        assert!((a[0] - f64::from(b[0])).abs() < 1e-3 && (a[1] - f64::from(b[1])).abs() < 1e-3);
    }

    let dir = std::env::temp_dir().join(format!("pusht-expert-replay-{}", std::process::id()));
    let path = dir.join("demos.zarr");
    ds.write(&path).unwrap();
    let back = PushTDataset::read(&path).unwrap();
    std::fs::remove_dir_all(&dir).unwrap();
    assert_eq!(back, ds);

    for threads in [1, 2] {
        let rep = replay_dataset(&back, &EnvParams::default(), threads).unwrap();
        assert_eq!(rep.episodes.len(), 3);
        assert_eq!(rep.exact, 3, "{rep:?}");
        assert_eq!(rep.successes, 3);
        assert_eq!(rep.max_position_error, 0.0);
        assert_eq!(rep.max_angle_error, 0.0);
    }
}

#[test]
fn replay_reports_a_perturbed_episode() {
    let params = ExpertParams::default().check().unwrap();
    let demos = generate(&params, 40..41, 1, &|_| {}).unwrap();
    let mut ds = to_dataset(&demos).unwrap();
    // Nudge one action in the middle: the states after it no longer match.
    let t = ds.len() / 2;
    ds.action[t][0] += 5.0;
    let rep = replay_dataset(&ds, &EnvParams::default(), 1).unwrap();
    assert_eq!(rep.exact, 0);
    assert!(rep.max_position_error > 0.1, "{rep:?}");
}
