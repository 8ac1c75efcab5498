//! Training driver: phase 1 (residual VQ-VAE), then phase 2 (GPT + heads, VQ-VAE frozen), writing a
//! run folder ([`RunDir`]) with periodic checkpoints, the weak and strong policies and the loss log.
//!
//! * Data parallelism: each batch is cut into fixed shards (`shard_size` rows/windows) that run on a
//!   local rayon pool of `threads` threads; each shard accumulates into its own gradient buffer and the
//!   buffers are summed in shard order, so the weights are bit-identical for any thread count.
//! * Randomness: batch order, code sampling and dropout come from streams derived from
//!   `(seed, purpose, step, shard)` ([`rng`](crate::rng)); nothing random is carried between steps, so
//!   a run resumed from a periodic checkpoint (weights + Adam moments) continues bit-identically.
//! * Validation: held-out episodes ([`Prepared::split`](crate::data::Prepared)), every `val_every`
//!   steps and at the end, with a fixed sampling stream so the numbers are comparable over time.
//! * The weak policy is saved after `weak_fraction` of the phase-2 steps (BID's "early checkpoint").
//!
//! ```no_run
//! use vqbet::train::{train, Silent, TrainOptions};
//! # fn demo(demos: vqbet::data::Demonstrations) -> vqbet::Result<()> {
//! let cfg = vqbet::Params::load("configs/vqbet-cpu.toml".as_ref())?.check()?;
//! let outcome = train(&cfg, &demos, "runs/vqbet".as_ref(), &TrainOptions { threads: 2, resume: true }, &mut Silent)?;
//! # Ok(()) }
//! ```

mod phase1;
pub(crate) mod phase2;
pub mod rundir;
pub mod runlog;

pub use rundir::RunDir;
pub use runlog::LogRow;

use crate::checkpoint::{self, TrainState};
use crate::config::{Params, ValidConfig};
use crate::data::{Demonstrations, Prepared};
use crate::error::{Error, Result};
use crate::model::VqBet;
use crate::vqvae::VqVae;
use rayon::prelude::*;
use std::path::{Path, PathBuf};

/// How to run (default: one thread per core, no resume).
#[derive(Clone, Debug, Default)]
pub struct TrainOptions {
    /// Worker threads (0 = one per core). Results do not depend on it.
    pub threads: usize,
    /// Continue the run found in the folder (if any) instead of refusing to touch it.
    pub resume: bool,
}

/// Which checkpoint was written.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum CheckpointKind {
    /// Resumable periodic checkpoint.
    Periodic,
    /// End of phase 1.
    Rvq,
    /// Weak policy.
    Weak,
    /// Final policy.
    Strong,
    /// The phase-2 checkpoint of lowest validation loss so far.
    BestVal,
}

/// Progress reported to a [`TrainObserver`].
#[derive(Debug)]
pub enum TrainEvent<'a> {
    /// A phase starts (or resumes at `start_step`).
    PhaseStarted {
        /// 1 or 2.
        phase: u8,
        /// Steps already done.
        start_step: usize,
        /// Steps of the phase.
        total_steps: usize,
    },
    /// One optimiser step finished (validation fields set when it was computed at this step).
    Step {
        /// The logged values.
        row: &'a LogRow,
        /// Recent throughput.
        steps_per_sec: f64,
    },
    /// Phase 1 finished: code usage over the training chunks.
    CodebookUsage {
        /// Distinct codes used, per residual layer.
        codes_used: &'a [usize],
        /// Distinct code tuples used.
        tuples_used: usize,
    },
    /// A checkpoint was written.
    CheckpointSaved {
        /// Its path.
        path: &'a Path,
        /// What it is.
        kind: CheckpointKind,
    },
    /// The run continues from a checkpoint.
    Resumed {
        /// The checkpoint.
        path: &'a Path,
        /// Its phase.
        phase: u8,
        /// Its step.
        step: usize,
    },
}

