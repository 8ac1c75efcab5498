//! The study's table: per configuration, row, AH and η the success rate with its 95 % interval, the
//! executed-noise size, the mean TVD (beside the paper's Table 2) and the multimodality share; per
//! configuration the demonstrations' facts and which paper-regime targets it meets.

use serde::{Deserialize, Serialize};

use crate::protocol::paper::TABLE2;
use crate::protocol::stats::bootstrap_ci;
use crate::reproduce::demos::DemoFacts;
use crate::rollouts::records::UnitRecord;

/// The paper-regime targets: vanilla (the first row) at AH = 1 η = 0 and η = 1.5, at AH = 3 η = 0, in
/// %; the TVD row's mean TVD at AH = 1 η = 0.
pub const TARGETS: RegimeTargets = RegimeTargets {
    ah1_clean: 50.0,
    ah1_heavy: 35.0,
    ah3_clean: 50.0,
    tvd_ah1_clean: 0.4,
};

/// Thresholds of the paper's regime (the official VQ-BeT's curves and the paper's Table 2).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct RegimeTargets {
    /// Vanilla success at AH = 1, η = 0 (%), at least.
    pub ah1_clean: f64,
    /// Vanilla success at AH = 1, η = 1.5 (%), at least.
    pub ah1_heavy: f64,
    /// Vanilla success at AH = 3, η = 0 (%), at least.
    pub ah3_clean: f64,
    /// TV-BID's mean TVD at AH = 1, η = 0, at least.
    pub tvd_ah1_clean: f64,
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

    /// Which targets `config` meets (`None` where the grid lacks the cell): vanilla AH 1 η 0, AH 1
    /// η 1.5, AH 3 η 0, the last row's TVD at AH 1 η 0.
    pub fn targets_met(&self, config: &str) -> [Option<bool>; 4] {
        let t = TARGETS;
        let vanilla = self.rows.first().map(String::as_str).unwrap_or("");
        let tvd_row = self.rows.last().map(String::as_str).unwrap_or("");
        let s = |ah, eta| self.cell(config, vanilla, ah, eta).map(|c| c.success);
        [
            s(1, 0.0).map(|x| x >= t.ah1_clean),
            s(1, 1.5).map(|x| x >= t.ah1_heavy),
            s(3, 0.0).map(|x| x >= t.ah3_clean),
            self.cell(config, tvd_row, 1, 0.0)
                .and_then(|c| c.mean_tvd)
                .map(|x| x >= t.tvd_ah1_clean),
        ]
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
        let tvd_row = self.rows.last().cloned().unwrap_or_default();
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
        let heavy = self.noise.iter().copied().fold(0.0f64, f64::max);
        out.push_str(&format!(
            "\n### Configurations\n\nNoise size: mean |offset| of the executed actions of `{vanilla}` at AH 1, η {heavy}. \
             Multimodal: share of `{vanilla}`'s decisions at AH 1, η 0 whose samples split in two modes. \
             Targets: vanilla AH 1 η 0 ≥ {}, AH 1 η 1.5 ≥ {}, AH 3 η 0 ≥ {} %, TVD at AH 1 η 0 ≥ {}.\n\n\
             | configuration | demos solved / run | mean length | step p50 / p90 px | diversity | noise size px | multimodal | targets met |\n\
             |---|---|---|---|---|---|---|---|\n",
            TARGETS.ah1_clean, TARGETS.ah1_heavy, TARGETS.ah3_clean, TARGETS.tvd_ah1_clean
        ));
        let opt = |x: Option<f64>, d: usize| x.map_or("–".to_string(), |v| format!("{v:.d$}"));
        for (name, d) in &self.configs {
            let met = self.targets_met(name);
            let marks: Vec<&str> = met
                .iter()
                .map(|m| match m {
                    Some(true) => "yes",
                    Some(false) => "no",
                    None => "–",
                })
                .collect();
            out.push_str(&format!(
                "| {name} | {} / {} | {:.0} | {:.1} / {:.1} | {} | {} | {} | {} |\n",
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
                marks.join(" ")
            ));
        }
        out
    }
}
