//! Reading and writing [`PushTDataset`] as zarr v2 with `zarrs` (Blosc/zstd from C).
//!
//! The reader accepts any zarr v2 (or v3) file with the layout's arrays, whatever its chunking and
//! compressor; extra arrays such as the released file's `data/img` are never read. The writer produces
//! what diffusion_policy writes: metadata text byte-identical to Python zarr 2, Blosc zstd level 5 with
//! bit-shuffle, time-only chunks, and every chunk stored (zarr 2's `write_empty_chunks=True`).

use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::{AtomicU64, Ordering};

use zarrs::array::{
    Array, ArrayCreateError, ArrayMetadata, ArraySubset, CodecOptions, DataType, data_type,
};
use zarrs::filesystem::FilesystemStore;
use zarrs::storage::ReadableStorageTraits;

use super::error::{DatasetError, Result, io_err};
use super::layout::{self, Elem};
use super::{Keypoints, PushTDataset};

pub(crate) type Store = FilesystemStore;

/// Opens the filesystem store at `path` after checking that it is a zarr group directory.
pub(crate) fn open_store(path: &Path) -> Result<Arc<Store>> {
    let not = |reason: &str| DatasetError::NotADataset {
        path: path.to_path_buf(),
        reason: reason.to_string(),
    };
    if !path.exists() {
        return Err(not("no such file or directory"));
    }
    if !path.is_dir() {
        return Err(not("not a directory (a zarr v2 dataset is a directory)"));
    }
    if !path.join(".zgroup").is_file() && !path.join("zarr.json").is_file() {
        return Err(not(
            "no `.zgroup` at its root (is this the `.zarr` directory itself?)",
        ));
    }
    let store = FilesystemStore::new(path).map_err(|e| not(&e.to_string()))?;
    Ok(Arc::new(store))
}

/// Opens array `name` (e.g. `data/state`); `Ok(None)` when it has no metadata.
pub(crate) fn open_array(store: &Arc<Store>, name: &str) -> Result<Option<Array<Store>>> {
    match Array::open(store.clone(), &format!("/{name}")) {
        Ok(a) => Ok(Some(a)),
        Err(ArrayCreateError::MissingMetadata) => Ok(None),
        Err(e) => Err(DatasetError::Metadata {
            array: name.to_string(),
            message: e.to_string(),
        }),
    }
}

/// Store key of every chunk of `array` that has no file.
pub(crate) fn missing_chunks(
    store: &Store,
    array: &Array<Store>,
) -> Result<Vec<(Vec<u64>, String)>> {
    let grid = array.chunk_grid_shape().to_vec();
    let mut missing = Vec::new();
    for idx in ArraySubset::new_with_shape(grid).indices().iter() {
        let key = array.chunk_key(&idx);
        let size = store.size_key(&key).map_err(|e| DatasetError::Codec {
            array: array.path().as_str().trim_start_matches('/').to_string(),
            message: e.to_string(),
        })?;
        if size.is_none() {
            missing.push((idx.to_vec(), key.as_str().to_string()));
        }
    }
    Ok(missing)
}

/// Number and total bytes of the chunk files of `array` that exist.
pub(crate) fn chunk_files(store: &Store, array: &Array<Store>) -> (u64, u64) {
    let grid = array.chunk_grid_shape().to_vec();
    let (mut present, mut bytes) = (0u64, 0u64);
    for idx in ArraySubset::new_with_shape(grid).indices().iter() {
        if let Ok(Some(n)) = store.size_key(&array.chunk_key(&idx)) {
            present += 1;
            bytes += n;
        }
    }
    (present, bytes)
}

/// The data type as zarr v2 spells it (`<f4`), or zarrs' name for v3 arrays.
pub(crate) fn dtype_string(array: &Array<Store>) -> String {
    match array.metadata() {
        ArrayMetadata::V2(m) => m.dtype.to_string(),
        ArrayMetadata::V3(_) => array.data_type().to_string(),
    }
}

fn expected_type(elem: Elem) -> DataType {
    match elem {
        Elem::F32 => data_type::float32(),
        Elem::I64 => data_type::int64(),
    }
}

/// One array of the layout: its path, element type, trailing dimensions, and whether every chunk must
/// exist. `n_contacts` is exempt: a zarr writer may legitimately omit its all-zero chunks (no contact);
/// an all-zero chunk of states, actions, keypoints or episode ends is impossible in Push-T, so a missing
/// one is damage rather than an omitted fill value.
struct Spec {
    name: &'static str,
    elem: Elem,
    tail: &'static [u64],
    shape_text: &'static str,
    all_chunks: bool,
}

