//! Append-only results store: one JSON line per finished unit of work, safe against `kill -9`.
//!
//! Each record is serialised to a single line, written with one `write` call to a file opened in append
//! mode, then `fsync`ed. A crash can therefore only leave a *torn last line* (no trailing newline, or not
//! valid JSON); [`Store::open`] drops it (truncating the file back to the last complete record) so a rerun
//! redoes exactly the unit that was in flight. A malformed line anywhere else is real corruption and is
//! reported, never skipped silently. Records are keyed ([`Keyed::key`]): a rerun skips keys already present,
//! and [`merge`] combines the stores of several shards, rejecting conflicting duplicates.
//!
//! ```
//! use eval::rollouts::store::{Keyed, Store};
//! #[derive(serde::Serialize, serde::Deserialize, Clone, PartialEq, Debug)]
//! struct Rec { key: String, value: f64 }
//! impl Keyed for Rec { fn key(&self) -> String { self.key.clone() } }
//!
//! let path = std::env::temp_dir().join(format!("store-doc-{}.jsonl", std::process::id()));
//! let mut store: Store<Rec> = Store::open(&path).unwrap();
//! store.append(&Rec { key: "a".into(), value: 1.0 }).unwrap();
//! let again: Store<Rec> = Store::open(&path).unwrap();
//! assert!(again.contains("a"));
//! std::fs::remove_file(&path).unwrap();
//! ```

use serde::{Serialize, de::DeserializeOwned};
use std::collections::BTreeMap;
use std::fs::{File, OpenOptions};
use std::io::{Read, Write};
use std::path::{Path, PathBuf};

use crate::error::{EvalError, Result};

/// A record with a unique key naming the unit of work it holds.
pub trait Keyed {
    /// The unique key of this record's unit of work.
    fn key(&self) -> String;
}

/// An open results store.
#[derive(Debug)]
pub struct Store<R> {
    path: PathBuf,
    file: File,
    records: BTreeMap<String, R>,
    /// Bytes dropped from a torn last line when the store was opened.
    recovered_bytes: usize,
}

impl<R: Keyed + Serialize + DeserializeOwned + Clone> Store<R> {
    /// Opens (or creates) the store at `path`, loading its records and dropping a torn last line.
    pub fn open(path: &Path) -> Result<Self> {
        if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
            std::fs::create_dir_all(dir).map_err(|e| EvalError::io(dir, e))?;
        }
        let mut file = OpenOptions::new()
            .create(true)
            .read(true)
            .append(true)
            .open(path)
            .map_err(|e| EvalError::io(path, e))?;
        let mut text = Vec::new();
        file.read_to_end(&mut text)
            .map_err(|e| EvalError::io(path, e))?;
        let (records, good_len) = parse_records::<R>(path, &text)?;
        let recovered_bytes = text.len() - good_len;
        if recovered_bytes > 0 {
            file.set_len(good_len as u64)
                .map_err(|e| EvalError::io(path, e))?;
            file.sync_all().map_err(|e| EvalError::io(path, e))?;
        }
        Ok(Self {
            path: path.to_path_buf(),
            file,
            records,
            recovered_bytes,
        })
    }

    /// Whether a record with `key` is stored.
    pub fn contains(&self, key: &str) -> bool {
        self.records.contains_key(key)
    }

    /// The record with `key`, if stored.
    pub fn get(&self, key: &str) -> Option<&R> {
        self.records.get(key)
    }

    /// All records, ordered by key.
    pub fn records(&self) -> impl Iterator<Item = &R> {
        self.records.values()
    }

    /// Number of records.
    pub fn len(&self) -> usize {
        self.records.len()
    }

    /// Whether the store holds no record.
    pub fn is_empty(&self) -> bool {
        self.records.is_empty()
    }

    /// Bytes of a torn last line dropped when opening (0 when the last run ended cleanly).
    pub fn recovered_bytes(&self) -> usize {
        self.recovered_bytes
    }

    /// The file backing the store.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Appends `record` durably. A record whose key is already stored must be identical (a rerun of a
    /// deterministic unit); anything else is an error.
    pub fn append(&mut self, record: &R) -> Result<()> {
        let key = record.key();
        let mut line = serde_json::to_vec(record).map_err(|e| EvalError::Store {
            path: self.path.clone(),
            msg: format!("serialising record {key}: {e}"),
        })?;
        if let Some(old) = self.records.get(&key) {
            let old_line = serde_json::to_vec(old).expect("stored records serialise");
            if old_line != line {
                return Err(EvalError::Store {
                    path: self.path.clone(),
                    msg: format!("record {key} is already stored with different contents"),
                });
            }
            return Ok(());
        }
        line.push(b'\n');
        self.file
            .write_all(&line)
            .and_then(|()| self.file.sync_data())
            .map_err(|e| EvalError::io(&self.path, e))?;
        self.records.insert(key, record.clone());
        Ok(())
    }
}

/// Parses complete lines; returns the records and the byte length of the good prefix.
fn parse_records<R: Keyed + DeserializeOwned>(
    path: &Path,
    text: &[u8],
) -> Result<(BTreeMap<String, R>, usize)> {
    let mut records = BTreeMap::new();
    let mut start = 0;
    let mut line_no = 0;
    while start < text.len() {
        line_no += 1;
        let Some(rel_end) = text[start..].iter().position(|&b| b == b'\n') else {
            // No newline: the write of the last record was interrupted.
            return Ok((records, start));
        };
        let end = start + rel_end;
        match serde_json::from_slice::<R>(&text[start..end]) {
            Ok(r) => {
                records.insert(r.key(), r);
            }
            // A broken final line (e.g. a crash after a partial write that happened to end in a
            // newline byte) is treated as torn; a broken line before others is corruption.
            Err(_) if end + 1 == text.len() => return Ok((records, start)),
            Err(e) => {
                return Err(EvalError::Store {
                    path: path.to_path_buf(),
                    msg: format!("line {line_no} is not a valid record: {e}"),
                });
            }
        }
        start = end + 1;
    }
    Ok((records, text.len()))
}

