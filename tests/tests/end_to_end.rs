//! The whole reproduction in miniature: expert demonstrations → zarr → VQ-BeT training (strong + weak)
//! → a sweep with every selector family → Tables 1–2, figures and the report. Seconds, not the `quick`
//! preset; the numbers are meaningless, the plumbing is what is tested.

use std::sync::atomic::AtomicBool;

use eval::grid::{Grid, Shard};
use eval::pipeline::ReproduceConfig;
use eval::policy::VqBetPolicy;
use eval::results::{UnitRecord, summarise};
use eval::store::Store;
use pusht_sim::EnvParams;
use pusht_sim::expert::{ExpertParams, generate, to_dataset};

#[test]
fn demos_train_sweep_report() {
    let dir = std::env::temp_dir().join(format!("tvbid-e2e-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();

    // Demonstrations, written and read back through the zarr layout.
    let expert = ExpertParams::default().check().unwrap();
    let demos = generate(&expert, 0..6, 2, &|_| {}).unwrap();
    assert!(
        demos.iter().all(|d| d.success),
        "the expert solves these seeds"
    );
    let zarr = dir.join("demos.zarr");
    to_dataset(demos.iter()).unwrap().write(&zarr).unwrap();
    let ds = pusht_sim::dataset::PushTDataset::read(&zarr).unwrap();
    assert_eq!(ds.num_episodes(), 6);

    // Training: the tiny model for a few steps of each phase.
    let mut cfg = ReproduceConfig::preset("smoke").unwrap();
    cfg.train.phase1.steps = 40;
    cfg.train.phase2.steps = 40;
    let vcfg = cfg.train.clone().check().unwrap();
    let run = dir.join("run");
    let out = vqbet::train::train(
        &vcfg,
        &eval::bridge::demonstrations(&ds).unwrap(),
        &run,
        &vqbet::train::TrainOptions::default(),
        &mut vqbet::train::Silent,
    )
    .unwrap();
    let vqbet::train::TrainOutcome::Finished { strong, weak } = out else {
        panic!("training did not finish: {out:?}");
    };
    let strong = VqBetPolicy::load(&strong).unwrap();
    let weak = VqBetPolicy::load(&weak).unwrap();

    // A sweep over both horizons, one noise level, every selector family.
    let mut rollout = cfg.eval.rollout.clone();
    rollout.max_steps = 30;
    let sweep = eval::sweep::SweepSpec {
        grid: Grid {
            ah: vec![1, 3],
            noise: vec![1.0],
            s: vec![1.0],
            bins: vec![12],
            window: vec![2],
            seeds: 1,
        },
        episodes: 1,
        block: cfg.eval.block,
        rollout,
        selector: cfg.eval.selector.clone(),
    };
    let mut store: Store<UnitRecord> = Store::open(&dir.join("store.jsonl")).unwrap();
    let p = eval::sweep::run_sweep(
        &sweep,
        Shard::ALL,
        &strong,
        &weak,
        &EnvParams::default(),
        &mut store,
        &AtomicBool::new(false),
        &mut |_| {},
    )
    .unwrap();
    assert_eq!(p.done, p.total);
    assert_eq!(
        store.len(),
        5 + 1 + 1 + 5 + 1,
        "5 baselines, TV-BID and SW-BID at AH = 1; 5 + TV-BID at AH = 3"
    );

    let sums = summarise(store.records(), 100);
    let asm = eval::assemble::assemble(&sums, 12, &dir.join("figures")).unwrap();
    assert!(asm.table1_md.contains("SW-BID") && asm.table2_md.contains("tv-bid(s=1,b=12)"));
    let tv = sums
        .iter()
        .find(|s| s.config.selector.name() == "tv-bid" && s.config.ah == 1)
        .unwrap();
    assert!(tv.mean_tvd.is_some_and(|t| (0.0..=1.0).contains(&t)));
    assert!(tv.mean_latent_diff.is_some());
    std::fs::remove_dir_all(&dir).unwrap();
}
