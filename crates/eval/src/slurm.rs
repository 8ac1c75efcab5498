//! The reproduction as SLURM jobs: sbatch scripts, the submission plan, and watching the queue.
//!
//! A run is three jobs that share the filesystem under the reproduction's root:
//!
//! 1. **prepare** (skipped when cached): demonstrations and training, once
//!    (`reproduce-table1 --prepare-only`);
//! 2. **shards**, a job array of `n` tasks, `afterok` on prepare: task `i` runs the sweep's shard `i/n`
//!    into its own store, reusing the cached demonstrations and checkpoints (`--cached-only`, so tasks
//!    never race to make them);
//! 3. **merge**, `afterok` on the whole array: merges the shard stores into the one-process store and
//!    builds the report from it (`merge`, then `reproduce-table1`).
//!
//! Units are keyed and seeded by (config, seed, episode block), never by shard, so the merged store (and
//! everything built from it) is bit-identical to a one-machine run. A failed task resumes from its store
//! when resubmitted alone. Jobs run a frozen copy of the binary and a snapshot of the configuration
//! written into the job folder `<results>/slurm/`, so rebuilding or editing a file while jobs wait in
//! the queue changes nothing.
//!
//! Everything here but [`System`] is pure or goes through a [`Runner`], so it is tested without SLURM.
//!
//! ```
//! use eval::slurm::{parse_index_list, parse_parsable};
//! assert_eq!(parse_index_list("0-2,5").unwrap(), vec![0, 1, 2, 5]);
//! assert_eq!(parse_parsable("4242;cluster-a\n").unwrap().id, "4242");
//! ```

use std::path::{Path, PathBuf};
use std::time::Duration;

use crate::error::{EvalError, Result};
use crate::grid::Shard;
use crate::pipeline::{Paths, ReproduceConfig};

/// What the user asks of the submission (CLI flags), before [`SlurmParams::check`].
#[derive(Clone, Debug, PartialEq)]
pub struct SlurmParams {
    /// Number of shards = array tasks.
    pub shards: usize,
    /// Resubmit only these array indices (and the merge job) of an earlier submission.
    pub tasks: Option<Vec<usize>>,
    /// `--partition` of every job (a comma-separated list is allowed, as in sbatch).
    pub partition: Option<String>,
    /// `--time` of every job, in sbatch's format (`minutes`, `HH:MM:SS`, `D-HH:MM`, …).
    pub time: Option<String>,
    /// `--cpus-per-task` of every job; the jobs use that many worker threads.
    pub cpus_per_task: usize,
}

/// Checked [`SlurmParams`].
#[derive(Clone, Debug, PartialEq)]
pub struct ValidSlurmParams(SlurmParams);

impl std::ops::Deref for ValidSlurmParams {
    type Target = SlurmParams;
    fn deref(&self) -> &SlurmParams {
        &self.0
    }
}

impl SlurmParams {
    /// Checks the flags against a sweep of `units` units of work; errors name the flag.
    pub fn check(mut self, units: usize) -> Result<ValidSlurmParams> {
        let bad = |m: String| Err(EvalError::Config(m));
        if self.shards == 0 {
            return bad("--shards must be >= 1".into());
        }
        if self.shards > units {
            return bad(format!(
                "--shards {} exceeds the sweep's {units} units of work (a task would have nothing to do)",
                self.shards
            ));
        }
        if let Some(tasks) = &mut self.tasks {
            tasks.sort_unstable();
            tasks.dedup();
            if tasks.is_empty() {
                return bad("--tasks is empty".into());
            }
            if let Some(t) = tasks.iter().find(|&&t| t >= self.shards) {
                return bad(format!(
                    "--tasks {t} is not an index of {} shards (0..{})",
                    self.shards,
                    self.shards - 1
                ));
            }
        }
        if let Some(p) = &self.partition {
            let ok = !p.is_empty()
                && p.chars()
                    .all(|c| c.is_ascii_alphanumeric() || "_.,-".contains(c));
            if !ok {
                return bad(format!(
                    "--partition {p:?}: expected a partition name (letters, digits, _ . - and , between names)"
                ));
            }
        }
        if let Some(t) = &self.time {
            if !valid_time(t) {
                return bad(format!(
                    "--time {t:?}: expected sbatch's format: minutes, MM:SS, HH:MM:SS, D-HH, D-HH:MM, D-HH:MM:SS or UNLIMITED"
                ));
            }
        }
        if self.cpus_per_task == 0 {
            return bad("--cpus-per-task must be >= 1".into());
        }
        Ok(ValidSlurmParams(self))
    }
}

