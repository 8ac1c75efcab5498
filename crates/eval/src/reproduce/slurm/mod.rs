//! The reproduction as SLURM jobs: sbatch scripts, the submission plan, and watching the queue.
//!
//! A run is three jobs that share the filesystem under the reproduction's root:
//!
//! 1. **prepare** (skipped when cached): demonstrations and training, once
//!    (`reproduce-table1 --prepare-only`);
//! 2. **shards**, a job array of `n` tasks, `afterok` on prepare: task `i` runs shard `i/n` of what can
//!    run before the selection (the tuning units and the test rows that do not depend on tuning,
//!    [`crate::reproduce::pipeline`]) into its own stores, reusing the cached demonstrations and checkpoints
//!    (`--cached-only`, so tasks never race to make them);
//! 3. **merge**, `afterok` on the whole array: merges each stage's shard stores into the one-process
//!    store, then runs `reproduce-table1`, which selects, evaluates the tuned rows (the rest of the test
//!    stage) and builds the report.
//!
//! Units are keyed and seeded by (config, seed, episode block), never by shard, so the merged store (and
//! everything built from it) is bit-identical to a one-machine run. A failed task resumes from its store
//! when resubmitted alone. Jobs run a frozen copy of the binary and a snapshot of the configuration
//! written into the job folder `<results>/slurm/`, so rebuilding or editing a file while jobs wait in
//! the queue changes nothing.
//!
//! This file renders and writes the job folder; [`queue`] submits and watches. Everything but
//! [`System`] is pure or goes through a [`Runner`], so it is tested without SLURM.
//!
//! ```
//! use eval::reproduce::slurm::{parse_index_list, parse_parsable};
//! assert_eq!(parse_index_list("0-2,5").unwrap(), vec![0, 1, 2, 5]);
//! assert_eq!(parse_parsable("4242;cluster-a\n").unwrap().id, "4242");
//! ```

use std::path::{Path, PathBuf};

use crate::error::{EvalError, Result};
use crate::protocol::stages::Stage;
use crate::reproduce::config::{Paths, ReproduceConfig};
use crate::rollouts::spec::Shard;

/// The sweep stages, in the order of [`JobFolder::stores`].
const STAGES: [Stage; 2] = [Stage::Tuning, Stage::Test];

pub mod queue;
pub use queue::{
    JobId, JobRecord, Outcome, Output, QueueEntry, Runner, Submitted, System, final_records,
    parse_parsable, parse_scontrol, parse_squeue, poll, submit, summary, wait,
};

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
        if let Some(t) = self.time.as_ref().filter(|t| !valid_time(t)) {
            return bad(format!(
                "--time {t:?}: expected sbatch's format: minutes, MM:SS, HH:MM:SS, D-HH, D-HH:MM, D-HH:MM:SS or UNLIMITED"
            ));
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
    // The `%k` throttle first: `[0-31]%4` ends in the throttle, not the bracket.
    let body = s.trim().split('%').next().unwrap_or("");
    let body = body.trim_start_matches('[').trim_end_matches(']');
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
    /// The merged stores (those a one-process run writes): tuning, then test.
    pub stores: [PathBuf; 2],
    /// Each stage's shard stores (tuning, then test), index i at position i.
    pub shard_stores: [Vec<PathBuf>; 2],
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
            stores: STAGES.map(|stage| paths.store(stage)),
            shard_stores: STAGES.map(|stage| {
                (0..shards)
                    .map(|index| {
                        paths.shard_store(
                            stage,
                            Shard {
                                index,
                                count: shards,
                            },
                        )
                    })
                    .collect()
            }),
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
        self.shard_stores[0].len()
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
            "# TV-BID: shard $SLURM_ARRAY_TASK_ID of {n} of the sweeps, into its own stores.\n\
             # Resubmit failed tasks alone with `sbatch --array=<i>,<j> <this file>`, then the merge job:\n\
             # each resumes from its store.\n\
             exec {bin} reproduce-table1 {common} --cached-only \\\n  \
             --shard \"${{SLURM_ARRAY_TASK_ID}}/{n}\" {threads}\n"
        ),
        Job::Merge => {
            let mut m = format!(
                "# TV-BID: merge each stage's {n} shard stores, then select, run the tuned rows and build the \
                 report.\n"
            );
            for (store, shards) in f.stores.iter().zip(&f.shard_stores) {
                m.push_str(&format!("{bin} merge --out {}", script_path(store)?));
                for st in shards {
                    m.push_str(" \\\n  ");
                    m.push_str(&script_path(st)?);
                }
                m.push('\n');
            }
            m.push_str(&format!(
                "exec {bin} reproduce-table1 {common} --cached-only {threads}\n"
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
    let missing: Vec<String> = (0..f.shards())
        .filter(|i| !tasks.contains(i) && f.shard_stores.iter().any(|s| !s[*i].exists()))
        .map(|i| i.to_string())
        .collect();
    if !missing.is_empty() {
        return bad(format!(
            "shards {} of {} have no store in {} either: add them to --tasks (or check that --shards matches the first submission)",
            missing.join(","),
            f.shards(),
            paths.results.display()
        ));
    }
    Ok(())
}
