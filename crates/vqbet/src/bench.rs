//! Timing helpers behind `cargo xtask bench policy` and the criterion benches: random-weight models of
//! a preset, one decision (GPT forward + N samples), and one phase-2 training step.
//!
//! These measure exactly the code paths used in training and rollouts; they allocate their inputs once
//! and time only the calls. Numbers are wall-clock milliseconds (take medians: the machine is shared).

use crate::config::{OBS_DIM, ValidConfig};
use crate::data::{ObsStats, Prepared};
use crate::error::{Error, Result};
use crate::model::VqBet;
use crate::policy::{Policy, Samples};
use crate::synthetic::toy_demonstrations;
use crate::train::all_codes;
use crate::train::phase2::Stepper;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use std::time::Instant;

/// Push-T-like observation statistics (pixels in `[0, 512]`).
pub fn pusht_stats() -> ObsStats {
    ObsStats {
        min: [0.0; OBS_DIM],
        max: [512.0; OBS_DIM],
    }
}

/// A policy with the preset's architecture and the reference initialisation.
pub fn random_policy(cfg: &ValidConfig, seed: u64) -> Policy {
    Policy::new(VqBet::<f32>::random(cfg, pusht_stats(), seed))
}

/// A plausible observation window batch (deterministic).
pub fn obs_windows(batch: usize) -> Vec<[[f32; OBS_DIM]; 5]> {
    (0..batch)
        .map(|b| {
            let mut w = [[0.0f32; OBS_DIM]; 5];
            for (t, o) in w.iter_mut().enumerate() {
                for (k, v) in o.iter_mut().enumerate() {
                    *v = 100.0 + ((b * 31 + t * 7 + k * 13) % 300) as f32;
                }
            }
            w
        })
        .collect()
}

/// Median of `v` (which must be non-empty).
pub fn median(v: &[f64]) -> f64 {
    let mut s = v.to_vec();
    s.sort_by(f64::total_cmp);
    let n = s.len();
    if n % 2 == 1 {
        s[n / 2]
    } else {
        0.5 * (s[n / 2 - 1] + s[n / 2])
    }
}

/// Milliseconds of `iters` decisions of `n` samples for `batch` windows (after 10 warm-up calls).
pub fn decision_times(
    policy: &mut Policy,
    n: usize,
    batch: usize,
    iters: usize,
) -> Result<Vec<f64>> {
    let obs = obs_windows(batch);
    let mut out = Samples::default();
    let mut rng = ChaCha8Rng::seed_from_u64(0);
    for _ in 0..10 {
        policy.sample(&obs, n, 1.0, &mut rng, &mut out)?;
    }
    let mut times = Vec::with_capacity(iters);
    for _ in 0..iters {
        let t0 = Instant::now();
        policy.sample(&obs, n, 1.0, &mut rng, &mut out)?;
        times.push(t0.elapsed().as_secs_f64() * 1e3);
    }
    Ok(times)
}

/// Milliseconds of `iters` BID decisions at batch 1: `n` samples from `strong` and `n` from `weak`,
/// sequentially or with `rayon::join` (two threads of the current pool).
pub fn strong_weak_times(
    strong: &mut Policy,
    weak: &mut Policy,
    n: usize,
    iters: usize,
    parallel: bool,
) -> Result<Vec<f64>> {
    let obs = obs_windows(1);
    let (mut a, mut b) = (Samples::default(), Samples::default());
    let (mut ra, mut rb) = (ChaCha8Rng::seed_from_u64(1), ChaCha8Rng::seed_from_u64(2));
    let mut one = |a: &mut Samples,
                   b: &mut Samples,
                   ra: &mut ChaCha8Rng,
                   rb: &mut ChaCha8Rng|
     -> Result<()> {
        if parallel {
            let (x, y) = rayon::join(
                || strong.sample(&obs, n, 1.0, ra, a),
                || weak.sample(&obs, n, 1.0, rb, b),
            );
            x.and(y)
        } else {
            strong.sample(&obs, n, 1.0, ra, a)?;
            weak.sample(&obs, n, 1.0, rb, b)
        }
    };
    for _ in 0..10 {
        one(&mut a, &mut b, &mut ra, &mut rb)?;
    }
    let mut times = Vec::with_capacity(iters);
    for _ in 0..iters {
        let t0 = Instant::now();
        one(&mut a, &mut b, &mut ra, &mut rb)?;
        times.push(t0.elapsed().as_secs_f64() * 1e3);
    }
    Ok(times)
}