/// Whether `t` is a time limit sbatch accepts.
fn valid_time(t: &str) -> bool {
    let num = |s: &str| !s.is_empty() && s.len() <= 6 && s.bytes().all(|b| b.is_ascii_digit());
    if matches!(t, "UNLIMITED" | "INFINITE") {
        return true;
    }
    let (days, rest) = match t.split_once('-') {
        Some((d, r)) => (Some(d), r),
        None => (None, t),
    };
    if days.is_some_and(|d| !num(d)) {
        return false;
    }
    let parts: Vec<&str> = rest.split(':').collect();
    if !parts.iter().all(|p| num(p)) {
        return false;
    }
    // Without days: minutes | MM:SS | HH:MM:SS. With days: D-HH | D-HH:MM | D-HH:MM:SS.
    (1..=3).contains(&parts.len())
}

/// Parses an array index list as sbatch writes it: `3`, `0-4`, `1,3-5`, `[0-31]`, `0-31%4`.
pub fn parse_index_list(s: &str) -> Result<Vec<usize>> {
    let err = |m: &str| EvalError::Config(format!("index list {s:?}: {m}"));
    let body = s.trim().trim_start_matches('[').trim_end_matches(']');
    let body = body.split('%').next().unwrap_or("");
    let mut out = Vec::new();
    for part in body.split(',') {
        let num = |x: &str| x.trim().parse::<usize>().map_err(|_| err("not a number"));
        match part.split_once('-') {
            Some((a, b)) => {
                let (a, b) = (num(a)?, num(b)?);
                if a > b {
                    return Err(err("a range runs backwards"));
                }
                out.extend(a..=b);
            }
            None => out.push(num(part)?),
        }
    }
    out.sort_unstable();
    out.dedup();
    Ok(out)
}

/// The three jobs of a run.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Job {
    /// Demonstrations and training.
    Prepare,
    /// The sweep's shards, one array task each.
    Shards,
    /// Merge the shard stores, build the report.
    Merge,
}

impl Job {
    /// The script's and log's stem.
    pub fn name(self) -> &'static str {
        match self {
            Self::Prepare => "prepare",
            Self::Shards => "shards",
            Self::Merge => "merge",
        }
    }
}

/// The job folder `<results>/slurm/` and every absolute path the scripts name.
#[derive(Clone, Debug, PartialEq)]
pub struct JobFolder {
    /// The folder itself.
    pub dir: PathBuf,
    /// The frozen binary the jobs run.
    pub bin: PathBuf,
    /// The configuration snapshot the jobs read (`--config`).
    pub config: PathBuf,
    /// The reproduction's root (`--root`): data/, runs/ and results/.
    pub root: PathBuf,
    /// The merged store (the one a one-process run writes).
    pub store: PathBuf,
    /// The shard stores, index i at position i.
    pub shard_stores: Vec<PathBuf>,
    /// Job name prefix, e.g. `tvbid-paper`.
    pub job_name: String,
}

impl JobFolder {
    /// The folder of `paths` (made under the absolute `root`) for `shards` shards of preset `preset`.
    pub fn new(paths: &Paths, root: &Path, shards: usize, preset: &str) -> Self {
        let dir = paths.results.join("slurm");
        let clean: String = preset
            .chars()
            .map(|c| {
                if c.is_ascii_alphanumeric() || c == '-' || c == '_' {
                    c
                } else {
                    '_'
                }
            })
            .collect();
        Self {
            bin: dir.join("xtask"),
            config: dir.join("config.toml"),
            root: root.to_path_buf(),
            store: paths.store(),
            shard_stores: (0..shards)
                .map(|index| {
                    paths.shard_store(Shard {
                        index,
                        count: shards,
                    })
                })
                .collect(),
            job_name: format!("tvbid-{clean}"),
            dir,
        }
    }

