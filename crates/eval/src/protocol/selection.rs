//! The paper's selection rule, on tuning episodes only: per loop mode, the configuration with the best
//! success averaged over the noise levels.
//!
//! Paper §5 reports, per loop mode (AH), *one* TV-BID configuration "with the best average performance"
//! (§5.2: s = 1.0, b = 12 in both modes) and, at AH = 1, one SW-BID configuration. Picking the best of 16
//! or 64 configurations per {AH, η} cell on the episodes one then reports inflates the reported rate by
//! about 1.8 standard errors for configurations of equal merit; so the pick is made here on the
//! *tuning* stage ([`crate::protocol::stages`]) and reported on the test stage.
//!
//! The separation is enforced by types: [`select`] takes a [`TuningSet`], which can only be built by
//! [`TuningSet::from_records`], which refuses any episode whose start state is not a tuning start state of
//! the protocol (checked per episode from its reset seed, evaluation seed and index). Summaries of test
//! records cannot be passed in:
//!
//! ```compile_fail
//! // A TuningSet cannot be made from arbitrary summaries: its field is private.
//! let t = eval::protocol::selection::TuningSet { summaries: Vec::new() };
//! ```
//!
//! Ties (equal averages) go to the configuration seen first in the records (the grid's canonical order).
//! Every candidate must have been run at every noise level of its (AH, family), else the average would
//! be over different levels; that is an error naming the configuration and the missing level.

use serde::{Deserialize, Serialize};

use crate::error::{EvalError, Result};
use crate::protocol::stages::{Protocol, Stage};
use crate::protocol::summary::{ConfigSummary, summarise};
use crate::rollouts::records::UnitRecord;
use crate::rollouts::spec::SelectorSpec;

/// The selector families the rule tunes.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Family {
    /// TV-BID over s × b.
    TvBid,
    /// SW-BID over s × b × CQ (AH = 1).
    SwBid,
}

impl Family {
    /// Whether `spec` belongs to the family.
    pub fn contains(self, spec: &SelectorSpec) -> bool {
        matches!(
            (self, spec),
            (Self::TvBid, SelectorSpec::TvBid { .. }) | (Self::SwBid, SelectorSpec::SwBid { .. })
        )
    }
}

/// Summaries of tuning-stage episodes only (see the module docs).
#[derive(Clone, Debug, PartialEq)]
pub struct TuningSet {
    summaries: Vec<ConfigSummary>,
}

impl TuningSet {
    /// Summarises `records` after checking that every episode starts from the tuning start state the
    /// protocol assigns to its (evaluation seed, episode); the error names the first that does not.
    pub fn from_records<'a>(
        records: impl IntoIterator<Item = &'a UnitRecord> + Clone,
        protocol: &Protocol,
        bootstrap_resamples: usize,
    ) -> Result<Self> {
        for r in records.clone() {
            for e in &r.episodes {
                let want = protocol.env_seed(Stage::Tuning, r.unit.seed, e.episode as u64);
                if want != Some(e.env_seed) {
                    let found = match protocol.locate(e.env_seed) {
                        Some((stage, k, i)) => format!("{} seed {k} episode {i}", stage.as_str()),
                        None => "no stage".into(),
                    };
                    return Err(EvalError::Records(format!(
                        "selection: {} episode {} starts from reset seed {} ({found}), not a tuning start \
                         state of seed {}; configurations are chosen on tuning episodes only",
                        r.key, e.episode, e.env_seed, r.unit.seed
                    )));
                }
            }
        }
        Ok(Self {
            summaries: summarise(records, bootstrap_resamples),
        })
    }

    /// The tuning summaries (for the secondary "grid sensitivity" table).
    pub fn summaries(&self) -> &[ConfigSummary] {
        &self.summaries
    }
}

/// The configuration chosen for one (AH, family).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Selection {
    /// Action horizon.
    pub ah: usize,
    /// The family.
    pub family: Family,
    /// The chosen configuration.
    pub spec: SelectorSpec,
    /// Its tuning success %, averaged over the noise levels.
    pub mean_success: f64,
    /// Its tuning success % per noise level, ascending η.
    pub per_noise: Vec<(f64, f64)>,
    /// Configurations compared.
    pub candidates: usize,
    /// The second best and its average, if there was more than one candidate.
    pub runner_up: Option<(SelectorSpec, f64)>,
}

