//! Paired comparisons of two selectors on the same start states: difference, paired CI, McNemar, verdict.
//!
//! Within an evaluation seed every selector starts episode i from the same start state and draws from the
//! same noise stream (common random numbers), so the two outcomes of one start state are paired. The
//! difference of success rates `rate(a) − rate(b)` (percentage points) gets a 95 % paired bootstrap
//! interval resampling start states within each seed ([`crate::protocol::stats::paired_bootstrap_ci`]), an exact
//! McNemar p-value on the discordant start states ([`crate::protocol::stats::mcnemar_exact`]) and the minimum
//! detectable difference at 80 % power, two-sided α = 0.05 ([`crate::protocol::stats::mde_paired`]).
//!
//! Verdict of the claim "a beats b" : [`PairedVerdict::Holds`] when the interval lies above 0,
//! [`PairedVerdict::Contradicted`] when it lies below 0, otherwise
//! [`PairedVerdict::NoDifferenceDetected`], which always carries the MDE so "no difference" is read with
//! the resolution of the cell. The McNemar p-value is reported beside it and does not enter the verdict
//! (the two can disagree at the margin: the bootstrap interval is a different, slightly less conservative,
//! test).
//!
//! ```
//! use eval::protocol::paired::{EpisodeOutcome, PairedParams, compare};
//! let ep = |seed, episode, success| EpisodeOutcome { seed, episode, env_seed: 100_000 + episode as u64, success };
//! let a: Vec<_> = (0..40).map(|i| ep(0, i, i % 4 != 0)).collect(); // 75 %
//! let b: Vec<_> = (0..40).map(|i| ep(0, i, i % 2 == 0)).collect(); // 50 %
//! let c = compare(&a, &b, &PairedParams::default().check().unwrap()).unwrap();
//! assert_eq!((c.a_only, c.b_only), (20, 10));
//! assert_eq!(c.diff_pp, 25.0);
//! ```

use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

use crate::error::{EvalError, Result};
use crate::protocol::stats::{mcnemar_exact, mde_paired, paired_bootstrap_ci};
use crate::rollouts::records::UnitRecord;
use crate::rollouts::spec::RunConfig;

/// The outcome of one episode, with what identifies its start state.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct EpisodeOutcome {
    /// Evaluation seed index.
    pub seed: u64,
    /// Episode index within the seed.
    pub episode: usize,
    /// The reset seed of its start state (checked equal across a pair).
    pub env_seed: u64,
    /// Whether it succeeded.
    pub success: bool,
}

/// The episodes of `config` in `records`, in (seed, episode) order.
pub fn outcomes_of<'a>(
    records: impl IntoIterator<Item = &'a UnitRecord>,
    config: &RunConfig,
) -> Vec<EpisodeOutcome> {
    let key = config.key();
    let mut out: Vec<EpisodeOutcome> = records
        .into_iter()
        .filter(|r| r.unit.config.key() == key)
        .flat_map(|r| {
            r.episodes.iter().map(|e| EpisodeOutcome {
                seed: r.unit.seed,
                episode: e.episode,
                env_seed: e.env_seed,
                success: e.success,
            })
        })
        .collect();
    out.sort_by_key(|o| (o.seed, o.episode));
    out
}

/// [`compare`] of configurations `a` and `b`, their episodes taken from `records`.
pub fn compare_configs<'a>(
    records: impl IntoIterator<Item = &'a UnitRecord> + Clone,
    a: &RunConfig,
    b: &RunConfig,
    params: &ValidPairedParams,
) -> Result<PairedComparison> {
    compare(
        &outcomes_of(records.clone(), a),
        &outcomes_of(records, b),
        params,
    )
    .map_err(|e| match e {
        EvalError::Records(m) => EvalError::Records(format!("{} vs {}: {m}", a.key(), b.key())),
        other => other,
    })
}

/// Parameters of a paired comparison, unchecked.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct PairedParams {
    /// Bootstrap resamples of the paired interval.
    pub resamples: usize,
    /// Seed of the bootstrap's `ChaCha8Rng`.
    pub bootstrap_seed: u64,
    /// Two-sided level of the MDE (the interval is always 95 %).
    pub alpha: f64,
    /// Power of the MDE.
    pub power: f64,
}

