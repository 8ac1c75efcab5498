//! The study's table: per configuration, row, AH and η the success rate with its 95 % interval, the
//! executed-noise size, the mean TVD (beside the paper's Table 2), the multimodality share and the
//! diversity figures ([`crate::rollouts::diversity`]); per AH and η the paired difference BID (official)
//! − vanilla with its 95 % interval; per configuration the demonstrations' facts, which paper-regime
//! targets it meets, and the configuration the written-down rule ([`StudyTable::choose`]) picks.

use serde::{Deserialize, Serialize};

use crate::protocol::paper::TABLE2;
use crate::protocol::stats::bootstrap_ci;
use crate::reproduce::demos::DemoFacts;
use crate::rollouts::diversity::Diversity;
use crate::rollouts::records::UnitRecord;

/// The paper-regime targets (docs/regime.md, "The rule"): the samples spread, vanilla (the first row)
/// stays good, and BID (official) beats vanilla.
pub const TARGETS: RegimeTargets = RegimeTargets {
    spread_px: 10.0,
    grid_tvd: 0.45,
    ah1_clean: 50.0,
    ah1_heavy: 35.0,
    ah3_clean: 45.0,
    bid_margin_pp: 3.0,
};

/// Thresholds of the paper's regime (the official VQ-BeT's curves, the paper's Table 2, and BID's
/// margin over vanilla on the official policy).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct RegimeTargets {
    /// Vanilla's end spread at AH = 1, η = 0 (px), at least — or:
    pub spread_px: f64,
    /// vanilla's fixed-grid TVD at AH = 1, η = 0, at least.
    pub grid_tvd: f64,
    /// Vanilla success at AH = 1, η = 0 (%), at least.
    pub ah1_clean: f64,
    /// Vanilla success at AH = 1, η = 1.5 (%), at least.
    pub ah1_heavy: f64,
    /// Vanilla success at AH = 3, η = 0 (%), at least.
    pub ah3_clean: f64,
    /// BID (official) − vanilla at AH = 1, averaged over the study's η (points), at least.
    pub bid_margin_pp: f64,
}

/// Names of the five targets, in [`StudyTable::targets`] order.
pub const TARGET_NAMES: [&str; 5] = [
    "spread",
    "AH 1 η 0",
    "AH 1 η 1.5",
    "AH 3 η 0",
    "BID − vanilla",
];

/// A configuration against the targets: its value and the threshold of each (`None`: the grid lacks
/// the cell).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TargetCheck {
    /// Per target (see [`TARGET_NAMES`]): (value, threshold, met). The spread target's value is its
    /// larger relative attainment of the two (end spread / 10 px, grid TVD / 0.45), threshold 1.
    pub checks: [Option<(f64, f64, bool)>; 5],
}

impl TargetCheck {
    /// Targets met.
    pub fn met(&self) -> usize {
        self.checks.iter().flatten().filter(|c| c.2).count()
    }

    /// Sum over the targets of the relative shortfall `max(0, (threshold − value) / scale)`, scale the
    /// threshold (10 points for the BID margin); a missing cell counts 1.
    pub fn shortfall(&self) -> f64 {
        self.checks
            .iter()
            .enumerate()
            .map(|(i, c)| match c {
                None => 1.0,
                Some((v, t, _)) => {
                    let scale = if i == 4 { 10.0 } else { *t };
                    ((t - v) / scale).max(0.0)
                }
            })
            .sum()
    }
}

/// The paired difference BID (official) − vanilla in one configuration at (AH, η).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct StudyPaired {
    /// Configuration name.
    pub config: String,
    /// Action horizon.
    pub ah: usize,
    /// Noise level η.
    pub noise: f64,
    /// Success difference, points.
    pub diff_pp: f64,
    /// 95 % paired bootstrap interval, points.
    pub ci_pp: (f64, f64),
}

