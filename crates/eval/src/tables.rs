//! Tables 1 and 2 of the paper, built from config summaries and rendered as Markdown beside the paper's.
//!
//! Table 1 (success %): the baselines as run, and for TV-BID and SW-BID the best configuration of the
//! sweep for each {AH, η} (highest mean success over seeds; ties to the earlier configuration in grid
//! order), as the paper chooses them. Choosing the best of 16 (or 64) configurations on the same episodes
//! flatters them: the report says so. Table 2 (average TVD̄, σ, latent difference) uses TV-BID with s = 1 —
//! the paper's σ column is tanh(TVD̄) — at the histogram resolution given (the paper's best, b = 12).

use serde::{Deserialize, Serialize};
use std::fmt::Write;

use crate::grid::{RunConfig, SelectorSpec};
use crate::paper;
use crate::results::ConfigSummary;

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

/// Builds Table 1 for the action horizons and noise levels present in `summaries`.
pub fn table1(summaries: &[ConfigSummary]) -> Vec<Table1Line> {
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
                        .and_then(|(p, c)| paper::table1(ah, p, c));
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

/// The swept hyper-parameters of a configuration, for a table cell (`s=1 b=12`).
fn config_note(c: &RunConfig) -> String {
    match c.selector {
        SelectorSpec::TvBid { s, bins } => format!(" (s={s} b={bins})"),
        SelectorSpec::SwBid { s, bins, window } => format!(" (s={s} b={bins} CQ={window})"),
        _ => String::new(),
    }
}

/// Renders Table 1 as Markdown: ours as `mean ± std [95 % CI]`, the paper's beside it.
pub fn table1_markdown(lines: &[Table1Line]) -> String {
    let Some(first) = lines.first() else {
        return "(no results)\n".to_string();
    };
    let mut out = String::new();
    let mut header = "| AH | policy |".to_string();
    let mut rule = "|---|---|".to_string();
    for c in &first.cells {
        write!(
            header,
            " η = {} (ours) | η = {} (paper) |",
            c.noise, c.noise
        )
        .unwrap();
        rule.push_str("---|---|");
    }
    writeln!(out, "{header}\n{rule}").unwrap();
    for l in lines {
        write!(out, "| {} | {} |", l.ah, l.label).unwrap();
        for c in &l.cells {
            match &c.ours {
                Some(s) => write!(
                    out,
                    " {:.1} ± {} [{:.1}, {:.1}]{} |",
                    s.success_mean,
                    fmt_std(s.success_std),
                    s.success_ci.0,
                    s.success_ci.1,
                    config_note(&s.config)
                )
                .unwrap(),
                None => out.push_str(" — |"),
            }
            match c.paper {
                Some((m, sd)) => write!(out, " {m:.2} ± {sd:.2} |").unwrap(),
                None => out.push_str(" — |"),
            }
        }
        out.push('\n');
    }
    out
}

/// One row of Table 2: ours and the paper's.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Table2Line {
    /// Action horizon.
    pub ah: usize,
    /// Noise level η.
    pub noise: f64,
    /// Our (TVD̄, σ, latent difference), from the chosen configuration.
    pub ours: Option<(Option<f64>, Option<f64>, Option<f64>)>,
    /// The configuration the row comes from.
    pub config: Option<String>,
    /// The paper's (TVD̄, σ, latent difference).
    pub paper: Option<(f64, f64, f64)>,
}

/// Builds Table 2 from the TV-BID runs with s = 1 and `bins` (falling back to the smallest s present).
pub fn table2(summaries: &[ConfigSummary], bins: usize) -> Vec<Table2Line> {
    let tv: Vec<&ConfigSummary> = summaries
        .iter()
        .filter(|s| matches!(s.config.selector, SelectorSpec::TvBid { bins: b, .. } if b == bins))
        .collect();
    let s_min = tv
        .iter()
        .filter_map(|s| match s.config.selector {
            SelectorSpec::TvBid { s, .. } => Some(s),
            _ => None,
        })
        .fold(f64::INFINITY, f64::min);
    let s_pick = if tv
        .iter()
        .any(|s| matches!(s.config.selector, SelectorSpec::TvBid { s, .. } if s == 1.0))
    {
        1.0
    } else {
        s_min
    };
    let mut keys: Vec<(usize, f64)> = tv.iter().map(|s| (s.config.ah, s.config.noise)).collect();
    keys.sort_by(|a, b| a.0.cmp(&b.0).then(a.1.total_cmp(&b.1)));
    keys.dedup();
    keys.into_iter()
        .map(|(ah, noise)| {
            let ours = tv.iter().find(|s| {
                s.config.ah == ah
                    && s.config.noise == noise
                    && matches!(s.config.selector, SelectorSpec::TvBid { s, .. } if s == s_pick)
            });
            let paper = paper::TABLE2
                .iter()
                .find(|r| r.ah == ah && r.noise == noise)
                .map(|r| (r.tvd, r.sigma, r.latent_diff));
            Table2Line {
                ah,
                noise,
                ours: ours.map(|s| (s.mean_tvd, s.mean_sigma, s.mean_latent_diff)),
                config: ours.map(|s| s.config.selector.label()),
                paper,
            }
        })
        .collect()
}

