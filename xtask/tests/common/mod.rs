//! Helpers shared by the xtask CLI tests: run the built binary, check a clean failure.

use std::process::{Command, Output};

/// Runs the built `xtask` binary with `args` (progress bars hidden: `CI` is set).
pub fn xtask(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_xtask"))
        .args(args)
        .env("CI", "1")
        .output()
        .expect("running xtask")
}

/// Lossy UTF-8 of captured output.
pub fn text(b: &[u8]) -> String {
    String::from_utf8_lossy(b).into_owned()
}

/// Asserts exit code 1, an `error: ` message mentioning `needle`, no panic, no stdout.
pub fn assert_clean_failure(out: &Output, needle: &str) {
    let err = text(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "stderr: {err}");
    assert!(err.starts_with("error: "), "{err}");
    assert!(
        err.contains(needle),
        "stderr does not mention {needle:?}: {err}"
    );
    assert!(!err.contains("panicked"), "{err}");
    assert!(
        out.stdout.is_empty(),
        "partial stdout: {}",
        text(&out.stdout)
    );
}
