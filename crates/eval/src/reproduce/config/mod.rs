//! The reproduction's configuration, presets and artifact cache keys.
//!
//! Stages (issue 12): demonstrations → training (strong + weak) → tuning sweep → selection → test sweep →
//! report. The demonstrations and checkpoints live at paths derived from a hash of the configuration they
//! depend on (demonstrations: `[demos]`; training: `[demos]` + `[train]`), the stores in a results folder
//! keyed by those plus `[protocol]` and `[eval]`; so changing a setting redoes exactly the stages it
//! affects, and an unchanged rerun reuses everything. The tuning and test stages evaluate from disjoint
//! start states ([`crate::protocol::stages`]) into separate stores.
//!
//! ```
//! use eval::reproduce::config::ReproduceConfig;
//! let quick = ReproduceConfig::preset("quick").unwrap();
//! let text = quick.to_toml();
//! assert_eq!(ReproduceConfig::from_toml_str(&text).unwrap(), quick);
//! let paths = quick.paths(std::path::Path::new("."));
//! assert!(paths.dataset.to_string_lossy().contains("data/expert-"));
//! ```

use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

use crate::error::{EvalError, Result};
use crate::protocol::claims::PAPER_TV_BID;
use crate::protocol::selection::{Family, Selection};
use crate::protocol::stages::{Protocol, ProtocolParams, Stage};
use crate::rollouts::rollout::RolloutParams;
use crate::rollouts::spec::{Grid, RunConfig, SelectorSpec, Shard, WorkUnit, units_of};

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

/// Settings shared by both sweep stages.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EvalSpec {
    /// Episodes per stored unit (the most an interruption can lose).
    pub block: usize,
    /// Rollout settings; `ah`, the noise level and `env_seed_start` are set per unit (the last from
    /// `[protocol]`).
    pub rollout: RolloutParams,
    /// Selector settings; `s`, `bins` and `window` are set per configuration.
    pub selector: bid::Params,
}

/// The tuning grid (paper §4.3): TV-BID over s × b at every AH, SW-BID over s × b × CQ at AH = 1, at
/// every noise level; seeds and episodes come from `[protocol.tuning]`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TuningSpec {
    /// Action horizons.
    pub ah: Vec<usize>,
    /// Noise levels the selection averages over.
    pub noise: Vec<f64>,
    /// Sharpness values s.
    pub s: Vec<f64>,
    /// Histogram resolutions b.
    pub bins: Vec<usize>,
    /// Window lengths CQ (SW-BID, AH = 1).
    pub window: Vec<usize>,
}

/// The test stage: Table 1's rows at its noise levels, and the finer η axis; seeds and episodes come
/// from `[protocol.test]`. Cells where both coincide are run once.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TestSpec {
    /// Action horizons.
    pub ah: Vec<usize>,
    /// Table 1's noise levels.
    pub noise: Vec<f64>,
    /// Whether the tuned TV-BID and (AH = 1) SW-BID configurations are rows (of Table 1 and the η axis).
    pub tuned: bool,
    /// The finer noise axis of the success-vs-η figure (issue 12 §4).
    pub eta: Vec<f64>,
    /// Table 1's fixed rows (temporal ensembling runs at AH = 1 only).
    pub rows: Vec<SelectorSpec>,
    /// The fixed rows of the η axis.
    pub eta_rows: Vec<SelectorSpec>,
}

/// Report settings.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ReportSpec {
    /// Histogram resolution of Table 2 and of Figure 1's CQ lines.
    pub bins: usize,
    /// Bootstrap resamples of the per-cell 95 % intervals.
    pub bootstrap: usize,
    /// Bootstrap resamples of the paired intervals of the claims.
    pub paired_bootstrap: usize,
    /// Rollout GIFs to embed (vanilla and tuned TV-BID at the highest noise).
    pub gifs: usize,
    /// Whether the numbers mean anything (false for `smoke`: said loudly in the report).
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
    /// Start states, seeds and episodes of both stages.
    pub protocol: ProtocolParams,
    /// Rollout and selector settings of both stages.
    pub eval: EvalSpec,
    /// The tuning grid.
    pub tuning: TuningSpec,
    /// The test rows.
    pub test: TestSpec,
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
}

/// FNV-1a 64 of a value's JSON form, as 12 hex digits: a cache key.
pub fn fingerprint<T: Serialize>(value: &T) -> String {
    let json = serde_json::to_vec(value).expect("configurations serialise");
    let h = json.iter().fold(0xcbf2_9ce4_8422_2325u64, |h, &b| {
        (h ^ u64::from(b)).wrapping_mul(0x100_0000_01b3)
    });
    format!("{:012x}", h >> 16)
}

