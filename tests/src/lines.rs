//! Line-level hygiene: files past the size where one concept per file stops holding, and citations of
//! issue numbers (a reader of the repository cannot open an issue; code says what it does and why, or
//! cites `docs/reference`).

use std::path::{Path, PathBuf};

/// Most lines a Rust source file may have.
pub const MAX_LINES: usize = 600;

/// Every `.rs` file under `root` (skipping `target/` and hidden folders) longer than [`MAX_LINES`],
/// with its line count.
pub fn long_files(root: &Path) -> std::io::Result<Vec<(PathBuf, usize)>> {
    let mut out = Vec::new();
    for rel in crate::walk_files(root)? {
        if rel.extension().is_some_and(|e| e == "rs") {
            let n = std::fs::read_to_string(root.join(&rel))?.lines().count();
            if n > MAX_LINES {
                out.push((rel, n));
            }
        }
    }
    Ok(out)
}

/// Lines of `.rs`, `.md` and `.toml` files under `root` that cite an issue by number (the word, a
/// space, an optional `#`, digits), as (file, 1-based line, text). Another project's issue named with
/// its repository (`<repo> issue #N`) is a public reference, not a citation of ours.
pub fn issue_citations(root: &Path) -> std::io::Result<Vec<(PathBuf, usize, String)>> {
    let mut out = Vec::new();
    for rel in crate::walk_files(root)? {
        let ext = rel.extension().and_then(|e| e.to_str()).unwrap_or("");
        if !matches!(ext, "rs" | "md" | "toml") {
            continue;
        }
        let text = std::fs::read_to_string(root.join(&rel))?;
        for (k, line) in text.lines().enumerate() {
            if cites_issue(line) {
                out.push((rel.clone(), k + 1, line.trim().to_string()));
            }
        }
    }
    Ok(out)
}

/// Whether `line` holds `issue N` / `Issue N` with a number right after (`#` allowed) that is not
/// another repository's (`<repo> issue #N`, `(<repo>#N)`).
fn cites_issue(line: &str) -> bool {
    let lower = line.to_ascii_lowercase();
    let mut from = 0;
    while let Some(i) = lower[from..].find("issue ") {
        let at = from + i;
        let after = lower[at + 6..].trim_start_matches('#');
        let numbered = after.chars().next().is_some_and(|c| c.is_ascii_digit());
        let before = lower[..at].trim_end();
        let external = lower[at + 6..].starts_with('#')
            && before
                .rsplit(|c: char| c.is_whitespace() || c == '(')
                .next()
                .is_some_and(|w| w.contains('-') || w.contains('/') || w.ends_with("repository's"));
        if numbered && !external {
            return true;
        }
        from = at + 6;
    }
    false
}

#[cfg(test)]
mod tests {
    use super::cites_issue;

    #[test]
    fn issue_citations_are_ours_only() {
        // Built at run time, so this file does not cite what it tests.
        let word = ["iss", "ue"].concat();
        let ours = [
            format!("as {word} 12 asked"),
            format!("(I{} #7)", &word[1..]),
            format!("{word} 3's bar"),
        ];
        for l in &ours {
            assert!(cites_issue(l), "{l}");
        }
        let (gym, official) = (
            format!("gym-pusht {word} #16: which order"),
            format!("the official repository's {word} #4"),
        );
        let not_ours = [
            gym.as_str(),
            official.as_str(),
            "an issue with the prior",
            "issues were filed",
        ];
        for l in not_ours {
            assert!(!cites_issue(l), "{l}");
        }
    }
}
