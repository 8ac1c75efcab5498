//! Lockstep evaluation: many episodes advanced together, one batched policy forward per step.
//!
//! Each worker thread keeps up to `batch` episodes in flight (any mix of configurations, seeds and
//! episodes: they share the strong and weak networks). At every environment step it gathers the
//! observation windows of the episodes that decide now, runs one batched strong forward and one
//! batched weak forward ([`ChunkPolicy::prepare_batch`]: for VQ-BeT, the GPT over `batch x 5` tokens as
//! matrix-matrix products), lets every episode draw its samples from its own generators
//! ([`ChunkPolicy::draw_prepared`]), then runs each episode's selector, noise and simulator step
//! ([`EpisodeRun`]). Finished episodes leave the batch and the next episodes of the job list join, so
//! the batch stays full; AH = 1 and AH = 3 episodes share a batch (those not deciding this step just
//! step). Workers pull episodes from a shared counter.
//!
//! Determinism: an episode's random draws come from its own streams, and a VQ-BeT window's forward
//! is bit-identical whatever else is in the batch (fixed per-row rounding, `vqbet::rowkernel`), so the
//! records do not depend on the batch size, on which episodes share a batch, or on the thread count
//! (all tested). Results are returned in job order.
//!
//! Pixel policies ([`ChunkPolicy::pixels`], LeRobot's image VQ-BeT) draw one episode at a time from the
//! window of its last simulator states ([`ChunkPolicy::sample_states`]), which each slot keeps beside
//! the keypoint window; keypoint policies never see it.

use serde::{Deserialize, Serialize};
use std::sync::Mutex;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};

use bid::Selector;
use pusht_sim::{EnvParams, PushTEnv};

use crate::error::{EvalError, Result};
use crate::rollouts::policy::{
    ChunkPolicy, Draw, OBS_WINDOW, PolicyPair, PolicySamples, Window, draw_batch,
};
use crate::rollouts::records::EpisodeResult;
use crate::rollouts::rollout::EpisodeRun;
use crate::rollouts::rollout::ValidRun;

/// Episodes per worker batch by default. On 2 cores (`cpu` preset, `cargo xtask bench rollouts
/// --threads 2`) batches of 8 / 16 / 32 gave 8100 / 8550 / 8430 episode-steps/s (16 and 32 equal within
/// the noise of the shared machine; 32 leaves room for larger models). Results do not depend on it.
pub const DEFAULT_BATCH: usize = 32;

/// How many episodes each worker advances together: at least one (checked by [`Lockstep::new`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(try_from = "usize", into = "usize")]
pub struct Lockstep {
    batch: usize,
}

impl Default for Lockstep {
    fn default() -> Self {
        Self {
            batch: DEFAULT_BATCH,
        }
    }
}

impl Lockstep {
    /// `batch` episodes in flight per worker thread (1 = one episode at a time, the unbatched path).
    pub fn new(batch: usize) -> Result<Self> {
        if batch == 0 {
            return Err(EvalError::invalid("batch", "must be >= 1"));
        }
        Ok(Self { batch })
    }

    /// Episodes in flight per worker thread.
    pub fn batch(&self) -> usize {
        self.batch
    }
}

impl TryFrom<usize> for Lockstep {
    type Error = EvalError;
    fn try_from(batch: usize) -> Result<Self> {
        Self::new(batch)
    }
}

impl From<Lockstep> for usize {
    fn from(l: Lockstep) -> usize {
        l.batch
    }
}

/// One episode to run.
#[derive(Clone, Copy, Debug)]
pub struct Job<'a> {
    /// Its run: configuration, rollout settings and selector, checked.
    pub run: &'a ValidRun,
    /// Evaluation seed.
    pub seed: u64,
    /// Episode index.
    pub episode: usize,
}

