//! Damaged or inconsistent datasets give a clear error naming the array at fault (never a panic or
//! silently wrong data). Each test copies the Python-made fixture and breaks one thing.
#![cfg(feature = "zarr")]

use std::path::{Path, PathBuf};

use pusht_sim::dataset::{DatasetError, PushTDataset};

const FIXTURE: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/tests/fixtures/pusht_fixture.zarr"
);

struct Copy {
    root: PathBuf,
    ds: PathBuf,
}

impl Copy {
    fn new(tag: &str) -> Self {
        let root = std::env::temp_dir().join(format!("pusht-dsbad-{tag}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&root);
        let ds = root.join("pusht.zarr");
        copy_dir(Path::new(FIXTURE), &ds);
        Copy { root, ds }
    }

    fn file(&self, rel: &str) -> PathBuf {
        self.ds.join(rel)
    }

    fn read_err(&self) -> DatasetError {
        match PushTDataset::read(&self.ds) {
            Ok(_) => panic!("damaged dataset was read without error"),
            Err(e) => e,
        }
    }

    /// Rewrites the (uncompressed, little-endian int64) `meta/episode_ends` chunk.
    fn set_episode_ends(&self, ends: &[i64]) {
        let bytes: Vec<u8> = ends.iter().flat_map(|e| e.to_le_bytes()).collect();
        std::fs::write(self.file("meta/episode_ends/0"), bytes).unwrap();
    }

    fn edit(&self, rel: &str, from: &str, to: &str) {
        let p = self.file(rel);
        let s = std::fs::read_to_string(&p).unwrap();
        assert!(s.contains(from), "{rel} has no {from:?}");
        std::fs::write(&p, s.replacen(from, to, 1)).unwrap();
    }
}

impl Drop for Copy {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.root);
    }
}

fn copy_dir(from: &Path, to: &Path) {
    std::fs::create_dir_all(to).unwrap();
    for e in std::fs::read_dir(from).unwrap() {
        let e = e.unwrap();
        let target = to.join(e.file_name());
        if e.file_type().unwrap().is_dir() {
            copy_dir(&e.path(), &target);
        } else {
            std::fs::copy(e.path(), target).unwrap();
        }
    }
}

fn assert_names(err: &DatasetError, array: &str) {
    let msg = err.to_string();
    assert!(msg.contains(array), "error does not name `{array}`: {msg}");
}

#[test]
fn untouched_copy_reads() {
    let c = Copy::new("ok");
    assert_eq!(PushTDataset::read(&c.ds).unwrap().len(), 122);
}

#[test]
fn truncated_chunk_is_a_codec_error() {
    let c = Copy::new("trunc");
    let p = c.file("data/action/1.0");
    let bytes = std::fs::read(&p).unwrap();
    std::fs::write(&p, &bytes[..bytes.len() / 2]).unwrap();
    let err = c.read_err();
    assert!(matches!(err, DatasetError::Codec { .. }), "{err}");
    assert_names(&err, "data/action");
    assert!(err.to_string().contains("data/action/1.0"), "{err}");
}

#[test]
fn corrupted_chunk_header_is_a_codec_error() {
    let c = Copy::new("garbage");
    std::fs::write(c.file("data/state/0.0"), [0xffu8; 16]).unwrap();
    let err = c.read_err();
    assert!(matches!(err, DatasetError::Codec { .. }), "{err}");
    assert_names(&err, "data/state");
}

#[test]
fn missing_chunk_file_is_reported_not_read_as_zeros() {
    let c = Copy::new("nochunk");
    std::fs::remove_file(c.file("data/state/2.0")).unwrap();
    let err = c.read_err();
    assert!(
        matches!(&err, DatasetError::MissingChunk { chunk, .. } if chunk == &[2, 0]),
        "{err}"
    );
    assert_names(&err, "data/state");
    assert!(err.to_string().contains("2.0"), "{err}");
}

#[test]
fn missing_n_contacts_chunk_reads_as_fill_value() {
    // zarr writers may omit all-zero chunks of n_contacts; zarr semantics give the fill value 0.
    let c = Copy::new("ncfill");
    std::fs::remove_file(c.file("data/n_contacts/1.0")).unwrap();
    let ds = PushTDataset::read(&c.ds).unwrap();
    let nc = ds.n_contacts.unwrap();
    assert!(nc[40..80].iter().all(|&v| v == 0.0));
    assert!(nc[..40].iter().any(|&v| v != 0.0));
}

#[test]
fn episode_ends_beyond_the_arrays() {
    let c = Copy::new("beyond");
    c.set_episode_ends(&[40, 77, 130]);
    let err = c.read_err();
    assert!(
        matches!(&err, DatasetError::Length { array, rows: 122, steps: 130 } if array == "data/state"),
        "{err}"
    );
    assert_names(&err, "meta/episode_ends");
}

#[test]
fn episode_ends_short_of_the_arrays() {
    let c = Copy::new("short");
    c.set_episode_ends(&[40, 77, 100]);
    let err = c.read_err();
    assert!(
        matches!(err, DatasetError::Length { steps: 100, .. }),
        "{err}"
    );
}

