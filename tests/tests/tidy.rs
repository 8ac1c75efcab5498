//! Tidy: every Rust source file opens with a `//!` line saying what it is, and no file refers to a path
//! outside the repository (a fresh clone has nothing beside it).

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

#[test]
fn no_file_refers_to_a_path_outside_the_repository() {
    let root = integration_tests::workspace_root();
    let found = integration_tests::outside_path_references(&root).expect("listing the repository");
    assert!(
        found.is_empty(),
        "files refer to paths a fresh clone does not have:\n{}",
        found
            .iter()
            .map(|f| format!("  {}:{}: {}", f.file.display(), f.line, f.found))
            .collect::<Vec<_>>()
            .join("\n")
    );
}

#[test]
fn tidy_detects_outside_paths() {
    let dir = std::env::temp_dir().join(format!("tidy-outside-{}", std::process::id()));
    std::fs::create_dir_all(dir.join("docs")).unwrap();
    let sibling = ["..", "/shared/notes.md"].concat();
    let home = ["/", "home/alice/data.json"].concat();
    std::fs::write(
        dir.join("docs/bad.md"),
        format!("see {sibling}\nload(\"{home}\")\n"),
    )
    .unwrap();
    // Relative paths and paths that merely contain the words are fine.
    std::fs::write(
        dir.join("docs/good.md"),
        "see docs/reference/paper.md\ncrates/eval/work/x and the tree's root/leaf\n",
    )
    .unwrap();
    let found = integration_tests::outside_path_references(&dir).unwrap();
    std::fs::remove_dir_all(&dir).unwrap();
    let lines: Vec<_> = found
        .iter()
        .map(|f| (f.file.to_string_lossy().into_owned(), f.line))
        .collect();
    assert_eq!(
        lines,
        vec![
            ("docs/bad.md".to_string(), 1),
            ("docs/bad.md".to_string(), 2)
        ]
    );
}
