//! A scratch folder per process and thread for the harnesses that must go through files.

use std::path::PathBuf;

/// An empty folder `tvbid-fuzz-<what>-<pid>-<thread>` in the temporary directory (emptied on each call).
pub fn scratch(what: &str) -> PathBuf {
    let thread = format!("{:?}", std::thread::current().id());
    let digits: String = thread.chars().filter(char::is_ascii_digit).collect();
    let dir =
        std::env::temp_dir().join(format!("tvbid-fuzz-{what}-{}-{digits}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("scratch folder");
    dir
}