impl Default for PairedParams {
    /// 10 000 resamples, α = 0.05, power 0.8.
    fn default() -> Self {
        Self {
            resamples: 10_000,
            bootstrap_seed: 0x7EB1D,
            alpha: 0.05,
            power: 0.8,
        }
    }
}

/// Checked [`PairedParams`].
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct ValidPairedParams(PairedParams);

impl PairedParams {
    /// Checks the fields; the error names the offending one.
    pub fn check(&self) -> Result<ValidPairedParams> {
        let bad = |field: &str, m: String| Err(EvalError::invalid(field, m));
        if self.resamples < 100 {
            return bad("resamples", format!("{} must be >= 100", self.resamples));
        }
        if !(self.alpha > 0.0 && self.alpha < 1.0) {
            return bad("alpha", format!("{} must be in (0, 1)", self.alpha));
        }
        if !(self.power > 0.5 && self.power < 1.0) {
            return bad("power", format!("{} must be in (0.5, 1)", self.power));
        }
        Ok(ValidPairedParams(*self))
    }
}

impl ValidPairedParams {
    /// The parameters.
    pub fn get(&self) -> &PairedParams {
        &self.0
    }
}

/// The verdict on "a beats b".
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "verdict", rename_all = "snake_case")]
pub enum PairedVerdict {
    /// The 95 % paired interval of `rate(a) − rate(b)` lies above 0.
    Holds,
    /// It lies below 0.
    Contradicted,
    /// It contains 0.
    NoDifferenceDetected {
        /// Minimum detectable difference (points) at the configured power and α; `None` when no
        /// difference is detectable at this episode count.
        mde_pp: Option<f64>,
    },
}

impl PairedVerdict {
    /// A phrase for tables.
    pub fn as_str(&self) -> &'static str {
        match self {
            Self::Holds => "holds",
            Self::Contradicted => "contradicted",
            Self::NoDifferenceDetected { .. } => "no difference detected",
        }
    }
}

/// A paired comparison of selector `a` with selector `b`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PairedComparison {
    /// Paired start states.
    pub pairs: usize,
    /// Evaluation seeds they come from.
    pub seeds: usize,
    /// Success % of `a`.
    pub success_a: f64,
    /// Success % of `b`.
    pub success_b: f64,
    /// Start states where only `a` succeeded.
    pub a_only: usize,
    /// Start states where only `b` succeeded.
    pub b_only: usize,
    /// `success_a − success_b`, percentage points.
    pub diff_pp: f64,
    /// 95 % paired bootstrap interval of `diff_pp`.
    pub ci_pp: (f64, f64),
    /// Exact McNemar p-value on `(a_only, b_only)`.
    pub mcnemar_p: f64,
    /// Minimum detectable difference, points (see [`PairedVerdict::NoDifferenceDetected`]).
    pub mde_pp: Option<f64>,
    /// The verdict on "a beats b".
    pub verdict: PairedVerdict,
}

