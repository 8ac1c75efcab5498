//! The paper's claims, checked against our numbers with a plain verdict each.
//!
//! Each claim of §5 is turned into a comparison of our summaries. A success-rate comparison "holds" when
//! the difference has the paper's sign and the two 95 % bootstrap intervals do not overlap, "does not hold"
//! when the sign is reversed with non-overlapping intervals, and is "inconclusive" otherwise. TVD
//! comparisons are between means (their spread across episodes is small next to the effects claimed).

use serde::{Deserialize, Serialize};

use crate::grid::SelectorSpec;
use crate::results::ConfigSummary;

/// The outcome of checking one claim.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum Verdict {
    /// Our numbers agree with the claim.
    Holds,
    /// Our numbers contradict it.
    DoesNotHold,
    /// Not separable with our episode count, or partially true.
    Inconclusive,
    /// The runs needed were not part of this sweep.
    NotRun,
}

impl Verdict {
    /// A word for tables.
    pub fn as_str(&self) -> &'static str {
        match self {
            Self::Holds => "holds",
            Self::DoesNotHold => "does not hold",
            Self::Inconclusive => "inconclusive",
            Self::NotRun => "not run",
        }
    }
}

/// One checked claim.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Claim {
    /// The claim, in the paper's terms.
    pub statement: String,
    /// Our verdict.
    pub verdict: Verdict,
    /// The numbers behind it.
    pub evidence: String,
}

fn best<'a>(
    sums: &'a [ConfigSummary],
    ah: usize,
    noise: f64,
    family: &str,
) -> Option<&'a ConfigSummary> {
    sums.iter()
        .filter(|s| {
            s.config.ah == ah && s.config.noise == noise && s.config.selector.name() == family
        })
        .fold(None, |b: Option<&ConfigSummary>, s| match b {
            Some(b) if b.success_mean >= s.success_mean => Some(b),
            _ => Some(s),
        })
}

/// Compares `a` (claimed better) with `b`.
fn better(a: &ConfigSummary, b: &ConfigSummary) -> Verdict {
    if a.success_ci.0 > b.success_ci.1 {
        Verdict::Holds
    } else if a.success_ci.1 < b.success_ci.0 {
        Verdict::DoesNotHold
    } else {
        Verdict::Inconclusive
    }
}

/// Combines per-cell verdicts: all hold → holds; any contradiction and no support → does not hold.
fn combine(vs: &[Verdict]) -> Verdict {
    if vs.is_empty() {
        Verdict::NotRun
    } else if vs.iter().all(|v| *v == Verdict::Holds) {
        Verdict::Holds
    } else if vs.contains(&Verdict::DoesNotHold) && !vs.contains(&Verdict::Holds) {
        Verdict::DoesNotHold
    } else {
        Verdict::Inconclusive
    }
}

/// For claims about "almost all" cells: every cell but at most one holds and none contradicts.
fn combine_almost_all(vs: &[Verdict]) -> Verdict {
    let holds = vs.iter().filter(|v| **v == Verdict::Holds).count();
    if vs.len() >= 2 && holds + 1 >= vs.len() && !vs.contains(&Verdict::DoesNotHold) {
        Verdict::Holds
    } else {
        combine(vs)
    }
}

fn noises(sums: &[ConfigSummary]) -> Vec<f64> {
    let mut n: Vec<f64> = sums.iter().map(|s| s.config.noise).collect();
    n.sort_by(f64::total_cmp);
    n.dedup();
    n
}

/// Mean TVD̄ of TV-BID with s = 1 and `bins` at (ah, noise).
fn tvd_at(sums: &[ConfigSummary], ah: usize, noise: f64, bins: usize) -> Option<f64> {
    sums.iter()
        .find(|s| {
            s.config.ah == ah
                && s.config.noise == noise
                && s.config.selector == SelectorSpec::TvBid { s: 1.0, bins }
        })
        .and_then(|s| s.mean_tvd)
}

