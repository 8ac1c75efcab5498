//! `cargo xtask reproduce-table1` (demonstrations → training → sweep → report) and `cargo xtask merge`.

use anyhow::{Context, Result, bail};
use std::path::{Path, PathBuf};
use std::time::Instant;

use eval::grid::{RunConfig, SelectorSpec, Shard};
use eval::pipeline::ReproduceConfig;
use eval::policy::VqBetPolicy;
use eval::results::UnitRecord;
use eval::rollout::{Recording, Scratch, run_episode};
use eval::store::Store;
use pusht_sim::{EnvParams, PushTEnv};
use vqbet::train::{TrainOptions, TrainOutcome};

use crate::progress::bar;

/// Stages `--force` can redo.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum Stage {
    /// Regenerate the demonstrations (and everything after).
    Demos,
    /// Retrain (and rerun the sweep).
    Train,
    /// Rerun the sweep.
    Sweep,
}

/// Arguments of `reproduce-table1`.
#[derive(clap::Args)]
#[command(
    long_about = "Reproduce the paper's Tables 1-2 and Figures 1-2 end to end: expert demonstrations \
(data/), VQ-BeT strong + weak checkpoints (runs/), the sweep over AH x noise x selectors x seeds \
(results/<preset>-<hash>/store.jsonl, resumable: rerun to continue), then report.md, report.html, figures \
and CSV/JSON. Each artifact is cached by a hash of the configuration it depends on. The `quick` preset \
(default) takes a few minutes and its numbers are not meaningful; `paper` is the full protocol. \
Ctrl-C stops at the next safe point; nothing finished is lost."
)]
pub struct ReproduceArgs {
    /// Built-in preset: quick, smoke (the tests' tiny one) or paper.
    #[arg(long, default_value = "quick")]
    preset: String,
    /// A configuration file instead of a preset (see --print-config for the format).
    #[arg(long)]
    config: Option<PathBuf>,
    /// Print the configuration as TOML and exit.
    #[arg(long)]
    print_config: bool,
    /// Redo a stage even if its artifact exists (repeatable).
    #[arg(long, value_enum)]
    force: Vec<Stage>,
    /// Run only slice i/n of the sweep (e.g. for a job array); merge the stores with `cargo xtask merge`.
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
    #[command(flatten)]
    slurm: crate::slurm_cmd::SlurmArgs,
}

/// Arguments of `merge`.
#[derive(clap::Args)]
#[command(
    long_about = "Merge results stores of sweep shards into one store (identical duplicates are kept \
once; conflicting records are an error). Then rerun `reproduce-table1` with the same configuration to \
build the report from the merged store."
)]
pub struct MergeArgs {
    /// Output store (created or extended), e.g. results/paper-<hash>/store.jsonl.
    #[arg(long)]
    out: PathBuf,
    /// Shard stores to merge.
    #[arg(required = true)]
    inputs: Vec<PathBuf>,
}

/// Runs `merge`.
pub fn merge(a: MergeArgs) -> Result<()> {
    let n = eval::store::merge::<UnitRecord>(&a.inputs, &a.out)?;
    let total = Store::<UnitRecord>::open(&a.out)?.len();
    eprintln!("merged: {n} new records, {total} in {}", a.out.display());
    Ok(())
}

fn load(a: &ReproduceArgs) -> Result<ReproduceConfig> {
    match &a.config {
        Some(p) => {
            let text = std::fs::read_to_string(p)
                .with_context(|| format!("reading --config {}", p.display()))?;
            ReproduceConfig::from_toml_str(&text)
                .with_context(|| format!("--config {}", p.display()))
        }
        None => Ok(ReproduceConfig::preset(&a.preset)?),
    }
}

