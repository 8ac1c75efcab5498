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
//! This file checks the flags; [`scripts`] renders and writes the job folder; [`queue`] submits and
//! watches; [`submission`] is the whole flow behind `reproduce-table1 --slurm` (write, submit, wait,
//! diagnose). Everything but [`queue::System`] is pure or goes through a [`queue::Runner`], so it is
//! tested without SLURM.
//!
//! ```
//! use eval::reproduce::slurm::parse_index_list;
//! use eval::reproduce::slurm::queue::parse_parsable;
//! assert_eq!(parse_index_list("0-2,5").unwrap(), vec![0, 1, 2, 5]);
//! assert_eq!(parse_parsable("4242;cluster-a\n").unwrap().id, "4242");
//! ```

use crate::error::{EvalError, Result};

pub mod queue;
pub mod scripts;
pub mod submission;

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
        let bad = |field: &str, m: String| Err(EvalError::invalid(field, m));
        if self.shards == 0 {
            return bad("--shards", "must be >= 1".into());
        }
        if self.shards > units {
            return bad(
                "--shards",
                format!(
                    "{} exceeds the sweep's {units} units of work (a task would have nothing to do)",
                    self.shards
                ),
            );
        }
        if let Some(tasks) = &mut self.tasks {
            tasks.sort_unstable();
            tasks.dedup();
            if tasks.is_empty() {
                return bad("--tasks", "is empty".into());
            }
            if let Some(t) = tasks.iter().find(|&&t| t >= self.shards) {
                return bad(
                    "--tasks",
                    format!(
                        "{t} is not an index of {} shards (0..{})",
                        self.shards,
                        self.shards - 1
                    ),
                );
            }
        }
        if let Some(p) = &self.partition {
            let ok = !p.is_empty()
                && p.chars()
                    .all(|c| c.is_ascii_alphanumeric() || "_.,-".contains(c));
            if !ok {
                return bad(
                    "--partition",
                    format!(
                        "{p:?}: expected a partition name (letters, digits, _ . - and , between names)"
                    ),
                );
            }
        }
        if let Some(t) = self.time.as_ref().filter(|t| !valid_time(t)) {
            return bad(
                "--time",
                format!(
                    "{t:?}: expected sbatch's format: minutes, MM:SS, HH:MM:SS, D-HH, D-HH:MM, D-HH:MM:SS or UNLIMITED"
                ),
            );
        }
        if self.cpus_per_task == 0 {
            return bad("--cpus-per-task", "must be >= 1".into());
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
    let err = |m: &str| EvalError::invalid("--tasks", format!("index list {s:?}: {m}"));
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
