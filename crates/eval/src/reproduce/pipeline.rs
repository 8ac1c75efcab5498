//! The reproduction as one library function: demonstrations → training → tuning sweep → selection →
//! test sweep → report ([`reproduce`]); `cargo xtask reproduce-table1` only parses arguments, draws
//! progress and calls it.
//!
//! - **Caching.** Every artifact lives at a path keyed by the configuration it depends on
//!   ([`ReproduceConfig::paths`]); a stage whose artifact exists is skipped, so an unchanged rerun redoes
//!   nothing. The two sweep stores (`tuning.jsonl`, `test.jsonl`) are keyed per unit: a rerun after an
//!   interruption runs only the missing units, and the final stores equal an uninterrupted run's.
//! - **Two stages** ([`crate::protocol::stages`]): the tuning grid on tuning start states, then
//!   [`crate::protocol::selection::select_all`] per loop mode, then every test row on the held-out test start
//!   states; each unit starts at [`crate::protocol::stages::Protocol::env_seed_start`] of its stage and seed.
//! - **Shards** (`--shard i/n`): a shard runs slice i/n of everything that can run before the selection
//!   is known, namely the tuning units and the test rows that do not depend on tuning, into
//!   `<stage>-shard<i>of<n>.jsonl`. After `cargo xtask merge` of each stage's shards into its store, an
//!   unsharded run selects and evaluates what is left (the tuned rows, unless they coincide with a
//!   fixed row) and writes the report. Units are keyed and seeded by (config, seed, episodes), never by
//!   shard, so the merged result is byte-identical to a one-process run.

use std::path::Path;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::time::Instant;

use pusht_sim::EnvParams;
use vqbet::train::{TrainEvent, TrainObserver, TrainOptions, TrainOutcome};

use crate::error::{EvalError, Result};
use crate::protocol::claims::ProtocolReport;
use crate::protocol::selection::{TuningSet, select_all};
use crate::protocol::stages::{Protocol, Stage};
use crate::report::document::ReportFiles;
use crate::reproduce::config::{Paths, ReproduceConfig};
use crate::reproduce::demos;
use crate::rollouts::lockstep::Lockstep;
use crate::rollouts::policy::VqBetPolicy;
use crate::rollouts::records::UnitRecord;
use crate::rollouts::spec::{Shard, WorkUnit};
use crate::rollouts::store::Store;
use crate::rollouts::sweep::{Progress, run_units_with};

/// Receives the pipeline's messages and progress, and may ask it to stop at the next safe point (the
/// training observer's [`TrainObserver::should_stop`], polled during training and after every sweep unit).
pub trait Observer: TrainObserver + Send + Sync {
    /// A line for the user (stage starts, cached artifacts, timings).
    fn message(&self, _line: &str) {}
    /// Progress of `what` (`demos`, `tuning`, `test`): `done` of `total`. May be called from worker
    /// threads.
    fn progress(&self, _what: &str, _done: usize, _total: usize) {}
}

/// Training's silent observer is the pipeline's too: it ignores everything and never stops.
impl Observer for vqbet::train::Silent {}

/// Stages to redo even when their artifact exists (each also redoes the stages after it).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Force {
    /// Regenerate the demonstrations.
    pub demos: bool,
    /// Retrain.
    pub train: bool,
    /// Rerun the tuning sweep.
    pub tuning: bool,
    /// Rerun the test sweep.
    pub test: bool,
}

/// How [`reproduce`] runs.
#[derive(Clone, Debug, PartialEq)]
pub struct Options {
    /// Stages to redo.
    pub force: Force,
    /// The slice of the sweeps to run (`Shard::ALL`: everything, then the report).
    pub shard: Shard,
    /// Stop after the demonstrations and checkpoints.
    pub prepare_only: bool,
    /// Fail instead of making demonstrations or checkpoints (array tasks never race to make them).
    pub cached_only: bool,
    /// Training threads (0: all cores); the sweeps use the current rayon pool. Results do not depend on it.
    pub threads: usize,
    /// Lockstep batch size of the sweeps (results do not depend on it).
    pub lockstep: Lockstep,
    /// Version line of the report (crate version, git revision).
    pub version: String,
}

