//! The protocol's results from a tuning store and a test store: the selections, Table 1 with the tuned
//! and fixed rows, the paper's claims as paired comparisons with verdicts, and the grid sensitivity.
//!
//! The paper's protocol (§5, §5.2): per loop mode (AH) *one* TV-BID configuration and (AH = 1) one SW-BID
//! configuration, those with the best success averaged over the noise levels. Here that pick is made by
//! [`crate::protocol::selection`] on the tuning records only, and every Table 1 row is reported on the test records,
//! whose start states are disjoint from the tuning ones ([`crate::protocol::stages`]). Both inputs are checked
//! episode by episode against the protocol, so swapping them is an error, not a flattering table.
//!
//! - [`ProtocolReport::table1`]: vanilla, coherence-only, contrast-only, BID (paper mix σ = 0.5), BID
//!   (official), TV-BID (tuned), TV-BID at the paper's s = 1, b = 12 (fixed), SW-BID (tuned), and the
//!   temporal-ensembling and EMA baselines when the test records hold them. Cells: mean ± sample std over
//!   seeds (ddof = 1) and the 95 % bootstrap interval over episodes.
//! - [`ProtocolReport::claims`]: each claim of §5 that compares selectors, against each BID variant, as
//!   paired differences on the test start states ([`crate::protocol::paired`]): 95 % paired bootstrap interval,
//!   exact McNemar p, verdict, and the minimum detectable difference (80 % power) when no difference is
//!   detected.
//! - [`ProtocolReport::grid_sensitivity`]: the per-cell best of the grid, on *tuning* episodes — a
//!   secondary table showing how much the choice of (s, b, CQ) matters per cell; never Table 1.

use serde::{Deserialize, Serialize};

use crate::error::{EvalError, Result};
use crate::protocol::paired::{
    PairedComparison, PairedParams, PairedVerdict, compare_configs, outcomes_of,
};
use crate::protocol::paper;
use crate::protocol::selection::{Family, Selection, TuningSet, select_all};
use crate::protocol::stages::{Protocol, Stage};
use crate::protocol::summary::{ConfigSummary, summarise};
use crate::protocol::table1::{Table1Cell, Table1Line, grid_sensitivity};
use crate::rollouts::records::UnitRecord;
use crate::rollouts::spec::{RunConfig, SelectorSpec};

#[cfg(test)]
pub(crate) mod fixtures;
#[cfg(test)]
mod tests;

/// The paper's fixed TV-BID configuration (§5.2: s = 1.0, b = 12 in both loop modes).
pub const PAPER_TV_BID: SelectorSpec = SelectorSpec::TvBid { s: 1.0, bins: 12 };

/// Settings of [`build`].
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct ReportParams {
    /// Resamples of the per-cell bootstrap intervals (tuning and test summaries).
    pub bootstrap_resamples: usize,
    /// The paired comparisons' settings.
    pub paired: PairedParams,
}

impl Default for ReportParams {
    /// 2000 resamples per cell; [`PairedParams::default`] (10 000 resamples, α = 0.05, power 0.8).
    fn default() -> Self {
        Self {
            bootstrap_resamples: 2000,
            paired: PairedParams::default(),
        }
    }
}

/// One paired comparison of a claim: `a` claimed better than `b` at (AH, η).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ClaimCell {
    /// Action horizon of `a` (and of `b`, except for the loop-mode claim).
    pub ah: usize,
    /// Noise level η.
    pub noise: f64,
    /// The configuration claimed better.
    pub a: RunConfig,
    /// The configuration it is compared with.
    pub b: RunConfig,
    /// The comparison; `None` when either configuration has no test episodes at this cell.
    pub comparison: Option<PairedComparison>,
}

/// One claim of the paper with its per-cell paired comparisons and an overall verdict.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PairedClaim {
    /// The claim, in the paper's terms, with the baseline it is checked against.
    pub statement: String,
    /// One comparison per noise level the claim covers.
    pub cells: Vec<ClaimCell>,
    /// `holds`, `contradicted`, `no difference detected`, `mixed` or `not run` (see [`overall`]).
    pub verdict: String,
}

/// Everything the report shows of the protocol, serialisable for `tables.json`.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct ProtocolReport {
    /// The configurations chosen on the tuning records (one per AH and family).
    pub selections: Vec<Selection>,
    /// Table 1 on the test records.
    pub table1: Vec<Table1Line>,
    /// The paired claims on the test records.
    pub claims: Vec<PairedClaim>,
    /// Per-cell best of the grid on the tuning records (secondary).
    pub grid_sensitivity: Vec<Table1Line>,
    /// Test episodes per Table 1 cell: (fewest, most) over the cells that were run.
    pub test_episodes_per_cell: (usize, usize),
}

