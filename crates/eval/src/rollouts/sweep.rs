//! Running units of work into a results store: resumable, shardable, parallel over episodes.
//!
//! [`run_unit`] evaluates one [`WorkUnit`] (its episodes in lockstep batches on every thread,
//! [`crate::rollouts::lockstep`]) and returns its [`UnitRecord`]. [`run_sweep`] walks the units of a shard in
//! canonical order, skips those already in the store, runs the pending ones in groups whose episodes
//! share lockstep batches, appends each finished unit durably and reports progress; an interruption
//! (`stop` flag, Ctrl-C, `kill -9`) loses at most the group in flight. Results are bit-identical for
//! any thread count and batch size: an episode's randomness depends only on (evaluation seed,
//! episode), a window's policy forward does not depend on its batch, and episodes are collected in
//! index order.

use serde::{Deserialize, Serialize};
use std::sync::atomic::{AtomicBool, Ordering};

use bid::{Selector, SelectorKind};
use pusht_sim::EnvParams;

use crate::error::{EvalError, Result};
use crate::rollouts::lockstep::{Job, Lockstep, run_jobs};
use crate::rollouts::policy::ChunkPolicy;
use crate::rollouts::records::{EpisodeResult, UnitRecord};
use crate::rollouts::rollout::RolloutParams;
use crate::rollouts::spec::{Grid, RunConfig, SelectorSpec, Shard, WorkUnit};
use crate::rollouts::store::Store;

/// What to run: the grid, episodes per seed, and the fixed rollout and selector settings.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SweepSpec {
    /// The swept values.
    pub grid: Grid,
    /// Episodes per (configuration, seed).
    pub episodes: usize,
    /// Episodes per stored unit (the most an interruption can lose).
    pub block: usize,
    /// Rollout settings, noise scheme included; `ah` and the noise level are set per configuration.
    pub rollout: RolloutParams,
    /// Selector settings; `s`, `bins` and `window` are set per configuration.
    pub selector: bid::Params,
}

/// Builds the selector of `config` from the base parameters.
pub fn build_selector(config: &RunConfig, base: &bid::Params) -> Result<Box<dyn Selector>> {
    let mut p = base.clone();
    match config.selector {
        SelectorSpec::TvBid { s, bins } => {
            p.s = s;
            p.bins = bins;
        }
        SelectorSpec::SwBid { s, bins, window } => {
            p.s = s;
            p.bins = bins;
            p.window = window;
        }
        _ => {}
    }
    let valid = p
        .check()
        .map_err(|e| EvalError::Config(format!("selector params: {e}")))?;
    SelectorKind::from_name(config.selector.name())
        .and_then(|k| k.build(&valid, config.ah))
        .map_err(|e| EvalError::Config(format!("selector {}: {e}", config.selector.label())))
}

/// The rollout settings of `config`.
pub fn rollout_for(config: &RunConfig, spec: &SweepSpec) -> RolloutParams {
    let mut r = spec.rollout.clone();
    r.ah = config.ah;
    r.noise.level = config.noise;
    r
}

/// Runs episodes `episodes` of `config` under evaluation seed `seed` in parallel (rayon), collected in
/// episode order; `on_episode` is called (from worker threads) after each one finishes. Lockstep
/// batches of the default size ([`Lockstep::default`]); see [`run_episodes_with`].
pub fn run_episodes<P: ChunkPolicy + Sync>(
    config: &RunConfig,
    rollout: &RolloutParams,
    selector: &bid::Params,
    seed: u64,
    episodes: std::ops::Range<usize>,
    strong: &P,
    weak: &P,
    env_params: &EnvParams,
    on_episode: &(dyn Fn(&EpisodeResult) + Sync),
) -> Result<Vec<EpisodeResult>> {
    run_episodes_with(
        config,
        rollout,
        selector,
        seed,
        episodes,
        strong,
        weak,
        env_params,
        Lockstep::default(),
        on_episode,
    )
}

/// [`run_episodes`] with an explicit lockstep batch size (results do not depend on it).
pub fn run_episodes_with<P: ChunkPolicy + Sync>(
    config: &RunConfig,
    rollout: &RolloutParams,
    selector: &bid::Params,
    seed: u64,
    episodes: std::ops::Range<usize>,
    strong: &P,
    weak: &P,
    env_params: &EnvParams,
    lockstep: Lockstep,
    on_episode: &(dyn Fn(&EpisodeResult) + Sync),
) -> Result<Vec<EpisodeResult>> {
    rollout.check(strong.chunk_len())?;
    let jobs: Vec<Job<'_>> = episodes
        .map(|episode| Job {
            config,
            rollout,
            seed,
            episode,
        })
        .collect();
    run_jobs(
        &jobs, selector, strong, weak, env_params, lockstep, on_episode,
    )
}

/// Evaluates one unit: its episodes in parallel, collected in order.
pub fn run_unit<P: ChunkPolicy + Sync>(
    unit: &WorkUnit,
    spec: &SweepSpec,
    strong: &P,
    weak: &P,
    env_params: &EnvParams,
) -> Result<UnitRecord> {
    let rollout = rollout_for(&unit.config, spec);
    let episodes = run_episodes(
        &unit.config,
        &rollout,
        &spec.selector,
        unit.seed,
        unit.first_episode..unit.first_episode + unit.episodes,
        strong,
        weak,
        env_params,
        &|_| {},
    )?;
    Ok(UnitRecord {
        key: unit.key(),
        unit: *unit,
        episodes,
    })
}

