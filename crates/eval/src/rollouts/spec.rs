//! The sweep grid of paper §4.3 and its deterministic split into keyed units of work.
//!
//! For every action horizon AH and noise level η the grid holds the baselines (vanilla, coherence-only,
//! contrast-only, BID with the paper's uniform mix, the official BID algorithm), TV-BID over
//! s × b, and (AH = 1 only, as in the paper) sliding-window BID over s × b × CQ. Each (config, evaluation
//! seed, block of episodes) is one [`WorkUnit`] with a stable key; `--shard i/n` takes every unit whose
//! index in the canonical order is ≡ i (mod n).
//!
//! ```
//! use eval::rollouts::spec::{Grid, Shard};
//! let grid = Grid::paper();
//! let units = grid.units(50, 10);
//! // (5 + 16 + 64) configs at AH = 1 and (5 + 16) at AH = 3, for 3 noise levels, 3 seeds, 5 blocks.
//! assert_eq!(units.len(), (85 + 21) * 3 * 3 * 5);
//! let shard = Shard::parse("0/4").unwrap();
//! assert!(shard.select(&units).len() * 4 >= units.len());
//! ```

use serde::{Deserialize, Serialize};

use crate::error::{EvalError, Result};

/// Which selector a run uses, with its swept hyper-parameters.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "selector", rename_all = "kebab-case")]
pub enum SelectorSpec {
    /// Vanilla: execute the first sample.
    Random,
    /// Backward coherence only.
    Coherence,
    /// Forward contrast only.
    Contrast,
    /// BID with the paper's uniform mix σ = 0.5.
    Bid,
    /// The official bid_lerobot algorithm (coherence filter, then k-NN contrast).
    BidReference,
    /// TV-BID: σ = tanh(s · TVD̄) from the pairwise estimator on a b × b grid.
    TvBid {
        /// Sharpness s.
        s: f64,
        /// Histogram resolution b.
        bins: usize,
    },
    /// Sliding-window BID: σ from the window estimator over CQ past decisions.
    SwBid {
        /// Sharpness s.
        s: f64,
        /// Histogram resolution b.
        bins: usize,
        /// Window length CQ.
        window: usize,
    },
    /// ACT-style temporal ensembling of the last PH chunks' predictions for the current step (AH = 1;
    /// `bid::TemporalEnsemble`, m = 0.01). A baseline the paper omits (issue 12).
    TemporalEnsemble,
    /// bid_lerobot's EMA sampler (`bid::Ema`, β = 0.25). A baseline the paper omits (issue 12).
    Ema,
}

impl SelectorSpec {
    /// The `bid` crate's selector name.
    pub fn name(&self) -> &'static str {
        match self {
            Self::Random => "random",
            Self::Coherence => "coherence",
            Self::Contrast => "contrast",
            Self::Bid => "bid",
            Self::BidReference => "bid-reference",
            Self::TvBid { .. } => "tv-bid",
            Self::SwBid { .. } => "sw-bid",
            Self::TemporalEnsemble => "temporal-ensemble",
            Self::Ema => "ema",
        }
    }

    /// A short, unique label, e.g. `tv-bid(s=1,b=12)`.
    pub fn label(&self) -> String {
        match self {
            Self::TvBid { s, bins } => format!("tv-bid(s={s},b={bins})"),
            Self::SwBid { s, bins, window } => format!("sw-bid(s={s},b={bins},cq={window})"),
            other => other.name().to_string(),
        }
    }

    /// Whether the selector needs the weak policy's samples.
    pub fn needs_weak(&self) -> bool {
        !matches!(
            self,
            Self::Random | Self::Coherence | Self::TemporalEnsemble | Self::Ema
        )
    }
}

/// One evaluated configuration: action horizon, noise level and selector.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct RunConfig {
    /// Action horizon AH.
    pub ah: usize,
    /// Noise level η.
    pub noise: f64,
    /// The selector.
    pub selector: SelectorSpec,
}