/// One cell: a configuration's row at (AH, η).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct StudyCell {
    /// Configuration name.
    pub config: String,
    /// Row label.
    pub row: String,
    /// Action horizon.
    pub ah: usize,
    /// Noise level η.
    pub noise: f64,
    /// Episodes.
    pub episodes: usize,
    /// Successful episodes.
    pub successes: usize,
    /// Success rate, %.
    pub success: f64,
    /// 95 % bootstrap interval of the success rate (episodes resampled within seeds), %.
    pub ci: (f64, f64),
    /// Mean over episodes of the per-episode mean TVD̄ (selectors that estimate one).
    pub mean_tvd: Option<f64>,
    /// Mean |offset| the noise added to the executed actions, px.
    pub noise_px: Option<f64>,
    /// Mean over episodes of the share of multimodal decisions.
    pub multimodal: Option<f64>,
    /// Means over episodes of the diversity figures.
    #[serde(default)]
    pub diversity: Option<Diversity>,
}

/// The whole study.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct StudyTable {
    /// Row labels in order (the first is the vanilla row of the targets).
    pub rows: Vec<String>,
    /// Action horizons.
    pub ah: Vec<usize>,
    /// Noise levels.
    pub noise: Vec<f64>,
    /// Configuration names in order, with their demonstrations' facts.
    pub configs: Vec<(String, DemoFacts)>,
    /// Configurations of the study whose grid is not complete (a partial table).
    #[serde(default)]
    pub not_run: Vec<String>,
    /// Every cell, configuration-major.
    pub cells: Vec<StudyCell>,
    /// The label of the BID (official) row the paired differences use (`None`: the study has none).
    #[serde(default)]
    pub bid_row: Option<String>,
    /// BID (official) − vanilla per configuration, AH and η.
    #[serde(default)]
    pub paired: Vec<StudyPaired>,
}

impl StudyCell {
    /// The cell of `records` (one configuration's units of one run configuration, seed order).
    pub fn of(
        config: &str,
        row: &str,
        ah: usize,
        noise: f64,
        records: &[&UnitRecord],
        resamples: usize,
    ) -> Self {
        let mut by_seed: Vec<(u64, Vec<bool>)> = Vec::new();
        let (mut tvd, mut px, mut mm) = (Vec::new(), Vec::new(), Vec::new());
        let mut div = Vec::new();
        for r in records {
            let slot = match by_seed.iter().position(|(s, _)| *s == r.unit.seed) {
                Some(i) => i,
                None => {
                    by_seed.push((r.unit.seed, Vec::new()));
                    by_seed.len() - 1
                }
            };
            for e in &r.episodes {
                by_seed[slot].1.push(e.success);
                tvd.extend(e.mean_tvd);
                px.extend(e.noise_size.map(|n| n.mean_px));
                mm.extend(e.multimodal_share);
                div.extend(e.diversity);
            }
        }
        let groups: Vec<Vec<bool>> = by_seed.into_iter().map(|(_, g)| g).collect();
        let episodes: usize = groups.iter().map(Vec::len).sum();
        let successes = groups.iter().flatten().filter(|&&s| s).count();
        let (lo, hi) = bootstrap_ci(&groups, resamples, 0);
        let mean = |v: &[f64]| (!v.is_empty()).then(|| v.iter().sum::<f64>() / v.len() as f64);
        Self {
            config: config.into(),
            row: row.into(),
            ah,
            noise,
            episodes,
            successes,
            success: 100.0 * successes as f64 / episodes.max(1) as f64,
            ci: (lo, hi),
            mean_tvd: mean(&tvd),
            noise_px: mean(&px),
            multimodal: mean(&mm),
            diversity: Diversity::mean_of(&div),
        }
    }
}

impl StudyTable {
    /// The cell of (`config`, `row`, `ah`, `noise`).
    pub fn cell(&self, config: &str, row: &str, ah: usize, noise: f64) -> Option<&StudyCell> {
        self.cells
            .iter()
            .find(|c| c.config == config && c.row == row && c.ah == ah && c.noise == noise)
    }

    /// The paired difference of `config` at (AH, η).
    pub fn paired(&self, config: &str, ah: usize, noise: f64) -> Option<&StudyPaired> {
        self.paired
            .iter()
            .find(|p| p.config == config && p.ah == ah && p.noise == noise)
    }

    /// BID (official) − vanilla at AH = 1, averaged over the study's η (`None` if a cell is missing).
    pub fn bid_margin(&self, config: &str) -> Option<f64> {
        let d: Option<Vec<f64>> = self
            .noise
            .iter()
            .map(|&n| self.paired(config, 1, n).map(|p| p.diff_pp))
            .collect();
        d.filter(|d| !d.is_empty())
            .map(|d| d.iter().sum::<f64>() / d.len() as f64)
    }

