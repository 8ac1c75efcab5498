//! The reproduction as one library function: demonstrations → training → tuning sweep → selection →
//! test sweep → report ([`reproduce`]); `cargo xtask reproduce-table1` only parses arguments, draws
//! progress and calls it. [`evaluate`] runs the stages after training for policies the caller brings.
//!
//! - **Caching.** Every artifact lives at a path keyed by the configuration it depends on
//!   ([`ValidReproduceConfig::paths`]); a stage whose artifact exists is skipped, so an unchanged rerun
//!   redoes nothing. The two sweep stores (`tuning.jsonl`, `test.jsonl`) are keyed per unit: a rerun
//!   after an interruption runs only the missing units, and the final stores equal an uninterrupted
//!   run's.
//! - **Two stages** ([`crate::protocol::stages`]): the tuning grid on tuning start states, then
//!   [`crate::protocol::selection::select_all`] per loop mode, then every test row on the held-out test
//!   start states; each unit starts at [`crate::protocol::stages::Protocol::env_seed_start`] of its
//!   stage and seed. Both sweeps go through one routine.
//! - **Shards** (`--shard i/n`): a shard runs slice i/n of everything that can run before the selection
//!   is known, namely the tuning units and the test rows that do not depend on tuning, into
//!   `<stage>-shard<i>of<n>.jsonl`. After `cargo xtask merge` of each stage's shards into its store, an
//!   unsharded run selects and evaluates what is left (the tuned rows, unless they coincide with a
//!   fixed row) and writes the report. Units are keyed and seeded by (config, seed, episodes), never by
//!   shard, so the merged result is byte-identical to a one-process run.

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::time::Instant;

use pusht_sim::EnvParams;
use vqbet::train::{TrainEvent, TrainObserver, TrainOptions, TrainOutcome};

use crate::error::{EvalError, Result};
use crate::protocol::selection::{Selection, TuningSet, select_all};
use crate::protocol::stages::Stage;
use crate::reproduce::config::ValidReproduceConfig;
use crate::reproduce::config::paths::Paths;
use crate::reproduce::demos;
use crate::reproduce::outcome::{Outcome, Run, StageRun};
use crate::rollouts::lockstep::Lockstep;
use crate::rollouts::policy::{ChunkPolicy, PolicyPair, VqBetPolicy};
use crate::rollouts::records::UnitRecord;
use crate::rollouts::spec::{Shard, WorkUnit};
use crate::rollouts::store::Store;
use crate::rollouts::sweep::{Progress, SweepOptions, run_units};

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
    /// What the report says was decoded when [`evaluate`] runs the caller's policies (e.g. "LeRobot
    /// VQ-BeT checkpoint `DIR`"); `None`: the trained VQ-BeT, or "the caller's policies".
    pub policy: Option<String>,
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
            policy: None,
        }
    }
}

/// Runs the reproduction `cfg` under `root` (data/, runs/, results/); see the module docs.
pub fn reproduce(
    cfg: &ValidReproduceConfig,
    root: &Path,
    opts: &Options,
    obs: &mut dyn Observer,
) -> Result<Run> {
    let mut p = Pipeline::new(cfg, root, opts, obs);
    let outcome = p.all()?;
    Ok(p.finish(outcome))
}

/// The stages after training (tuning sweep, selection, test sweep, report) for the caller's policies,
/// e.g. a scripted one: [`reproduce`] without demonstrations and training. The report's protocol
/// paragraph gives the demonstrations only if the configuration's dataset exists.
pub fn evaluate<P: ChunkPolicy + Sync>(
    cfg: &ValidReproduceConfig,
    root: &Path,
    policies: PolicyPair<'_, P>,
    opts: &Options,
    obs: &mut dyn Observer,
) -> Result<Run> {
    let mut p = Pipeline::new(cfg, root, opts, obs);
    let outcome = p.evaluate(policies, false)?;
    Ok(p.finish(outcome))
}

/// The run in progress: its configuration, paths, options, observer and the stages done so far.
struct Pipeline<'a> {
    cfg: &'a ValidReproduceConfig,
    paths: Paths,
    opts: &'a Options,
    obs: &'a mut dyn Observer,
    stages: Vec<StageRun>,
}