/// Applies the rule to the configurations of `family` at `ah`; `None` when the family was not tuned there.
pub fn select(tuning: &TuningSet, ah: usize, family: Family) -> Result<Option<Selection>> {
    let cells: Vec<&ConfigSummary> = tuning
        .summaries
        .iter()
        .filter(|s| s.config.ah == ah && family.contains(&s.config.selector))
        .collect();
    let mut levels: Vec<f64> = cells.iter().map(|s| s.config.noise).collect();
    levels.sort_by(f64::total_cmp);
    levels.dedup();
    // (spec, per-noise success) in first-appearance order.
    let mut specs: Vec<(SelectorSpec, Vec<(f64, f64)>)> = Vec::new();
    for s in &cells {
        let i = match specs
            .iter()
            .position(|(spec, _)| *spec == s.config.selector)
        {
            Some(i) => i,
            None => {
                specs.push((s.config.selector, Vec::new()));
                specs.len() - 1
            }
        };
        specs[i].1.push((s.config.noise, s.success_mean));
    }
    let mut scored = Vec::with_capacity(specs.len());
    for (spec, mut per_noise) in specs {
        per_noise.sort_by(|a, b| a.0.total_cmp(&b.0));
        if let Some(&missing) = levels
            .iter()
            .find(|&&l| !per_noise.iter().any(|p| p.0 == l))
        {
            return Err(EvalError::Records(format!(
                "selection: {} at AH = {ah} was not run at noise level {missing}; the rule averages over \
                 every level",
                spec.label()
            )));
        }
        let mean = per_noise.iter().map(|p| p.1).sum::<f64>() / per_noise.len() as f64;
        scored.push((spec, mean, per_noise));
    }
    let Some(best) = scored
        .iter()
        .enumerate()
        .fold(None, |b: Option<usize>, (i, s)| match b {
            Some(j) if scored[j].1 >= s.1 => Some(j),
            _ => Some(i),
        })
    else {
        return Ok(None);
    };
    let runner_up = scored.iter().enumerate().filter(|(i, _)| *i != best).fold(
        None,
        |b: Option<(SelectorSpec, f64)>, (_, s)| match b {
            Some(r) if r.1 >= s.1 => Some(r),
            _ => Some((s.0, s.1)),
        },
    );
    let (spec, mean_success, per_noise) = scored.swap_remove(best);
    Ok(Some(Selection {
        ah,
        family,
        spec,
        mean_success,
        per_noise,
        candidates: cells
            .iter()
            .map(|s| s.config.selector.label())
            .collect::<std::collections::BTreeSet<_>>()
            .len(),
        runner_up,
    }))
}