/// Progress of a sweep, reported after every unit.
#[derive(Clone, Copy, Debug)]
pub struct Progress {
    /// Units of this shard done (including those found in the store).
    pub done: usize,
    /// Units of this shard.
    pub total: usize,
    /// Units skipped because the store had them.
    pub skipped: usize,
}

/// Runs the units of `shard` not yet in `store`, appending each as it finishes. Returns the final
/// progress; stops early (without error) when `stop` is set. Lockstep batches of the default size; see
/// [`run_sweep_with`].
pub fn run_sweep<P: ChunkPolicy + Sync>(
    spec: &SweepSpec,
    shard: Shard,
    strong: &P,
    weak: &P,
    env_params: &EnvParams,
    store: &mut Store<UnitRecord>,
    stop: &AtomicBool,
    on_progress: &mut dyn FnMut(Progress),
) -> Result<Progress> {
    run_sweep_with(
        spec,
        shard,
        strong,
        weak,
        env_params,
        store,
        stop,
        Lockstep::default(),
        on_progress,
    )
}

/// Most units run together in one lockstep group (bounds what an interruption loses).
pub const GROUP_MAX_UNITS: usize = 64;
/// A group gathers at least this many batches' worth of episodes (keeps batches full past the first
/// finished episodes: a group's last episodes run in a draining batch).
pub const GROUP_BATCHES: usize = 4;

/// [`run_sweep`] with an explicit lockstep batch size. Pending units are run in groups (at least
/// [`GROUP_BATCHES`] x threads x batch episodes, at most [`GROUP_MAX_UNITS`] units) whose episodes
/// share lockstep batches across configurations and seeds; each group's units are appended in
/// canonical order when it finishes, so an interruption loses at most the group in flight. Records
/// do not depend on the batch size, the grouping or the thread count.
pub fn run_sweep_with<P: ChunkPolicy + Sync>(
    spec: &SweepSpec,
    shard: Shard,
    strong: &P,
    weak: &P,
    env_params: &EnvParams,
    store: &mut Store<UnitRecord>,
    stop: &AtomicBool,
    lockstep: Lockstep,
    on_progress: &mut dyn FnMut(Progress),
) -> Result<Progress> {
    spec.grid.check(strong.chunk_len())?;
    let units = shard.select(&spec.grid.units(spec.episodes, spec.block));
    let rollouts: Vec<RolloutParams> = units.iter().map(|u| rollout_for(&u.config, spec)).collect();
    run_units_with(
        &units,
        &rollouts,
        &spec.selector,
        strong,
        weak,
        env_params,
        store,
        stop,
        lockstep,
        on_progress,
    )
}

/// Runs the `units` not yet in `store` (in their order, each with the rollout settings at the same
/// position of `rollouts`), appending each as it finishes; see [`run_sweep_with`] for the grouping and
/// what an interruption loses. The stages of [`crate::reproduce::pipeline`] use it with per-unit start states.
pub fn run_units_with<P: ChunkPolicy + Sync>(
    units: &[WorkUnit],
    rollouts: &[RolloutParams],
    selector: &bid::Params,
    strong: &P,
    weak: &P,
    env_params: &EnvParams,
    store: &mut Store<UnitRecord>,
    stop: &AtomicBool,
    lockstep: Lockstep,
    on_progress: &mut dyn FnMut(Progress),
) -> Result<Progress> {
    lockstep.check()?;
    if units.len() != rollouts.len() {
        return Err(EvalError::Config(format!(
            "{} units but {} rollout settings",
            units.len(),
            rollouts.len()
        )));
    }
    for r in rollouts {
        r.check(strong.chunk_len())?;
    }
    let mut p = Progress {
        done: 0,
        total: units.len(),
        skipped: 0,
    };
    let target = GROUP_BATCHES * rayon::current_num_threads().max(1) * lockstep.batch;
    let mut i = 0;
    while i < units.len() {
        if store.contains(&units[i].key()) {
            p.skipped += 1;
            p.done += 1;
            on_progress(p);
            i += 1;
            continue;
        }
        if stop.load(Ordering::Relaxed) {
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
                group.push((units[i], &rollouts[i]));
            }
            i += 1;
        }
        let jobs: Vec<Job<'_>> = group
            .iter()
            .flat_map(|(u, r)| {
                (u.first_episode..u.first_episode + u.episodes).map(move |episode| Job {
                    config: &u.config,
                    rollout: r,
                    seed: u.seed,
                    episode,
                })
            })
            .collect();
        let results = run_jobs(&jobs, selector, strong, weak, env_params, lockstep, &|_| {})?;
        let mut results = results.into_iter();
        for (u, _) in &group {
            let rec = UnitRecord {
                key: u.key(),
                unit: *u,
                episodes: results.by_ref().take(u.episodes).collect(),
            };
            store.append(&rec)?;
            p.done += 1;
            on_progress(p);
        }
    }
    Ok(p)
}
