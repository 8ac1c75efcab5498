//! `cargo xtask reproduce-table1` and `cargo xtask merge`: argument parsing, progress bars and Ctrl-C
//! around `eval::reproduce::pipeline::reproduce`, which holds every stage and caching rule.

use anyhow::{Context, Result, bail};
use indicatif::ProgressBar;
use std::path::PathBuf;
use std::sync::Mutex;
use std::time::Instant;

use eval::reproduce::config::{ReproduceConfig, ValidReproduceConfig};
use eval::reproduce::outcome::Outcome;
use eval::reproduce::pipeline::{Force, Observer, Options};
use eval::rollouts::lerobot::LerobotPolicy;
use eval::rollouts::policy::PolicyPair;
use eval::rollouts::records::UnitRecord;
use eval::rollouts::spec::Shard;
use eval::rollouts::store::Store;
use vqbet::train::{TrainEvent, TrainObserver};

use crate::progress::{bar, say};

/// Stages `--force` can redo.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum ForceStage {
    /// Regenerate the demonstrations (and everything after).
    Demos,
    /// Retrain (and rerun both sweeps).
    Train,
    /// Rerun the tuning sweep (and the test sweep).
    Tuning,
    /// Rerun the test sweep.
    Test,
    /// Rerun both sweeps (= tuning).
    Sweep,
}

/// Arguments of `reproduce-table1`.
#[derive(clap::Args)]
#[command(
    long_about = "Reproduce the paper's Table 1 (and Table 2, Figures 1-2) end to end: expert \
demonstrations (data/), VQ-BeT strong + weak checkpoints (runs/), the tuning sweep (TV-BID / SW-BID grid \
on tuning start states, results/<preset>-<hash>/tuning.jsonl), the selection of one configuration per \
loop mode, the test sweep (every Table 1 row and the finer noise axis on held-out test start states, \
test.jsonl), then report.md, report.html, figures and CSV/JSON with paired comparisons of the paper's \
claims. Each artifact is cached by a hash of the configuration it depends on; the stores are resumable \
(rerun to continue). `quick` (default) is a small real reproduction, `paper` the full protocol, \
`smoke` the tests' tiny one. Ctrl-C stops at the next safe point; nothing finished is lost."
)]
pub struct ReproduceArgs {
    /// Built-in preset: quick, paper or smoke (the tests' tiny one); each is also a file in configs/.
    #[arg(long, default_value = "quick", conflicts_with = "config")]
    preset: String,
    /// A configuration file instead of a preset: copy one of configs/*.toml (or the output of
    /// --print-config) and edit it.
    #[arg(long)]
    config: Option<PathBuf>,
    /// Print the configuration as a commented TOML file (what configs/<preset>.toml holds) and exit.
    #[arg(long)]
    print_config: bool,
    /// Redo a stage even if its artifact exists (repeatable).
    #[arg(long, value_enum)]
    force: Vec<ForceStage>,
    /// Run only slice i/n of what can run before the selection (the tuning units and the test rows that
    /// do not depend on tuning) into <stage>-shard<i>of<n>.jsonl; merge each stage's shard stores with
    /// `cargo xtask merge`, then rerun without --shard (it runs the tuned rows and writes the report).
    #[arg(long)]
    shard: Option<String>,
    /// Worker threads (0 = all cores; results do not depend on it).
    #[arg(long, default_value_t = 0)]
    threads: usize,
    /// Folder holding data/, runs/ and results/.
    #[arg(long, default_value = ".")]
    root: PathBuf,
    /// Make the demonstrations and checkpoints, then stop (the prepare job of a --slurm run).
    #[arg(long)]
    prepare_only: bool,
    /// Fail instead of making demonstrations or checkpoints (array tasks: they never race to make them).
    #[arg(long, conflicts_with = "force")]
    cached_only: bool,
    /// Decode a LeRobot VQ-BeT checkpoint folder (`lerobot:DIR`: config.json + model.safetensors, e.g.
    /// lerobot/vqbet_pusht) instead of training one: demonstrations and training are skipped, every
    /// other stage runs as configured, and the results folder is keyed by the checkpoint's contents.
    #[arg(long, value_name = "lerobot:DIR", conflicts_with = "force")]
    policy: Option<String>,
    /// The weak policy of forward contrast with --policy (`lerobot:DIR`; bid_lerobot used an early
    /// checkpoint of the same training run).
    #[arg(long, value_name = "lerobot:DIR", requires = "policy")]
    weak: Option<String>,
    #[command(flatten)]
    slurm: crate::slurm_cmd::SlurmArgs,
}

