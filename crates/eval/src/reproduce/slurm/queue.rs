//! Submitting a run with `sbatch` and watching it with `squeue` / `scontrol show job`.
//!
//! Every command goes through a [`Runner`] ([`System`] for real), so the parsing and the waiting logic
//! are tested without SLURM.

use std::time::Duration;

use crate::error::{EvalError, Result};
use crate::reproduce::slurm::scripts::{Job, JobFolder, sbatch_args};
use crate::reproduce::slurm::{ValidSlurmParams, parse_index_list};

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
pub struct WatchOutcome {
    /// The prepare job's records (empty if not submitted or forgotten).
    pub prepare: Vec<JobRecord>,
    /// The shards' records, one per array task.
    pub shards: Vec<JobRecord>,
    /// The merge job's records.
    pub merge: Vec<JobRecord>,
}

impl WatchOutcome {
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
) -> Result<WatchOutcome> {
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
    Ok(WatchOutcome {
        prepare: records(r, sub.prepare.as_ref())?,
        shards: records(r, Some(&sub.shards))?,
        merge: records(r, Some(&sub.merge))?,
    })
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
