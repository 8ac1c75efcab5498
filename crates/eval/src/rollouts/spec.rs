//! What a run is: the selector and its hyper-parameters, the action horizon and noise level, and the
//! keyed units of work (configuration, evaluation seed, block of episodes) a sweep is split into.
//!
//! [`RunConfig`] names a run; [`crate::rollouts::rollout::ValidRun`] is one checked against a policy's chunk length, ready to run
//! (its rollout settings and selector checked once, here, never in the episode loop). Each
//! (configuration, evaluation seed, block of episodes) is one [`WorkUnit`] with a stable key;
//! `--shard i/n` takes every unit whose index in the canonical order is ≡ i (mod n).
//!
//! ```
//! use eval::rollouts::spec::{RunConfig, SelectorSpec, Shard, units_of};
//! let configs = [1, 3].map(|ah| RunConfig { ah, noise: 1.0, selector: SelectorSpec::TvBid { s: 1.0, bins: 12 }, temperature: None });
//! let units = units_of(&configs, 3, 50, 10);
//! assert_eq!(units.len(), 2 * 3 * 5); // 2 configurations, 3 seeds, 5 blocks of 10 episodes
//! assert_eq!(units[0].key(), "ah=1/noise=1/tv-bid(s=1,b=12)/seed=0/episodes=0..10");
//! let shard = Shard::parse("0/4").unwrap();
//! assert_eq!(shard.select(&units).len(), 8);
//! ```

use serde::{Deserialize, Serialize};

use bid::{Selector, SelectorKind};

use crate::error::{EvalError, Result};

/// Which selector a run uses, with its swept hyper-parameters.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "selector", rename_all = "kebab-case", try_from = "RawSelector")]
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
    /// `bid::TemporalEnsemble`, m = 0.01). A baseline the paper omits.
    TemporalEnsemble,
    /// bid_lerobot's EMA sampler (`bid::Ema`, β = 0.25). A baseline the paper omits.
    Ema,
}

/// A selector as written, every parameter optional: serde's internally tagged enums accept unknown
/// keys beside a unit variant (`selector = "random"`), so the keys each selector takes are checked here.
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawSelector {
    selector: String,
    s: Option<f64>,
    bins: Option<usize>,
    window: Option<usize>,
}

impl TryFrom<RawSelector> for SelectorSpec {
    type Error = String;

    fn try_from(r: RawSelector) -> std::result::Result<Self, String> {
        fn need<T>(v: Option<T>, selector: &str, key: &str) -> std::result::Result<T, String> {
            v.ok_or_else(|| format!("selector = {selector:?} needs `{key}`"))
        }
        let sel = r.selector.as_str();
        let (spec, takes): (SelectorSpec, &[&str]) = match sel {
            "random" => (Self::Random, &[]),
            "coherence" => (Self::Coherence, &[]),
            "contrast" => (Self::Contrast, &[]),
            "bid" => (Self::Bid, &[]),
            "bid-reference" => (Self::BidReference, &[]),
            "temporal-ensemble" => (Self::TemporalEnsemble, &[]),
            "ema" => (Self::Ema, &[]),
            "tv-bid" => (
                Self::TvBid {
                    s: need(r.s, sel, "s")?,
                    bins: need(r.bins, sel, "bins")?,
                },
                &["s", "bins"],
            ),
            "sw-bid" => (
                Self::SwBid {
                    s: need(r.s, sel, "s")?,
                    bins: need(r.bins, sel, "bins")?,
                    window: need(r.window, sel, "window")?,
                },
                &["s", "bins", "window"],
            ),
            other => {
                return Err(format!(
                    "unknown selector {other:?}: expected random, coherence, contrast, bid, \
                     bid-reference, tv-bid, sw-bid, temporal-ensemble or ema"
                ));
            }
        };
        let given = [
            ("s", r.s.is_some()),
            ("bins", r.bins.is_some()),
            ("window", r.window.is_some()),
        ];
        match given.iter().find(|(k, set)| *set && !takes.contains(k)) {
            Some((k, _)) => Err(format!("`{k}` is not a parameter of selector = {sel:?}")),
            None => Ok(spec),
        }
    }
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
    /// The sampling temperature of both policies, when the run sets its own (otherwise the rollout
    /// settings' applies); e.g. vanilla at lerobot's T = 0.1 beside the official BID runs' 0.5.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub temperature: Option<f32>,
}

