//! Writer/reader round trips: bit-exact values (including awkward floats), optional arrays, atomic and
//! non-destructive writes, and `push_episode` checks.
#![cfg(feature = "zarr")]

use std::path::{Path, PathBuf};

use pusht_sim::dataset::{DatasetError, PushTDataset};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

struct TempDir(PathBuf);

impl TempDir {
    fn new(tag: &str) -> Self {
        let p = std::env::temp_dir().join(format!("pusht-dsrt-{tag}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&p);
        std::fs::create_dir_all(&p).unwrap();
        TempDir(p)
    }

    /// Entries of the directory (to check that no temporary sibling is left behind).
    fn entries(&self) -> Vec<String> {
        let mut v: Vec<String> = std::fs::read_dir(&self.0)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        v.sort();
        v
    }
}

impl Drop for TempDir {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

/// A random dataset with episode lengths in 1..=max_len; values span many magnitudes, and a few
/// hand-picked awkward floats (signed zero, subnormal, extremes) are planted.
fn random_dataset(seed: u64, episodes: usize, max_len: usize, optional: bool) -> PushTDataset {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut ds = PushTDataset::default();
    for _ in 0..episodes {
        let n = rng.random_range(1..=max_len);
        let mut f = || {
            let m: f32 = rng.random_range(-1.0..1.0);
            m * 10f32.powi(rng.random_range(-6..4))
        };
        let state: Vec<[f32; 5]> = (0..n).map(|_| std::array::from_fn(|_| f())).collect();
        let action: Vec<[f32; 2]> = (0..n).map(|_| std::array::from_fn(|_| f())).collect();
        let kp: Vec<[[f32; 2]; 9]> = (0..n)
            .map(|_| std::array::from_fn(|_| std::array::from_fn(|_| f())))
            .collect();
        let nc: Vec<f32> = (0..n).map(|i| (i % 3) as f32).collect();
        if optional {
            ds.push_episode(&state, &action, Some(&kp), Some(&nc))
                .unwrap();
        } else {
            ds.push_episode(&state, &action, None, None).unwrap();
        }
    }
    ds.state[0] = [-0.0, f32::MIN_POSITIVE / 8.0, f32::MAX, f32::MIN, 1e30];
    ds
}

fn assert_bit_equal(a: &PushTDataset, b: &PushTDataset) {
    let bits = |d: &PushTDataset| -> Vec<u32> {
        let mut v: Vec<u32> = d.state.iter().flatten().map(|x| x.to_bits()).collect();
        v.extend(d.action.iter().flatten().map(|x| x.to_bits()));
        if let Some(kp) = &d.keypoint {
            v.extend(kp.iter().flatten().flatten().map(|x| x.to_bits()));
        }
        if let Some(nc) = &d.n_contacts {
            v.extend(nc.iter().map(|x| x.to_bits()));
        }
        v
    };
    assert_eq!(a.episode_ends, b.episode_ends);
    assert_eq!(a.keypoint.is_some(), b.keypoint.is_some());
    assert_eq!(a.n_contacts.is_some(), b.n_contacts.is_some());
    assert_eq!(bits(a), bits(b));
}

#[test]
fn write_then_read_is_bit_exact() {
    let tmp = TempDir::new("exact");
    for (seed, optional) in [(1, true), (2, false), (3, true)] {
        let ds = random_dataset(seed, 7, 60, optional);
        let path = tmp.0.join(format!("ds{seed}.zarr"));
        ds.write(&path).unwrap();
        let back = PushTDataset::read(&path).unwrap();
        assert_bit_equal(&ds, &back);
        assert_eq!(back.keypoint.is_some(), optional);
    }
}

#[test]
fn single_step_episodes_and_single_episode_round_trip() {
    let tmp = TempDir::new("tiny");
    let mut ds = PushTDataset::default();
    for i in 0..5 {
        let v = i as f32;
        ds.push_episode(&[[v, 1.0, 2.0, 3.0, 4.0]], &[[v, v]], None, Some(&[0.0]))
            .unwrap();
    }
    let p = tmp.0.join("ones.zarr");
    ds.write(&p).unwrap();
    assert_bit_equal(&ds, &PushTDataset::read(&p).unwrap());
    // All-zero n_contacts chunks are stored too, so every chunk file exists.
    assert_eq!(
        std::fs::read_dir(p.join("data/n_contacts"))
            .unwrap()
            .count(),
        1 + 5
    );
    assert!(ds.stats().action_step.is_none());

    let one = random_dataset(9, 1, 30, true);
    let p = tmp.0.join("one.zarr");
    one.write(&p).unwrap();
    assert_bit_equal(&one, &PushTDataset::read(&p).unwrap());
}

#[test]
fn write_refuses_an_existing_path() {
    let tmp = TempDir::new("exists");
    let ds = random_dataset(4, 2, 10, true);
    let p = tmp.0.join("ds.zarr");
    ds.write(&p).unwrap();
    let err = random_dataset(5, 2, 10, true).write(&p).unwrap_err();
    assert!(matches!(err, DatasetError::Exists { .. }), "{err}");
    // The original is untouched and no temporary directory is left.
    assert_bit_equal(&ds, &PushTDataset::read(&p).unwrap());
    assert_eq!(tmp.entries(), vec!["ds.zarr"]);
}

#[test]
fn write_replacing_swaps_datasets_but_never_deletes_other_directories() {
    let tmp = TempDir::new("replace");
    let p = tmp.0.join("ds.zarr");
    random_dataset(6, 3, 10, true).write(&p).unwrap();
    let new = random_dataset(7, 4, 12, false);
    new.write_replacing(&p).unwrap();
    assert_bit_equal(&new, &PushTDataset::read(&p).unwrap());
    // The old keypoint array went with the old dataset.
    assert!(!p.join("data/keypoint").exists());
    assert_eq!(tmp.entries(), vec!["ds.zarr"]);

    let plain = tmp.0.join("notes");
    std::fs::create_dir(&plain).unwrap();
    std::fs::write(plain.join("keep.txt"), "important").unwrap();
    let err = new.write_replacing(&plain).unwrap_err();
    assert!(matches!(err, DatasetError::NotADataset { .. }), "{err}");
    assert_eq!(
        std::fs::read_to_string(plain.join("keep.txt")).unwrap(),
        "important"
    );
}

#[test]
fn invalid_dataset_is_not_written() {
    let tmp = TempDir::new("invalid");
    let mut ds = random_dataset(8, 3, 10, true);
    ds.state[1][2] = f32::NAN;
    let p = tmp.0.join("bad.zarr");
    let err = ds.write(&p).unwrap_err();
    assert!(
        matches!(&err, DatasetError::NonFinite { array, row: 1 } if array == "data/state"),
        "{err}"
    );
    let mut short = random_dataset(8, 3, 10, true);
    short.action.pop();
    let err = short.write(&p).unwrap_err();
    assert!(err.to_string().contains("data/action"), "{err}");
    assert!(tmp.entries().is_empty(), "{:?}", tmp.entries());
    assert!(!Path::new(&p).exists());
    let err = PushTDataset::default().write(&p).unwrap_err();
    assert!(matches!(err, DatasetError::EpisodeEnds { .. }), "{err}");
}

#[test]
fn push_episode_checks_lengths_and_optional_arrays() {
    let mut ds = PushTDataset::default();
    let s = [[0.0f32; 5]; 3];
    let a = [[0.0f32; 2]; 3];
    let err = ds.push_episode(&s, &a[..2], None, None).unwrap_err();
    assert!(err.to_string().contains("data/action"), "{err}");
    assert!(ds.push_episode(&[], &[], None, None).is_err());
    ds.push_episode(&s, &a, None, Some(&[1.0; 3])).unwrap();
    let err = ds.push_episode(&s, &a, None, None).unwrap_err();
    assert!(
        matches!(&err, DatasetError::Inconsistent { array, .. } if array == "data/n_contacts"),
        "{err}"
    );
    let kp = [[[0.0f32; 2]; 9]; 3];
    let err = ds
        .push_episode(&s, &a, Some(&kp), Some(&[0.0; 3]))
        .unwrap_err();
    assert!(err.to_string().contains("data/keypoint"), "{err}");
    // Failed pushes leave the dataset unchanged.
    assert_eq!(ds.episode_ends, vec![3]);
    assert_eq!(ds.len(), 3);
    ds.validate().unwrap();
}

#[test]
fn concurrent_writes_do_not_collide() {
    let tmp = TempDir::new("threads");
    let dss: Vec<PushTDataset> = (0..4)
        .map(|i| random_dataset(20 + i, 3, 20, true))
        .collect();
    std::thread::scope(|sc| {
        for (i, ds) in dss.iter().enumerate() {
            let p = tmp.0.join(format!("t{i}.zarr"));
            sc.spawn(move || ds.write(&p).unwrap());
        }
    });
    for (i, ds) in dss.iter().enumerate() {
        assert_bit_equal(
            ds,
            &PushTDataset::read(tmp.0.join(format!("t{i}.zarr"))).unwrap(),
        );
    }
    assert_eq!(tmp.entries().len(), 4);
}
