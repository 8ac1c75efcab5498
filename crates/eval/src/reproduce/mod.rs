//! The reproduction: a configuration → demonstrations, checkpoints, both sweep stages and the report.
//!
//! Takes a [`config::ReproduceConfig`] (a built-in preset or a TOML file) and a root folder. Gives the
//! artifacts under `data/`, `runs/` and `results/`, each cached by the configuration it depends on
//! ([`config::paths::Paths`]), through [`pipeline::reproduce`]: demonstrations ([`demos`]), training
//! ([`bridge`]), the tuning sweep, the selection, the test sweep and the report.
//! [`slurm`] runs the same stages as SLURM jobs; [`regime`] runs a study of demonstration and training
//! configurations through the first two.

pub mod bridge;
pub mod config;
pub mod demos;
pub mod outcome;
pub mod pipeline;
pub mod regime;
mod report_stage;
pub mod slurm;
