//! Running episodes and units of work: in parallel, in lockstep batches, resumably into a store.
//!
//! [`run_episodes`] evaluates a block of episodes of one [`ValidRun`] and returns their results.
//! [`run_units`] walks a list of [`WorkUnit`]s in order, skips those already in the store, runs the
//! pending ones in groups whose episodes share lockstep batches, appends each finished unit durably and
//! reports progress; an interruption (`stop` flag, Ctrl-C, `kill -9`) loses at most the group in
//! flight. Results are bit-identical for any thread count and batch size: an episode's randomness
//! depends only on (evaluation seed, episode), a window's policy forward does not depend on its batch,
//! and episodes are collected in index order.

use std::ops::Range;
use std::sync::atomic::{AtomicBool, Ordering};

use pusht_sim::EnvParams;

use crate::error::{EvalError, Result};
use crate::rollouts::lockstep::{Job, Lockstep, run_jobs};
use crate::rollouts::policy::{ChunkPolicy, PolicyPair};
use crate::rollouts::records::{EpisodeResult, UnitRecord};
use crate::rollouts::rollout::ValidRun;
use crate::rollouts::spec::WorkUnit;
use crate::rollouts::store::Store;

/// How [`run_episodes`] runs: the lockstep batch size (results do not depend on it) and a callback
/// after each finished episode (called from worker threads).
pub struct EpisodeOptions<'a> {
    /// Episodes advanced together per worker thread.
    pub lockstep: Lockstep,
    /// Called after each episode.
    pub on_episode: &'a (dyn Fn(&EpisodeResult) + Sync),
}

impl Default for EpisodeOptions<'_> {
    fn default() -> Self {
        Self {
            lockstep: Lockstep::default(),
            on_episode: &|_| {},
        }
    }
}

/// Runs episodes `episodes` of `run` under evaluation seed `seed` on the current rayon pool, collected
/// in episode order.
pub fn run_episodes<P: ChunkPolicy + Sync>(
    run: &ValidRun,
    seed: u64,
    episodes: Range<usize>,
    policies: PolicyPair<'_, P>,
    env_params: &EnvParams,
    opts: &EpisodeOptions<'_>,
) -> Result<Vec<EpisodeResult>> {
    let jobs: Vec<Job<'_>> = episodes.map(|episode| Job { run, seed, episode }).collect();
    run_jobs(&jobs, policies, env_params, opts.lockstep, opts.on_episode)
}

/// Progress of a sweep, reported after every unit it runs (stored units in one report before the
/// next group, so a rate measured from the first report counts only this run's work).
#[derive(Clone, Copy, Debug)]
pub struct Progress {
    /// Units done (including those found in the store).
    pub done: usize,
    /// Units to run.
    pub total: usize,
    /// Units skipped because the store had them.
    pub skipped: usize,
}

/// How [`run_units`] runs: lockstep batches, a stop flag polled between groups, a progress callback.
pub struct SweepOptions<'a> {
    /// Episodes advanced together per worker thread (records do not depend on it).
    pub lockstep: Lockstep,
    /// Set to stop at the next group boundary (what is stored stays).
    pub stop: &'a AtomicBool,
    /// Called after every unit run, in unit order, and once for the stored units found before each
    /// group.
    pub on_progress: &'a mut dyn FnMut(Progress),
}

/// Most units run together in one lockstep group (bounds what an interruption loses).
pub const GROUP_MAX_UNITS: usize = 64;
/// A group gathers at least this many batches' worth of episodes (keeps batches full past the first
/// finished episodes: a group's last episodes run in a draining batch).
pub const GROUP_BATCHES: usize = 4;

/// Runs the `units` not yet in `store`, in their order, each with the run at the same position of
/// `runs`, appending each as it finishes. Pending units are run in groups (at least
/// [`GROUP_BATCHES`] x threads x batch episodes, at most [`GROUP_MAX_UNITS`] units) whose episodes share
/// lockstep batches across configurations and seeds; each group's units are appended in order when it
/// finishes, so an interruption loses at most the group in flight. Records do not depend on the batch
/// size, the grouping or the thread count. Returns the final progress; stops early (without error)
/// when `opts.stop` is set.
pub fn run_units<P: ChunkPolicy + Sync>(
    units: &[WorkUnit],
    runs: &[ValidRun],
    policies: PolicyPair<'_, P>,
    env_params: &EnvParams,
    store: &mut Store<UnitRecord>,
    opts: SweepOptions<'_>,
) -> Result<Progress> {
    if units.len() != runs.len() {
        return Err(EvalError::invalid(
            "runs",
            format!("{} units but {} runs", units.len(), runs.len()),
        ));
    }
    if let Some((u, _)) = units
        .iter()
        .zip(runs)
        .find(|(u, r)| u.config != *r.config())
    {
        return Err(EvalError::invalid(
            "runs",
            format!(
                "unit {} is paired with another configuration's run",
                u.key()
            ),
        ));
    }
    let mut p = Progress {
        done: 0,
        total: units.len(),
        skipped: 0,
    };
    let target = GROUP_BATCHES * rayon::current_num_threads().max(1) * opts.lockstep.batch();
    let (mut i, mut reported) = (0, 0);
    while i < units.len() {
        if store.contains(&units[i].key()) {
            p.skipped += 1;
            p.done += 1;
            i += 1;
            continue;
        }
        if p.done > reported {
            (opts.on_progress)(p);
            reported = p.done;
        }
        if opts.stop.load(Ordering::Relaxed) {
            break;
        }
        // The next group: pending units from `i` on.
        let mut group = Vec::new();
        let mut episodes = 0;
        while i < units.len() && group.len() < GROUP_MAX_UNITS && episodes < target {
            if store.contains(&units[i].key()) {
                // Stored units between pending ones count as done too.
                p.skipped += 1;
                p.done += 1;
            } else {
                episodes += units[i].episodes;
                group.push((units[i], &runs[i]));
            }
            i += 1;
        }
        let jobs: Vec<Job<'_>> = group
            .iter()
            .flat_map(|(u, run)| {
                (u.first_episode..u.first_episode + u.episodes).map(move |episode| Job {
                    run,
                    seed: u.seed,
                    episode,
                })
            })
            .collect();
        let results = run_jobs(&jobs, policies, env_params, opts.lockstep, &|_| {})?;
        let mut results = results.into_iter();
        for (u, _) in &group {
            let rec = UnitRecord {
                key: u.key(),
                unit: *u,
                episodes: results.by_ref().take(u.episodes).collect(),
            };
            store.append(&rec)?;
            p.done += 1;
            (opts.on_progress)(p);
        }
        reported = p.done;
    }
    if p.done > reported {
        (opts.on_progress)(p);
    }
    Ok(p)
}