/// Checks the paper's main claims (§5.1–5.3) on `sums`; `bins` is the resolution used for TVD claims.
pub fn check(sums: &[ConfigSummary], bins: usize) -> Vec<Claim> {
    let ns = noises(sums);
    let high: Vec<f64> = ns.iter().copied().filter(|&n| n > 0.0).collect();
    let mut claims = Vec::new();

    let mut versus = |statement: &str, ah: usize, levels: &[f64], a: &str, b: &str| {
        let mut vs = Vec::new();
        let mut ev = Vec::new();
        for &n in levels {
            if let (Some(x), Some(y)) = (best(sums, ah, n, a), best(sums, ah, n, b)) {
                vs.push(better(x, y));
                ev.push(format!(
                    "η={n}: {:.1} [{:.1}, {:.1}] vs {:.1} [{:.1}, {:.1}]",
                    x.success_mean,
                    x.success_ci.0,
                    x.success_ci.1,
                    y.success_mean,
                    y.success_ci.0,
                    y.success_ci.1
                ));
            }
        }
        claims.push(Claim {
            statement: statement.to_string(),
            verdict: combine(&vs),
            evidence: ev.join("; "),
        });
    };
    versus(
        "Closed loop (AH = 1): TV-BID beats BID under noise (η > 0)",
        1,
        &high,
        "tv-bid",
        "bid-reference",
    );
    versus(
        "Open loop (AH = 3): TV-BID beats BID at every noise level",
        3,
        &ns,
        "tv-bid",
        "bid-reference",
    );
    versus(
        "Closed loop: SW-BID beats BID under noise",
        1,
        &high,
        "sw-bid",
        "bid-reference",
    );
    let mut vs = Vec::new();
    let mut ev = Vec::new();
    for &n in &ns {
        if let (Some(open), Some(closed)) = (best(sums, 3, n, "tv-bid"), best(sums, 1, n, "tv-bid"))
        {
            vs.push(better(open, closed));
            ev.push(format!(
                "η={n}: AH=3 {:.1} [{:.1}, {:.1}] vs AH=1 {:.1} [{:.1}, {:.1}]",
                open.success_mean,
                open.success_ci.0,
                open.success_ci.1,
                closed.success_mean,
                closed.success_ci.0,
                closed.success_ci.1
            ));
        }
    }
    claims.push(Claim {
        statement: "Open-loop TV-BID beats closed-loop TV-BID at almost all noise levels".into(),
        verdict: combine_almost_all(&vs),
        evidence: ev.join("; "),
    });

    for ah in [1usize, 3] {
        let tv: Vec<(f64, f64)> = ns
            .iter()
            .filter_map(|&n| tvd_at(sums, ah, n, bins).map(|t| (n, t)))
            .collect();
        let verdict = if tv.len() < 2 {
            Verdict::NotRun
        } else if tv.windows(2).all(|w| w[1].1 > w[0].1) {
            Verdict::Holds
        } else if tv.windows(2).all(|w| w[1].1 <= w[0].1) {
            Verdict::DoesNotHold
        } else {
            Verdict::Inconclusive
        };
        claims.push(Claim {
            statement: format!("Average TVD increases with noise at AH = {ah} (b = {bins})"),
            verdict,
            evidence: tv
                .iter()
                .map(|(n, t)| format!("η={n}: {t:.4}"))
                .collect::<Vec<_>>()
                .join(", "),
        });
    }
    let pairs: Vec<(f64, f64, f64)> = ns
        .iter()
        .filter_map(|&n| Some((n, tvd_at(sums, 3, n, bins)?, tvd_at(sums, 1, n, bins)?)))
        .collect();
    claims.push(Claim {
        statement: format!(
            "TVD is higher open loop (AH = 3) than closed loop (AH = 1) (b = {bins})"
        ),
        verdict: if pairs.is_empty() {
            Verdict::NotRun
        } else if pairs.iter().all(|p| p.1 > p.2) {
            Verdict::Holds
        } else if pairs.iter().all(|p| p.1 <= p.2) {
            Verdict::DoesNotHold
        } else {
            Verdict::Inconclusive
        },
        evidence: pairs
            .iter()
            .map(|(n, a, b)| format!("η={n}: {a:.4} vs {b:.4}"))
            .collect::<Vec<_>>()
            .join(", "),
    });
    claims
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::grid::RunConfig;

    fn s(ah: usize, noise: f64, selector: SelectorSpec, mean: f64, tvd: f64) -> ConfigSummary {
        ConfigSummary {
            config: RunConfig {
                ah,
                noise,
                selector,
            },
            success_per_seed: vec![mean],
            success_mean: mean,
            success_std: 0.0,
            success_ci: (mean - 2.0, mean + 2.0),
            episodes: 100,
            mean_max_coverage: 0.0,
            mean_steps: 0.0,
            mean_tvd: Some(tvd),
            mean_sigma: Some(tvd.tanh()),
            mean_latent_diff: None,
        }
    }

    #[test]
    fn verdicts_follow_the_intervals() {
        let tv = SelectorSpec::TvBid { s: 1.0, bins: 12 };
        let sums = vec![
            s(1, 0.0, SelectorSpec::BidReference, 60.0, 0.0),
            s(1, 0.0, tv, 60.0, 0.5),
            s(1, 1.0, SelectorSpec::BidReference, 40.0, 0.0),
            s(1, 1.0, tv, 50.0, 0.6),
            s(1, 1.5, SelectorSpec::BidReference, 30.0, 0.0),
            s(1, 1.5, tv, 31.0, 0.55),
        ];
        let claims = check(&sums, 12);
        assert_eq!(claims[0].verdict, Verdict::Inconclusive, "{:?}", claims[0]);
        assert!(claims[0].evidence.contains("η=1: 50.0"));
        let tvd_claim = claims
            .iter()
            .find(|c| c.statement.contains("increases with noise at AH = 1"))
            .unwrap();
        assert_eq!(tvd_claim.verdict, Verdict::Inconclusive);
        let open = claims
            .iter()
            .find(|c| c.statement.starts_with("Open loop"))
            .unwrap();
        assert_eq!(open.verdict, Verdict::NotRun);
    }

    #[test]
    fn almost_all_tolerates_one_inconclusive_cell_but_no_contradiction() {
        use Verdict::*;
        assert_eq!(combine_almost_all(&[Holds, Holds, Inconclusive]), Holds);
        assert_eq!(
            combine_almost_all(&[Holds, Inconclusive, Inconclusive]),
            Inconclusive
        );
        assert_eq!(
            combine_almost_all(&[Holds, Holds, DoesNotHold]),
            Inconclusive
        );
        assert_eq!(combine_almost_all(&[Inconclusive]), Inconclusive);
        assert_eq!(combine(&[Holds, Holds, Inconclusive]), Inconclusive);
    }
}