#[test]
fn non_monotone_episode_ends() {
    let c = Copy::new("monotone");
    c.set_episode_ends(&[77, 40, 122]);
    let err = c.read_err();
    assert!(matches!(err, DatasetError::EpisodeEnds { .. }), "{err}");
    assert_names(&err, "meta/episode_ends");
    assert!(err.to_string().contains("episode_ends[1] = 40"), "{err}");

    c.set_episode_ends(&[40, 40, 122]);
    assert!(matches!(c.read_err(), DatasetError::EpisodeEnds { .. }));
    c.set_episode_ends(&[-3, 40, 122]);
    let err = c.read_err();
    assert!(err.to_string().contains("negative"), "{err}");
}

#[test]
fn missing_required_array() {
    let c = Copy::new("noaction");
    std::fs::remove_dir_all(c.file("data/action")).unwrap();
    let err = c.read_err();
    assert!(
        matches!(&err, DatasetError::MissingArray { array, .. } if array == "data/action"),
        "{err}"
    );

    let c = Copy::new("noends");
    std::fs::remove_dir_all(c.file("meta/episode_ends")).unwrap();
    assert_names(&c.read_err(), "meta/episode_ends");
}

#[test]
fn missing_optional_arrays_read_as_none() {
    let c = Copy::new("optional");
    std::fs::remove_dir_all(c.file("data/keypoint")).unwrap();
    std::fs::remove_dir_all(c.file("data/n_contacts")).unwrap();
    let ds = PushTDataset::read(&c.ds).unwrap();
    assert!(ds.keypoint.is_none() && ds.n_contacts.is_none());
    assert_eq!(ds.len(), 122);
}

#[test]
fn wrong_shapes() {
    // (T, 4) state: metadata rewritten consistently, so only the layout check can catch it.
    let c = Copy::new("shape");
    let rel = "data/state/.zarray";
    c.edit(
        rel,
        "        5\n    ],\n    \"compressor\"",
        "        4\n    ],\n    \"compressor\"",
    );
    c.edit(
        rel,
        "        122,\n        5\n",
        "        122,\n        4\n",
    );
    let err = c.read_err();
    assert!(
        matches!(&err, DatasetError::Shape { array, found, .. } if array == "data/state" && found == &[122, 4]),
        "{err}"
    );

    // Keypoints stored flat as (T, 18).
    let c = Copy::new("kpshape");
    let rel = "data/keypoint/.zarray";
    c.edit(
        rel,
        "        40,\n        9,\n        2\n",
        "        40,\n        18\n",
    );
    c.edit(
        rel,
        "        122,\n        9,\n        2\n",
        "        122,\n        18\n",
    );
    let err = c.read_err();
    assert!(matches!(err, DatasetError::Shape { .. }), "{err}");
    assert_names(&err, "data/keypoint");

    // Action rows shorter than the others.
    let c = Copy::new("rows");
    c.edit(
        "data/action/.zarray",
        "        122,\n        2\n",
        "        100,\n        2\n",
    );
    let err = c.read_err();
    assert!(
        matches!(err, DatasetError::Length { rows: 100, .. }),
        "{err}"
    );
    assert_names(&err, "data/action");
}

#[test]
fn wrong_dtype() {
    let c = Copy::new("dtype");
    c.edit("meta/episode_ends/.zarray", "\"<i8\"", "\"<i4\"");
    let err = c.read_err();
    assert!(matches!(err, DatasetError::Dtype { .. }), "{err}");
    assert_names(&err, "meta/episode_ends");
    assert!(err.to_string().contains("<i4"), "{err}");
}

#[test]
fn unparseable_metadata() {
    let c = Copy::new("json");
    std::fs::write(c.file("data/state/.zarray"), "{ not json").unwrap();
    let err = c.read_err();
    assert!(matches!(err, DatasetError::Metadata { .. }), "{err}");
    assert_names(&err, "data/state");
}

#[test]
fn not_a_dataset() {
    let c = Copy::new("notds");
    let err = PushTDataset::read(c.root.join("absent.zarr")).unwrap_err();
    assert!(matches!(err, DatasetError::NotADataset { .. }), "{err}");
    // The parent of the dataset has no `.zgroup`.
    let err = PushTDataset::read(&c.root).unwrap_err();
    assert!(err.to_string().contains(".zgroup"), "{err}");
    let err = PushTDataset::read(c.file(".zgroup")).unwrap_err();
    assert!(err.to_string().contains("not a directory"), "{err}");
}

#[test]
fn metadata_claiming_a_huge_array_is_refused_before_any_allocation() {
    // 2^40 rows in one chunk (the decoded array would be terabytes), then 2^21 rows in one-row chunk
    // files (listing them would not end in reasonable time): both refused from the metadata alone.
    for (rows, chunk, says) in [
        ("1099511627776", "1099511627776", "bytes"),
        ("2097152", "1", "chunks"),
    ] {
        let c = Copy::new("huge");
        let meta = "data/n_contacts/.zarray";
        c.edit(
            meta,
            "\"shape\": [\n        122,",
            &format!("\"shape\": [\n        {rows},"),
        );
        c.edit(
            meta,
            "\"chunks\": [\n        40,",
            &format!("\"chunks\": [\n        {chunk},"),
        );
        let err = c.read_err();
        assert!(matches!(err, DatasetError::TooLarge { .. }), "{err}");
        assert_names(&err, "data/n_contacts");
        assert!(err.to_string().contains(says), "{err}");
    }
}
