//! Phase-1 loop: residual VQ-VAE on the training chunks (Adam with L2 weight decay, EMA codebooks).

use super::runlog::LogRow;
use super::{Ctx, PhaseEnd, Rate, TrainEvent, reduce_grads, spaced};
use crate::checkpoint::TrainState;
use crate::data::EpochSampler;
use crate::error::{Error, Result};
use crate::model::VqBet;
use crate::optim::{Adam, WeightDecay};
use crate::rng::Purpose;
use crate::rvq::EmaStats;
use crate::vqvae::{Phase1Cache, Phase1Sums, VqVae};
use rayon::prelude::*;

/// Per-shard buffers.
struct Worker {
    cache: Phase1Cache<f32>,
    grads: Vec<f32>,
    stats: EmaStats<f32>,
    chunks: Vec<f32>,
    sums: Phase1Sums,
}

fn validate(vq: &VqVae<f32>, ctx: &Ctx<'_>, workers: &mut [Worker]) -> Option<Phase1Sums> {
    let val = &ctx.prep.val.steps;
    if val.is_empty() {
        return None;
    }
    let cd = ctx.prep.chunk_dim;
    let idx = spaced(
        val.len(),
        ctx.cfg.phase2.val_windows * ctx.cfg.data.obs_window,
    );
    let shard = ctx.cfg.phase1.shard_size;
    let shards: Vec<&[usize]> = idx.chunks(shard).collect();
    let mut total = Phase1Sums::default();
    for round in shards.chunks(workers.len()) {
        workers
            .par_iter_mut()
            .zip(round.par_iter())
            .for_each(|(w, ids)| {
                w.chunks.clear();
                for &i in ids.iter() {
                    let s = val[i] as usize;
                    w.chunks
                        .extend_from_slice(&ctx.prep.chunks[s * cd..(s + 1) * cd]);
                }
                w.sums = vq.eval_loss(&w.chunks, ids.len(), &mut w.cache);
            });
        for w in workers.iter().take(round.len()) {
            total.add(&w.sums);
        }
    }
    Some(total)
}

