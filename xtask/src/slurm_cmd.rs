//! `cargo xtask reproduce-table1 --slurm …`: write the SLURM job folder, submit it, optionally wait.
//!
//! Wiring only: the scripts, the plan and the queue polling are `eval::reproduce::slurm`.

use anyhow::{Context, Result, bail};
use std::path::{Path, PathBuf};
use std::time::Duration;

use eval::reproduce::config::ReproduceConfig;
use eval::reproduce::slurm::{self, Job, JobFolder, JobRecord, SlurmParams, System};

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
pub fn run(a: &SlurmArgs, cfg: &ReproduceConfig, root: &Path) -> Result<()> {
    let Some(shards) = a.shards else {
        bail!("--slurm needs --shards N (the number of array tasks)");
    };
    let tasks = a
        .tasks
        .as_deref()
        .map(slurm::parse_index_list)
        .transpose()
        .context("--tasks")?;
    // Shards split the tuning units (and the test rows that do not depend on tuning).
    let units = cfg.tuning_units().len();
    let p = SlurmParams {
        shards,
        tasks,
        partition: a.partition.clone(),
        time: a.time.clone(),
        cpus_per_task: a.cpus_per_task,
    }
    .check(units)?;
    std::fs::create_dir_all(root).with_context(|| format!("creating {}", root.display()))?;
    let root = root
        .canonicalize()
        .with_context(|| format!("--root {}", root.display()))?;
    let bin = match &a.bin {
        Some(b) => b
            .canonicalize()
            .with_context(|| format!("--bin {}", b.display()))?,
        None => std::env::current_exe().context("locating this binary")?,
    };
    let paths = cfg.paths(&root);
    let f = JobFolder::new(&paths, &root, shards, &cfg.preset);
    if let Some(t) = &p.tasks {
        slurm::check_resubmission(&f, &paths, t)?;
    }
    let with_prepare = p.tasks.is_none() && slurm::needs_prepare(&paths);
    // A resubmission keeps the first submission's binary unless --bin names another.
    let keep_bin = p.tasks.is_some() && a.bin.is_none();
    slurm::write_job_folder(&f, &p, cfg, &bin, keep_bin)?;

    if a.print_sbatch {
        for job in [Job::Prepare, Job::Shards, Job::Merge] {
            let path = f.script(job);
            let text = std::fs::read_to_string(&path)
                .with_context(|| format!("reading {}", path.display()))?;
            println!("# ---- {} ----\n{text}", path.display());
        }
        println!(
            "# ---- submit with ----\n{}",
            slurm::submit_commands(&f, &p, with_prepare)
        );
        return Ok(());
    }

    let sub = slurm::submit(&mut System, &f, &p, with_prepare)?;
    match &sub.prepare {
        Some(j) => eprintln!("slurm: prepare job {}", j.id),
        None => eprintln!("slurm: demonstrations and checkpoints cached, no prepare job"),
    }
    let array = p.tasks.as_ref().map_or(format!("0-{}", shards - 1), |t| {
        t.iter().map(usize::to_string).collect::<Vec<_>>().join(",")
    });
    eprintln!(
        "slurm: shards job array {} (tasks {array}), merge job {}; logs in {}",
        sub.shards.id,
        sub.merge.id,
        f.logs().display()
    );
    if !a.wait {
        eprintln!(
            "slurm: follow with `squeue -j {},{}`; the report lands in {}",
            sub.shards.id,
            sub.merge.id,
            paths.results.display()
        );
        return Ok(());
    }

    let mut last = String::new();
    let outcome = slurm::wait(
        &mut System,
        &sub,
        Duration::from_secs(a.poll_seconds.max(1)),
        &mut std::thread::sleep,
        &mut |q| {
            let line = slurm::summary(q, &sub);
            if line != last {
                eprintln!("slurm: {line}");
                last = line;
            }
        },
    )?;
    for r in outcome
        .prepare
        .iter()
        .chain(&outcome.shards)
        .chain(&outcome.merge)
    {
        eprintln!("slurm: {}", describe(r));
    }
    if outcome.success() {
        eprintln!(
            "slurm: done; report and tables in {}",
            paths.results.display()
        );
        return Ok(());
    }
    let failed = outcome.failed_tasks(shards, p.tasks.as_deref());
    if outcome.prepare.iter().any(|r| !r.completed()) {
        bail!(
            "the prepare job failed (log: {}): fix it and submit again",
            f.logs().join("prepare.out").display()
        );
    }
    if !failed.is_empty() {
        let list: Vec<String> = failed.iter().map(usize::to_string).collect();
        bail!(
            "shards {} did not complete (logs: {}/shard-<i>.out); resume them alone with the same command plus `--tasks {}`",
            list.join(","),
            f.logs().display(),
            list.join(",")
        );
    }
    bail!(
        "the merge job did not complete (log: {}); resubmit it with `sbatch {}`",
        f.logs().join("merge.out").display(),
        f.script(Job::Merge).display()
    )
}

fn describe(r: &JobRecord) -> String {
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