    /// `config` against the five targets ([`TARGETS`]): vanilla's spread (end spread or grid TVD) at
    /// AH 1 η 0, vanilla at AH 1 η 0 and η 1.5 and at AH 3 η 0, BID (official) − vanilla at AH 1.
    pub fn targets(&self, config: &str) -> TargetCheck {
        let t = TARGETS;
        let vanilla = self.rows.first().map(String::as_str).unwrap_or("");
        let s = |ah, eta, thr: f64| {
            self.cell(config, vanilla, ah, eta)
                .map(|c| (c.success, thr, c.success >= thr))
        };
        let spread = self
            .cell(config, vanilla, 1, 0.0)
            .and_then(|c| c.diversity)
            .map(|d| {
                let a = d.end_spread_px / t.spread_px;
                let b = d.grid_tvd.map_or(0.0, |x| x / t.grid_tvd);
                let v = a.max(b);
                (v, 1.0, v >= 1.0)
            });
        let margin = self
            .bid_margin(config)
            .map(|m| (m, t.bid_margin_pp, m >= t.bid_margin_pp));
        TargetCheck {
            checks: [
                spread,
                s(1, 0.0, t.ah1_clean),
                s(1, 1.5, t.ah1_heavy),
                s(3, 0.0, t.ah3_clean),
                margin,
            ],
        }
    }

    /// The rule that chooses the regime (docs/regime.md, "The rule"), written before the screen ran:
    /// the configuration meeting the most targets; among equals, the smallest summed relative
    /// shortfall ([`TargetCheck::shortfall`]); then the larger BID margin; then the first in the file.
    pub fn choose(&self) -> Option<&str> {
        let mut best: Option<(&str, usize, f64, f64)> = None;
        for (name, _) in &self.configs {
            let c = self.targets(name);
            let key = (
                c.met(),
                c.shortfall(),
                self.bid_margin(name).unwrap_or(f64::MIN),
            );
            let better = match best {
                None => true,
                Some((_, m, sh, bm)) => {
                    key.0 > m
                        || (key.0 == m && key.1 < sh)
                        || (key.0 == m && key.1 == sh && key.2 > bm)
                }
            };
            if better {
                best = Some((name, key.0, key.1, key.2));
            }
        }
        best.map(|b| b.0)
    }

