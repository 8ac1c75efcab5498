//! The paper's TVD̄ figures from configuration summaries.
//!
//! Figure 1 (paper): average TVD̄ vs noise at AH = 1, one line per histogram resolution b (TV-BID, s = 1)
//! and one per window length CQ (SW-BID, s = 1, b = `fig_bins`). Figure 2: the same at AH = 3 for b only.
//! Success vs noise and the claims are the protocol report's ([`crate::protocol::claims`]).

use std::path::Path;

use crate::error::Result;
use crate::protocol::summary::ConfigSummary;
use crate::report::figures::{LineChart, Rendered, Series};
use crate::rollouts::spec::SelectorSpec;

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

/// The paper's Figures 1–2 from `sums`, written under `fig_dir`, with their captions; `bins` is the
/// resolution of Figure 1's CQ lines (the paper's best, 12). A figure with no line is left out.
pub fn tvd_figures(
    sums: &[ConfigSummary],
    bins: usize,
    fig_dir: &Path,
) -> Result<Vec<(String, Rendered)>> {
    std::fs::create_dir_all(fig_dir).map_err(|e| crate::error::EvalError::io(fig_dir, e))?;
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
    Ok(figures)
}
