//! The regime study on the smoke preset: from nothing to the table, an interrupted grid that resumes to
//! the same store, and shards whose union gives the same table.

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};

use eval::reproduce::pipeline::Observer;
use eval::reproduce::regime::run::{StudyOptions, StudyOutcome, run_study, store_path};
use eval::reproduce::regime::spec::{StudyFile, ValidStudy};
use eval::rollouts::spec::Shard;
use vqbet::train::{Silent, TrainObserver};

mod common;
use common::{copy_dir, sorted_lines as sorted};

fn tmp(name: &str) -> PathBuf {
    common::tmp("regime", name)
}

const STUDY: &str = r#"
base = "smoke"
[study]
ah = [1, 3]
noise = [0.0, 1.5]
seeds = 2
episodes = 2
multimodality = true
diversity_starts = 2
[[study.rows]]
label = "vanilla T=0.5"
selector = "random"
[[study.rows]]
label = "vanilla T=0.1"
selector = "random"
temperature = 0.1
[[study.rows]]
label = "TV-BID"
selector = "tv-bid"
s = 1.0
bins = 12
[[study.rows]]
label = "BID official"
selector = "bid-reference"
[[config]]
name = "as-is"
[[config]]
name = "noisy"
demos = { solved = true, expert = { exec_noise = 12.0, choice_temperature = 0.3, style_spread = 0.3 } }
train = { data = { obs_shift_px = 4.0, obs_jitter_px = 1.0 } }
"#;

fn study() -> ValidStudy {
    StudyFile::from_toml_str(STUDY).unwrap().check().unwrap()
}

/// Stops the study once `after` grid progress reports arrived.
struct StopAfter {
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
        if what.starts_with("grid") {
            self.seen.fetch_add(1, Ordering::Relaxed);
        }
    }
}

fn table_json(root: &Path, s: &ValidStudy) -> Vec<u8> {
    let p = root
        .join("results/regime")
        .join(format!("study-{}.json", s.fingerprint()));
    std::fs::read(&p).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
}

#[test]
fn study_runs_resumes_and_shards_to_the_same_table() {
    let s = study();
    let a = tmp("a");
    let StudyOutcome::Table { table, .. } =
        run_study(&s, &a, &StudyOptions::default(), &mut Silent).unwrap()
    else {
        panic!("no table")
    };
    // Every configuration × row × AH × η has its cell, with the episodes the grid names.
    assert_eq!(table.cells.len(), 2 * 4 * 2 * 2);
    assert!(table.cells.iter().all(|c| c.episodes == 4));
    // The intervals are in % and hold the rate.
    assert!(
        table.cells.iter().all(|c| 0.0 <= c.ci.0
            && c.ci.0 <= c.success
            && c.success <= c.ci.1
            && c.ci.1 <= 100.0)
    );
    assert!(table.cells.iter().all(|c| c.multimodal.is_some()));
    let tvd = table.cell("noisy", "TV-BID", 1, 0.0).unwrap();
    assert!(tvd.mean_tvd.is_some());
    assert!(
        table
            .cell("noisy", "vanilla T=0.5", 1, 0.0)
            .unwrap()
            .mean_tvd
            .is_none()
    );
    // Noise size is zero without noise and positive with it.
    let clean = table.cell("as-is", "vanilla T=0.5", 1, 0.0).unwrap();
    let heavy = table.cell("as-is", "vanilla T=0.5", 1, 1.5).unwrap();
    assert_eq!(clean.noise_px, Some(0.0));
    assert!(heavy.noise_px.unwrap() > 0.0);
    // The demonstrations' facts come from the pipeline's summary.
    assert!(
        table
            .configs
            .iter()
            .all(|(_, f)| f.solved >= 2 && f.run >= f.solved)
    );
    assert!(table.to_markdown().contains("| noisy / TV-BID |"));
    // Every cell has the diversity figures; the paired BID − vanilla difference is one per
    // configuration, AH and η, and lies in its interval.
    assert!(table.cells.iter().all(|c| c.diversity.is_some()));
    assert_eq!(table.bid_row.as_deref(), Some("BID official"));
    assert_eq!(table.paired.len(), 2 * 2 * 2);
    for p in &table.paired {
        let (bid, van) = (
            table
                .cell(&p.config, "BID official", p.ah, p.noise)
                .unwrap(),
            table
                .cell(&p.config, "vanilla T=0.5", p.ah, p.noise)
                .unwrap(),
        );
        assert!((p.diff_pp - (bid.success - van.success)).abs() < 1e-9);
        assert!(p.ci_pp.0 <= p.diff_pp && p.diff_pp <= p.ci_pp.1);
    }
    let pick = table.choose().unwrap();
    assert!(
        table
            .to_markdown()
            .contains(&format!("The rule picks **{pick}**"))
    );
    let want = table_json(&a, &s);

    // Interrupted after a few grid units (training cached from `a`), then resumed: the same store.
    let b = tmp("b");
    for dir in ["data", "runs"] {
        copy_dir(&a.join(dir), &b.join(dir));
    }
    let mut stop = StopAfter {
        after: 3,
        seen: AtomicUsize::new(0),
    };
    let first = run_study(&s, &b, &StudyOptions::default(), &mut stop).unwrap();
    assert!(matches!(first, StudyOutcome::Interrupted { done, total, .. } if done < total));
    run_study(&s, &b, &StudyOptions::default(), &mut Silent).unwrap();
    for e in &s.entries {
        assert_eq!(
            sorted(&store_path(e, &a)),
            sorted(&store_path(e, &b)),
            "{}",
            e.name
        );
    }
    assert_eq!(table_json(&b, &s), want);

    // Two shards (one configuration each), then the table from the caches.
    let c = tmp("c");
    for dir in ["data", "runs"] {
        copy_dir(&a.join(dir), &c.join(dir));
    }
    for index in 0..2 {
        let opts = StudyOptions {
            shard: Shard { index, count: 2 },
            ..StudyOptions::default()
        };
        let out = run_study(&s, &c, &opts, &mut Silent).unwrap();
        assert!(matches!(out, StudyOutcome::ShardDone));
    }
    let cached = StudyOptions {
        cached_only: true,
        ..StudyOptions::default()
    };
    run_study(&s, &c, &cached, &mut Silent).unwrap();
    assert_eq!(table_json(&c, &s), want);
    for d in [a, b, c] {
        let _ = std::fs::remove_dir_all(d);
    }
}

#[test]
fn a_missing_checkpoint_with_cached_only_names_it() {
    let s = study();
    let d = tmp("missing");
    let opts = StudyOptions {
        cached_only: true,
        ..StudyOptions::default()
    };
    let err = run_study(&s, &d, &opts, &mut Silent)
        .unwrap_err()
        .to_string();
    assert!(err.contains("demonstrations"), "{err}");
    let _ = std::fs::remove_dir_all(d);
}

#[test]
fn table_only_lists_what_has_not_run() {
    let s = study();
    let d = tmp("partial");
    let opts = StudyOptions {
        table_only: true,
        ..StudyOptions::default()
    };
    let StudyOutcome::Table { table, .. } = run_study(&s, &d, &opts, &mut Silent).unwrap() else {
        panic!("no table")
    };
    assert_eq!(table.not_run, ["as-is", "noisy"]);
    assert!(table.cells.is_empty());
    assert!(
        table
            .to_markdown()
            .starts_with("Partial table: not run yet: as-is, noisy.")
    );
    assert!(!d.join("runs").exists(), "nothing trained");
    let _ = std::fs::remove_dir_all(d);
}