    /// The table as Markdown: success with intervals, mean TVD beside the paper's Table 2, and per
    /// configuration its demonstrations, noise size, multimodality and targets.
    pub fn to_markdown(&self) -> String {
        let mut out = String::new();
        if !self.not_run.is_empty() {
            out.push_str(&format!(
                "Partial table: not run yet: {}.\n\n",
                self.not_run.join(", ")
            ));
        }
        let cols: Vec<(usize, f64)> = self
            .ah
            .iter()
            .flat_map(|&a| self.noise.iter().map(move |&n| (a, n)))
            .collect();
        let header = |first: &str| {
            let mut h = format!("| {first} |");
            for (a, n) in &cols {
                h.push_str(&format!(" AH {a} η {n} |"));
            }
            h.push_str(&format!("\n|---|{}\n", "---|".repeat(cols.len())));
            h
        };
        out.push_str("### Success % [95 % CI]\n\n");
        out.push_str(&header("configuration / row"));
        for (name, _) in &self.configs {
            for row in &self.rows {
                out.push_str(&format!("| {name} / {row} |"));
                for &(a, n) in &cols {
                    match self.cell(name, row, a, n) {
                        Some(c) => out.push_str(&format!(
                            " {:.1} [{:.0}, {:.0}] |",
                            c.success, c.ci.0, c.ci.1
                        )),
                        None => out.push_str(" – |"),
                    }
                }
                out.push('\n');
            }
        }
        // The row that estimates a TVD (TV-BID): the first whose cells carry one.
        let tvd_row = self
            .rows
            .iter()
            .find(|r| {
                self.cells
                    .iter()
                    .any(|c| &c.row == *r && c.mean_tvd.is_some())
            })
            .or(self.rows.last())
            .cloned()
            .unwrap_or_default();
        out.push_str(&format!(
            "\n### Mean TVD of `{tvd_row}` (the paper's Table 2 first)\n\n"
        ));
        out.push_str(&header("configuration"));
        out.push_str("| paper, Table 2 |");
        for &(a, n) in &cols {
            match TABLE2.iter().find(|r| r.ah == a && r.noise == n) {
                Some(r) => out.push_str(&format!(" {:.2} |", r.tvd)),
                None => out.push_str(" – |"),
            }
        }
        out.push('\n');
        for (name, _) in &self.configs {
            out.push_str(&format!("| {name} |"));
            for &(a, n) in &cols {
                match self.cell(name, &tvd_row, a, n).and_then(|c| c.mean_tvd) {
                    Some(t) => out.push_str(&format!(" {t:.2} |")),
                    None => out.push_str(" – |"),
                }
            }
            out.push('\n');
        }
        let vanilla = self.rows.first().cloned().unwrap_or_default();
        let opt = |x: Option<f64>, d: usize| x.map_or("–".to_string(), |v| format!("{v:.d$}"));
        out.push_str(&format!(
            "\n### Diversity of `{vanilla}`'s samples: end spread px / fixed-grid TVD (b = 12)\n\n"
        ));
        out.push_str(&header("configuration"));
        for (name, _) in &self.configs {
            out.push_str(&format!("| {name} |"));
            for &(a, n) in &cols {
                match self.cell(name, &vanilla, a, n).and_then(|c| c.diversity) {
                    Some(d) => out.push_str(&format!(
                        " {:.1} / {} |",
                        d.end_spread_px,
                        opt(d.grid_tvd, 2)
                    )),
                    None => out.push_str(" – |"),
                }
            }
            out.push('\n');
        }
        if let Some(bid) = &self.bid_row {
            out.push_str(&format!(
                "\n### `{bid}`: share of samples ending > 5 px from its chosen chunk · the weak policy's end spread px · `{bid}` − `{vanilla}` (points [95 % paired CI])\n\n"
            ));
            out.push_str(&header("configuration"));
            for (name, _) in &self.configs {
                out.push_str(&format!("| {name} |"));
                for &(a, n) in &cols {
                    let d = self.cell(name, bid, a, n).and_then(|c| c.diversity);
                    let (apart, weak) = (
                        opt(d.map(|d| d.apart_share), 2),
                        opt(d.and_then(|d| d.weak_spread_px), 1),
                    );
                    match self.paired(name, a, n) {
                        Some(p) => out.push_str(&format!(
                            " {apart} · {weak} · {:+.1} [{:+.0}, {:+.0}] |",
                            p.diff_pp, p.ci_pp.0, p.ci_pp.1
                        )),
                        None => out.push_str(&format!(" {apart} · {weak} |")),
                    }
                }
                out.push('\n');
            }
        }
        let heavy = self.noise.iter().copied().fold(0.0f64, f64::max);
        let t = TARGETS;
        out.push_str(&format!(
            "\n### Configurations\n\nNoise size: mean |offset| of the executed actions of `{vanilla}` at AH 1, η {heavy}. \
             Multimodal: share of `{vanilla}`'s decisions at AH 1, η 0 whose samples split in two modes. \
             Targets ({}): end spread ≥ {} px or grid TVD ≥ {} at AH 1 η 0 (shown: the better of the two as a share of its target); \
             vanilla AH 1 η 0 ≥ {} %, AH 1 η 1.5 ≥ {} %, AH 3 η 0 ≥ {} %; BID − vanilla at AH 1, mean over η, ≥ {:+} points.\n\n\
             | configuration | demos solved / run | mean length | step p50 / p90 px | diversity | noise size px | multimodal | spread | BID − vanilla (AH 1) | targets met |\n\
             |---|---|---|---|---|---|---|---|---|---|\n",
            TARGET_NAMES.join(", "),
            t.spread_px,
            t.grid_tvd,
            t.ah1_clean,
            t.ah1_heavy,
            t.ah3_clean,
            t.bid_margin_pp
        ));
        for (name, d) in &self.configs {
            let c = self.targets(name);
            let marks: Vec<&str> = c
                .checks
                .iter()
                .map(|m| match m {
                    Some((_, _, true)) => "yes",
                    Some((_, _, false)) => "no",
                    None => "–",
                })
                .collect();
            out.push_str(&format!(
                "| {name} | {} / {} | {:.0} | {:.1} / {:.1} | {} | {} | {} | {} | {} | {} ({}/5) |\n",
                d.solved,
                d.run,
                d.mean_length,
                d.step_p50_p90.0,
                d.step_p50_p90.1,
                opt(d.diversity, 2),
                opt(
                    self.cell(name, &vanilla, 1, heavy).and_then(|c| c.noise_px),
                    1
                ),
                opt(
                    self.cell(name, &vanilla, 1, 0.0).and_then(|c| c.multimodal),
                    3
                ),
                opt(c.checks[0].map(|x| x.0), 2),
                opt(self.bid_margin(name), 1),
                marks.join(" "),
                c.met()
            ));
        }
        if let Some(pick) = self.choose() {
            let c = self.targets(pick);
            out.push_str(&format!(
                "\nThe rule picks **{pick}**: {} of 5 targets met, summed relative shortfall {:.2}.\n",
                c.met(),
                c.shortfall()
            ));
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cell(
        config: &str,
        row: &str,
        ah: usize,
        noise: f64,
        success: f64,
        spread: f64,
    ) -> StudyCell {
        StudyCell {
            config: config.into(),
            row: row.into(),
            ah,
            noise,
            episodes: 100,
            successes: success as usize,
            success,
            ci: (success - 10.0, success + 10.0),
            mean_tvd: None,
            noise_px: None,
            multimodal: None,
            diversity: Some(Diversity {
                end_spread_px: spread,
                apart_share: 0.5,
                grid_tvd: Some(0.2),
                weak_spread_px: None,
            }),
        }
    }

    /// Two configurations: `wide` spreads and keeps vanilla good but BID loses; `tight` meets the three
    /// success targets and nothing else.
    fn table() -> StudyTable {
        let mut cells = Vec::new();
        let mut paired = Vec::new();
        for (name, spread, s, margin) in [("tight", 2.0, 60.0, 0.0), ("wide", 20.0, 60.0, -10.0)] {
            for ah in [1, 3] {
                for noise in [0.0, 1.5] {
                    cells.push(cell(name, "vanilla", ah, noise, s, spread));
                    cells.push(cell(name, "BID", ah, noise, s + margin, spread));
                    paired.push(StudyPaired {
                        config: name.into(),
                        ah,
                        noise,
                        diff_pp: margin,
                        ci_pp: (margin - 5.0, margin + 5.0),
                    });
                }
            }
        }
        StudyTable {
            rows: vec!["vanilla".into(), "BID".into()],
            ah: vec![1, 3],
            noise: vec![0.0, 1.5],
            configs: vec![
                ("tight".into(), DemoFacts::default()),
                ("wide".into(), DemoFacts::default()),
            ],
            not_run: vec![],
            cells,
            bid_row: Some("BID".into()),
            paired,
        }
    }

    #[test]
    fn targets_read_the_spread_the_success_cells_and_the_bid_margin() {
        let t = table();
        let tight = t.targets("tight");
        assert_eq!(tight.met(), 3);
        assert_eq!(tight.checks[0].map(|c| c.2), Some(false));
        assert_eq!(tight.checks[4], Some((0.0, 3.0, false)));
        let wide = t.targets("wide");
        assert_eq!(wide.met(), 4);
        // Spread: 20 px of 10 is twice the target; grid TVD 0.2 of 0.45 counts less.
        assert!((wide.checks[0].unwrap().0 - 2.0).abs() < 1e-12);
        assert_eq!(t.bid_margin("wide"), Some(-10.0));
        // Shortfall: only the BID margin misses, by 13 points of a 10-point scale.
        assert!((wide.shortfall() - 1.3).abs() < 1e-12);
    }

    #[test]
    fn the_rule_prefers_more_targets_then_the_smaller_shortfall() {
        let mut t = table();
        assert_eq!(t.choose(), Some("wide"));
        // With the spread equal, both meet 3 targets; `tight` falls shorter (0.56 + 0.3 against 0.56 + 1.3).
        for c in &mut t.cells {
            if c.config == "wide" {
                c.diversity.as_mut().unwrap().end_spread_px = 2.0;
            }
        }
        assert_eq!(t.targets("wide").met(), 3);
        assert_eq!(t.choose(), Some("tight"));
        assert!(t.to_markdown().contains("The rule picks **tight**"));
    }
}
