//! Throughput of lockstep rollouts against one-episode-at-a-time rollouts, in one process on the same
//! episodes (behind `cargo xtask bench rollouts`).
//!
//! Workload of the issue that introduced lockstep evaluation: TV-BID (s = 1, 12 bins), AH = 1, the
//! official action noise at η = 1, N = 20 strong + 20 weak samples, 300-step episodes. With random
//! weights no episode succeeds, so every episode runs its 300 steps and batches stay full.

use serde::Serialize;
use std::time::Instant;

use pusht_sim::EnvParams;

use crate::error::{EvalError, Result};
use crate::rollouts::lockstep::{Job, Lockstep, run_jobs};
use crate::rollouts::noise::NoiseParams;
use crate::rollouts::policy::{ChunkPolicy, PolicyPair};
use crate::rollouts::rollout::{RolloutParams, ValidRun};
use crate::rollouts::spec::{RunConfig, SelectorSpec};

/// One line of `cargo xtask bench rollouts`.
#[derive(Clone, Debug, Serialize)]
pub struct RolloutBench {
    /// Lockstep batch per worker thread.
    pub batch: usize,
    /// Worker threads.
    pub threads: usize,
    /// Episodes run (each twice: batched and at batch 1).
    pub episodes: usize,
    /// Environment steps per second, all threads, at `batch`.
    pub episode_steps_per_s: f64,
    /// Decisions per second at `batch`.
    pub decisions_per_s: f64,
    /// Environment steps per second at batch 1, same episodes, same process.
    pub batch1_episode_steps_per_s: f64,
    /// `episode_steps_per_s / batch1_episode_steps_per_s`.
    pub speedup: f64,
    /// Whether both runs produced the same records (they must).
    pub records_identical: bool,
    /// Alternating repetitions of each run; the figures are the fastest of each (robust on a shared
    /// machine).
    pub reps: usize,
}

/// Runs `episodes` episodes of the benchmark workload on `threads` threads at batch 1 and at `batch`,
/// alternating, `reps` times each, and reports the fastest run of each.
pub fn bench_rollouts<P: ChunkPolicy + Sync>(
    strong: &P,
    weak: &P,
    episodes: usize,
    batch: usize,
    threads: usize,
    reps: usize,
) -> Result<RolloutBench> {
    for (field, v) in [("episodes", episodes), ("threads", threads), ("reps", reps)] {
        if v == 0 {
            return Err(EvalError::invalid(field, "must be >= 1"));
        }
    }
    let lockstep = Lockstep::new(batch)?;
    let config = RunConfig {
        ah: 1,
        noise: 1.0,
        selector: SelectorSpec::TvBid { s: 1.0, bins: 12 },
        temperature: None,
    };
    let rollout = RolloutParams {
        ah: 1,
        n_samples: 20,
        n_weak: 20,
        noise: NoiseParams::official(1.0),
        ..RolloutParams::default()
    };
    let run = ValidRun::new(
        config,
        &rollout,
        &bid::Params::default(),
        strong.chunk_len(),
    )?;
    let jobs: Vec<Job<'_>> = (0..episodes)
        .map(|episode| Job {
            run: &run,
            seed: 0,
            episode,
        })
        .collect();
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .map_err(|e| EvalError::invalid("threads", e.to_string()))?;
    let policies = PolicyPair { strong, weak };
    let timed = |lockstep: Lockstep| {
        pool.install(|| {
            let t0 = Instant::now();
            let r = run_jobs(&jobs, policies, &EnvParams::default(), lockstep, &|_| {})?;
            Ok::<_, EvalError>((t0.elapsed().as_secs_f64(), r))
        })
    };
    let (mut t1, mut tb) = (f64::INFINITY, f64::INFINITY);
    let (mut r1, mut rb) = (Vec::new(), Vec::new());
    for _ in 0..reps {
        let (t, r) = timed(Lockstep::new(1)?)?;
        t1 = t1.min(t);
        r1 = r;
        let (t, r) = timed(lockstep)?;
        tb = tb.min(t);
        rb = r;
    }
    let steps: usize = rb.iter().map(|r| r.steps).sum();
    let decisions: usize = rb.iter().map(|r| r.decisions).sum();
    let x = steps as f64 / tb;
    let x1 = steps as f64 / t1;
    Ok(RolloutBench {
        batch,
        threads,
        episodes,
        episode_steps_per_s: x,
        decisions_per_s: decisions as f64 / tb,
        batch1_episode_steps_per_s: x1,
        speedup: x / x1,
        records_identical: r1 == rb,
        reps,
    })
}
