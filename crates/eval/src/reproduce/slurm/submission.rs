//! The whole `reproduce-table1 --slurm` flow: check the flags, write the job folder, submit (or only
//! print the scripts and commands), optionally wait for the jobs, and say which tasks to resume when
//! some fail.

use std::path::{Path, PathBuf};
use std::time::Duration;

use crate::error::{EvalError, Result};
use crate::reproduce::config::ValidReproduceConfig;
use crate::reproduce::slurm::SlurmParams;
use crate::reproduce::slurm::queue::{JobRecord, Runner, Submitted, submit, summary, wait};
use crate::reproduce::slurm::scripts::{
    Job, JobFolder, check_resubmission, needs_prepare, submit_commands, write_job_folder,
};

/// What the user asks of a submission (the `--slurm` flags).
#[derive(Clone, Debug, PartialEq)]
pub struct SubmissionRequest {
    /// Shards, resubmitted tasks, partition, time limit, CPUs per task.
    pub params: SlurmParams,
    /// The binary the jobs run (copied into the job folder).
    pub bin: PathBuf,
    /// Whether `bin` was named by the user: a resubmission (`tasks`) keeps the first submission's copy
    /// otherwise.
    pub bin_given: bool,
    /// Write the job folder and return the scripts and commands, submit nothing.
    pub print_only: bool,
    /// Wait for the jobs, polling the queue at this interval.
    pub wait: Option<Duration>,
    /// LeRobot checkpoint folders (strong, weak) the jobs decode instead of training a VQ-BeT: no
    /// prepare job, and `cfg` names the results folder of those checkpoints.
    pub policy: Option<[PathBuf; 2]>,
}

/// How a submission ended (failures are errors that say what to resubmit).
#[derive(Clone, Debug, PartialEq)]
pub enum SubmissionOutcome {
    /// `print_only`: the scripts (path, text) and the commands that would submit them.
    Printed {
        /// Each script's path and text.
        scripts: Vec<(PathBuf, String)>,
        /// The `sbatch` lines, in order.
        commands: String,
    },
    /// Submitted; not waited for.
    Submitted(Submitted),
    /// Submitted and waited for: every job completed, the report is built.
    Finished(Submitted),
}

/// Runs the submission `req` of `cfg` under `root` through `runner` (real SLURM: `queue::System`),
/// sleeping with `sleep` between polls and telling the user what happens through `say`. Errors name
/// the flag at fault, or, after waiting, the jobs that failed and how to resume them.
pub fn run_submission(
    cfg: &ValidReproduceConfig,
    root: &Path,
    req: &SubmissionRequest,
    runner: &mut dyn Runner,
    sleep: &mut dyn FnMut(Duration),
    say: &mut dyn FnMut(&str),
) -> Result<SubmissionOutcome> {
    // Shards split the tuning units (and the test rows that do not depend on tuning).
    let p = req.params.clone().check(cfg.tuning_units().len())?;
    std::fs::create_dir_all(root).map_err(|e| EvalError::io(root, e))?;
    let root = root
        .canonicalize()
        .map_err(|e| EvalError::invalid("--root", format!("{}: {e}", root.display())))?;
    let bin = req
        .bin
        .canonicalize()
        .map_err(|e| EvalError::invalid("--bin", format!("{}: {e}", req.bin.display())))?;
    let paths = cfg.paths(&root);
    let mut f = JobFolder::new(&paths, &root, p.shards, &cfg.preset);
    if let Some([s, w]) = &req.policy {
        let abs = |d: &Path, flag: &str| {
            d.canonicalize()
                .map_err(|e| EvalError::invalid(flag, format!("{}: {e}", d.display())))
        };
        f.policy = Some([abs(s, "--policy")?, abs(w, "--weak")?]);
    }
    if let Some(t) = &p.tasks {
        check_resubmission(&f, &paths, t)?;
    }
    // A caller's policy needs neither demonstrations nor training.
    let with_prepare = p.tasks.is_none() && f.policy.is_none() && needs_prepare(&paths);
    let keep_bin = p.tasks.is_some() && !req.bin_given;
    write_job_folder(&f, &p, cfg, &bin, keep_bin)?;
    if req.print_only {
        let mut scripts = Vec::new();
        for job in [Job::Prepare, Job::Shards, Job::Merge] {
            let path = f.script(job);
            let text = std::fs::read_to_string(&path).map_err(|e| EvalError::io(&path, e))?;
            scripts.push((path, text));
        }
        return Ok(SubmissionOutcome::Printed {
            scripts,
            commands: submit_commands(&f, &p, with_prepare),
        });
    }

    let sub = submit(runner, &f, &p, with_prepare)?;
    match &sub.prepare {
        Some(j) => say(&format!("slurm: prepare job {}", j.id)),
        None => say("slurm: demonstrations and checkpoints cached, no prepare job"),
    }
    let array = p.tasks.as_ref().map_or(format!("0-{}", p.shards - 1), |t| {
        t.iter().map(usize::to_string).collect::<Vec<_>>().join(",")
    });
    say(&format!(
        "slurm: shards job array {} (tasks {array}), merge job {}; logs in {}",
        sub.shards.id,
        sub.merge.id,
        f.logs().display()
    ));
    let Some(interval) = req.wait else {
        say(&format!(
            "slurm: follow with `squeue -j {},{}`; the report lands in {}",
            sub.shards.id,
            sub.merge.id,
            paths.results.display()
        ));
        return Ok(SubmissionOutcome::Submitted(sub));
    };

    let mut last = String::new();
    let outcome = wait(runner, &sub, interval, sleep, &mut |q| {
        let line = summary(q, &sub);
        if line != last {
            say(&format!("slurm: {line}"));
            last = line;
        }
    })?;
    for r in outcome
        .prepare
        .iter()
        .chain(&outcome.shards)
        .chain(&outcome.merge)
    {
        say(&format!("slurm: {}", describe(r)));
    }
    if outcome.success() {
        say(&format!(
            "slurm: done; report and tables in {}",
            paths.results.display()
        ));
        return Ok(SubmissionOutcome::Finished(sub));
    }
    let failed = outcome.failed_tasks(p.shards, p.tasks.as_deref());
    let msg = if outcome.prepare.iter().any(|r| !r.completed()) {
        format!(
            "the prepare job failed (log: {}): fix it and submit again",
            f.logs().join("prepare.out").display()
        )
    } else if !failed.is_empty() {
        let list: Vec<String> = failed.iter().map(usize::to_string).collect();
        format!(
            "shards {} did not complete (logs: {}/shard-<i>.out); resume them alone with the same command plus `--tasks {}`",
            list.join(","),
            f.logs().display(),
            list.join(",")
        )
    } else {
        format!(
            "the merge job did not complete (log: {}); resubmit it with `sbatch {}`",
            f.logs().join("merge.out").display(),
            f.script(Job::Merge).display()
        )
    };
    Err(EvalError::Slurm(msg))
}

/// One line on a finished job: name, array task, id, state, exit code and reason.
pub fn describe(r: &JobRecord) -> String {
    let task = r
        .array_task_id
        .as_deref()
        .map_or(String::new(), |t| format!("[{t}]"));
    format!(
        "{}{task} (job {}) {} exit {}{}",
        r.name,
        r.job_id,
        r.state,
        r.exit_code,
        if r.reason == "None" || r.reason.is_empty() {
            String::new()
        } else {
            format!(" ({})", r.reason)
        }
    )
}