    /// The sbatch script of `job`.
    pub fn script(&self, job: Job) -> PathBuf {
        self.dir.join(format!("{}.sbatch", job.name()))
    }

    /// The jobs' logs (`prepare.out`, `shard-<i>.out`, `merge.out`; resubmissions append).
    pub fn logs(&self) -> PathBuf {
        self.dir.join("logs")
    }

    fn shards(&self) -> usize {
        self.shard_stores.len()
    }
}

/// A path as the scripts write it: absolute, UTF-8, and free of what sbatch directives or `%` patterns
/// would misread.
fn script_path(p: &Path) -> Result<String> {
    let s = p.to_str().ok_or_else(|| {
        EvalError::Config(format!("{}: SLURM scripts need UTF-8 paths", p.display()))
    })?;
    if !p.is_absolute() {
        return Err(EvalError::Config(format!(
            "{s}: SLURM scripts need absolute paths"
        )));
    }
    if s.chars()
        .any(|c| c.is_whitespace() || c.is_control() || "'\"%\\$`".contains(c))
    {
        return Err(EvalError::Config(format!(
            "{s:?}: a path SLURM jobs use may not hold whitespace, quotes, %, $, ` or \\ (move --root)"
        )));
    }
    Ok(s.to_string())
}

/// Renders the sbatch script of `job`. The commands are the CLI's own (`reproduce-table1`, `merge`), run
/// from the frozen binary with the configuration snapshot.
pub fn render(job: Job, f: &JobFolder, p: &ValidSlurmParams) -> Result<String> {
    let (bin, config, root) = (
        script_path(&f.bin)?,
        script_path(&f.config)?,
        script_path(&f.root)?,
    );
    let logs = script_path(&f.logs())?;
    let n = f.shards();
    let mut s = String::from("#!/bin/bash\n");
    let mut directive = |line: String| {
        s.push_str("#SBATCH ");
        s.push_str(&line);
        s.push('\n');
    };
    directive(format!("--job-name={}-{}", f.job_name, job.name()));
    let log = match job {
        Job::Shards => {
            directive(format!("--array=0-{}", n - 1));
            "shard-%a.out".to_string()
        }
        _ => format!("{}.out", job.name()),
    };
    directive("--ntasks=1".into());
    directive(format!("--cpus-per-task={}", p.cpus_per_task));
    if let Some(t) = &p.time {
        directive(format!("--time={t}"));
    }
    if let Some(q) = &p.partition {
        directive(format!("--partition={q}"));
    }
    directive(format!("--chdir={root}"));
    directive(format!("--output={logs}/{log}"));
    directive("--open-mode=append".into());
    // A failed dependency cancels the dependent job instead of leaving it pending forever.
    directive("--kill-on-invalid-dep=yes".into());
    let common = format!("--config {config} --root {root}");
    let threads = "--threads \"${SLURM_CPUS_PER_TASK:-1}\"";
    let body = match job {
        Job::Prepare => format!(
            "# TV-BID: demonstrations and training, once for every shard (cached: returns at once).\n\
             exec {bin} reproduce-table1 {common} --prepare-only {threads}\n"
        ),
        Job::Shards => format!(
            "# TV-BID: shard $SLURM_ARRAY_TASK_ID of {n} of the sweep, into its own store.\n\
             # Resubmit failed tasks alone with `sbatch --array=<i>,<j> <this file>`, then the merge job:\n\
             # each resumes from its store.\n\
             exec {bin} reproduce-table1 {common} --cached-only \\\n  \
             --shard \"${{SLURM_ARRAY_TASK_ID}}/{n}\" {threads}\n"
        ),
        Job::Merge => {
            let mut m = format!(
                "# TV-BID: merge the {n} shard stores, then build the report from the merged store.\n\
                 {bin} merge --out {}",
                script_path(&f.store)?
            );
            for st in &f.shard_stores {
                m.push_str(" \\\n  ");
                m.push_str(&script_path(st)?);
            }
            m.push_str(&format!(
                "\nexec {bin} reproduce-table1 {common} --cached-only {threads}\n"
            ));
            m
        }
    };
    s.push_str("set -euo pipefail\n");
    s.push_str(&body);
    Ok(s)
}

