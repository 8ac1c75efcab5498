//! The end-to-end reproduction's configuration, presets and artifact cache keys.
//!
//! `cargo xtask reproduce-table1` runs four stages: demonstrations → training (strong + weak) → sweep →
//! report. Each stage's artifact lives at a path derived from a hash of the configuration it depends on
//! (demonstrations: `[demos]`; training: `[demos]` + `[train]`; sweep: those + `[sweep]`), so changing a
//! setting redoes exactly the stages it affects, and an unchanged rerun reuses everything.
//!
//! ```
//! use eval::pipeline::ReproduceConfig;
//! let quick = ReproduceConfig::preset("quick").unwrap();
//! let text = quick.to_toml();
//! assert_eq!(ReproduceConfig::from_toml_str(&text).unwrap(), quick);
//! let paths = quick.paths(std::path::Path::new("."));
//! assert!(paths.dataset.to_string_lossy().contains("data/expert-"));
//! ```

use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

use crate::error::{EvalError, Result};
use crate::grid::Grid;
use crate::rollout::RolloutParams;
use crate::sweep::SweepSpec;

/// Demonstration stage.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DemosSpec {
    /// Episodes to generate.
    pub episodes: usize,
    /// Reset seed of the first episode (legacy diffusion_policy sampler).
    pub seed_start: u64,
    /// The planning expert's parameters (missing fields keep their defaults).
    #[serde(default)]
    pub expert: pusht_sim::expert::ExpertParams,
}

/// Report settings.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ReportSpec {
    /// Histogram resolution of Table 2 and of Figure 1's CQ lines.
    pub bins: usize,
    /// Bootstrap resamples for the 95 % intervals.
    pub bootstrap: usize,
    /// Rollout GIFs to embed (vanilla and best TV-BID at the highest noise).
    pub gifs: usize,
    /// Whether the numbers mean anything (false for `quick`: said loudly in the report).
    pub meaningful: bool,
}

/// The whole reproduction.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ReproduceConfig {
    /// Preset name (also the results folder prefix).
    pub preset: String,
    /// Demonstrations.
    pub demos: DemosSpec,
    /// VQ-BeT training configuration.
    pub train: vqbet::Params,
    /// The sweep.
    pub sweep: SweepSpec,
    /// The report.
    pub report: ReportSpec,
}

/// Where a configuration's artifacts live.
#[derive(Clone, Debug, PartialEq)]
pub struct Paths {
    /// The demonstrations (zarr).
    pub dataset: PathBuf,
    /// The training run folder.
    pub run_dir: PathBuf,
    /// The results folder (store, report, figures).
    pub results: PathBuf,
}

impl Paths {
    /// The sweep's results store.
    pub fn store(&self) -> PathBuf {
        self.results.join("store.jsonl")
    }

    /// The results store of sweep shard `shard` (`store-shard<i>of<n>.jsonl` beside [`Paths::store`]);
    /// `cargo xtask merge` combines them into the store.
    pub fn shard_store(&self, shard: crate::grid::Shard) -> PathBuf {
        self.results
            .join(format!("store-shard{}of{}.jsonl", shard.index, shard.count))
    }

    /// The strong checkpoint.
    pub fn strong(&self) -> PathBuf {
        self.run_dir.join("strong.safetensors")
    }

