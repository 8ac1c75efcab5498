//! Push-T demonstration datasets in diffusion_policy's zarr v2 layout (`pusht_cchi_v7_replay.zarr`).
//!
//! A [`PushTDataset`] holds T steps cut into E episodes by `episode_ends` (exclusive ends, as
//! diffusion_policy's `ReplayBuffer`). [`PushTDataset::read`] reads the released human dataset or any
//! file written by [`PushTDataset::write`]; see [`layout`] for the arrays, their shapes and meaning.
//!
//! * **Reading** opens the Blosc/zstd chunks through `zarrs`, checks every array's data type and shape,
//!   that no chunk file of a required array is missing (a damaged copy otherwise reads as zeros), and then
//!   [`PushTDataset::validate`]s the whole. Extra arrays (the released file's 2.8 GB `data/img`) are not
//!   read. Every error names the array at fault ([`DatasetError`]).
//! * **Optional arrays**: `data/state`, `data/action` and `meta/episode_ends` are required;
//!   `data/keypoint` and `data/n_contacts` are read into `Option`s and are `None` when absent. Keypoints
//!   are a pure function of the block pose (the simulator can recompute them from `state`); `n_contacts`
//!   is informational only. Neither is needed to train a state-based policy or to replay.
//! * **Writing** uses diffusion_policy's `'disk'` settings (Blosc zstd, level 5, bit-shuffle), time-only
//!   chunks as long as the first episode, `meta/episode_ends` as one uncompressed int64 chunk, and
//!   `.zgroup`/`.zarray` text byte-identical to Python zarr 2. It is atomic: the dataset is written into a
//!   hidden temporary sibling directory and renamed into place, so the target path never holds a
//!   half-written dataset.
//!
//! ```
//! use pusht_sim::dataset::PushTDataset;
//!
//! let mut ds = PushTDataset::default();
//! let state = [[256.0, 400.0, 300.0, 300.0, 0.5]; 3];
//! let action = [[250.0, 390.0], [245.0, 380.0], [240.0, 370.0]];
//! ds.push_episode(&state, &action, None, None)?;
//! ds.push_episode(&state[..2], &action[..2], None, None)?;
//! assert_eq!(ds.episodes().collect::<Vec<_>>(), vec![0..3, 3..5]);
//!
//! let dir = std::env::temp_dir().join(format!("pusht-doc-{}", std::process::id()));
//! let path = dir.join("demo.zarr");
//! ds.write(&path)?;
//! let back = PushTDataset::read(&path)?;
//! assert_eq!(back, ds);
//! std::fs::remove_dir_all(&dir).unwrap();
//! # Ok::<(), pusht_sim::dataset::DatasetError>(())
//! ```

mod error;
mod inspect;
pub mod layout;
mod stats;
mod zarr_io;

use std::ops::Range;
use std::path::Path;

pub use error::{DatasetError, Result};
pub use inspect::{ArrayInfo, DatasetInfo, inspect};
pub use stats::{ColumnStats, DatasetStats, Summary};

/// The 9 block keypoints of one step, `[x, y]` in world px (diffusion_policy's keypoint order).
pub type Keypoints = [[f32; 2]; layout::N_KEYPOINTS];

/// A Push-T dataset in memory: T steps, cut into episodes by `episode_ends`.
///
/// Row `t` of `state` is the observation before `action[t]` is applied. Fields are public so that code
/// can build or edit a dataset freely; [`PushTDataset::validate`] checks the invariants, and
/// [`PushTDataset::write`] refuses a dataset that breaks them.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct PushTDataset {
    /// `[agent_x, agent_y, block_x, block_y, block_angle]`, px and radians; the angle is not wrapped.
    pub state: Vec<[f32; 5]>,
    /// Target (mouse) position `[x, y]`, absolute px.
    pub action: Vec<[f32; 2]>,
    /// Block keypoints per step; `None` when the file has no `data/keypoint`.
    pub keypoint: Option<Vec<Keypoints>>,
    /// Agent-block contact count per step; `None` when the file has no `data/n_contacts`.
    pub n_contacts: Option<Vec<f32>>,
    /// Exclusive end step of each episode: strictly increasing, the last equals T.
    pub episode_ends: Vec<usize>,
}

/// Most bytes one array of a dataset may decode to (1 GiB: 13 million steps of keypoints); larger
/// metadata is refused before anything is allocated (`docs/security.md`).
pub const MAX_ARRAY_BYTES: u64 = 1 << 30;

