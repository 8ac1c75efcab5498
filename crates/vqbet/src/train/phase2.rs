//! Phase-2 loop: GPT + heads on the training windows with the VQ-VAE frozen (AdamW, decoupled decay on
//! matrices, optional clipping, warm-up + cosine), validation, periodic and weak checkpoints.

use super::runlog::LogRow;
use super::{CheckpointKind, Ctx, PhaseEnd, Rate, TrainEvent, all_codes, reduce_grads, spaced};
use crate::checkpoint::{self, TrainState};
use crate::config::{OBS_DIM, ValidConfig};
use crate::data::{EpochSampler, ObsStats, Prepared, Windows};
use crate::error::{Error, Result};
use crate::loss::LossSums;
use crate::model::VqBet;
use crate::optim::{Adam, WeightDecay, clip_grad_norm};
use crate::prior::{PriorCache, ShardInputs};
use crate::rng::{Purpose, stream};
use crate::schedule::lr_at;
use rayon::prelude::*;

/// Per-shard buffers.
struct Worker {
    cache: PriorCache<f32>,
    grads: Vec<f32>,
    obs: Vec<f32>,
    chunks: Vec<f32>,
    codes: Vec<u16>,
    sums: LossSums,
}

/// Training-time observation augmentation in normalised units: the block keypoints' shift and
/// every coordinate's jitter, per dimension (the pixel amounts over each dimension's half range).
#[derive(Clone, Copy, Debug)]
struct Augment {
    shift: [f32; OBS_DIM],
    jitter: [f32; OBS_DIM],
}

impl Augment {
    /// The augmentation of `cfg` on data normalised by `stats`; `None` when both amounts are 0.
    fn of(cfg: &ValidConfig, stats: &ObsStats) -> Option<Self> {
        let (shift, jitter) = (cfg.data.obs_shift_px, cfg.data.obs_jitter_px);
        if shift == 0.0 && jitter == 0.0 {
            return None;
        }
        let per_px = |k: usize| {
            let half = 0.5 * f64::from(stats.max[k] - stats.min[k]);
            if half > 1e-6 { 1.0 / half } else { 0.0 }
        };
        Some(Self {
            // The 9 block keypoints are the first 18 dimensions; the agent (the last 2) stays.
            shift: std::array::from_fn(|k| {
                if k < 18 {
                    (shift * per_px(k)) as f32
                } else {
                    0.0
                }
            }),
            jitter: std::array::from_fn(|k| (jitter * per_px(k)) as f32),
        })
    }

    /// Augments the `seqs` windows of `t` tokens in `obs` from `rng`: one shift per window (x and y
    /// shared by the keypoints), one jitter per coordinate.
    fn apply(&self, obs: &mut [f32], t: usize, rng: &mut rand_chacha::ChaCha8Rng) {
        use rand::RngExt;
        for window in obs.chunks_mut(t * OBS_DIM) {
            let dx = 2.0 * rng.random::<f32>() - 1.0;
            let dy = 2.0 * rng.random::<f32>() - 1.0;
            for frame in window.chunks_mut(OBS_DIM) {
                for (k, v) in frame.iter_mut().enumerate() {
                    let d = if k % 2 == 0 { dx } else { dy };
                    *v += d * self.shift[k] + crate::rng::normal(rng) as f32 * self.jitter[k];
                }
            }
        }
    }
}

impl Worker {
    /// Gathers the tokens of `windows` (indices into `win`) into the shard inputs.
    fn gather(
        &mut self,
        prep: &Prepared,
        win: &Windows,
        windows: impl Iterator<Item = usize>,
        codes: &[u16],
        g_n: usize,
    ) {
        let (t, cd) = (win.obs_window, prep.chunk_dim);
        self.obs.clear();
        self.chunks.clear();
        self.codes.clear();
        for w in windows {
            for &s in &win.tokens[w * t..(w + 1) * t] {
                let s = s as usize;
                self.obs
                    .extend_from_slice(&prep.obs_norm[s * OBS_DIM..(s + 1) * OBS_DIM]);
                self.chunks
                    .extend_from_slice(&prep.chunks[s * cd..(s + 1) * cd]);
                self.codes.extend_from_slice(&codes[s * g_n..(s + 1) * g_n]);
            }
        }
    }
}