impl RunConfig {
    /// A stable, human-readable key, e.g. `ah=1/noise=1.5/tv-bid(s=1,b=12)`.
    pub fn key(&self) -> String {
        format!(
            "ah={}/noise={}/{}",
            self.ah,
            self.noise,
            self.selector.label()
        )
    }
}

/// One unit of work: a configuration, an evaluation seed and a block of consecutive episodes.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct WorkUnit {
    /// The configuration.
    pub config: RunConfig,
    /// Evaluation seed index (drives sampling and noise).
    pub seed: u64,
    /// First episode index of the block.
    pub first_episode: usize,
    /// Number of episodes in the block.
    pub episodes: usize,
}

impl WorkUnit {
    /// The unit's store key.
    pub fn key(&self) -> String {
        format!(
            "{}/seed={}/episodes={}..{}",
            self.config.key(),
            self.seed,
            self.first_episode,
            self.first_episode + self.episodes
        )
    }
}

/// The swept values.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Grid {
    /// Action horizons.
    pub ah: Vec<usize>,
    /// Noise levels η.
    pub noise: Vec<f64>,
    /// TVD sharpness values s.
    pub s: Vec<f64>,
    /// Histogram resolutions b.
    pub bins: Vec<usize>,
    /// Sliding-window lengths CQ (used at AH = 1 only).
    pub window: Vec<usize>,
    /// Number of evaluation seeds.
    pub seeds: u64,
}

impl Grid {
    /// The paper's grid (§4.3): AH ∈ {1, 3}, η ∈ {0, 1, 1.5}, s ∈ {1, 2, 3, 5}, b ∈ {5, 8, 12, 16},
    /// CQ ∈ {1, 2, 3, 4}, three seeds.
    pub fn paper() -> Self {
        Self {
            ah: vec![1, 3],
            noise: vec![0.0, 1.0, 1.5],
            s: vec![1.0, 2.0, 3.0, 5.0],
            bins: vec![5, 8, 12, 16],
            window: vec![1, 2, 3, 4],
            seeds: 3,
        }
    }

    /// Checks the grid; the message names the offending field.
    pub fn check(&self, ph: usize) -> Result<()> {
        let bad = |m: String| Err(EvalError::Config(m));
        if self.ah.is_empty() || self.noise.is_empty() || self.seeds == 0 {
            return bad("grid.ah, grid.noise and grid.seeds must be non-empty".into());
        }
        if let Some(a) = self.ah.iter().find(|&&a| a == 0 || a > ph) {
            return bad(format!("grid.ah value {a} outside 1..={ph}"));
        }
        if let Some(n) = self.noise.iter().find(|n| !n.is_finite() || **n < 0.0) {
            return bad(format!("grid.noise value {n} must be finite and >= 0"));
        }
        if let Some(s) = self.s.iter().find(|s| !s.is_finite() || **s <= 0.0) {
            return bad(format!("grid.s value {s} must be finite and > 0"));
        }
        if let Some(b) = self.bins.iter().find(|&&b| b == 0) {
            return bad(format!("grid.bins value {b} must be >= 1"));
        }
        if let Some(w) = self.window.iter().find(|&&w| w == 0) {
            return bad(format!("grid.window value {w} must be >= 1"));
        }
        Ok(())
    }

    /// All configurations in canonical order.
    pub fn configs(&self) -> Vec<RunConfig> {
        let mut out = Vec::new();
        for &ah in &self.ah {
            for &noise in &self.noise {
                let mut push = |selector| {
                    out.push(RunConfig {
                        ah,
                        noise,
                        selector,
                    })
                };
                for sel in [
                    SelectorSpec::Random,
                    SelectorSpec::Coherence,
                    SelectorSpec::Contrast,
                    SelectorSpec::Bid,
                    SelectorSpec::BidReference,
                ] {
                    push(sel);
                }
                for &s in &self.s {
                    for &bins in &self.bins {
                        push(SelectorSpec::TvBid { s, bins });
                    }
                }
                if ah == 1 {
                    for &s in &self.s {
                        for &bins in &self.bins {
                            for &window in &self.window {
                                push(SelectorSpec::SwBid { s, bins, window });
                            }
                        }
                    }
                }
            }
        }
        out
    }

