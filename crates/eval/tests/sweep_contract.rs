//! Contract tests of the sweep: determinism for any thread count, shard + merge = one run, resume.

use std::sync::atomic::AtomicBool;

use eval::rollouts::policy::ScriptedPolicy;
use eval::rollouts::records::UnitRecord;
use eval::rollouts::rollout::RolloutParams;
use eval::rollouts::spec::{Grid, Shard};
use eval::rollouts::store::{Store, merge};
use eval::rollouts::sweep::{SweepSpec, run_sweep};
use pusht_sim::EnvParams;

/// A small grid: AH ∈ {1, 3}, η ∈ {0, 1.5}, two s, two b, CQ ∈ {1, 2}, two seeds, 3 episodes of 40 steps.
fn spec() -> SweepSpec {
    SweepSpec {
        grid: Grid {
            ah: vec![1, 3],
            noise: vec![0.0, 1.5],
            s: vec![1.0, 5.0],
            bins: vec![5, 12],
            window: vec![1, 2],
            seeds: 2,
        },
        episodes: 3,
        block: 2,
        rollout: RolloutParams {
            n_samples: 8,
            n_weak: 8,
            max_steps: 40,
            ..RolloutParams::default()
        },
        selector: bid::Params::default(),
    }
}

fn tmp(name: &str) -> std::path::PathBuf {
    let dir = std::env::temp_dir().join(format!("eval-sweep-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir.join("store.jsonl")
}

fn run(
    spec: &SweepSpec,
    shard: Shard,
    path: &std::path::Path,
    threads: usize,
    stop_after: Option<usize>,
) -> usize {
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
    let mut seen = 0;
    pool.install(|| {
        run_sweep(
            spec,
            shard,
            &policy,
            &weak,
            &EnvParams::default(),
            &mut store,
            &stop,
            &mut |p| {
                seen = p.done;
                if Some(p.done) == stop_after {
                    stop.store(true, std::sync::atomic::Ordering::Relaxed);
                }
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
    let s = spec();
    let (a, b) = (tmp("t1"), tmp("t2"));
    let n = run(&s, Shard::ALL, &a, 1, None);
    assert_eq!(n, s.grid.units(s.episodes, s.block).len());
    run(&s, Shard::ALL, &b, 2, None);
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
    let s = spec();
    let single = tmp("single");
    run(&s, Shard::ALL, &single, 2, None);
    let shards: Vec<_> = (0..3).map(|i| tmp(&format!("shard{i}"))).collect();
    for (i, p) in shards.iter().enumerate() {
        run(&s, Shard { index: i, count: 3 }, p, 2, None);
    }
    let merged = tmp("merged");
    merge::<UnitRecord>(&shards, &merged).unwrap();
    assert_eq!(records(&merged), records(&single));
}

#[test]
fn an_interrupted_sweep_resumes_to_the_same_result() {
    let s = spec();
    let full = tmp("full");
    run(&s, Shard::ALL, &full, 2, None);
    let part = tmp("part");
    let after_stop = run(&s, Shard::ALL, &part, 2, Some(5));
    assert!(
        after_stop < records(&full).len(),
        "the stop flag ended the sweep early"
    );
    // A torn line, as `kill -9` in the middle of an append leaves it.
    let mut bytes = std::fs::read(&part).unwrap();
    bytes.extend_from_slice(b"{\"key\":\"ah=1/noise=0/ran");
    std::fs::write(&part, bytes).unwrap();
    run(&s, Shard::ALL, &part, 1, None);
    assert_eq!(records(&part), records(&full));
}