fn validate(
    cfg: &ValidConfig,
    model: &VqBet<f32>,
    prep: &Prepared,
    codes: &[u16],
    table: &[f32],
    workers: &mut [Worker],
) -> Option<LossSums> {
    let win = &prep.val;
    if win.is_empty() {
        return None;
    }
    let t = cfg.data.obs_window;
    let g_n = cfg.vqvae.layers;
    let idx = spaced(win.len(), cfg.phase2.val_windows);
    let total_rows = idx.len() * t;
    let shards: Vec<(usize, &[usize])> = idx.chunks(cfg.phase2.shard_size).enumerate().collect();
    let mut total = LossSums::default();
    for round in shards.chunks(workers.len()) {
        workers
            .par_iter_mut()
            .zip(round.par_iter())
            .for_each(|(w, (si, ids))| {
                w.gather(prep, win, ids.iter().copied(), codes, g_n);
                let inp = ShardInputs {
                    obs: &w.obs,
                    target_chunks: &w.chunks,
                    target_codes: &w.codes,
                    seqs: ids.len(),
                    t,
                };
                let mut rng = stream(cfg.seed, Purpose::Validation, *si as u64, 0);
                w.sums = model.prior.loss_grad(
                    cfg,
                    &model.prior_params,
                    &mut [],
                    &inp,
                    table,
                    total_rows,
                    &mut w.cache,
                    &mut rng,
                    false,
                    false,
                );
            });
        for w in workers.iter().take(round.len()) {
            total.add(&w.sums);
        }
    }
    Some(total)
}

/// One phase-2 optimiser step over sharded workers (used by the loop and by the benchmarks).
pub(crate) struct Stepper {
    workers: Vec<Worker>,
    grads: Vec<f32>,
    /// AdamW state.
    pub(crate) adam: Adam<f32>,
    sampler: EpochSampler,
    idx: Vec<u32>,
    norm_partials: Vec<f64>,
}

impl Stepper {
    pub(crate) fn new(cfg: &ValidConfig, model: &VqBet<f32>, prep: &Prepared) -> Stepper {
        let p2 = &cfg.phase2;
        let (t, g_n, cd) = (cfg.data.obs_window, cfg.vqvae.layers, prep.chunk_dim);
        let n_params = model.prior_params.len();
        let workers = (0..p2.batch_size.div_ceil(p2.shard_size))
            .map(|_| Worker {
                cache: model.prior.cache(p2.shard_size, t),
                grads: vec![0.0; n_params],
                obs: Vec::with_capacity(p2.shard_size * t * OBS_DIM),
                chunks: Vec::with_capacity(p2.shard_size * t * cd),
                codes: Vec::with_capacity(p2.shard_size * t * g_n),
                sums: LossSums::default(),
            })
            .collect();
        Stepper {
            workers,
            grads: vec![0.0; n_params],
            adam: Adam::new(
                model.prior.layout.decay_mask(),
                p2.betas,
                p2.eps,
                p2.weight_decay,
                WeightDecay::Decoupled,
            ),
            sampler: EpochSampler::new(prep.train.len(), cfg.seed, Purpose::Phase2Batches),
            idx: Vec::with_capacity(p2.batch_size),
            norm_partials: Vec::new(),
        }
    }

