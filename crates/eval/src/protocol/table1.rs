//! Table 1's rows and cells, and the grid-sensitivity table (the per-cell best of the grid).
//!
//! [`crate::protocol::claims::build`] fills [`Table1Line`]s with the tuned and fixed rows on test
//! episodes; [`grid_sensitivity`] fills them with the best configuration per cell on tuning episodes.

use serde::{Deserialize, Serialize};

use crate::protocol::paper;
use crate::protocol::summary::ConfigSummary;

/// Rows of Table 1, in print order: (row label, paper policy name, selector family).
const ROWS: [(&str, Option<&str>, &str); 7] = [
    ("Vanilla (first sample)", None, "random"),
    ("Coherence only", None, "coherence"),
    ("Contrast only", None, "contrast"),
    ("BID (paper mix, σ = 0.5)", Some("BID"), "bid"),
    ("BID (official algorithm)", Some("BID"), "bid-reference"),
    ("TVD-BID (best s, b)", Some("TVD-BID"), "tv-bid"),
    (
        "SW-BID (best s, b, CQ)",
        Some("Sliding Window-BID"),
        "sw-bid",
    ),
];

/// One cell of Table 1: our summary (if run) and the paper's (mean, std) (if reported).
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Table1Cell {
    /// Noise level η.
    pub noise: f64,
    /// Our summary for the chosen configuration.
    pub ours: Option<ConfigSummary>,
    /// The paper's (mean, std).
    pub paper: Option<(f64, f64)>,
}

/// One row of Table 1.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Table1Line {
    /// Action horizon.
    pub ah: usize,
    /// Row label.
    pub label: String,
    /// One cell per noise level.
    pub cells: Vec<Table1Cell>,
}

/// The best configuration of each family per {AH, η} cell of `summaries` (highest mean success over
/// seeds; ties to the earlier configuration in grid order), as Table 1 rows. Choosing the best of 16 (or
/// 64) configurations on the episodes it is measured on flatters them: the report labels this table
/// as grid sensitivity on tuning episodes, never Table 1.
pub fn grid_sensitivity(summaries: &[ConfigSummary]) -> Vec<Table1Line> {
    let mut ahs: Vec<usize> = summaries.iter().map(|s| s.config.ah).collect();
    ahs.sort_unstable();
    ahs.dedup();
    let mut noises: Vec<f64> = summaries.iter().map(|s| s.config.noise).collect();
    noises.sort_by(f64::total_cmp);
    noises.dedup();
    let mut lines = Vec::new();
    for &ah in &ahs {
        for (label, paper_name, family) in ROWS {
            let cells: Vec<Table1Cell> = noises
                .iter()
                .map(|&noise| {
                    let best = summaries
                        .iter()
                        .filter(|s| {
                            s.config.ah == ah
                                && s.config.noise == noise
                                && s.config.selector.name() == family
                        })
                        .fold(None::<&ConfigSummary>, |best, s| match best {
                            Some(b) if b.success_mean >= s.success_mean => Some(b),
                            _ => Some(s),
                        })
                        .cloned();
                    let col = paper::NOISE_LEVELS.iter().position(|&n| n == noise);
                    let paper = paper_name
                        .zip(col)
                        .and_then(|(p, c)| paper::reported_success(ah, p, c));
                    Table1Cell {
                        noise,
                        ours: best,
                        paper,
                    }
                })
                .collect();
            if cells.iter().any(|c| c.ours.is_some()) {
                lines.push(Table1Line {
                    ah,
                    label: label.to_string(),
                    cells,
                });
            }
        }
    }
    lines
}
