//! Tables as Markdown beside the paper's: Table 1 (from [`Table1Line`]s), Table 2 (average TVD̄, σ,
//! latent difference) and the executed noise's size per level.
//!
//! Table 2 uses TV-BID with s = 1 — the paper's σ column is tanh(TVD̄) — at the histogram resolution
//! given (the paper's best, b = 12).

use serde::{Deserialize, Serialize};
use std::fmt::Write;

use crate::protocol::paper;
use crate::protocol::summary::ConfigSummary;
use crate::protocol::table1::Table1Line;
use crate::rollouts::noise_size::NoiseSizeRow;
use crate::rollouts::spec::{RunConfig, SelectorSpec};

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

/// Renders the noise-size table as Markdown.
pub fn noise_size_markdown(rows: &[NoiseSizeRow]) -> String {
    let mut out = String::from(
        "Executed noise per level: ‖offset‖ added to the executed actions, pixels (mean over steps; p90 \
         as the step-weighted mean of per-episode 90th percentiles).\n\n\
         | AH | η | episodes | steps | mean ‖offset‖ (px) | p90 ‖offset‖ (px) |\n|---|---|---|---|---|---|\n",
    );
    for r in rows {
        writeln!(
            out,
            "| {} | {} | {} | {} | {:.2} | {:.2} |",
            r.ah, r.noise, r.episodes, r.steps, r.mean_px, r.p90_px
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
    use crate::protocol::table1::grid_sensitivity;
    use crate::rollouts::noise_size::{NoiseSize, noise_size_table};

    fn summary(ah: usize, noise: f64, selector: SelectorSpec, mean: f64) -> ConfigSummary {
        ConfigSummary {
            config: RunConfig {
                ah,
                noise,
                selector,
                temperature: None,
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
            diversity: None,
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
        let t = grid_sensitivity(&sums);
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

    #[test]
    fn noise_size_rows_render_with_two_decimals() {
        let size = |steps, mean_px, p90_px| NoiseSize {
            steps,
            mean_px,
            p90_px,
        };
        let rows = noise_size_table([(1, 1.0, size(5, 3.4, 8.0)), (1, 1.0, size(15, 1.0, 2.0))]);
        assert!(noise_size_markdown(&rows).contains("| 1 | 1 | 2 | 20 | 1.60 | 3.50 |"));
    }
}