    /// Step `step` (0-based): returns the loss sums, the gradient norm before clipping and the lr.
    pub(crate) fn step(
        &mut self,
        cfg: &ValidConfig,
        model: &mut VqBet<f32>,
        prep: &Prepared,
        codes: &[u16],
        table: &[f32],
        step: usize,
    ) -> Result<(LossSums, f64, f64)> {
        let p2 = &cfg.phase2;
        let (t, g_n, cd) = (cfg.data.obs_window, cfg.vqvae.layers, prep.chunk_dim);
        let batch = p2.batch_size;
        self.sampler.batch(step, batch, &mut self.idx);
        let lr = lr_at(
            p2.schedule,
            p2.lr,
            p2.warmup_steps,
            p2.min_lr_fraction,
            step,
            p2.steps,
        );
        let augment = Augment::of(cfg, &prep.stats);
        {
            let m: &VqBet<f32> = model;
            let idx = &self.idx;
            self.workers.par_iter_mut().enumerate().for_each(|(s, w)| {
                let lo = s * p2.shard_size;
                let hi = (lo + p2.shard_size).min(batch);
                w.gather(
                    prep,
                    &prep.train,
                    idx[lo..hi].iter().map(|&i| i as usize),
                    codes,
                    g_n,
                );
                if let Some(aug) = &augment {
                    let mut rng = stream(cfg.seed, Purpose::Augment, step as u64, s as u64);
                    aug.apply(&mut w.obs, t, &mut rng);
                }
                w.grads.fill(0.0);
                let inp = ShardInputs {
                    obs: &w.obs,
                    target_chunks: &w.chunks,
                    target_codes: &w.codes,
                    seqs: hi - lo,
                    t,
                };
                let mut rng = stream(cfg.seed, Purpose::Phase2Shard, step as u64, s as u64);
                w.sums = m.prior.loss_grad(
                    cfg,
                    &m.prior_params,
                    &mut w.grads,
                    &inp,
                    table,
                    batch * t,
                    &mut w.cache,
                    &mut rng,
                    true,
                    true,
                );
            });
        }
        let workers = &self.workers;
        reduce_grads(&mut self.grads, workers.len(), |s| &workers[s].grads);
        let mut sums = LossSums::default();
        for w in &self.workers {
            sums.add(&w.sums);
        }
        let loss = sums.total(&cfg.loss, cd);
        let gnorm = clip_grad_norm(&mut self.grads, p2.grad_clip, &mut self.norm_partials);
        if !loss.is_finite() || !gnorm.is_finite() {
            return Err(Error::Diverged {
                phase: 2,
                step: step + 1,
                message: format!("loss = {loss}, gradient norm = {gnorm}"),
            });
        }
        self.adam.step(&mut model.prior_params, &self.grads, lr);
        Ok((sums, gnorm, lr))
    }
}

