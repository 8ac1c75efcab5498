//! Repository hygiene checks shared by the tidy test and `cargo xtask tidy`.
//!
//! Cross-crate integration tests live in `tests/tests/`; this library holds only what they, the CLI
//! and the fuzz targets (`fuzz/`, through [`boundaries`]) share.

use std::path::{Path, PathBuf};

pub mod boundaries;
pub mod imports;
pub mod lines;

/// Every file below `root`, skipping `target/` and hidden folders, as sorted paths relative to `root`.
pub fn walk_files(root: &Path) -> std::io::Result<Vec<PathBuf>> {
    let mut files = Vec::new();
    let mut stack = vec![root.to_path_buf()];
    while let Some(dir) = stack.pop() {
        for entry in std::fs::read_dir(&dir)? {
            let entry = entry?;
            let name = entry.file_name();
            let name = name.to_string_lossy();
            if entry.file_type()?.is_dir() {
                if name != "target" && !name.starts_with('.') {
                    stack.push(entry.path());
                }
            } else {
                let path = entry.path();
                files.push(path.strip_prefix(root).unwrap_or(&path).to_path_buf());
            }
        }
    }
    files.sort();
    Ok(files)
}

/// Returns every `.rs` file under `root` (skipping `target/` and hidden folders) whose first line is not a
/// `//!` module doc comment, as paths relative to `root`.
pub fn files_without_module_doc(root: &Path) -> std::io::Result<Vec<PathBuf>> {
    let mut bad = Vec::new();
    for rel in walk_files(root)? {
        if rel.extension().is_some_and(|e| e == "rs")
            && !std::fs::read_to_string(root.join(&rel))?.starts_with("//!")
        {
            bad.push(rel);
        }
    }
    Ok(bad)
}

/// The workspace root (the parent of this crate's folder).
pub fn workspace_root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .expect("tests/ has a parent")
        .to_path_buf()
}

/// One reference to a path outside the repository: file (relative to the root), 1-based line, the text found.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct OutsidePath {
    /// The file, relative to the root.
    pub file: PathBuf,
    /// 1-based line number.
    pub line: usize,
    /// The offending fragment.
    pub found: String,
}

/// Path fragments that only make sense on one machine: a sibling folder of the checkout, or an absolute
/// path into a work, home or root folder. Built at run time so this file does not match itself.
fn outside_patterns() -> Vec<String> {
    let mut v = vec![["..", "/shared"].concat(), ["/", "venv-"].concat()];
    for top in ["work", "home", "root", "Users"] {
        v.push(format!("/{top}/"));
    }
    v
}

/// Whether the fragment at byte `at` of `line` starts a path (not the tail of a longer word like `a/work/`).
fn starts_a_path(line: &str, at: usize, pat: &str) -> bool {
    if pat.starts_with("..") || pat.contains("venv-") {
        return true;
    }
    match line[..at].chars().next_back() {
        None => true,
        Some(c) => !(c.is_alphanumeric() || matches!(c, '.' | '_' | '-' | '/' | '~' | '$' | '}')),
    }
}

/// The files to check: `git ls-files` under `root` when it is a git checkout, else every file below it
/// (skipping `target/` and hidden folders).
fn candidate_files(root: &Path) -> std::io::Result<Vec<PathBuf>> {
    let git = std::process::Command::new("git")
        .arg("-C")
        .arg(root)
        .args([
            "ls-files",
            "-z",
            "--cached",
            "--others",
            "--exclude-standard",
        ])
        .output();
    if let Ok(out) = git
        && out.status.success()
    {
        return Ok(out
            .stdout
            .split(|&b| b == 0)
            .filter(|s| !s.is_empty())
            .map(|s| PathBuf::from(String::from_utf8_lossy(s).into_owned()))
            .collect());
    }
    walk_files(root)
}

/// Every reference in a tracked (or, outside git, any) text file to a path outside the repository:
/// the `shared` folder beside the checkout, one machine's virtual-environment folder, or an absolute path
/// into a work, home or root folder (the patterns are in `outside_patterns`). A fresh clone has none of
/// these, so nothing in the repository may depend on them.
pub fn outside_path_references(root: &Path) -> std::io::Result<Vec<OutsidePath>> {
    let patterns = outside_patterns();
    let mut found = Vec::new();
    for rel in candidate_files(root)? {
        let Ok(text) = std::fs::read_to_string(root.join(&rel)) else {
            continue; // binary or vanished: nothing to read as a path
        };
        for (i, line) in text.lines().enumerate() {
            for pat in &patterns {
                for (at, _) in line.match_indices(pat.as_str()) {
                    if starts_a_path(line, at, pat) {
                        found.push(OutsidePath {
                            file: rel.clone(),
                            line: i + 1,
                            found: line[at..].chars().take(60).collect(),
                        });
                    }
                }
            }
        }
    }
    Ok(found)
}

/// Every hygiene problem of the workspace at `root`, one line each (what `cargo xtask tidy` prints):
/// missing module docs, paths outside the repository, import circles, `eval` parts that use a later
/// part, files past [`lines::MAX_LINES`], issue citations.
pub fn problems(root: &Path) -> std::io::Result<Vec<String>> {
    let mut out = Vec::new();
    for p in files_without_module_doc(root)? {
        out.push(format!("missing `//!` first line: {}", p.display()));
    }
    for f in outside_path_references(root)? {
        out.push(format!(
            "path outside the repository: {}:{}: {}",
            f.file.display(),
            f.line,
            f.found
        ));
    }
    for c in CRATES {
        let g = imports::module_graph(&root.join(c).join("src"))?;
        for circle in g.circles() {
            let names: Vec<String> = circle.iter().map(|m| m.join("::")).collect();
            out.push(format!("import circle in {c}: {}", names.join(" <-> ")));
        }
        if c == "crates/eval" {
            for (a, b) in g.layer_violations(&EVAL_PARTS) {
                out.push(format!(
                    "eval part order (rollouts, protocol, report, reproduce): {} uses {}",
                    a.join("::"),
                    b.join("::")
                ));
            }
        }
    }
    for (f, n) in lines::long_files(root)? {
        out.push(format!(
            "{} has {n} lines (more than {})",
            f.display(),
            lines::MAX_LINES
        ));
    }
    for (f, l, t) in lines::issue_citations(root)? {
        out.push(format!("issue cited at {}:{l}: {t}", f.display()));
    }
    Ok(out)
}

/// The crates (and the CLI) whose module graphs the import checks read.
pub const CRATES: [&str; 7] = [
    "crates/tvd",
    "crates/bid",
    "crates/pusht-sim",
    "crates/vqbet",
    "crates/eval",
    "crates/py",
    "xtask",
];

/// `eval`'s parts in data order: each may use only those before it.
pub const EVAL_PARTS: [&str; 4] = ["rollouts", "protocol", "report", "reproduce"];
