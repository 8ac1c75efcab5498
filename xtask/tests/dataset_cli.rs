//! `cargo xtask dataset inspect` end to end on the committed Python-made fixture: human and JSON output,
//! and clean failures (message naming the problem, exit code 1, no panic) on bad input.

use std::path::{Path, PathBuf};

const FIXTURE: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/../crates/pusht-sim/tests/fixtures/pusht_fixture.zarr"
);

mod common;
use common::{assert_clean_failure, text, xtask};

#[test]
fn inspect_prints_a_human_summary() {
    let out = xtask(&["dataset", "inspect", FIXTURE]);
    let s = text(&out.stdout);
    assert!(out.status.success(), "{}", text(&out.stderr));
    for needle in [
        "episodes  3",
        "steps     122",
        "min 37.0, median 40.0",
        "data/state           (122, 5)",
        "meta/episode_ends    (3,)",
        "blosc(cname=zstd, clevel=5, shuffle=bitshuffle, blocksize=0)",
        "state.block_angle",
        "action.target_y",
    ] {
        assert!(s.contains(needle), "missing {needle:?} in:\n{s}");
    }
}

#[test]
fn inspect_json_is_one_parseable_line() {
    let out = xtask(&["dataset", "inspect", "--json", FIXTURE]);
    assert!(out.status.success(), "{}", text(&out.stderr));
    let s = text(&out.stdout);
    assert_eq!(s.lines().count(), 1);
    let v: serde_json::Value = serde_json::from_str(&s).unwrap();
    // Counts the fixture script writes: episodes of 40, 37 and 45 steps.
    assert_eq!(v["stats"]["episodes"], 3);
    assert_eq!(v["stats"]["steps"], 122);
    assert_eq!(v["stats"]["episode_length"]["min"], 37.0);
    assert_eq!(v["stats"]["episode_length"]["max"], 45.0);
    assert_eq!(v["stats"]["state"].as_array().unwrap().len(), 5);
    assert_eq!(v["stats"]["action"][1]["name"], "target_y");
    let arrays = v["arrays"].as_array().unwrap();
    assert_eq!(arrays.len(), 5);
    assert_eq!(arrays[0]["name"], "data/action");
    assert_eq!(arrays[0]["chunks"], serde_json::json!([40, 2]));
}

#[test]
fn inspect_of_a_missing_path_fails_cleanly() {
    let out = xtask(&["dataset", "inspect", "/nonexistent/pusht.zarr"]);
    assert_clean_failure(&out, "/nonexistent/pusht.zarr");
}

struct Damaged(PathBuf);

impl Drop for Damaged {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

fn copy_dir(from: &Path, to: &Path) {
    std::fs::create_dir_all(to).unwrap();
    for e in std::fs::read_dir(from).unwrap() {
        let e = e.unwrap();
        if e.file_type().unwrap().is_dir() {
            copy_dir(&e.path(), &to.join(e.file_name()));
        } else {
            std::fs::copy(e.path(), to.join(e.file_name())).unwrap();
        }
    }
}

#[test]
fn inspect_of_a_truncated_chunk_names_the_file() {
    let root = std::env::temp_dir().join(format!("xtask-dataset-cli-{}", std::process::id()));
    let _guard = Damaged(root.clone());
    let ds = root.join("pusht.zarr");
    copy_dir(Path::new(FIXTURE), &ds);
    let chunk = ds.join("data/state/1.0");
    let bytes = std::fs::read(&chunk).unwrap();
    std::fs::write(&chunk, &bytes[..bytes.len() - 10]).unwrap();
    let out = xtask(&["dataset", "inspect", ds.to_str().unwrap()]);
    assert_clean_failure(&out, "data/state/1.0");
}