/// Runs phase 2 from `state` (or from step 0) to `phase2.steps`.
pub(super) fn run(
    ctx: &mut Ctx<'_>,
    model: &mut VqBet<f32>,
    state: Option<TrainState>,
) -> Result<PhaseEnd> {
    let (cfg, prep) = (ctx.cfg, ctx.prep);
    let p2 = &cfg.phase2;
    let cd = prep.chunk_dim;
    let codes = all_codes(&model.vqvae, prep);
    let table = model.vqvae.decode_table();
    let mut stepper = Stepper::new(cfg, model, prep);
    let start = match state {
        Some(s) => {
            stepper.adam.m = s.m;
            stepper.adam.v = s.v;
            stepper.adam.t = s.t;
            s.step
        }
        None => 0,
    };
    ctx.observer.on_event(&TrainEvent::PhaseStarted {
        phase: 2,
        start_step: start,
        total_steps: p2.steps,
    });
    let mut rate = Rate::new();
    let weak_step = cfg.weak_step();
    let mut last_saved = None;
    for step in start..p2.steps {
        let (sums, gnorm, lr) = stepper.step(cfg, model, prep, &codes, &table, step)?;
        let done = step + 1;
        let n = sums.rows.max(1) as f64;
        let mut row = LogRow {
            phase: 2,
            step: done,
            lr,
            loss: sums.total(&cfg.loss, cd),
            focal_primary: Some(sums.focal_primary / n),
            focal_secondary: Some(sums.focal_secondary / n),
            offset_l1_px: Some(sums.l1_px(cd)),
            grad_norm: Some(gnorm),
            ..Default::default()
        };
        let val_due = done % p2.val_every == 0 || done == p2.steps;
        if let Some(v) = val_due
            .then(|| validate(cfg, model, prep, &codes, &table, &mut stepper.workers))
            .flatten()
        {
            let val = v.total(&cfg.loss, cd);
            row.val_loss = Some(val);
            row.val_l1_px = Some(v.l1_px(cd));
            // The validation optimum so far, kept for stopping there instead of at the schedule's
            // end (earlier rows come back from loss.csv on resume, exactly: `{}` round-trips f64).
            let best = ctx
                .rows
                .iter()
                .filter(|r| r.phase == 2)
                .filter_map(|r| r.val_loss)
                .fold(f64::INFINITY, f64::min);
            if val < best {
                let path = ctx.rd.best_val();
                checkpoint::save(
                    &path,
                    model,
                    None,
                    &[
                        ("role", "best-val".into()),
                        ("phase2_step", done.to_string()),
                        ("val_loss", val.to_string()),
                    ],
                )?;
                ctx.observer.on_event(&TrainEvent::CheckpointSaved {
                    path: &path,
                    kind: CheckpointKind::BestVal,
                });
            }
        }
        let sps = rate.tick();
        ctx.observer.on_event(&TrainEvent::Step {
            row: &row,
            steps_per_sec: sps,
        });
        ctx.rows.push(row);
        if done == weak_step {
            let path = ctx.rd.weak();
            checkpoint::save(
                &path,
                model,
                None,
                &[("role", "weak".into()), ("phase2_step", done.to_string())],
            )?;
            ctx.observer.on_event(&TrainEvent::CheckpointSaved {
                path: &path,
                kind: CheckpointKind::Weak,
            });
        }
        if done % p2.checkpoint_every == 0 && done < p2.steps {
            let st = TrainState::from_adam(2, done, &stepper.adam, prep.fingerprint);
            last_saved = Some((done, ctx.save_periodic(model, &st)?));
        }
        if ctx.observer.should_stop() {
            let path = match last_saved {
                Some((s, ref p)) if s == done => p.clone(),
                _ => ctx.save_periodic(
                    model,
                    &TrainState::from_adam(2, done, &stepper.adam, prep.fingerprint),
                )?,
            };
            return Ok(PhaseEnd::Stopped(path));
        }
    }
    Ok(PhaseEnd::Done)
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    #[test]
    fn augmentation_shifts_a_window_rigidly_and_leaves_the_agent() {
        let a = Augment {
            shift: std::array::from_fn(|k| if k < 18 { 0.1 } else { 0.0 }),
            jitter: [0.0; OBS_DIM],
        };
        let (t, windows) = (3, 4);
        let mut obs = vec![0.5f32; windows * t * OBS_DIM];
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
        a.apply(&mut obs, t, &mut rng);
        let mut firsts = Vec::new();
        for w in obs.chunks(t * OBS_DIM) {
            let (dx, dy) = (w[0] - 0.5, w[1] - 0.5);
            assert!(dx.abs() <= 0.1 && dy.abs() <= 0.1);
            for frame in w.chunks(OBS_DIM) {
                for (k, v) in frame.iter().enumerate() {
                    let want = if k >= 18 {
                        0.5
                    } else if k % 2 == 0 {
                        0.5 + dx
                    } else {
                        0.5 + dy
                    };
                    assert_eq!(*v, want, "dimension {k}");
                }
            }
            firsts.push((dx, dy));
        }
        assert!(
            firsts.windows(2).any(|p| p[0] != p[1]),
            "one draw per window"
        );
    }
}
