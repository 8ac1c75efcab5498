//! `cargo xtask regime`: argument parsing, progress bars and Ctrl-C around
//! `eval::reproduce::regime::run::run_study`.

use anyhow::{Context, Result, bail};
use std::path::PathBuf;
use std::time::Instant;

use eval::reproduce::regime::run::{StudyOptions, StudyOutcome, run_study};
use eval::reproduce::regime::spec::StudyFile;

use crate::reproduce_cmd::Bars;

/// Arguments of `regime`.
#[derive(clap::Args)]
#[command(
    long_about = "Regime study: for each [[config]] of the study file (edits of a base preset's [demos] \
and [train]), make the demonstrations and train the strong and weak VQ-BeT (cached at the same paths as \
reproduce-table1), evaluate the file's rows (e.g. vanilla at T = 0.5 and 0.1, the official BID, TV-BID) \
at every AH and noise level on the base's test start states (or its tuning ones: [study] stage = \"tuning\", \
for choosing a configuration) into results/regime-<name>-<hash>/study.jsonl (resumable: an interrupted run \
continues where it stopped), then write one table of every configuration to results/regime/study-<hash>.md \
and .json: success with 95 % intervals, executed-noise size, mean TVD beside the paper's Table 2, the \
samples' diversity (end spread, fixed-grid TVD, how often BID's choice differs from a random sample), BID \
(official) - vanilla with paired 95 % intervals, the share of multimodal decisions, demonstration facts, the \
paper-regime targets each meets and the configuration the written-down rule picks (docs/regime.md). Shipped \
studies: configs/regime.toml, configs/regime-screen.toml, configs/regime-diversity.toml."
)]
pub struct RegimeArgs {
    /// The study file.
    #[arg(long, default_value = "configs/regime.toml")]
    config: PathBuf,
    /// Run only configurations i, i + n, ... (0-based i/n) of the file; each shard trains and
    /// evaluates its own. Rerun without --shard (everything cached) for the table.
    #[arg(long)]
    shard: Option<String>,
    /// Make every configuration's demonstrations and checkpoints, then stop.
    #[arg(long)]
    prepare_only: bool,
    /// Fail instead of making demonstrations or checkpoints.
    #[arg(long)]
    cached_only: bool,
    /// Train and run nothing: write the table of the configurations whose grid is complete (a study
    /// in progress or cut short), listing the others as not run.
    #[arg(long, conflicts_with_all = ["shard", "prepare_only"])]
    table_only: bool,
    /// Worker threads (0 = all cores; results do not depend on it).
    #[arg(long, default_value_t = 0)]
    threads: usize,
    /// Folder holding data/, runs/ and results/.
    #[arg(long, default_value = ".")]
    root: PathBuf,
}

/// Runs `regime`.
pub fn run(a: RegimeArgs) -> Result<()> {
    let text = std::fs::read_to_string(&a.config)
        .with_context(|| format!("reading --config {}", a.config.display()))?;
    let study = StudyFile::from_toml_str(&text)
        .and_then(|f| f.check())
        .with_context(|| format!("--config {}", a.config.display()))?;
    let shard = crate::reproduce_cmd::start(a.shard.as_deref(), a.threads)?;
    let opts = StudyOptions {
        shard,
        prepare_only: a.prepare_only,
        cached_only: a.cached_only,
        threads: a.threads,
        table_only: a.table_only,
        ..StudyOptions::default()
    };
    let t0 = Instant::now();
    let mut obs = Bars::new();
    let outcome = run_study(&study, &a.root, &opts, &mut obs)?;
    obs.finish();
    match outcome {
        StudyOutcome::Prepared | StudyOutcome::ShardDone => Ok(()),
        StudyOutcome::Interrupted {
            config,
            done,
            total,
        } => bail!(
            "interrupted in configuration {config} after {done}/{total} grid units; rerun the same command to continue"
        ),
        StudyOutcome::Table { table, files } => {
            println!("{}", table.to_markdown());
            eprintln!(
                "study: {} and {} (total {:.1} min)",
                files[0].display(),
                files[1].display(),
                t0.elapsed().as_secs_f64() / 60.0
            );
            Ok(())
        }
    }
}
