//! Two reproductions side by side — the same protocol on two policies (regimes) — from their
//! `tables.json`: Table 1 (ours in each regime beside the paper's), Table 2 with the samples' spread,
//! every claim's verdict in each regime with the changed ones marked, and one figure of success vs η
//! per selector for both. The `paper` report and the README's front page show it.
//!
//! ```
//! use eval::report::regimes::{RegimeTables, comparison_markdown};
//! let empty = RegimeTables::from_json(r#"{"protocol": {"selections": [], "table1": [], "claims": [],
//!     "grid_sensitivity": [], "test_episodes_per_cell": [0, 0]}, "table2": []}"#).unwrap();
//! let md = comparison_markdown(("A", &empty), ("B", &empty));
//! assert!(md.contains("Table 1"));
//! ```

use serde::{Deserialize, Serialize};
use std::fmt::Write;
use std::path::Path;

use crate::error::{EvalError, Result};
use crate::protocol::claims::ProtocolReport;
use crate::report::diversity_table::DiversityLine;
use crate::report::figures::{LineChart, Rendered, Series};
use crate::report::tables::Table2Line;

/// What a reproduction's `tables.json` holds that the comparison reads.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct RegimeTables {
    /// Selections, Table 1, claims.
    pub protocol: ProtocolReport,
    /// Table 2.
    pub table2: Vec<Table2Line>,
    /// The samples' diversity per (AH, η) (absent in files written before it was recorded).
    #[serde(default)]
    pub diversity: Vec<DiversityLine>,
}

impl RegimeTables {
    /// Parses the text of a `tables.json`.
    pub fn from_json(text: &str) -> Result<Self> {
        serde_json::from_str(text).map_err(|e| EvalError::Records(format!("tables.json: {e}")))
    }

    /// Reads `path` (a `tables.json`); the error names the file.
    pub fn read(path: &Path) -> Result<Self> {
        let text = std::fs::read_to_string(path).map_err(|e| EvalError::io(path, e))?;
        serde_json::from_str(&text)
            .map_err(|e| EvalError::Records(format!("{}: {e}", path.display())))
    }
}

/// The noise levels of Table 1 (from its first row).
fn noises(t: &RegimeTables) -> Vec<f64> {
    t.protocol
        .table1
        .first()
        .map(|l| l.cells.iter().map(|c| c.noise).collect())
        .unwrap_or_default()
}

/// One Table 1 cell as `mean [lo, hi]`, or `—`.
fn success(t: &RegimeTables, ah: usize, label: &str, noise: f64) -> String {
    t.protocol
        .table1
        .iter()
        .find(|l| l.ah == ah && l.label == label)
        .and_then(|l| l.cells.iter().find(|c| c.noise == noise))
        .and_then(|c| c.ours.as_ref())
        .map_or("—".into(), |s| {
            format!(
                "{:.1} [{:.0}, {:.0}]",
                s.success_mean, s.success_ci.0, s.success_ci.1
            )
        })
}

/// Table 1, Table 2 with the spread, and the claims of regimes `a` and `b` (each `(label, tables)`).
pub fn comparison_markdown(a: (&str, &RegimeTables), b: (&str, &RegimeTables)) -> String {
    let (la, ta) = a;
    let (lb, tb) = b;
    let mut out = String::new();
    let etas = noises(ta);
    writeln!(
        out,
        "### Table 1: success % [95 % CI], {la} / {lb} / the paper\n"
    )
    .unwrap();
    let mut header = "| AH | policy |".to_string();
    for n in &etas {
        write!(header, " η = {n}: {la} | {lb} | the paper |").unwrap();
    }
    writeln!(out, "{header}\n|---|---|{}", "---|".repeat(3 * etas.len())).unwrap();
    for line in &ta.protocol.table1 {
        write!(out, "| {} | {} |", line.ah, line.label).unwrap();
        for c in &line.cells {
            let paper = c
                .paper
                .map_or("—".into(), |(m, sd)| format!("{m:.1} ± {sd:.1}"));
            write!(
                out,
                " {} | {} | {paper} |",
                success(ta, line.ah, &line.label, c.noise),
                success(tb, line.ah, &line.label, c.noise)
            )
            .unwrap();
        }
        out.push('\n');
    }

    writeln!(
        out,
        "\n### Table 2 and the samples' spread: TV-BID's mean TVD̄ (s = 1), vanilla's end spread px, BID (official) − vanilla points\n"
    )
    .unwrap();
    writeln!(
        out,
        "| AH | η | TVD̄ {la} | {lb} | the paper | spread {la} | {lb} | BID − vanilla {la} | {lb} |\n|---|---|---|---|---|---|---|---|---|"
    )
    .unwrap();
    let f = |x: Option<f64>, d: usize| x.map_or("—".to_string(), |v| format!("{v:.d$}"));
    let tvd = |t: &RegimeTables, ah, n| {
        t.table2
            .iter()
            .find(|l| l.ah == ah && l.noise == n)
            .and_then(|l| l.ours.and_then(|o| o.0))
    };
    let div = |t: &RegimeTables, ah, n| {
        t.diversity
            .iter()
            .find(|l| l.ah == ah && l.noise == n)
            .cloned()
    };
    let diff = |d: Option<DiversityLine>| {
        d.and_then(|d| d.bid_minus_vanilla)
            .map_or("—".into(), |(x, (lo, hi))| {
                format!("{x:+.1} [{lo:+.0}, {hi:+.0}]")
            })
    };
    for l in &ta.table2 {
        let (da, db) = (div(ta, l.ah, l.noise), div(tb, l.ah, l.noise));
        writeln!(
            out,
            "| {} | {} | {} | {} | {} | {} | {} | {} | {} |",
            l.ah,
            l.noise,
            f(tvd(ta, l.ah, l.noise), 2),
            f(tvd(tb, l.ah, l.noise), 2),
            f(l.paper.map(|p| p.0), 2),
            f(da.as_ref().and_then(|d| d.spread_px), 1),
            f(db.as_ref().and_then(|d| d.spread_px), 1),
            diff(da),
            diff(db)
        )
        .unwrap();
    }

    writeln!(
        out,
        "\n### The paper's claims: verdict in each regime (paired tests on the test episodes)\n\n| claim | {la} | {lb} | changed |\n|---|---|---|---|"
    )
    .unwrap();
    for c in &ta.protocol.claims {
        let other = tb
            .protocol
            .claims
            .iter()
            .find(|o| o.statement == c.statement)
            .map_or("not run", |o| o.verdict.as_str());
        writeln!(
            out,
            "| {} | {} | {other} | {} |",
            c.statement,
            c.verdict,
            if other == c.verdict { "" } else { "**yes**" }
        )
        .unwrap();
    }
    out
}

