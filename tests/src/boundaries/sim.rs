//! The JSON requests of `sim rollout` and `bid score`, through the libraries' parse + check.

use pusht_sim::request::RolloutRequest;
use pusht_sim::{Engine, EnvParams, PushTEnv};

/// Parses `data` as a `sim rollout` request and replays it (the rapier engine for odd lengths).
pub fn sim_rollout(data: &[u8]) {
    let Ok(req) = serde_json::from_slice::<RolloutRequest>(data) else {
        return;
    };
    let Ok(valid) = req.check() else {
        return;
    };
    let engine = if data.len() % 2 == 1 {
        Engine::Rapier
    } else {
        Engine::Chipmunk
    };
    let params = EnvParams {
        engine,
        max_episode_steps: u32::MAX,
        ..EnvParams::default()
    };
    let mut env = PushTEnv::new(params).expect("default parameters");
    if let Ok(r) = valid.replay(&mut env) {
        assert_eq!(r.steps.len(), valid.actions.len());
        for s in &r.steps {
            assert!(
                s.state.iter().all(|v| v.is_finite()) && s.coverage.is_finite(),
                "non-finite state {:?} from finite input",
                s.state
            );
        }
    }
}

/// Parses `data` as a `bid score` request and scores it.
pub fn bid_score(data: &[u8]) {
    let Ok(req) = serde_json::from_slice::<bid::ScoreRequest>(data) else {
        return;
    };
    if let Ok(resp) = bid::score(&req) {
        assert!(resp.chosen < req.candidates.len(), "chosen in range");
        assert!(resp.sigma.is_finite(), "finite sigma");
        serde_json::to_string(&resp).expect("a response serialises");
    }
}
