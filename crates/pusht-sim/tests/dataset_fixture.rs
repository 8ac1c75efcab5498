//! The Python-made fixture (`scripts/make_zarr_fixture.py`, zarr 2.18.7 / numcodecs 0.15.2, Blosc zstd
//! level 5 bit-shuffle, 40-step chunks) is read exactly, and the Rust writer reproduces its metadata.
#![cfg(feature = "zarr")]

use std::path::{Path, PathBuf};

use pusht_sim::dataset::{PushTDataset, inspect, layout};

const FIXTURE: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/tests/fixtures/pusht_fixture.zarr"
);
/// Episode lengths written by the script (`EPISODE_LENGTHS`).
const LENGTHS: [usize; 3] = [40, 37, 45];

/// The script's value formula: `u(g, c) = ((131 g + 1031 c + 7) * 2654435761 mod 2^24) / 2^24`.
fn hash(g: u64, c: u64) -> u64 {
    ((131 * g + 1031 * c + 7) * 2_654_435_761) % (1 << 24)
}

fn u(g: u64, c: u64) -> f64 {
    hash(g, c) as f64 / (1u64 << 24) as f64
}

/// The dataset the script writes, recomputed from its documented formula.
fn expected() -> PushTDataset {
    let mut ds = PushTDataset::default();
    let mut g0 = 0u64;
    for len in LENGTHS {
        let steps = g0..g0 + len as u64;
        let state: Vec<[f32; 5]> = steps
            .clone()
            .map(|g| {
                let mut s = [0.0f32; 5];
                for c in 0..4 {
                    s[c] = (512.0 * u(g, c as u64)) as f32;
                }
                s[4] = (16.0 * u(g, 4) - 8.0) as f32;
                s
            })
            .collect();
        let action: Vec<[f32; 2]> = steps
            .clone()
            .map(|g| [(512.0 * u(g, 5)) as f32, (512.0 * u(g, 6)) as f32])
            .collect();
        let keypoint: Vec<[[f32; 2]; 9]> = steps
            .clone()
            .map(|g| {
                let mut kp = [[0.0f32; 2]; 9];
                for (k, p) in kp.iter_mut().enumerate() {
                    for (j, v) in p.iter_mut().enumerate() {
                        *v = (512.0 * u(g, 7 + 2 * k as u64 + j as u64)) as f32;
                    }
                }
                kp
            })
            .collect();
        let n_contacts: Vec<f32> = steps.map(|g| (hash(g, 25) % 4) as f32).collect();
        ds.push_episode(&state, &action, Some(&keypoint), Some(&n_contacts))
            .unwrap();
        g0 += len as u64;
    }
    ds
}

fn bits<const N: usize>(rows: &[[f32; N]]) -> Vec<u32> {
    rows.iter().flatten().map(|v| v.to_bits()).collect()
}

#[test]
fn python_fixture_reads_bit_exactly() {
    let ds = PushTDataset::read(FIXTURE).unwrap();
    let want = expected();
    assert_eq!(ds.episode_ends, vec![40, 77, 122]);
    assert_eq!(ds.len(), 122);
    assert_eq!(bits(&ds.state), bits(&want.state));
    assert_eq!(bits(&ds.action), bits(&want.action));
    let kp = |d: &PushTDataset| -> Vec<u32> {
        let rows = d.keypoint.as_ref().unwrap();
        rows.iter()
            .flatten()
            .flatten()
            .map(|v| v.to_bits())
            .collect()
    };
    assert_eq!(kp(&ds), kp(&want));
    let nc = |d: &PushTDataset| -> Vec<u32> {
        d.n_contacts
            .as_ref()
            .unwrap()
            .iter()
            .map(|v| v.to_bits())
            .collect()
    };
    assert_eq!(nc(&ds), nc(&want));
    // The raw angle is kept as written, outside [0, 2 pi).
    assert!(ds.state.iter().any(|s| s[4] < 0.0));
}

#[test]
fn episodes_follow_episode_ends() {
    let ds = PushTDataset::read(FIXTURE).unwrap();
    let ranges: Vec<_> = ds.episodes().collect();
    assert_eq!(ranges, vec![0..40, 40..77, 77..122]);
    let ep = ds.episode(1).unwrap();
    assert_eq!(ep.len(), 37);
    assert_eq!(ep.state[0], ds.state[40]);
    assert_eq!(ep.keypoint.unwrap().len(), 37);
    assert!(ds.episode(3).is_none());
}

