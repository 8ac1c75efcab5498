//! Evaluation of chunked policies with BID-style selectors on Push-T (paper §4–5).
//!
//! Rollouts with any action horizon and selector, action-noise injection ([`noise`]), per-episode metrics
//! and per-decision traces, a resumable results store ([`store`]), sweeps over the paper's grid, summary
//! statistics ([`stats`]), and the tables, figures and reports of the reproduction.
//!
#![doc = include_str!("../README.md")]

pub mod assemble;
pub mod bridge;
pub mod error;
pub mod figures;
pub mod grid;
pub mod lockstep;
pub mod media;
pub mod noise;
pub mod noise_size;
pub mod paired;
pub mod paper;
pub mod pipeline;
pub mod policy;
pub mod protocol;
pub mod protocol_report;
pub mod report;
pub mod results;
pub mod rng;
pub mod rollout;
pub mod rollout_bench;
pub mod selection;
pub mod serve;
pub mod slurm;
pub mod stats;
pub mod store;
pub mod sweep;
pub mod tables;

pub use error::{EvalError, Result};
