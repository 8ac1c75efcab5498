//! End-to-end test of `eval::reproduce::pipeline::reproduce` on the smoke preset: from nothing to the report, an
//! unchanged rerun that redoes nothing, resume after interrupted sweep stages, and `--shard` + merge.

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};

use eval::protocol::stages::Stage;
use eval::reproduce::config::{ReproduceConfig, ValidReproduceConfig};
use eval::reproduce::outcome::{Outcome, Run};
use eval::reproduce::pipeline::{Observer, Options, reproduce};
use eval::rollouts::lockstep::Lockstep;
use eval::rollouts::records::UnitRecord;
use eval::rollouts::spec::Shard;
use vqbet::train::Silent;
use vqbet::train::TrainObserver;

mod common;
use common::{bytes, copy_dir, sorted_lines};

fn tmp(name: &str) -> PathBuf {
    common::tmp("pipeline", name)
}

/// Stops the pipeline once `after` progress reports of stage `what` arrived.
struct StopAfter {
    what: &'static str,
    after: usize,
    seen: AtomicUsize,
}

impl TrainObserver for StopAfter {
    fn should_stop(&mut self) -> bool {
        self.seen.load(Ordering::Relaxed) >= self.after
    }
}

impl Observer for StopAfter {
    fn progress(&self, what: &str, _done: usize, _total: usize) {
        if what == self.what {
            self.seen.fetch_add(1, Ordering::Relaxed);
        }
    }
}

fn run(cfg: &ValidReproduceConfig, root: &Path, opts: &Options, obs: &mut dyn Observer) -> Run {
    reproduce(cfg, root, opts, obs).unwrap()
}