impl<'a> Pipeline<'a> {
    fn new(
        cfg: &'a ValidReproduceConfig,
        root: &Path,
        opts: &'a Options,
        obs: &'a mut dyn Observer,
    ) -> Self {
        Self {
            paths: cfg.paths(root),
            cfg,
            opts,
            obs,
            stages: Vec::new(),
        }
    }

    fn finish(self, outcome: Outcome) -> Run {
        Run {
            paths: self.paths,
            stages: self.stages,
            outcome,
        }
    }

    fn record(&mut self, stage: &'static str, cached: bool, units_run: usize, t: Instant) {
        self.stages.push(StageRun {
            stage,
            cached,
            units_run,
            seconds: t.elapsed().as_secs_f64(),
        });
    }

    /// Every stage, from the demonstrations to the report.
    fn all(&mut self) -> Result<Outcome> {
        let fresh = self.demos()?;
        if self.obs.should_stop() {
            return Ok(interrupted("demos"));
        }
        let fresh = match self.train(fresh)? {
            Ok(fresh) => fresh,
            Err(stopped) => return Ok(stopped),
        };
        if self.opts.prepare_only {
            self.obs
                .message("prepared: demonstrations and checkpoints are in place");
            return Ok(Outcome::Prepared);
        }
        let strong = VqBetPolicy::load(&self.paths.strong())?;
        let weak = VqBetPolicy::load(&self.paths.weak())?;
        self.evaluate(
            PolicyPair {
                strong: &strong,
                weak: &weak,
            },
            fresh,
        )
    }

    /// Stage 1: the demonstrations. Returns whether they were made anew.
    fn demos(&mut self) -> Result<bool> {
        let t = Instant::now();
        let path = self.paths.dataset.clone();
        let redo = self.opts.force.demos || !path.exists();
        if !redo {
            self.obs
                .message(&format!("[1/6] demonstrations: cached {}", path.display()));
        } else if self.opts.cached_only {
            return Err(EvalError::Missing {
                what: "demonstrations",
                path,
            });
        } else {
            self.obs
                .message(&format!("[1/6] demonstrations → {}", path.display()));
            let d = &self.cfg.demos;
            let (n, total) = (AtomicUsize::new(0), d.episodes);
            let o: &dyn Observer = self.obs;
            let tick = |_: &pusht_sim::expert::Demo| {
                let done = n.fetch_add(1, Ordering::Relaxed) + 1;
                o.progress("demos", done.min(total), total);
            };
            let run = if d.solved {
                demos::make_solved_demos(self.cfg.expert(), d.seed_start, total, 0, &tick)?
            } else {
                let seeds = demos::seed_range(d.seed_start, d.episodes as u64)?;
                demos::make_demos(self.cfg.expert(), seeds, 0, false, &tick)?
            };
            if run.dataset.num_episodes() < 2 {
                return Err(EvalError::Demonstrations(format!(
                    "the expert solved only {} of {total} episodes (training holds one out)",
                    run.dataset.num_episodes()
                )));
            }
            demos::write_dataset(&run.dataset, &path)?;
            let facts = demos::facts_path(&path);
            let json = serde_json::to_vec_pretty(&run.facts())
                .map_err(|e| EvalError::Records(e.to_string()))?;
            vqbet::files::write_atomic(&facts, &json).map_err(|e| EvalError::io(&facts, e))?;
            self.obs.message(&format!(
                "      {} / {} demonstrations solved ({} steps) in {:.1} s",
                run.dataset.num_episodes(),
                run.demos.len(),
                run.dataset.len(),
                t.elapsed().as_secs_f64()
            ));
        }
        self.record("demos", !redo, 0, t);
        Ok(redo)
    }

