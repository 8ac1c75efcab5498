//! Tests of the policy server: sessions, batches, refusals, limits.

use super::*;
use crate::rollouts::policy::{ScriptedPixelPolicy, ScriptedPolicy};
use crate::rollouts::spec::SelectorSpec;

/// Closed-loop settings for `selector` with `n` samples at `temperature`, sessions seeded by `seed`.
fn params(selector: SelectorSpec, n: usize, temperature: f32, seed: u64) -> ServeParams {
    ServeParams {
        config: RunConfig {
            ah: 1,
            noise: 0.0,
            selector,
            temperature: None,
        },
        selector: bid::Params::default(),
        n_samples: n,
        temperature,
        seed,
        limits: ServeLimits::default(),
    }
}

const TV_BID: SelectorSpec = SelectorSpec::TvBid { s: 1.0, bins: 12 };

fn server() -> Server<ScriptedPolicy> {
    let params = params(TV_BID, 6, 1.0, 0);
    Server::new(params, ScriptedPolicy::default(), ScriptedPolicy::default()).unwrap()
}

fn obs_line(session: &str, reset: bool) -> String {
    let o: Vec<f32> = (0..20).map(|i| 200.0 + i as f32).collect();
    serde_json::json!({"session": session, "obs": vec![o; 5], "reset": reset}).to_string()
}

#[test]
fn sessions_keep_their_own_state_and_are_deterministic() {
    let mut a = server();
    let first = serde_json::to_string(&a.handle_line(&obs_line("x", true))).unwrap();
    let second = serde_json::to_string(&a.handle_line(&obs_line("x", false))).unwrap();
    assert!(first.contains("\"tvd\":null"), "{first}");
    assert!(
        !second.contains("\"tvd\":null"),
        "second decision has a TVD: {second}"
    );
    // Another session starts fresh; a second server replays the same answers.
    let other = serde_json::to_string(&a.handle_line(&obs_line("y", false))).unwrap();
    assert!(other.contains("\"tvd\":null"));
    let mut b = server();
    assert_eq!(
        serde_json::to_string(&b.handle_line(&obs_line("x", true))).unwrap(),
        first
    );
}

#[test]
fn bad_requests_get_an_error_line() {
    let mut a = server();
    for bad in [
        "not json",
        "{\"obs\": [[1.0]]}",
        "{\"obs\": [], \"mode\": \"x\"}",
        "{\"obz\": []}",
    ] {
        let r = serde_json::to_string(&a.handle_line(bad)).unwrap();
        assert!(r.starts_with("{\"error\""), "{bad} -> {r}");
    }
}

fn vqbet_server() -> Server<crate::rollouts::policy::VqBetPolicy> {
    let cfg = vqbet::Params::tiny().check().unwrap();
    let policy = |seed| {
        crate::rollouts::policy::VqBetPolicy::new(vqbet::bench::random_policy(&cfg, seed)).unwrap()
    };
    let params = params(TV_BID, 8, 0.7, 3);
    Server::new(params, policy(1), policy(2)).unwrap()
}

/// A request of session `name` at step `t` (observations differ per session and step).
fn request(name: &str, t: usize, mode: &str) -> serde_json::Value {
    let k = name.len() as f32;
    let obs: Vec<Vec<f32>> = (0..5)
        .map(|o| {
            (0..20)
                .map(|i| 100.0 + 13.0 * k + 7.0 * (t + o) as f32 + 11.0 * i as f32)
                .collect()
        })
        .collect();
    serde_json::json!({"session": name, "obs": obs, "reset": t == 0, "mode": mode})
}

fn answer<P: ChunkPolicy>(s: &mut Server<P>, v: &serde_json::Value) -> String {
    serde_json::to_string(&s.handle_line(&v.to_string())).unwrap()
}

#[test]
fn a_batch_answers_each_session_as_if_it_came_alone() {
    let names = ["a", "bb", "ccc"];
    let modes = ["select", "samples", "select"];
    let mut batched = vqbet_server();
    let mut alone = vqbet_server();
    for t in 0..4 {
        let reqs: Vec<_> = names
            .iter()
            .zip(modes)
            .map(|(n, m)| request(n, t, m))
            .collect();
        let got: serde_json::Value =
            serde_json::from_str(&answer(&mut batched, &serde_json::json!({"batch": reqs})))
                .unwrap();
        let got = got["batch"].as_array().expect("a batch response").clone();
        assert_eq!(got.len(), names.len());
        // Answer the same requests one by one, in reverse order: sessions are independent.
        for (i, r) in reqs.iter().enumerate().rev() {
            let want = answer(&mut alone, r);
            assert!(!want.contains("error"), "{want}");
            assert_eq!(got[i].to_string(), want, "step {t}, session {}", names[i]);
        }
    }
}

