//! From stored records to the report's tables, figures and claims.
//!
//! Figure 1 (paper): average TVD̄ vs noise at AH = 1, one line per histogram resolution b (TV-BID, s = 1)
//! and one per window length CQ (SW-BID, s = 1, b = `fig_bins`). Figure 2: the same at AH = 3 for b only.
//! Figure 3 (ours): success vs noise per AH for the baselines and the best TV-BID / SW-BID configuration.

use std::path::Path;

use crate::claims;
use crate::error::Result;
use crate::figures::{LineChart, Rendered, Series};
use crate::grid::SelectorSpec;
use crate::results::ConfigSummary;
use crate::tables;

/// Tables, claims and figures built from summaries.
#[derive(Clone, Debug)]
pub struct Assembled {
    /// Table 1 as Markdown.
    pub table1_md: String,
    /// Table 2 as Markdown.
    pub table2_md: String,
    /// Table 1 rows (for JSON).
    pub table1: Vec<tables::Table1Line>,
    /// Table 2 rows (for JSON).
    pub table2: Vec<tables::Table2Line>,
    /// Checked claims.
    pub claims: Vec<claims::Claim>,
    /// Figures with captions.
    pub figures: Vec<(String, Rendered)>,
}

fn noises(sums: &[ConfigSummary]) -> Vec<f64> {
    let mut n: Vec<f64> = sums.iter().map(|s| s.config.noise).collect();
    n.sort_by(f64::total_cmp);
    n.dedup();
    n
}

/// TVD̄ vs noise for every config matching `pred` at `ah`, as a series.
fn tvd_series(
    sums: &[ConfigSummary],
    ah: usize,
    label: String,
    pred: impl Fn(&SelectorSpec) -> bool,
) -> Option<Series> {
    let mut points: Vec<(f64, f64)> = sums
        .iter()
        .filter(|s| s.config.ah == ah && pred(&s.config.selector))
        .filter_map(|s| s.mean_tvd.map(|t| (s.config.noise, t)))
        .collect();
    points.sort_by(|a, b| a.0.total_cmp(&b.0));
    (!points.is_empty()).then_some(Series {
        label,
        points,
        band: Vec::new(),
    })
}

/// Builds tables, claims and figures (written under `fig_dir`) from `sums`; `bins` is the resolution of
/// Table 2 and the CQ lines of Figure 1 (the paper's best, 12).
pub fn assemble(sums: &[ConfigSummary], bins: usize, fig_dir: &Path) -> Result<Assembled> {
    std::fs::create_dir_all(fig_dir).map_err(|e| crate::error::EvalError::io(fig_dir, e))?;
    let t1 = tables::table1(sums);
    let t2 = tables::table2(sums, bins);
    let mut figures = Vec::new();
    let mut bins_all: Vec<usize> = sums
        .iter()
        .filter_map(|s| match s.config.selector {
            SelectorSpec::TvBid { bins, .. } | SelectorSpec::SwBid { bins, .. } => Some(bins),
            _ => None,
        })
        .collect();
    bins_all.sort_unstable();
    bins_all.dedup();
    let mut windows: Vec<usize> = sums
        .iter()
        .filter_map(|s| match s.config.selector {
            SelectorSpec::SwBid { window, .. } => Some(window),
            _ => None,
        })
        .collect();
    windows.sort_unstable();
    windows.dedup();
    for (ah, fig, stem) in [
        (1usize, "Figure 1", "figure1_tvd_ah1"),
        (3, "Figure 2", "figure2_tvd_ah3"),
    ] {
        let mut series: Vec<Series> = bins_all
            .iter()
            .filter_map(|&b| {
                tvd_series(sums, ah, format!("TV-BID b = {b}"), |s| {
                    *s == SelectorSpec::TvBid { s: 1.0, bins: b }
                })
            })
            .collect();
        if ah == 1 {
            series.extend(windows.iter().filter_map(|&w| {
                tvd_series(sums, ah, format!("SW-BID CQ = {w} (b = {bins})"), |s| {
                    *s == SelectorSpec::SwBid {
                        s: 1.0,
                        bins,
                        window: w,
                    }
                })
            }));
        }
        if series.is_empty() {
            continue;
        }
        let chart = LineChart {
            title: format!("{fig}: average TVD vs noise, AH = {ah} (s = 1)"),
            x_label: "noise level η".into(),
            y_label: "average TVD".into(),
            series,
        };
        figures.push((
            format!(
                "{fig}: average TVD̄ vs noise at AH = {ah} for each histogram resolution b{}",
                if ah == 1 { " and window CQ" } else { "" }
            ),
            chart.render(&fig_dir.join(stem))?,
        ));
    }
    for ah in [1usize, 3] {
        let mut series = Vec::new();
        for family in ["random", "bid", "bid-reference", "tv-bid", "sw-bid"] {
            let points: Vec<(f64, f64)> = noises(sums)
                .into_iter()
                .filter_map(|n| {
                    sums.iter()
                        .filter(|s| {
                            s.config.ah == ah
                                && s.config.noise == n
                                && s.config.selector.name() == family
                        })
                        .map(|s| s.success_mean)
                        .fold(None, |m: Option<f64>, x| Some(m.map_or(x, |m| m.max(x))))
                        .map(|v| (n, v))
                })
                .collect();
            if !points.is_empty() {
                let label = match family {
                    "random" => "vanilla".to_string(),
                    "tv-bid" | "sw-bid" => format!("{family} (best config)"),
                    f => f.to_string(),
                };
                series.push(Series {
                    label,
                    points,
                    band: Vec::new(),
                });
            }
        }
        if series.is_empty() {
            continue;
        }
        let chart = LineChart {
            title: format!("Success vs noise, AH = {ah}"),
            x_label: "noise level η".into(),
            y_label: "success (%)".into(),
            series,
        };
        figures.push((
            format!("Success rate vs noise at AH = {ah} (mean over seeds)"),
            chart.render(&fig_dir.join(format!("success_ah{ah}")))?,
        ));
    }
    Ok(Assembled {
        table1_md: tables::table1_markdown(&t1),
        table2_md: tables::table2_markdown(&t2),
        table1: t1,
        table2: t2,
        claims: claims::check(sums, bins),
        figures,
    })
}
