//! Property tests of the geometry: coverage bounds and invariances, rigid keypoints.

use proptest::prelude::*;
use pusht_sim::{DP_KEYPOINTS_LOCAL, LOCAL_VERTICES};
use pusht_sim::{GOAL_POSE, Pose, coverage, keypoints, vertices};
use std::f64::consts::TAU;

fn pose() -> impl Strategy<Value = Pose> {
    (-100.0f64..612.0, -100.0f64..612.0, -30.0f64..30.0).prop_map(|(x, y, a)| Pose::new(x, y, a))
}

fn near_goal() -> impl Strategy<Value = Pose> {
    (-40.0f64..40.0, -40.0f64..40.0, -1.0f64..1.0).prop_map(|(dx, dy, da)| {
        Pose::new(GOAL_POSE.x + dx, GOAL_POSE.y + dy, GOAL_POSE.angle + da)
    })
}

fn dist(a: [f64; 2], b: [f64; 2]) -> f64 {
    (a[0] - b[0]).hypot(a[1] - b[1])
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(2000))]

    #[test]
    fn coverage_is_a_fraction(p in prop_oneof![pose(), near_goal()]) {
        let c = coverage(&p);
        prop_assert!((0.0..=1.0).contains(&c), "{c}");
    }

    #[test]
    fn coverage_ignores_full_turns(p in near_goal(), k in -3i32..4) {
        let turned = Pose::new(p.x, p.y, p.angle + f64::from(k) * TAU);
        prop_assert!((coverage(&p) - coverage(&turned)).abs() < 1e-9);
    }

    #[test]
    fn coverage_is_at_most_the_overlap_of_bounding_discs(p in pose()) {
        // Every T point is within 126 px (|(60, 120)| + slack) of its origin: far poses cover nothing.
        if dist([p.x, p.y], [GOAL_POSE.x, GOAL_POSE.y]) > 2.0 * 135.0 {
            prop_assert_eq!(coverage(&p), 0.0);
        }
    }

    #[test]
    fn keypoints_and_vertices_move_rigidly(p in pose(), dx in -50.0f64..50.0, dy in -50.0f64..50.0) {
        let k = keypoints(&p);
        for i in 0..9 {
            for j in 0..9 {
                let want = dist(DP_KEYPOINTS_LOCAL[i], DP_KEYPOINTS_LOCAL[j]);
                prop_assert!((dist(k[i], k[j]) - want).abs() < 1e-9);
            }
        }
        let v = vertices(&p);
        for i in 0..8 {
            prop_assert!((dist(v[i], v[(i + 1) % 8]) - dist(LOCAL_VERTICES[i], LOCAL_VERTICES[(i + 1) % 8])).abs() < 1e-9);
        }
        let moved = keypoints(&Pose::new(p.x + dx, p.y + dy, p.angle));
        for i in 0..9 {
            prop_assert!((moved[i][0] - k[i][0] - dx).abs() < 1e-9 && (moved[i][1] - k[i][1] - dy).abs() < 1e-9);
        }
    }
}

#[test]
fn goal_pose_is_fully_covered() {
    for k in -2..=2 {
        let c = coverage(&Pose::new(
            GOAL_POSE.x,
            GOAL_POSE.y,
            GOAL_POSE.angle + f64::from(k) * TAU,
        ));
        assert!((c - 1.0).abs() < 1e-12, "{c}");
    }
    // Shifting away from the goal loses coverage monotonically.
    let shifted = |d: f64| {
        coverage(&Pose::new(
            GOAL_POSE.x + d,
            GOAL_POSE.y - d,
            GOAL_POSE.angle,
        ))
    };
    let c: Vec<f64> = [0.0, 0.5, 1.0, 2.0, 4.0, 8.0].map(shifted).to_vec();
    assert!(c.windows(2).all(|w| w[1] < w[0]), "{c:?}");
}
