//! Markdown renderings of a [`ProtocolReport`]: selections, Table 1, grid sensitivity, paired claims.

use std::fmt::Write;

use crate::protocol::claims::ProtocolReport;
use crate::protocol::paired::PairedVerdict;
use crate::protocol::selection::Family;
use crate::report::tables::table1_markdown;

impl ProtocolReport {
    /// Every section in report order: selections, Table 1, paired claims, grid sensitivity.
    pub fn markdown(&self) -> String {
        format!(
            "### Configurations chosen on tuning episodes\n\n{}\n### Table 1 (held-out test episodes)\n\n{}\n\
             ### Paired comparisons of the paper's claims\n\n{}\n### Grid sensitivity (selected on tuning \
             episodes)\n\n{}",
            self.selections_markdown(),
            self.table1_markdown(),
            self.claims_markdown(),
            self.grid_sensitivity_markdown()
        )
    }

    /// The selections as a Markdown list (what was chosen, on what, and the runner-up).
    pub fn selections_markdown(&self) -> String {
        let mut out = String::new();
        for s in &self.selections {
            let per: Vec<String> = s
                .per_noise
                .iter()
                .map(|(n, v)| format!("η = {n}: {v:.1}"))
                .collect();
            write!(
                out,
                "- AH = {}, {}: **{}**, {:.1} % averaged over the noise levels on tuning episodes ({}; {} \
                 candidates",
                s.ah,
                match s.family {
                    Family::TvBid => "TV-BID",
                    Family::SwBid => "SW-BID",
                },
                s.spec.label(),
                s.mean_success,
                per.join(", "),
                s.candidates
            )
            .unwrap();
            if let Some((spec, v)) = &s.runner_up {
                write!(out, "; runner-up {} at {v:.1} %", spec.label()).unwrap();
            }
            out.push_str(").\n");
        }
        out
    }

    /// Table 1 as Markdown, with a caption stating the statistics.
    pub fn table1_markdown(&self) -> String {
        let (lo, hi) = self.test_episodes_per_cell;
        let count = if lo == hi {
            format!("{lo}")
        } else {
            format!("{lo}–{hi}")
        };
        format!(
            "Success % on the held-out test start states ({count} episodes per cell). Ours: mean ± sample \
             std over evaluation seeds (ddof = 1, as the paper) [95 % bootstrap interval over episodes]; \
             tuned rows show the configuration chosen on tuning episodes.\n\n{}",
            table1_markdown(&self.table1)
        )
    }

    /// The grid-sensitivity table as Markdown, labelled as selected on tuning episodes.
    pub fn grid_sensitivity_markdown(&self) -> String {
        format!(
            "Grid sensitivity: per {{AH, η}} cell, the best TV-BID / SW-BID configuration of the grid, \
             **selected and measured on tuning episodes** (optimistic by construction; not Table 1).\n\n{}",
            table1_markdown(&self.grid_sensitivity)
        )
    }

    /// The paired claims as Markdown: one row per (claim, η).
    pub fn claims_markdown(&self) -> String {
        let mut out = String::from(
            "Paired differences on the same test start states (a − b, points): 95 % paired bootstrap \
             interval resampling start states within seeds, exact McNemar p on the discordant start \
             states, verdict from the interval; \"no difference detected\" gives the minimum detectable \
             difference at 80 % power (α = 0.05).\n\n\
             | claim | overall | AH | η | a | b | a % | b % | a − b [95 % CI] | a only / b only | McNemar p | verdict | MDE |\n\
             |---|---|---|---|---|---|---|---|---|---|---|---|---|\n",
        );
        for c in &self.claims {
            for cell in &c.cells {
                write!(
                    out,
                    "| {} | {} | {} | {} | {} | {} |",
                    c.statement,
                    c.verdict,
                    cell.ah,
                    cell.noise,
                    cell.a.selector.label(),
                    cell.b.selector.label()
                )
                .unwrap();
                match &cell.comparison {
                    Some(p) => {
                        let mde = match (p.verdict, p.mde_pp) {
                            (PairedVerdict::NoDifferenceDetected { .. }, Some(m)) => {
                                format!("{m:.1}")
                            }
                            (PairedVerdict::NoDifferenceDetected { .. }, None) => {
                                "none at this n".into()
                            }
                            _ => "—".into(),
                        };
                        writeln!(
                            out,
                            " {:.1} | {:.1} | {:+.1} [{:+.1}, {:+.1}] | {} / {} | {} | {} | {} |",
                            p.success_a,
                            p.success_b,
                            p.diff_pp,
                            p.ci_pp.0,
                            p.ci_pp.1,
                            p.a_only,
                            p.b_only,
                            fmt_p(p.mcnemar_p),
                            p.verdict.as_str(),
                            mde
                        )
                        .unwrap();
                    }
                    None => out.push_str(" — | — | — | — | — | not run | — |\n"),
                }
            }
        }
        out
    }
}

/// A p-value for a table: three decimals, or scientific notation below 0.001.
fn fmt_p(p: f64) -> String {
    if p < 1e-3 {
        format!("{p:.1e}")
    } else {
        format!("{p:.3}")
    }
}

#[cfg(test)]
mod tests {
    use crate::protocol::claims::fixtures::{claims_report, tuned_report};

    #[test]
    fn table1_selections_and_grid_sensitivity_state_what_they_are() {
        let (r, _) = tuned_report();
        let md = r.table1_markdown();
        assert!(md.contains("ddof = 1") && md.contains("(s=2 b=8)"), "{md}");
        assert!(
            r.selections_markdown()
                .contains("runner-up tv-bid(s=1,b=12)")
        );
        assert!(
            r.grid_sensitivity_markdown()
                .contains("selected and measured on tuning episodes")
        );
        let all = r.markdown();
        for part in [md, r.claims_markdown(), r.grid_sensitivity_markdown()] {
            assert!(all.contains(&part));
        }
    }

    #[test]
    fn claims_rows_show_verdicts_detectable_differences_and_p_values() {
        let r = claims_report();
        let md = r.claims_markdown();
        assert!(
            md.contains("| holds |") && md.contains("| contradicted |"),
            "{md}"
        );
        assert!(
            md.contains("no difference detected") && md.contains("| 5.1 |"),
            "{md}"
        );
        // McNemar p in scientific notation when tiny (2 · 0.5^90), three decimals otherwise.
        assert!(
            md.contains("| 90 / 0 | 1.6e-27 |") && md.contains("| 60 / 60 | 1.000 |"),
            "{md}"
        );
    }
}
