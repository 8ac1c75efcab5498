//! Records aggregated per configuration: success % per seed, mean ± sample std over seeds, a pooled
//! bootstrap interval, and the averages of the per-decision statistics (TVD̄, σ, latent difference).

use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

use crate::protocol::stats::{bootstrap_ci, mean_sample_std};
use crate::rollouts::diversity::Diversity;
use crate::rollouts::records::{EpisodeResult, UnitRecord};
use crate::rollouts::spec::RunConfig;

/// Aggregate of every stored episode of one configuration.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ConfigSummary {
    /// The configuration.
    pub config: RunConfig,
    /// Success % per evaluation seed, in seed order.
    pub success_per_seed: Vec<f64>,
    /// Mean of `success_per_seed`.
    pub success_mean: f64,
    /// Sample std (ddof = 1, as the paper's ± values) of `success_per_seed`; NaN with a single seed.
    pub success_std: f64,
    /// 95 % bootstrap interval of the pooled success %.
    pub success_ci: (f64, f64),
    /// Episodes aggregated.
    pub episodes: usize,
    /// Mean of the per-episode max coverage.
    pub mean_max_coverage: f64,
    /// Mean episode length (steps).
    pub mean_steps: f64,
    /// Mean over episodes of the per-episode mean TVD̄ (episodes without one are skipped).
    pub mean_tvd: Option<f64>,
    /// Mean over episodes of the per-episode mean σ.
    pub mean_sigma: Option<f64>,
    /// Mean over episodes of the per-episode mean latent difference.
    pub mean_latent_diff: Option<f64>,
    /// Means over episodes of the per-episode diversity figures ([`crate::rollouts::diversity`];
    /// `None` when no episode recorded them).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub diversity: Option<Diversity>,
}

fn mean_of(xs: impl Iterator<Item = Option<f64>>) -> Option<f64> {
    let v: Vec<f64> = xs.flatten().collect();
    (!v.is_empty()).then(|| v.iter().sum::<f64>() / v.len() as f64)
}

/// Groups `records` by configuration (in the order configurations first appear) and summarises each.
pub fn summarise<'a>(
    records: impl IntoIterator<Item = &'a UnitRecord>,
    bootstrap_resamples: usize,
) -> Vec<ConfigSummary> {
    let mut order: Vec<String> = Vec::new();
    let mut groups: BTreeMap<String, (RunConfig, BTreeMap<u64, Vec<&EpisodeResult>>)> =
        BTreeMap::new();
    for r in records {
        let ck = r.unit.config.key();
        let entry = groups.entry(ck.clone()).or_insert_with(|| {
            order.push(ck);
            (r.unit.config, BTreeMap::new())
        });
        entry
            .1
            .entry(r.unit.seed)
            .or_default()
            .extend(r.episodes.iter());
    }
    order
        .iter()
        .map(|ck| {
            let (config, seeds) = &groups[ck];
            let mut per_seed = Vec::new();
            let mut outcomes = Vec::new();
            for eps in seeds.values() {
                let mut eps = eps.clone();
                eps.sort_by_key(|e| e.episode);
                let wins: Vec<bool> = eps.iter().map(|e| e.success).collect();
                per_seed.push(
                    100.0 * wins.iter().filter(|&&w| w).count() as f64 / wins.len().max(1) as f64,
                );
                outcomes.push(wins);
            }
            let all: Vec<&EpisodeResult> = seeds.values().flatten().copied().collect();
            let n = all.len().max(1) as f64;
            let (success_mean, success_std) = mean_sample_std(&per_seed);
            // The interval's resampling seed depends only on the configuration, not on run order.
            let ci_seed = ck.bytes().fold(0xcbf2_9ce4_8422_2325u64, |h, b| {
                (h ^ u64::from(b)).wrapping_mul(0x100_0000_01b3)
            });
            ConfigSummary {
                config: *config,
                success_per_seed: per_seed,
                success_mean,
                success_std,
                success_ci: bootstrap_ci(&outcomes, bootstrap_resamples, ci_seed),
                episodes: all.len(),
                mean_max_coverage: all.iter().map(|e| e.max_coverage).sum::<f64>() / n,
                mean_steps: all.iter().map(|e| e.steps as f64).sum::<f64>() / n,
                mean_tvd: mean_of(all.iter().map(|e| e.mean_tvd)),
                mean_sigma: mean_of(all.iter().map(|e| e.mean_sigma)),
                mean_latent_diff: mean_of(all.iter().map(|e| e.mean_latent_diff)),
                diversity: Diversity::mean_of(
                    &all.iter().filter_map(|e| e.diversity).collect::<Vec<_>>(),
                ),
            }
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rollouts::spec::{SelectorSpec, WorkUnit};

    fn ep(i: usize, success: bool, tvd: Option<f64>) -> EpisodeResult {
        EpisodeResult {
            episode: i,
            env_seed: 100_000 + i as u64,
            success,
            steps: if success { 100 } else { 300 },
            max_coverage: if success { 0.96 } else { 0.5 },
            final_coverage: 0.5,
            decisions: 10,
            mean_tvd: tvd,
            mean_sigma: tvd.map(f64::tanh),
            mean_latent_diff: None,
            noise_size: None,
            multimodal_share: None,
            diversity: None,
        }
    }

    #[test]
    fn summary_averages_seeds_and_skips_missing_statistics() {
        let config = RunConfig {
            ah: 1,
            noise: 0.0,
            selector: SelectorSpec::Bid,
            temperature: None,
        };
        let rec = |seed, eps: Vec<EpisodeResult>| {
            let unit = WorkUnit {
                config,
                seed,
                first_episode: 0,
                episodes: eps.len(),
            };
            UnitRecord {
                key: unit.key(),
                unit,
                episodes: eps,
            }
        };
        let records = [
            rec(0, vec![ep(0, true, Some(0.2)), ep(1, false, None)]),
            rec(1, vec![ep(0, true, Some(0.4)), ep(1, true, Some(0.6))]),
        ];
        let s = &summarise(&records, 200)[0];
        assert_eq!(s.success_per_seed, vec![50.0, 100.0]);
        assert_eq!(s.success_mean, 75.0);
        // Sample std (ddof = 1) of [50, 100]: sqrt(2 · 25² / 1) = 25·√2.
        assert!((s.success_std - 25.0 * 2f64.sqrt()).abs() < 1e-12);
        assert_eq!(s.episodes, 4);
        assert!((s.mean_tvd.unwrap() - 0.4).abs() < 1e-12);
        assert_eq!(s.mean_latent_diff, None);
    }
}
