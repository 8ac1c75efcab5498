//! Issue 12's report content from a tuning store and a test store: tuned Table 1, paired claims, grid
//! sensitivity and the success-vs-η figure.
//!
//! The paper's protocol (§5, §5.2): per loop mode (AH) *one* TV-BID configuration and (AH = 1) one SW-BID
//! configuration, those with the best success averaged over the noise levels. Here that pick is made by
//! [`crate::selection`] on the tuning records only, and every Table 1 row is reported on the test records,
//! whose start states are disjoint from the tuning ones ([`crate::protocol`]). Both inputs are checked
//! episode by episode against the protocol, so swapping them is an error, not a flattering table.
//!
//! - [`ProtocolReport::table1`]: vanilla, coherence-only, contrast-only, BID (paper mix σ = 0.5), BID
//!   (official), TV-BID (tuned), TV-BID at the paper's s = 1, b = 12 (fixed), SW-BID (tuned), and the
//!   temporal-ensembling and EMA baselines when the test records hold them. Cells: mean ± sample std over
//!   seeds (ddof = 1) and the 95 % bootstrap interval over episodes.
//! - [`ProtocolReport::claims`]: each claim of §5 that compares selectors, against each BID variant, as
//!   paired differences on the test start states ([`crate::paired`]): 95 % paired bootstrap interval,
//!   exact McNemar p, verdict, and the minimum detectable difference (80 % power) when no difference is
//!   detected.
//! - [`ProtocolReport::grid_sensitivity`]: the per-cell best of the grid, on *tuning* episodes — a
//!   secondary table showing how much the choice of (s, b, CQ) matters per cell; never Table 1.
//! - [`success_vs_noise_figures`]: success vs η with 95 % bands, one chart per AH.

use serde::{Deserialize, Serialize};
use std::fmt::Write;
use std::path::Path;

use crate::error::{EvalError, Result};
use crate::figures::{LineChart, Rendered, Series};
use crate::grid::{RunConfig, SelectorSpec};
use crate::paired::{PairedComparison, PairedParams, PairedVerdict, compare_configs, outcomes_of};
use crate::paper;
use crate::protocol::{Protocol, Stage};
use crate::results::{ConfigSummary, UnitRecord, summarise};
use crate::selection::{Family, Selection, TuningSet, select_all};
use crate::tables::{Table1Cell, Table1Line, table1, table1_markdown};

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

