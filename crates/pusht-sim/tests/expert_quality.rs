//! The expert's demonstrations: they succeed, end at the first success, keep the mouse-like
//! bounds (step, lead, window), turn smoothly, handle an agent spawned inside the block, and
//! invalid parameters are rejected by name.

use pusht_sim::expert::{Expert, ExpertParams, generate, smoothness};
use pusht_sim::{EnvParams, PushTEnv, ResetOrder, legacy_reset_state, placed_pose};

/// Distance from a world point to the T at `pose` (0 inside), from the two rectangles.
fn dist_to_t(p: [f64; 2], pose: &pusht_sim::Pose) -> f64 {
    let (s, c) = pose.angle.sin_cos();
    let (dx, dy) = (p[0] - pose.x, p[1] - pose.y);
    let l = [c * dx + s * dy, -s * dx + c * dy];
    [[-60.0, 60.0, 0.0, 30.0], [-15.0, 15.0, 30.0, 120.0]]
        .iter()
        .map(|r: &[f64; 4]| {
            let ex = (r[0] - l[0]).max(l[0] - r[1]).max(0.0);
            let ey = (r[2] - l[1]).max(l[1] - r[3]).max(0.0);
            ex.hypot(ey)
        })
        .fold(f64::INFINITY, f64::min)
}

#[test]
fn demonstrations_succeed_and_stop_at_the_first_success() {
    let params = ExpertParams::default().check().unwrap();
    let demos = generate(&params, 10..16, 2, &|_| {}).unwrap();
    for d in &demos {
        assert!(d.success, "seed {} failed", d.seed);
        assert!(d.len() < 300);
        assert_eq!(
            (d.state.len(), d.keypoint.len(), d.n_contacts.len()),
            (d.len(), d.len(), d.len())
        );
        assert_eq!(d.n_contacts[0], 0.0);
        // Re-simulate from the recorded first state: success exactly at the last action.
        let mut env = PushTEnv::new(EnvParams::default()).unwrap();
        env.reset_to_state(d.state[0].map(f64::from), ResetOrder::Exact)
            .unwrap();
        for (t, a) in d.action.iter().enumerate() {
            let r = env.step([f64::from(a[0]), f64::from(a[1])]).unwrap();
            assert_eq!(r.success, t + 1 == d.len(), "seed {} step {t}", d.seed);
            // `n_contacts` of the next row is ceil(contact points / 10) of this step.
            if let Some(nc) = d.n_contacts.get(t + 1) {
                assert_eq!(*nc, r.n_contacts.div_ceil(10) as f32);
            }
        }
    }
}

#[test]
fn actions_are_mouse_like() {
    let params = ExpertParams::default().check().unwrap();
    let demos = generate(&params, 20..28, 2, &|_| {}).unwrap();
    let mut total = pusht_sim::expert::Smoothness::default();
    for d in &demos {
        let s = smoothness(&d.state, &d.action);
        assert!(
            s.max_step <= params.max_step + 1e-3,
            "seed {}: step {}",
            d.seed,
            s.max_step
        );
        assert!(
            s.max_lead <= params.max_lead + 1e-3,
            "seed {}: lead {}",
            d.seed,
            s.max_lead
        );
        assert!(d.action.iter().flatten().all(|x| (0.0..=512.0).contains(x)));
        total.merge(&s);
    }
    // The quality bars (measured on seeds 0..999 in the crate docs), on 8 episodes.
    assert!(total.moving > 400, "{total:?}");
    assert!(total.sharp_fraction() <= 0.05, "{total:?}");
    assert!(total.reversal_fraction() <= 0.02, "{total:?}");
}

