//! Expert demonstrations into a zarr dataset: the one routine behind `cargo xtask demos` and the
//! reproduction's first stage.
//!
//! The planning expert runs diffusion_policy's legacy resets of seeds `seed_start .. seed_start +
//! episodes` (one episode per seed) in parallel; the output depends only on the seeds and the expert
//! parameters, not on the thread count.

use std::ops::Range;
use std::path::Path;

use pusht_sim::dataset::PushTDataset;
use pusht_sim::expert::{Demo, DemoSummary, ValidExpertParams, generate, to_dataset};

use crate::error::{EvalError, Result};

/// What [`make_demos`] produced.
#[derive(Debug)]
pub struct DemoRun {
    /// Every episode run, in seed order (successful or not).
    pub demos: Vec<Demo>,
    /// The episodes written: the successful ones, or all with `keep_failed`.
    pub dataset: PushTDataset,
}

impl DemoRun {
    /// Statistics of every episode run (success, lengths, target motion).
    pub fn summary(&self) -> DemoSummary {
        DemoSummary::of(&self.demos)
    }

    /// Reset seeds of the episodes that did not reach the goal.
    pub fn failed_seeds(&self) -> Vec<u64> {
        self.demos
            .iter()
            .filter(|d| !d.success)
            .map(|d| d.seed)
            .collect()
    }
}

/// The reset seeds `seed_start .. seed_start + episodes`; an error names the fields when they do not fit
/// the legacy reset's `u32` seed.
pub fn seed_range(seed_start: u64, episodes: u64) -> Result<Range<u32>> {
    let end = seed_start
        .checked_add(episodes)
        .filter(|&e| e <= u64::from(u32::MAX));
    match end {
        Some(end) if episodes > 0 => Ok(seed_start as u32..end as u32),
        Some(_) => Err(EvalError::invalid("demos.episodes", "must be >= 1")),
        None => Err(EvalError::invalid(
            "demos.seed_start",
            format!(
                "{seed_start} + episodes {episodes} exceeds the largest reset seed {}",
                u32::MAX
            ),
        )),
    }
}

/// Runs the expert on `seeds` with `threads` workers (0: one per core), calling `on_episode` after each
/// episode (from worker threads), and builds the dataset of the successful episodes (all of them with
/// `keep_failed`). Errors when nothing is left to write.
pub fn make_demos(
    params: &ValidExpertParams,
    seeds: Range<u32>,
    threads: usize,
    keep_failed: bool,
    on_episode: &(dyn Fn(&Demo) + Sync),
) -> Result<DemoRun> {
    let demos = generate(params, seeds, threads, on_episode)?;
    let kept: Vec<&Demo> = demos.iter().filter(|d| d.success || keep_failed).collect();
    if kept.is_empty() {
        return Err(EvalError::Demonstrations(
            "no episode reached the goal; nothing written (pass --keep-failed to write them anyway)"
                .into(),
        ));
    }
    let dataset = to_dataset(kept.iter().copied())?;
    Ok(DemoRun { demos, dataset })
}

/// Writes `dataset` to `out`, creating its parent folder; an older dataset there stays in place until
/// the new one is complete.
pub fn write_dataset(dataset: &PushTDataset, out: &Path) -> Result<()> {
    if let Some(dir) = out.parent().filter(|p| !p.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).map_err(|e| EvalError::io(dir, e))?;
    }
    Ok(dataset.write_replacing(out)?)
}