/// The arguments of `sbatch` for `job`, after `dependency` (a job id, or a shell variable when printed)
/// and restricted to `array` indices (shards only).
pub fn sbatch_args(
    f: &JobFolder,
    job: Job,
    dependency: Option<&str>,
    array: Option<&[usize]>,
) -> Vec<String> {
    let mut a = vec!["--parsable".to_string()];
    if let Some(d) = dependency {
        a.push(format!("--dependency=afterok:{d}"));
    }
    if let Some(idx) = array {
        let list: Vec<String> = idx.iter().map(usize::to_string).collect();
        a.push(format!("--array={}", list.join(",")));
    }
    a.push(f.script(job).to_string_lossy().into_owned());
    a
}

/// The commands that submit the run by hand, as `--print-sbatch` shows them.
pub fn submit_commands(f: &JobFolder, p: &ValidSlurmParams, with_prepare: bool) -> String {
    let line = |var: &str, job, dep: Option<&str>, arr: Option<&[usize]>| {
        format!(
            "{var}=$(sbatch {})\n",
            sbatch_args(f, job, dep, arr).join(" ")
        )
    };
    let mut s = String::new();
    let dep = if with_prepare {
        s.push_str(&line("prepare", Job::Prepare, None, None));
        Some("${prepare%%;*}")
    } else {
        None
    };
    s.push_str(&line("shards", Job::Shards, dep, p.tasks.as_deref()));
    s.push_str(&line("merge", Job::Merge, Some("${shards%%;*}"), None));
    s
}

/// Writes the job folder: the configuration snapshot, the frozen copy of `bin` (unless `keep_bin` and
/// one is there: a resubmission keeps the binary of the first), the three scripts and the log folder.
/// Checks that the snapshot reads back to the same artifact paths, so the jobs and this process agree.
pub fn write_job_folder(
    f: &JobFolder,
    p: &ValidSlurmParams,
    cfg: &ReproduceConfig,
    bin: &Path,
    keep_bin: bool,
) -> Result<()> {
    let io = |path: &Path| {
        let path = path.to_path_buf();
        move |e| EvalError::io(&path, e)
    };
    std::fs::create_dir_all(f.logs()).map_err(io(&f.logs()))?;
    let text = cfg.to_toml();
    let again = ReproduceConfig::from_toml_str(&text)?;
    if again.paths(&f.root).results != f.dir.parent().map(Path::to_path_buf).unwrap_or_default() {
        return Err(EvalError::Config(
            "the configuration does not read back to the same results folder".into(),
        ));
    }
    // Temporary name + rename: a running job keeps its (old) inode, nothing is ever half-written.
    let replace = |dst: &Path, write: &dyn Fn(&Path) -> std::io::Result<()>| -> Result<()> {
        let tmp = dst.with_extension("tmp");
        write(&tmp).map_err(io(&tmp))?;
        std::fs::rename(&tmp, dst).map_err(io(dst))
    };
    replace(&f.config, &|t| std::fs::write(t, &text))?;
    if !(keep_bin && f.bin.exists()) {
        replace(&f.bin, &|t| std::fs::copy(bin, t).map(|_| ()))?;
    }
    for job in [Job::Prepare, Job::Shards, Job::Merge] {
        let script = render(job, f, p)?;
        replace(&f.script(job), &|t| std::fs::write(t, &script))?;
    }
    Ok(())
}

