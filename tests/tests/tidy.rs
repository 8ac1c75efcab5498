//! Tidy: every Rust source file opens with a `//!` line saying what it is, no file refers to a path
//! outside the repository (a fresh clone has nothing beside it), no import circles, `eval`'s parts in
//! data order, no file past the line limit, no issue numbers cited.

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

#[test]
fn no_import_circle_between_sibling_modules() {
    let root = integration_tests::workspace_root();
    let mut found = Vec::new();
    for c in integration_tests::CRATES {
        let g = integration_tests::imports::module_graph(&root.join(c).join("src")).unwrap();
        for circle in g.circles() {
            let names: Vec<String> = circle.iter().map(|m| m.join("::")).collect();
            found.push(format!("{c}: {}", names.join(" ↔ ")));
        }
    }
    assert!(
        found.is_empty(),
        "modules that import each other:\n{}",
        found.join("\n")
    );
}

#[test]
fn eval_parts_use_only_the_parts_before_them() {
    let root = integration_tests::workspace_root();
    let g = integration_tests::imports::module_graph(&root.join("crates/eval/src")).unwrap();
    for part in ["rollouts", "protocol", "report", "reproduce"] {
        assert!(
            g.modules.contains(&vec![part.to_string()]),
            "eval has no {part}"
        );
    }
    let bad = g.layer_violations(&["rollouts", "protocol", "report", "reproduce"]);
    assert!(
        bad.is_empty(),
        "eval modules that use a later part (rollouts → protocol → report → reproduce):\n{}",
        bad.iter()
            .map(|(a, b)| format!("  {} uses {}", a.join("::"), b.join("::")))
            .collect::<Vec<_>>()
            .join("\n")
    );
}

#[test]
fn no_rust_file_is_longer_than_the_limit() {
    let root = integration_tests::workspace_root();
    let long = integration_tests::lines::long_files(&root).unwrap();
    assert!(
        long.is_empty(),
        "files over {} lines (split them by concept): {long:?}",
        integration_tests::lines::MAX_LINES
    );
}

#[test]
fn no_source_or_doc_cites_an_issue_number() {
    let root = integration_tests::workspace_root();
    let found = integration_tests::lines::issue_citations(&root).unwrap();
    assert!(
        found.is_empty(),
        "say what the code does and why, or cite docs/reference, instead of an issue:\n{}",
        found
            .iter()
            .map(|(f, l, t)| format!("  {}:{l}: {t}", f.display()))
            .collect::<Vec<_>>()
            .join("\n")
    );
}