/// Arguments of `merge`.
#[derive(clap::Args)]
#[command(
    long_about = "Merge results stores of sweep shards into one store (identical duplicates are kept \
once; conflicting records are an error): once per stage, e.g. the tuning-shard<i>of<n>.jsonl into \
tuning.jsonl and the test-shard<i>of<n>.jsonl into test.jsonl. Then rerun `reproduce-table1` with the same \
configuration: it selects, runs the tuned rows and builds the report."
)]
pub struct MergeArgs {
    /// Output store (created or extended), e.g. results/paper-<hash>/tuning.jsonl.
    #[arg(long)]
    out: PathBuf,
    /// Shard stores to merge.
    #[arg(required = true)]
    inputs: Vec<PathBuf>,
}

/// Runs `merge`.
pub fn merge(a: MergeArgs) -> Result<()> {
    let n = eval::rollouts::store::merge::<UnitRecord>(&a.inputs, &a.out)?;
    let total = Store::<UnitRecord>::open(&a.out)?.len();
    eprintln!("merged: {n} new records, {total} in {}", a.out.display());
    Ok(())
}

fn load(a: &ReproduceArgs) -> Result<ValidReproduceConfig> {
    match &a.config {
        Some(p) => {
            let text = std::fs::read_to_string(p)
                .with_context(|| format!("reading --config {}", p.display()))?;
            ReproduceConfig::from_toml_str(&text)
                .and_then(|c| c.check())
                .with_context(|| format!("--config {}", p.display()))
        }
        None => Ok(ReproduceConfig::preset(&a.preset)?.check()?),
    }
}

/// Progress bars per stage, training's bar, and Ctrl-C.
pub(crate) struct Bars {
    train: crate::train_cmd::BarObserver,
    sweep: Mutex<Option<(String, ProgressBar)>>,
}

impl Bars {
    pub(crate) fn new() -> Self {
        Self {
            train: crate::train_cmd::BarObserver::new(true),
            sweep: Mutex::new(None),
        }
    }

    pub(crate) fn finish(&self) {
        let mut b = self.sweep.lock().unwrap_or_else(|e| e.into_inner());
        if let Some((_, pb)) = b.take() {
            pb.finish_and_clear();
        }
    }
}

impl TrainObserver for Bars {
    fn on_event(&mut self, event: &TrainEvent<'_>) {
        self.train.on_event(event);
    }
    fn should_stop(&mut self) -> bool {
        crate::interrupt::requested()
    }
}

impl Observer for Bars {
    fn message(&self, line: &str) {
        self.finish();
        eprintln!("{line}");
    }
    fn progress(&self, what: &str, done: usize, total: usize) {
        let mut b = self.sweep.lock().unwrap_or_else(|e| e.into_inner());
        if b.as_ref().is_none_or(|(w, _)| w != what) {
            if let Some((_, pb)) = b.take() {
                pb.finish_and_clear();
            }
            *b = Some((what.to_string(), bar(total as u64, what)));
        }
        if let Some((_, pb)) = b.as_ref() {
            pb.set_position(done as u64);
        }
    }
}