/// What a command printed.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Output {
    /// Whether it exited with status 0.
    pub success: bool,
    /// Its standard output.
    pub stdout: String,
    /// Its standard error.
    pub stderr: String,
}

/// Runs SLURM's commands (a fake in tests, [`System`] for real).
pub trait Runner {
    /// Runs `program` with `args` to completion.
    fn run(&mut self, program: &str, args: &[String]) -> Result<Output>;
}

/// Runs the commands found on `PATH`.
#[derive(Clone, Copy, Debug, Default)]
pub struct System;

impl Runner for System {
    fn run(&mut self, program: &str, args: &[String]) -> Result<Output> {
        let o = std::process::Command::new(program)
            .args(args)
            .output()
            .map_err(|e| {
                EvalError::Slurm(format!(
                    "cannot run {program} ({e}): is SLURM installed and on PATH?"
                ))
            })?;
        Ok(Output {
            success: o.status.success(),
            stdout: String::from_utf8_lossy(&o.stdout).into_owned(),
            stderr: String::from_utf8_lossy(&o.stderr).into_owned(),
        })
    }
}

/// A submitted job: its id and, on a multi-cluster site, its cluster.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct JobId {
    /// The job id (the array's id for the shards).
    pub id: String,
    /// The cluster `sbatch --parsable` named, if any.
    pub cluster: Option<String>,
}

/// Parses `sbatch --parsable` output: `id` or `id;cluster`.
pub fn parse_parsable(stdout: &str) -> Result<JobId> {
    let line = stdout.lines().map(str::trim).rfind(|l| !l.is_empty());
    let bad = || {
        EvalError::Slurm(format!(
            "sbatch --parsable printed {stdout:?}, not a job id"
        ))
    };
    let line = line.ok_or_else(bad)?;
    let (id, cluster) = match line.split_once(';') {
        Some((i, c)) => (i, Some(c.to_string())),
        None => (line, None),
    };
    if id.is_empty() || !id.bytes().all(|b| b.is_ascii_digit()) {
        return Err(bad());
    }
    Ok(JobId {
        id: id.to_string(),
        cluster,
    })
}

/// The jobs of one submission.
#[derive(Clone, Debug, PartialEq)]
pub struct Submitted {
    /// The prepare job, unless its artifacts were cached (or it was a resubmission).
    pub prepare: Option<JobId>,
    /// The shards' job array.
    pub shards: JobId,
    /// The merge job.
    pub merge: JobId,
}

impl Submitted {
    /// Every job id, prepare first.
    pub fn all(&self) -> Vec<&JobId> {
        self.prepare
            .iter()
            .chain([&self.shards, &self.merge])
            .collect()
    }
}

fn sbatch(r: &mut dyn Runner, args: &[String]) -> Result<JobId> {
    let o = r.run("sbatch", args)?;
    if !o.success {
        return Err(EvalError::Slurm(format!(
            "sbatch {} failed: {}",
            args.join(" "),
            o.stderr.trim()
        )));
    }
    parse_parsable(&o.stdout)
}

/// Submits prepare (if `with_prepare`), the shards after it and the merge after the shards. If a later
/// sbatch fails, the jobs already submitted are cancelled (best effort) and the error says so.
pub fn submit(
    r: &mut dyn Runner,
    f: &JobFolder,
    p: &ValidSlurmParams,
    with_prepare: bool,
) -> Result<Submitted> {
    let mut done: Vec<JobId> = Vec::new();
    let mut step = |r: &mut dyn Runner, args: Vec<String>| -> Result<JobId> {
        match sbatch(r, &args) {
            Ok(id) => {
                done.push(id.clone());
                Ok(id)
            }
            Err(e) if done.is_empty() => Err(e),
            Err(e) => {
                let ids: Vec<String> = done.iter().map(|j| j.id.clone()).collect();
                let _ = r.run("scancel", &ids);
                Err(EvalError::Slurm(format!(
                    "{e} (cancelled the jobs already submitted: {})",
                    ids.join(" ")
                )))
            }
        }
    };
    let prepare = if with_prepare {
        Some(step(r, sbatch_args(f, Job::Prepare, None, None))?)
    } else {
        None
    };
    let dep = prepare.as_ref().map(|j| j.id.as_str());
    let shards = step(r, sbatch_args(f, Job::Shards, dep, p.tasks.as_deref()))?;
    let merge = step(r, sbatch_args(f, Job::Merge, Some(&shards.id), None))?;
    Ok(Submitted {
        prepare,
        shards,
        merge,
    })
}

