//! `inspect`: the layout of a zarr dataset on disk (every array, including ones this crate does not read,
//! such as the released file's `data/img`), plus the [`DatasetStats`] of its Push-T arrays.

use std::fmt;
use std::path::Path;

use serde::Serialize;
use zarrs::array::ArrayMetadata;

use super::PushTDataset;
use super::error::{Result, io_err, shape_text};
use super::layout;
use super::stats::{DatasetStats, Summary};
use super::zarr_io::{self, Store};

/// One array found in the dataset directory.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ArrayInfo {
    /// Path inside the dataset, e.g. `data/state`.
    pub name: String,
    /// Array shape.
    pub shape: Vec<u64>,
    /// Data type as written in the metadata (`<f4`, `<i8`, ...).
    pub dtype: String,
    /// Chunk shape.
    pub chunks: Vec<u64>,
    /// Filters and compressor, e.g. `blosc(cname=zstd, clevel=5, shuffle=bitshuffle, blocksize=0)`.
    pub compressor: String,
    /// Chunk files present.
    pub chunks_stored: u64,
    /// Chunks in the chunk grid.
    pub chunks_total: u64,
    /// Bytes of the chunk files present.
    pub stored_bytes: u64,
    /// Whether [`PushTDataset::read`] reads this array.
    pub read: bool,
}

/// Everything `cargo xtask dataset inspect` prints.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct DatasetInfo {
    /// The path inspected.
    pub path: String,
    /// Arrays under `data/` and `meta/`, sorted by name.
    pub arrays: Vec<ArrayInfo>,
    /// Statistics of the Push-T arrays.
    pub stats: DatasetStats,
}

/// Reads and validates the dataset at `path`, lists its arrays and computes its statistics.
///
/// # Errors
/// Any [`PushTDataset::read`] error, or an I/O error while listing the directories.
pub fn inspect(path: &Path) -> Result<DatasetInfo> {
    let ds = PushTDataset::read(path)?;
    let store = zarr_io::open_store(path)?;
    let mut arrays = Vec::new();
    for group in ["data", "meta"] {
        let dir = path.join(group);
        let mut names: Vec<String> = Vec::new();
        for entry in std::fs::read_dir(&dir).map_err(io_err("listing", &dir))? {
            let entry = entry.map_err(io_err("listing", &dir))?;
            let p = entry.path();
            if p.join(".zarray").is_file() || p.join("zarr.json").is_file() {
                names.push(format!("{group}/{}", entry.file_name().to_string_lossy()));
            }
        }
        names.sort();
        for name in names {
            arrays.push(array_info(&store, path, &name)?);
        }
    }
    Ok(DatasetInfo {
        path: path.display().to_string(),
        arrays,
        stats: DatasetStats::of(&ds),
    })
}

fn array_info(store: &std::sync::Arc<Store>, path: &Path, name: &str) -> Result<ArrayInfo> {
    let array =
        zarr_io::open_array(store, name)?.ok_or_else(|| super::DatasetError::MissingArray {
            array: name.to_string(),
            path: path.to_path_buf(),
        })?;
    let ndim = array.shape().len();
    let chunks = array
        .chunk_shape(&vec![0; ndim])
        .map(|c| c.iter().map(|x| x.get()).collect())
        .unwrap_or_default();
    // An extra array (not read, e.g. `data/img`) is still listed chunk by chunk: bound its grid first.
    let chunks_total = array
        .chunk_grid_shape()
        .iter()
        .try_fold(1u64, |n, &d| n.checked_mul(d))
        .filter(|&n| n <= super::MAX_CHUNKS)
        .ok_or_else(|| super::DatasetError::TooLarge {
            array: name.to_string(),
            reason: format!(
                "its chunk grid {:?} has over {} chunks",
                array.chunk_grid_shape(),
                super::MAX_CHUNKS
            ),
        })?;
    let (chunks_stored, stored_bytes) = zarr_io::chunk_files(store, &array);
    let read = [
        layout::STATE,
        layout::ACTION,
        layout::KEYPOINT,
        layout::N_CONTACTS,
        layout::EPISODE_ENDS,
    ]
    .contains(&name);
    Ok(ArrayInfo {
        name: name.to_string(),
        shape: array.shape().to_vec(),
        dtype: zarr_io::dtype_string(&array),
        chunks,
        compressor: codec_text(array.metadata()),
        chunks_stored,
        chunks_total,
        stored_bytes,
        read,
    })
}

