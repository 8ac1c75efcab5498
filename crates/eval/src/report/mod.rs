//! The report: the protocol's results → tables, figures, GIFs and documents.
//!
//! Takes a [`crate::protocol::claims::ProtocolReport`], configuration summaries and rollout
//! recordings. Gives Markdown renderings of Table 1, the claims and Table 2 ([`tables`],
//! [`claims_markdown`]), the samples' diversity beside Table 2 ([`diversity_table`]), SVG/PNG charts ([`figures`]: success vs η, the paper's TVD̄ Figures 1–2),
//! rollout GIFs ([`media`]), two reproductions side by side ([`regimes`]), and the files `report.md`, a self-contained `report.html`,
//! `summaries.{csv,json}` ([`document`]).

pub mod claims_markdown;
pub mod diversity_table;
pub mod document;
pub mod figures;
pub mod media;
pub mod regimes;
pub mod success_figure;
pub mod tables;
pub mod tvd_figures;
