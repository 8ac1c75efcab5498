//! `cargo xtask eval` / `policy serve` on bad checkpoints: one line naming the flag and the file, the
//! underlying cause once, no panic, and no "config" label on what is a file problem.

mod common;

use common::{assert_clean_failure, text, xtask};

fn scratch(name: &str) -> std::path::PathBuf {
    let dir = std::env::temp_dir().join(format!("eval_cli_{}_{name}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

#[test]
fn corrupt_checkpoint_names_flag_and_file_once() {
    let dir = scratch("corrupt");
    let ckpt = dir.join("strong.safetensors");
    std::fs::write(&ckpt, b"not a checkpoint at all").unwrap();
    let path = ckpt.to_str().unwrap();
    for args in [
        vec!["eval", "--checkpoint", path, "--episodes", "1"],
        vec![
            "policy",
            "serve",
            "--checkpoint",
            path,
            "--selector",
            "random",
        ],
    ] {
        let out = xtask(&args);
        assert_clean_failure(&out, "--checkpoint");
        let err = text(&out.stderr);
        assert_eq!(err.lines().count(), 1, "one line: {err}");
        assert_eq!(err.matches(path).count(), 1, "the file named once: {err}");
        assert!(err.contains("not a valid safetensors file"), "{err}");
        assert!(!err.contains("invalid evaluation config"), "{err}");
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn unknown_selector_is_named_before_loading() {
    let dir = scratch("weak");
    let ckpt = dir.join("strong.safetensors");
    std::fs::write(&ckpt, b"x").unwrap();
    let out = xtask(&[
        "eval",
        "--checkpoint",
        ckpt.to_str().unwrap(),
        "--selector",
        "nonsense",
    ]);
    assert_clean_failure(&out, "--selector \"nonsense\"");
    std::fs::remove_dir_all(&dir).unwrap();
}