/// Milliseconds of `iters` batched BID decisions: one [`Policy::prepare`] of `batch` windows per
/// policy, then `n` samples per window from each window's own generator (the lockstep rollout path).
pub fn batched_strong_weak_times(
    strong: &mut Policy,
    weak: &mut Policy,
    n: usize,
    batch: usize,
    iters: usize,
) -> Result<Vec<f64>> {
    let obs = obs_windows(batch);
    let mut out: Vec<(Samples, Samples)> = vec![Default::default(); batch];
    let mut rngs: Vec<(ChaCha8Rng, ChaCha8Rng)> = (0..batch as u64)
        .map(|b| {
            (
                ChaCha8Rng::seed_from_u64(2 * b),
                ChaCha8Rng::seed_from_u64(2 * b + 1),
            )
        })
        .collect();
    let mut one = || -> Result<()> {
        strong.prepare(&obs, 1.0)?;
        weak.prepare(&obs, 1.0)?;
        for (b, ((a, w), (ra, rw))) in out.iter_mut().zip(&mut rngs).enumerate() {
            strong.draw(b, n, ra, a)?;
            weak.draw(b, n, rw, w)?;
        }
        Ok(())
    };
    for _ in 0..3 {
        one()?;
    }
    let mut times = Vec::with_capacity(iters);
    for _ in 0..iters {
        let t0 = Instant::now();
        one()?;
        times.push(t0.elapsed().as_secs_f64() * 1e3);
    }
    Ok(times)
}

/// A phase-2 training step of `cfg` ready to be timed: random model, synthetic windows.
pub struct TrainStepBench {
    cfg: ValidConfig,
    model: VqBet<f32>,
    prep: Prepared,
    codes: Vec<u16>,
    table: Vec<f32>,
    stepper: Stepper,
    pool: rayon::ThreadPool,
    step: usize,
}

impl TrainStepBench {
    /// Builds the model and enough synthetic windows for one batch, on a pool of `threads` threads.
    pub fn new(cfg: &ValidConfig, threads: usize) -> Result<TrainStepBench> {
        let episodes = cfg.phase2.batch_size.div_ceil(100).max(2) * 2;
        let demos = toy_demonstrations(episodes, 100, 0);
        let prep = Prepared::new(&demos, cfg)?;
        let model = VqBet::<f32>::random(cfg, prep.stats.clone(), 0);
        let codes = all_codes(&model.vqvae, &prep);
        let table = model.vqvae.decode_table();
        let stepper = Stepper::new(cfg, &model, &prep);
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .map_err(|e| Error::arg("threads", e.to_string()))?;
        Ok(TrainStepBench {
            cfg: cfg.clone(),
            model,
            prep,
            codes,
            table,
            stepper,
            pool,
            step: 0,
        })
    }

    /// Runs one training step; returns its loss.
    pub fn step(&mut self) -> Result<f64> {
        let TrainStepBench {
            cfg,
            model,
            prep,
            codes,
            table,
            stepper,
            pool,
            step,
        } = self;
        let s = *step;
        *step += 1;
        let (sums, _, _) = pool.install(|| stepper.step(cfg, model, prep, codes, table, s))?;
        Ok(sums.total(&cfg.loss, prep.chunk_dim))
    }

    /// Milliseconds of `iters` steps after `warmup` untimed ones.
    pub fn times(&mut self, warmup: usize, iters: usize) -> Result<Vec<f64>> {
        for _ in 0..warmup {
            self.step()?;
        }
        let mut t = Vec::with_capacity(iters);
        for _ in 0..iters {
            let t0 = Instant::now();
            self.step()?;
            t.push(t0.elapsed().as_secs_f64() * 1e3);
        }
        Ok(t)
    }
}