/// Runs `reproduce-table1`.
pub fn run(a: ReproduceArgs) -> Result<()> {
    let cfg = load(&a)?;
    if a.print_config {
        print!("{}", cfg.to_documented_toml());
        return Ok(());
    }
    // A caller's checkpoints: their own results folder, no demonstrations or training.
    let external = a
        .policy
        .as_deref()
        .map(|spec| external(&a, spec, &cfg))
        .transpose()?;
    if a.slurm.slurm {
        return match &external {
            Some(e) => crate::slurm_cmd::run(&a.slurm, &e.cfg, &a.root, Some(e.dirs.clone())),
            None => crate::slurm_cmd::run(&a.slurm, &cfg, &a.root, None),
        };
    }
    let shard = start(a.shard.as_deref(), a.threads)?;
    let has = |s: ForceStage| a.force.contains(&s);
    let opts = Options {
        force: Force {
            demos: has(ForceStage::Demos),
            train: has(ForceStage::Train),
            tuning: has(ForceStage::Tuning) || has(ForceStage::Sweep),
            test: has(ForceStage::Test) || has(ForceStage::Sweep),
        },
        shard,
        prepare_only: a.prepare_only,
        cached_only: a.cached_only,
        threads: a.threads,
        version: format!("tv-bid {} (git {})", env!("CARGO_PKG_VERSION"), git_rev()),
        ..Options::default()
    };
    let t0 = Instant::now();
    let mut obs = Bars::new();
    let run = match external {
        Some(e) if a.prepare_only => {
            eprintln!(
                "prepared: {} needs no demonstrations or training",
                e.description
            );
            return Ok(());
        }
        Some(e) => eval::reproduce::pipeline::evaluate(
            &e.cfg,
            &a.root,
            PolicyPair {
                strong: &e.strong,
                weak: &e.weak,
            },
            &Options {
                policy: Some(e.description),
                ..opts
            },
            &mut obs,
        )?,
        None => eval::reproduce::pipeline::reproduce(&cfg, &a.root, &opts, &mut obs)?,
    };
    obs.finish();
    match run.outcome {
        Outcome::Prepared | Outcome::ShardDone => Ok(()),
        Outcome::Interrupted { stage, done, total } => {
            if total > 0 {
                bail!(
                    "interrupted during the {stage} stage after {done}/{total} units; rerun the same command to continue"
                )
            }
            bail!("interrupted during the {stage} stage; rerun the same command to continue")
        }
        Outcome::Reported { report, files } => {
            println!(
                "## Table 1: success rate (%)\n\n{}",
                report.table1_markdown()
            );
            println!("## Paired claims\n\n{}", report.claims_markdown());
            say(
                &ProgressBar::hidden(),
                format!(
                    "report: {} and {} (total {:.1} min)",
                    files.markdown.display(),
                    files.html.display(),
                    t0.elapsed().as_secs_f64() / 60.0
                ),
            );
            Ok(())
        }
    }
}

/// The caller's checkpoints of `--policy lerobot:DIR --weak lerobot:DIR`.
struct External {
    /// The configuration under a preset name keyed by both folders' contents: its own results folder.
    cfg: ValidReproduceConfig,
    strong: LerobotPolicy,
    weak: LerobotPolicy,
    /// The folders (strong, weak).
    dirs: [PathBuf; 2],
    /// What the report says was decoded.
    description: String,
}

/// Loads `--policy` and `--weak` and keys the results folder by their contents.
fn external(a: &ReproduceArgs, spec: &str, cfg: &ValidReproduceConfig) -> Result<External> {
    let Some(weak) = &a.weak else {
        bail!(
            "--weak lerobot:DIR is required with --policy: BID and TV-BID's forward contrast need a weak policy"
        );
    };
    let (sdir, wdir) = (
        crate::eval_cmd::lerobot_dir(spec, "--policy")?,
        crate::eval_cmd::lerobot_dir(weak, "--weak")?,
    );
    let strong = LerobotPolicy::load(&sdir).context("--policy")?;
    let weak = LerobotPolicy::load(&wdir).context("--weak")?;
    let (ks, kw) = (
        LerobotPolicy::folder_key(&sdir).context("--policy")?,
        LerobotPolicy::folder_key(&wdir).context("--weak")?,
    );
    let mut c: ReproduceConfig = (**cfg).clone();
    // Idempotent: the SLURM jobs read the snapshot of the renamed configuration back.
    let suffix = format!("-lerobot-{ks}-{kw}");
    if !c.preset.ends_with(&suffix) {
        c.preset.push_str(&suffix);
    }
    let description = format!(
        "the LeRobot VQ-BeT checkpoint `{}` (contents {ks}) with the weak policy `{}` (contents {kw}); no demonstrations or training",
        sdir.display(),
        wdir.display()
    );
    Ok(External {
        cfg: c.check()?,
        strong,
        weak,
        dirs: [sdir, wdir],
        description,
    })
}

/// Parses `--shard` (everything when absent), installs the Ctrl-C flag and builds the global pool of
/// `threads` workers (0: all cores).
pub(crate) fn start(shard: Option<&str>, threads: usize) -> Result<Shard> {
    let shard = shard.map(Shard::parse).transpose()?.unwrap_or(Shard::ALL);
    crate::interrupt::flag();
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build_global()
        .context("building the thread pool")?;
    Ok(shard)
}

fn git_rev() -> String {
    std::process::Command::new("git")
        .args(["rev-parse", "--short", "HEAD"])
        .output()
        .ok()
        .filter(|o| o.status.success())
        .map(|o| String::from_utf8_lossy(&o.stdout).trim().to_string())
        .unwrap_or_else(|| "unknown".into())
}
