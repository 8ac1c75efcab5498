//! `cargo xtask reproduce-table1 --slurm …`: write the SLURM job folder, submit it, optionally wait.
//!
//! Wiring only: the scripts, the plan and the queue polling are `eval::reproduce::slurm`.

use anyhow::{Context, Result, bail};
use std::path::{Path, PathBuf};
use std::time::Duration;

use eval::reproduce::config::ValidReproduceConfig;
use eval::reproduce::slurm::queue::System;
use eval::reproduce::slurm::submission::{SubmissionOutcome, SubmissionRequest, run_submission};
use eval::reproduce::slurm::{self, SlurmParams};

/// The `--slurm` flags of `reproduce-table1`.
#[derive(clap::Args)]
pub struct SlurmArgs {
    /// Run on SLURM: a prepare job (demonstrations + training, skipped when cached), a job array of
    /// --shards tasks after it (each a --shard of the tuning sweep and of the test rows that do not
    /// depend on tuning), and a merge job after the array that merges, selects, runs the tuned rows and
    /// writes the report (README: "Running on a cluster").
    #[arg(long, conflicts_with_all = ["shard", "force", "prepare_only", "cached_only", "print_config"])]
    pub slurm: bool,
    /// Array tasks (= sweep shards) of a --slurm run.
    #[arg(long, requires = "slurm")]
    shards: Option<usize>,
    /// Resubmit only these array indices (e.g. 3,7 or 0-4) of an earlier --slurm run with the same
    /// --shards, plus the merge job; each task resumes from its store.
    #[arg(long, requires = "slurm")]
    tasks: Option<String>,
    /// Partition of every job.
    #[arg(long, requires = "slurm")]
    partition: Option<String>,
    /// Time limit of every job, in sbatch's format (e.g. 4:00:00 or 1-00:00:00).
    #[arg(long, requires = "slurm")]
    time: Option<String>,
    /// CPUs of every job; each uses that many worker threads (results do not depend on it).
    #[arg(long, requires = "slurm", default_value_t = 1)]
    cpus_per_task: usize,
    /// Write the job folder, print its scripts and the sbatch commands, submit nothing.
    #[arg(long, requires = "slurm")]
    print_sbatch: bool,
    /// Wait for the jobs (polling squeue); exit non-zero unless the report was built.
    #[arg(long, requires = "slurm", conflicts_with = "print_sbatch")]
    wait: bool,
    /// Seconds between squeue polls with --wait.
    #[arg(long, requires = "wait", default_value_t = 10)]
    poll_seconds: u64,
    /// The binary the jobs run (default: this one); it is copied into the job folder (with --tasks, the
    /// first submission's copy is kept unless --bin is given).
    #[arg(long, requires = "slurm")]
    bin: Option<PathBuf>,
}

/// Runs `reproduce-table1 --slurm`.
/// `policy`: the LeRobot checkpoint folders (strong, weak) of `reproduce-table1 --policy`, which the jobs
/// decode instead of a trained VQ-BeT (`cfg` then names their results folder).
pub fn run(
    a: &SlurmArgs,
    cfg: &ValidReproduceConfig,
    root: &Path,
    policy: Option<[PathBuf; 2]>,
) -> Result<()> {
    let Some(shards) = a.shards else {
        bail!("--slurm needs --shards N (the number of array tasks)");
    };
    let tasks = a
        .tasks
        .as_deref()
        .map(slurm::parse_index_list)
        .transpose()?;
    let bin = match &a.bin {
        Some(b) => b.clone(),
        None => std::env::current_exe().context("locating this binary")?,
    };
    let req = SubmissionRequest {
        params: SlurmParams {
            shards,
            tasks,
            partition: a.partition.clone(),
            time: a.time.clone(),
            cpus_per_task: a.cpus_per_task,
        },
        bin,
        bin_given: a.bin.is_some(),
        print_only: a.print_sbatch,
        wait: a.wait.then(|| Duration::from_secs(a.poll_seconds.max(1))),
        policy,
    };
    let outcome = run_submission(
        cfg,
        root,
        &req,
        &mut System,
        &mut std::thread::sleep,
        &mut |line| eprintln!("{line}"),
    )?;
    if let SubmissionOutcome::Printed { scripts, commands } = outcome {
        for (path, text) in scripts {
            println!("# ---- {} ----\n{text}", path.display());
        }
        println!("# ---- submit with ----\n{commands}");
    }
    Ok(())
}
