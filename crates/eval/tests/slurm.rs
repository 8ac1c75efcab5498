//! `eval::reproduce::slurm` without SLURM: flag checks, sbatch scripts, the submission plan through a fake runner,
//! and parsing real `squeue` / `scontrol show job -o` answers.

use std::collections::VecDeque;
use std::path::{Path, PathBuf};
use std::time::Duration;

use eval::reproduce::config::{ReproduceConfig, ValidReproduceConfig};
use eval::reproduce::slurm::queue::{self, JobId, Output, QueueEntry, Runner, Submitted};
use eval::reproduce::slurm::scripts::{self, Job, JobFolder};
use eval::reproduce::slurm::submission::{SubmissionOutcome, SubmissionRequest, run_submission};
use eval::reproduce::slurm::{self, SlurmParams, ValidSlurmParams};

fn params() -> SlurmParams {
    SlurmParams {
        shards: 3,
        tasks: None,
        partition: None,
        time: None,
        cpus_per_task: 2,
    }
}

fn folder(root: &Path, shards: usize) -> (ValidReproduceConfig, JobFolder) {
    let cfg = ReproduceConfig::preset("smoke").unwrap().check().unwrap();
    let paths = cfg.paths(root);
    let f = JobFolder::new(&paths, root, shards, &cfg.preset);
    (cfg, f)
}

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("eval-slurm-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// Answers each command from a queue of replies and records the calls.
#[derive(Default)]
struct Fake {
    calls: Vec<(String, Vec<String>)>,
    replies: VecDeque<(&'static str, Output)>,
}

impl Fake {
    fn reply(&mut self, program: &'static str, success: bool, stdout: &str, stderr: &str) {
        self.replies.push_back((
            program,
            Output {
                success,
                stdout: stdout.into(),
                stderr: stderr.into(),
            },
        ));
    }
}

impl Runner for Fake {
    fn run(&mut self, program: &str, args: &[String]) -> eval::Result<Output> {
        self.calls.push((program.to_string(), args.to_vec()));
        let (want, out) = self
            .replies
            .pop_front()
            .unwrap_or_else(|| panic!("unexpected call {program} {args:?}"));
        assert_eq!(program, want, "call {args:?}");
        Ok(out)
    }
}

#[test]
fn bad_flags_are_named() {
    let err = |p: SlurmParams| p.check(72).unwrap_err().to_string();
    assert!(
        err(SlurmParams {
            shards: 0,
            ..params()
        })
        .contains("--shards")
    );
    let e = err(SlurmParams {
        shards: 73,
        ..params()
    });
    assert!(e.contains("--shards: 73") && e.contains("72 units"), "{e}");
    let e = err(SlurmParams {
        tasks: Some(vec![1, 3]),
        ..params()
    });
    assert!(e.contains("--tasks: 3"), "{e}");
    let e = err(SlurmParams {
        partition: Some("gpu; rm -rf".into()),
        ..params()
    });
    assert!(e.contains("--partition"), "{e}");
    for bad in ["", "1:2:3:4", "ten", "1-", "-5", "1:x"] {
        let e = err(SlurmParams {
            time: Some(bad.into()),
            ..params()
        });
        assert!(e.contains("--time"), "{bad:?}: {e}");
    }
    for good in [
        "30",
        "10:00",
        "4:00:00",
        "1-12",
        "1-12:30",
        "2-00:00:00",
        "UNLIMITED",
    ] {
        SlurmParams {
            time: Some(good.into()),
            ..params()
        }
        .check(72)
        .unwrap_or_else(|e| panic!("{good}: {e}"));
    }
    assert!(
        err(SlurmParams {
            cpus_per_task: 0,
            ..params()
        })
        .contains("--cpus-per-task")
    );
    let v = SlurmParams {
        tasks: Some(vec![2, 0, 2]),
        ..params()
    }
    .check(72)
    .unwrap();
    assert_eq!(
        v.tasks.as_deref(),
        Some(&[0, 2][..]),
        "sorted, deduplicated"
    );
}

#[test]
fn index_lists_follow_sbatch() {
    assert_eq!(slurm::parse_index_list("3").unwrap(), vec![3]);
    assert_eq!(
        slurm::parse_index_list("5,0-2,1").unwrap(),
        vec![0, 1, 2, 5]
    );
    assert_eq!(
        slurm::parse_index_list("[0-3]%2").unwrap(),
        vec![0, 1, 2, 3]
    );
    assert!(slurm::parse_index_list("3-1").is_err());
    assert!(slurm::parse_index_list("a").is_err());
    assert!(slurm::parse_index_list("").is_err());
}

#[test]
fn scripts_run_the_frozen_binary_on_the_right_shards() {
    let root = Path::new("/cluster/tvbid");
    let (cfg, f) = folder(root, 3);
    let results = cfg.paths(root).results;
    let p = SlurmParams {
        partition: Some("long".into()),
        time: Some("4:00:00".into()),
        ..params()
    }
    .check(72)
    .unwrap();
    let bin = results.join("slurm/xtask");
    let bin = bin.to_str().unwrap();
    let cfg_file = results.join("slurm/config.toml");
    let common = format!(
        "--config {} --root /cluster/tvbid",
        cfg_file.to_str().unwrap()
    );

    let prepare = scripts::render(Job::Prepare, &f, &p).unwrap();
    assert!(prepare.starts_with("#!/bin/bash\n"));
    assert!(prepare.contains(&format!(
        "exec {bin} reproduce-table1 {common} --prepare-only --threads \"${{SLURM_CPUS_PER_TASK:-1}}\""
    )));
    for line in [
        "#SBATCH --job-name=tvbid-smoke-prepare",
        "#SBATCH --cpus-per-task=2",
        "#SBATCH --time=4:00:00",
        "#SBATCH --partition=long",
        "#SBATCH --chdir=/cluster/tvbid",
        "#SBATCH --kill-on-invalid-dep=yes",
    ] {
        assert!(prepare.contains(line), "{line} missing:\n{prepare}");
    }
    assert!(!prepare.contains("--array"));

    let shards = scripts::render(Job::Shards, &f, &p).unwrap();
    assert!(shards.contains("#SBATCH --array=0-2\n"), "{shards}");
    assert!(shards.contains(&format!(
        "#SBATCH --output={}/shard-%a.out",
        results.join("slurm/logs").display()
    )));
    assert!(shards.contains("--cached-only"));
    assert!(shards.contains("--shard \"${SLURM_ARRAY_TASK_ID}/3\""));

    let merge = scripts::render(Job::Merge, &f, &p).unwrap();
    // One merge per stage, tuning first, then the unsharded run (selection, tuned rows, report).
    let mut at = 0;
    for stage in ["tuning", "test"] {
        let stores: Vec<String> = (0..3)
            .map(|i| {
                results
                    .join(format!("{stage}-shard{i}of3.jsonl"))
                    .display()
                    .to_string()
            })
            .collect();
        let merge_line = format!(
            "{bin} merge --out {} \\\n  {} \\\n  {} \\\n  {}\n",
            results.join(format!("{stage}.jsonl")).display(),
            stores[0],
            stores[1],
            stores[2]
        );
        let pos = merge.find(&merge_line).unwrap_or_else(|| panic!("{merge}"));
        assert!(pos >= at, "tuning is merged before test:\n{merge}");
        at = pos;
    }
    assert!(merge.ends_with(&format!(
        "exec {bin} reproduce-table1 {common} --cached-only --threads \"${{SLURM_CPUS_PER_TASK:-1}}\"\n"
    )));

    // Without --time/--partition the site's defaults apply.
    let plain = scripts::render(Job::Merge, &f, &params().check(72).unwrap()).unwrap();
    assert!(!plain.contains("--time") && !plain.contains("--partition"));
}

#[test]
fn paths_the_scripts_cannot_hold_are_refused() {
    let p = params().check(72).unwrap();
    for root in ["/cluster/my runs", "/cluster/100%", "relative/root"] {
        let (_, f) = folder(Path::new(root), 3);
        let e = scripts::render(Job::Shards, &f, &p)
            .unwrap_err()
            .to_string();
        assert!(e.contains(root), "{root}: {e}");
    }
}

#[test]
fn submission_chains_prepare_shards_and_merge() {
    let (_, f) = folder(Path::new("/r"), 3);
    let p = params().check(72).unwrap();
    let mut r = Fake::default();
    r.reply("sbatch", true, "11\n", "");
    r.reply("sbatch", true, "12\n", "");
    r.reply("sbatch", true, "13;cl\n", "");
    let sub = queue::submit(&mut r, &f, &p, true).unwrap();
    assert_eq!(sub.prepare.as_ref().unwrap().id, "11");
    assert_eq!(sub.shards.id, "12");
    assert_eq!(sub.merge.cluster.as_deref(), Some("cl"));
    let script = |j| f.script(j).display().to_string();
    assert_eq!(
        r.calls[0].1,
        vec!["--parsable".into(), script(Job::Prepare)]
    );
    assert_eq!(
        r.calls[1].1,
        vec![
            "--parsable".to_string(),
            "--dependency=afterok:11".into(),
            script(Job::Shards)
        ]
    );
    assert_eq!(
        r.calls[2].1,
        vec![
            "--parsable".to_string(),
            "--dependency=afterok:12".into(),
            script(Job::Merge)
        ]
    );

    // A resubmission: no prepare job, only the named array indices.
    let p = SlurmParams {
        tasks: Some(vec![1, 2]),
        ..params()
    }
    .check(72)
    .unwrap();
    let mut r = Fake::default();
    r.reply("sbatch", true, "20\n", "");
    r.reply("sbatch", true, "21\n", "");
    let sub = queue::submit(&mut r, &f, &p, false).unwrap();
    assert!(sub.prepare.is_none());
    assert_eq!(
        r.calls[0].1,
        vec![
            "--parsable".to_string(),
            "--array=1,2".into(),
            script(Job::Shards)
        ]
    );
    assert_eq!(r.calls[1].1[1], "--dependency=afterok:20");
}

#[test]
fn a_failed_sbatch_cancels_what_was_submitted() {
    let (_, f) = folder(Path::new("/r"), 3);
    let p = params().check(72).unwrap();
    let mut r = Fake::default();
    r.reply("sbatch", true, "11\n", "");
    r.reply(
        "sbatch",
        false,
        "",
        "sbatch: error: Batch job submission failed: Invalid partition name specified",
    );
    r.reply("scancel", true, "", "");
    let e = queue::submit(&mut r, &f, &p, true).unwrap_err().to_string();
    assert!(
        e.contains("Invalid partition") && e.contains("cancelled") && e.contains("11"),
        "{e}"
    );
    assert_eq!(r.calls[2], ("scancel".to_string(), vec!["11".to_string()]));
}

#[test]
fn parsable_output() {
    assert_eq!(
        queue::parse_parsable("4242\n").unwrap(),
        JobId {
            id: "4242".into(),
            cluster: None
        }
    );
    assert_eq!(
        queue::parse_parsable("7;alpha").unwrap().cluster.as_deref(),
        Some("alpha")
    );
    for bad in ["", "Submitted batch job 12", "12a"] {
        assert!(queue::parse_parsable(bad).is_err(), "{bad:?}");
    }
}

// Captured from slurm 22.05.8 (Debian 12) on the one-node cluster of scripts/slurm_selftest.sh: a 3-task
// array (task 1 exits 3) and a job `--dependency=afterok` on it (`--kill-on-invalid-dep=yes`);
// `scontrol show job -o <id>` lines cut after the fields we read.
const SQUEUE: &str = "1_[0-2]|PENDING|None\n2|PENDING|Dependency\n";
const SQUEUE_RUNNING: &str = "1_2|PENDING|Resources\n1_0|RUNNING|None\n1_1|RUNNING|None\n";
const SCONTROL_ARRAY: &str = "\
JobId=1 ArrayJobId=1 ArrayTaskId=2 JobName=a.sh UserId=root(0) GroupId=root(0) MCS_label=N/A JobState=COMPLETED Reason=None Dependency=(null) Requeue=1 Restarts=0 BatchFlag=1 Reboot=0 ExitCode=0:0 RunTime=00:00:02 AllocNode:Sid=localhost:10885 CPUs/Task=1 ReqB:S:C:T=0:0:*:*
JobId=4 ArrayJobId=1 ArrayTaskId=1 JobName=a.sh UserId=root(0) GroupId=root(0) MCS_label=N/A JobState=FAILED Reason=NonZeroExitCode Dependency=(null) Requeue=1 Restarts=0 BatchFlag=1 Reboot=0 ExitCode=3:0 RunTime=00:00:02
JobId=3 ArrayJobId=1 ArrayTaskId=0 JobName=a.sh UserId=root(0) GroupId=root(0) MCS_label=N/A JobState=COMPLETED Reason=None Dependency=(null) Requeue=1 Restarts=0 BatchFlag=1 Reboot=0 ExitCode=0:0 RunTime=00:00:02
";
const SCONTROL_MERGE: &str = "JobId=2 JobName=wrap UserId=root(0) JobState=CANCELLED Reason=DependencyNeverSatisfied Dependency=afterok:1_*(failed) Requeue=1 ExitCode=0:0 KillOInInvalidDependent=Yes\n";

#[test]
fn queue_answers_parse() {
    let q = queue::parse_squeue(SQUEUE);
    assert_eq!(q.len(), 2);
    assert_eq!(q[0].base_id(), "1");
    assert_eq!(q[1].reason, "Dependency");
    assert!(queue::parse_squeue("CLUSTER: alpha\n").is_empty());

    let recs = queue::parse_scontrol(SCONTROL_ARRAY);
    assert_eq!(recs.len(), 3);
    assert_eq!(recs[1].job_id, "4");
    assert_eq!(recs[1].array_task_id.as_deref(), Some("1"));
    assert_eq!(recs[1].state, "FAILED");
    assert_eq!(recs[1].exit_code, "3:0");
    assert!(recs[0].completed() && !recs[1].completed());
    let m = queue::parse_scontrol(SCONTROL_MERGE);
    assert_eq!(m[0].reason, "DependencyNeverSatisfied");
    assert_eq!(m[0].tasks(), Vec::<usize>::new());
}

fn submitted() -> Submitted {
    let id = |s: &str| JobId {
        id: s.into(),
        cluster: None,
    };
    Submitted {
        prepare: None,
        shards: id("1"),
        merge: id("2"),
    }
}

#[test]
fn waiting_reports_the_failed_shard() {
    let sub = submitted();
    let mut r = Fake::default();
    r.reply("squeue", true, SQUEUE, "");
    r.reply(
        "squeue",
        false,
        "",
        "slurm_load_jobs error: Socket timed out",
    );
    r.reply("squeue", true, SQUEUE_RUNNING, "");
    r.reply("squeue", true, "", "");
    r.reply("scontrol", true, SCONTROL_ARRAY, "");
    r.reply("scontrol", true, SCONTROL_MERGE, "");
    let (mut sleeps, mut seen) = (0, Vec::new());
    let out = queue::wait(
        &mut r,
        &sub,
        Duration::from_secs(1),
        &mut |_| sleeps += 1,
        &mut |q: &[QueueEntry]| seen.push(queue::summary(q, &sub)),
    )
    .unwrap();
    assert_eq!(sleeps, 3, "one sleep between polls, the timeout retried");
    assert_eq!(
        seen,
        vec![
            "shards: 3 pending · merge PENDING (Dependency)",
            "shards: 1 pending, 2 running · merge done",
            "shards: done · merge done",
        ]
    );
    assert!(!out.success());
    assert_eq!(out.failed_tasks(3, None), vec![1]);
    assert_eq!(out.failed_tasks(3, Some(&[0, 2])), Vec::<usize>::new());
    assert_eq!(
        r.calls[0].1,
        vec!["--noheader", "--jobs=1,2", "--format=%i|%T|%r"]
    );
    assert_eq!(r.calls[4].1, vec!["show", "job", "-o", "1"]);
}

#[test]
fn waiting_ends_on_a_dependency_never_satisfied_and_survives_forgotten_jobs() {
    let sub = submitted();
    let mut r = Fake::default();
    r.reply("squeue", true, "2|PENDING|DependencyNeverSatisfied\n", "");
    r.reply(
        "scontrol",
        false,
        "",
        "slurm_load_jobs error: Invalid job id specified",
    );
    r.reply("scontrol", true, SCONTROL_MERGE, "");
    let out = queue::wait(&mut r, &sub, Duration::ZERO, &mut |_| {}, &mut |_| {}).unwrap();
    assert!(out.shards.is_empty());
    assert!(!out.success());
    assert_eq!(out.failed_tasks(2, None), vec![0, 1]);

    // squeue failing more than a handful of times in a row is an error, not an endless loop.
    let mut r = Fake::default();
    for _ in 0..6 {
        r.reply(
            "squeue",
            false,
            "",
            "slurm_load_jobs error: Unable to contact slurm controller",
        );
    }
    let e = queue::wait(&mut r, &sub, Duration::ZERO, &mut |_| {}, &mut |_| {})
        .unwrap_err()
        .to_string();
    assert!(e.contains("Unable to contact"), "{e}");
}

#[test]
fn the_job_folder_is_written_and_resubmissions_are_checked() {
    let root = tmp("folder");
    let (cfg, f) = folder(&root, 3);
    let paths = cfg.paths(&root);
    let p: ValidSlurmParams = params().check(72).unwrap();
    let fake_bin = root.join("fake-xtask");
    std::fs::write(&fake_bin, b"v1").unwrap();
    scripts::write_job_folder(&f, &p, &cfg, &fake_bin, false).unwrap();
    assert_eq!(std::fs::read(&f.bin).unwrap(), b"v1");
    let snap = std::fs::read_to_string(&f.config).unwrap();
    assert_eq!(
        ReproduceConfig::from_toml_str(&snap).unwrap(),
        *cfg.config()
    );
    for j in [Job::Prepare, Job::Shards, Job::Merge] {
        assert_eq!(
            std::fs::read_to_string(f.script(j)).unwrap(),
            scripts::render(j, &f, &p).unwrap()
        );
    }
    assert!(f.logs().is_dir());

    // A resubmission keeps the first submission's binary.
    std::fs::write(&fake_bin, b"v2").unwrap();
    scripts::write_job_folder(&f, &p, &cfg, &fake_bin, true).unwrap();
    assert_eq!(std::fs::read(&f.bin).unwrap(), b"v1");

    assert!(scripts::needs_prepare(&paths));
    let e = scripts::check_resubmission(&f, &paths, &[1])
        .unwrap_err()
        .to_string();
    assert!(e.contains("without --tasks"), "{e}");
    std::fs::create_dir_all(&paths.dataset).unwrap();
    std::fs::create_dir_all(&paths.run_dir).unwrap();
    std::fs::write(paths.strong(), b"").unwrap();
    std::fs::write(paths.weak(), b"").unwrap();
    assert!(!scripts::needs_prepare(&paths));
    std::fs::write(&f.shard_stores[0][0], b"").unwrap();
    let e = scripts::check_resubmission(&f, &paths, &[1])
        .unwrap_err()
        .to_string();
    assert!(e.contains("shards 0,2 of 3"), "{e}");
    // A shard needs both its stores (tuning and test).
    std::fs::write(&f.shard_stores[1][0], b"").unwrap();
    let e = scripts::check_resubmission(&f, &paths, &[1])
        .unwrap_err()
        .to_string();
    assert!(e.contains("shards 2 of 3"), "{e}");
    scripts::check_resubmission(&f, &paths, &[1, 2]).unwrap();
    std::fs::remove_dir_all(&root).unwrap();
}

#[test]
fn printed_commands_match_what_is_submitted() {
    let (_, f) = folder(Path::new("/r"), 3);
    let p = params().check(72).unwrap();
    let text = scripts::submit_commands(&f, &p, true);
    let lines: Vec<&str> = text.lines().collect();
    assert_eq!(lines.len(), 3);
    assert_eq!(
        lines[1],
        format!(
            "shards=$(sbatch --parsable --dependency=afterok:${{prepare%%;*}} {})",
            f.script(Job::Shards).display()
        )
    );
    assert!(!scripts::submit_commands(&f, &p, false).contains("prepare"));
}

#[test]
fn the_submission_flow_writes_submits_waits_and_names_the_tasks_to_resume() {
    let root = tmp("flow");
    let cfg = ReproduceConfig::preset("smoke").unwrap().check().unwrap();
    let bin = root.join("fake-xtask");
    std::fs::write(&bin, b"v1").unwrap();
    let mut req = SubmissionRequest {
        params: params(),
        bin,
        bin_given: false,
        print_only: true,
        wait: None,
        policy: None,
    };
    let mut said = Vec::new();
    let out = run_submission(
        &cfg,
        &root,
        &req,
        &mut Fake::default(),
        &mut |_| {},
        &mut |l| said.push(l.to_string()),
    )
    .unwrap();
    let SubmissionOutcome::Printed { scripts, commands } = out else {
        panic!("{out:?}")
    };
    assert_eq!(scripts.len(), 3);
    // Nothing is cached under the new root: the prepare job comes first.
    assert!(commands.starts_with("prepare=$(sbatch"), "{commands}");
    assert!(said.is_empty(), "printing submits nothing: {said:?}");

    // Submitted and waited for: task 1 fails, the merge is cancelled.
    req.print_only = false;
    req.wait = Some(Duration::ZERO);
    let mut r = Fake::default();
    for id in ["11", "1", "2"] {
        r.reply("sbatch", true, &format!("{id}\n"), "");
    }
    r.reply("squeue", true, "", "");
    r.reply(
        "scontrol",
        false,
        "",
        "slurm_load_jobs error: Invalid job id specified",
    );
    r.reply("scontrol", true, SCONTROL_ARRAY, "");
    r.reply("scontrol", true, SCONTROL_MERGE, "");
    let e = run_submission(&cfg, &root, &req, &mut r, &mut |_| {}, &mut |l| {
        said.push(l.to_string())
    })
    .unwrap_err()
    .to_string();
    assert!(
        e.contains("shards 1 did not complete") && e.contains("--tasks 1"),
        "{e}"
    );
    assert_eq!(said[0], "slurm: prepare job 11");
    assert!(
        said.iter().any(|l| l.contains("FAILED exit 3:0")),
        "{said:?}"
    );
    std::fs::remove_dir_all(&root).unwrap();
}
