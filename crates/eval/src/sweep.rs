//! Running units of work into a results store: resumable, shardable, parallel over episodes.
//!
//! [`run_unit`] evaluates one [`WorkUnit`] (its episodes in parallel with rayon, each on its own clones
//! of the policies and environment) and returns its [`UnitRecord`]. [`run_sweep`] walks the units of a
//! shard in canonical order, skips those already in the store, appends each finished one durably and
//! reports progress; an interruption (`stop` flag, Ctrl-C, `kill -9`) loses at most the unit in flight.
//! Results are bit-identical for any thread count: an episode's randomness depends only on
//! (evaluation seed, episode), and episodes are collected in index order.

use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::sync::atomic::{AtomicBool, Ordering};

use bid::{Selector, SelectorKind};
use pusht_sim::{EnvParams, PushTEnv};

use crate::error::{EvalError, Result};
use crate::grid::{Grid, RunConfig, SelectorSpec, Shard, WorkUnit};
use crate::policy::ChunkPolicy;
use crate::results::{EpisodeResult, UnitRecord};
use crate::rollout::{RolloutParams, Scratch, run_episode};
use crate::store::Store;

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
/// episode order; `on_episode` is called (from worker threads) after each one finishes.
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
    rollout.check(strong.chunk_len())?;
    // Fail on bad settings before spawning work.
    build_selector(config, selector)?;
    PushTEnv::new(env_params.clone())?;
    let needs_weak = config.selector.needs_weak();
    let results: Vec<Result<EpisodeResult>> = episodes
        .into_par_iter()
        .map_init(
            || {
                let env = PushTEnv::new(env_params.clone()).expect("checked above");
                let sel = build_selector(config, selector).expect("checked above");
                (env, sel, strong.clone(), weak.clone(), Scratch::default())
            },
            |(env, sel, s, w, scratch), ep| {
                let w = needs_weak.then_some(w);
                let r = run_episode(env, s, w, sel.as_mut(), rollout, seed, ep, scratch, None)?;
                on_episode(&r);
                Ok(r)
            },
        )
        .collect();
    results.into_iter().collect()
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
/// progress; stops early (without error) when `stop` is set.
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
    spec.grid.check(strong.chunk_len())?;
    let units = shard.select(&spec.grid.units(spec.episodes, spec.block));
    let mut p = Progress {
        done: 0,
        total: units.len(),
        skipped: 0,
    };
    for unit in &units {
        if store.contains(&unit.key()) {
            p.skipped += 1;
        } else {
            if stop.load(Ordering::Relaxed) {
                break;
            }
            let rec = run_unit(unit, spec, strong, weak, env_params)?;
            store.append(&rec)?;
        }
        p.done += 1;
        on_progress(p);
    }
    Ok(p)
}