/// Most chunk files one array may have.
pub const MAX_CHUNKS: u64 = 1 << 20;

/// Borrowed rows of one episode.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Episode<'a> {
    /// States of the episode.
    pub state: &'a [[f32; 5]],
    /// Actions of the episode.
    pub action: &'a [[f32; 2]],
    /// Keypoints of the episode, if the dataset has them.
    pub keypoint: Option<&'a [Keypoints]>,
    /// Contact counts of the episode, if the dataset has them.
    pub n_contacts: Option<&'a [f32]>,
}

impl Episode<'_> {
    /// Number of steps.
    pub fn len(&self) -> usize {
        self.state.len()
    }

    /// Whether the episode has no steps (never true for a validated dataset).
    pub fn is_empty(&self) -> bool {
        self.state.is_empty()
    }
}

impl PushTDataset {
    /// Reads and validates the dataset at `path` (the `.zarr` directory).
    ///
    /// # Errors
    /// [`DatasetError`] naming the array at fault: missing array or chunk, wrong data type or shape,
    /// undecodable (e.g. truncated) chunk, or inconsistent `meta/episode_ends`.
    pub fn read(path: impl AsRef<Path>) -> Result<Self> {
        zarr_io::read(path.as_ref())
    }

    /// Validates, then writes the dataset at `path`, which must not exist yet.
    ///
    /// # Errors
    /// [`DatasetError::Exists`] if `path` exists, a validation error, or an I/O error. On error nothing
    /// is left at `path`.
    pub fn write(&self, path: impl AsRef<Path>) -> Result<()> {
        zarr_io::write(self, path.as_ref())
    }

    /// Like [`write`](Self::write), but replaces an existing zarr dataset at `path` (a directory with a
    /// `.zgroup`; anything else is refused). The old dataset stays in place until the new one is
    /// complete, then is swapped out and deleted.
    ///
    /// # Errors
    /// As [`write`](Self::write), plus [`DatasetError::NotADataset`] when `path` exists but is not a zarr
    /// group.
    pub fn write_replacing(&self, path: impl AsRef<Path>) -> Result<()> {
        zarr_io::write_replacing(self, path.as_ref())
    }

    /// Number of steps T.
    pub fn len(&self) -> usize {
        self.state.len()
    }

    /// Whether the dataset has no steps.
    pub fn is_empty(&self) -> bool {
        self.state.is_empty()
    }

    /// Number of episodes E.
    pub fn num_episodes(&self) -> usize {
        self.episode_ends.len()
    }