const STATE: Spec = Spec {
    name: layout::STATE,
    elem: Elem::F32,
    tail: &[5],
    shape_text: "(T, 5)",
    all_chunks: true,
};
const ACTION: Spec = Spec {
    name: layout::ACTION,
    elem: Elem::F32,
    tail: &[2],
    shape_text: "(T, 2)",
    all_chunks: true,
};
const KEYPOINT: Spec = Spec {
    name: layout::KEYPOINT,
    elem: Elem::F32,
    tail: &[layout::N_KEYPOINTS as u64, 2],
    shape_text: "(T, 9, 2)",
    all_chunks: true,
};
const N_CONTACTS: Spec = Spec {
    name: layout::N_CONTACTS,
    elem: Elem::F32,
    tail: &[1],
    shape_text: "(T, 1)",
    all_chunks: false,
};
const EPISODE_ENDS: Spec = Spec {
    name: layout::EPISODE_ENDS,
    elem: Elem::I64,
    tail: &[],
    shape_text: "(E,)",
    all_chunks: true,
};

/// Reads one array of the layout, checking type, shape and chunk presence; `Ok(None)` if absent.
fn read_array<T>(store: &Arc<Store>, spec: &Spec) -> Result<Option<Vec<T>>>
where
    Vec<T>: zarrs::array::FromArrayBytes,
{
    let Some(array) = open_array(store, spec.name)? else {
        return Ok(None);
    };
    if array.data_type() != &expected_type(spec.elem) {
        return Err(DatasetError::Dtype {
            array: spec.name.to_string(),
            expected: spec.elem.name(),
            found: dtype_string(&array),
        });
    }
    let shape = array.shape().to_vec();
    if shape.len() != spec.tail.len() + 1 || shape[1..] != *spec.tail {
        return Err(DatasetError::Shape {
            array: spec.name.to_string(),
            expected: spec.shape_text,
            found: shape,
        });
    }
    check_size(&array, spec)?;
    if spec.all_chunks
        && let Some((chunk, key)) = missing_chunks(store, &array)?.into_iter().next()
    {
        return Err(DatasetError::MissingChunk {
            array: spec.name.to_string(),
            chunk,
            key,
        });
    }
    match array.retrieve_array_subset::<Vec<T>>(&ArraySubset::new_with_shape(shape)) {
        Ok(values) => Ok(Some(values)),
        Err(e) => Err(DatasetError::Codec {
            array: spec.name.to_string(),
            message: locate_bad_chunk::<T>(&array).unwrap_or_else(|| e.to_string()),
        }),
    }
}

/// Refuses an array whose metadata claims more bytes or chunk files than a dataset may hold, before
/// its chunks are listed or decoded (the metadata alone would otherwise size the allocation).
fn check_size(array: &Array<Store>, spec: &Spec) -> Result<()> {
    let product = |dims: &[u64]| dims.iter().try_fold(1u64, |n, &d| n.checked_mul(d));
    let too_large = |reason: String| DatasetError::TooLarge {
        array: spec.name.to_string(),
        reason,
    };
    let bytes = product(array.shape()).and_then(|n| n.checked_mul(spec.elem.size() as u64));
    if bytes.is_none_or(|b| b > super::MAX_ARRAY_BYTES) {
        return Err(too_large(format!(
            "shape {:?} is over {} bytes",
            array.shape(),
            super::MAX_ARRAY_BYTES
        )));
    }
    if product(array.chunk_grid_shape()).is_none_or(|c| c > super::MAX_CHUNKS) {
        return Err(too_large(format!(
            "its chunk grid {:?} has over {} chunks",
            array.chunk_grid_shape(),
            super::MAX_CHUNKS
        )));
    }
    Ok(())
}

/// After a failed read, decodes chunk by chunk to name the file at fault (error path only).
fn locate_bad_chunk<T>(array: &Array<Store>) -> Option<String>
where
    Vec<T>: zarrs::array::FromArrayBytes,
{
    let grid = array.chunk_grid_shape().to_vec();
    ArraySubset::new_with_shape(grid)
        .indices()
        .iter()
        .find_map(|idx| {
            let err = array.retrieve_chunk::<Vec<T>>(&idx).err()?;
            let key = array.chunk_key(&idx);
            Some(format!(
                "chunk file `{}` cannot be decoded (truncated or corrupt?): {err}",
                key.as_str()
            ))
        })
}