/// Checks that every episode of `records` starts from the start state `stage` assigns to it.
fn check_stage(records: &[UnitRecord], protocol: &Protocol, stage: Stage) -> Result<()> {
    for r in records {
        for e in &r.episodes {
            if protocol.env_seed(stage, r.unit.seed, e.episode as u64) != Some(e.env_seed) {
                return Err(EvalError::Records(format!(
                    "protocol report: {} episode {} starts from reset seed {}, not the {} start state of \
                     seed {} (tuning and test records swapped or mixed?)",
                    r.key,
                    e.episode,
                    e.env_seed,
                    stage.as_str(),
                    r.unit.seed
                )));
            }
        }
    }
    Ok(())
}

/// The Table 1 rows at one AH: (label, paper's policy name, spec). An untuned family gets no row; the
/// caller drops rows without test episodes.
fn rows(ah: usize, selections: &[Selection]) -> Vec<(String, Option<&'static str>, SelectorSpec)> {
    let tuned = |family| {
        selections
            .iter()
            .find(|s| s.ah == ah && s.family == family)
            .map(|s| s.spec)
    };
    let mut out: Vec<(String, Option<&'static str>, SelectorSpec)> = vec![
        ("Vanilla (first sample)".into(), None, SelectorSpec::Random),
        ("Coherence only".into(), None, SelectorSpec::Coherence),
        ("Contrast only".into(), None, SelectorSpec::Contrast),
        (
            "BID (paper mix, σ = 0.5)".into(),
            Some("BID"),
            SelectorSpec::Bid,
        ),
        (
            "BID (official algorithm)".into(),
            Some("BID"),
            SelectorSpec::BidReference,
        ),
    ];
    if let Some(spec) = tuned(Family::TvBid) {
        out.push(("TV-BID (tuned)".into(), Some("TVD-BID"), spec));
    }
    out.push((
        "TV-BID (paper's s = 1, b = 12, fixed)".into(),
        Some("TVD-BID"),
        PAPER_TV_BID,
    ));
    if let Some(spec) = tuned(Family::SwBid) {
        out.push(("SW-BID (tuned)".into(), Some("Sliding Window-BID"), spec));
    }
    out.push((
        "Temporal ensembling (ACT, m = 0.01)".into(),
        None,
        SelectorSpec::TemporalEnsemble,
    ));
    out.push((
        "EMA sampler (bid_lerobot, β = 0.25)".into(),
        None,
        SelectorSpec::Ema,
    ));
    out
}

/// The distinct values of `xs`, ascending by `cmp`.
pub fn sorted_dedup<T: Copy>(
    xs: impl Iterator<Item = T>,
    cmp: impl Fn(&T, &T) -> std::cmp::Ordering,
) -> Vec<T> {
    let mut v: Vec<T> = xs.collect();
    v.sort_by(&cmp);
    v.dedup_by(|a, b| cmp(a, b).is_eq());
    v
}

/// Combines per-cell verdicts: all hold → `holds`; all contradicted → `contradicted`; none detected
/// anywhere → `no difference detected`; otherwise `mixed`. With `almost_all`, one cell short of all
/// holding (and none contradicting) still holds (the paper's "almost all noise levels"). Cells not run
/// are left out; `not run` when none was run.
pub fn overall(cells: &[ClaimCell], almost_all: bool) -> String {
    let vs: Vec<PairedVerdict> = cells
        .iter()
        .filter_map(|c| c.comparison.as_ref().map(|c| c.verdict))
        .collect();
    let holds = vs.iter().filter(|v| **v == PairedVerdict::Holds).count();
    let contra = vs
        .iter()
        .filter(|v| **v == PairedVerdict::Contradicted)
        .count();
    let word = if vs.is_empty() {
        "not run"
    } else if holds == vs.len()
        || (almost_all && vs.len() >= 2 && holds + 1 >= vs.len() && contra == 0)
    {
        "holds"
    } else if contra == vs.len() {
        "contradicted"
    } else if holds == 0 && contra == 0 {
        "no difference detected"
    } else {
        "mixed"
    };
    word.to_string()
}