#[test]
fn a_bad_batch_is_refused_whole_and_changes_nothing() {
    let mut s = vqbet_server();
    let mut fresh = vqbet_server();
    let good = request("a", 0, "select");
    let mut bad = request("b", 0, "select");
    bad["obs"] = serde_json::json!([[1.0]]);
    for (line, says) in [
        (serde_json::json!({"batch": [good, bad]}), "batch[1]"),
        (serde_json::json!({"batch": [good, good]}), "appears twice"),
        (serde_json::json!({"batch": []}), "empty"),
        (serde_json::json!({"batch": 3}), "array"),
        (serde_json::json!({"batch": [good], "session": "a"}), "only"),
        (serde_json::json!({"batch": [{"obz": 1}]}), "batch[0]"),
    ] {
        let r = answer(&mut s, &line);
        assert!(
            r.starts_with("{\"error\"") && r.contains(says),
            "{line} -> {r}"
        );
    }
    // Session "a" was never touched: its first answer equals a fresh server's.
    assert_eq!(answer(&mut s, &good), answer(&mut fresh, &good));
}

#[test]
fn smoothing_selectors_are_refused_with_the_reason() {
    for spec in [SelectorSpec::Ema, SelectorSpec::TemporalEnsemble] {
        let params = params(spec, 4, 1.0, 0);
        let err = Server::new(params, ScriptedPolicy::default(), ScriptedPolicy::default())
            .err()
            .expect("refused");
        assert!(err.to_string().contains("smooths"), "{err}");
    }
}

fn limited(limits: ServeLimits) -> Server<ScriptedPolicy> {
    let mut p = params(TV_BID, 6, 1.0, 0);
    p.limits = limits;
    Server::new(p, ScriptedPolicy::default(), ScriptedPolicy::default()).unwrap()
}

/// The answer lines `serve_lines` writes for `input`, and the notes.
fn serve_bytes(server: &mut Server<ScriptedPolicy>, input: &[u8]) -> (Vec<String>, Vec<String>) {
    let mut out = Vec::new();
    let mut notes = Vec::new();
    serve_lines(server, input, &mut out, &mut |n| notes.push(n.to_string())).unwrap();
    let text = String::from_utf8(out).unwrap();
    (text.lines().map(String::from).collect(), notes)
}

#[test]
fn the_line_loop_answers_every_request_line_once_whatever_its_bytes() {
    let limits = ServeLimits {
        max_line_bytes: 3000,
        ..ServeLimits::default()
    };
    let good = obs_line("x", true);
    let mut input = Vec::new();
    input.extend_from_slice(good.as_bytes());
    input.extend_from_slice(b"\r\n\n   \n");
    input.extend_from_slice(&[b'{', 0xff, b'}', b'\n']);
    input.extend_from_slice(&vec![b' '; 5000]);
    input.extend_from_slice(b"\n");
    input.extend_from_slice(good.as_bytes()); // the last line has no newline
    let (answers, _) = serve_bytes(&mut limited(limits), &input);
    assert_eq!(answers.len(), 4, "{answers:?}");
    assert!(answers[0].starts_with("{\"chunk\""), "{}", answers[0]);
    assert!(answers[1].contains("not UTF-8"), "{}", answers[1]);
    assert!(
        answers[2].contains("longer than 3000 bytes"),
        "{}",
        answers[2]
    );
    assert!(answers[3].starts_with("{\"chunk\""), "{}", answers[3]);
    // The over-long line did not disturb the session: the same two requests on a fresh server.
    let (fresh, _) = serve_bytes(&mut server(), format!("{good}\n{good}\n").as_bytes());
    assert_eq!(fresh, [answers[0].clone(), answers[3].clone()]);
}

#[test]
fn batches_and_session_names_beyond_their_limits_are_refused() {
    let limits = ServeLimits {
        max_batch: 2,
        ..ServeLimits::default()
    };
    let mut s = limited(limits);
    let req = |n: &str| serde_json::from_str::<serde_json::Value>(&obs_line(n, false)).unwrap();
    let three = serde_json::json!({"batch": [req("a"), req("b"), req("c")]}).to_string();
    let r = serde_json::to_string(&s.handle_line(&three)).unwrap();
    assert!(r.contains("at most 2 requests"), "{r}");
    let long = "n".repeat(MAX_SESSION_NAME + 1);
    let r = serde_json::to_string(&s.handle_line(&obs_line(&long, false))).unwrap();
    assert!(r.contains("session names are at most"), "{r}");
    assert_eq!(s.live_sessions(), 0, "refused requests create no session");
    let two = serde_json::json!({"batch": [req("a"), req("b")]}).to_string();
    assert!(
        serde_json::to_string(&s.handle_line(&two))
            .unwrap()
            .starts_with("{\"batch\"")
    );
}

