//! Training contracts on the `tiny` preset and a synthetic toy task (seconds each): the loss drops,
//! the weights do not depend on the thread count, an interrupted run resumes bit-identically, and run
//! folders are never silently overwritten.

use std::path::{Path, PathBuf};
use vqbet::data::Demonstrations;
use vqbet::synthetic::toy_demonstrations;
use vqbet::train::{
    CheckpointKind, TrainEvent, TrainObserver, TrainOptions, TrainOutcome, runlog, train,
};
use vqbet::{Error, Params, ValidConfig};

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("vqbet-test-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

fn short_cfg() -> ValidConfig {
    let mut p = Params::tiny();
    p.phase1.steps = 60;
    p.phase1.checkpoint_every = 20;
    p.phase2.steps = 60;
    p.phase2.checkpoint_every = 20;
    p.phase2.val_every = 20;
    p.phase2.warmup_steps = 5;
    p.check().unwrap()
}

fn demos() -> Demonstrations {
    toy_demonstrations(12, 30, 5)
}

/// Stops after `phase`/`step`, once.
struct StopAt {
    phase: u8,
    step: usize,
    seen: (u8, usize),
    weak_saved: bool,
}

impl TrainObserver for StopAt {
    fn on_event(&mut self, e: &TrainEvent<'_>) {
        match e {
            TrainEvent::Step { row, .. } => self.seen = (row.phase, row.step),
            TrainEvent::CheckpointSaved {
                kind: CheckpointKind::Weak,
                ..
            } => self.weak_saved = true,
            _ => {}
        }
    }
    fn should_stop(&mut self) -> bool {
        self.seen == (self.phase, self.step)
    }
}

fn stop_at(phase: u8, step: usize) -> StopAt {
    StopAt {
        phase,
        step,
        seen: (0, 0),
        weak_saved: false,
    }
}

fn run(
    cfg: &ValidConfig,
    dir: &Path,
    threads: usize,
    resume: bool,
    obs: &mut (dyn TrainObserver + Send),
) -> TrainOutcome {
    train(cfg, &demos(), dir, &TrainOptions { threads, resume }, obs).unwrap()
}

fn bytes(p: &Path) -> Vec<u8> {
    std::fs::read(p).unwrap()
}

#[test]
fn loss_drops_on_the_toy_task() {
    let dir = tmp("loss");
    let cfg = Params::tiny().check().unwrap();
    let out = run(&cfg, &dir, 2, false, &mut vqbet::train::Silent);
    assert!(matches!(out, TrainOutcome::Finished { .. }));
    let rows = runlog::read_csv(&dir.join("loss.csv")).unwrap();
    let p1: Vec<_> = rows.iter().filter(|r| r.phase == 1).collect();
    let p2: Vec<_> = rows.iter().filter(|r| r.phase == 2).collect();
    assert_eq!((p1.len(), p2.len()), (cfg.phase1.steps, cfg.phase2.steps));
    let first_recon = p1[0].recon_px.unwrap();
    let last_recon = p1.last().unwrap().val_l1_px.unwrap();
    assert!(
        last_recon < 0.25 * first_recon,
        "phase-1 reconstruction {first_recon} px -> {last_recon} px"
    );
    let mean = |rs: &[&runlog::LogRow]| rs.iter().map(|r| r.loss).sum::<f64>() / rs.len() as f64;
    let (early, late) = (mean(&p2[..20]), mean(&p2[p2.len() - 20..]));
    assert!(late < 0.5 * early, "phase-2 loss {early} -> {late}");
    let val: Vec<f64> = p2.iter().filter_map(|r| r.val_loss).collect();
    assert!(
        val.len() >= 2 && val.last().unwrap() < &val[0],
        "validation loss {val:?}"
    );
    for f in [
        "strong.safetensors",
        "weak.safetensors",
        "rvq.safetensors",
        "loss.csv",
        "loss.svg",
        "config.toml",
    ] {
        assert!(dir.join(f).exists(), "{f} missing");
    }
    assert_ne!(
        bytes(&dir.join("weak.safetensors")),
        bytes(&dir.join("strong.safetensors"))
    );
    let weak = vqbet::checkpoint::load(&dir.join("weak.safetensors")).unwrap();
    assert_eq!(weak.metadata["phase2_step"], cfg.weak_step().to_string());
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn one_and_two_threads_give_identical_weights() {
    let cfg = short_cfg();
    let (a, b) = (tmp("threads1"), tmp("threads2"));
    run(&cfg, &a, 1, false, &mut vqbet::train::Silent);
    run(&cfg, &b, 2, false, &mut vqbet::train::Silent);
    for f in [
        "strong.safetensors",
        "weak.safetensors",
        "rvq.safetensors",
        "loss.csv",
    ] {
        assert!(
            bytes(&a.join(f)) == bytes(&b.join(f)),
            "{f} differs between 1 and 2 threads"
        );
    }
    std::fs::remove_dir_all(&a).unwrap();
    std::fs::remove_dir_all(&b).unwrap();
}

#[test]
fn interrupted_runs_resume_bit_identically() {
    let cfg = short_cfg();
    let (full, parts) = (tmp("full"), tmp("parts"));
    run(&cfg, &full, 2, false, &mut vqbet::train::Silent);
    // Stop in phase 1 between checkpoints, then in phase 2 right before the weak checkpoint is due
    // (weak_step = 6), then at a checkpoint step, then finish.
    let mut o = stop_at(1, 33);
    assert!(matches!(
        run(&cfg, &parts, 2, false, &mut o),
        TrainOutcome::Stopped { .. }
    ));
    let mut o = stop_at(2, 5);
    assert!(matches!(
        run(&cfg, &parts, 1, true, &mut o),
        TrainOutcome::Stopped { .. }
    ));
    assert!(!o.weak_saved);
    let mut o = stop_at(2, 40);
    let out = run(&cfg, &parts, 2, true, &mut o);
    assert!(o.weak_saved);
    let TrainOutcome::Stopped { checkpoint } = out else {
        panic!("expected a stop")
    };
    assert!(
        checkpoint.ends_with("phase2-step0000040.safetensors"),
        "{checkpoint:?}"
    );
    assert!(matches!(
        run(&cfg, &parts, 2, true, &mut vqbet::train::Silent),
        TrainOutcome::Finished { .. }
    ));
    for f in [
        "strong.safetensors",
        "weak.safetensors",
        "rvq.safetensors",
        "loss.csv",
    ] {
        assert!(
            bytes(&full.join(f)) == bytes(&parts.join(f)),
            "{f} differs after resuming"
        );
    }
    // Resuming a finished run is a no-op.
    assert!(matches!(
        run(&cfg, &parts, 2, true, &mut vqbet::train::Silent),
        TrainOutcome::Finished { .. }
    ));
    // Only the newest periodic checkpoints are kept.
    let n = std::fs::read_dir(parts.join("checkpoints"))
        .unwrap()
        .count();
    assert!(
        n <= cfg.phase2.keep_checkpoints,
        "{n} periodic checkpoints kept"
    );
    std::fs::remove_dir_all(&full).unwrap();
    std::fs::remove_dir_all(&parts).unwrap();
}

/// A kill between writing the loss log and writing the checkpoint (the order every save takes) leaves
/// a log that runs ahead of the newest checkpoint: the resume drops the rows past it and recomputes
/// them, ending with the uninterrupted run's log.
#[test]
fn a_log_ahead_of_its_checkpoint_resumes_to_the_same_log() {
    let cfg = short_cfg();
    let (full, parts) = (tmp("full-log"), tmp("parts-log"));
    run(&cfg, &full, 2, false, &mut vqbet::train::Silent);
    let mut o = stop_at(2, 40);
    assert!(matches!(
        run(&cfg, &parts, 2, false, &mut o),
        TrainOutcome::Stopped { .. }
    ));
    std::fs::copy(full.join("loss.csv"), parts.join("loss.csv")).unwrap();
    assert!(matches!(
        run(&cfg, &parts, 2, true, &mut vqbet::train::Silent),
        TrainOutcome::Finished { .. }
    ));
    for f in ["loss.csv", "strong.safetensors", "best-val.safetensors"] {
        assert!(
            bytes(&full.join(f)) == bytes(&parts.join(f)),
            "{f} differs after resuming"
        );
    }
    std::fs::remove_dir_all(&full).unwrap();
    std::fs::remove_dir_all(&parts).unwrap();
}

#[test]
fn run_folders_are_protected() {
    let cfg = short_cfg();
    let dir = tmp("protect");
    let mut o = stop_at(1, 10);
    run(&cfg, &dir, 2, false, &mut o);
    // Without `resume`, an existing run is not touched.
    let e = train(
        &cfg,
        &demos(),
        &dir,
        &TrainOptions {
            threads: 1,
            resume: false,
        },
        &mut vqbet::train::Silent,
    )
    .unwrap_err();
    assert!(
        matches!(e, Error::Resume { .. }) && e.to_string().contains("already holds a run"),
        "{e}"
    );
    // Resuming with another config names the differing setting.
    let mut p = cfg.params().clone();
    p.phase2.lr = 0.5e-3;
    let other = p.check().unwrap();
    let e = train(
        &other,
        &demos(),
        &dir,
        &TrainOptions {
            threads: 1,
            resume: true,
        },
        &mut vqbet::train::Silent,
    )
    .unwrap_err();
    assert!(e.to_string().contains("lr"), "{e}");
    // Resuming on other demonstrations is refused.
    let e = train(
        &cfg,
        &toy_demonstrations(12, 30, 6),
        &dir,
        &TrainOptions {
            threads: 1,
            resume: true,
        },
        &mut vqbet::train::Silent,
    )
    .unwrap_err();
    assert!(e.to_string().contains("demonstrations differ"), "{e}");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn invalid_demonstrations_are_reported_before_anything_is_written() {
    let cfg = short_cfg();
    let dir = tmp("baddata");
    let mut d = demos();
    d.episode_ends.push(d.obs.len() + 5);
    let e = train(
        &cfg,
        &d,
        &dir,
        &TrainOptions::default(),
        &mut vqbet::train::Silent,
    )
    .unwrap_err();
    assert!(matches!(e, Error::Data(_)), "{e}");
    assert!(!dir.exists());
}
