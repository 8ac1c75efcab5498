//! Running a study: per configuration the pipeline's first two stages (cached), then the grid's units
//! into the configuration's store, then the table of every configuration.

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};

use pusht_sim::EnvParams;

use crate::error::{EvalError, Result};
use crate::protocol::paired::{PairedParams, compare_configs};
use crate::protocol::stages::Stage;
use crate::reproduce::config::paths::{Paths, fingerprint};
use crate::reproduce::demos::DemoFacts;
use crate::reproduce::outcome::Outcome;
use crate::reproduce::pipeline::{Observer, Options, reproduce};
use crate::reproduce::regime::spec::{StrongCheckpoint, StudyRow, ValidEntry, ValidStudy};
use crate::reproduce::regime::table::{StudyCell, StudyPaired, StudyTable};
use crate::rollouts::lockstep::Lockstep;
use crate::rollouts::policy::{PolicyPair, VqBetPolicy};
use crate::rollouts::records::UnitRecord;
use crate::rollouts::spec::{RunConfig, SelectorSpec, Shard, WorkUnit, units_of};
use crate::rollouts::store::Store;
use crate::rollouts::sweep::{SweepOptions, run_units};

/// Runs (planning seeds) per start of the diversity figure.
pub const DIVERSITY_RUNS: usize = 4;

/// How [`run_study`] runs.
#[derive(Clone, Debug, PartialEq)]
pub struct StudyOptions {
    /// The configurations this process runs: configuration `i` belongs to shard `i mod count`.
    /// Each shard trains and evaluates its own; a final unsharded run (everything cached) writes the
    /// table.
    pub shard: Shard,
    /// Stop after every configuration's demonstrations and checkpoints.
    pub prepare_only: bool,
    /// Fail instead of making demonstrations or checkpoints.
    pub cached_only: bool,
    /// Training threads (0: all cores); results do not depend on it.
    pub threads: usize,
    /// Lockstep batch size (results do not depend on it).
    pub lockstep: Lockstep,
    /// Train and run nothing: write the table of the configurations whose grid is complete, listing
    /// the others as not run (a study in progress, or one cut short).
    pub table_only: bool,
}

impl Default for StudyOptions {
    fn default() -> Self {
        Self {
            shard: Shard::ALL,
            prepare_only: false,
            cached_only: false,
            threads: 0,
            lockstep: Lockstep::default(),
            table_only: false,
        }
    }
}

/// How a study run ended.
#[derive(Debug)]
pub enum StudyOutcome {
    /// The table, written to these files (Markdown, JSON).
    Table {
        /// The study's table.
        table: Box<StudyTable>,
        /// `study-<hash>.md` and `.json` under `results/regime/`.
        files: [PathBuf; 2],
    },
    /// `prepare_only`: every configuration of the shard is trained.
    Prepared,
    /// A shard finished its configurations.
    ShardDone,
    /// Stopped by the observer; rerun to continue.
    Interrupted {
        /// The configuration in progress.
        config: String,
        /// Units stored of its grid.
        done: usize,
        /// Units in its grid.
        total: usize,
    },
}

/// The store of `entry`'s grid: `results/regime-<name>-<hash>/study.jsonl`, the hash over what a unit's
/// record depends on (demonstrations, training, the start-state bases and the rollout settings) but
/// not the study's seed and episode counts, so a larger study reuses a smaller one's units (keyed per
/// unit, like the pipeline's stores).
pub fn store_path(entry: &ValidEntry, root: &Path) -> PathBuf {
    let c = &entry.config;
    let what = (
        &c.demos,
        &c.train,
        (c.protocol.stride, c.protocol.test.base),
        &c.eval,
    );
    let key = match entry.strong {
        StrongCheckpoint::Final => fingerprint(&what),
        StrongCheckpoint::BestVal => fingerprint(&(what, "best-val")),
    };
    root.join("results")
        .join(format!("regime-{}-{key}", entry.name))
        .join("study.jsonl")
}

/// The grid's units of every configuration (the same for each).
pub fn units(study: &ValidStudy) -> Vec<WorkUnit> {
    let s = &study.file.study;
    units_of(
        &study.run_configs(),
        s.seeds,
        s.episodes as usize,
        study.entries.first().map_or(10, |e| e.config.eval.block),
    )
}

