//! Where a configuration's artifacts live: paths keyed by a hash of the sections each artifact
//! depends on.

use serde::Serialize;
use std::path::{Path, PathBuf};

use crate::protocol::stages::Stage;
use crate::reproduce::config::ValidReproduceConfig;
use crate::rollouts::spec::Shard;

/// Where a configuration's artifacts live.
#[derive(Clone, Debug, PartialEq)]
pub struct Paths {
    /// The demonstrations (zarr).
    pub dataset: PathBuf,
    /// The training run folder.
    pub run_dir: PathBuf,
    /// The results folder (stores, report, figures).
    pub results: PathBuf,
}

impl Paths {
    /// The results store of `stage` (`tuning.jsonl`, `test.jsonl`).
    pub fn store(&self, stage: Stage) -> PathBuf {
        self.results.join(format!("{}.jsonl", stage.as_str()))
    }

    /// The store of sweep shard `shard` of `stage` (`<stage>-shard<i>of<n>.jsonl` beside
    /// [`Paths::store`]); `cargo xtask merge` combines them into the stage's store.
    pub fn shard_store(&self, stage: Stage, shard: Shard) -> PathBuf {
        self.results.join(format!(
            "{}-shard{}of{}.jsonl",
            stage.as_str(),
            shard.index,
            shard.count
        ))
    }

    /// The strong checkpoint.
    pub fn strong(&self) -> PathBuf {
        self.run_dir.join("strong.safetensors")
    }

    /// The weak checkpoint.
    pub fn weak(&self) -> PathBuf {
        self.run_dir.join("weak.safetensors")
    }

    /// The phase-2 checkpoint of lowest validation loss (written by runs trained since it was kept).
    pub fn best_val(&self) -> PathBuf {
        self.run_dir.join("best-val.safetensors")
    }
}

/// FNV-1a 64 of a value's JSON form, as 12 hex digits: a cache key.
pub fn fingerprint<T: Serialize>(value: &T) -> String {
    let json = serde_json::to_vec(value).expect("configurations serialise");
    let h = json.iter().fold(0xcbf2_9ce4_8422_2325u64, |h, &b| {
        (h ^ u64::from(b)).wrapping_mul(0x100_0000_01b3)
    });
    format!("{:012x}", h >> 16)
}

impl ValidReproduceConfig {
    /// Artifact paths under `root` (the repository root by default). The demonstrations depend on
    /// `[demos]`; the checkpoints on that and `[train]`; the results folder on those, `[protocol]` and
    /// `[eval]`. The stores are keyed per unit, so changing `[tuning]` or `[test]` runs only the units
    /// that are new, and the report uses exactly the units the configuration names.
    pub fn paths(&self, root: &Path) -> Paths {
        let d = fingerprint(&self.demos);
        let t = fingerprint(&(&self.demos, &self.train));
        let s = fingerprint(&(&self.demos, &self.train, &self.protocol, &self.eval));
        Paths {
            dataset: root.join("data").join(format!("expert-{d}.zarr")),
            run_dir: root.join("runs").join(format!("vqbet-{t}")),
            results: root.join("results").join(format!("{}-{s}", self.preset)),
        }
    }
}