/// Runs phase 1 from `state` (or from scratch) to `phase1.steps`.
pub(super) fn run(
    ctx: &mut Ctx<'_>,
    model: &mut VqBet<f32>,
    state: Option<TrainState>,
) -> Result<PhaseEnd> {
    let (cfg, prep) = (ctx.cfg, ctx.prep);
    let p1 = &cfg.phase1;
    let cd = prep.chunk_dim;
    let n_params = model.vqvae.params.len();
    let mut adam = Adam::new(
        vec![true; n_params],
        p1.betas,
        p1.eps,
        p1.weight_decay,
        WeightDecay::L2,
    );
    let start = match state {
        Some(t) => {
            adam.m = t.m;
            adam.v = t.v;
            adam.t = t.t;
            t.step
        }
        None => 0,
    };
    ctx.observer.on_event(&TrainEvent::PhaseStarted {
        phase: 1,
        start_step: start,
        total_steps: p1.steps,
    });
    let train_steps = &prep.train.steps;
    let batch = p1.batch_size;
    let n_shards = batch.div_ceil(p1.shard_size);
    let mut workers: Vec<Worker> = (0..n_shards)
        .map(|_| Worker {
            cache: model.vqvae.cache(p1.shard_size),
            grads: vec![0.0; n_params],
            stats: EmaStats::new(&model.vqvae.rvq),
            chunks: Vec::with_capacity(p1.shard_size * cd),
            sums: Phase1Sums::default(),
        })
        .collect();
    let mut grads = vec![0.0f32; n_params];
    let mut stats = EmaStats::new(&model.vqvae.rvq);
    let mut sampler = EpochSampler::new(train_steps.len(), cfg.seed, Purpose::Phase1Batches);
    let mut idx = Vec::with_capacity(batch);
    let mut rate = Rate::new();
    let mut last_saved = None;
    for step in start..p1.steps {
        sampler.batch(step, batch, &mut idx);
        let vq = &model.vqvae;
        let idx_ref = &idx;
        workers.par_iter_mut().enumerate().for_each(|(s, w)| {
            let lo = s * p1.shard_size;
            let hi = (lo + p1.shard_size).min(batch);
            w.chunks.clear();
            for &i in &idx_ref[lo..hi] {
                let t = train_steps[i as usize] as usize;
                w.chunks
                    .extend_from_slice(&prep.chunks[t * cd..(t + 1) * cd]);
            }
            w.grads.fill(0.0);
            w.stats.clear();
            w.sums = vq.loss_grad(
                cfg,
                &w.chunks,
                hi - lo,
                batch,
                &mut w.grads,
                &mut w.cache,
                &mut w.stats,
                None,
            );
        });
        reduce_grads(&mut grads, workers.len(), |s| &workers[s].grads);
        stats.clear();
        let mut sums = Phase1Sums::default();
        for w in &workers {
            stats.add(&w.stats);
            sums.add(&w.sums);
        }
        let loss = sums.total(cfg, &model.vqvae.arch);
        if !loss.is_finite() {
            return Err(Error::Diverged {
                phase: 1,
                step: step + 1,
                message: format!("loss = {loss}"),
            });
        }
        adam.step(&mut model.vqvae.params, &grads, p1.lr);
        model.vqvae.rvq.ema_update(&stats);

        let done = step + 1;
        let mut row = LogRow {
            phase: 1,
            step: done,
            lr: p1.lr,
            loss,
            recon_px: Some(sums.recon_px(&model.vqvae.arch)),
            commitment: Some(sums.commitment(&model.vqvae.arch)),
            ..Default::default()
        };
        let checkpoint_due = done % p1.checkpoint_every == 0 || done == p1.steps;
        if let Some(v) = checkpoint_due
            .then(|| validate(&model.vqvae, ctx, &mut workers))
            .flatten()
        {
            row.val_loss = Some(v.total(cfg, &model.vqvae.arch));
            row.val_l1_px = Some(v.recon_px(&model.vqvae.arch));
        }
        let sps = rate.tick();
        ctx.observer.on_event(&TrainEvent::Step {
            row: &row,
            steps_per_sec: sps,
        });
        ctx.rows.push(row);
        if checkpoint_due && done < p1.steps {
            let st = TrainState::from_adam(1, done, &adam, prep.fingerprint);
            last_saved = Some((done, ctx.save_periodic(model, &st)?));
        }
        if ctx.observer.should_stop() {
            let path = match last_saved {
                Some((s, ref p)) if s == done => p.clone(),
                _ => ctx.save_periodic(
                    model,
                    &TrainState::from_adam(1, done, &adam, prep.fingerprint),
                )?,
            };
            return Ok(PhaseEnd::Stopped(path));
        }
    }
    report_usage(ctx, &model.vqvae);
    Ok(PhaseEnd::Done)
}

/// Reports how many codes (and code tuples) the trained quantiser uses on the training chunks.
fn report_usage(ctx: &mut Ctx<'_>, vq: &VqVae<f32>) {
    let codes = super::all_codes(vq, ctx.prep);
    let (g_n, c_n) = (vq.rvq.layers, vq.rvq.codes);
    let mut used = vec![vec![false; c_n]; g_n];
    let mut tuples = std::collections::HashSet::new();
    for &s in &ctx.prep.train.steps {
        let c = &codes[s as usize * g_n..(s as usize + 1) * g_n];
        for g in 0..g_n {
            used[g][c[g] as usize] = true;
        }
        tuples.insert(c.to_vec());
    }
    let per_layer: Vec<usize> = used
        .iter()
        .map(|u| u.iter().filter(|&&b| b).count())
        .collect();
    ctx.observer.on_event(&TrainEvent::CodebookUsage {
        codes_used: &per_layer,
        tuples_used: tuples.len(),
    });
}