/// The expert of every preset: defaults plus 4 px of execution noise (recorded actions stay clean),
/// which raised the `cpu` VQ-BeT's vanilla success from 60 % to 82 % (crates/vqbet/README.md).
fn demo_expert() -> pusht_sim::expert::ExpertParams {
    pusht_sim::expert::ExpertParams {
        exec_noise: 4.0,
        ..Default::default()
    }
}

/// Table 1's fixed rows (issue 12): the baselines, the paper's fixed TV-BID, and the two baselines the
/// paper omits.
fn table1_rows() -> Vec<SelectorSpec> {
    vec![
        SelectorSpec::Random,
        SelectorSpec::Coherence,
        SelectorSpec::Contrast,
        SelectorSpec::Bid,
        SelectorSpec::BidReference,
        PAPER_TV_BID,
        SelectorSpec::TemporalEnsemble,
        SelectorSpec::Ema,
    ]
}

/// The η axis' fixed rows: vanilla and both BID variants (the tuned rows join when `tuned`).
fn eta_rows() -> Vec<SelectorSpec> {
    vec![
        SelectorSpec::Random,
        SelectorSpec::Bid,
        SelectorSpec::BidReference,
    ]
}

/// The paper's noise levels (Table 1) and the finer axis of issue 12 §4.
const TABLE1_NOISE: [f64; 3] = [0.0, 1.0, 1.5];
const ETA_AXIS: [f64; 6] = [0.0, 0.25, 0.5, 0.75, 1.0, 1.5];

/// Training steps (phase 1, phase 2) of `quick`: the `cpu` recipe's full phase 1 (the codebook; ≈ 1 min,
/// and fewer steps cost closed-loop success: 1000 steps gave 16 % vanilla) and a shorter phase 2 (its
/// cosine schedule ends with it), sized to the preset's 15-minute budget on 2 cores (issue 12 §5).
pub const QUICK_TRAIN_STEPS: (usize, usize) = (3000, 8000);

impl ReproduceConfig {
    /// `quick` (the default: a small real reproduction, 3 × 100 test episodes per cell), `smoke` (the
    /// tests' and the SLURM self-test's tiny preset, seconds; numbers not meaningful) or `paper` (issue
    /// 12's protocol: the full paper grid on 3 × 50 tuning episodes, 3 × 200 test episodes per cell).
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

    /// Tiny everywhere: a few demonstrations, 40 + 40 training steps, 2 seeds × 2 episodes of 30 steps.
    fn smoke() -> Self {
        let mut train = vqbet::Params::tiny();
        train.phase1.steps = 40;
        train.phase2.steps = 40;
        let stage = |base, episodes| crate::protocol::stages::StageParams {
            base,
            seeds: 2,
            episodes,
        };
        let rows = table1_rows();
        Self {
            preset: "smoke".into(),
            demos: DemosSpec {
                episodes: 6,
                seed_start: 0,
                expert: demo_expert(),
            },
            train,
            protocol: ProtocolParams {
                stride: 200,
                tuning: stage(200_000, 2),
                test: stage(100_000, 2),
            },
            eval: EvalSpec {
                block: 2,
                rollout: RolloutParams {
                    n_samples: 4,
                    n_weak: 4,
                    max_steps: 30,
                    ..RolloutParams::default()
                },
                selector: bid::Params::default(),
            },
            tuning: TuningSpec {
                ah: vec![1, 3],
                noise: vec![0.0, 1.0],
                s: vec![1.0, 5.0],
                bins: vec![12],
                window: vec![2],
            },
            test: TestSpec {
                ah: vec![1, 3],
                noise: vec![0.0, 1.0],
                tuned: true,
                eta: vec![0.0, 0.5, 1.0],
                rows,
                eta_rows: eta_rows(),
            },
            report: ReportSpec {
                bins: 12,
                bootstrap: 100,
                paired_bootstrap: 200,
                gifs: 1,
                meaningful: false,
            },
        }
    }