/// Merges the stores at `inputs` into `output` (created or extended). Identical duplicates are kept
/// once; two records with the same key and different contents are an error naming the key and files.
/// Returns the number of records written to `output`.
pub fn merge<R: Keyed + Serialize + DeserializeOwned + Clone>(
    inputs: &[PathBuf],
    output: &Path,
) -> Result<usize> {
    let mut all: BTreeMap<String, (R, PathBuf)> = BTreeMap::new();
    for input in inputs {
        if !input.exists() {
            return Err(EvalError::Store {
                path: input.clone(),
                msg: "no such store".to_string(),
            });
        }
        let store: Store<R> = Store::open(input)?;
        for r in store.records() {
            let key = r.key();
            if let Some((old, from)) = all.get(&key) {
                if serde_json::to_vec(old).ok() != serde_json::to_vec(r).ok() {
                    return Err(EvalError::Store {
                        path: input.clone(),
                        msg: format!("record {key} conflicts with the one in {}", from.display()),
                    });
                }
            } else {
                all.insert(key, (r.clone(), input.clone()));
            }
        }
    }
    let mut out: Store<R> = Store::open(output)?;
    let mut written = 0;
    for (key, (r, _)) in &all {
        if !out.contains(key) {
            written += 1;
        }
        out.append(r)?;
    }
    Ok(written)
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde::Deserialize;

    #[derive(Serialize, Deserialize, Clone, Debug, PartialEq)]
    struct Rec {
        key: String,
        v: Vec<f64>,
    }
    impl Keyed for Rec {
        fn key(&self) -> String {
            self.key.clone()
        }
    }

    fn tmp(name: &str) -> PathBuf {
        let dir = std::env::temp_dir().join(format!("eval-store-{}-{name}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        dir.join("store.jsonl")
    }

    fn rec(k: &str, x: f64) -> Rec {
        Rec {
            key: k.to_string(),
            v: vec![x, x * 2.0],
        }
    }

    #[test]
    fn torn_last_line_is_dropped_and_redone() {
        let path = tmp("torn");
        let mut s: Store<Rec> = Store::open(&path).unwrap();
        s.append(&rec("a", 1.0)).unwrap();
        s.append(&rec("b", 2.0)).unwrap();
        drop(s);
        let full = std::fs::read(&path).unwrap();
        // Simulate kill -9 during the write of "c": every possible prefix of its line.
        let line_c = serde_json::to_vec(&rec("c", 3.0)).unwrap();
        for cut in 0..line_c.len() {
            let mut bytes = full.clone();
            bytes.extend_from_slice(&line_c[..cut]);
            std::fs::write(&path, &bytes).unwrap();
            let s: Store<Rec> = Store::open(&path).unwrap();
            assert_eq!(s.len(), 2, "cut {cut}");
            assert_eq!(s.recovered_bytes(), cut);
            assert_eq!(std::fs::read(&path).unwrap(), full, "file truncated back");
        }
        let mut s: Store<Rec> = Store::open(&path).unwrap();
        s.append(&rec("c", 3.0)).unwrap();
        let s: Store<Rec> = Store::open(&path).unwrap();
        assert_eq!(s.get("c"), Some(&rec("c", 3.0)));
    }

    #[test]
    fn corruption_in_the_middle_is_an_error() {
        let path = tmp("corrupt");
        std::fs::write(
            &path,
            b"{\"key\":\"a\",\"v\":[1]}\nnot json\n{\"key\":\"b\",\"v\":[2]}\n",
        )
        .unwrap();
        let err = Store::<Rec>::open(&path).unwrap_err().to_string();
        assert!(err.contains("line 2"), "{err}");
    }

    #[test]
    fn duplicates_must_agree() {
        let path = tmp("dup");
        let mut s: Store<Rec> = Store::open(&path).unwrap();
        s.append(&rec("a", 1.0)).unwrap();
        s.append(&rec("a", 1.0)).unwrap();
        assert_eq!(Store::<Rec>::open(&path).unwrap().len(), 1);
        assert!(s.append(&rec("a", 5.0)).is_err());
    }

    #[test]
    fn merge_unions_shards_and_rejects_conflicts() {
        let a = tmp("merge-a");
        let b = tmp("merge-b");
        let out = tmp("merge-out");
        let mut sa: Store<Rec> = Store::open(&a).unwrap();
        let mut sb: Store<Rec> = Store::open(&b).unwrap();
        sa.append(&rec("x", 1.0)).unwrap();
        sb.append(&rec("y", 2.0)).unwrap();
        sb.append(&rec("x", 1.0)).unwrap();
        assert_eq!(merge::<Rec>(&[a.clone(), b.clone()], &out).unwrap(), 2);
        let m: Store<Rec> = Store::open(&out).unwrap();
        assert_eq!(m.len(), 2);
        sb.append(&rec("z", 3.0)).unwrap();
        let c = tmp("merge-c");
        let mut sc: Store<Rec> = Store::open(&c).unwrap();
        sc.append(&rec("z", 4.0)).unwrap();
        let err = merge::<Rec>(&[b, c], &tmp("merge-out2"))
            .unwrap_err()
            .to_string();
        assert!(err.contains("record z conflicts"), "{err}");
    }
}