/// Runs `reproduce-table1`.
pub fn run(a: ReproduceArgs) -> Result<()> {
    let cfg = load(&a)?;
    cfg.check()?;
    if a.print_config {
        print!("{}", cfg.to_toml());
        return Ok(());
    }
    if a.slurm.slurm {
        return crate::slurm_cmd::run(&a.slurm, &cfg, &a.root);
    }
    let shard = a
        .shard
        .as_deref()
        .map(Shard::parse)
        .transpose()?
        .unwrap_or(Shard::ALL);
    let paths = cfg.paths(&a.root);
    let stop = crate::interrupt::flag();
    rayon::ThreadPoolBuilder::new()
        .num_threads(a.threads)
        .build_global()
        .context("building the thread pool")?;
    let t0 = Instant::now();
    let force = |s: Stage| a.force.contains(&s);

    // Stage 1: demonstrations.
    let redo_demos = force(Stage::Demos) || !paths.dataset.exists();
    if redo_demos && a.cached_only {
        bail!(
            "--cached-only: no demonstrations at {}",
            paths.dataset.display()
        );
    }
    if redo_demos {
        eprintln!("[1/4] demonstrations → {}", paths.dataset.display());
        generate_demos(&cfg.demos, &paths.dataset)?;
    } else {
        eprintln!("[1/4] demonstrations: cached {}", paths.dataset.display());
    }
    if crate::interrupt::requested() {
        bail!("interrupted");
    }

    // Stage 2: training.
    let redo_train = redo_demos || force(Stage::Train);
    // New demonstrations or --force train: start the run over (a partial run is not resumed).
    if redo_train && paths.run_dir.exists() {
        std::fs::remove_dir_all(&paths.run_dir)
            .with_context(|| format!("removing {}", paths.run_dir.display()))?;
    }
    if paths.strong().exists() && paths.weak().exists() {
        eprintln!("[2/4] training: cached {}", paths.run_dir.display());
    } else if a.cached_only {
        bail!(
            "--cached-only: no checkpoints in {}",
            paths.run_dir.display()
        );
    } else {
        eprintln!("[2/4] training → {}", paths.run_dir.display());
        let vcfg = cfg.train.clone().check()?;
        let ds = pusht_sim::dataset::PushTDataset::read(&paths.dataset)?;
        let demos = eval::bridge::demonstrations(&ds)?;
        let mut obs = crate::train_cmd::BarObserver::new(true);
        let opts = TrainOptions {
            threads: a.threads,
            resume: paths.run_dir.join("config.toml").exists(),
        };
        let t = Instant::now();
        match vqbet::train::train(&vcfg, &demos, &paths.run_dir, &opts, &mut obs)? {
            TrainOutcome::Finished { .. } => eprintln!(
                "      trained in {:.1} min",
                t.elapsed().as_secs_f64() / 60.0
            ),
            TrainOutcome::Stopped { checkpoint } => {
                bail!(
                    "interrupted during training; rerun to resume from {}",
                    checkpoint.display()
                )
            }
        }
    }

    if a.prepare_only {
        eprintln!("prepared: demonstrations and checkpoints are in place");
        return Ok(());
    }

    // Stage 3: the sweep.
    let store_path = if shard == Shard::ALL {
        paths.store()
    } else {
        paths.shard_store(shard)
    };
    if (redo_train || force(Stage::Sweep)) && store_path.exists() {
        std::fs::remove_file(&store_path)
            .with_context(|| format!("removing {}", store_path.display()))?;
    }
    let strong = VqBetPolicy::load(&paths.strong())?;
    let weak = VqBetPolicy::load(&paths.weak())?;
    let mut store: Store<UnitRecord> = Store::open(&store_path)?;
    if store.recovered_bytes() > 0 {
        eprintln!(
            "      dropped a torn last record ({} bytes) left by an interrupted run",
            store.recovered_bytes()
        );
    }
    let units = shard.select(&cfg.sweep.grid.units(cfg.sweep.episodes, cfg.sweep.block));
    eprintln!(
        "[3/4] sweep: {} units ({} done) → {}",
        units.len(),
        units.iter().filter(|u| store.contains(&u.key())).count(),
        store_path.display()
    );
    let pb = bar(units.len() as u64, "sweep");
    let t = Instant::now();
    let progress = eval::sweep::run_sweep(
        &cfg.sweep,
        shard,
        &strong,
        &weak,
        &EnvParams::default(),
        &mut store,
        stop,
        &mut |p| pb.set_position(p.done as u64),
    )?;
    pb.finish_and_clear();
    if progress.done < progress.total {
        bail!(
            "interrupted after {}/{} units; rerun the same command to continue",
            progress.done,
            progress.total
        );
    }
    eprintln!(
        "      sweep done in {:.1} min",
        t.elapsed().as_secs_f64() / 60.0
    );
    if shard != Shard::ALL {
        eprintln!(
            "shard {}/{} done: merge the shard stores into {} with `cargo xtask merge`, then rerun without --shard",
            shard.index,
            shard.count,
            paths.store().display()
        );
        return Ok(());
    }

    // Stage 4: the report.
    eprintln!("[4/4] report → {}", paths.results.display());
    let sums = eval::results::summarise(store.records(), cfg.report.bootstrap);
    let asm = eval::assemble::assemble(&sums, cfg.report.bins, &paths.results.join("figures"))?;
    let gifs = gifs(&cfg, &sums, &strong, &weak, &paths.results)?;
    let ds = pusht_sim::dataset::PushTDataset::read(&paths.dataset)?;
    let mut preamble = Vec::new();
    if !cfg.report.meaningful {
        preamble.push(format!(
            "**Preset `{}`: a smoke test of the whole pipeline with a tiny model and a handful of episodes. Its numbers are NOT meaningful; run `cargo xtask reproduce-table1 --preset paper` for the reproduction.**",
            cfg.preset
        ));
    }
    preamble.push(format!(
        "Protocol: VQ-BeT trained on {} expert demonstrations ({} steps); evaluation from the diffusion_policy legacy reset, seeds {}+i, {} episodes × {} evaluation seeds per configuration, N = {} strong + {} weak samples per decision at temperature {}, success = coverage > 0.95 within {} steps, action noise: {}. ± is the sample std over seeds (ddof = 1, as the paper's); brackets are 95 % bootstrap intervals over episodes. TVD-BID and SW-BID rows show the best configuration of the sweep per cell, which flatters them (selection on the test episodes, as in the paper).",
        ds.num_episodes(),
        ds.len(),
        cfg.sweep.rollout.env_seed_start,
        cfg.sweep.episodes,
        cfg.sweep.grid.seeds,
        cfg.sweep.rollout.n_samples,
        cfg.sweep.rollout.n_weak,
        cfg.sweep.rollout.temperature,
        cfg.sweep.rollout.max_steps,
        cfg.sweep.rollout.noise.scheme,
    ));
    let input = eval::report::ReportInput {
        title: format!("TV-BID reproduction — preset `{}`", cfg.preset),
        preamble,
        table1_md: asm.table1_md.clone(),
        table2_md: asm.table2_md.clone(),
        claims: asm.claims.clone(),
        figures: asm.figures.clone(),
        gifs,
        summaries: sums.clone(),
        sections: vec![],
        config_text: cfg.to_toml(),
        version: format!("tv-bid {} (git {})", env!("CARGO_PKG_VERSION"), git_rev()),
    };
    let files = eval::report::write(&input, &paths.results)?;
    let tables =
        serde_json::json!({"table1": asm.table1, "table2": asm.table2, "claims": asm.claims});
    crate::io::write_atomic(
        &paths.results.join("tables.json"),
        serde_json::to_string_pretty(&tables)?.as_bytes(),
    )?;
    println!("## Table 1: success rate (%)\n\n{}", asm.table1_md);
    println!("## Table 2\n\n{}", asm.table2_md);
    for c in &asm.claims {
        println!(
            "- {} — {} ({})",
            c.statement,
            c.verdict.as_str(),
            c.evidence
        );
    }
    eprintln!(
        "report: {} and {} (total {:.1} min)",
        files.markdown.display(),
        files.html.display(),
        t0.elapsed().as_secs_f64() / 60.0
    );
    Ok(())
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

/// Records episode 0 of vanilla and of the best TV-BID configuration at the highest noise, AH = 1.
fn gifs(
    cfg: &ReproduceConfig,
    sums: &[eval::results::ConfigSummary],
    strong: &VqBetPolicy,
    weak: &VqBetPolicy,
    dir: &Path,
) -> Result<Vec<(String, PathBuf)>> {
    let noise = cfg.sweep.grid.noise.iter().copied().fold(0.0, f64::max);
    let ah = cfg.sweep.grid.ah[0];
    let best_tv = sums
        .iter()
        .filter(|s| {
            s.config.ah == ah && s.config.noise == noise && s.config.selector.name() == "tv-bid"
        })
        .max_by(|a, b| a.success_mean.total_cmp(&b.success_mean))
        .map(|s| s.config.selector);
    let mut picks = vec![SelectorSpec::Random];
    picks.extend(best_tv);
    let mut out = Vec::new();
    for sel in picks.into_iter().take(cfg.report.gifs) {
        let config = RunConfig {
            ah,
            noise,
            selector: sel,
        };
        let rollout = eval::sweep::rollout_for(&config, &cfg.sweep);
        let mut env = PushTEnv::new(EnvParams::default())?;
        let mut selector = eval::sweep::build_selector(&config, &cfg.sweep.selector)?;
        let (mut s, mut w) = (strong.clone(), weak.clone());
        let mut rec = Recording::default();
        let r = run_episode(
            &mut env,
            &mut s,
            Some(&mut w),
            selector.as_mut(),
            &rollout,
            0,
            0,
            &mut Scratch::default(),
            Some(&mut rec),
        )?;
        let bytes = eval::media::episode_gif(&rec, 192)?;
        let path = dir.join(format!("rollout-{}.gif", sel.name()));
        crate::io::write_atomic(&path, &bytes)?;
        out.push((
            format!(
                "{} at AH = {ah}, η = {noise}, episode 0 (seed {}): {} after {} steps, max coverage {:.2}",
                sel.label(),
                r.env_seed,
                if r.success { "success" } else { "failure" },
                r.steps,
                r.max_coverage
            ),
            path,
        ));
    }
    Ok(out)
}

/// Generates `episodes` expert demonstrations from reset seeds `seed_start..` and writes the successful
/// ones to `out` (replacing an older dataset there).
fn generate_demos(spec: &eval::pipeline::DemosSpec, out: &Path) -> Result<()> {
    use pusht_sim::expert::{generate, to_dataset};
    let (episodes, seed_start) = (spec.episodes, spec.seed_start);
    let end = seed_start + episodes as u64;
    if end > u64::from(u32::MAX) {
        bail!("demos.seed_start + demos.episodes = {end} does not fit a u32 reset seed");
    }
    let params = spec.expert.clone().check()?;
    let pb = bar(episodes as u64, "demos");
    let t = Instant::now();
    let demos = generate(&params, seed_start as u32..end as u32, 0, &|_| pb.inc(1))?;
    pb.finish_and_clear();
    let ok: Vec<_> = demos.iter().filter(|d| d.success).collect();
    if ok.len() < 2 {
        bail!("the expert solved only {} of {episodes} episodes", ok.len());
    }
    let ds = to_dataset(ok.iter().copied())?;
    ds.write_replacing(out)?;
    eprintln!(
        "      {} / {episodes} demonstrations solved ({} steps) in {:.1} s",
        ok.len(),
        ds.len(),
        t.elapsed().as_secs_f64()
    );
    Ok(())
}
