//! Helpers shared by the pipeline and regime tests: scratch folders and file comparisons.
#![allow(dead_code)]

use std::path::{Path, PathBuf};

/// A fresh scratch folder `eval-<what>-<pid>-<name>` under the system's temporary folder.
pub fn tmp(what: &str, name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("eval-{what}-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// Copies the folder `from` to `to`, recursively.
pub fn copy_dir(from: &Path, to: &Path) {
    std::fs::create_dir_all(to).unwrap();
    for e in std::fs::read_dir(from).unwrap() {
        let e = e.unwrap();
        let dst = to.join(e.file_name());
        if e.file_type().unwrap().is_dir() {
            copy_dir(&e.path(), &dst);
        } else {
            std::fs::copy(e.path(), &dst).unwrap();
        }
    }
}

/// The bytes of `p`; a panic names the file.
pub fn bytes(p: &Path) -> Vec<u8> {
    std::fs::read(p).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
}

/// The lines of `p`, sorted (stores written in completion order compare as sets).
pub fn sorted_lines(p: &Path) -> Vec<String> {
    let mut v: Vec<String> = String::from_utf8(bytes(p))
        .unwrap()
        .lines()
        .map(str::to_string)
        .collect();
    v.sort();
    v
}
