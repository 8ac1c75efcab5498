//! The regime study: which demonstrations and training put the policy in the paper's regime.
//!
//! Takes a study file ([`spec::StudyFile`], `configs/regime.toml`): a base preset, a grid (rows of
//! selectors and temperatures × AH × η on the base's test start states) and configurations that
//! edit the base's `[demos]` and `[train]`. Gives, per configuration, the demonstrations and
//! checkpoints (made by [`crate::reproduce::pipeline`] at the pipeline's cached paths, so a study and a
//! `reproduce-table1` of the same configuration share them), one store of the grid's units
//! (resumable), and one table of every configuration ([`table::StudyTable`]): success with 95 %
//! intervals, executed-noise size, mean TVD per cell beside the paper's Table 2, the policy's
//! multimodality and the demonstrations' facts ([`run::run_study`]).

pub mod run;
pub mod spec;
pub mod table;
