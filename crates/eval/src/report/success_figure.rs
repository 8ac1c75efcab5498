//! The success-vs-η figure of the protocol report, with 95 % bootstrap bands.

use std::path::Path;

use crate::error::{EvalError, Result};
use crate::protocol::claims::{ProtocolReport, sorted_dedup};
use crate::protocol::selection::Family;
use crate::protocol::summary::{ConfigSummary, summarise};
use crate::report::figures::{LineChart, Rendered, Series};
use crate::rollouts::records::UnitRecord;
use crate::rollouts::spec::SelectorSpec;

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
    use crate::protocol::claims::fixtures::tuned_report;

    #[test]
    fn success_vs_noise_figure_has_bands_for_the_tuned_rows() {
        let (r, test) = tuned_report();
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
