//! Tidy: every Rust source file in the workspace opens with a `//!` line saying what it is.

#[test]
fn every_rs_file_opens_with_module_doc() {
    let root = integration_tests::workspace_root();
    let bad = integration_tests::files_without_module_doc(&root).expect("walking the workspace");
    assert!(
        bad.is_empty(),
        "these files do not start with a `//!` line: {bad:?}"
    );
}

#[test]
fn tidy_detects_a_missing_module_doc() {
    let dir = std::env::temp_dir().join(format!("tidy-probe-{}", std::process::id()));
    std::fs::create_dir_all(dir.join("src")).unwrap();
    std::fs::write(dir.join("src/good.rs"), "//! Good.\nfn f() {}\n").unwrap();
    std::fs::write(dir.join("src/bad.rs"), "fn f() {}\n").unwrap();
    let bad = integration_tests::files_without_module_doc(&dir).unwrap();
    std::fs::remove_dir_all(&dir).unwrap();
    assert_eq!(bad, vec![std::path::PathBuf::from("src/bad.rs")]);
}