/// Builds the report: selections on `tuning`, Table 1 and claims on `test`, grid sensitivity on `tuning`.
/// Errors when a record is not from its stage's start states, when the tuning grid is incomplete
/// ([`crate::protocol::selection::select`]), when a tuned configuration has no test episodes at its AH, or when two
/// compared configurations do not share their start states.
pub fn build(
    tuning: &[UnitRecord],
    test: &[UnitRecord],
    protocol: &Protocol,
    params: &ReportParams,
) -> Result<ProtocolReport> {
    let paired = params.paired.check()?;
    check_stage(test, protocol, Stage::Test)?;
    let tuning_set = TuningSet::from_records(tuning, protocol, params.bootstrap_resamples)?;
    let selections = select_all(&tuning_set)?;
    let sums = summarise(test, params.bootstrap_resamples);
    let ahs = sorted_dedup(sums.iter().map(|s| s.config.ah), |a, b| a.cmp(b));
    let noises = sorted_dedup(sums.iter().map(|s| s.config.noise), |a, b| a.total_cmp(b));
    let find = |config: &RunConfig| -> Option<&ConfigSummary> {
        let key = config.key();
        sums.iter().find(|s| s.config.key() == key)
    };
    for sel in &selections {
        if ahs.contains(&sel.ah)
            && !sums
                .iter()
                .any(|s| s.config.ah == sel.ah && s.config.selector == sel.spec)
        {
            return Err(EvalError::Records(format!(
                "protocol report: the tuned configuration {} at AH = {} has no test episodes",
                sel.spec.label(),
                sel.ah
            )));
        }
    }

    let mut lines = Vec::new();
    let mut counts = Vec::new();
    for &ah in &ahs {
        for (label, paper_name, spec) in rows(ah, &selections) {
            let cells: Vec<Table1Cell> = noises
                .iter()
                .map(|&noise| {
                    let ours = find(&RunConfig {
                        ah,
                        noise,
                        selector: spec,
                        temperature: None,
                    })
                    .cloned();
                    if let Some(s) = &ours {
                        counts.push(s.episodes);
                    }
                    let col = paper::NOISE_LEVELS.iter().position(|&n| n == noise);
                    let paper = paper_name
                        .zip(col)
                        .and_then(|(p, c)| paper::reported_success(ah, p, c));
                    Table1Cell { noise, ours, paper }
                })
                .collect();
            if cells.iter().any(|c| c.ours.is_some()) {
                lines.push(Table1Line { ah, label, cells });
            }
        }
    }

    let tuned = |ah: usize, family: Family| {
        selections
            .iter()
            .find(|s| s.ah == ah && s.family == family)
            .map(|s| s.spec)
    };
    let positive: Vec<f64> = noises.iter().copied().filter(|&n| n > 0.0).collect();
    let mut claims = Vec::new();
    let mut claim =
        |statement: String, pairs: Vec<(RunConfig, RunConfig)>, almost_all: bool| -> Result<()> {
            let mut cells = Vec::new();
            for (a, b) in pairs {
                let run = |c: &RunConfig| !outcomes_of(test, c).is_empty();
                let comparison = if run(&a) && run(&b) {
                    Some(compare_configs(test, &a, &b, &paired)?)
                } else {
                    None
                };
                cells.push(ClaimCell {
                    ah: a.ah,
                    noise: a.noise,
                    a,
                    b,
                    comparison,
                });
            }
            let verdict = overall(&cells, almost_all);
            claims.push(PairedClaim {
                statement,
                cells,
                verdict,
            });
            Ok(())
        };
    let at = |ah, noise, selector| RunConfig {
        ah,
        noise,
        selector,
        temperature: None,
    };
    let bids = [
        (SelectorSpec::BidReference, "BID (official)"),
        (SelectorSpec::Bid, "BID (paper mix)"),
    ];
    // (statement head, AH, levels, spec claimed better): under noise at AH = 1, every level at AH = 3.
    let mut against_bid: Vec<(String, usize, &[f64], SelectorSpec)> = Vec::new();
    if let Some(tv) = tuned(1, Family::TvBid) {
        against_bid.push((
            "Closed loop (AH = 1): TV-BID (tuned) beats".into(),
            1,
            &positive,
            tv,
        ));
    }
    against_bid.push((
        "Closed loop (AH = 1): TV-BID (s = 1, b = 12) beats".into(),
        1,
        &positive,
        PAPER_TV_BID,
    ));
    if let Some(tv) = tuned(3, Family::TvBid) {
        against_bid.push((
            "Open loop (AH = 3): TV-BID (tuned) beats".into(),
            3,
            &noises,
            tv,
        ));
    }
    against_bid.push((
        "Open loop (AH = 3): TV-BID (s = 1, b = 12) beats".into(),
        3,
        &noises,
        PAPER_TV_BID,
    ));
    if let Some(sw) = tuned(1, Family::SwBid) {
        against_bid.push((
            "Closed loop (AH = 1): SW-BID (tuned) beats".into(),
            1,
            &positive,
            sw,
        ));
    }
    for (head, ah, levels, spec) in against_bid {
        if !ahs.contains(&ah) {
            continue;
        }
        for (bid, bid_name) in bids {
            let scope = if ah == 3 {
                "at every noise level"
            } else {
                "under noise (η > 0)"
            };
            claim(
                format!("{head} {bid_name} {scope}"),
                levels
                    .iter()
                    .map(|&n| (at(ah, n, spec), at(ah, n, bid)))
                    .collect(),
                false,
            )?;
        }
    }
    if let (Some(open), Some(closed)) = (tuned(3, Family::TvBid), tuned(1, Family::TvBid)) {
        claim(
            "Open-loop TV-BID (tuned, AH = 3) beats closed-loop TV-BID (tuned, AH = 1) at almost all \
             noise levels"
                .into(),
            noises
                .iter()
                .map(|&n| (at(3, n, open), at(1, n, closed)))
                .collect(),
            true,
        )?;
    }

    let test_episodes_per_cell = (
        counts.iter().copied().min().unwrap_or(0),
        counts.iter().copied().max().unwrap_or(0),
    );
    Ok(ProtocolReport {
        selections,
        table1: lines,
        claims,
        grid_sensitivity: grid_sensitivity(tuning_set.summaries()),
        test_episodes_per_cell,
    })
}
