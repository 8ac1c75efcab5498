//! The protocol: records of the tuning and test stages → summaries, selections, paired claims.
//!
//! Takes [`crate::rollouts::records::UnitRecord`]s. Gives the start states of each stage
//! ([`stages`]), per-configuration summaries with bootstrap intervals ([`summary`], [`stats`]), paired
//! comparisons on shared start states ([`paired`]), the paper's selection rule applied to tuning
//! episodes only ([`selection`]), and Table 1 with the paper's claims and verdicts on test episodes
//! ([`claims`]), next to the paper's own numbers ([`paper`]).

pub mod claims;
#[cfg(test)]
pub(crate) mod fixtures;
pub mod paired;
pub mod paper;
pub mod selection;
pub mod stages;
pub mod stats;
pub mod summary;
pub mod table1;
