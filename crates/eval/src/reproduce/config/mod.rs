//! The reproduction's configuration: one section per stage, checked once into a
//! [`ValidReproduceConfig`].
//!
//! Stages: demonstrations → training (strong + weak) → tuning sweep → selection → test sweep → report.
//! The demonstrations and checkpoints live at paths derived from a hash of the configuration they
//! depend on (demonstrations: `[demos]`; training: `[demos]` + `[train]`), the stores in a results folder
//! keyed by those plus `[protocol]` and `[eval]` ([`paths`]); so changing a setting redoes exactly the
//! stages it affects, and an unchanged rerun reuses everything. The tuning and test stages evaluate from
//! disjoint start states ([`crate::protocol::stages`]) into separate stores. The built-in presets are
//! in [`presets`] and, as files to copy and edit, in the repository's `configs/` folder.
//!
//! ```
//! use eval::reproduce::config::ReproduceConfig;
//! let quick = ReproduceConfig::preset("quick").unwrap();
//! let text = quick.to_toml();
//! assert_eq!(ReproduceConfig::from_toml_str(&text).unwrap(), quick);
//! let valid = quick.check().unwrap();
//! let paths = valid.paths(std::path::Path::new("."));
//! assert!(paths.dataset.to_string_lossy().contains("data/expert-"));
//! ```

mod check;
pub mod paths;
pub mod presets;
mod units;

pub use check::ValidReproduceConfig;

use serde::{Deserialize, Serialize};

use crate::error::Result;
use crate::protocol::stages::ProtocolParams;
use crate::rollouts::rollout::RolloutParams;
use crate::rollouts::spec::{RunConfig, SelectorSpec};

/// Demonstration stage.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DemosSpec {
    /// Episodes to generate.
    pub episodes: usize,
    /// Reset seed of the first episode (legacy diffusion_policy sampler).
    pub seed_start: u64,
    /// Keep drawing seeds until `episodes` demonstrations reach the goal (at most 4 × `episodes`
    /// seeds) instead of running exactly `episodes` seeds and dropping the failures; for a noisy
    /// expert that fails some.
    #[serde(default)]
    pub solved: bool,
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
/// every noise level; seeds and episodes come from `[protocol.tuning]`. The baselines are not tuned,
/// so they are not run on tuning start states.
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
    /// The finer noise axis of the success-vs-η figure.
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
    /// Another preset whose results, when they exist under the same root, the report shows side by
    /// side with these (`paper`: `"paper-fast-expert"`, the other regime).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub compare_with: Option<String>,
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

impl TuningSpec {
    /// The paper's grid (§4.3): AH ∈ {1, 3}, η ∈ {0, 1, 1.5}, s ∈ {1, 2, 3, 5}, b ∈ {5, 8, 12, 16},
    /// CQ ∈ {1, 2, 3, 4}.
    pub fn paper() -> Self {
        Self {
            ah: vec![1, 3],
            noise: crate::protocol::paper::NOISE_LEVELS.to_vec(),
            s: vec![1.0, 2.0, 3.0, 5.0],
            bins: vec![5, 8, 12, 16],
            window: vec![1, 2, 3, 4],
        }
    }

    /// The tuned configurations in canonical order: per AH and noise level, TV-BID over s × b, then
    /// (AH = 1 only, as in the paper) SW-BID over s × b × CQ.
    pub fn configs(&self) -> Vec<RunConfig> {
        let mut out = Vec::new();
        for &ah in &self.ah {
            for &noise in &self.noise {
                let mut push = |selector| {
                    out.push(RunConfig {
                        ah,
                        noise,
                        selector,
                        temperature: None,
                    })
                };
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
}

impl ReproduceConfig {
    /// Parses a TOML configuration (unknown keys are errors that name them); check it with
    /// [`ReproduceConfig::check`].
    pub fn from_toml_str(text: &str) -> Result<Self> {
        Ok(toml::from_str(text)?)
    }

    /// The configuration as TOML.
    pub fn to_toml(&self) -> String {
        toml::to_string(self).expect("configurations serialise to TOML")
    }

    /// The configuration as a file to copy and edit: a header saying how to run it and a comment line
    /// before each section, then [`ReproduceConfig::to_toml`] (what `--print-config` prints and what
    /// `configs/<preset>.toml` holds).
    pub fn to_documented_toml(&self) -> String {
        let mut out = format!(
            "# TV-BID reproduction, preset `{}`: copy this file, edit it, and run it with\n\
             #   cargo xtask reproduce-table1 --config FILE\n\
             # Unknown keys are errors. Artifacts are cached by the sections they depend on (README).\n",
            self.preset
        );
        for line in self.to_toml().lines() {
            if let Some(note) = SECTION_NOTES
                .iter()
                .find(|(h, _)| *h == line)
                .map(|(_, n)| n)
            {
                out.push_str(&format!("\n# {note}\n"));
            }
            out.push_str(line);
            out.push('\n');
        }
        out
    }
}

/// The comment `to_documented_toml` puts before a section header.
const SECTION_NOTES: &[(&str, &str)] = &[
    (
        "[demos]",
        "Expert demonstrations (with [demos.expert], the cache key of data/expert-<hash>.zarr).",
    ),
    (
        "[demos.expert]",
        "The planning expert (pusht_sim::expert::ExpertParams).",
    ),
    (
        "[train]",
        "VQ-BeT training (vqbet::Params; with [demos], the cache key of runs/vqbet-<hash>).",
    ),
    (
        "[protocol]",
        "Start states: reset seed base + k * stride + i for evaluation seed k, episode i.",
    ),
    (
        "[protocol.tuning]",
        "Tuning stage: where the TV-BID / SW-BID configurations are chosen.",
    ),
    (
        "[protocol.test]",
        "Test stage: the held-out start states Table 1 reports.",
    ),
    (
        "[eval]",
        "Rollouts of both stages (ah, the noise level and the start seed are set per unit).",
    ),
    (
        "[eval.rollout.noise.scheme]",
        "Action noise: kind = official (bid_lerobot) or ar1.",
    ),
    (
        "[eval.selector]",
        "Selector base parameters (bid::Params; s, bins and window are set per configuration).",
    ),
    ("[tuning]", "The tuning grid (paper §4.3)."),
    (
        "[test]",
        "Table 1's rows and noise levels, and the finer η axis of the success-vs-η figure.",
    ),
    ("[report]", "Report statistics and media."),
];

#[cfg(test)]
mod tests;
