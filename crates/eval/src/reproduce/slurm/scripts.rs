//! The job folder `<results>/slurm/`: the configuration snapshot, the frozen binary, the three sbatch
//! scripts and their logs; and the sbatch command lines that submit them.

use std::path::{Path, PathBuf};

use crate::error::{EvalError, Result};
use crate::protocol::stages::Stage;
use crate::reproduce::config::ReproduceConfig;
use crate::reproduce::config::paths::Paths;
use crate::reproduce::slurm::ValidSlurmParams;
use crate::rollouts::spec::Shard;

/// The sweep stages, in the order of [`JobFolder::stores`].
const STAGES: [Stage; 2] = [Stage::Tuning, Stage::Test];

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
    /// The caller's LeRobot checkpoint folders (strong, weak) the jobs decode instead of the trained
    /// VQ-BeT (`--policy lerobot:DIR --weak lerobot:DIR`); `None`: the trained one.
    pub policy: Option<[PathBuf; 2]>,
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
            policy: None,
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
    let bad = |m: String| Err(EvalError::invalid("--root", m));
    let Some(s) = p.to_str() else {
        return bad(format!("{}: SLURM scripts need UTF-8 paths", p.display()));
    };
    if !p.is_absolute() {
        return bad(format!("{s}: SLURM scripts need absolute paths"));
    }
    if s.chars()
        .any(|c| c.is_whitespace() || c.is_control() || "'\"%\\$`".contains(c))
    {
        return bad(format!(
            "{s:?}: a path SLURM jobs use may not hold whitespace, quotes, %, $, ` or \\ (move --root)"
        ));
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
    let mut common = format!("--config {config} --root {root}");
    if let Some([strong, weak]) = &f.policy {
        common.push_str(&format!(
            " --policy lerobot:{} --weak lerobot:{}",
            script_path(strong)?,
            script_path(weak)?
        ));
    }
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
    std::fs::create_dir_all(f.logs()).map_err(|e| EvalError::io(&f.logs(), e))?;
    let text = cfg.to_toml();
    let again = ReproduceConfig::from_toml_str(&text)?.check()?;
    if again.paths(&f.root).results != f.dir.parent().map(Path::to_path_buf).unwrap_or_default() {
        return Err(EvalError::invalid(
            "config",
            "does not read back to the same results folder",
        ));
    }
    // Atomic replacement: a running job keeps its (old) inode, nothing is ever half-written.
    let write = |dst: &Path, bytes: &[u8]| {
        vqbet::files::write_atomic(dst, bytes).map_err(|e| EvalError::io(dst, e))
    };
    write(&f.config, text.as_bytes())?;
    if !(keep_bin && f.bin.exists()) {
        let bytes = std::fs::read(bin).map_err(|e| EvalError::io(bin, e))?;
        write(&f.bin, &bytes)?;
        set_executable(&f.bin)?;
    }
    for job in [Job::Prepare, Job::Shards, Job::Merge] {
        write(&f.script(job), render(job, f, p)?.as_bytes())?;
    }
    Ok(())
}

/// Makes the frozen binary executable (the atomic writer creates plain files).
fn set_executable(path: &Path) -> Result<()> {
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        std::fs::set_permissions(path, std::fs::Permissions::from_mode(0o755))
            .map_err(|e| EvalError::io(path, e))?;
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
    let bad = |m: String| Err(EvalError::invalid("--tasks", m));
    if f.policy.is_none() && needs_prepare(paths) {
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::reproduce::slurm::SlurmParams;

    #[test]
    fn a_callers_checkpoints_travel_with_every_command() {
        let root = Path::new("/cluster/tvbid");
        let cfg = ReproduceConfig::preset("smoke").unwrap().check().unwrap();
        let mut f = JobFolder::new(&cfg.paths(root), root, 3, &cfg.preset);
        let p = SlurmParams {
            shards: 3,
            tasks: None,
            partition: None,
            time: None,
            cpus_per_task: 2,
        }
        .check(72)
        .unwrap();
        f.policy = Some([
            PathBuf::from("/ckpt/vqbet_pusht"),
            PathBuf::from("/ckpt/early"),
        ]);
        let flags = " --policy lerobot:/ckpt/vqbet_pusht --weak lerobot:/ckpt/early";
        for job in [Job::Shards, Job::Merge] {
            let text = render(job, &f, &p).unwrap();
            assert!(
                text.contains(&format!("--root /cluster/tvbid{flags}")),
                "{text}"
            );
        }
        // A folder the scripts cannot name is refused.
        f.policy = Some([
            PathBuf::from("/ckpt/my model"),
            PathBuf::from("/ckpt/early"),
        ]);
        assert!(render(Job::Shards, &f, &p).is_err());
    }
}