    /// The weak checkpoint.
    pub fn weak(&self) -> PathBuf {
        self.run_dir.join("weak.safetensors")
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

/// The expert of both presets: defaults plus 4 px of execution noise (recorded actions stay clean), which
/// raised the `cpu` VQ-BeT's vanilla success from 60 % to 82 % (crates/vqbet/README.md).
fn demo_expert() -> pusht_sim::expert::ExpertParams {
    pusht_sim::expert::ExpertParams {
        exec_noise: 4.0,
        ..Default::default()
    }
}

impl ReproduceConfig {
    /// `quick` (the default: a few minutes on 2 cores; its numbers are not meaningful), `smoke` (the
    /// tiny preset of the tests and the SLURM self-test, about a minute on 2 cores; today equal to
    /// `quick` but for its name) or `paper` (the full protocol of §4: 200 demonstrations, the `cpu`
    /// VQ-BeT, the whole grid, 3 seeds).
    pub fn preset(name: &str) -> Result<Self> {
        match name {
            "quick" => Ok(Self::quick()),
            "smoke" => Ok(Self::smoke()),
            "paper" => Ok(Self::paper()),
            other => Err(EvalError::Config(format!(
                "unknown preset {other:?}: expected quick, smoke or paper"
            ))),
        }
    }

    /// The tests' preset: stays tiny when `quick` grows into a real (slower) reproduction.
    fn smoke() -> Self {
        Self {
            preset: "smoke".into(),
            ..Self::quick()
        }
    }

    fn quick() -> Self {
        // The tiny model, long enough to move the block (≈ 1 min of training on 2 cores).
        let mut train = vqbet::Params::tiny();
        train.phase1.steps = 1000;
        train.phase2.steps = 12_000;
        Self {
            preset: "quick".into(),
            demos: DemosSpec {
                episodes: 100,
                seed_start: 0,
                expert: demo_expert(),
            },
            train,
            sweep: SweepSpec {
                grid: Grid {
                    ah: vec![1, 3],
                    noise: vec![0.0, 1.5],
                    s: vec![1.0, 5.0],
                    bins: vec![12],
                    window: vec![1, 4],
                    seeds: 2,
                },
                episodes: 4,
                block: 4,
                rollout: RolloutParams {
                    n_samples: 10,
                    n_weak: 10,
                    max_steps: 200,
                    ..RolloutParams::default()
                },
                selector: bid::Params::default(),
            },
            report: ReportSpec {
                bins: 12,
                bootstrap: 500,
                gifs: 1,
                meaningful: false,
            },
        }
    }

    fn paper() -> Self {
        Self {
            preset: "paper".into(),
            demos: DemosSpec {
                episodes: 200,
                seed_start: 0,
                expert: demo_expert(),
            },
            train: vqbet::Params::cpu(),
            sweep: SweepSpec {
                grid: Grid::paper(),
                episodes: 50,
                block: 10,
                rollout: RolloutParams::default(),
                selector: bid::Params::default(),
            },
            report: ReportSpec {
                bins: 12,
                bootstrap: 2000,
                gifs: 2,
                meaningful: true,
            },
        }
    }

    /// Parses a TOML configuration (unknown keys are errors that name them).
    pub fn from_toml_str(text: &str) -> Result<Self> {
        let c: Self = toml::from_str(text)?;
        c.check()?;
        Ok(c)
    }

    /// The configuration as TOML.
    pub fn to_toml(&self) -> String {
        toml::to_string(self).expect("configurations serialise to TOML")
    }

    /// Checks every stage's settings; errors name the field.
    pub fn check(&self) -> Result<()> {
        if self.demos.episodes < 2 {
            return Err(EvalError::Config(
                "demos.episodes must be >= 2 (one is held out for validation)".into(),
            ));
        }
        self.demos
            .expert
            .clone()
            .check()
            .map_err(|e| EvalError::Config(format!("demos.expert: {e}")))?;
        self.train
            .clone()
            .check()
            .map_err(|e| EvalError::Config(format!("train: {e}")))?;
        let ph = self.train.data.chunk_len;
        self.sweep.grid.check(ph)?;
        if self.sweep.episodes == 0 || self.sweep.block == 0 {
            return Err(EvalError::Config(
                "sweep.episodes and sweep.block must be >= 1".into(),
            ));
        }
        let mut r = self.sweep.rollout.clone();
        r.ah = 1;
        r.check(ph)
            .map_err(|e| EvalError::Config(format!("sweep.rollout: {e}")))?;
        self.sweep
            .selector
            .clone()
            .check()
            .map_err(|e| EvalError::Config(format!("sweep.selector: {e}")))?;
        if self.report.bins == 0 {
            return Err(EvalError::Config("report.bins must be >= 1".into()));
        }
        Ok(())
    }

    /// Artifact paths under `root` (the repository root by default).
    pub fn paths(&self, root: &Path) -> Paths {
        let d = fingerprint(&self.demos);
        let t = fingerprint(&(&self.demos, &self.train));
        let s = fingerprint(&(&self.demos, &self.train, &self.sweep));
        Paths {
            dataset: root.join("data").join(format!("expert-{d}.zarr")),
            run_dir: root.join("runs").join(format!("vqbet-{t}")),
            results: root.join("results").join(format!("{}-{s}", self.preset)),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn presets_are_valid_and_round_trip() {
        for name in ["quick", "smoke", "paper"] {
            let c = ReproduceConfig::preset(name).unwrap();
            c.check().unwrap();
            assert_eq!(ReproduceConfig::from_toml_str(&c.to_toml()).unwrap(), c);
        }
        assert!(ReproduceConfig::preset("full").is_err());
    }

    #[test]
    fn cache_keys_follow_the_stages_they_depend_on() {
        let a = ReproduceConfig::preset("quick").unwrap();
        let mut b = a.clone();
        b.sweep.episodes += 1;
        let (pa, pb) = (a.paths(Path::new("r")), b.paths(Path::new("r")));
        assert_eq!(pa.dataset, pb.dataset);
        assert_eq!(pa.run_dir, pb.run_dir);
        assert_ne!(pa.results, pb.results);
        let mut c = a.clone();
        c.demos.episodes += 1;
        let pc = c.paths(Path::new("r"));
        assert_ne!(pa.dataset, pc.dataset);
        assert_ne!(pa.run_dir, pc.run_dir);
        let mut d = a.clone();
        d.demos.expert.exec_noise += 1.0;
        assert_ne!(pa.dataset, d.paths(Path::new("r")).dataset);
    }

    #[test]
    fn unknown_and_bad_fields_are_named() {
        let c = ReproduceConfig::preset("quick").unwrap();
        let text = c.to_toml().replace("[demos]", "[demos]\nepisodez = 3");
        assert!(
            ReproduceConfig::from_toml_str(&text)
                .unwrap_err()
                .to_string()
                .contains("episodez")
        );
        let mut bad = c.clone();
        bad.sweep.grid.bins = vec![0];
        assert!(bad.check().unwrap_err().to_string().contains("grid.bins"));
        let mut bad = c.clone();
        bad.demos.expert.exec_noise = -2.0;
        let msg = bad.check().unwrap_err().to_string();
        assert!(
            msg.contains("demos.expert") && msg.contains("exec_noise"),
            "{msg}"
        );
    }
}