    /// Step ranges of the episodes, in order.
    pub fn episodes(&self) -> impl ExactSizeIterator<Item = Range<usize>> + '_ {
        self.episode_ends
            .iter()
            .enumerate()
            .map(|(i, &end)| if i == 0 { 0 } else { self.episode_ends[i - 1] }..end)
    }

    /// Step range of episode `k`, or `None` if there is no such episode.
    pub fn episode_range(&self, k: usize) -> Option<Range<usize>> {
        let end = *self.episode_ends.get(k)?;
        Some(if k == 0 { 0 } else { self.episode_ends[k - 1] }..end)
    }

    /// Rows of episode `k`; `None` if there is no such episode or the dataset is not valid for it.
    pub fn episode(&self, k: usize) -> Option<Episode<'_>> {
        let r = self.episode_range(k)?;
        Some(Episode {
            state: self.state.get(r.clone())?,
            action: self.action.get(r.clone())?,
            keypoint: match &self.keypoint {
                Some(kp) => Some(kp.get(r.clone())?),
                None => None,
            },
            n_contacts: match &self.n_contacts {
                Some(nc) => Some(nc.get(r)?),
                None => None,
            },
        })
    }

    /// Appends one episode (diffusion_policy's `ReplayBuffer.add_episode`).
    ///
    /// The first episode decides whether the dataset carries keypoints and contact counts; later
    /// episodes must agree.
    ///
    /// # Errors
    /// [`DatasetError::Inconsistent`] if the slices differ in length or an optional array is given for
    /// some episodes and not others, [`DatasetError::EpisodeEnds`] for an empty episode. The dataset is
    /// unchanged on error.
    pub fn push_episode(
        &mut self,
        state: &[[f32; 5]],
        action: &[[f32; 2]],
        keypoint: Option<&[Keypoints]>,
        n_contacts: Option<&[f32]>,
    ) -> Result<()> {
        let n = state.len();
        let length = |array: &str, rows: usize| DatasetError::Inconsistent {
            array: array.to_string(),
            reason: format!("the episode has {rows} rows of it but {n} states"),
        };
        if n == 0 {
            return Err(DatasetError::EpisodeEnds {
                reason: "an episode must have at least one step".into(),
            });
        }
        if action.len() != n {
            return Err(length(layout::ACTION, action.len()));
        }
        if let Some(kp) = keypoint.filter(|kp| kp.len() != n) {
            return Err(length(layout::KEYPOINT, kp.len()));
        }
        if let Some(nc) = n_contacts.filter(|nc| nc.len() != n) {
            return Err(length(layout::N_CONTACTS, nc.len()));
        }
        let first = self.episode_ends.is_empty();
        let agree = |has: bool, given: bool, array: &str| {
            if first || has == given {
                Ok(())
            } else {
                Err(DatasetError::Inconsistent {
                    array: array.to_string(),
                    reason: format!(
                        "given for {} episodes but not for the others",
                        if given { "later" } else { "earlier" }
                    ),
                })
            }
        };
        agree(
            self.keypoint.is_some(),
            keypoint.is_some(),
            layout::KEYPOINT,
        )?;
        agree(
            self.n_contacts.is_some(),
            n_contacts.is_some(),
            layout::N_CONTACTS,
        )?;

        self.state.extend_from_slice(state);
        self.action.extend_from_slice(action);
        if let Some(kp) = keypoint {
            self.keypoint
                .get_or_insert_with(Vec::new)
                .extend_from_slice(kp);
        }
        if let Some(nc) = n_contacts {
            self.n_contacts
                .get_or_insert_with(Vec::new)
                .extend_from_slice(nc);
        }
        self.episode_ends.push(self.state.len());
        Ok(())
    }

    /// Checks the layout invariants: at least one episode, `episode_ends` strictly increasing from a
    /// positive first end, its last entry equal to the length of every array, and finite values.
    ///
    /// # Errors
    /// [`DatasetError::EpisodeEnds`], [`DatasetError::Length`] or [`DatasetError::NonFinite`], naming the
    /// array and the first offending index.
    pub fn validate(&self) -> Result<()> {
        let ends = &self.episode_ends;
        let Some(&steps) = ends.last() else {
            return Err(DatasetError::EpisodeEnds {
                reason: "is empty: the dataset has no episodes".into(),
            });
        };
        if ends[0] == 0 {
            return Err(DatasetError::EpisodeEnds {
                reason: "episode_ends[0] = 0: the first episode is empty".into(),
            });
        }
        if let Some(i) = (1..ends.len()).find(|&i| ends[i] <= ends[i - 1]) {
            return Err(DatasetError::EpisodeEnds {
                reason: format!(
                    "not strictly increasing: episode_ends[{i}] = {} follows episode_ends[{}] = {}",
                    ends[i],
                    i - 1,
                    ends[i - 1]
                ),
            });
        }
        let lengths = [
            (layout::STATE, Some(self.state.len())),
            (layout::ACTION, Some(self.action.len())),
            (layout::KEYPOINT, self.keypoint.as_ref().map(Vec::len)),
            (layout::N_CONTACTS, self.n_contacts.as_ref().map(Vec::len)),
        ];
        for (array, rows) in lengths {
            if let Some(rows) = rows.filter(|&r| r != steps) {
                return Err(DatasetError::Length {
                    array: array.to_string(),
                    rows,
                    steps,
                });
            }
        }
        let non_finite = |array: &str, row: Option<usize>| match row {
            Some(row) => Err(DatasetError::NonFinite {
                array: array.to_string(),
                row,
            }),
            None => Ok(()),
        };
        non_finite(layout::STATE, first_non_finite(&self.state))?;
        non_finite(layout::ACTION, first_non_finite(&self.action))?;
        if let Some(kp) = &self.keypoint {
            let row = kp
                .iter()
                .position(|r| r.as_flattened().iter().any(|v| !v.is_finite()));
            non_finite(layout::KEYPOINT, row)?;
        }
        if let Some(nc) = &self.n_contacts {
            non_finite(layout::N_CONTACTS, nc.iter().position(|v| !v.is_finite()))?;
        }
        Ok(())
    }

    /// Summary statistics (counts, episode lengths, per-column ranges and means).
    pub fn stats(&self) -> DatasetStats {
        DatasetStats::of(self)
    }
}

fn first_non_finite<const N: usize>(rows: &[[f32; N]]) -> Option<usize> {
    rows.iter().position(|r| r.iter().any(|v| !v.is_finite()))
}
