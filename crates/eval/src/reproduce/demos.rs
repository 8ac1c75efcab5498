//! Expert demonstrations into a zarr dataset: the one routine behind `cargo xtask demos` and the
//! reproduction's first stage.
//!
//! The planning expert runs diffusion_policy's legacy resets of seeds `seed_start .. seed_start +
//! episodes` (one episode per seed) in parallel; the output depends only on the seeds and the expert
//! parameters, not on the thread count. [`make_solved_demos`] instead keeps drawing seeds until a
//! number of episodes reach the goal, so a noisy expert that fails some still yields N demonstrations.

use std::ops::Range;
use std::path::Path;

use pusht_sim::dataset::PushTDataset;
use pusht_sim::expert::{Demo, DemoSummary, ValidExpertParams, generate, to_dataset};

use crate::error::{EvalError, Result};

/// Facts of a configuration's demonstrations (from the summary the pipeline writes beside them).
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct DemoFacts {
    /// Episodes run (all seeds drawn).
    pub run: usize,
    /// Episodes written (solved).
    pub solved: usize,
    /// Mean episode length over the episodes run, steps.
    pub mean_length: f64,
    /// Median and 90th percentile of the target move per step, px.
    pub step_p50_p90: (f64, f64),
    /// Diversity: share of pairs of replanned runs from one start whose agent paths part by more than
    /// [`pusht_sim::expert::PART_PX`] ([`pusht_sim::expert::Diversity`]).
    pub diversity: Option<f64>,
}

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

/// The most reset seeds [`make_solved_demos`] draws per wanted demonstration.
pub const SOLVED_SEED_FACTOR: u64 = 4;

/// Runs the expert on seeds `seed_start, seed_start + 1, …` until `wanted` episodes reach the goal or
/// `SOLVED_SEED_FACTOR × wanted` seeds are spent, and builds the dataset of the first `wanted`
/// successful ones in seed order. Seeds run in rounds sized by the success rate so far; since each
/// episode depends only on its seed, the result does not depend on the rounds or the thread count.
/// Fewer than `wanted` is not an error (the caller reports it); none is.
pub fn make_solved_demos(
    params: &ValidExpertParams,
    seed_start: u64,
    wanted: usize,
    threads: usize,
    on_episode: &(dyn Fn(&Demo) + Sync),
) -> Result<DemoRun> {
    let cap = seed_range(seed_start, SOLVED_SEED_FACTOR * wanted as u64)?.end;
    let mut demos: Vec<Demo> = Vec::new();
    let mut next = seed_start as u32;
    loop {
        let solved = demos.iter().filter(|d| d.success).count();
        if solved >= wanted || next >= cap {
            break;
        }
        // Enough seeds for the missing ones at the success rate so far (every seed, at first).
        let rate = if demos.is_empty() {
            1.0
        } else {
            (solved.max(1) as f64 / demos.len() as f64).min(1.0)
        };
        let round = (((wanted - solved) as f64 / rate).ceil() as u32).clamp(1, cap - next);
        demos.extend(generate(params, next..next + round, threads, on_episode)?);
        next += round;
    }
    let kept: Vec<&Demo> = demos.iter().filter(|d| d.success).take(wanted).collect();
    if kept.is_empty() {
        return Err(EvalError::Demonstrations(format!(
            "no episode of {} reached the goal; nothing written",
            demos.len()
        )));
    }
    // Seeds past the last kept one ran only because rounds are coarse: leave them out of the record.
    let last = kept.last().map_or(0, |d| d.seed);
    let full = kept.len() == wanted;
    let dataset = to_dataset(kept.iter().copied())?;
    if full {
        demos.retain(|d| d.seed <= last);
    }
    Ok(DemoRun { demos, dataset })
}

/// Where the facts of the demonstrations at `dataset` are kept: `<dataset stem>.facts.json` beside it.
pub fn facts_path(dataset: &Path) -> std::path::PathBuf {
    let stem = dataset
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default();
    dataset.with_file_name(format!("{stem}.facts.json"))
}

impl DemoRun {
    /// The facts the regime study reports (diversity left out: it needs extra runs).
    pub fn facts(&self) -> DemoFacts {
        let s = self.summary();
        DemoFacts {
            run: s.episodes,
            solved: self.dataset.num_episodes(),
            mean_length: s.length.mean,
            step_p50_p90: (s.step.p50, s.step.p90),
            diversity: None,
        }
    }
}

/// Writes `dataset` to `out`, creating its parent folder; an older dataset there stays in place until
/// the new one is complete.
pub fn write_dataset(dataset: &PushTDataset, out: &Path) -> Result<()> {
    if let Some(dir) = out.parent().filter(|p| !p.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).map_err(|e| EvalError::io(dir, e))?;
    }
    Ok(dataset.write_replacing(out)?)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn solved_demos_replace_failures_and_do_not_depend_on_threads() {
        let mut p = pusht_sim::expert::ExpertParams::default();
        p.env.max_episode_steps = 100;
        let p = p.check().unwrap();
        let plain = make_demos(&p, 0..6, 1, true, &|_| {}).unwrap();
        let solved_plain = plain.demos.iter().filter(|d| d.success).count();
        assert!(solved_plain < 6, "100 steps are too few for some starts");
        let want = 3;
        let one = make_solved_demos(&p, 0, want, 1, &|_| {}).unwrap();
        let two = make_solved_demos(&p, 0, want, 2, &|_| {}).unwrap();
        assert_eq!(one.dataset.num_episodes(), want);
        assert_eq!(one.demos, two.demos);
        // The kept episodes are the first `want` successes in seed order; nothing after the last is kept.
        let kept: Vec<u64> = one
            .demos
            .iter()
            .filter(|d| d.success)
            .map(|d| d.seed)
            .collect();
        assert_eq!(kept.len(), want);
        assert_eq!(one.demos.last().unwrap().seed, *kept.last().unwrap());
        assert!(one.demos.len() > want || solved_plain >= want);
    }
}