    /// All units of work for `episodes` episodes per seed, in blocks of `block` episodes.
    pub fn units(&self, episodes: usize, block: usize) -> Vec<WorkUnit> {
        units_of(&self.configs(), self.seeds, episodes, block)
    }
}

/// The units of `configs` (in that order) for seeds `0..seeds` and `episodes` episodes per seed, in
/// blocks of `block` episodes.
pub fn units_of(configs: &[RunConfig], seeds: u64, episodes: usize, block: usize) -> Vec<WorkUnit> {
    let block = block.max(1);
    let mut out = Vec::new();
    for &config in configs {
        for seed in 0..seeds {
            let mut first = 0;
            while first < episodes {
                let n = block.min(episodes - first);
                out.push(WorkUnit {
                    config,
                    seed,
                    first_episode: first,
                    episodes: n,
                });
                first += n;
            }
        }
    }
    out
}

/// A deterministic slice `index / count` of the work, for job arrays.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct Shard {
    /// This shard's index, `0 <= index < count`.
    pub index: usize,
    /// Number of shards.
    pub count: usize,
}

impl Shard {
    /// The whole work.
    pub const ALL: Shard = Shard { index: 0, count: 1 };

    /// Parses `i/n` (e.g. `0/4`); the message names the bad part.
    pub fn parse(s: &str) -> Result<Self> {
        let err =
            |m: &str| EvalError::Config(format!("shard {s:?}: {m} (expected i/n with 0 <= i < n)"));
        let (i, n) = s.split_once('/').ok_or_else(|| err("missing '/'"))?;
        let index: usize = i.trim().parse().map_err(|_| err("index is not a number"))?;
        let count: usize = n.trim().parse().map_err(|_| err("count is not a number"))?;
        if count == 0 || index >= count {
            return Err(err("index out of range"));
        }
        Ok(Self { index, count })
    }

    /// The units of this shard: those whose position in `units` is ≡ `index` (mod `count`).
    pub fn select(&self, units: &[WorkUnit]) -> Vec<WorkUnit> {
        units
            .iter()
            .enumerate()
            .filter(|(k, _)| k % self.count == self.index)
            .map(|(_, u)| *u)
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::collections::BTreeSet;

    #[test]
    fn keys_are_unique_and_shards_partition_the_work() {
        let units = Grid::paper().units(7, 3);
        let keys: BTreeSet<String> = units.iter().map(WorkUnit::key).collect();
        assert_eq!(keys.len(), units.len());
        let mut seen = BTreeSet::new();
        for i in 0..5 {
            for u in (Shard { index: i, count: 5 }).select(&units) {
                assert!(seen.insert(u.key()), "unit in two shards");
            }
        }
        assert_eq!(seen, keys);
    }

    #[test]
    fn blocks_cover_every_episode_once() {
        let units = Grid::paper().units(7, 3);
        let blocks: Vec<(usize, usize)> = units
            .iter()
            .filter(|u| {
                u.config.selector == SelectorSpec::Bid
                    && u.seed == 0
                    && u.config.ah == 1
                    && u.config.noise == 0.0
            })
            .map(|u| (u.first_episode, u.episodes))
            .collect();
        assert_eq!(blocks, vec![(0, 3), (3, 3), (6, 1)]);
    }

    #[test]
    fn bad_input_names_the_field() {
        assert!(Shard::parse("4/4").is_err());
        assert!(
            Shard::parse("x/4")
                .unwrap_err()
                .to_string()
                .contains("index")
        );
        let mut g = Grid::paper();
        g.ah = vec![6];
        assert!(g.check(5).unwrap_err().to_string().contains("grid.ah"));
    }
}
