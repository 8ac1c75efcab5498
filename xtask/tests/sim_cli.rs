//! CLI tests of `cargo xtask sim`: JSON round trips against gym-pusht reference data, rendering,
//! and clear errors (non-zero exit, message naming the field, no output file) on bad input.

use std::io::Write;
use std::process::{Command, Output, Stdio};

fn xtask(args: &[&str], stdin: &str) -> Output {
    let mut child = Command::new(env!("CARGO_BIN_EXE_xtask"))
        .args(args)
        .env("CI", "1")
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("run xtask");
    child
        .stdin
        .take()
        .unwrap()
        .write_all(stdin.as_bytes())
        .unwrap();
    child.wait_with_output().unwrap()
}

fn ok_json(args: &[&str], stdin: &str) -> serde_json::Value {
    let out = xtask(args, stdin);
    assert!(
        out.status.success(),
        "{args:?} failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).expect("stdout is JSON")
}

fn fails_with(args: &[&str], stdin: &str, needle: &str) {
    let out = xtask(args, stdin);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success(), "{args:?} should fail");
    assert!(
        err.contains(needle),
        "{args:?}: stderr {err:?} should mention {needle:?}"
    );
    assert!(!err.contains("panicked"), "{err}");
}

fn reference(name: &str) -> serde_json::Value {
    let path = format!(
        "{}/../crates/pusht-sim/tests/data/{name}",
        env!("CARGO_MANIFEST_DIR")
    );
    serde_json::from_str(&std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{path}: {e}")))
        .unwrap()
}

fn scratch(name: &str) -> std::path::PathBuf {
    let dir = std::env::temp_dir().join(format!("sim_cli_{}_{name}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

#[test]
fn rollout_reproduces_gym_pusht() {
    let golden = reference("golden_rollouts.json");
    let r = &golden["rollouts"][0];
    let actions: Vec<serde_json::Value> = r["actions"].as_array().unwrap()[..40].to_vec();
    let input = serde_json::json!({"init": r["init"], "actions": actions, "order": "legacy"});
    let out = ok_json(&["sim", "rollout"], &input.to_string());
    let steps = out["steps"].as_array().unwrap();
    assert_eq!(steps.len(), 40);
    assert_eq!(out["init_state"], r["result"]["init_state"]);
    for (k, (got, want)) in steps
        .iter()
        .zip(r["result"]["steps"].as_array().unwrap())
        .enumerate()
    {
        for i in 0..5 {
            let (g, w) = (
                got["state"][i].as_f64().unwrap(),
                want["state"][i].as_f64().unwrap(),
            );
            assert!((g - w).abs() < 1e-4, "step {k} state[{i}]: {g} vs {w}");
        }
        assert!(
            (got["coverage"].as_f64().unwrap() - want["coverage"].as_f64().unwrap()).abs() < 1e-6
        );
        assert_eq!(got["success"], want["success"]);
        assert_eq!(got["terminated"], want["terminated"]);
    }
    // The rapier engine answers the same request.
    let out = ok_json(
        &["sim", "rollout", "--engine", "rapier"],
        &input.to_string(),
    );
    assert_eq!(out["steps"].as_array().unwrap().len(), 40);
}

#[test]
fn rollout_exact_order_places_the_origin() {
    let out = ok_json(
        &["sim", "rollout"],
        r#"{"init": [400, 450, 200, 150, -2.0], "actions": [], "order": "exact"}"#,
    );
    assert_eq!(out["init_state"][2], 200.0);
    assert_eq!(out["init_state"][3], 150.0);
    assert_eq!(out["steps"].as_array().unwrap().len(), 0);
}

#[test]
fn coverage_and_reset_answer_in_json() {
    let out = ok_json(
        &["sim", "coverage"],
        r#"{"poses": [[256, 256, 0.7853981633974483], [60, 60, 0]]}"#,
    );
    let c: Vec<f64> = serde_json::from_value(out["coverage"].clone()).unwrap();
    assert!((c[0] - 1.0).abs() < 1e-12 && c[1] == 0.0, "{c:?}");

    let inits = reference("dp_eval_inits.json");
    let out = ok_json(&["sim", "reset"], r#"{"seeds": [0, 100000]}"#);
    for (k, want) in [&inits["train"][0], &inits["test"][0]]
        .into_iter()
        .enumerate()
    {
        for i in 0..5 {
            let (g, w) = (
                out["states"][k][i].as_f64().unwrap(),
                want["obs"][i].as_f64().unwrap(),
            );
            assert!((g - w).abs() < 1e-9, "seed {}: {g} vs {w}", want["seed"]);
        }
    }
}

#[test]
fn render_writes_gif_and_png() {
    let dir = scratch("render");
    let actions = dir.join("actions.json");
    std::fs::write(&actions, "[[220, 110], [225, 130], [230, 150]]").unwrap();
    let gif = dir.join("episode.gif");
    let out = xtask(
        &[
            "sim",
            "render",
            "--seed",
            "0",
            "--actions",
            actions.to_str().unwrap(),
            "--out",
            gif.to_str().unwrap(),
            "--size",
            "64",
        ],
        "",
    );
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert_eq!(&std::fs::read(&gif).unwrap()[..6], b"GIF89a");
    let png = dir.join("last.png");
    let out = xtask(
        &[
            "sim",
            "render",
            "--seed",
            "3",
            "--out",
            png.to_str().unwrap(),
        ],
        "",
    );
    assert!(out.status.success());
    assert_eq!(&std::fs::read(&png).unwrap()[..4], b"\x89PNG");
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn bad_input_is_a_clear_error() {
    fails_with(&["sim", "rollout"], "{not json", "parsing rollout JSON");
    fails_with(
        &["sim", "rollout"],
        r#"{"init": [1, 2, 3, 4], "actions": []}"#,
        "init must have 5 numbers, got 4",
    );
    fails_with(
        &["sim", "rollout"],
        r#"{"init": [1, 2, 3, 4, 5], "actions": [[1, 2], [3]]}"#,
        "actions[1] must have 2 numbers",
    );
    fails_with(
        &["sim", "rollout"],
        r#"{"init": [1, 2, 3, 4, 5], "actions": [[1, 1e999]]}"#,
        "rollout",
    );
    fails_with(
        &["sim", "rollout"],
        r#"{"init": [1, 2, 3, 4, 5], "actions": [], "order": "sideways"}"#,
        "order must be",
    );
    fails_with(
        &["sim", "rollout"],
        r#"{"init": [1, 2, 3, 4, 5], "actions": [], "extra": 1}"#,
        "extra",
    );
    fails_with(
        &["sim", "coverage"],
        r#"{"poses": [[1, 2]]}"#,
        "poses[0] must have 3 numbers",
    );
    fails_with(&["sim", "reset"], r#"{"seeds": [-1]}"#, "reset");

    let dir = scratch("errors");
    let bad_ext = dir.join("episode.mp4");
    fails_with(
        &[
            "sim",
            "render",
            "--seed",
            "0",
            "--out",
            bad_ext.to_str().unwrap(),
        ],
        "",
        "--out must end in .gif or .png",
    );
    let gif_no_seed = dir.join("no_seed.gif");
    fails_with(
        &["sim", "render", "--out", gif_no_seed.to_str().unwrap()],
        "",
        "--seed or --dataset is required",
    );
    assert!(!gif_no_seed.exists());
    let actions = dir.join("actions.json");
    std::fs::write(&actions, "[[1, 2, 3]]").unwrap();
    let gif = dir.join("never.gif");
    fails_with(
        &[
            "sim",
            "render",
            "--seed",
            "0",
            "--actions",
            actions.to_str().unwrap(),
            "--out",
            gif.to_str().unwrap(),
        ],
        "",
        "actions[0] must have 2 numbers",
    );
    assert!(!gif.exists(), "no output file on error");
    std::fs::remove_dir_all(&dir).ok();
}