#[test]
fn the_least_recently_used_session_is_evicted_with_a_note_and_restarts_fresh() {
    let limits = ServeLimits {
        max_sessions: 2,
        max_batch: 2,
        ..ServeLimits::default()
    };
    let mut s = limited(limits);
    let input = [
        obs_line("a", false),
        obs_line("b", false),
        obs_line("a", false),
        obs_line("c", false), // evicts b, the least recently used
        obs_line("b", false), // evicts a; b starts afresh
    ]
    .join("\n");
    let (answers, notes) = serve_bytes(&mut s, input.as_bytes());
    assert_eq!(answers.len(), 5);
    assert_eq!(notes.len(), 2, "{notes:?}");
    assert!(
        notes[0].contains("\"b\"") && notes[1].contains("\"a\""),
        "{notes:?}"
    );
    assert_eq!(s.live_sessions(), 2);
    // b's second life answers as b's first did (same streams, no history).
    assert_eq!(answers[4], answers[1]);
    assert!(answers[4].contains("\"tvd\":null"));
}

#[test]
fn limits_are_checked_when_the_server_starts() {
    for (limits, n, says) in [
        (
            ServeLimits {
                max_samples: 4,
                ..ServeLimits::default()
            },
            6,
            "n_samples",
        ),
        (
            ServeLimits {
                max_batch: 10,
                max_sessions: 5,
                ..ServeLimits::default()
            },
            6,
            "max_batch",
        ),
        (
            ServeLimits {
                max_line_bytes: 0,
                ..ServeLimits::default()
            },
            6,
            "max_line_bytes",
        ),
    ] {
        let mut p = params(TV_BID, n, 1.0, 0);
        p.limits = limits;
        let err = Server::new(p, ScriptedPolicy::default(), ScriptedPolicy::default())
            .err()
            .expect("refused");
        assert!(err.to_string().contains(says), "{err}");
    }
}

fn states_request(session: &str, x: f64) -> serde_json::Value {
    let s: Vec<Vec<f64>> = (0..5)
        .map(|t| vec![x + t as f64, 200.0, 300.0, 310.0, 0.5])
        .collect();
    serde_json::json!({"session": session, "states": s})
}

#[test]
fn a_pixel_policy_is_served_from_simulator_states() {
    let make = || {
        Server::new(
            params(TV_BID, 6, 1.0, 3),
            ScriptedPixelPolicy::default(),
            ScriptedPixelPolicy::default(),
        )
        .unwrap()
    };
    let mut a = make();
    let one =
        serde_json::to_string(&a.handle_line(&states_request("p", 100.0).to_string())).unwrap();
    assert!(one.contains("\"chunk\""), "{one}");
    // The batch form answers each session as it would be answered alone.
    let mut b = make();
    let batch =
        serde_json::json!({"batch": [states_request("p", 100.0), states_request("q", 150.0)]});
    let Response::Batch { batch: got } = b.handle_line(&batch.to_string()) else {
        panic!("not a batch answer")
    };
    let alone = make().handle_line(&states_request("q", 150.0).to_string());
    assert_eq!(serde_json::to_string(&got[0]).unwrap(), one);
    assert_eq!(
        serde_json::to_string(&got[1]).unwrap(),
        serde_json::to_string(&alone).unwrap()
    );
    // Keypoints sent to a pixel policy, and states that are no window, are refused by name.
    let mut c = make();
    let err = |srv: &mut Server<ScriptedPixelPolicy>, line: String| {
        serde_json::to_string(&srv.handle_line(&line)).unwrap()
    };
    assert!(err(&mut c, obs_line("p", false)).contains("send \\\"states\\\""));
    for bad in [
        serde_json::json!({"states": vec![vec![1.0; 5]; 4]}),
        serde_json::json!({"states": vec![vec![1.0; 4]; 5]}),
        serde_json::json!({"states": vec![vec![1e9; 5]; 5]}),
        serde_json::json!({"session": "p"}),
    ] {
        let e = err(&mut c, bad.to_string());
        assert!(e.contains("states must be 5 simulator states"), "{e}");
    }
    // A keypoint policy refuses states.
    let e = serde_json::to_string(&server().handle_line(&states_request("p", 1.0).to_string()))
        .unwrap();
    assert!(e.contains("send \\\"obs\\\""), "{e}");
}
