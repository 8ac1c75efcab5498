//! Fidelity against gym-pusht 0.1.8 where the agent squeezes the T into the walls and corners.
//!
//! Reference data: `tests/data/wall_squeezes.json` (18 rollouts of 60–150 steps made by
//! `scripts/pusht_wall_squeezes.py`, see `tests/data/README.md`): each wall pressed by the stem and
//! by the bar, a T corner driven into each world corner, noisy-policy-like pushing with the
//! official noise's 5-step offsets, and two closed-loop probes that drove the T up to 219 px past
//! a wall. Every step is held to the golden rollouts' tolerance (1e-3 px, 1e-5 rad), the agent to
//! the file's rounding.

mod common;

use common::*;
use pusht_sim::{EnvParams, PushTEnv, ResetOrder};

#[test]
fn wall_squeezes_match_gym_pusht() {
    let rollouts = wall_squeezes();
    assert_eq!(rollouts.len(), 18);
    let mut report = Vec::new();
    for r in &rollouts {
        let name = r["name"].as_str().unwrap();
        // The fixture must reach what it is for: the T's outline more than 2 px past a wall's
        // inner face, where its polygon crosses the wall's centre line.
        assert!(
            r["steps_past_2px"].as_u64().unwrap() >= 4,
            "{name}: no squeeze"
        );
        let mut env = PushTEnv::new(EnvParams::default()).unwrap();
        let init = env
            .reset_to_state(f64s::<5>(&r["init"]), ResetOrder::Legacy)
            .unwrap();
        let want = f64s::<5>(&r["init_state"]);
        let init_err = (0..5)
            .map(|i| (init.state[i] - want[i]).abs())
            .fold(0.0, f64::max);
        assert!(
            init_err < 1e-9,
            "{name}: first observation off by {init_err}"
        );
        let (mut px, mut rad, mut same) = (0.0f64, 0.0f64, 0);
        let steps = steps(r);
        for (k, (a, g)) in actions(r).iter().zip(steps).enumerate() {
            let st = env.step(*a).unwrap();
            let (s, gs) = (st.obs.state, f64s::<5>(&g["state"]));
            // The agent is pure kinematics, as in pymunk; the file rounds states to 1e-9.
            let agent = (s[0] - gs[0]).abs().max((s[1] - gs[1]).abs());
            assert!(agent <= 1e-9, "{name} step {k}: agent off by {agent}");
            px = px.max((s[2] - gs[2]).hypot(s[3] - gs[3]));
            rad = rad.max(angle_diff(s[4], gs[4]));
            assert!(
                px < 1e-3 && rad < 1e-5,
                "{name} step {k}: block {px} px {rad} rad from gym-pusht"
            );
            same += usize::from(u64::from(st.n_contacts) == g["n_contacts_raw"].as_u64().unwrap());
        }
        // A contact at distance ~0 is counted or not by rounding: most steps agree, not all.
        assert!(
            same * 10 >= steps.len() * 9,
            "{name}: n_contacts agree on {same}/{} steps",
            steps.len()
        );
        report.push(format!(
            "{name}: {px:.1e} px {rad:.1e} rad, contacts {same}/{}",
            steps.len()
        ));
    }
    println!("{}", report.join("\n"));
}