fn required<T>(store: &Arc<Store>, spec: &Spec, path: &Path) -> Result<Vec<T>>
where
    Vec<T>: zarrs::array::FromArrayBytes,
{
    read_array(store, spec)?.ok_or_else(|| DatasetError::MissingArray {
        array: spec.name.to_string(),
        path: path.to_path_buf(),
    })
}

/// Reads and validates the dataset at `path` (see [`PushTDataset::read`]).
pub(crate) fn read(path: &Path) -> Result<PushTDataset> {
    let store = open_store(path)?;
    let ends_raw: Vec<i64> = required(&store, &EPISODE_ENDS, path)?;
    let state: Vec<f32> = required(&store, &STATE, path)?;
    let action: Vec<f32> = required(&store, &ACTION, path)?;
    let keypoint: Option<Vec<f32>> = read_array(&store, &KEYPOINT)?;
    let n_contacts: Option<Vec<f32>> = read_array(&store, &N_CONTACTS)?;

    let mut episode_ends = Vec::with_capacity(ends_raw.len());
    for (i, &e) in ends_raw.iter().enumerate() {
        let e = usize::try_from(e).map_err(|_| DatasetError::EpisodeEnds {
            reason: format!("episode_ends[{i}] = {e} is negative"),
        })?;
        episode_ends.push(e);
    }
    let ds = PushTDataset {
        state: state.as_chunks::<5>().0.to_vec(),
        action: action.as_chunks::<2>().0.to_vec(),
        keypoint: keypoint.map(|k| {
            k.as_chunks::<{ 2 * layout::N_KEYPOINTS }>()
                .0
                .iter()
                .map(|row| {
                    let mut kp: Keypoints = [[0.0; 2]; layout::N_KEYPOINTS];
                    kp.as_flattened_mut().copy_from_slice(row);
                    kp
                })
                .collect()
        }),
        n_contacts,
        episode_ends,
    };
    ds.validate()?;
    Ok(ds)
}

/// Distinguishes the temporary directories of concurrent writes from one process.
static WRITE_COUNTER: AtomicU64 = AtomicU64::new(0);

/// A hidden sibling of `path` named after it, unique to this process and call.
fn sibling(path: &Path, tag: &str) -> PathBuf {
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_else(|| "dataset".into());
    let n = WRITE_COUNTER.fetch_add(1, Ordering::Relaxed);
    path.with_file_name(format!(".{name}.{tag}-{}-{n}", std::process::id()))
}

/// Writes `ds` (validated) into a fresh temporary sibling directory and returns its path; on error the
/// temporary directory is removed.
fn write_tmp(ds: &PushTDataset, path: &Path) -> Result<PathBuf> {
    ds.validate()?;
    if path.file_name().is_none() {
        return Err(DatasetError::NotADataset {
            path: path.to_path_buf(),
            reason: "the output path has no file name".into(),
        });
    }
    let parent = path.parent().filter(|p| !p.as_os_str().is_empty());
    if let Some(dir) = parent {
        std::fs::create_dir_all(dir).map_err(io_err("creating directory", dir))?;
    }
    let tmp = sibling(path, "tmp");
    match write_into(ds, &tmp) {
        Ok(()) => Ok(tmp),
        Err(e) => {
            // Best effort: the error that matters is `e`.
            let _ = std::fs::remove_dir_all(&tmp);
            Err(e)
        }
    }
}

/// Writes a new dataset at `path`; fails if `path` exists (see [`PushTDataset::write`]).
pub(crate) fn write(ds: &PushTDataset, path: &Path) -> Result<()> {
    if path.exists() {
        return Err(DatasetError::Exists {
            path: path.to_path_buf(),
        });
    }
    let tmp = write_tmp(ds, path)?;
    std::fs::rename(&tmp, path).map_err(|e| {
        let _ = std::fs::remove_dir_all(&tmp);
        DatasetError::Io {
            what: "renaming the finished dataset to",
            path: path.to_path_buf(),
            source: e,
        }
    })
}

