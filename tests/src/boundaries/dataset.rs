//! Datasets: a zarr directory (metadata JSON and compressed chunk files) read as
//! `pusht_sim::dataset::PushTDataset::read` reads it, and listed as `dataset inspect` lists it.
//!
//! The fuzz input is a small archive of files, each `[name length: u8][name][size: u16 LE][bytes]`;
//! [`pack_dir`] makes one from a real dataset for the seed corpus.

use std::path::Path;

use pusht_sim::dataset::PushTDataset;

use super::scratch::scratch;

/// Unpacks `data` into a scratch zarr directory and reads it; a valid dataset must validate.
pub fn dataset(data: &[u8]) {
    let dir = scratch("dataset");
    let root = dir.join("d.zarr");
    std::fs::create_dir_all(&root).expect("scratch folder");
    let mut rest = data;
    while let Some((&n, tail)) = rest.split_first() {
        let n = usize::from(n);
        if tail.len() < n + 2 {
            break;
        }
        let (name, tail) = tail.split_at(n);
        let size = usize::from(u16::from_le_bytes([tail[0], tail[1]]));
        let bytes = &tail[2..2 + size.min(tail.len() - 2)];
        rest = &tail[2 + bytes.len()..];
        let Some(rel) = safe_name(name) else {
            continue;
        };
        let path = root.join(rel);
        if let Some(parent) = path.parent()
            && std::fs::create_dir_all(parent).is_err()
        {
            continue;
        }
        let _ = std::fs::write(&path, bytes);
    }
    if let Ok(ds) = PushTDataset::read(&root) {
        ds.validate().expect("a dataset that reads validates");
        // `dataset inspect` lists every array, the ones not read too.
        if let Ok(info) = pusht_sim::dataset::inspect(&root) {
            assert_eq!(info.stats.steps, ds.len());
        }
    }
}

/// `name` as a relative path inside the dataset: ASCII letters, digits, `._-/`, no `..`, no leading `/`.
fn safe_name(name: &[u8]) -> Option<&str> {
    let s = std::str::from_utf8(name).ok()?;
    let ok = !s.is_empty()
        && !s.starts_with('/')
        && s.split('/').all(|c| !c.is_empty() && c != "." && c != "..")
        && s.bytes()
            .all(|b| b.is_ascii_alphanumeric() || b"._-/".contains(&b));
    ok.then_some(s)
}

/// Packs every file under `root` (files of at most 65,535 bytes) in the archive format of [`dataset`].
pub fn pack_dir(root: &Path) -> std::io::Result<Vec<u8>> {
    let mut out = Vec::new();
    let mut files = Vec::new();
    let mut stack = vec![root.to_path_buf()];
    while let Some(dir) = stack.pop() {
        for entry in std::fs::read_dir(&dir)? {
            let path = entry?.path();
            if path.is_dir() {
                stack.push(path);
            } else {
                files.push(path);
            }
        }
    }
    files.sort();
    for path in files {
        let rel = path.strip_prefix(root).unwrap_or(&path);
        let name = rel.to_string_lossy().replace('\\', "/");
        let bytes = std::fs::read(&path)?;
        let (Ok(n), Ok(size)) = (u8::try_from(name.len()), u16::try_from(bytes.len())) else {
            continue;
        };
        out.push(n);
        out.extend_from_slice(name.as_bytes());
        out.extend_from_slice(&size.to_le_bytes());
        out.extend_from_slice(&bytes);
    }
    Ok(out)
}