/// One line of `squeue -o '%i|%T|%r'`: a job, an array task (`12_3`) or an array's pending rest
/// (`12_[4-9]`).
#[derive(Clone, Debug, PartialEq)]
pub struct QueueEntry {
    /// The job id as squeue prints it.
    pub job: String,
    /// Its state (`PENDING`, `RUNNING`, …).
    pub state: String,
    /// Why it waits (`Dependency`, `Resources`, `None`, …).
    pub reason: String,
}

impl QueueEntry {
    /// The job (or array) id before any `_task` suffix.
    pub fn base_id(&self) -> &str {
        self.job.split('_').next().unwrap_or(&self.job)
    }
}

/// Parses `squeue -h -o '%i|%T|%r'` (skipping the `CLUSTER:` headers of multi-cluster output).
pub fn parse_squeue(text: &str) -> Vec<QueueEntry> {
    text.lines()
        .filter_map(|l| {
            let mut it = l.trim().splitn(3, '|');
            let (job, state, reason) = (it.next()?, it.next()?, it.next()?);
            Some(QueueEntry {
                job: job.to_string(),
                state: state.to_string(),
                reason: reason.to_string(),
            })
        })
        .collect()
}

/// A job's (or array task's) record from `scontrol show job -o`.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct JobRecord {
    /// `JobId`.
    pub job_id: String,
    /// `ArrayJobId`, for array tasks.
    pub array_job_id: Option<String>,
    /// `ArrayTaskId` (one index, or a list for tasks that never started).
    pub array_task_id: Option<String>,
    /// `JobName`.
    pub name: String,
    /// `JobState`, e.g. `COMPLETED`, `FAILED`, `CANCELLED`, `TIMEOUT`.
    pub state: String,
    /// `Reason`.
    pub reason: String,
    /// `ExitCode` (`status:signal`).
    pub exit_code: String,
}

impl JobRecord {
    /// Whether the job finished successfully.
    pub fn completed(&self) -> bool {
        self.state == "COMPLETED"
    }

    /// The array indices this record covers (empty for a plain job).
    pub fn tasks(&self) -> Vec<usize> {
        self.array_task_id
            .as_deref()
            .and_then(|t| parse_index_list(t).ok())
            .unwrap_or_default()
    }
}

/// Parses `scontrol show job -o` (one job or array task per line of `Key=Value` fields).
pub fn parse_scontrol(text: &str) -> Vec<JobRecord> {
    text.lines()
        .filter(|l| l.trim_start().starts_with("JobId="))
        .map(|l| {
            let mut rec = JobRecord::default();
            let mut fields: Vec<(String, String)> = Vec::new();
            for tok in l.split_whitespace() {
                match tok.split_once('=') {
                    Some((k, v)) if !k.is_empty() => fields.push((k.to_string(), v.to_string())),
                    // A token without `=` continues a value that holds spaces.
                    _ => {
                        if let Some(last) = fields.last_mut() {
                            last.1.push(' ');
                            last.1.push_str(tok);
                        }
                    }
                }
            }
            for (k, v) in fields {
                match k.as_str() {
                    "JobId" => rec.job_id = v,
                    "ArrayJobId" => rec.array_job_id = Some(v),
                    "ArrayTaskId" => rec.array_task_id = Some(v),
                    "JobName" => rec.name = v,
                    "JobState" => rec.state = v,
                    "Reason" => rec.reason = v,
                    "ExitCode" => rec.exit_code = v,
                    _ => {}
                }
            }
            rec
        })
        .collect()
}

