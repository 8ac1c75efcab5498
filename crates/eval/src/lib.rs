//! Evaluation of chunked policies with BID-style selectors on Push-T (paper §4–5), in four parts that
//! follow the data:
//!
//! 1. [`rollouts`]: policies, selectors and noise → episodes. A policy ([`rollouts::policy::ChunkPolicy`])
//!    and a run specification ([`rollouts::spec::RunConfig`]: AH, η, selector) give per-episode records
//!    ([`rollouts::records::EpisodeResult`]), batched in lockstep and appended to a resumable store.
//! 2. [`protocol`]: records → decisions. Start states of the tuning and test stages, summaries and paired
//!    statistics, the tuning-only selection of one configuration per loop mode, and the paper's claims
//!    with their verdicts.
//! 3. [`report`]: decisions → documents. Tables, figures, GIFs, Markdown, HTML, CSV and JSON.
//! 4. [`reproduce`]: a configuration → everything above, cached. The `reproduce-table1` pipeline
//!    (demonstrations, training, both sweep stages, selection, report), its presets and SLURM jobs.
//!
//! Each part uses only the parts before it (a tidy test checks the imports).
//!
#![doc = include_str!("../README.md")]

mod error;
pub mod protocol;
pub mod report;
pub mod reproduce;
pub mod rollouts;

pub use error::{EvalError, Result};
