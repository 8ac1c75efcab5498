//! Atomic file replacement: the one writer every crate above uses for checkpoints, reports, tables
//! and job scripts, so an interrupted or concurrent run never leaves a partial file at the path.
//!
//! The bytes go to a sibling temporary file whose name holds the process id and a random suffix (two
//! writers of the same path never share one), are `fsync`ed, and the file is renamed over the path; the
//! folder is then `fsync`ed so the rename survives a crash.
//!
//! ```
//! let path = std::env::temp_dir().join(format!("files-doc-{}.txt", std::process::id()));
//! vqbet::files::write_atomic(&path, b"one").unwrap();
//! vqbet::files::write_atomic(&path, b"two").unwrap();
//! assert_eq!(std::fs::read(&path).unwrap(), b"two");
//! std::fs::remove_file(&path).unwrap();
//! ```

use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};

/// Writes `bytes` to `path` atomically (see the module docs), creating the parent folder. Callers add
/// the path to the error.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    let dir = path.parent().filter(|d| !d.as_os_str().is_empty());
    if let Some(dir) = dir {
        std::fs::create_dir_all(dir)?;
    }
    let tmp = temp_sibling(path);
    let written = std::fs::File::create(&tmp).and_then(|mut f| {
        f.write_all(bytes)?;
        f.sync_all()
    });
    if let Err(e) = written.and_then(|()| std::fs::rename(&tmp, path)) {
        let _ = std::fs::remove_file(&tmp);
        return Err(e);
    }
    if let Some(dir) = dir {
        // Persist the rename; a folder that cannot be opened for syncing (some filesystems) is fine.
        if let Ok(d) = std::fs::File::open(dir) {
            let _ = d.sync_all();
        }
    }
    Ok(())
}

/// `.<name>.<pid>-<random>.tmp` beside `path`.
fn temp_sibling(path: &Path) -> PathBuf {
    static COUNTER: AtomicU64 = AtomicU64::new(0);
    let nanos = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_nanos() as u64);
    let n = COUNTER.fetch_add(1, Ordering::Relaxed);
    let suffix = crate::rng::splitmix64(nanos ^ n.rotate_left(32) ^ u64::from(std::process::id()));
    let name = path
        .file_name()
        .map_or_else(|| "file".into(), |n| n.to_string_lossy().into_owned());
    path.with_file_name(format!(".{name}.{}-{suffix:016x}.tmp", std::process::id()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn concurrent_writers_never_leave_a_partial_or_stray_file() {
        let dir = std::env::temp_dir().join(format!("vqbet-files-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        let path = dir.join("out.bin");
        std::thread::scope(|s| {
            for k in 0..4u8 {
                let path = &path;
                s.spawn(move || {
                    for _ in 0..25 {
                        write_atomic(path, &vec![k; 4096]).unwrap();
                    }
                });
            }
        });
        let bytes = std::fs::read(&path).unwrap();
        assert_eq!(bytes.len(), 4096);
        assert!(
            bytes.iter().all(|&b| b == bytes[0]),
            "bytes of two writers mixed"
        );
        let names: Vec<_> = std::fs::read_dir(&dir)
            .unwrap()
            .map(|e| e.unwrap().file_name())
            .collect();
        assert_eq!(
            names,
            vec![std::ffi::OsString::from("out.bin")],
            "temporary files left"
        );
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn a_failed_rename_is_an_error_and_leaves_no_temporary_file() {
        let dir = std::env::temp_dir().join(format!("vqbet-files-ro-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        // A folder where the file should be: the rename fails.
        let path = dir.join("taken");
        std::fs::create_dir_all(path.join("inside")).unwrap();
        assert!(write_atomic(&path, b"x").is_err());
        let stray = std::fs::read_dir(&dir).unwrap().count();
        assert_eq!(stray, 1, "the temporary file was removed");
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
