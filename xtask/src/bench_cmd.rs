//! `cargo xtask bench`: micro-benchmarks printed as one JSON line.

use anyhow::{Context, Result};
use serde::Serialize;

/// `bench` subcommands.
#[derive(clap::Subcommand)]
pub enum BenchCmd {
    /// Policy decision and training-step timings of a VQ-BeT preset with random weights.
    ///
    /// Prints one JSON line of medians: `decision_ms` (one decision at batch 1 on one thread: a GPT
    /// forward and `--samples` code samples), `decision_2threads_ms` (the same with the two heads on two
    /// threads), `bid_decision_ms` (N = 20 strong + 20 weak samples on one thread) and
    /// `bid_decision_2threads_ms` (the two policies on two threads), `train_step_ms` (one phase-2
    /// training step at the preset's batch size on `--threads` threads), and `threads`; the minima
    /// of the decision and training-step times are added (robust when the machine is shared).
    Policy(PolicyArgs),
    /// Lockstep rollout throughput against batch 1, in one process on the same episodes.
    ///
    /// Random weights of the preset's architecture, TV-BID (s = 1, 12 bins), AH = 1, official noise
    /// η = 1, N = 20 strong + 20 weak, 300-step episodes, run at batch 1 and at `--batch`, alternating
    /// `--reps` times (fastest of each reported). Prints one JSON line: `batch`, `threads`, `episodes`,
    /// `episode_steps_per_s`, `decisions_per_s`, `batch1_episode_steps_per_s`, `speedup`,
    /// `records_identical`, `reps`.
    Rollouts(RolloutsArgs),
}

/// Arguments of `bench rollouts`.
#[derive(clap::Args)]
pub struct RolloutsArgs {
    /// Model preset: `official`, `cpu` or `tiny`.
    #[arg(long, default_value = "cpu", value_parser = ["official", "cpu", "tiny"])]
    preset: String,
    /// Episodes (default: threads x batch; all run 300 steps with random weights, so batches stay full).
    #[arg(long)]
    episodes: Option<usize>,
    /// Lockstep batch per thread (default: eval's DEFAULT_BATCH).
    #[arg(long, default_value_t = eval::rollouts::lockstep::DEFAULT_BATCH)]
    batch: usize,
    /// Worker threads (default: all cores).
    #[arg(long)]
    threads: Option<usize>,
    /// Alternating repetitions of each run (the fastest of each is reported).
    #[arg(long, default_value_t = 2)]
    reps: usize,
}

/// Arguments of `bench policy`.
#[derive(clap::Args)]
pub struct PolicyArgs {
    /// Model preset: `official` (reference sizes) or `cpu` (the smaller CPU recipe).
    #[arg(long, default_value = "official", value_parser = ["official", "cpu"])]
    preset: String,
    /// Samples per decision.
    #[arg(long, default_value_t = 16)]
    samples: usize,
    /// Threads for the training step (default: all cores).
    #[arg(long)]
    threads: Option<usize>,
    /// Timed decisions (median reported).
    #[arg(long, default_value_t = 300)]
    decisions: usize,
    /// Timed training steps (median reported), after 2 warm-up steps.
    #[arg(long, default_value_t = 10)]
    train_steps: usize,
}

#[derive(Serialize)]
struct PolicyReport {
    preset: String,
    samples: usize,
    decision_ms: f64,
    decision_2threads_ms: f64,
    bid_decision_ms: f64,
    bid_decision_2threads_ms: f64,
    train_step_ms: f64,
    decision_min_ms: f64,
    train_step_min_ms: f64,
    train_batch: usize,
    threads: usize,
}

/// Runs a `bench` subcommand.
pub fn run(c: BenchCmd) -> Result<()> {
    match c {
        BenchCmd::Policy(a) => policy(a),
        BenchCmd::Rollouts(a) => rollouts(a),
    }
}

fn rollouts(a: RolloutsArgs) -> Result<()> {
    let threads = a
        .threads
        .unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()));
    anyhow::ensure!(threads > 0, "--threads must be > 0");
    anyhow::ensure!(a.batch > 0, "--batch must be > 0");
    let episodes = a.episodes.unwrap_or(threads * a.batch);
    anyhow::ensure!(episodes > 0, "--episodes must be > 0");
    let cfg = vqbet::Params::preset(&a.preset)?.check()?;
    let strong = eval::rollouts::policy::VqBetPolicy::new(vqbet::bench::random_policy(&cfg, 0))?;
    let weak = eval::rollouts::policy::VqBetPolicy::new(vqbet::bench::random_policy(&cfg, 1))?;
    let r =
        eval::rollouts::bench::bench_rollouts(&strong, &weak, episodes, a.batch, threads, a.reps)?;
    crate::io::print_json(&r)
}

fn policy(a: PolicyArgs) -> Result<()> {
    use vqbet::bench;
    anyhow::ensure!(a.samples > 0, "--samples must be > 0");
    anyhow::ensure!(
        a.decisions > 0 && a.train_steps > 0,
        "--decisions and --train-steps must be > 0"
    );
    let threads = a
        .threads
        .unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()));
    anyhow::ensure!(threads > 0, "--threads must be > 0");
    let cfg = vqbet::Params::preset(&a.preset)?.check()?;
    let mut strong = bench::random_policy(&cfg, 0);
    let mut weak = bench::random_policy(&cfg, 1);
    let min = |v: &[f64]| v.iter().copied().fold(f64::INFINITY, f64::min);
    let pb = crate::progress::bar(3, "bench");
    pb.set_message("decisions");
    let decision = bench::decision_times(&mut strong, a.samples, 1, a.decisions)?;
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(2)
        .build()
        .context("starting 2 threads")?;
    strong.set_parallel_heads(true);
    let decision_2 =
        pool.install(|| bench::decision_times(&mut strong, a.samples, 1, a.decisions))?;
    strong.set_parallel_heads(false);
    pb.inc(1);
    let bid = bench::strong_weak_times(&mut strong, &mut weak, 20, a.decisions, false)?;
    let bid_2 =
        pool.install(|| bench::strong_weak_times(&mut strong, &mut weak, 20, a.decisions, true))?;
    pb.inc(1);
    pb.set_message("training steps");
    let mut tb = bench::TrainStepBench::new(&cfg, threads)?;
    let train = tb.times(2, a.train_steps)?;
    pb.finish_and_clear();
    crate::io::print_json(&PolicyReport {
        preset: a.preset,
        samples: a.samples,
        decision_ms: bench::median(&decision),
        decision_2threads_ms: bench::median(&decision_2),
        bid_decision_ms: bench::median(&bid),
        bid_decision_2threads_ms: bench::median(&bid_2),
        train_step_ms: bench::median(&train),
        decision_min_ms: min(&decision),
        train_step_min_ms: min(&train),
        train_batch: cfg.phase2.batch_size,
        threads,
    })
}