/// Runs `jobs` in lockstep batches on the current rayon pool (one worker per thread, each with its
/// own policy clones); returns their results in job order. `on_episode` is called from worker threads
/// as episodes finish.
pub fn run_jobs<P: ChunkPolicy + Sync>(
    jobs: &[Job<'_>],
    policies: PolicyPair<'_, P>,
    env_params: &EnvParams,
    lockstep: Lockstep,
    on_episode: &(dyn Fn(&EpisodeResult) + Sync),
) -> Result<Vec<EpisodeResult>> {
    let ph = policies.strong.chunk_len();
    if let Some(j) = jobs.iter().find(|j| j.run.rollout().chunk_len() != ph) {
        return Err(EvalError::invalid(
            "policy",
            format!(
                "chunks of {ph} actions, but {} was checked for {}",
                j.run.config().key(),
                j.run.rollout().chunk_len()
            ),
        ));
    }
    PushTEnv::new(env_params.clone())?;
    if jobs.is_empty() {
        return Ok(Vec::new());
    }
    let threads = rayon::current_num_threads().clamp(1, jobs.len());
    let batch = lockstep.batch.min(jobs.len().div_ceil(threads));
    let next = AtomicUsize::new(0);
    let failed = AtomicBool::new(false);
    let done: Mutex<Vec<(usize, EpisodeResult)>> = Mutex::new(Vec::with_capacity(jobs.len()));
    let error: Mutex<Option<EvalError>> = Mutex::new(None);
    let ctx = Ctx {
        jobs,
        env_params,
        batch,
        next: &next,
        failed: &failed,
        on_episode,
    };
    rayon::scope(|sc| {
        for _ in 0..threads {
            let (ctx, done, error) = (&ctx, &done, &error);
            sc.spawn(move |_| {
                let mut local = Vec::new();
                let (mut s, mut w) = (policies.strong.clone(), policies.weak.clone());
                let r = worker(ctx, &mut s, &mut w, &mut local);
                done.lock().expect("no panics hold it").extend(local);
                if let Err(e) = r {
                    ctx.failed.store(true, Ordering::Relaxed);
                    error.lock().expect("no panics hold it").get_or_insert(e);
                }
            });
        }
    });
    if let Some(e) = error.into_inner().expect("no panics hold it") {
        return Err(e);
    }
    let mut done = done.into_inner().expect("no panics hold it");
    done.sort_by_key(|(i, _)| *i);
    debug_assert_eq!(done.len(), jobs.len());
    Ok(done.into_iter().map(|(_, r)| r).collect())
}

struct Ctx<'a, 'j> {
    jobs: &'a [Job<'j>],
    env_params: &'a EnvParams,
    batch: usize,
    next: &'a AtomicUsize,
    failed: &'a AtomicBool,
    on_episode: &'a (dyn Fn(&EpisodeResult) + Sync),
}

/// An episode in flight.
struct Slot {
    job: usize,
    run: EpisodeRun,
    env: PushTEnv,
    selector: Box<dyn Selector>,
    strong: PolicySamples,
    weak: PolicySamples,
    n_strong: usize,
    n_weak: usize,
    /// The last simulator states, oldest first (left-padded with the first, as the keypoint window).
    states: [[f64; 5]; OBS_WINDOW],
}

impl Slot {
    /// This episode's part of a batched draw from the strong (or weak) policy.
    fn draw(&mut self, weak: bool) -> Draw<'_> {
        let window = *self.run.window();
        let (rng_strong, rng_weak) = self.run.rngs();
        if weak {
            Draw {
                window,
                n: self.n_weak,
                rng: rng_weak,
                out: &mut self.weak,
            }
        } else {
            Draw {
                window,
                n: self.n_strong,
                rng: rng_strong,
                out: &mut self.strong,
            }
        }
    }

    /// A pixel policy's strong (or weak) draws for this episode, from its last states.
    fn sample_states<P: ChunkPolicy>(&mut self, policy: &mut P, t: f32, weak: bool) -> Result<()> {
        let (rng_strong, rng_weak) = self.run.rngs();
        if weak {
            policy.sample_states(&self.states, self.n_weak, t, rng_weak, &mut self.weak)
        } else {
            policy.sample_states(&self.states, self.n_strong, t, rng_strong, &mut self.strong)
        }
    }
}

