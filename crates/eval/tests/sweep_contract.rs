//! Contract tests of `run_units`: determinism for any thread count, shard + merge = one run, resume.

use std::sync::atomic::AtomicBool;

use eval::rollouts::lockstep::Lockstep;
use eval::rollouts::policy::{PolicyPair, ScriptedPolicy};
use eval::rollouts::records::UnitRecord;
use eval::rollouts::rollout::{RolloutParams, ValidRun};
use eval::rollouts::spec::{RunConfig, SelectorSpec, Shard, WorkUnit, units_of};
use eval::rollouts::store::{Store, merge};
use eval::rollouts::sweep::{SweepOptions, run_units};
use pusht_sim::EnvParams;

/// AH ∈ {1, 3}, η ∈ {0, 1.5}: vanilla, BID, TV-BID for two (s, b) and, at AH = 1, SW-BID for two CQ;
/// two seeds, 3 episodes of 40 steps in blocks of 2.
fn spec() -> (Vec<WorkUnit>, Vec<ValidRun>) {
    let mut configs = Vec::new();
    for ah in [1, 3] {
        for noise in [0.0, 1.5] {
            let mut push = |selector| {
                configs.push(RunConfig {
                    ah,
                    noise,
                    selector,
                    temperature: None,
                })
            };
            push(SelectorSpec::Random);
            push(SelectorSpec::Bid);
            for (s, bins) in [(1.0, 5), (5.0, 12)] {
                push(SelectorSpec::TvBid { s, bins });
            }
            if ah == 1 {
                for window in [1, 2] {
                    push(SelectorSpec::SwBid {
                        s: 1.0,
                        bins: 12,
                        window,
                    });
                }
            }
        }
    }
    let rollout = RolloutParams {
        n_samples: 8,
        n_weak: 8,
        max_steps: 40,
        ..RolloutParams::default()
    };
    let units = units_of(&configs, 2, 3, 2);
    let runs = units
        .iter()
        .map(|u| ValidRun::new(u.config, &rollout, &bid::Params::default(), 5).unwrap())
        .collect();
    (units, runs)
}

fn tmp(name: &str) -> std::path::PathBuf {
    let dir = std::env::temp_dir().join(format!("eval-sweep-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir.join("store.jsonl")
}

/// Runs shard `shard` of the spec into `path` on `threads` threads; stops after `stop_after` units.
fn run(shard: Shard, path: &std::path::Path, threads: usize, stop_after: Option<usize>) -> usize {
    run_reporting(shard, path, threads, stop_after, &mut Vec::new())
}

/// [`run`], keeping every progress report's `(done, skipped)`.
fn run_reporting(
    shard: Shard,
    path: &std::path::Path,
    threads: usize,
    stop_after: Option<usize>,
    reports: &mut Vec<(usize, usize)>,
) -> usize {
    let (units, runs) = spec();
    let (units, runs): (Vec<WorkUnit>, Vec<ValidRun>) = units
        .into_iter()
        .zip(runs)
        .enumerate()
        .filter(|(k, _)| k % shard.count == shard.index)
        .map(|(_, x)| x)
        .unzip();
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .unwrap();
    let policy = ScriptedPolicy::default();
    let weak = ScriptedPolicy {
        jitter_px: 80.0,
        ..ScriptedPolicy::default()
    };
    let mut store: Store<UnitRecord> = Store::open(path).unwrap();
    let stop = AtomicBool::new(false);
    pool.install(|| {
        run_units(
            &units,
            &runs,
            PolicyPair {
                strong: &policy,
                weak: &weak,
            },
            &EnvParams::default(),
            &mut store,
            SweepOptions {
                lockstep: Lockstep::default(),
                stop: &stop,
                on_progress: &mut |p| {
                    reports.push((p.done, p.skipped));
                    if Some(p.done) == stop_after {
                        stop.store(true, std::sync::atomic::Ordering::Relaxed);
                    }
                },
            },
        )
        .unwrap()
    });
    store.len()
}

fn records(path: &std::path::Path) -> Vec<UnitRecord> {
    Store::<UnitRecord>::open(path)
        .unwrap()
        .records()
        .cloned()
        .collect()
}

#[test]
fn one_and_two_threads_give_identical_records() {
    let (a, b) = (tmp("t1"), tmp("t2"));
    let n = run(Shard::ALL, &a, 1, None);
    assert_eq!(n, spec().0.len());
    run(Shard::ALL, &b, 2, None);
    assert_eq!(records(&a), records(&b));
    // The grid exercised both TVD estimators: some episodes report a TVD.
    assert!(
        records(&a)
            .iter()
            .flat_map(|r| &r.episodes)
            .any(|e| e.mean_tvd.is_some())
    );
}

#[test]
fn shards_merged_equal_a_single_run() {
    let single = tmp("single");
    run(Shard::ALL, &single, 2, None);
    let shards: Vec<_> = (0..3).map(|i| tmp(&format!("shard{i}"))).collect();
    for (i, p) in shards.iter().enumerate() {
        run(Shard { index: i, count: 3 }, p, 2, None);
    }
    let merged = tmp("merged");
    merge::<UnitRecord>(&shards, &merged).unwrap();
    assert_eq!(records(&merged), records(&single));
}

#[test]
fn an_interrupted_sweep_resumes_to_the_same_result() {
    let full = tmp("full");
    run(Shard::ALL, &full, 2, None);
    let part = tmp("part");
    let after_stop = run(Shard::ALL, &part, 2, Some(5));
    assert!(
        after_stop < records(&full).len(),
        "the stop flag ended the sweep early"
    );
    // A torn line, as `kill -9` in the middle of an append leaves it.
    let mut bytes = std::fs::read(&part).unwrap();
    bytes.extend_from_slice(b"{\"key\":\"ah=1/noise=0/ran");
    std::fs::write(&part, bytes).unwrap();
    let mut reports = Vec::new();
    run_reporting(Shard::ALL, &part, 1, None, &mut reports);
    assert_eq!(records(&part), records(&full));
    // The stored units come in one report, before any unit runs (a progress bar's rate measured from
    // its first report then counts only this run's units); every later report is one unit run.
    assert_eq!(reports[0], (after_stop, after_stop), "{reports:?}");
    for w in reports.windows(2) {
        assert_eq!(w[1], (w[0].0 + 1, after_stop), "{reports:?}");
    }
    assert_eq!(reports.last().unwrap().0, records(&full).len());
}