/// Writes `ds` at `path`, replacing an existing zarr dataset there (see
/// [`PushTDataset::write_replacing`]).
pub(crate) fn write_replacing(ds: &PushTDataset, path: &Path) -> Result<()> {
    if !path.exists() {
        return write(ds, path);
    }
    // Only ever delete something that is a zarr group, never an arbitrary directory given by mistake.
    if !path.is_dir() || !path.join(".zgroup").is_file() {
        return Err(DatasetError::NotADataset {
            path: path.to_path_buf(),
            reason: "exists and is not a zarr v2 group; refusing to replace it".into(),
        });
    }
    let tmp = write_tmp(ds, path)?;
    let old = sibling(path, "old");
    if let Err(e) = std::fs::rename(path, &old) {
        let _ = std::fs::remove_dir_all(&tmp);
        return Err(io_err("moving the old dataset aside from", path)(e));
    }
    if let Err(e) = std::fs::rename(&tmp, path) {
        // Put the old dataset back so the target is never left missing.
        let _ = std::fs::rename(&old, path);
        let _ = std::fs::remove_dir_all(&tmp);
        return Err(io_err("renaming the finished dataset to", path)(e));
    }
    std::fs::remove_dir_all(&old).map_err(io_err("removing the replaced dataset", &old))
}

fn write_text(path: &Path, text: &str) -> Result<()> {
    std::fs::write(path, text).map_err(io_err("writing", path))
}

/// Writes the whole hierarchy into the (new) directory `root`.
fn write_into(ds: &PushTDataset, root: &Path) -> Result<()> {
    for group in ["", "data", "meta"] {
        let dir = root.join(group);
        std::fs::create_dir(&dir).map_err(io_err("creating directory", &dir))?;
        write_text(&dir.join(".zgroup"), layout::ZGROUP)?;
    }
    let store = Arc::new(
        FilesystemStore::new(root).map_err(|e| DatasetError::NotADataset {
            path: root.to_path_buf(),
            reason: e.to_string(),
        })?,
    );
    let first_len = ds.episode_ends[0];
    let t = ds.len() as u64;
    write_array(
        &store,
        root,
        &STATE,
        t,
        first_len,
        ds.state.as_flattened().to_vec(),
    )?;
    write_array(
        &store,
        root,
        &ACTION,
        t,
        first_len,
        ds.action.as_flattened().to_vec(),
    )?;
    if let Some(kp) = &ds.keypoint {
        let flat = kp.as_flattened().as_flattened().to_vec();
        write_array(&store, root, &KEYPOINT, t, first_len, flat)?;
    }
    if let Some(nc) = &ds.n_contacts {
        write_array(&store, root, &N_CONTACTS, t, first_len, nc.clone())?;
    }
    // One uncompressed chunk holding every episode end, as diffusion_policy stores `meta`.
    let ends: Vec<i64> = ds.episode_ends.iter().map(|&e| e as i64).collect();
    let e = ends.len();
    write_array(&store, root, &EPISODE_ENDS, e as u64, e, ends)?;
    Ok(())
}

/// Writes `.zarray` for `spec` with `rows` rows, then its chunks through zarrs.
fn write_array<T>(
    store: &Arc<Store>,
    root: &Path,
    spec: &Spec,
    rows: u64,
    first_len: usize,
    values: Vec<T>,
) -> Result<()>
where
    T: zarrs::array::Element,
{
    let row_elems: u64 = spec.tail.iter().product();
    let compressed = spec.elem == Elem::F32;
    let chunk_rows = if compressed {
        layout::time_chunk_len(first_len, row_elems as usize * spec.elem.size()) as u64
    } else {
        rows.max(1)
    };
    let mut shape = vec![rows];
    shape.extend_from_slice(spec.tail);
    let mut chunks = vec![chunk_rows];
    chunks.extend_from_slice(spec.tail);

    let dir = root.join(spec.name);
    std::fs::create_dir(&dir).map_err(io_err("creating directory", &dir))?;
    write_text(
        &dir.join(".zarray"),
        &layout::zarray_json(&shape, &chunks, spec.elem, compressed),
    )?;
    let codec_err = |e: &dyn std::fmt::Display| DatasetError::Codec {
        array: spec.name.to_string(),
        message: e.to_string(),
    };
    let array =
        Array::open(store.clone(), &format!("/{}", spec.name)).map_err(|e| codec_err(&e))?;
    // zarr 2 stores chunks equal to the fill value too; so do we, so that a missing chunk means damage.
    let options = CodecOptions::default().with_store_empty_chunks(true);
    array
        .store_array_subset_opt(&ArraySubset::new_with_shape(shape), values, &options)
        .map_err(|e| codec_err(&e))
}