impl RunConfig {
    /// A stable, human-readable key, e.g. `ah=1/noise=1.5/tv-bid(s=1,b=12)` (`…/T=0.1` with its own
    /// temperature).
    pub fn key(&self) -> String {
        let mut key = format!(
            "ah={}/noise={}/{}",
            self.ah,
            self.noise,
            self.selector.label()
        );
        if let Some(t) = self.temperature {
            key.push_str(&format!("/T={t}"));
        }
        key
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

/// A selector specification checked once: builds a fresh selector per episode without checking again.
#[derive(Clone, Debug, PartialEq)]
pub struct ValidSelector {
    kind: SelectorKind,
    params: bid::ValidParams,
    ah: usize,
}

impl ValidSelector {
    /// Checks `spec` at action horizon `ah` on the base parameters `base` (whose `s`, `bins` and
    /// `window` the spec overrides); errors name the parameter at fault.
    pub fn new(spec: &SelectorSpec, base: &bid::Params, ah: usize) -> Result<Self> {
        let mut p = base.clone();
        match *spec {
            SelectorSpec::TvBid { s, bins } => {
                p.s = s;
                p.bins = bins;
            }
            SelectorSpec::SwBid { s, bins, window } => {
                p.s = s;
                p.bins = bins;
                p.window = window;
            }
            _ => {}
        }
        let params = p.check()?;
        let kind = SelectorKind::from_name(spec.name())?;
        // Building once checks what depends on AH (SW-BID and temporal ensembling: AH = 1 only).
        kind.build(&params, ah)
            .map_err(|e| EvalError::invalid(format!("selector {}", spec.label()), e.to_string()))?;
        Ok(Self { kind, params, ah })
    }

    /// A fresh selector (start of an episode or session).
    pub fn build(&self) -> Box<dyn Selector> {
        self.kind
            .build(&self.params, self.ah)
            .expect("built once when checked")
    }

    /// How the selector smooths the executed actions across decisions, if at all.
    pub fn smoothing(&self) -> bid::Smoothing {
        self.kind.smoothing()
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
        let err = |m: &str| {
            EvalError::invalid(
                "shard",
                format!("{s:?}: {m} (expected i/n with 0 <= i < n)"),
            )
        };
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
    fn selectors_refuse_parameters_they_do_not_take() {
        let parse = |t: &str| serde_json::from_str::<SelectorSpec>(t).map_err(|e| e.to_string());
        for spec in [
            SelectorSpec::Random,
            SelectorSpec::BidReference,
            SelectorSpec::TvBid { s: 3.0, bins: 8 },
            SelectorSpec::SwBid {
                s: 1.0,
                bins: 12,
                window: 4,
            },
            SelectorSpec::Ema,
        ] {
            assert_eq!(parse(&serde_json::to_string(&spec).unwrap()).unwrap(), spec);
        }
        for (text, named) in [
            (r#"{"selector": "random", "bnis": 12}"#, "bnis"),
            (r#"{"selector": "random", "bins": 12}"#, "bins"),
            (
                r#"{"selector": "tv-bid", "s": 1.0, "bins": 12, "window": 2}"#,
                "window",
            ),
            (r#"{"selector": "tv-bid", "s": 1.0}"#, "bins"),
            (r#"{"selector": "tvbid"}"#, "tvbid"),
        ] {
            let e = parse(text).unwrap_err();
            assert!(e.contains(named), "{text}: {e}");
        }
    }

    fn configs() -> Vec<RunConfig> {
        let mut out = Vec::new();
        for ah in [1, 3] {
            for noise in [0.0, 1.5] {
                for selector in [SelectorSpec::Bid, SelectorSpec::TvBid { s: 1.0, bins: 12 }] {
                    out.push(RunConfig {
                        ah,
                        noise,
                        selector,
                        temperature: None,
                    });
                }
            }
        }
        out
    }

    #[test]
    fn keys_are_unique_and_shards_partition_the_work() {
        let units = units_of(&configs(), 3, 7, 3);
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
        let units = units_of(&configs(), 3, 7, 3);
        let blocks: Vec<(usize, usize)> = units
            .iter()
            .filter(|u| u.config == configs()[0] && u.seed == 0)
            .map(|u| (u.first_episode, u.episodes))
            .collect();
        assert_eq!(blocks, vec![(0, 3), (3, 3), (6, 1)]);
    }

    #[test]
    fn bad_shards_name_the_field() {
        assert!(Shard::parse("4/4").is_err());
        let e = Shard::parse("x/4").unwrap_err().to_string();
        assert!(e.starts_with("shard:") && e.contains("index"), "{e}");
    }
}
