//! `cargo xtask reproduce-table1` and `cargo xtask merge` as a user runs them, on the smoke preset:
//! from nothing to report.md, a cached rerun, shards merged per stage, and bad configurations.

mod common;

use common::{assert_clean_failure, text, xtask};
use std::path::{Path, PathBuf};

fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("reproduce_cli_{}_{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// The one results folder under `root`.
fn results(root: &Path) -> PathBuf {
    let dirs: Vec<PathBuf> = std::fs::read_dir(root.join("results"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .collect();
    assert_eq!(dirs.len(), 1, "{dirs:?}");
    dirs[0].clone()
}

fn ok(args: &[&str]) -> (String, String) {
    let out = xtask(args);
    let (o, e) = (text(&out.stdout), text(&out.stderr));
    assert!(out.status.success(), "{args:?} failed:\n{e}");
    (o, e)
}

#[test]
fn smoke_reproduction_writes_the_report_and_shards_merge_to_the_same_tables() {
    let a = scratch("a");
    let root = a.to_str().unwrap();
    let (stdout, stderr) = ok(&["reproduce-table1", "--preset", "smoke", "--root", root]);
    assert!(stdout.contains("## Table 1") && stdout.contains("## Paired claims"));
    assert!(stderr.contains("[6/6] report"), "{stderr}");
    let res = results(&a);
    let md = std::fs::read_to_string(res.join("report.md")).unwrap();
    assert!(md.contains("held-out test"), "{md}");
    for f in ["report.html", "tables.json", "tuning.jsonl", "test.jsonl"] {
        assert!(res.join(f).exists(), "{f} missing");
    }

    // Unchanged rerun: every artifact is reused.
    let (_, again) = ok(&["reproduce-table1", "--preset", "smoke", "--root", root]);
    for needle in ["demonstrations: cached", "training: cached"] {
        assert!(again.contains(needle), "{again}");
    }
    let n = std::fs::read_to_string(res.join("tuning.jsonl"))
        .unwrap()
        .lines()
        .count();
    assert!(again.contains(&format!("{n} units ({n} done)")), "{again}");

    // The same run as two shards (prepared once), `merge` per stage, then the unsharded run.
    let b = scratch("b");
    let rb = b.to_str().unwrap();
    ok(&[
        "reproduce-table1",
        "--preset",
        "smoke",
        "--root",
        rb,
        "--prepare-only",
    ]);
    for s in ["0/2", "1/2"] {
        let (_, e) = ok(&[
            "reproduce-table1",
            "--preset",
            "smoke",
            "--root",
            rb,
            "--cached-only",
            "--shard",
            s,
        ]);
        assert!(e.contains("then rerun without --shard"), "{e}");
    }
    let resb = results(&b);
    for stage in ["tuning", "test"] {
        let out = resb.join(format!("{stage}.jsonl"));
        let s0 = resb.join(format!("{stage}-shard0of2.jsonl"));
        let s1 = resb.join(format!("{stage}-shard1of2.jsonl"));
        ok(&[
            "merge",
            "--out",
            out.to_str().unwrap(),
            s0.to_str().unwrap(),
            s1.to_str().unwrap(),
        ]);
    }
    ok(&["reproduce-table1", "--preset", "smoke", "--root", rb]);
    for f in ["tables.json", "summaries.json"] {
        assert_eq!(
            std::fs::read(resb.join(f)).unwrap(),
            std::fs::read(res.join(f)).unwrap(),
            "{f} differs from the one-process run's"
        );
    }
    std::fs::remove_dir_all(&a).unwrap();
    std::fs::remove_dir_all(&b).unwrap();
}

#[test]
fn bad_configurations_name_the_field() {
    let dir = scratch("config");
    let out = xtask(&["reproduce-table1", "--preset", "smoke", "--print-config"]);
    assert!(out.status.success());
    let good = text(&out.stdout);
    let cases = [
        (
            good.replace("[protocol.test]\n", "[protocol.test]\nepisodez = 1\n"),
            "episodez",
        ),
        (
            good.replace("stride = 200", "stride = 1"),
            "exceeds stride = 1",
        ),
        (good.replace("block = 2", "block = 0"), "eval.block"),
    ];
    for (i, (text_, needle)) in cases.iter().enumerate() {
        assert_ne!(text_, &good, "case {i} changed nothing");
        let p = dir.join(format!("bad{i}.toml"));
        std::fs::write(&p, text_).unwrap();
        let root = dir.join("root");
        let out = xtask(&[
            "reproduce-table1",
            "--config",
            p.to_str().unwrap(),
            "--root",
            root.to_str().unwrap(),
        ]);
        assert_clean_failure(&out, needle);
    }
    let out = xtask(&["reproduce-table1", "--preset", "full"]);
    assert_clean_failure(&out, "unknown preset");
    std::fs::remove_dir_all(&dir).unwrap();
}