/// Receives progress and may ask training to stop (after saving a resumable checkpoint).
///
/// Training runs on its own thread pool, so observers must be `Send` (an indicatif bar is).
pub trait TrainObserver {
    /// Called for every event.
    fn on_event(&mut self, _event: &TrainEvent<'_>) {}
    /// Polled after every step; `true` stops the run cleanly.
    fn should_stop(&mut self) -> bool {
        false
    }
}

/// An observer that ignores everything.
pub struct Silent;
impl TrainObserver for Silent {}

/// How [`train`] ended.
#[derive(Clone, Debug, PartialEq)]
pub enum TrainOutcome {
    /// Both phases done.
    Finished {
        /// Final policy.
        strong: PathBuf,
        /// Early checkpoint.
        weak: PathBuf,
    },
    /// Stopped by the observer; resume from this checkpoint.
    Stopped {
        /// The resumable checkpoint.
        checkpoint: PathBuf,
    },
}

/// What a phase loop returns.
pub(crate) enum PhaseEnd {
    Done,
    Stopped(PathBuf),
}

/// Shared state of the phase loops.
pub(crate) struct Ctx<'a> {
    pub cfg: &'a ValidConfig,
    pub prep: &'a Prepared,
    pub rd: &'a RunDir,
    pub rows: Vec<LogRow>,
    pub observer: &'a mut (dyn TrainObserver + Send),
}

impl Ctx<'_> {
    pub(crate) fn save_periodic(
        &mut self,
        model: &VqBet<f32>,
        state: &TrainState,
    ) -> Result<PathBuf> {
        let path = self.rd.periodic(state.phase, state.step);
        // The log first: a resume keeps the rows up to its checkpoint's step, so a log written after
        // the checkpoint and lost to a kill would leave a gap no rerun fills.
        self.rd.write_log(&self.rows)?;
        checkpoint::save(&path, model, Some(state), &[])?;
        self.rd.prune(self.cfg.phase2.keep_checkpoints)?;
        self.observer.on_event(&TrainEvent::CheckpointSaved {
            path: &path,
            kind: CheckpointKind::Periodic,
        });
        Ok(path)
    }
}

fn first_difference(a: &Params, b: &Params) -> String {
    let (ta, tb) = (a.to_toml(), b.to_toml());
    for (la, lb) in ta.lines().zip(tb.lines()) {
        if la != lb {
            return format!("run has `{la}`, requested `{lb}`");
        }
    }
    "the configurations differ".into()
}

/// Trains (or resumes) a run in `run_dir`; see the module docs.
pub fn train(
    cfg: &ValidConfig,
    demos: &Demonstrations,
    run_dir: &Path,
    opts: &TrainOptions,
    observer: &mut (dyn TrainObserver + Send),
) -> Result<TrainOutcome> {
    let prep = Prepared::new(demos, cfg)?;
    if prep.train.is_empty() {
        return Err(Error::Data(
            "no training windows (every episode is held out?)".into(),
        ));
    }
    let rd = RunDir::new(run_dir);
    let resume_err = |m: String| Error::Resume {
        path: run_dir.to_path_buf(),
        message: m,
    };
    let mut rows = Vec::new();
    let mut start: Option<checkpoint::Checkpoint> = None;
    if rd.config().exists() {
        if !opts.resume {
            return Err(resume_err(
                "the folder already holds a run (config.toml); resume it or choose another folder"
                    .into(),
            ));
        }
        let existing = Params::load(&rd.config())?;
        if &existing != cfg.params() {
            return Err(resume_err(format!(
                "config differs from the run's config.toml: {}",
                first_difference(&existing, cfg.params())
            )));
        }
        if rd.strong().exists() {
            return Ok(TrainOutcome::Finished {
                strong: rd.strong(),
                weak: rd.weak(),
            });
        }
        let latest = rd.list_periodic().pop();
        let candidate = match latest {
            Some((2, _, p)) => Some(p),
            _ if rd.rvq().exists() => Some(rd.rvq()),
            Some((_, _, p)) => Some(p),
            None => None,
        };
        if let Some(p) = candidate {
            let ck = checkpoint::load(&p)?;
            if ck.model.cfg.params() != cfg.params() {
                return Err(resume_err(format!(
                    "{} was written with another config",
                    p.display()
                )));
            }
            if ck
                .train
                .as_ref()
                .is_some_and(|t| t.data_fingerprint != prep.fingerprint)
            {
                return Err(resume_err(
                    "the demonstrations differ from the ones the run was trained on".into(),
                ));
            }
            let (phase, step) = ck.train.as_ref().map_or((2, 0), |t| (t.phase, t.step));
            if rd.csv().exists() {
                rows = runlog::read_csv(&rd.csv())?;
                rows.retain(|r| (r.phase, r.step) <= (phase, step));
            }
            observer.on_event(&TrainEvent::Resumed {
                path: &p,
                phase,
                step,
            });
            start = Some(ck);
        }
    } else {
        crate::files::write_atomic(&rd.config(), cfg.to_toml().as_bytes())
            .map_err(|e| Error::io("writing", &rd.config(), e))?;
    }
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(opts.threads)
        .build()
        .map_err(|e| {
            Error::arg(
                "threads",
                format!("cannot start {} threads: {e}", opts.threads),
            )
        })?;
    let mut ctx = Ctx {
        cfg,
        prep: &prep,
        rd: &rd,
        rows,
        observer,
    };
    pool.install(|| -> Result<TrainOutcome> {
        // (model, phase-1 state, phase-2 state, whether phase 1 still has to run)
        let (mut model, p1_state, p2_state, in_phase1) = match start {
            None => (
                VqBet::<f32>::random(cfg, prep.stats.clone(), cfg.seed),
                None,
                None,
                true,
            ),
            Some(ck) => match ck.train {
                Some(t) if t.phase == 1 => (ck.model, Some(t), None, true),
                Some(t) => (ck.model, None, Some(t), false),
                None => (ck.model, None, None, false), // rvq.safetensors: phase 2 from step 0
            },
        };
        if in_phase1 {
            if let PhaseEnd::Stopped(p) = phase1::run(&mut ctx, &mut model, p1_state)? {
                return Ok(TrainOutcome::Stopped { checkpoint: p });
            }
            ctx.rd.write_log(&ctx.rows)?;
            checkpoint::save(&rd.rvq(), &model, None, &[("role", "rvq".into())])?;
            ctx.observer.on_event(&TrainEvent::CheckpointSaved {
                path: &rd.rvq(),
                kind: CheckpointKind::Rvq,
            });
        }
        match phase2::run(&mut ctx, &mut model, p2_state)? {
            PhaseEnd::Stopped(p) => Ok(TrainOutcome::Stopped { checkpoint: p }),
            PhaseEnd::Done => {
                ctx.rd.write_log(&ctx.rows)?;
                checkpoint::save(
                    &rd.strong(),
                    &model,
                    None,
                    &[
                        ("role", "strong".into()),
                        ("phase2_step", cfg.phase2.steps.to_string()),
                    ],
                )?;
                ctx.observer.on_event(&TrainEvent::CheckpointSaved {
                    path: &rd.strong(),
                    kind: CheckpointKind::Strong,
                });
                Ok(TrainOutcome::Finished {
                    strong: rd.strong(),
                    weak: rd.weak(),
                })
            }
        }
    })
}