struct TempDir(PathBuf);

impl TempDir {
    fn new(tag: &str) -> Self {
        let p = std::env::temp_dir().join(format!("pusht-dsfx-{tag}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&p);
        std::fs::create_dir_all(&p).unwrap();
        TempDir(p)
    }
}

impl Drop for TempDir {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

fn read_text(p: &Path) -> String {
    std::fs::read_to_string(p).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
}

#[test]
fn rust_writer_reproduces_python_metadata_byte_for_byte() {
    let tmp = TempDir::new("meta");
    let out = tmp.0.join("copy.zarr");
    PushTDataset::read(FIXTURE).unwrap().write(&out).unwrap();
    let fixture = Path::new(FIXTURE);
    for file in [
        ".zgroup",
        "data/.zgroup",
        "meta/.zgroup",
        "data/state/.zarray",
        "data/action/.zarray",
        "data/keypoint/.zarray",
        "data/n_contacts/.zarray",
        "meta/episode_ends/.zarray",
    ] {
        assert_eq!(
            read_text(&out.join(file)),
            read_text(&fixture.join(file)),
            "{file}"
        );
    }
    // Same chunk files (40-step chunks, the last one partial).
    let list = |root: &Path| -> Vec<String> {
        let mut v: Vec<String> = std::fs::read_dir(root.join("data/state"))
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        v.sort();
        v
    };
    assert_eq!(list(&out), list(fixture));
    assert_eq!(list(&out), vec![".zarray", "0.0", "1.0", "2.0", "3.0"]);
}

/// Goes further than the layout asks: with the pinned c-blosc/zstd (blosc-src 0.3.8) the compressed
/// chunks equal numcodecs 0.15.2's byte for byte. If a dependency upgrade changes the compressor's
/// output this fails while the data stay readable; re-check with the Python reader before updating.
#[test]
fn rust_chunks_equal_python_chunks_byte_for_byte() {
    let tmp = TempDir::new("chunks");
    let out = tmp.0.join("copy.zarr");
    PushTDataset::read(FIXTURE).unwrap().write(&out).unwrap();
    let fixture = Path::new(FIXTURE);
    let mut compared = 0;
    for array in [
        layout::STATE,
        layout::ACTION,
        layout::KEYPOINT,
        layout::N_CONTACTS,
        layout::EPISODE_ENDS,
    ] {
        for e in std::fs::read_dir(fixture.join(array)).unwrap() {
            let name = e.unwrap().file_name();
            let rel = Path::new(array).join(&name);
            let a = std::fs::read(fixture.join(&rel)).unwrap();
            let b = std::fs::read(out.join(&rel)).unwrap();
            assert!(
                a == b,
                "{} differs ({} vs {} bytes)",
                rel.display(),
                a.len(),
                b.len()
            );
            compared += 1;
        }
    }
    assert_eq!(compared, 4 * 5 + 2);
}

/// Writes a zarr v2 array by hand (uncompressed) into a copy of the fixture.
fn add_raw_array(
    root: &Path,
    name: &str,
    shape: &str,
    chunks: &str,
    dtype: &str,
    chunk0: Option<&[u8]>,
) {
    let dir = root.join(name);
    std::fs::create_dir_all(&dir).unwrap();
    let zarray = format!(
        "{{\"chunks\": {chunks}, \"compressor\": null, \"dtype\": \"{dtype}\", \"fill_value\": 0, \
         \"filters\": null, \"order\": \"C\", \"shape\": {shape}, \"zarr_format\": 2}}"
    );
    std::fs::write(dir.join(".zarray"), zarray).unwrap();
    if let Some(bytes) = chunk0 {
        let key = if shape.contains(',') { "0.0.0.0" } else { "0" };
        std::fs::write(dir.join(key), bytes).unwrap();
    }
}

fn copy_dir(from: &Path, to: &Path) {
    std::fs::create_dir_all(to).unwrap();
    for e in std::fs::read_dir(from).unwrap() {
        let e = e.unwrap();
        if e.file_type().unwrap().is_dir() {
            copy_dir(&e.path(), &to.join(e.file_name()));
        } else {
            std::fs::copy(e.path(), to.join(e.file_name())).unwrap();
        }
    }
}

#[test]
fn extra_arrays_are_listed_but_not_read() {
    // Like the released file's `data/img` (T, 96, 96, 3), here tiny and with no chunk files at all:
    // reading must not touch it, inspect must list it.
    let tmp = TempDir::new("extra");
    let ds = tmp.0.join("with_img.zarr");
    copy_dir(Path::new(FIXTURE), &ds);
    add_raw_array(
        &ds,
        "data/img",
        "[122, 2, 2, 3]",
        "[19, 2, 2, 3]",
        "<f4",
        None,
    );
    assert_eq!(PushTDataset::read(&ds).unwrap().len(), 122);
    let info = inspect(&ds).unwrap();
    let img = info.arrays.iter().find(|a| a.name == "data/img").unwrap();
    assert!(!img.read);
    assert_eq!((img.chunks_stored, img.chunks_total), (0, 7));
    assert!(info.to_string().contains("(not read)"));
}

#[test]
fn episode_ends_chunk_larger_than_the_array_reads() {
    // diffusion_policy grows `meta/episode_ends` chunks to int(1.5 n), so the chunk usually exceeds the
    // array; zarr 2 stores the whole chunk, padded with the fill value.
    let tmp = TempDir::new("bigchunk");
    let ds = tmp.0.join("ds.zarr");
    copy_dir(Path::new(FIXTURE), &ds);
    std::fs::remove_dir_all(ds.join("meta/episode_ends")).unwrap();
    let bytes: Vec<u8> = [40i64, 77, 122, 0]
        .iter()
        .flat_map(|e| e.to_le_bytes())
        .collect();
    add_raw_array(&ds, "meta/episode_ends", "[3]", "[4]", "<i8", Some(&bytes));
    assert_eq!(
        PushTDataset::read(&ds).unwrap().episode_ends,
        vec![40, 77, 122]
    );
}

#[test]
fn inspect_reports_layout_and_stats() {
    let info = inspect(Path::new(FIXTURE)).unwrap();
    let names: Vec<&str> = info.arrays.iter().map(|a| a.name.as_str()).collect();
    assert_eq!(
        names,
        [
            layout::ACTION,
            layout::KEYPOINT,
            layout::N_CONTACTS,
            layout::STATE,
            layout::EPISODE_ENDS
        ]
    );
    let state = &info.arrays[3];
    assert_eq!(state.shape, vec![122, 5]);
    assert_eq!(state.chunks, vec![40, 5]);
    assert_eq!(state.dtype, "<f4");
    assert_eq!(
        state.compressor,
        "blosc(cname=zstd, clevel=5, shuffle=bitshuffle, blocksize=0)"
    );
    assert_eq!((state.chunks_stored, state.chunks_total), (4, 4));
    let ends = &info.arrays[4];
    assert_eq!(
        (ends.dtype.as_str(), ends.compressor.as_str()),
        ("<i8", "none")
    );

    let s = &info.stats;
    assert_eq!((s.steps, s.episodes), (122, 3));
    assert_eq!(
        (
            s.episode_length.min,
            s.episode_length.median,
            s.episode_length.max
        ),
        (37.0, 40.0, 45.0)
    );
    // Column ranges recomputed from the formula.
    let want = expected();
    for c in 0..5 {
        let col: Vec<f32> = want.state.iter().map(|r| r[c]).collect();
        let min = col.iter().copied().fold(f32::INFINITY, f32::min);
        let max = col.iter().copied().fold(f32::NEG_INFINITY, f32::max);
        let mean = col.iter().map(|&v| f64::from(v)).sum::<f64>() / col.len() as f64;
        assert_eq!((s.state[c].min, s.state[c].max), (min, max), "column {c}");
        assert!((s.state[c].mean - mean).abs() < 1e-9, "column {c}");
    }
    assert_eq!(s.state[4].name, "block_angle");
    let contacts = want
        .n_contacts
        .unwrap()
        .iter()
        .filter(|&&n| n > 0.0)
        .count();
    assert_eq!(s.contact_fraction, Some(contacts as f64 / 122.0));

    let text = info.to_string();
    assert!(text.contains("episodes  3"), "{text}");
    assert!(text.contains("data/keypoint"), "{text}");
    assert!(text.contains("state.block_angle"), "{text}");
}