fn cluster_args(jobs: &[&JobId]) -> Vec<String> {
    let mut c: Vec<&str> = jobs.iter().filter_map(|j| j.cluster.as_deref()).collect();
    c.sort_unstable();
    c.dedup();
    if c.is_empty() {
        vec![]
    } else {
        vec![format!("--clusters={}", c.join(","))]
    }
}

/// squeue's and scontrol's answer for a job that left the controller's memory.
fn is_unknown_job(o: &Output) -> bool {
    o.stderr.contains("Invalid job id")
}

/// The queue entries of `jobs` still known to squeue (pending, running, completing).
pub fn poll(r: &mut dyn Runner, jobs: &[&JobId]) -> Result<Vec<QueueEntry>> {
    let ids: Vec<&str> = jobs.iter().map(|j| j.id.as_str()).collect();
    let mut args = vec![
        "--noheader".to_string(),
        format!("--jobs={}", ids.join(",")),
        "--format=%i|%T|%r".to_string(),
    ];
    args.extend(cluster_args(jobs));
    let o = r.run("squeue", &args)?;
    if !o.success {
        if is_unknown_job(&o) {
            return Ok(vec![]);
        }
        return Err(EvalError::Slurm(format!(
            "squeue failed: {}",
            o.stderr.trim()
        )));
    }
    Ok(parse_squeue(&o.stdout))
}

/// The final records of `job` (every task of an array); empty if the controller forgot it.
pub fn final_records(r: &mut dyn Runner, job: &JobId) -> Result<Vec<JobRecord>> {
    let mut args = cluster_args(&[job]);
    args.extend(["show", "job", "-o", job.id.as_str()].map(String::from));
    let o = r.run("scontrol", &args)?;
    if !o.success {
        if is_unknown_job(&o) {
            return Ok(vec![]);
        }
        return Err(EvalError::Slurm(format!(
            "scontrol show job {} failed: {}",
            job.id,
            o.stderr.trim()
        )));
    }
    Ok(parse_scontrol(&o.stdout))
}

/// How a watched submission ended.
#[derive(Clone, Debug, PartialEq)]
pub struct Outcome {
    /// The prepare job's records (empty if not submitted or forgotten).
    pub prepare: Vec<JobRecord>,
    /// The shards' records, one per array task.
    pub shards: Vec<JobRecord>,
    /// The merge job's records.
    pub merge: Vec<JobRecord>,
}

impl Outcome {
    /// Whether the merge job completed (it runs only if every shard did).
    pub fn success(&self) -> bool {
        !self.merge.is_empty() && self.merge.iter().all(JobRecord::completed)
    }

    /// Array indices (of `tasks`, or of all `shards` when `None`) that did not complete: what to
    /// resubmit.
    pub fn failed_tasks(&self, shards: usize, tasks: Option<&[usize]>) -> Vec<usize> {
        let mut ok = vec![false; shards];
        for r in self.shards.iter().filter(|r| r.completed()) {
            for t in r.tasks() {
                if t < shards {
                    ok[t] = true;
                }
            }
        }
        let all: Vec<usize> = (0..shards).collect();
        tasks
            .unwrap_or(&all)
            .iter()
            .copied()
            .filter(|&t| !ok[t])
            .collect()
    }
}

/// How many squeue failures in a row [`wait`] tolerates (a busy controller times out now and then).
const SQUEUE_RETRIES: usize = 5;

