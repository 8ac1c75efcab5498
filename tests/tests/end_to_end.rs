//! The whole reproduction in miniature, across the crates: the `smoke` preset through
//! `eval::reproduce::pipeline::reproduce` from nothing, then each crate reads what the one before it
//! wrote: the zarr demonstrations (`pusht-sim`), the checkpoints (`vqbet`), the sweep stores and
//! tables (`eval`). Seconds; the numbers are meaningless, the plumbing is what is tested.

use eval::protocol::stages::Stage;
use eval::reproduce::config::ReproduceConfig;
use eval::reproduce::outcome::Outcome;
use eval::reproduce::pipeline::reproduce;
use eval::rollouts::records::UnitRecord;
use eval::rollouts::store::Store;

#[test]
fn demos_train_sweep_report() {
    let dir = std::env::temp_dir().join(format!("tvbid-e2e-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let cfg = ReproduceConfig::preset("smoke").unwrap().check().unwrap();
    let run = reproduce(&cfg, &dir, &Default::default(), &mut vqbet::train::Silent).unwrap();
    let Outcome::Reported { report, files } = run.outcome else {
        panic!("no report: {:?}", run.outcome);
    };

    // Demonstrations: the zarr layout, read back by the simulator crate.
    let ds = pusht_sim::dataset::PushTDataset::read(&run.paths.dataset).unwrap();
    assert!(ds.num_episodes() >= 2 && ds.num_episodes() <= cfg.demos.episodes);
    // Checkpoints: loaded by the policy crate with the configured chunk length.
    for p in [run.paths.strong(), run.paths.weak()] {
        let policy = vqbet::Policy::load(&p).unwrap();
        assert_eq!(policy.chunk_len(), cfg.train.data.chunk_len);
    }
    // Stores: every test episode of TV-BID reports a TVD in [0, 1] and a latent difference.
    let test: Store<UnitRecord> = Store::open(&run.paths.store(Stage::Test)).unwrap();
    let tv: Vec<_> = test
        .records()
        .filter(|r| r.unit.config.selector.name() == "tv-bid")
        .flat_map(|r| &r.episodes)
        .collect();
    assert!(!tv.is_empty());
    for e in tv {
        assert!(
            e.mean_tvd.is_some_and(|t| (0.0..=1.0).contains(&t)),
            "{e:?}"
        );
        assert!(e.mean_latent_diff.is_some());
    }
    // The report: Table 1 per loop mode, the claims, and the files.
    for ah in [1, 3] {
        assert!(report.table1.iter().any(|l| l.ah == ah));
    }
    assert!(!report.claims.is_empty());
    let md = std::fs::read_to_string(&files.markdown).unwrap();
    assert!(md.contains("## Table 1") && md.contains("## Which of the paper's claims hold here"));
    std::fs::remove_dir_all(&dir).unwrap();
}