#[test]
fn step_and_lead_bounds_are_configurable() {
    let params = ExpertParams {
        max_step: 8.0,
        max_lead: 25.0,
        ..ExpertParams::default()
    }
    .check()
    .unwrap();
    let demos = generate(&params, 3..5, 2, &|_| {}).unwrap();
    for d in &demos {
        let s = smoothness(&d.state, &d.action);
        assert!(
            s.max_step <= 8.0 + 1e-3 && s.max_lead <= 25.0 + 1e-3,
            "seed {}: {s:?}",
            d.seed
        );
    }
}

/// Steps until the recorded agent disk is clear of the block, and how far the block moved by then.
fn escape_of(d: &pusht_sim::expert::Demo) -> (usize, f64) {
    let clear = |t: usize| {
        let s = d.state[t].map(f64::from);
        dist_to_t([s[0], s[1]], &pusht_sim::Pose::new(s[2], s[3], s[4])) >= 15.0
    };
    assert!(!clear(0));
    let out = (0..d.len())
        .find(|&t| clear(t))
        .expect("the agent gets out");
    let moved = (d.state[out][2] - d.state[0][2]).hypot(d.state[out][3] - d.state[0][3]);
    (out, f64::from(moved))
}

#[test]
fn an_agent_spawned_in_the_block_is_moved_out_first() {
    let expert = Expert::new(ExpertParams::default()).unwrap();
    // Disk 8 px into the bar's top face: it backs straight out, barely moving the block.
    let d = expert
        .demo_from_state([300.0, 293.0, 300.0, 300.0, 0.0], ResetOrder::Exact, 0)
        .unwrap();
    assert!(d.escaped && d.success);
    let (out, moved) = escape_of(&d);
    assert!(out <= 10 && moved < 10.0, "{out} {moved}");
    assert!(
        d.action[0][1] < 293.0,
        "first move is up, out of the bar: {:?}",
        d.action[0]
    );
    // Centre at the block's centre of gravity, deep in the stem: out sideways, the short way.
    let d = expert
        .demo_from_state([300.0, 345.0, 300.0, 300.0, 0.0], ResetOrder::Exact, 0)
        .unwrap();
    assert!(d.escaped && d.success);
    let (out, _) = escape_of(&d);
    assert!(out <= 20, "{out}");
    assert!(
        (d.action[0][0] - 300.0).abs() > (d.action[0][1] - 345.0).abs(),
        "{:?}",
        d.action[0]
    );
}

#[test]
fn overlapping_legacy_spawns_are_handled() {
    // Seeds whose legacy reset puts the agent disk on the block (found by geometry, not listed).
    let seeds: Vec<u32> = (0..300)
        .filter(|&s| {
            let st = legacy_reset_state(s);
            dist_to_t([st[0], st[1]], &placed_pose(&st, ResetOrder::Legacy)) < 15.0
        })
        .take(2)
        .collect();
    assert_eq!(seeds.len(), 2);
    let expert = Expert::new(ExpertParams::default()).unwrap();
    for s in seeds {
        let d = expert.demo(s).unwrap();
        assert!(d.escaped && d.success, "seed {s}");
    }
}

#[test]
fn invalid_parameters_name_the_field() {
    for (p, field) in [
        (
            ExpertParams {
                max_step: 0.0,
                ..Default::default()
            },
            "max_step",
        ),
        (
            ExpertParams {
                max_lead: 5.0,
                ..Default::default()
            },
            "max_lead",
        ),
        (
            ExpertParams {
                push_steps: vec![3],
                ..Default::default()
            },
            "push_steps",
        ),
        (
            ExpertParams {
                exec_noise: -1.0,
                ..Default::default()
            },
            "exec_noise",
        ),
        (
            ExpertParams {
                hull_margin: f64::INFINITY,
                ..Default::default()
            },
            "hull_margin",
        ),
        (
            ExpertParams {
                env: EnvParams {
                    max_episode_steps: 0,
                    ..Default::default()
                },
                ..Default::default()
            },
            "max_episode_steps",
        ),
    ] {
        let e = Expert::new(p).unwrap_err().to_string();
        assert!(e.contains(field), "{e}");
    }
}