    /// The default: 200 demonstrations, the `cpu` VQ-BeT ([`QUICK_TRAIN_STEPS`]), a small tuning grid on
    /// 3 × 20 tuning episodes, every row on 3 × 100 test episodes at the paper's noise levels (the finer
    /// η axis is `paper`'s).
    fn quick() -> Self {
        let mut train = vqbet::Params::cpu();
        (train.phase1.steps, train.phase2.steps) = QUICK_TRAIN_STEPS;
        let mut protocol = ProtocolParams::default();
        protocol.tuning.episodes = 20;
        protocol.test.episodes = 100;
        Self {
            preset: "quick".into(),
            demos: DemosSpec {
                episodes: 200,
                seed_start: 0,
                expert: demo_expert(),
            },
            train,
            protocol,
            eval: EvalSpec {
                block: 10,
                rollout: RolloutParams::default(),
                selector: bid::Params::default(),
            },
            tuning: TuningSpec {
                ah: vec![1, 3],
                noise: TABLE1_NOISE.to_vec(),
                s: vec![1.0, 3.0],
                bins: vec![8, 12],
                window: vec![2, 4],
            },
            test: TestSpec {
                ah: vec![1, 3],
                noise: TABLE1_NOISE.to_vec(),
                tuned: true,
                eta: TABLE1_NOISE.to_vec(),
                rows: table1_rows(),
                eta_rows: eta_rows(),
            },
            report: ReportSpec {
                bins: 12,
                bootstrap: 1000,
                paired_bootstrap: 5000,
                gifs: 2,
                meaningful: true,
            },
        }
    }