/// Polls squeue every `interval` (through `sleep`) until none of the jobs is queued or running (or the
/// only ones left wait on a dependency that can never be satisfied), calling `on_poll` with each answer,
/// then reads the final states with `scontrol show job`.
pub fn wait(
    r: &mut dyn Runner,
    sub: &Submitted,
    interval: Duration,
    sleep: &mut dyn FnMut(Duration),
    on_poll: &mut dyn FnMut(&[QueueEntry]),
) -> Result<Outcome> {
    let jobs = sub.all();
    let mut failures = 0;
    loop {
        match poll(r, &jobs) {
            Ok(q) => {
                failures = 0;
                on_poll(&q);
                if q.iter().all(|e| e.reason == "DependencyNeverSatisfied") {
                    break;
                }
            }
            Err(e) => {
                failures += 1;
                if failures > SQUEUE_RETRIES {
                    return Err(e);
                }
            }
        }
        sleep(interval);
    }
    let records = |r: &mut dyn Runner, j: Option<&JobId>| match j {
        Some(j) => final_records(r, j),
        None => Ok(vec![]),
    };
    Ok(Outcome {
        prepare: records(r, sub.prepare.as_ref())?,
        shards: records(r, Some(&sub.shards))?,
        merge: records(r, Some(&sub.merge))?,
    })
}

/// Whether the demonstrations or a checkpoint are missing, so the run needs its prepare job.
pub fn needs_prepare(paths: &Paths) -> bool {
    !(paths.dataset.exists() && paths.strong().exists() && paths.weak().exists())
}

/// Checks that resubmitting `tasks` can resume an earlier submission of the same `--shards`: the
/// artifacts of its prepare job, its frozen binary, and the stores of every other shard exist.
pub fn check_resubmission(f: &JobFolder, paths: &Paths, tasks: &[usize]) -> Result<()> {
    let bad = |m: String| Err(EvalError::Config(m));
    if needs_prepare(paths) {
        return bad(format!(
            "--tasks resumes shards of an earlier --slurm run, but its demonstrations or checkpoints \
             ({}, {}) are missing: submit the whole run (without --tasks)",
            paths.dataset.display(),
            paths.run_dir.display()
        ));
    }
    if !f.bin.exists() {
        return bad(format!(
            "--tasks resumes an earlier --slurm run, but its binary {} is missing: submit the whole run (without --tasks)",
            f.bin.display()
        ));
    }
    let missing: Vec<String> = f
        .shard_stores
        .iter()
        .enumerate()
        .filter(|(i, s)| !tasks.contains(i) && !s.exists())
        .map(|(i, _)| i.to_string())
        .collect();
    if !missing.is_empty() {
        return bad(format!(
            "shards {} of {} have no store in {} either: add them to --tasks (or check that --shards matches the first submission)",
            missing.join(","),
            f.shard_stores.len(),
            paths.results.display()
        ));
    }
    Ok(())
}

/// One line on the state of a submission from a [`poll`], e.g.
/// `prepare done · shards: 2 running, 1 pending · merge PENDING (Dependency)`.
pub fn summary(q: &[QueueEntry], sub: &Submitted) -> String {
    fn of<'a>(q: &'a [QueueEntry], j: &'a JobId) -> impl Iterator<Item = &'a QueueEntry> {
        q.iter().filter(move |e| e.base_id() == j.id)
    }
    let single = |j: &JobId| match of(q, j).next() {
        Some(e) if e.reason != "None" => format!("{} ({})", e.state, e.reason),
        Some(e) => e.state.clone(),
        None => "done".into(),
    };
    let mut counts: Vec<(String, usize)> = Vec::new();
    for e in of(q, &sub.shards) {
        let n = match e.job.split_once('_') {
            Some((_, t)) if t.starts_with('[') => parse_index_list(t).map_or(1, |v| v.len()),
            _ => 1,
        };
        let state = e.state.to_lowercase();
        match counts.iter_mut().find(|(s, _)| *s == state) {
            Some((_, c)) => *c += n,
            None => counts.push((state, n)),
        }
    }
    let shards = if counts.is_empty() {
        "done".to_string()
    } else {
        let parts: Vec<String> = counts.iter().map(|(s, c)| format!("{c} {s}")).collect();
        parts.join(", ")
    };
    let mut line = String::new();
    if let Some(p) = &sub.prepare {
        line.push_str(&format!("prepare {} · ", single(p)));
    }
    line.push_str(&format!("shards: {shards} · merge {}", single(&sub.merge)));
    line
}
