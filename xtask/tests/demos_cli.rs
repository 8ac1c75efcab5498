//! `cargo xtask demos` and `cargo xtask dataset replay` end to end on a few short episodes: the
//! dataset is written and readable, replays with zero error, is not overwritten without `--force`,
//! and bad arguments fail cleanly (message naming the problem, exit code 1, no panic, no output).

use std::path::{Path, PathBuf};
use std::process::Output;

mod common;
use common::{assert_clean_failure, text, xtask};

/// A fresh temporary directory for one test.
fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("xtask-demos-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn demos(out: &Path, extra: &[&str]) -> Output {
    let out = out.to_str().unwrap();
    let mut args = vec![
        "demos",
        "--episodes",
        "2",
        "--seed-start",
        "5",
        "--threads",
        "2",
        "--out",
        out,
    ];
    args.extend_from_slice(extra);
    xtask(&args)
}

#[test]
fn demos_write_a_dataset_that_replays_exactly() {
    let dir = tmp("ok");
    let path = dir.join("sub/demos.zarr");
    let out = demos(&path, &[]);
    let s = text(&out.stdout);
    assert!(out.status.success(), "{}", text(&out.stderr));
    for needle in [
        "success    2/2",
        "length",
        "step",
        "turning",
        "time",
        "wrote      2 episodes",
    ] {
        assert!(s.contains(needle), "missing {needle:?} in:\n{s}");
    }
    let ds = pusht_sim::dataset::PushTDataset::read(&path).unwrap();
    assert_eq!(ds.num_episodes(), 2);
    assert!(ds.keypoint.is_some() && ds.n_contacts.is_some());

    let rep = xtask(&[
        "dataset",
        "replay",
        path.to_str().unwrap(),
        "--max-error",
        "0",
    ]);
    let r = text(&rep.stdout);
    assert!(rep.status.success(), "{}", text(&rep.stderr));
    assert!(r.contains("2 exact, 2 reached the goal"), "{r}");
    assert!(r.contains("max position error 0.000e0 px"), "{r}");

    // `sim render` shows a recorded episode.
    let gif = dir.join("episode1.gif");
    let r = xtask(&[
        "sim",
        "render",
        "--dataset",
        path.to_str().unwrap(),
        "--episode",
        "1",
        "--out",
        gif.to_str().unwrap(),
    ]);
    assert!(r.status.success(), "{}", text(&r.stderr));
    assert!(std::fs::read(&gif).unwrap().starts_with(b"GIF89a"));
    let frames = format!("({} frames", ds.episode(1).unwrap().len());
    assert!(text(&r.stderr).contains(&frames), "{}", text(&r.stderr));
    let bad = dir.join("bad.gif");
    assert_clean_failure(
        &xtask(&[
            "sim",
            "render",
            "--dataset",
            path.to_str().unwrap(),
            "--episode",
            "2",
            "--out",
            bad.to_str().unwrap(),
        ]),
        "out of range",
    );
    assert!(!bad.exists());

    let json = xtask(&["dataset", "replay", "--json", path.to_str().unwrap()]);
    let v: serde_json::Value = serde_json::from_slice(&json.stdout).unwrap();
    assert_eq!(v["exact"], 2);
    assert_eq!(v["episodes"].as_array().unwrap().len(), 2);
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn an_existing_dataset_needs_force() {
    let dir = tmp("force");
    let path = dir.join("demos.zarr");
    assert!(demos(&path, &[]).status.success());
    let before = pusht_sim::dataset::PushTDataset::read(&path).unwrap();
    assert_clean_failure(&demos(&path, &["--plan-seed", "3"]), "--force");
    assert_eq!(
        pusht_sim::dataset::PushTDataset::read(&path).unwrap(),
        before
    );
    // With --force and another planning seed: replaced (same starts, other plans).
    let out = demos(&path, &["--plan-seed", "3", "--force", "--json"]);
    assert!(out.status.success(), "{}", text(&out.stderr));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["written_episodes"], 2);
    let after = pusht_sim::dataset::PushTDataset::read(&path).unwrap();
    assert_eq!(after.state[0], before.state[0]);
    assert_ne!(after.action, before.action);
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn bad_arguments_fail_cleanly() {
    let dir = tmp("bad");
    let path = dir.join("demos.zarr");
    let p = path.to_str().unwrap();
    assert_clean_failure(
        &xtask(&["demos", "--episodes", "0", "--out", p]),
        "--episodes",
    );
    assert_clean_failure(
        &xtask(&["demos", "--episodes", "1", "--max-step", "0", "--out", p]),
        "max_step",
    );
    assert_clean_failure(
        &xtask(&[
            "demos",
            "--episodes",
            "1",
            "--params",
            "{\"top_k\": 0}",
            "--out",
            p,
        ]),
        "top_k",
    );
    assert_clean_failure(
        &xtask(&[
            "demos",
            "--episodes",
            "1",
            "--params",
            "{\"no_such\": 1}",
            "--out",
            p,
        ]),
        "--params",
    );
    assert!(!path.exists(), "no output on error");
    assert_clean_failure(&xtask(&["dataset", "replay", p]), "demos.zarr");
    std::fs::remove_dir_all(&dir).unwrap();
}