/// Runs `study` under `root` (see the module docs): trains what is missing, runs the grid's missing
/// units, and (unsharded) writes the table.
pub fn run_study(
    study: &ValidStudy,
    root: &Path,
    opts: &StudyOptions,
    obs: &mut dyn Observer,
) -> Result<StudyOutcome> {
    let all = units(study);
    for (i, entry) in study.entries.iter().enumerate() {
        if opts.table_only {
            break;
        }
        if opts.shard != Shard::ALL && i % opts.shard.count != opts.shard.index {
            continue;
        }
        obs.message(&format!(
            "== configuration {} ({}/{})",
            entry.name,
            i + 1,
            study.entries.len()
        ));
        let prep = Options {
            prepare_only: true,
            cached_only: opts.cached_only,
            threads: opts.threads,
            lockstep: opts.lockstep,
            ..Options::default()
        };
        let run = reproduce(&entry.config, root, &prep, obs)?;
        match run.outcome {
            Outcome::Prepared => {}
            Outcome::Interrupted { .. } => {
                return Ok(StudyOutcome::Interrupted {
                    config: entry.name.clone(),
                    done: 0,
                    total: all.len(),
                });
            }
            other => {
                return Err(EvalError::Records(format!(
                    "{}: preparing ended as {other:?}",
                    entry.name
                )));
            }
        }
        if opts.prepare_only || obs.should_stop() {
            continue;
        }
        let (done, total) = grid(entry, root, &all, &run.paths, opts, obs)?;
        if done < total {
            return Ok(StudyOutcome::Interrupted {
                config: entry.name.clone(),
                done,
                total,
            });
        }
    }
    if opts.prepare_only {
        return Ok(StudyOutcome::Prepared);
    }
    if opts.shard != Shard::ALL {
        obs.message("shard done: rerun without --shard to write the table");
        return Ok(StudyOutcome::ShardDone);
    }
    let table = table(study, root, &all, opts.table_only)?;
    let dir = root.join("results").join("regime");
    let stem = format!("study-{}", study.fingerprint());
    let md = dir.join(format!("{stem}.md"));
    let json = dir.join(format!("{stem}.json"));
    let text = serde_json::to_vec_pretty(&table).map_err(|e| EvalError::Records(e.to_string()))?;
    vqbet::files::write_atomic(&json, &text).map_err(|e| EvalError::io(&json, e))?;
    vqbet::files::write_atomic(&md, table.to_markdown().as_bytes())
        .map_err(|e| EvalError::io(&md, e))?;
    Ok(StudyOutcome::Table {
        table: Box::new(table),
        files: [md, json],
    })
}

/// Runs `entry`'s missing grid units; returns (units stored, units in the grid).
fn grid(
    entry: &ValidEntry,
    root: &Path,
    all: &[WorkUnit],
    paths: &Paths,
    opts: &StudyOptions,
    obs: &mut dyn Observer,
) -> Result<(usize, usize)> {
    let path = store_path(entry, root);
    let mut store: Store<UnitRecord> = Store::open(&path)?;
    let pending = all.iter().filter(|u| !store.contains(&u.key())).count();
    obs.message(&format!(
        "      grid: {} units ({} done) → {}",
        all.len(),
        all.len() - pending,
        path.display()
    ));
    if pending == 0 {
        return Ok((all.len(), all.len()));
    }
    let strong = VqBetPolicy::load(&match entry.strong {
        StrongCheckpoint::Final => paths.strong(),
        StrongCheckpoint::BestVal => paths.best_val(),
    })?;
    let weak = VqBetPolicy::load(&paths.weak())?;
    let runs = entry.config.runs_for(Stage::Test, all)?;
    let stop = AtomicBool::new(false);
    let label = format!("grid {}", entry.name);
    let p = run_units(
        all,
        &runs,
        PolicyPair {
            strong: &strong,
            weak: &weak,
        },
        &EnvParams::default(),
        &mut store,
        SweepOptions {
            lockstep: opts.lockstep,
            stop: &stop,
            on_progress: &mut |p| {
                obs.progress(&label, p.done, p.total);
                if obs.should_stop() {
                    stop.store(true, Ordering::Relaxed);
                }
            },
        },
    )?;
    Ok((p.done, p.total))
}

