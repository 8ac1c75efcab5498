//! From summaries to the per-cell tables and the paper's TVD̄ figures.
//!
//! Figure 1 (paper): average TVD̄ vs noise at AH = 1, one line per histogram resolution b (TV-BID, s = 1)
//! and one per window length CQ (SW-BID, s = 1, b = `fig_bins`). Figure 2: the same at AH = 3 for b only.
//! Success vs noise and the claims are the protocol report's ([`crate::protocol_report`]).

use std::path::Path;

use crate::error::Result;
use crate::figures::{LineChart, Rendered, Series};
use crate::grid::SelectorSpec;
use crate::results::ConfigSummary;
use crate::tables;

/// Tables and figures built from summaries.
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
    /// Figures with captions.
    pub figures: Vec<(String, Rendered)>,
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

/// Builds tables and figures (written under `fig_dir`) from `sums`; `bins` is the resolution of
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
    Ok(Assembled {
        table1_md: tables::table1_markdown(&t1),
        table2_md: tables::table2_markdown(&t2),
        table1: t1,
        table2: t2,
        figures,
    })
}