impl Default for Options {
    fn default() -> Self {
        Self {
            force: Force::default(),
            shard: Shard::ALL,
            prepare_only: false,
            cached_only: false,
            threads: 0,
            lockstep: Lockstep::default(),
            version: format!("tv-bid {}", env!("CARGO_PKG_VERSION")),
        }
    }
}

/// What one stage did.
#[derive(Clone, Debug, PartialEq)]
pub struct StageRun {
    /// `demos`, `train`, `tuning`, `test` or `report`.
    pub stage: &'static str,
    /// Whether its artifact was reused as is.
    pub cached: bool,
    /// Sweep units evaluated (0 for the other stages).
    pub units_run: usize,
    /// Wall time, seconds.
    pub seconds: f64,
}

/// How [`reproduce`] ended.
#[derive(Clone, Debug)]
pub enum Outcome {
    /// `prepare_only`: demonstrations and checkpoints are in place.
    Prepared,
    /// A shard's slice is done; merge the shard stores, then run unsharded.
    ShardDone,
    /// Stopped by the observer; rerunning continues where it stopped.
    Interrupted {
        /// The stage that was running.
        stage: &'static str,
        /// Units (or training: 0) done of `total`.
        done: usize,
        /// Units of the stage.
        total: usize,
    },
    /// The report was written.
    Reported {
        /// Its content.
        report: Box<ProtocolReport>,
        /// Its files.
        files: ReportFiles,
    },
}

/// What [`reproduce`] did.
#[derive(Clone, Debug)]
pub struct Run {
    /// The artifacts' paths.
    pub paths: Paths,
    /// The stages, in order.
    pub stages: Vec<StageRun>,
    /// How it ended.
    pub outcome: Outcome,
}

/// Forwards training events and stop requests to the pipeline's observer.
struct TrainAdapter<'a>(&'a mut dyn Observer);
impl TrainObserver for TrainAdapter<'_> {
    fn on_event(&mut self, event: &TrainEvent<'_>) {
        self.0.on_event(event);
    }
    fn should_stop(&mut self) -> bool {
        self.0.should_stop()
    }
}

fn remove_file(path: &Path) -> Result<()> {
    if path.exists() {
        std::fs::remove_file(path).map_err(|e| EvalError::io(path, e))?;
    }
    Ok(())
}

/// The records of `units` from `store`, in `units`' order (records of units no longer configured are
/// left out); `None` when one is missing.
fn records_of(store: &Store<UnitRecord>, units: &[WorkUnit]) -> Option<Vec<UnitRecord>> {
    units.iter().map(|u| store.get(&u.key()).cloned()).collect()
}

/// Runs the pending `units` of `stage` into the store at `path`.
#[allow(clippy::too_many_arguments)]
fn sweep_stage(
    step: &str,
    stage: Stage,
    units: &[WorkUnit],
    path: &Path,
    cfg: &ReproduceConfig,
    protocol: &Protocol,
    policies: &(VqBetPolicy, VqBetPolicy),
    opts: &Options,
    obs: &mut dyn Observer,
) -> Result<(Store<UnitRecord>, Progress)> {
    let mut store: Store<UnitRecord> = Store::open(path)?;
    if store.recovered_bytes() > 0 {
        obs.message(&format!(
            "      dropped a torn last record ({} bytes) left by an interrupted run",
            store.recovered_bytes()
        ));
    }
    obs.message(&format!(
        "{step} {} sweep: {} units ({} done) → {}",
        stage.as_str(),
        units.len(),
        units.iter().filter(|u| store.contains(&u.key())).count(),
        path.display()
    ));
    let rollouts = units
        .iter()
        .map(|u| cfg.rollout_for(protocol, stage, u))
        .collect::<Result<Vec<_>>>()?;
    let stop = AtomicBool::new(obs.should_stop());
    let what = stage.as_str();
    let p = run_units_with(
        units,
        &rollouts,
        &cfg.eval.selector,
        &policies.0,
        &policies.1,
        &EnvParams::default(),
        &mut store,
        &stop,
        opts.lockstep,
        &mut |p| {
            obs.progress(what, p.done, p.total);
            if obs.should_stop() {
                stop.store(true, Ordering::Relaxed);
            }
        },
    )?;
    Ok((store, p))
}