/// [`select`] for every AH present in the tuning set (ascending) and every family tuned there.
pub fn select_all(tuning: &TuningSet) -> Result<Vec<Selection>> {
    let mut ahs: Vec<usize> = tuning.summaries.iter().map(|s| s.config.ah).collect();
    ahs.sort_unstable();
    ahs.dedup();
    let mut out = Vec::new();
    for ah in ahs {
        for family in [Family::TvBid, Family::SwBid] {
            out.extend(select(tuning, ah, family)?);
        }
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    use crate::protocol::fixtures::{protocol, stage_record};

    /// A record of `wins` successes out of 10 episodes of seed `seed`, started from `stage`'s states.
    fn rec(
        ah: usize,
        noise: f64,
        spec: SelectorSpec,
        seed: u64,
        wins: usize,
        stage: Stage,
    ) -> UnitRecord {
        stage_record(stage, ah, noise, spec, seed, 10, |i| i < wins)
    }

    fn tv(s: f64, bins: usize) -> SelectorSpec {
        SelectorSpec::TvBid { s, bins }
    }

    #[test]
    fn picks_the_best_average_over_noise_not_the_best_cell() {
        // tv(1,12) is best on average (6+6+6)/3 = 6 episodes; tv(2,8) has the best single cell (9) but a
        // worse average (9+2+2)/3; tv(0.5,12) ties neither. Vanilla and AH = 3 records are ignored.
        let mut records = Vec::new();
        for (spec, wins) in [
            (tv(2.0, 8), [9, 2, 2]),
            (tv(1.0, 12), [6, 6, 6]),
            (tv(0.5, 12), [5, 5, 5]),
        ] {
            for (n, noise) in [0.0, 1.0, 1.5].into_iter().enumerate() {
                records.push(rec(1, noise, spec, 0, wins[n], Stage::Tuning));
            }
        }
        records.push(rec(1, 0.0, SelectorSpec::Random, 0, 10, Stage::Tuning));
        records.push(rec(3, 0.0, tv(2.0, 8), 0, 10, Stage::Tuning));
        let t = TuningSet::from_records(&records, &protocol(), 100).unwrap();
        let s = select(&t, 1, Family::TvBid).unwrap().unwrap();
        assert_eq!(s.spec, tv(1.0, 12));
        assert!((s.mean_success - 60.0).abs() < 1e-9);
        assert_eq!(s.per_noise, vec![(0.0, 60.0), (1.0, 60.0), (1.5, 60.0)]);
        assert_eq!(s.candidates, 3);
        assert_eq!(s.runner_up.map(|r| r.0), Some(tv(0.5, 12)));
        assert_eq!(select(&t, 1, Family::SwBid).unwrap(), None);
        let all = select_all(&t).unwrap();
        assert_eq!(all.len(), 2);
        assert_eq!(
            (all[1].ah, all[1].spec, all[1].candidates),
            (3, tv(2.0, 8), 1)
        );
    }

    #[test]
    fn ties_go_to_the_first_configuration_and_seeds_are_averaged() {
        let mut records = Vec::new();
        for seed in 0..2 {
            records.push(rec(
                1,
                0.0,
                tv(1.0, 8),
                seed,
                4 + seed as usize * 2,
                Stage::Tuning,
            ));
            records.push(rec(1, 0.0, tv(1.0, 12), seed, 5, Stage::Tuning));
        }
        let t = TuningSet::from_records(&records, &protocol(), 100).unwrap();
        let s = select(&t, 1, Family::TvBid).unwrap().unwrap();
        // Both average 50 %: the first seen wins.
        assert_eq!(s.spec, tv(1.0, 8));
        assert_eq!(s.runner_up, Some((tv(1.0, 12), 50.0)));
    }

    #[test]
    fn test_episodes_never_reach_the_rule() {
        let mut records = vec![rec(1, 0.0, tv(1.0, 12), 0, 5, Stage::Tuning)];
        records.push(rec(1, 1.0, tv(1.0, 12), 1, 5, Stage::Test));
        let e = TuningSet::from_records(&records, &protocol(), 100).unwrap_err();
        let msg = e.to_string();
        assert!(
            msg.contains("reset seed 100200 (test seed 1 episode 0)"),
            "{msg}"
        );
        assert!(msg.contains("tuning episodes only"));
        // A tuning state used under the wrong evaluation seed is refused too.
        let mut r = rec(1, 0.0, tv(1.0, 12), 0, 5, Stage::Tuning);
        r.unit.seed = 1;
        let msg = TuningSet::from_records(&[r], &protocol(), 100)
            .unwrap_err()
            .to_string();
        assert!(msg.contains("tuning seed 0 episode 0"), "{msg}");
    }

    #[test]
    fn a_configuration_missing_a_noise_level_is_an_error() {
        let records = [
            rec(1, 0.0, tv(1.0, 12), 0, 5, Stage::Tuning),
            rec(1, 1.0, tv(1.0, 12), 0, 5, Stage::Tuning),
            rec(1, 0.0, tv(2.0, 12), 0, 9, Stage::Tuning),
        ];
        let t = TuningSet::from_records(&records, &protocol(), 100).unwrap();
        let msg = select(&t, 1, Family::TvBid).unwrap_err().to_string();
        assert!(
            msg.contains("tv-bid(s=2,b=12) at AH = 1 was not run at noise level 1"),
            "{msg}"
        );
    }
}
