//! Per-episode results and the stored record of a unit of work.
//!
//! A [`UnitRecord`] holds the episodes of one [`WorkUnit`]; it carries no wall-clock time so that a rerun,
//! a sharded run and a single run write byte-identical records. Their aggregation per configuration is
//! [`crate::protocol::summary`].

use serde::{Deserialize, Serialize};

use crate::rollouts::diversity::Diversity;
use crate::rollouts::noise_size::NoiseSize;
use crate::rollouts::spec::WorkUnit;
use crate::rollouts::store::Keyed;

/// What happened in one episode.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct EpisodeResult {
    /// Episode index within the evaluation (the env seed is `seed_start + episode`).
    pub episode: usize,
    /// The reset seed of the environment.
    pub env_seed: u64,
    /// Coverage exceeded 0.95 at some step (the episode ends then).
    pub success: bool,
    /// Environment steps taken.
    pub steps: usize,
    /// Largest coverage reached.
    pub max_coverage: f64,
    /// Coverage after the last step.
    pub final_coverage: f64,
    /// Decisions taken (policy queries).
    pub decisions: usize,
    /// Mean TVD̄ over the decisions that had one (`None` if none had).
    pub mean_tvd: Option<f64>,
    /// Mean σ over the decisions that had a TVD̄.
    pub mean_sigma: Option<f64>,
    /// Mean latent difference between consecutive decisions (`None` for a single decision).
    pub mean_latent_diff: Option<f64>,
    /// Size of the noise added to the executed actions, one offset per executed step (zero offsets at
    /// η = 0). `None` in stores written before it was recorded.
    #[serde(default)]
    pub noise_size: Option<NoiseSize>,
    /// Share of the decisions whose strong samples split into two modes
    /// ([`crate::rollouts::multimodality`]), when the rollout tested them.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub multimodal_share: Option<f64>,
    /// How far the decisions' strong samples spread ([`crate::rollouts::diversity`]); `None` in
    /// stores written before it was recorded, or without a decision.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub diversity: Option<Diversity>,
}

/// The stored result of one unit of work.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct UnitRecord {
    /// The unit's key ([`WorkUnit::key`]).
    pub key: String,
    /// The unit.
    pub unit: WorkUnit,
    /// Its episodes, in order.
    pub episodes: Vec<EpisodeResult>,
}

/// Plain means over a set of episodes (no intervals: [`crate::protocol::summary`] has those), as
/// `cargo xtask eval` prints them.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct EpisodesSummary {
    /// Episodes.
    pub episodes: usize,
    /// Successful episodes.
    pub successes: usize,
    /// `successes / episodes` (0 for no episodes).
    pub success_rate: f64,
    /// Mean of the per-episode max coverage.
    pub mean_max_coverage: f64,
    /// Mean of the final coverage.
    pub mean_final_coverage: f64,
    /// Mean episode length (steps).
    pub mean_steps: f64,
    /// Mean of the per-episode mean TVD̄ over the episodes that have one.
    pub mean_tvd: Option<f64>,
}

impl EpisodesSummary {
    /// The means of `results`.
    pub fn of(results: &[EpisodeResult]) -> Self {
        let n = results.len().max(1) as f64;
        let mean = |f: fn(&EpisodeResult) -> f64| results.iter().map(f).sum::<f64>() / n;
        let successes = results.iter().filter(|r| r.success).count();
        let tvds: Vec<f64> = results.iter().filter_map(|r| r.mean_tvd).collect();
        Self {
            episodes: results.len(),
            successes,
            success_rate: successes as f64 / n,
            mean_max_coverage: mean(|r| r.max_coverage),
            mean_final_coverage: mean(|r| r.final_coverage),
            mean_steps: mean(|r| r.steps as f64),
            mean_tvd: (!tvds.is_empty()).then(|| tvds.iter().sum::<f64>() / tvds.len() as f64),
        }
    }
}

impl Keyed for UnitRecord {
    fn key(&self) -> String {
        self.key.clone()
    }
}

/// What happened at one decision.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct DecisionTrace {
    /// Environment step of the decision.
    pub step: u32,
    /// Index of the chosen candidate.
    pub chosen: usize,
    /// The σ used.
    pub sigma: f64,
    /// TVD̄, when the selector estimated one.
    pub tvd: Option<f64>,
    /// ℓ2 distance between this and the previous decision's mean strong latent.
    pub latent_diff: Option<f64>,
}

/// Optional recordings of an episode (for traces, GIFs and the policy server).
#[derive(Clone, Debug, Default)]
pub struct Recording {
    /// One entry per decision.
    pub decisions: Vec<DecisionTrace>,
    /// Environment states `[agent_x, agent_y, block_x, block_y, angle]`, the reset state first.
    pub states: Vec<[f64; 5]>,
    /// Executed (noised) actions, one per step.
    pub actions: Vec<[f64; 2]>,
    /// The noise's offset on each executed action, one per step (pixels).
    pub noise_offsets: Vec<[f64; 2]>,
    /// The official noise multipliers drawn, in draw order (entry j is draw j).
    pub noise_draws: Vec<[f64; 2]>,
}