/// Records a sweep stage's run; the interruption outcome if it did not finish.
fn finish_sweep(
    stages: &mut Vec<StageRun>,
    stage: &'static str,
    started: Instant,
    p: &Progress,
) -> Option<Outcome> {
    stages.push(StageRun {
        stage,
        cached: p.skipped == p.total,
        units_run: p.done - p.skipped,
        seconds: started.elapsed().as_secs_f64(),
    });
    (p.done < p.total).then_some(Outcome::Interrupted {
        stage,
        done: p.done,
        total: p.total,
    })
}

/// Runs the reproduction `cfg` under `root` (data/, runs/, results/); see the module docs.
pub fn reproduce(
    cfg: &ReproduceConfig,
    root: &Path,
    opts: &Options,
    obs: &mut dyn Observer,
) -> Result<Run> {
    cfg.check()?;
    let protocol = cfg.protocol()?;
    let paths = cfg.paths(root);
    let mut stages = Vec::new();
    let done = |paths: &Paths, stages: Vec<StageRun>, outcome| {
        Ok(Run {
            paths: paths.clone(),
            stages,
            outcome,
        })
    };

    // Stage 1: demonstrations.
    let t = Instant::now();
    let redo_demos = opts.force.demos || !paths.dataset.exists();
    if redo_demos {
        if opts.cached_only {
            return Err(EvalError::Config(format!(
                "--cached-only: no demonstrations at {}",
                paths.dataset.display()
            )));
        }
        obs.message(&format!(
            "[1/6] demonstrations → {}",
            paths.dataset.display()
        ));
        let seeds = demos::seed_range(cfg.demos.seed_start, cfg.demos.episodes as u64)?;
        let n = AtomicUsize::new(0);
        let total = cfg.demos.episodes;
        let o: &dyn Observer = obs;
        let run = demos::make_demos(&cfg.demos.expert, seeds, 0, false, &|_| {
            o.progress("demos", n.fetch_add(1, Ordering::Relaxed) + 1, total);
        })?;
        if run.dataset.num_episodes() < 2 {
            return Err(EvalError::Config(format!(
                "the expert solved only {} of {total} episodes (training holds one out)",
                run.dataset.num_episodes()
            )));
        }
        demos::write_dataset(&run.dataset, &paths.dataset)?;
        obs.message(&format!(
            "      {} / {total} demonstrations solved ({} steps) in {:.1} s",
            run.dataset.num_episodes(),
            run.dataset.len(),
            t.elapsed().as_secs_f64()
        ));
    } else {
        obs.message(&format!(
            "[1/6] demonstrations: cached {}",
            paths.dataset.display()
        ));
    }
    stages.push(StageRun {
        stage: "demos",
        cached: !redo_demos,
        units_run: 0,
        seconds: t.elapsed().as_secs_f64(),
    });
    if obs.should_stop() {
        return done(
            &paths,
            stages,
            Outcome::Interrupted {
                stage: "demos",
                done: 0,
                total: 0,
            },
        );
    }

    // Stage 2: training. New demonstrations or a forced retrain start the run over.
    let t = Instant::now();
    let redo_train = redo_demos || opts.force.train;
    if redo_train && paths.run_dir.exists() {
        std::fs::remove_dir_all(&paths.run_dir).map_err(|e| EvalError::io(&paths.run_dir, e))?;
    }
    let trained = paths.strong().exists() && paths.weak().exists();
    if trained {
        obs.message(&format!(
            "[2/6] training: cached {}",
            paths.run_dir.display()
        ));
    } else if opts.cached_only {
        return Err(EvalError::Config(format!(
            "--cached-only: no checkpoints in {}",
            paths.run_dir.display()
        )));
    } else {
        obs.message(&format!("[2/6] training → {}", paths.run_dir.display()));
        let vcfg = cfg
            .train
            .clone()
            .check()
            .map_err(|e| EvalError::Config(format!("train: {e}")))?;
        let ds = pusht_sim::dataset::PushTDataset::read(&paths.dataset)?;
        let demos = crate::reproduce::bridge::demonstrations(&ds)?;
        let topts = TrainOptions {
            threads: opts.threads,
            resume: paths.run_dir.join("config.toml").exists(),
        };
        let outcome = vqbet::train::train(
            &vcfg,
            &demos,
            &paths.run_dir,
            &topts,
            &mut TrainAdapter(obs),
        )?;
        if let TrainOutcome::Stopped { .. } = outcome {
            stages.push(StageRun {
                stage: "train",
                cached: false,
                units_run: 0,
                seconds: t.elapsed().as_secs_f64(),
            });
            return done(
                &paths,
                stages,
                Outcome::Interrupted {
                    stage: "train",
                    done: 0,
                    total: 0,
                },
            );
        }
        obs.message(&format!(
            "      trained in {:.1} min",
            t.elapsed().as_secs_f64() / 60.0
        ));
    }
    stages.push(StageRun {
        stage: "train",
        cached: trained,
        units_run: 0,
        seconds: t.elapsed().as_secs_f64(),
    });
    if opts.prepare_only {
        obs.message("prepared: demonstrations and checkpoints are in place");
        return done(&paths, stages, Outcome::Prepared);
    }

    let policies = (
        VqBetPolicy::load(&paths.strong())?,
        VqBetPolicy::load(&paths.weak())?,
    );
    let store_path = |stage| {
        if opts.shard == Shard::ALL {
            paths.store(stage)
        } else {
            paths.shard_store(stage, opts.shard)
        }
    };
    // A forced stage (or new checkpoints) drops its store and every later one.
    let redo_tuning = redo_train || opts.force.tuning;
    if redo_tuning {
        remove_file(&store_path(Stage::Tuning))?;
    }
    if redo_tuning || opts.force.test {
        remove_file(&store_path(Stage::Test))?;
    }

    // Stage 3: the tuning sweep.
    let t = Instant::now();
    let all_tuning = cfg.tuning_units();
    let units = opts.shard.select(&all_tuning);
    let (tuning_store, p) = sweep_stage(
        "[3/6]",
        Stage::Tuning,
        &units,
        &store_path(Stage::Tuning),
        cfg,
        &protocol,
        &policies,
        opts,
        obs,
    )?;
    if let Some(stopped) = finish_sweep(&mut stages, "tuning", t, &p) {
        return done(&paths, stages, stopped);
    }

    // Stage 4: selection (not in a shard: it needs every tuning unit).
    let selections = if opts.shard == Shard::ALL {
        let tuning = records_of(&tuning_store, &all_tuning)
            .ok_or_else(|| EvalError::Config("the tuning store lacks units it just ran".into()))?;
        let set = TuningSet::from_records(&tuning, &protocol, cfg.report.bootstrap)?;
        let s = select_all(&set)?;
        for sel in &s {
            obs.message(&format!(
                "[4/6] selected at AH = {}: {} ({:.1} % averaged over the noise levels on tuning episodes)",
                sel.ah,
                sel.spec.label(),
                sel.mean_success
            ));
        }
        Some((s, tuning))
    } else {
        None
    };

    // Stage 5: the test sweep.
    let t = Instant::now();
    let all_test = cfg.test_units(selections.as_ref().map(|s| s.0.as_slice()));
    let units = opts.shard.select(&all_test);
    let (test_store, p) = sweep_stage(
        "[5/6]",
        Stage::Test,
        &units,
        &store_path(Stage::Test),
        cfg,
        &protocol,
        &policies,
        opts,
        obs,
    )?;
    if let Some(stopped) = finish_sweep(&mut stages, "test", t, &p) {
        return done(&paths, stages, stopped);
    }
    let Some((_, tuning)) = selections else {
        obs.message(&format!(
            "shard {}/{} done: merge each stage's shard stores into {} and {} with `cargo xtask merge`, then rerun without --shard",
            opts.shard.index,
            opts.shard.count,
            paths.store(Stage::Tuning).display(),
            paths.store(Stage::Test).display()
        ));
        return done(&paths, stages, Outcome::ShardDone);
    };

    // Stage 6: the report.
    let t = Instant::now();
    obs.message(&format!("[6/6] report → {}", paths.results.display()));
    let test = records_of(&test_store, &all_test)
        .ok_or_else(|| EvalError::Config("the test store lacks units it just ran".into()))?;
    let (report, files) = super::report_stage::write(
        cfg,
        &paths,
        &protocol,
        &tuning,
        &test,
        &policies,
        &stages,
        &opts.version,
    )?;
    stages.push(StageRun {
        stage: "report",
        cached: false,
        units_run: 0,
        seconds: t.elapsed().as_secs_f64(),
    });
    done(
        &paths,
        stages,
        Outcome::Reported {
            report: Box::new(report),
            files,
        },
    )
}