/// `id(key=value, ...)` of a zarr v2 codec, with Blosc's shuffle code spelt out.
fn codec_text(meta: &ArrayMetadata) -> String {
    match meta {
        ArrayMetadata::V2(m) => {
            let one = |c: &zarrs::metadata::v2::MetadataV2| {
                let blosc = c.id() == "blosc";
                let order = ["cname", "clevel", "shuffle", "blocksize"];
                let mut kv: Vec<(&String, String)> = c
                    .configuration()
                    .iter()
                    .map(|(k, v)| {
                        let text = match (blosc && k == "shuffle", v.as_i64(), v.as_str()) {
                            (true, Some(0), _) => "noshuffle".into(),
                            (true, Some(1), _) => "shuffle".into(),
                            (true, Some(2), _) => "bitshuffle".into(),
                            (_, _, Some(s)) => s.to_string(),
                            _ => v.to_string(),
                        };
                        (k, text)
                    })
                    .collect();
                kv.sort_by_key(|(k, _)| {
                    (
                        order.iter().position(|o| o == k).unwrap_or(order.len()),
                        k.to_string(),
                    )
                });
                let args: Vec<String> = kv.iter().map(|(k, v)| format!("{k}={v}")).collect();
                format!("{}({})", c.id(), args.join(", "))
            };
            let mut parts: Vec<String> = m.filters.iter().flatten().map(one).collect();
            parts.push(m.compressor.as_ref().map_or_else(|| "none".into(), one));
            parts.join(" + ")
        }
        ArrayMetadata::V3(m) => {
            let names: Vec<&str> = m.codecs.iter().map(|c| c.name()).collect();
            format!("zarr v3 [{}]", names.join(", "))
        }
    }
}

/// Three decimals for Push-T's px/rad magnitudes, scientific notation for anything far outside them.
fn num(v: f64) -> String {
    if v == 0.0 || (1e-3..1e7).contains(&v.abs()) {
        format!("{v:.3}")
    } else {
        format!("{v:.3e}")
    }
}

fn bytes(n: u64) -> String {
    match n {
        n if n >= 1 << 30 => format!("{:.1} GiB", n as f64 / (1u64 << 30) as f64),
        n if n >= 1 << 20 => format!("{:.1} MiB", n as f64 / (1u64 << 20) as f64),
        n if n >= 1 << 10 => format!("{:.1} KiB", n as f64 / 1024.0),
        n => format!("{n} B"),
    }
}

fn summary(s: &Summary, f: fn(f64) -> String) -> String {
    format!(
        "min {}, median {}, p90 {}, max {}, mean {}",
        f(s.min),
        f(s.median),
        f(s.p90),
        f(s.max),
        f(s.mean)
    )
}

impl fmt::Display for DatasetInfo {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let s = &self.stats;
        writeln!(f, "dataset   {}", self.path)?;
        writeln!(f, "episodes  {}", s.episodes)?;
        writeln!(f, "steps     {}", s.steps)?;
        writeln!(
            f,
            "length    {}",
            summary(&s.episode_length, |v| format!("{v:.1}"))
        )?;
        writeln!(f)?;
        writeln!(
            f,
            "{:<20} {:<18} {:<6} {:<14} {:<22} compressor",
            "array", "shape", "dtype", "chunks", "chunk files"
        )?;
        for a in &self.arrays {
            let stored = format!(
                "{}/{}, {}",
                a.chunks_stored,
                a.chunks_total,
                bytes(a.stored_bytes)
            );
            let note = if a.read { "" } else { "  (not read)" };
            writeln!(
                f,
                "{:<20} {:<18} {:<6} {:<14} {:<22} {}{note}",
                a.name,
                shape_text(&a.shape),
                a.dtype,
                shape_text(&a.chunks),
                stored,
                a.compressor
            )?;
        }
        writeln!(f)?;
        writeln!(
            f,
            "{:<20} {:>12} {:>12} {:>12}",
            "column", "min", "max", "mean"
        )?;
        for (group, cols) in [("state", &s.state), ("action", &s.action)] {
            for c in cols.iter() {
                let name = format!("{group}.{}", c.name);
                let (min, max, mean) = (num(f64::from(c.min)), num(f64::from(c.max)), num(c.mean));
                writeln!(f, "{name:<20} {min:>12} {max:>12} {mean:>12}")?;
            }
        }
        writeln!(f)?;
        match &s.action_step {
            Some(st) => writeln!(f, "action step (px)  {}", summary(st, num))?,
            None => writeln!(f, "action step (px)  n/a (single-step episodes)")?,
        }
        match s.contact_fraction {
            Some(c) => writeln!(f, "contact           {:.1} % of steps", 100.0 * c)?,
            None => writeln!(f, "contact           n/a (no data/n_contacts)")?,
        }
        writeln!(
            f,
            "keypoints         {}",
            if s.has_keypoint {
                "present"
            } else {
                "absent (recomputable from the block pose)"
            }
        )
    }
}