    /// Stage 2: the strong and weak checkpoints. New demonstrations or a forced retrain start the run
    /// over. Returns whether the checkpoints are new, or the interruption.
    fn train(&mut self, fresh_demos: bool) -> Result<std::result::Result<bool, Outcome>> {
        let t = Instant::now();
        let dir = self.paths.run_dir.clone();
        let redo = fresh_demos || self.opts.force.train;
        if redo && dir.exists() {
            std::fs::remove_dir_all(&dir).map_err(|e| EvalError::io(&dir, e))?;
        }
        let cached = self.paths.strong().exists() && self.paths.weak().exists();
        if cached {
            self.obs
                .message(&format!("[2/6] training: cached {}", dir.display()));
        } else if self.opts.cached_only {
            return Err(EvalError::Missing {
                what: "checkpoints",
                path: dir,
            });
        } else {
            self.obs
                .message(&format!("[2/6] training → {}", dir.display()));
            let ds = pusht_sim::dataset::PushTDataset::read(&self.paths.dataset)?;
            let demos = crate::reproduce::bridge::demonstrations(&ds)?;
            let topts = TrainOptions {
                threads: self.opts.threads,
                resume: dir.join("config.toml").exists(),
            };
            let outcome = vqbet::train::train(
                self.cfg.train(),
                &demos,
                &dir,
                &topts,
                &mut TrainAdapter(&mut *self.obs),
            )?;
            if let TrainOutcome::Stopped { .. } = outcome {
                self.record("train", false, 0, t);
                return Ok(Err(interrupted("train")));
            }
            self.obs.message(&format!(
                "      trained in {:.1} min",
                t.elapsed().as_secs_f64() / 60.0
            ));
        }
        self.record("train", cached, 0, t);
        Ok(Ok(!cached))
    }

    /// Stages 3–6 with `policies`; `fresh`: the policies are new, so the stores are stale.
    fn evaluate<P: ChunkPolicy + Sync>(
        &mut self,
        policies: PolicyPair<'_, P>,
        fresh: bool,
    ) -> Result<Outcome> {
        // A forced stage (or new checkpoints) drops its store and every later one.
        let force = &self.opts.force;
        let redo_tuning = fresh || force.demos || force.train || force.tuning;
        if redo_tuning {
            remove_file(&self.store_path(Stage::Tuning))?;
        }
        if redo_tuning || force.test {
            remove_file(&self.store_path(Stage::Test))?;
        }
        let all_tuning = self.cfg.tuning_units();
        let (tuning_store, p) = self.sweep(Stage::Tuning, &all_tuning, policies)?;
        if let Some(stopped) = self.finish_sweep(Stage::Tuning, &p) {
            return Ok(stopped);
        }
        // The selection needs every tuning unit: not in a shard.
        let selected = match self.opts.shard {
            Shard::ALL => Some(self.select(&tuning_store, &all_tuning)?),
            _ => None,
        };
        let all_test = self
            .cfg
            .test_units(selected.as_ref().map(|(s, _)| s.as_slice()));
        let (test_store, p) = self.sweep(Stage::Test, &all_test, policies)?;
        if let Some(stopped) = self.finish_sweep(Stage::Test, &p) {
            return Ok(stopped);
        }
        let Some((_, tuning)) = selected else {
            self.obs.message(&format!(
                "shard {}/{} done: merge each stage's shard stores into {} and {} with `cargo xtask merge`, then rerun without --shard",
                self.opts.shard.index,
                self.opts.shard.count,
                self.paths.store(Stage::Tuning).display(),
                self.paths.store(Stage::Test).display()
            ));
            return Ok(Outcome::ShardDone);
        };
        let test = records_of(&test_store, &all_test)?;
        self.report(&tuning, &test, policies)
    }

    /// The store of `stage` this run writes: the stage's, or its shard's.
    fn store_path(&self, stage: Stage) -> PathBuf {
        match self.opts.shard {
            Shard::ALL => self.paths.store(stage),
            shard => self.paths.shard_store(stage, shard),
        }
    }