#[test]
fn reproduce_runs_reuses_resumes_and_shards() {
    let cfg = ReproduceConfig::preset("smoke").unwrap().check().unwrap();
    let a = tmp("a");

    // From nothing to the report.
    let first = run(&cfg, &a, &Options::default(), &mut Silent);
    let Outcome::Reported { report, files } = &first.outcome else {
        panic!("no report: {:?}", first.outcome);
    };
    let names: Vec<&str> = first.stages.iter().map(|s| s.stage).collect();
    assert_eq!(names, ["demos", "train", "tuning", "test", "report"]);
    assert!(first.stages.iter().all(|s| !s.cached));
    let paths = &first.paths;
    let tuning_units = cfg.tuning_units();
    assert_eq!(first.stages[2].units_run, tuning_units.len());
    // Two tuned rows at AH = 1 (TV-BID, SW-BID) and one at AH = 3, over Table 1's and the η axis'
    // levels, unless a tuned configuration is the fixed s = 1, b = 12 one already run.
    let sels = &report.selections;
    assert_eq!(sels.len(), 3, "{sels:?}");
    let all_test = cfg.test_units(Some(sels));
    assert_eq!(first.stages[3].units_run, all_test.len());
    assert!(all_test.len() > cfg.test_units(None).len());
    // Stores hold exactly the units, each episode from its stage's start states.
    let protocol = cfg.protocol();
    for (stage, n) in [
        (Stage::Tuning, tuning_units.len()),
        (Stage::Test, all_test.len()),
    ] {
        let store: eval::rollouts::store::Store<UnitRecord> =
            eval::rollouts::store::Store::open(&paths.store(stage)).unwrap();
        assert_eq!(store.len(), n);
        for r in store.records() {
            for e in &r.episodes {
                assert_eq!(
                    protocol.locate(e.env_seed),
                    Some((stage, r.unit.seed, e.episode as u64))
                );
            }
        }
    }
    let md = std::fs::read_to_string(&files.markdown).unwrap();
    for needle in [
        "NOT meaningful",
        "Table 1",
        "Paired differences",
        "Grid sensitivity",
        "Size of the executed noise",
        "success_vs_noise_ah1",
        "ddof = 1",
    ] {
        assert!(md.contains(needle), "report.md lacks {needle:?}");
    }
    assert!(files.html.exists() && paths.results.join("tables.json").exists());

    // An unchanged rerun redoes nothing and rewrites the same tables.
    let tables = bytes(&paths.results.join("tables.json"));
    let stores = [
        bytes(&paths.store(Stage::Tuning)),
        bytes(&paths.store(Stage::Test)),
    ];
    let again = run(&cfg, &a, &Options::default(), &mut Silent);
    assert!(matches!(again.outcome, Outcome::Reported { .. }));
    for s in &again.stages[..4] {
        assert!(s.cached && s.units_run == 0, "{s:?} was redone");
    }
    assert_eq!(bytes(&paths.results.join("tables.json")), tables);
    assert_eq!(bytes(&paths.store(Stage::Tuning)), stores[0]);
    assert_eq!(bytes(&paths.store(Stage::Test)), stores[1]);

    // Interrupted sweeps resume; one thread and unbatched rollouts give the same stores byte for byte.
    let b = tmp("b");
    copy_dir(&a.join("data"), &b.join("data"));
    copy_dir(&a.join("runs"), &b.join("runs"));
    let slow = Options {
        lockstep: Lockstep::new(1).unwrap(),
        ..Options::default()
    };
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .unwrap();
    pool.install(|| {
        for what in ["tuning", "test"] {
            let mut stop = StopAfter {
                what,
                after: 3,
                seen: AtomicUsize::new(0),
            };
            let r = run(&cfg, &b, &slow, &mut stop);
            let Outcome::Interrupted { stage, done, total } = r.outcome else {
                panic!("{what} was not interrupted: {:?}", r.outcome);
            };
            assert_eq!(stage, what);
            assert!(done >= 3 && done < total, "{done}/{total}");
            assert!(r.stages[0].cached && r.stages[1].cached);
        }
        let r = run(&cfg, &b, &slow, &mut Silent);
        assert!(matches!(r.outcome, Outcome::Reported { .. }));
        assert!(r.stages[2].cached, "tuning was complete");
    });
    let pb = cfg.paths(&b);
    assert_eq!(bytes(&pb.store(Stage::Tuning)), stores[0]);
    assert_eq!(bytes(&pb.store(Stage::Test)), stores[1]);
    assert_eq!(bytes(&pb.results.join("tables.json")), tables);

    // Two shards, merged per stage, then an unsharded run: the same records and tables.
    let c = tmp("c");
    copy_dir(&a.join("data"), &c.join("data"));
    copy_dir(&a.join("runs"), &c.join("runs"));
    for index in 0..2 {
        let shard = Shard { index, count: 2 };
        let opts = Options {
            shard,
            cached_only: true,
            ..Options::default()
        };
        let r = run(&cfg, &c, &opts, &mut Silent);
        assert!(matches!(r.outcome, Outcome::ShardDone), "{:?}", r.outcome);
    }
    let pc = cfg.paths(&c);
    for stage in [Stage::Tuning, Stage::Test] {
        let inputs: Vec<PathBuf> = (0..2)
            .map(|index| pc.shard_store(stage, Shard { index, count: 2 }))
            .collect();
        eval::rollouts::store::merge::<UnitRecord>(&inputs, &pc.store(stage)).unwrap();
    }
    assert_eq!(
        sorted_lines(&pc.store(Stage::Tuning)),
        sorted_lines(&paths.store(Stage::Tuning))
    );
    let r = run(&cfg, &c, &Options::default(), &mut Silent);
    assert!(
        matches!(r.outcome, Outcome::Reported { .. }),
        "{:?}",
        r.outcome
    );
    assert!(r.stages[2].cached, "the merged tuning store was complete");
    assert!(
        r.stages[3].units_run > 0,
        "the tuned rows run after the merge"
    );
    assert_eq!(
        sorted_lines(&pc.store(Stage::Test)),
        sorted_lines(&paths.store(Stage::Test))
    );
    for f in ["tables.json", "summaries.json"] {
        assert_eq!(
            bytes(&pc.results.join(f)),
            bytes(&paths.results.join(f)),
            "{f}"
        );
    }
    for d in [a, b, c] {
        std::fs::remove_dir_all(d).unwrap();
    }
}