/// Everything issue 12's report shows, serialisable for `tables.json`.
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
                return Err(EvalError::Config(format!(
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

/// The Table 1 rows at one AH: (label, paper's policy name, spec). `None` specs (an untuned family) are
/// skipped by the caller.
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

fn sorted_dedup<T: Copy>(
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
/// holding (and none contradicting) still holds (the paper's "almost all noise levels").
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
/// ([`crate::selection::select`]), when a tuned configuration has no test episodes at its AH, or when two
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
            return Err(EvalError::Config(format!(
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
                    })
                    .cloned();
                    if let Some(s) = &ours {
                        counts.push(s.episodes);
                    }
                    let col = paper::NOISE_LEVELS.iter().position(|&n| n == noise);
                    let paper = paper_name
                        .zip(col)
                        .and_then(|(p, c)| paper::table1(ah, p, c));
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
        grid_sensitivity: table1(tuning_set.summaries()),
        test_episodes_per_cell,
    })
}

impl ProtocolReport {
    /// The selections as a Markdown list (what was chosen, on what, and the runner-up).
    pub fn selections_markdown(&self) -> String {
        let mut out = String::new();
        for s in &self.selections {
            let per: Vec<String> = s
                .per_noise
                .iter()
                .map(|(n, v)| format!("η = {n}: {v:.1}"))
                .collect();
            write!(
                out,
                "- AH = {}, {}: **{}**, {:.1} % averaged over the noise levels on tuning episodes ({}; {} \
                 candidates",
                s.ah,
                match s.family {
                    Family::TvBid => "TV-BID",
                    Family::SwBid => "SW-BID",
                },
                s.spec.label(),
                s.mean_success,
                per.join(", "),
                s.candidates
            )
            .unwrap();
            if let Some((spec, v)) = &s.runner_up {
                write!(out, "; runner-up {} at {v:.1} %", spec.label()).unwrap();
            }
            out.push_str(").\n");
        }
        out
    }

    /// Table 1 as Markdown, with a caption stating the statistics.
    pub fn table1_markdown(&self) -> String {
        format!(
            "Success % on the held-out test start states ({}–{} episodes per cell). Ours: mean ± sample \
             std over evaluation seeds (ddof = 1, as the paper) [95 % bootstrap interval over episodes]; \
             tuned rows show the configuration chosen on tuning episodes.\n\n{}",
            self.test_episodes_per_cell.0,
            self.test_episodes_per_cell.1,
            table1_markdown(&self.table1)
        )
    }

    /// The grid-sensitivity table as Markdown, labelled as selected on tuning episodes.
    pub fn grid_sensitivity_markdown(&self) -> String {
        format!(
            "Grid sensitivity: per {{AH, η}} cell, the best TV-BID / SW-BID configuration of the grid, \
             **selected and measured on tuning episodes** (optimistic by construction; not Table 1).\n\n{}",
            table1_markdown(&self.grid_sensitivity)
        )
    }

    /// The paired claims as Markdown: one row per (claim, η).
    pub fn claims_markdown(&self) -> String {
        let mut out = String::from(
            "Paired differences on the same test start states (a − b, points): 95 % paired bootstrap \
             interval resampling start states within seeds, exact McNemar p on the discordant start \
             states, verdict from the interval; \"no difference detected\" gives the minimum detectable \
             difference at 80 % power (α = 0.05).\n\n\
             | claim | overall | AH | η | a | b | a % | b % | a − b [95 % CI] | a only / b only | McNemar p | verdict | MDE |\n\
             |---|---|---|---|---|---|---|---|---|---|---|---|---|\n",
        );
        for c in &self.claims {
            for cell in &c.cells {
                write!(
                    out,
                    "| {} | {} | {} | {} | {} | {} |",
                    c.statement,
                    c.verdict,
                    cell.ah,
                    cell.noise,
                    cell.a.selector.label(),
                    cell.b.selector.label()
                )
                .unwrap();
                match &cell.comparison {
                    Some(p) => {
                        let mde = match (p.verdict, p.mde_pp) {
                            (PairedVerdict::NoDifferenceDetected { .. }, Some(m)) => {
                                format!("{m:.1}")
                            }
                            (PairedVerdict::NoDifferenceDetected { .. }, None) => {
                                "none at this n".into()
                            }
                            _ => "—".into(),
                        };
                        writeln!(
                            out,
                            " {:.1} | {:.1} | {:+.1} [{:+.1}, {:+.1}] | {} / {} | {:.3} | {} | {} |",
                            p.success_a,
                            p.success_b,
                            p.diff_pp,
                            p.ci_pp.0,
                            p.ci_pp.1,
                            p.a_only,
                            p.b_only,
                            p.mcnemar_p,
                            p.verdict.as_str(),
                            mde
                        )
                        .unwrap();
                    }
                    None => out.push_str(" — | — | — | — | — | not run | — |\n"),
                }
            }
        }
        out
    }
}

/// Success vs η with 95 % bootstrap bands from `test`, one chart per AH (written as
/// `<dir>/success_vs_noise_ah<AH>.{svg,png}`): vanilla, both BID variants, TV-BID (tuned) and, at AH = 1,
/// SW-BID (tuned), over whatever noise levels the records hold.
pub fn success_vs_noise_figures(
    report: &ProtocolReport,
    test: &[UnitRecord],
    dir: &Path,
    bootstrap_resamples: usize,
) -> Result<Vec<Rendered>> {
    std::fs::create_dir_all(dir).map_err(|e| EvalError::Io {
        path: dir.to_path_buf(),
        source: e,
    })?;
    let sums = summarise(test, bootstrap_resamples);
    let ahs = sorted_dedup(sums.iter().map(|s| s.config.ah), |a, b| a.cmp(b));
    let mut out = Vec::new();
    for ah in ahs {
        let tuned = |family| {
            report
                .selections
                .iter()
                .find(|s| s.ah == ah && s.family == family)
                .map(|s| s.spec)
        };
        let mut wanted = vec![
            ("vanilla".to_string(), Some(SelectorSpec::Random)),
            ("BID (paper mix)".to_string(), Some(SelectorSpec::Bid)),
            (
                "BID (official)".to_string(),
                Some(SelectorSpec::BidReference),
            ),
        ];
        wanted.push((
            tuned(Family::TvBid).map_or("TV-BID (tuned)".into(), |s| {
                format!("TV-BID (tuned: {})", s.label())
            }),
            tuned(Family::TvBid),
        ));
        if ah == 1 {
            wanted.push((
                tuned(Family::SwBid).map_or("SW-BID (tuned)".into(), |s| {
                    format!("SW-BID (tuned: {})", s.label())
                }),
                tuned(Family::SwBid),
            ));
        }
        let mut series = Vec::new();
        for (label, spec) in wanted {
            let Some(spec) = spec else { continue };
            let mut cells: Vec<&ConfigSummary> = sums
                .iter()
                .filter(|s| s.config.ah == ah && s.config.selector == spec)
                .collect();
            cells.sort_by(|a, b| a.config.noise.total_cmp(&b.config.noise));
            if !cells.is_empty() {
                series.push(Series {
                    label,
                    points: cells
                        .iter()
                        .map(|s| (s.config.noise, s.success_mean))
                        .collect(),
                    band: cells.iter().map(|s| s.success_ci).collect(),
                });
            }
        }
        if series.is_empty() {
            continue;
        }
        let chart = LineChart {
            title: format!("Success vs noise, AH = {ah} (test episodes, 95 % bands)"),
            x_label: "noise η".into(),
            y_label: "success %".into(),
            series,
        };
        out.push(chart.render(&dir.join(format!("success_vs_noise_ah{ah}")))?);
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::grid::WorkUnit;
    use crate::protocol::ProtocolParams;
    use crate::results::EpisodeResult;

    fn protocol() -> Protocol {
        // Tuning 3 × 50 from 200000, test 3 × 200 from 100000 (issue 12's layout).
        ProtocolParams::default().check().unwrap()
    }

    /// The `n` episodes of seed `seed` from `stage`'s start states; episode i succeeds iff `win(i)`.
    fn rec(
        stage: Stage,
        ah: usize,
        noise: f64,
        selector: SelectorSpec,
        seed: u64,
        n: usize,
        win: impl Fn(usize) -> bool,
    ) -> UnitRecord {
        let unit = WorkUnit {
            config: RunConfig {
                ah,
                noise,
                selector,
            },
            seed,
            first_episode: 0,
            episodes: n,
        };
        let p = protocol();
        UnitRecord {
            key: unit.key(),
            unit,
            episodes: (0..n)
                .map(|i| EpisodeResult {
                    episode: i,
                    env_seed: p.env_seed(stage, seed, i as u64).unwrap(),
                    success: win(i),
                    steps: 100,
                    max_coverage: 0.5,
                    final_coverage: 0.5,
                    decisions: 100,
                    mean_tvd: None,
                    mean_sigma: None,
                    mean_latent_diff: None,
                })
                .collect(),
        }
    }

    /// Three seeds of `stage` (50 tuning or 200 test episodes each).
    fn seeds(
        stage: Stage,
        ah: usize,
        noise: f64,
        spec: SelectorSpec,
        win: impl Fn(u64, usize) -> bool,
    ) -> Vec<UnitRecord> {
        let n = if stage == Stage::Tuning { 50 } else { 200 };
        (0..3)
            .map(|k| rec(stage, ah, noise, spec, k, n, |i| win(k, i)))
            .collect()
    }

    fn tv(s: f64, bins: usize) -> SelectorSpec {
        SelectorSpec::TvBid { s, bins }
    }

    fn params() -> ReportParams {
        ReportParams {
            bootstrap_resamples: 500,
            paired: PairedParams {
                resamples: 2000,
                ..Default::default()
            },
        }
    }

    /// Tuning: tv(2,8) best on average (30, 30 of 50) over tv(1,12) (40, 10), though tv(1,12) has the
    /// best single cell. Test: tv(0.5,5) beats both (must not be picked: it was never tuned), tv(2,8)
    /// succeeds on 120 of 200 in seed 0, 110 in seeds 1–2, at both η.
    fn tuned_fixture() -> (Vec<UnitRecord>, Vec<UnitRecord>) {
        let mut tuning = Vec::new();
        for (noise, a, b) in [(0.0, 30, 40), (1.0, 30, 10)] {
            tuning.extend(seeds(Stage::Tuning, 1, noise, tv(2.0, 8), |_, i| i < a));
            tuning.extend(seeds(Stage::Tuning, 1, noise, tv(1.0, 12), |_, i| i < b));
        }
        let mut test = Vec::new();
        for noise in [0.0, 1.0] {
            test.extend(seeds(
                Stage::Test,
                1,
                noise,
                SelectorSpec::Random,
                |_, i| i < 80,
            ));
            test.extend(seeds(
                Stage::Test,
                1,
                noise,
                SelectorSpec::BidReference,
                |_, i| i < 100,
            ));
            test.extend(seeds(Stage::Test, 1, noise, tv(2.0, 8), |k, i| {
                i < if k == 0 { 120 } else { 110 }
            }));
            test.extend(seeds(Stage::Test, 1, noise, tv(1.0, 12), |_, i| i < 90));
            test.extend(seeds(Stage::Test, 1, noise, tv(0.5, 5), |_, i| i < 190));
            test.extend(seeds(Stage::Test, 1, noise, SelectorSpec::Ema, |_, i| {
                i < 70
            }));
        }
        (tuning, test)
    }

    fn line<'a>(r: &'a ProtocolReport, label: &str) -> Option<&'a Table1Line> {
        r.table1.iter().find(|l| l.label == label)
    }

    #[test]
    fn tuned_configuration_is_chosen_on_tuning_and_reported_on_test() {
        let (tuning, test) = tuned_fixture();
        let r = build(&tuning, &test, &protocol(), &params()).unwrap();
        assert_eq!(r.selections.len(), 1);
        assert_eq!(r.selections[0].spec, tv(2.0, 8));
        let tuned = line(&r, "TV-BID (tuned)").unwrap();
        for c in &tuned.cells {
            let s = c.ours.as_ref().unwrap();
            assert_eq!(s.config.selector, tv(2.0, 8));
            assert_eq!(s.episodes, 600);
            assert_eq!(s.success_per_seed, vec![60.0, 55.0, 55.0]);
            // numpy: np.mean([60, 55, 55]) = 56.666…, np.std([60, 55, 55], ddof=1) = 2.886751345948129
            assert!((s.success_mean - 170.0 / 3.0).abs() < 1e-12);
            assert!((s.success_std - 2.886751345948129).abs() < 1e-12);
            assert!(s.success_ci.0 < s.success_mean && s.success_mean < s.success_ci.1);
        }
        let fixed = line(&r, "TV-BID (paper's s = 1, b = 12, fixed)").unwrap();
        assert_eq!(
            fixed.cells[1].ours.as_ref().unwrap().config.selector,
            PAPER_TV_BID
        );
        // Baselines present in the test records get rows; absent ones do not.
        assert!(line(&r, "EMA sampler (bid_lerobot, β = 0.25)").is_some());
        assert!(line(&r, "Temporal ensembling (ACT, m = 0.01)").is_none());
        assert!(line(&r, "Coherence only").is_none());
        assert!(line(&r, "SW-BID (tuned)").is_none());
        assert_eq!(r.test_episodes_per_cell, (600, 600));
        let md = r.table1_markdown();
        assert!(md.contains("ddof = 1") && md.contains("(s=2 b=8)"), "{md}");
        assert!(
            r.selections_markdown()
                .contains("runner-up tv-bid(s=1,b=12)")
        );
        // The grid-sensitivity table is the per-cell best on tuning episodes: tv(1,12) at η = 0 (80 %).
        let g = &r.grid_sensitivity;
        let best0 = g
            .iter()
            .find(|l| l.label.starts_with("TVD-BID"))
            .unwrap()
            .cells[0]
            .ours
            .as_ref()
            .unwrap();
        assert_eq!(
            (best0.config.selector, best0.success_mean),
            (tv(1.0, 12), 80.0)
        );
        assert!(
            r.grid_sensitivity_markdown()
                .contains("selected and measured on tuning episodes")
        );
        // The report round-trips through JSON (tables.json).
        let json = serde_json::to_string(&r).unwrap();
        let back: ProtocolReport = serde_json::from_str(&json).unwrap();
        assert_eq!(back.selections, r.selections);
    }

    #[test]
    fn swapped_or_incomplete_stores_are_errors() {
        let (tuning, test) = tuned_fixture();
        let e = build(&test, &tuning, &protocol(), &params()).unwrap_err();
        assert!(e.to_string().contains("start state"), "{e}");
        // A tuned configuration that was never run on the test start states.
        let no_tuned: Vec<UnitRecord> = test
            .iter()
            .filter(|r| r.unit.config.selector != tv(2.0, 8))
            .cloned()
            .collect();
        let e = build(&tuning, &no_tuned, &protocol(), &params()).unwrap_err();
        assert!(
            e.to_string()
                .contains("tv-bid(s=2,b=8) at AH = 1 has no test episodes"),
            "{e}"
        );
    }

    #[test]
    fn paired_claims_hold_contradict_or_detect_nothing() {
        let sw = SelectorSpec::SwBid {
            s: 1.0,
            bins: 12,
            window: 4,
        };
        let mut tuning = Vec::new();
        tuning.extend(seeds(Stage::Tuning, 1, 1.0, tv(2.0, 8), |_, i| i < 25));
        tuning.extend(seeds(Stage::Tuning, 1, 1.0, sw, |_, i| i < 25));
        // Per seed of 200: official BID wins 0..100; TV-BID 0..130 (30 more, none fewer); the paper-mix
        // BID 0..160 (30 more than TV-BID); SW-BID 20..120 (20 discordant each way with official BID).
        let mut test = Vec::new();
        test.extend(seeds(
            Stage::Test,
            1,
            1.0,
            SelectorSpec::BidReference,
            |_, i| i < 100,
        ));
        test.extend(seeds(Stage::Test, 1, 1.0, tv(2.0, 8), |_, i| i < 130));
        test.extend(seeds(Stage::Test, 1, 1.0, SelectorSpec::Bid, |_, i| {
            i < 160
        }));
        test.extend(seeds(Stage::Test, 1, 1.0, sw, |_, i| {
            (20..120).contains(&i)
        }));
        let r = build(&tuning, &test, &protocol(), &params()).unwrap();
        let claim = |s: &str| r.claims.iter().find(|c| c.statement == s).unwrap();
        let holds =
            claim("Closed loop (AH = 1): TV-BID (tuned) beats BID (official) under noise (η > 0)");
        assert_eq!(holds.verdict, "holds");
        let p = holds.cells[0].comparison.as_ref().unwrap();
        assert_eq!((p.pairs, p.a_only, p.b_only), (600, 90, 0));
        assert!((p.diff_pp - 15.0).abs() < 1e-9);
        // scipy: stats.binomtest(0, 90, 0.5).pvalue = 2 · 0.5**90 = 1.6155871338926322e-27
        assert!(
            (p.mcnemar_p / 1.6155871338926322e-27 - 1.0).abs() < 1e-9,
            "{}",
            p.mcnemar_p
        );
        let contra =
            claim("Closed loop (AH = 1): TV-BID (tuned) beats BID (paper mix) under noise (η > 0)");
        assert_eq!(contra.verdict, "contradicted");
        assert_eq!(
            contra.cells[0].comparison.as_ref().unwrap().verdict,
            PairedVerdict::Contradicted
        );
        let none =
            claim("Closed loop (AH = 1): SW-BID (tuned) beats BID (official) under noise (η > 0)");
        assert_eq!(none.verdict, "no difference detected");
        let n = none.cells[0].comparison.as_ref().unwrap();
        assert_eq!((n.a_only, n.b_only, n.mcnemar_p), (60, 60, 1.0));
        let PairedVerdict::NoDifferenceDetected { mde_pp: Some(mde) } = n.verdict else {
            panic!("{:?}", n.verdict)
        };
        // 120 discordant of 600 (ψ = 0.2), as in paired::tests: 5.105 points.
        assert!((mde - 5.10492762831693).abs() < 1e-6, "{mde}");
        // The paper's fixed configuration was not run on the test states: not run, not an error.
        let fixed = claim(
            "Closed loop (AH = 1): TV-BID (s = 1, b = 12) beats BID (official) under noise (η > 0)",
        );
        assert_eq!(fixed.verdict, "not run");
        let md = r.claims_markdown();
        assert!(
            md.contains("| holds |") && md.contains("| contradicted |"),
            "{md}"
        );
        assert!(
            md.contains("no difference detected") && md.contains("| 5.1 |"),
            "{md}"
        );
    }

    #[test]
    fn overall_verdicts_combine_cells() {
        let cell = |verdict| ClaimCell {
            ah: 1,
            noise: 1.0,
            a: RunConfig {
                ah: 1,
                noise: 1.0,
                selector: SelectorSpec::Random,
            },
            b: RunConfig {
                ah: 1,
                noise: 1.0,
                selector: SelectorSpec::Bid,
            },
            comparison: Some(PairedComparison {
                pairs: 10,
                seeds: 1,
                success_a: 0.0,
                success_b: 0.0,
                a_only: 0,
                b_only: 0,
                diff_pp: 0.0,
                ci_pp: (0.0, 0.0),
                mcnemar_p: 1.0,
                mde_pp: None,
                verdict,
            }),
        };
        let (h, c, n) = (
            PairedVerdict::Holds,
            PairedVerdict::Contradicted,
            PairedVerdict::NoDifferenceDetected { mde_pp: None },
        );
        assert_eq!(overall(&[cell(h), cell(h)], false), "holds");
        assert_eq!(overall(&[cell(h), cell(n)], false), "mixed");
        assert_eq!(overall(&[cell(h), cell(h), cell(n)], true), "holds");
        assert_eq!(overall(&[cell(h), cell(h), cell(c)], true), "mixed");
        assert_eq!(overall(&[cell(c), cell(c)], false), "contradicted");
        assert_eq!(
            overall(&[cell(n), cell(n)], false),
            "no difference detected"
        );
        assert_eq!(overall(&[], false), "not run");
    }

    #[test]
    fn success_vs_noise_figure_has_bands_for_the_tuned_rows() {
        let (tuning, test) = tuned_fixture();
        let r = build(&tuning, &test, &protocol(), &params()).unwrap();
        let dir = std::env::temp_dir().join(format!("eval-protocol-fig-{}", std::process::id()));
        let out = success_vs_noise_figures(&r, &test, &dir, 200).unwrap();
        assert_eq!(out.len(), 1);
        let svg = std::fs::read_to_string(&out[0].svg).unwrap();
        assert!(svg.contains("TV-BID (tuned: tv-bid(s=2,b=8))") && svg.contains("vanilla"));
        assert!(svg.contains("<polygon"), "no CI band drawn");
        assert!(out[0].png.exists());
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