/// Renders Table 2 as Markdown.
pub fn table2_markdown(lines: &[Table2Line]) -> String {
    let f = |x: Option<f64>| x.map_or("—".to_string(), |v| format!("{v:.4}"));
    let mut out = String::from(
        "| AH | η | avg TVD̄ (ours) | (paper) | σ (ours) | (paper) | latent diff (ours) | (paper) | config |\n|---|---|---|---|---|---|---|---|---|\n",
    );
    for l in lines {
        let (t, s, d) = l.ours.unwrap_or((None, None, None));
        let (pt, ps, pd) = l
            .paper
            .map_or((None, None, None), |(a, b, c)| (Some(a), Some(b), Some(c)));
        writeln!(
            out,
            "| {} | {} | {} | {} | {} | {} | {} | {} | {} |",
            l.ah,
            l.noise,
            f(t),
            f(pt),
            f(s),
            f(ps),
            f(d),
            f(pd),
            l.config.as_deref().unwrap_or("—")
        )
        .unwrap();
    }
    out
}

/// A sample std for a table cell: one decimal, or "–" where one seed leaves it undefined.
fn fmt_std(std: f64) -> String {
    if std.is_finite() {
        format!("{std:.1}")
    } else {
        "–".into()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn summary(ah: usize, noise: f64, selector: SelectorSpec, mean: f64) -> ConfigSummary {
        ConfigSummary {
            config: RunConfig {
                ah,
                noise,
                selector,
            },
            success_per_seed: vec![mean; 3],
            success_mean: mean,
            success_std: 0.0,
            success_ci: (mean - 1.0, mean + 1.0),
            episodes: 30,
            mean_max_coverage: 0.9,
            mean_steps: 150.0,
            mean_tvd: Some(0.5),
            mean_sigma: Some(0.45),
            mean_latent_diff: Some(1.0),
        }
    }

    #[test]
    fn best_tv_bid_config_is_chosen_per_cell_with_ties_to_the_first() {
        let tv = |s, bins| SelectorSpec::TvBid { s, bins };
        let sums = vec![
            summary(1, 0.0, SelectorSpec::Bid, 50.0),
            summary(1, 0.0, tv(1.0, 5), 55.0),
            summary(1, 0.0, tv(2.0, 12), 60.0),
            summary(1, 0.0, tv(3.0, 12), 60.0),
            summary(1, 1.0, tv(1.0, 5), 40.0),
            summary(1, 1.0, tv(2.0, 12), 30.0),
        ];
        let t = table1(&sums);
        let tv_line = t.iter().find(|l| l.label.starts_with("TVD-BID")).unwrap();
        assert_eq!(
            tv_line.cells[0].ours.as_ref().unwrap().config.selector,
            tv(2.0, 12)
        );
        assert_eq!(
            tv_line.cells[1].ours.as_ref().unwrap().config.selector,
            tv(1.0, 5)
        );
        assert_eq!(tv_line.cells[0].paper, Some((64.0, 19.0)));
        let md = table1_markdown(&t);
        assert!(md.contains("60.0 ± 0.0 [59.0, 61.0] (s=2 b=12)"), "{md}");
        // Rows that were not run are left out.
        assert!(!md.contains("SW-BID"));
    }

    #[test]
    fn table2_uses_s_equal_one() {
        let sums = vec![
            summary(3, 1.0, SelectorSpec::TvBid { s: 2.0, bins: 12 }, 10.0),
            summary(3, 1.0, SelectorSpec::TvBid { s: 1.0, bins: 12 }, 10.0),
        ];
        let t = table2(&sums, 12);
        assert_eq!(t.len(), 1);
        assert_eq!(t[0].config.as_deref(), Some("tv-bid(s=1,b=12)"));
        assert_eq!(t[0].paper, Some((0.9510, 0.7393, 1.380)));
    }
}
