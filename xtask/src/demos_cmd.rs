//! `cargo xtask demos`: expert demonstrations into a zarr dataset (diffusion_policy layout).

use std::path::PathBuf;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::Instant;

use anyhow::{Context, Result, bail};
use eval::reproduce::demos::{
    SOLVED_SEED_FACTOR, make_demos, make_solved_demos, seed_range, write_dataset,
};
use pusht_sim::expert::{
    DemoSummary, Diversity, ExpertOverrides, ExpertParams, ValidExpertParams, diversity,
};

use crate::{io, progress};

/// Arguments of `demos`.
///
/// Runs the planning expert on diffusion_policy's legacy resets of seeds
/// `seed-start .. seed-start + episodes` (one episode per seed), in parallel, and writes the
/// successful episodes to `--out` in the layout of `pusht_cchi_v7_replay.zarr` (state, action,
/// keypoint, n_contacts, episode_ends). The output depends only on the seeds and the expert
/// parameters, not on `--threads`.
#[derive(clap::Args)]
pub struct DemosArgs {
    /// Number of episodes (one per reset seed).
    #[arg(long, default_value_t = 200)]
    pub episodes: u32,
    /// First reset seed.
    #[arg(long, default_value_t = 0)]
    pub seed_start: u32,
    /// Output dataset (a `.zarr` directory).
    #[arg(long, default_value = "data/pusht_expert.zarr")]
    pub out: PathBuf,
    /// Worker threads (0: one per core).
    #[arg(long, default_value_t = 0)]
    pub threads: usize,
    /// Replace an existing dataset at `--out` (it stays in place until the new one is complete).
    #[arg(long)]
    pub force: bool,
    /// Also write the episodes that did not reach the goal within the step limit.
    #[arg(long)]
    pub keep_failed: bool,
    /// Expert parameters as a JSON object of `ExpertParams` fields (missing fields keep their
    /// defaults), e.g. `{"top_k": 6, "push_angles": [0.0]}`; a file path or inline JSON.
    #[arg(long)]
    pub params: Option<String>,
    /// Seed of the planning randomness (candidate jitter, tie-breaking); overrides `--params`.
    #[arg(long)]
    pub plan_seed: Option<u64>,
    /// Largest distance between consecutive targets, px (default 20); overrides `--params`.
    #[arg(long)]
    pub max_step: Option<f64>,
    /// Largest distance between a target and the agent, px (default 60); overrides `--params`.
    #[arg(long)]
    pub max_lead: Option<f64>,
    /// Gaussian noise on every executed target, px (default 0); the clean target is recorded
    /// (DART-style recovery data); overrides `--params`.
    #[arg(long)]
    pub exec_noise: Option<f64>,
    /// Keep drawing reset seeds past `--episodes` until that many episodes reach the goal (at most
    /// 4 x `--episodes` seeds); the failures are not written.
    #[arg(long, conflicts_with = "keep_failed")]
    pub solved: bool,
    /// Start states of the diversity figure: the expert runs each from 4 planning seeds and the
    /// share of run pairs whose agent paths part by more than 50 px is printed (0: skip).
    #[arg(long, default_value_t = 20)]
    pub diversity: u32,
    /// Print the summary as one line of JSON instead of text.
    #[arg(long)]
    pub json: bool,
}

/// What `demos --json` prints.
#[derive(serde::Serialize)]
struct Report<'a> {
    summary: &'a DemoSummary,
    success_rate: f64,
    failed_seeds: Vec<u64>,
    written_episodes: usize,
    written_steps: usize,
    diversity: Option<Diversity>,
    out: String,
    threads: usize,
    seconds: f64,
}

/// The expert parameters: `--params` (inline JSON or a file), then the single-field flags.
fn expert_params(a: &DemosArgs) -> Result<ValidExpertParams> {
    let base = match &a.params {
        None => ExpertParams::default(),
        Some(s) => {
            let text = if s.trim_start().starts_with('{') {
                s.clone()
            } else {
                std::fs::read_to_string(s).with_context(|| format!("reading --params file {s}"))?
            };
            serde_json::from_str(&text).context("parsing --params as expert parameters (JSON)")?
        }
    };
    let overrides = ExpertOverrides {
        seed: a.plan_seed,
        max_step: a.max_step,
        max_lead: a.max_lead,
        exec_noise: a.exec_noise,
    };
    overrides
        .apply(base)
        .check()
        .context("invalid expert parameters")
}

/// Runs `demos`.
pub fn run(a: DemosArgs) -> Result<()> {
    if a.episodes == 0 {
        bail!("--episodes must be at least 1");
    }
    // The seeds that may run: `--episodes` of them, or up to the solved mode's cap.
    let drawn = if a.solved { SOLVED_SEED_FACTOR } else { 1 };
    let seeds = seed_range(u64::from(a.seed_start), drawn * u64::from(a.episodes))
        .context("--seed-start + --episodes")?;
    let params = expert_params(&a)?;
    if a.out.exists() && !a.force {
        bail!(
            "{} already exists; pass --force to replace it",
            a.out.display()
        );
    }

    let pb = progress::bar(u64::from(a.episodes), "demos");
    let failed = AtomicUsize::new(0);
    let t0 = Instant::now();
    let tick = |d: &pusht_sim::expert::Demo| {
        if !d.success {
            let n = failed.fetch_add(1, Ordering::Relaxed) + 1;
            pb.set_message(format!("{n} failed"));
        }
        pb.inc(1);
    };
    let run = if a.solved {
        let n = a.episodes as usize;
        make_solved_demos(&params, u64::from(a.seed_start), n, a.threads, &tick)?
    } else {
        make_demos(&params, seeds, a.threads, a.keep_failed, &tick)?
    };
    let seconds = t0.elapsed().as_secs_f64();
    pb.finish_and_clear();
    let ds = &run.dataset;
    write_dataset(ds, &a.out)?;

    let diversity = (a.diversity > 0)
        .then(|| diversity(&params, 0..a.diversity, 4, a.threads))
        .transpose()?;
    let summary = run.summary();
    let failed_seeds = run.failed_seeds();
    let threads = if a.threads == 0 {
        rayon::current_num_threads()
    } else {
        a.threads
    };
    if a.json {
        return io::print_json(&Report {
            summary: &summary,
            success_rate: summary.success_rate(),
            failed_seeds,
            written_episodes: ds.num_episodes(),
            written_steps: ds.len(),
            diversity,
            out: a.out.display().to_string(),
            threads,
            seconds,
        });
    }
    println!("{summary}");
    if let Some(d) = diversity {
        println!(
            "diversity  {:.0} % of run pairs part by > {} px ({} starts x {} planning seeds; mean path distance {:.1} px)",
            100.0 * d.parting_share,
            pusht_sim::expert::PART_PX,
            d.starts,
            d.runs,
            d.mean_max_gap_px
        );
    }
    println!(
        "time       {seconds:.1} s for {} episodes on {threads} threads ({:.3} s per episode)",
        run.demos.len(),
        seconds / run.demos.len() as f64
    );
    let dropped = if failed_seeds.is_empty() || a.keep_failed {
        String::new()
    } else {
        format!(
            "; {} failed episodes not written (seeds {failed_seeds:?})",
            failed_seeds.len()
        )
    };
    println!(
        "wrote      {} episodes, {} steps to {}{dropped}",
        ds.num_episodes(),
        ds.len(),
        a.out.display()
    );
    Ok(())
}