/// The selectors the figure draws (Table 1 row labels that start so), in order.
const FIGURE_ROWS: [&str; 4] = ["Vanilla", "BID (official", "TV-BID (tuned", "SW-BID (tuned"];

/// Success vs η per selector, both regimes in one chart per AH (`a` solid-listed first, `b` after,
/// labels `"<row> — <regime>"`), written to `<stem>_ah<AH>.{svg,png}`.
pub fn comparison_figures(
    a: (&str, &RegimeTables),
    b: (&str, &RegimeTables),
    stem: &Path,
) -> Result<Vec<Rendered>> {
    let mut ahs: Vec<usize> = a.1.protocol.table1.iter().map(|l| l.ah).collect();
    ahs.dedup();
    let mut out = Vec::new();
    for ah in ahs {
        let mut series = Vec::new();
        for (regime, t) in [a, b] {
            for want in FIGURE_ROWS {
                let Some(line) = t
                    .protocol
                    .table1
                    .iter()
                    .find(|l| l.ah == ah && l.label.starts_with(want))
                else {
                    continue;
                };
                let cells: Vec<_> = line.cells.iter().filter_map(|c| c.ours.as_ref()).collect();
                if cells.is_empty() {
                    continue;
                }
                series.push(Series {
                    label: format!("{} — {regime}", line.label),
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
            title: format!("Success vs noise, AH = {ah}: {} and {}", a.0, b.0),
            x_label: "noise η".into(),
            y_label: "success %".into(),
            series,
        };
        let name = format!(
            "{}_ah{ah}",
            stem.file_name()
                .and_then(|s| s.to_str())
                .unwrap_or("regimes")
        );
        out.push(chart.render(&stem.with_file_name(name))?);
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::protocol::claims::fixtures::tuned_report;

    fn tables() -> RegimeTables {
        let (protocol, _) = tuned_report();
        RegimeTables {
            protocol,
            table2: Vec::new(),
            diversity: Vec::new(),
        }
    }

    #[test]
    fn the_comparison_lists_every_row_and_marks_changed_verdicts() {
        let a = tables();
        let mut b = tables();
        let changed = b.protocol.claims[0].statement.clone();
        b.protocol.claims[0].verdict = "contradicted-for-the-test".into();
        let md = comparison_markdown(("fast", &a), ("diverse", &b));
        for l in &a.protocol.table1 {
            assert!(md.contains(&format!("| {} | {} |", l.ah, l.label)));
        }
        let row = md.lines().find(|l| l.contains(&changed)).unwrap();
        assert!(row.contains("contradicted-for-the-test") && row.contains("**yes**"));
        let same = md
            .lines()
            .filter(|l| l.contains("| ") && l.ends_with("|  |"))
            .count();
        assert_eq!(same, a.protocol.claims.len() - 1);
    }

    #[test]
    fn the_figure_draws_both_regimes() {
        let (a, b) = (tables(), tables());
        let dir = std::env::temp_dir().join(format!("eval-regimes-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let out = comparison_figures(("fast", &a), ("diverse", &b), &dir.join("regimes")).unwrap();
        assert!(!out.is_empty());
        let svg = std::fs::read_to_string(&out[0].svg).unwrap();
        assert!(svg.contains("— fast") && svg.contains("— diverse"));
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
