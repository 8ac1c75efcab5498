//! Runs a small sweep with the hand-written `ScriptedPolicy` (no trained model needed) and prints Table 1.
//!
//! `cargo run --release -p eval --example scripted_sweep`

use std::sync::atomic::AtomicBool;

use eval::grid::{Grid, Shard};
use eval::policy::ScriptedPolicy;
use eval::results::{UnitRecord, summarise};
use eval::rollout::RolloutParams;
use eval::store::Store;
use eval::sweep::{SweepSpec, run_sweep};

fn main() -> eval::Result<()> {
    let spec = SweepSpec {
        grid: Grid {
            ah: vec![1, 3],
            noise: vec![0.0, 1.0],
            s: vec![1.0],
            bins: vec![12],
            window: vec![2],
            seeds: 2,
        },
        episodes: 6,
        block: 6,
        rollout: RolloutParams {
            n_samples: 10,
            n_weak: 10,
            max_steps: 150,
            ..RolloutParams::default()
        },
        selector: bid::Params::default(),
    };
    let path = std::env::temp_dir().join(format!("scripted-sweep-{}.jsonl", std::process::id()));
    let mut store: Store<UnitRecord> = Store::open(&path)?;
    let strong = ScriptedPolicy::default();
    let weak = ScriptedPolicy {
        jitter_px: 80.0,
        ..ScriptedPolicy::default()
    };
    let stop = AtomicBool::new(false);
    run_sweep(
        &spec,
        Shard::ALL,
        &strong,
        &weak,
        &pusht_sim::EnvParams::default(),
        &mut store,
        &stop,
        &mut |p| {
            if p.done == p.total {
                eprintln!("{} units done", p.total);
            }
        },
    )?;
    let sums = summarise(store.records(), 500);
    println!(
        "{}",
        eval::tables::table1_markdown(&eval::tables::table1(&sums))
    );
    println!(
        "{}",
        eval::tables::table2_markdown(&eval::tables::table2(&sums, 12))
    );
    std::fs::remove_file(&path).ok();
    Ok(())
}