    /// Issue 12's protocol: the paper grid (§4.3) on 3 × 50 tuning episodes, 3 × 200 test episodes.
    fn paper() -> Self {
        let g = Grid::paper();
        Self {
            preset: "paper".into(),
            demos: DemosSpec {
                episodes: 200,
                seed_start: 0,
                expert: demo_expert(),
            },
            train: vqbet::Params::cpu(),
            protocol: ProtocolParams::default(),
            eval: EvalSpec {
                block: 10,
                rollout: RolloutParams::default(),
                selector: bid::Params::default(),
            },
            tuning: TuningSpec {
                ah: g.ah,
                noise: g.noise,
                s: g.s,
                bins: g.bins,
                window: g.window,
            },
            test: TestSpec {
                ah: vec![1, 3],
                noise: TABLE1_NOISE.to_vec(),
                tuned: true,
                eta: ETA_AXIS.to_vec(),
                rows: table1_rows(),
                eta_rows: eta_rows(),
            },
            report: ReportSpec {
                bins: 12,
                bootstrap: 2000,
                paired_bootstrap: 10_000,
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

    /// The checked protocol.
    pub fn protocol(&self) -> Result<Protocol> {
        self.protocol.check()
    }

    /// Checks every stage's settings; errors name the field.
    pub fn check(&self) -> Result<()> {
        let bad = |m: String| Err(EvalError::Config(m));
        if self.demos.episodes < 2 {
            return bad("demos.episodes must be >= 2 (one is held out for validation)".into());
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
        self.protocol.check()?;
        let ph = self.train.data.chunk_len;
        self.tuning_grid()
            .check(ph)
            .map_err(|e| EvalError::Config(format!("tuning: {e}")))?;
        if self.eval.block == 0 {
            return bad("eval.block must be >= 1".into());
        }
        let mut r = self.eval.rollout.clone();
        r.ah = 1;
        r.check(ph)
            .map_err(|e| EvalError::Config(format!("eval.rollout: {e}")))?;
        self.eval
            .selector
            .clone()
            .check()
            .map_err(|e| EvalError::Config(format!("eval.selector: {e}")))?;
        let t = &self.test;
        if t.ah.is_empty() || t.noise.is_empty() || t.rows.is_empty() {
            return bad("test.ah, test.noise and test.rows must be non-empty".into());
        }
        if let Some(a) = t.ah.iter().find(|&&a| a == 0 || a > ph) {
            return bad(format!("test.ah value {a} outside 1..={ph}"));
        }
        if let Some(n) = t
            .noise
            .iter()
            .chain(&t.eta)
            .find(|n| !n.is_finite() || **n < 0.0)
        {
            return bad(format!(
                "test.noise / test.eta value {n} must be finite and >= 0"
            ));
        }
        if t.tuned {
            if let Some(a) = t.ah.iter().find(|a| !self.tuning.ah.contains(a)) {
                return bad(format!(
                    "test.ah value {a} has no tuning (tuning.ah = {:?}); add it there or set test.tuned = false",
                    self.tuning.ah
                ));
            }
            if self.tuning.s.is_empty() || self.tuning.bins.is_empty() {
                return bad("test.tuned needs non-empty tuning.s and tuning.bins".into());
            }
        }
        if self.report.bins == 0 {
            return bad("report.bins must be >= 1".into());
        }
        if self.report.paired_bootstrap == 0 {
            return bad("report.paired_bootstrap must be >= 1".into());
        }
        Ok(())
    }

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

    /// The tuning grid as a [`Grid`] (seeds from `[protocol.tuning]`).
    pub fn tuning_grid(&self) -> Grid {
        Grid {
            ah: self.tuning.ah.clone(),
            noise: self.tuning.noise.clone(),
            s: self.tuning.s.clone(),
            bins: self.tuning.bins.clone(),
            window: self.tuning.window.clone(),
            seeds: self.protocol.tuning.seeds,
        }
    }

    /// The tuning units in canonical order: the TV-BID and SW-BID configurations of the grid (the
    /// baselines are not tuned, so they are not run on tuning start states).
    pub fn tuning_units(&self) -> Vec<WorkUnit> {
        let configs: Vec<RunConfig> = self
            .tuning_grid()
            .configs()
            .into_iter()
            .filter(|c| Family::TvBid.contains(&c.selector) || Family::SwBid.contains(&c.selector))
            .collect();
        units_of(
            &configs,
            self.protocol.tuning.seeds,
            self.protocol.tuning.episodes as usize,
            self.eval.block,
        )
    }

    /// The test configurations in canonical order (per AH, per noise level ascending: Table 1's fixed
    /// rows, the η axis' fixed rows, then the tuned rows), each once. `selections`: the tuned
    /// configurations ([`crate::protocol::selection::select_all`]); `None` gives the rows that do not depend on
    /// tuning (what a `--shard` run evaluates before the tuning stage is complete).
    pub fn test_configs(&self, selections: Option<&[Selection]>) -> Vec<RunConfig> {
        let t = &self.test;
        let mut levels: Vec<f64> = t.noise.iter().chain(&t.eta).copied().collect();
        levels.sort_by(f64::total_cmp);
        levels.dedup();
        let mut out: Vec<RunConfig> = Vec::new();
        for &ah in &t.ah {
            for &noise in &levels {
                let mut specs: Vec<SelectorSpec> = Vec::new();
                if t.noise.contains(&noise) {
                    specs.extend(&t.rows);
                }
                if t.eta.contains(&noise) {
                    specs.extend(&t.eta_rows);
                }
                if t.tuned {
                    for family in [Family::TvBid, Family::SwBid] {
                        specs.extend(
                            selections
                                .unwrap_or(&[])
                                .iter()
                                .filter(|s| s.ah == ah && s.family == family)
                                .map(|s| s.spec),
                        );
                    }
                }
                for selector in specs {
                    // ACT's temporal ensembling is defined for AH = 1 only.
                    if selector == SelectorSpec::TemporalEnsemble && ah != 1 {
                        continue;
                    }
                    let c = RunConfig {
                        ah,
                        noise,
                        selector,
                    };
                    if !out.iter().any(|o| o.key() == c.key()) {
                        out.push(c);
                    }
                }
            }
        }
        out
    }

    /// The test units of [`ReproduceConfig::test_configs`].
    pub fn test_units(&self, selections: Option<&[Selection]>) -> Vec<WorkUnit> {
        units_of(
            &self.test_configs(selections),
            self.protocol.test.seeds,
            self.protocol.test.episodes as usize,
            self.eval.block,
        )
    }

    /// Whether `config` is a Table 1 cell (its noise level is one of `test.noise`), not only a point of
    /// the η axis.
    pub fn in_table1(&self, config: &RunConfig) -> bool {
        self.test.noise.contains(&config.noise)
    }

    /// The rollout settings of `unit` in `stage`: AH and noise level of its configuration, start states
    /// of its evaluation seed ([`Protocol::env_seed_start`]).
    pub fn rollout_for(
        &self,
        protocol: &Protocol,
        stage: Stage,
        unit: &WorkUnit,
    ) -> Result<RolloutParams> {
        let mut r = self.eval.rollout.clone();
        r.ah = unit.config.ah;
        r.noise.level = unit.config.noise;
        r.env_seed_start = protocol.env_seed_start(stage, unit.seed).ok_or_else(|| {
            EvalError::Config(format!(
                "{}: seed {} is not a {} seed of the protocol",
                unit.key(),
                unit.seed,
                stage.as_str()
            ))
        })?;
        Ok(r)
    }
}

#[cfg(test)]
mod tests;