/// Evenly spaced subset of `0..n` with at most `cap` elements.
pub(crate) fn spaced(n: usize, cap: usize) -> Vec<usize> {
    if n <= cap {
        (0..n).collect()
    } else {
        (0..cap).map(|j| j * n / cap).collect()
    }
}

/// Throughput estimate (exponential moving average of step times).
pub(crate) struct Rate {
    last: std::time::Instant,
    ema: f64,
}

impl Rate {
    pub(crate) fn new() -> Rate {
        Rate {
            last: std::time::Instant::now(),
            ema: 0.0,
        }
    }
    pub(crate) fn tick(&mut self) -> f64 {
        let now = std::time::Instant::now();
        let dt = now.duration_since(self.last).as_secs_f64().max(1e-9);
        self.last = now;
        self.ema = if self.ema == 0.0 {
            dt
        } else {
            0.9 * self.ema + 0.1 * dt
        };
        1.0 / self.ema
    }
}

/// Sums the shard gradients in shard order into `out` (parallel over parameter chunks).
pub(crate) fn reduce_grads<'a>(
    out: &mut [f32],
    n_parts: usize,
    part: impl Fn(usize) -> &'a [f32] + Sync,
) {
    out.par_chunks_mut(1 << 14).enumerate().for_each(|(ci, o)| {
        let (lo, len) = (ci << 14, o.len());
        o.copy_from_slice(&part(0)[lo..lo + len]);
        for s in 1..n_parts {
            for (a, &b) in o.iter_mut().zip(&part(s)[lo..lo + len]) {
                *a += b;
            }
        }
    });
}

/// Codes of the chunk of every step `[steps, G]` under the (frozen) quantiser.
pub(crate) fn all_codes(vq: &VqVae<f32>, prep: &Prepared) -> Vec<u16> {
    let cd = prep.chunk_dim;
    let n = prep.chunks.len() / cd;
    let g_n = vq.rvq.layers;
    let block = 1024;
    let mut out = vec![0u16; n * g_n];
    out.par_chunks_mut(block * g_n)
        .enumerate()
        .for_each(|(b, o)| {
            let lo = b * block;
            let rows = o.len() / g_n;
            let mut c = vq.cache(rows);
            vq.encode_codes(&prep.chunks[lo * cd..(lo + rows) * cd], rows, &mut c);
            o.copy_from_slice(&c.codes[..rows * g_n]);
        });
    out
}