    /// Stages 3 and 5: this run's slice of `all` (the units of `stage`), the pending ones run into the
    /// stage's store.
    fn sweep<P: ChunkPolicy + Sync>(
        &mut self,
        stage: Stage,
        all: &[WorkUnit],
        policies: PolicyPair<'_, P>,
    ) -> Result<(Store<UnitRecord>, (Progress, Instant))> {
        let t = Instant::now();
        let units = self.opts.shard.select(all);
        let path = self.store_path(stage);
        let mut store: Store<UnitRecord> = Store::open(&path)?;
        if store.recovered_bytes() > 0 {
            self.obs.message(&format!(
                "      dropped a torn last record ({} bytes) left by an interrupted run",
                store.recovered_bytes()
            ));
        }
        self.obs.message(&format!(
            "{} {} sweep: {} units ({} done) → {}",
            if stage == Stage::Tuning {
                "[3/6]"
            } else {
                "[5/6]"
            },
            stage.as_str(),
            units.len(),
            units.iter().filter(|u| store.contains(&u.key())).count(),
            path.display()
        ));
        let runs = self.cfg.runs_for(stage, &units)?;
        let stop = AtomicBool::new(self.obs.should_stop());
        let obs = &mut *self.obs;
        let p = run_units(
            &units,
            &runs,
            policies,
            &EnvParams::default(),
            &mut store,
            SweepOptions {
                lockstep: self.opts.lockstep,
                stop: &stop,
                on_progress: &mut |p| {
                    obs.progress(stage.as_str(), p.done, p.total);
                    if obs.should_stop() {
                        stop.store(true, Ordering::Relaxed);
                    }
                },
            },
        )?;
        Ok((store, (p, t)))
    }

    /// Records a sweep stage's run; the interruption outcome if it did not finish.
    fn finish_sweep(&mut self, stage: Stage, (p, t): &(Progress, Instant)) -> Option<Outcome> {
        let name = match stage {
            Stage::Tuning => "tuning",
            Stage::Test => "test",
        };
        self.record(name, p.skipped == p.total, p.done - p.skipped, *t);
        (p.done < p.total).then_some(Outcome::Interrupted {
            stage: name,
            done: p.done,
            total: p.total,
        })
    }

    /// Stage 4: the configurations chosen per loop mode on the tuning records (returned with them).
    fn select(
        &mut self,
        store: &Store<UnitRecord>,
        all: &[WorkUnit],
    ) -> Result<(Vec<Selection>, Vec<UnitRecord>)> {
        let tuning = records_of(store, all)?;
        let set = TuningSet::from_records(&tuning, self.cfg.protocol(), self.cfg.report.bootstrap)?;
        let selections = select_all(&set)?;
        for s in &selections {
            self.obs.message(&format!(
                "[4/6] selected at AH = {}: {} ({:.1} % averaged over the noise levels on tuning episodes)",
                s.ah,
                s.spec.label(),
                s.mean_success
            ));
        }
        Ok((selections, tuning))
    }

    /// Stage 6: the report.
    fn report<P: ChunkPolicy + Sync>(
        &mut self,
        tuning: &[UnitRecord],
        test: &[UnitRecord],
        policies: PolicyPair<'_, P>,
    ) -> Result<Outcome> {
        let t = Instant::now();
        self.obs
            .message(&format!("[6/6] report → {}", self.paths.results.display()));
        let (report, files) = super::report_stage::write(
            self.cfg,
            &self.paths,
            tuning,
            test,
            policies,
            &self.stages,
            &self.opts.version,
            self.opts.policy.as_deref(),
        )?;
        self.record("report", false, 0, t);
        Ok(Outcome::Reported {
            report: Box::new(report),
            files,
        })
    }
}

fn interrupted(stage: &'static str) -> Outcome {
    Outcome::Interrupted {
        stage,
        done: 0,
        total: 0,
    }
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
/// left out); an error naming the store when one is missing.
fn records_of(store: &Store<UnitRecord>, units: &[WorkUnit]) -> Result<Vec<UnitRecord>> {
    units
        .iter()
        .map(|u| {
            store
                .get(&u.key())
                .cloned()
                .ok_or_else(|| EvalError::Store {
                    path: store.path().to_path_buf(),
                    msg: format!("lacks unit {} that this run just ran", u.key()),
                })
        })
        .collect()
}