fn worker<P: ChunkPolicy>(
    ctx: &Ctx<'_, '_>,
    strong: &mut P,
    weak: &mut P,
    out: &mut Vec<(usize, EpisodeResult)>,
) -> Result<()> {
    let mut slots: Vec<Slot> = Vec::with_capacity(ctx.batch);
    let mut spare: Vec<(PushTEnv, PolicySamples, PolicySamples)> = Vec::new();
    let mut windows: Vec<Window> = Vec::with_capacity(ctx.batch);
    let mut group: Vec<usize> = Vec::with_capacity(ctx.batch);
    let mut temps: Vec<f32> = Vec::new();
    loop {
        if ctx.failed.load(Ordering::Relaxed) {
            return Ok(());
        }
        // Keep the batch full.
        while slots.len() < ctx.batch {
            let j = ctx.next.fetch_add(1, Ordering::Relaxed);
            let Some(job) = ctx.jobs.get(j) else { break };
            let (mut env, s, w) = match spare.pop() {
                Some(x) => x,
                None => (
                    PushTEnv::new(ctx.env_params.clone())?,
                    PolicySamples::default(),
                    PolicySamples::default(),
                ),
            };
            let mut selector = job.run.selector().build();
            let run = EpisodeRun::start(
                &mut env,
                selector.as_mut(),
                job.run.rollout(),
                job.seed,
                job.episode,
                None,
            )?;
            let rollout = job.run.rollout();
            let states = [env.state(); OBS_WINDOW];
            slots.push(Slot {
                job: j,
                run,
                env,
                selector,
                strong: s,
                weak: w,
                n_strong: rollout.n_samples,
                n_weak: rollout.n_weak,
                states,
            });
        }
        if slots.is_empty() {
            return Ok(());
        }
        // Batched decisions, one round per distinct temperature (usually one).
        temps.clear();
        for s in slots.iter().filter(|s| s.run.needs_decision()) {
            let t = ctx.jobs[s.job].run.rollout().temperature;
            if !temps.iter().any(|x| x.to_bits() == t.to_bits()) {
                temps.push(t);
            }
        }
        for &t in &temps {
            let deciding = |s: &Slot| {
                s.run.needs_decision()
                    && ctx.jobs[s.job].run.rollout().temperature.to_bits() == t.to_bits()
            };
            group.clear();
            group.extend((0..slots.len()).filter(|&i| deciding(&slots[i])));
            if strong.pixels() {
                for &i in &group {
                    slots[i].sample_states(strong, t, false)?;
                }
            } else {
                draw_batch(strong, t, &mut slots, &group, &mut windows, |s| {
                    s.draw(false)
                })?;
            }
            for &i in &group {
                let s = &mut slots[i];
                s.weak.n = 0;
                s.weak.chunks.clear();
            }
            group.retain(|&i| {
                let run = ctx.jobs[slots[i].job].run;
                run.config().selector.needs_weak() && run.rollout().n_weak > 0
            });
            if weak.pixels() {
                for &i in &group {
                    slots[i].sample_states(weak, t, true)?;
                }
            } else {
                draw_batch(weak, t, &mut slots, &group, &mut windows, |s| s.draw(true))?;
            }
            for s in slots.iter_mut().filter(|s| deciding(s)) {
                s.run
                    .decide(s.selector.as_mut(), &s.strong, &s.weak, None)?;
            }
        }
        // Every episode steps; finished ones leave.
        let mut i = 0;
        while i < slots.len() {
            let s = &mut slots[i];
            s.run.step(&mut s.env, None)?;
            s.states.copy_within(1.., 0);
            s.states[OBS_WINDOW - 1] = s.env.state();
            if s.run.is_done() {
                let s = slots.swap_remove(i);
                let r = s.run.result();
                (ctx.on_episode)(&r);
                out.push((s.job, r));
                spare.push((s.env, s.strong, s.weak));
            } else {
                i += 1;
            }
        }
    }
}