/// The table of every configuration from their stores; an error names a missing unit, unless
/// `partial`: then configurations with missing units are listed as not run.
fn table(study: &ValidStudy, root: &Path, all: &[WorkUnit], partial: bool) -> Result<StudyTable> {
    let s = &study.file.study;
    let resamples = study
        .entries
        .first()
        .map_or(1000, |e| e.config.report.bootstrap);
    let mut cells = Vec::new();
    let mut paired = Vec::new();
    let (mut configs, mut not_run) = (Vec::new(), Vec::new());
    // BID (official) against vanilla (the first row), paired on the same start states.
    let bid_row = study
        .rows
        .iter()
        .find(|r| r.selector == SelectorSpec::BidReference);
    let paired_params = PairedParams {
        resamples: study
            .entries
            .first()
            .map_or(5000, |e| e.config.report.paired_bootstrap),
        ..PairedParams::default()
    }
    .check()?;
    for entry in &study.entries {
        let path = store_path(entry, root);
        let store: Store<UnitRecord> = if path.exists() || !partial {
            Store::open(&path)?
        } else {
            not_run.push(entry.name.clone());
            continue;
        };
        if partial && all.iter().any(|u| !store.contains(&u.key())) {
            not_run.push(entry.name.clone());
            continue;
        }
        let mut records = Vec::with_capacity(all.len());
        for u in all {
            records.push(store.get(&u.key()).ok_or_else(|| {
                EvalError::Records(format!(
                    "{}: unit {} missing; run the study for configuration {} first",
                    path.display(),
                    u.key(),
                    entry.name
                ))
            })?);
        }
        for row in &study.rows {
            for &ah in &s.ah {
                for &noise in &s.noise {
                    let mine: Vec<&UnitRecord> = records
                        .iter()
                        .copied()
                        .filter(|r| {
                            let c = &r.unit.config;
                            c.ah == ah
                                && c.noise == noise
                                && c.selector == row.selector
                                && c.temperature == row.temperature
                        })
                        .collect();
                    cells.push(StudyCell::of(
                        &entry.name,
                        &row.label,
                        ah,
                        noise,
                        &mine,
                        resamples,
                    ));
                }
            }
        }
        if let (Some(bid), Some(vanilla)) = (bid_row, study.rows.first()) {
            for &ah in &s.ah {
                for &noise in &s.noise {
                    let at = |r: &StudyRow| RunConfig {
                        ah,
                        noise,
                        selector: r.selector,
                        temperature: r.temperature,
                    };
                    let c = compare_configs(
                        records.iter().copied(),
                        &at(bid),
                        &at(vanilla),
                        &paired_params,
                    )?;
                    paired.push(StudyPaired {
                        config: entry.name.clone(),
                        ah,
                        noise,
                        diff_pp: c.diff_pp,
                        ci_pp: c.ci_pp,
                    });
                }
            }
        }
        let mut facts = demo_facts(&entry.config.paths(root)).unwrap_or_default();
        let starts = study.file.study.diversity_starts;
        if starts > 0 {
            let d =
                pusht_sim::expert::diversity(entry.config.expert(), 0..starts, DIVERSITY_RUNS, 0)?;
            facts.diversity = Some(d.parting_share);
        }
        configs.push((entry.name.clone(), facts));
    }
    Ok(StudyTable {
        rows: study.rows.iter().map(|r| r.label.clone()).collect(),
        ah: s.ah.clone(),
        noise: s.noise.clone(),
        configs,
        not_run,
        cells,
        bid_row: bid_row.map(|r| r.label.clone()),
        paired,
    })
}

/// The demonstrations' facts from the file the pipeline writes beside them
/// ([`crate::reproduce::demos::facts_path`]); `None` when it is missing.
fn demo_facts(paths: &Paths) -> Option<DemoFacts> {
    let text = std::fs::read(crate::reproduce::demos::facts_path(&paths.dataset)).ok()?;
    serde_json::from_slice(&text).ok()
}
