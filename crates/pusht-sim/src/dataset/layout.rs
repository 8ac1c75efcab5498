//! The diffusion_policy Push-T zarr layout: array names, shapes, data types, chunking and the exact
//! `.zgroup`/`.zarray` text that Python `zarr<3` writes for them.
//!
//! ```text
//! DATASET.zarr/
//!  ├── data/state        (T, 5)    <f4   agent_x, agent_y, block_x, block_y, block_angle (raw, unwrapped)
//!  ├── data/action       (T, 2)    <f4   target (mouse) position, absolute px
//!  ├── data/keypoint     (T, 9, 2) <f4   diffusion_policy's 9 block keypoints, world px   (optional)
//!  ├── data/n_contacts   (T, 1)    <f4   agent-block contact count                      (optional)
//!  └── meta/episode_ends (E,)      <i8   exclusive end step of each episode
//! ```
//!
//! Row `t` holds the observation recorded *before* `action[t]` is applied, so `state[t + 1]` results from
//! `state[t]` and `action[t]` within an episode.

/// Path of the state array inside a dataset.
pub const STATE: &str = "data/state";
/// Path of the action array inside a dataset.
pub const ACTION: &str = "data/action";
/// Path of the keypoint array inside a dataset.
pub const KEYPOINT: &str = "data/keypoint";
/// Path of the contact-count array inside a dataset.
pub const N_CONTACTS: &str = "data/n_contacts";
/// Path of the episode-end array inside a dataset.
pub const EPISODE_ENDS: &str = "meta/episode_ends";

/// Names of the five state columns.
pub const STATE_COLUMNS: [&str; 5] = ["agent_x", "agent_y", "block_x", "block_y", "block_angle"];
/// Names of the two action columns.
pub const ACTION_COLUMNS: [&str; 2] = ["target_x", "target_y"];
/// Number of block keypoints per step (diffusion_policy's `get_keypoints`).
pub const N_KEYPOINTS: usize = 9;

/// Chunk size diffusion_policy aims at (`get_optimal_chunks(target_chunk_bytes=2e6)`).
pub const TARGET_CHUNK_BYTES: usize = 2_000_000;

/// Time-chunk length of an array whose rows have `row_bytes` bytes, as diffusion_policy's
/// `ReplayBuffer.add_episode` picks it: the first episode's length, capped so that one chunk stays
/// near [`TARGET_CHUNK_BYTES`]. Never zero.
pub fn time_chunk_len(first_episode_len: usize, row_bytes: usize) -> usize {
    let cap = TARGET_CHUNK_BYTES.div_ceil(row_bytes.max(1));
    first_episode_len.min(cap).max(1)
}

/// Element type of an array in the layout.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Elem {
    F32,
    I64,
}

impl Elem {
    /// The numpy type string of zarr v2 metadata.
    pub(crate) fn dtype(self) -> &'static str {
        match self {
            Elem::F32 => "<f4",
            Elem::I64 => "<i8",
        }
    }

    /// Readable name used in error messages.
    pub(crate) fn name(self) -> &'static str {
        match self {
            Elem::F32 => "float32 (<f4)",
            Elem::I64 => "int64 (<i8)",
        }
    }

    pub(crate) fn size(self) -> usize {
        match self {
            Elem::F32 => 4,
            Elem::I64 => 8,
        }
    }

    /// The zero fill value as Python's `json` prints it.
    fn fill_value(self) -> &'static str {
        match self {
            Elem::F32 => "0.0",
            Elem::I64 => "0",
        }
    }
}

/// `.zgroup` exactly as zarr 2 writes it (`json.dumps(indent=4, sort_keys=True)`, no trailing newline).
pub(crate) const ZGROUP: &str = "{\n    \"zarr_format\": 2\n}";

/// diffusion_policy's `'disk'` compressor: `Blosc(cname='zstd', clevel=5, shuffle=BITSHUFFLE)`.
const BLOSC_ZSTD5_BITSHUFFLE: &str = "{\n        \"blocksize\": 0,\n        \"clevel\": 5,\n        \"cname\": \"zstd\",\n        \"id\": \"blosc\",\n        \"shuffle\": 2\n    }";

/// `.zarray` text for a C-order array, byte-identical to zarr 2.18 after `resize` (which adds
/// `dimension_separator`): keys sorted, 4-space indent, one list element per line.
pub(crate) fn zarray_json(shape: &[u64], chunks: &[u64], elem: Elem, compressed: bool) -> String {
    let list = |v: &[u64]| {
        let items: Vec<String> = v.iter().map(|x| format!("        {x}")).collect();
        format!("[\n{}\n    ]", items.join(",\n"))
    };
    let compressor = if compressed {
        BLOSC_ZSTD5_BITSHUFFLE
    } else {
        "null"
    };
    format!(
        "{{\n    \"chunks\": {},\n    \"compressor\": {compressor},\n    \"dimension_separator\": \".\",\n    \"dtype\": \"{}\",\n    \"fill_value\": {},\n    \"filters\": null,\n    \"order\": \"C\",\n    \"shape\": {},\n    \"zarr_format\": 2\n}}",
        list(chunks),
        elem.dtype(),
        elem.fill_value(),
        list(shape),
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn chunk_length_follows_the_first_episode_and_caps_at_two_megabytes() {
        assert_eq!(time_chunk_len(88, 20), 88);
        // 96x96x3 float32 images: ceil(2e6 / 110592) = 19 rows, the chunking of the released file's `img`.
        assert_eq!(time_chunk_len(161, 96 * 96 * 3 * 4), 19);
        assert_eq!(time_chunk_len(0, 20), 1);
    }

    #[test]
    fn zarray_lists_one_element_per_line() {
        let s = zarray_json(&[3], &[3], Elem::I64, false);
        assert!(s.contains("\"chunks\": [\n        3\n    ],"), "{s}");
        assert!(s.contains("\"compressor\": null,"), "{s}");
        assert!(s.contains("\"fill_value\": 0,"), "{s}");
        assert!(s.ends_with("\"zarr_format\": 2\n}"), "{s}");
    }
}