/// Compares `a` with `b` episode by episode. Every episode of `a` must have exactly one partner in `b`
/// with the same (seed, episode) and the same reset seed, and vice versa; otherwise the error names the
/// first unpaired or mismatched episode.
pub fn compare(
    a: &[EpisodeOutcome],
    b: &[EpisodeOutcome],
    params: &ValidPairedParams,
) -> Result<PairedComparison> {
    let bad = |m: String| Err(EvalError::Records(format!("paired comparison: {m}")));
    if a.is_empty() {
        return bad("no episodes to compare".into());
    }
    let index =
        |xs: &[EpisodeOutcome], name: &str| -> Result<BTreeMap<(u64, usize), (u64, bool)>> {
            let mut m = BTreeMap::new();
            for o in xs {
                if m.insert((o.seed, o.episode), (o.env_seed, o.success))
                    .is_some()
                {
                    return Err(EvalError::Records(format!(
                        "paired comparison: {name} has (seed {}, episode {}) twice",
                        o.seed, o.episode
                    )));
                }
            }
            Ok(m)
        };
    let (ma, mb) = (index(a, "a")?, index(b, "b")?);
    if let Some((k, _)) = mb.iter().find(|(k, _)| !ma.contains_key(k)) {
        return bad(format!(
            "b's (seed {}, episode {}) has no partner in a",
            k.0, k.1
        ));
    }
    let mut groups: BTreeMap<u64, Vec<(bool, bool)>> = BTreeMap::new();
    for (k, &(env_a, sa)) in &ma {
        let Some(&(env_b, sb)) = mb.get(k) else {
            return bad(format!(
                "a's (seed {}, episode {}) has no partner in b",
                k.0, k.1
            ));
        };
        if env_a != env_b {
            return bad(format!(
                "(seed {}, episode {}) starts from reset seed {env_a} in a but {env_b} in b",
                k.0, k.1
            ));
        }
        groups.entry(k.0).or_default().push((sa, sb));
    }
    let p = params.get();
    let pairs = ma.len();
    let count =
        |f: &dyn Fn(&(bool, bool)) -> bool| groups.values().flatten().filter(|x| f(x)).count();
    let (a_only, b_only) = (count(&|x| x.0 && !x.1), count(&|x| !x.0 && x.1));
    let (wins_a, wins_b) = (count(&|x| x.0), count(&|x| x.1));
    let pct = |k: usize| 100.0 * k as f64 / pairs as f64;
    let groups: Vec<Vec<(bool, bool)>> = groups.into_values().collect();
    let ci_pp = paired_bootstrap_ci(&groups, p.resamples, p.bootstrap_seed);
    let mde_pp = mde_paired(pairs, a_only + b_only, p.alpha, p.power).map(|d| 100.0 * d);
    let verdict = if ci_pp.0 > 0.0 {
        PairedVerdict::Holds
    } else if ci_pp.1 < 0.0 {
        PairedVerdict::Contradicted
    } else {
        PairedVerdict::NoDifferenceDetected { mde_pp }
    };
    Ok(PairedComparison {
        pairs,
        seeds: groups.len(),
        success_a: pct(wins_a),
        success_b: pct(wins_b),
        a_only,
        b_only,
        diff_pp: pct(wins_a) - pct(wins_b),
        ci_pp,
        mcnemar_p: mcnemar_exact(a_only, b_only),
        mde_pp,
        verdict,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rollouts::records::EpisodeResult;
    use crate::rollouts::spec::{SelectorSpec, WorkUnit};

    fn ep(seed: u64, episode: usize, success: bool) -> EpisodeOutcome {
        EpisodeOutcome {
            seed,
            episode,
            env_seed: 100_000 + 200 * seed + episode as u64,
            success,
        }
    }

    /// 3 seeds × 200 start states with `a_only`, `b_only` discordant ones per seed and 100 joint successes.
    fn design(a_only: usize, b_only: usize) -> (Vec<EpisodeOutcome>, Vec<EpisodeOutcome>) {
        let (mut a, mut b) = (Vec::new(), Vec::new());
        for s in 0..3 {
            for i in 0..200 {
                let (sa, sb) = if i < a_only {
                    (true, false)
                } else if i < a_only + b_only {
                    (false, true)
                } else {
                    (i < a_only + b_only + 100, i < a_only + b_only + 100)
                };
                a.push(ep(s, i, sa));
                b.push(ep(s, i, sb));
            }
        }
        (a, b)
    }

    fn params() -> ValidPairedParams {
        PairedParams {
            resamples: 4000,
            ..Default::default()
        }
        .check()
        .unwrap()
    }

    #[test]
    fn verdicts_follow_the_paired_interval() {
        // 90 vs 30 discordant of 600: +10 points; statsmodels 0.15.0:
        //   mcnemar([[300, 90], [30, 180]], exact=True).pvalue = 3.7727533063553086e-08
        let (a, b) = design(30, 10);
        let c = compare(&a, &b, &params()).unwrap();
        assert_eq!((c.pairs, c.seeds, c.a_only, c.b_only), (600, 3, 90, 30));
        assert!((c.diff_pp - 10.0).abs() < 1e-9);
        assert!(
            c.ci_pp.0 > 0.0 && c.ci_pp.0 < 10.0 && c.ci_pp.1 > 10.0,
            "{:?}",
            c.ci_pp
        );
        assert!((c.mcnemar_p - 3.7727533063553086e-08).abs() < 1e-17);
        assert_eq!(c.verdict, PairedVerdict::Holds);
        // The same data read the other way contradicts the claim.
        let r = compare(&b, &a, &params()).unwrap();
        assert_eq!(r.verdict, PairedVerdict::Contradicted);
        assert!((r.diff_pp + 10.0).abs() < 1e-9 && r.mcnemar_p == c.mcnemar_p);
        // A balanced design detects nothing and says how large a difference it could have seen.
        let (a, b) = design(20, 20);
        let n = compare(&a, &b, &params()).unwrap();
        assert_eq!(n.mcnemar_p, 1.0);
        let PairedVerdict::NoDifferenceDetected { mde_pp: Some(mde) } = n.verdict else {
            panic!("{:?}", n.verdict)
        };
        // 120 discordant of 600 (ψ = 0.2): MDE 5.105 points (scipy, see stats::mcnemar tests).
        assert!((mde - 5.10492762831693).abs() < 1e-6, "{mde}");
        assert_eq!(n.mde_pp, Some(mde));
    }

    #[test]
    fn pairing_errors_name_the_episode() {
        let (a, b) = design(5, 5);
        let err = |a: &[EpisodeOutcome], b: &[EpisodeOutcome]| {
            compare(a, b, &params()).unwrap_err().to_string()
        };
        assert!(err(&a[1..], &b).contains("(seed 0, episode 0) has no partner in a"));
        assert!(err(&a, &b[..599]).contains("(seed 2, episode 199) has no partner in b"));
        let mut moved = b.clone();
        moved[3].env_seed += 1;
        assert!(err(&a, &moved).contains("reset seed 100003 in a but 100004 in b"));
        let mut twice = a.clone();
        twice.push(a[0]);
        assert!(err(&twice, &b).contains("twice"));
        assert!(err(&[], &[]).contains("no episodes"));
        let e = PairedParams {
            power: 0.3,
            ..Default::default()
        }
        .check()
        .unwrap_err();
        assert!(e.to_string().starts_with("power: 0.3"), "{e}");
    }

    #[test]
    fn outcomes_come_from_the_records_of_one_config() {
        let config = |selector| RunConfig {
            ah: 1,
            noise: 1.0,
            selector,
            temperature: None,
        };
        let rec = |c: RunConfig, seed: u64, first: usize, wins: &[bool]| {
            let unit = WorkUnit {
                config: c,
                seed,
                first_episode: first,
                episodes: wins.len(),
            };
            UnitRecord {
                key: unit.key(),
                unit,
                episodes: wins
                    .iter()
                    .enumerate()
                    .map(|(j, &w)| EpisodeResult {
                        episode: first + j,
                        env_seed: 100_000 + 200 * seed + (first + j) as u64,
                        success: w,
                        steps: 10,
                        max_coverage: 0.5,
                        final_coverage: 0.5,
                        decisions: 10,
                        mean_tvd: None,
                        mean_sigma: None,
                        mean_latent_diff: None,
                        noise_size: None,
                        multimodal_share: None,
                        diversity: None,
                    })
                    .collect(),
            }
        };
        let (bid, van) = (config(SelectorSpec::Bid), config(SelectorSpec::Random));
        let records = [
            rec(bid, 1, 2, &[true, false]),
            rec(van, 0, 0, &[false, false, true, true]),
            rec(bid, 0, 0, &[true, true]),
            rec(bid, 0, 2, &[true, false]),
            rec(van, 1, 2, &[false, true]),
        ];
        let a = outcomes_of(&records, &bid);
        assert_eq!(a.len(), 6);
        assert_eq!(
            (a[0].seed, a[0].episode, a[5].seed, a[5].episode),
            (0, 0, 1, 3)
        );
        let b = outcomes_of(&records, &van);
        let c = compare(&a, &b, &params()).unwrap();
        // bid wins {0/0, 0/1, 0/2, 1/2}, vanilla {0/2, 0/3, 1/3}.
        assert_eq!((c.a_only, c.b_only, c.seeds), (3, 2, 2));
        assert_eq!(compare_configs(&records, &bid, &van, &params()).unwrap(), c);
        // A configuration with no episodes cannot be compared; the message names both configurations.
        let other = config(SelectorSpec::Coherence);
        let e = compare_configs(&records, &bid, &other, &params()).unwrap_err();
        assert!(
            e.to_string()
                .contains("ah=1/noise=1/bid vs ah=1/noise=1/coherence"),
            "{e}"
        );
    }
}
