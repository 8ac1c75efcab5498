//! Many demonstrations in parallel: one episode per reset seed, over a rayon pool.
//!
//! Episodes are independent (each has its own environment, planner and random stream), and the
//! results are collected in seed order, so the output is identical for any number of threads.

use super::episode::{Demo, Expert};
use super::params::ValidExpertParams;
use crate::error::{Result, SimError};
use rayon::prelude::*;
use std::ops::Range;

/// Runs the expert on the legacy resets of `seeds` with `threads` worker threads (0: rayon's
/// default, one per core), calling `on_episode` as each episode finishes (from a worker thread, in
/// completion order; for progress bars). Returns the demonstrations in seed order.
///
/// # Errors
/// An invalid thread count or a simulator error.
pub fn generate(
    params: &ValidExpertParams,
    seeds: Range<u32>,
    threads: usize,
    on_episode: &(dyn Fn(&Demo) + Sync),
) -> Result<Vec<Demo>> {
    let expert = Expert::from_valid(params.clone());
    let work = || {
        seeds
            .clone()
            .into_par_iter()
            .map(|seed| {
                let d = expert.demo(seed)?;
                on_episode(&d);
                Ok(d)
            })
            .collect::<Result<Vec<Demo>>>()
    };
    if threads == 0 {
        return work();
    }
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .map_err(|_| SimError::InvalidParam {
            name: "threads",
            value: threads.to_string(),
            reason: "could not start a thread pool of that size",
        })?;
    pool.install(work)
}

/// The demonstrations as a diffusion_policy dataset, in order (feature `zarr`).
///
/// # Errors
/// [`crate::dataset::DatasetError`] for an empty demonstration.
#[cfg(feature = "zarr")]
pub fn to_dataset<'a>(
    demos: impl IntoIterator<Item = &'a Demo>,
) -> crate::dataset::Result<crate::dataset::PushTDataset> {
    let mut ds = crate::dataset::PushTDataset::default();
    for d in demos {
        ds.push_episode(&d.state, &d.action, Some(&d.keypoint), Some(&d.n_contacts))?;
    }
    Ok(ds)
}
