//! The diversity table beside Table 2: per AH and η, how far vanilla's samples spread (end spread,
//! fixed-grid TVD; [`crate::rollouts::diversity`]), how often BID (official)'s chosen chunk ends away
//! from a random sample's, and the paired difference BID (official) − vanilla with its 95 % interval.
//! Where the samples sit within a few pixels, every selector executes the same chunk and the
//! difference is zero by construction: this table says whether Table 1's selector rows could differ.

use serde::{Deserialize, Serialize};
use std::fmt::Write;

use crate::error::Result;
use crate::protocol::paired::{ValidPairedParams, compare_configs};
use crate::protocol::summary::ConfigSummary;
use crate::rollouts::diversity::APART_PX;
use crate::rollouts::records::UnitRecord;
use crate::rollouts::spec::{RunConfig, SelectorSpec};

/// One (AH, η) row of the diversity table.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct DiversityLine {
    /// Action horizon.
    pub ah: usize,
    /// Noise level η.
    pub noise: f64,
    /// Vanilla's mean end spread, px.
    pub spread_px: Option<f64>,
    /// Vanilla's mean fixed-grid TVD̄ of consecutive sample sets.
    pub grid_tvd: Option<f64>,
    /// BID (official): share of samples whose end lies > 5 px from the chosen chunk's end.
    pub bid_apart: Option<f64>,
    /// BID (official) − vanilla, points, and its 95 % paired interval.
    pub bid_minus_vanilla: Option<(f64, (f64, f64))>,
}

/// The table's rows from the test stage's summaries and records, at every (AH, η) vanilla ran.
pub fn diversity_lines(
    summaries: &[ConfigSummary],
    records: &[UnitRecord],
    paired: &ValidPairedParams,
) -> Result<Vec<DiversityLine>> {
    let find = |ah: usize, noise: f64, sel: SelectorSpec| {
        summaries.iter().find(|s| {
            s.config.ah == ah
                && s.config.noise == noise
                && s.config.selector == sel
                && s.config.temperature.is_none()
        })
    };
    let mut keys: Vec<(usize, f64)> = summaries
        .iter()
        .filter(|s| s.config.selector == SelectorSpec::Random && s.config.temperature.is_none())
        .map(|s| (s.config.ah, s.config.noise))
        .collect();
    keys.sort_by(|a, b| a.0.cmp(&b.0).then(a.1.total_cmp(&b.1)));
    keys.dedup();
    let mut out = Vec::with_capacity(keys.len());
    for (ah, noise) in keys {
        let vanilla = find(ah, noise, SelectorSpec::Random).and_then(|s| s.diversity);
        let bid = find(ah, noise, SelectorSpec::BidReference);
        let at = |selector| RunConfig {
            ah,
            noise,
            selector,
            temperature: None,
        };
        let diff = match bid {
            Some(_) => {
                let c = compare_configs(
                    records,
                    &at(SelectorSpec::BidReference),
                    &at(SelectorSpec::Random),
                    paired,
                )?;
                Some((c.diff_pp, c.ci_pp))
            }
            None => None,
        };
        out.push(DiversityLine {
            ah,
            noise,
            spread_px: vanilla.map(|d| d.end_spread_px),
            grid_tvd: vanilla.and_then(|d| d.grid_tvd),
            bid_apart: bid.and_then(|s| s.diversity).map(|d| d.apart_share),
            bid_minus_vanilla: diff,
        });
    }
    Ok(out)
}

/// Renders the diversity table as Markdown.
pub fn diversity_markdown(lines: &[DiversityLine]) -> String {
    let f = |x: Option<f64>, d: usize| x.map_or("—".to_string(), |v| format!("{v:.d$}"));
    let mut out = format!(
        "How far the strong policy's N samples at a decision disagree (vanilla's episodes), and whether \
         BID (official) picks something else: end spread = mean distance of the samples' last planned \
         actions from their mean; grid TVD = TVD̄ of consecutive decisions' samples on the fixed 12 × 12 \
         grid over [0, 512]²; apart = share of samples ending > {APART_PX} px from BID's chosen chunk.\n\n\
         | AH | η | end spread px | grid TVD | BID apart | BID − vanilla (points [95 % paired CI]) |\n\
         |---|---|---|---|---|---|\n"
    );
    for l in lines {
        let diff = l
            .bid_minus_vanilla
            .map_or("—".to_string(), |(d, (lo, hi))| {
                format!("{d:+.1} [{lo:+.1}, {hi:+.1}]")
            });
        writeln!(
            out,
            "| {} | {} | {} | {} | {} | {} |",
            l.ah,
            l.noise,
            f(l.spread_px, 1),
            f(l.grid_tvd, 2),
            f(l.bid_apart, 2),
            diff
        )
        .unwrap();
    }
    out
}
