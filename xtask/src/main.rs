//! `cargo xtask <cmd>`: the one command-line interface of the TV-BID workspace.
//!
//! Wiring only: every subcommand parses its arguments, calls into a library crate and prints the result.
//! Logic lives in the crates (`tvd`, `bid`, `pusht-sim`, `vqbet`, `eval`).

use clap::{Parser, Subcommand};

mod bench_cmd;
mod bid_cmd;
mod compare_cmd;
mod dataset_cmd;
mod demos_cmd;
mod eval_cmd;
mod interrupt;
mod io;
mod policy_cmd;
mod progress;
mod regime_cmd;
mod reproduce_cmd;
mod sampling_args;
mod sim_cmd;
mod slurm_cmd;
mod tidy_cmd;
mod train_cmd;

/// TV-BID reproduction toolkit: Push-T simulator, planning expert, VQ-BeT training, BID decoding, evaluation.
#[derive(Parser)]
#[command(name = "cargo xtask", version, about, long_about = None)]
struct Cli {
    #[command(subcommand)]
    cmd: Cmd,
}

#[derive(Subcommand)]
enum Cmd {
    /// Score candidate chunks with a BID selector (JSON on stdin, JSON on stdout).
    #[command(subcommand)]
    Bid(bid_cmd::BidCmd),
    /// Push-T simulator utilities: rollouts, coverage, resets, rendering (JSON in/out).
    #[command(subcommand)]
    Sim(sim_cmd::SimCmd),
    /// Generate expert demonstrations into a zarr dataset (diffusion_policy layout).
    Demos(demos_cmd::DemosArgs),
    /// Inspect or replay a Push-T zarr dataset.
    #[command(subcommand)]
    Dataset(dataset_cmd::DatasetCmd),
    /// Train a VQ-BeT policy (strong and weak checkpoints) on a dataset.
    Train(train_cmd::TrainArgs),
    /// Evaluate a checkpoint on Push-T with a selector.
    Eval(eval_cmd::EvalArgs),
    /// Micro-benchmarks printed as one JSON line.
    #[command(subcommand)]
    Bench(bench_cmd::BenchCmd),
    /// Serve a policy over JSON lines on stdin/stdout.
    #[command(subcommand)]
    Policy(policy_cmd::PolicyCmd),
    /// End to end: demonstrations, training, sweep, Tables 1-2, Figures 1-2, report.
    #[command(name = "reproduce-table1")]
    ReproduceTable1(reproduce_cmd::ReproduceArgs),
    /// Merge shard result stores into one.
    Merge(reproduce_cmd::MergeArgs),
    /// Regime study: train and evaluate demonstration / training configurations on one grid
    Regime(regime_cmd::RegimeArgs),
    /// Two reproductions side by side: Table 1, Table 2 with the spread, verdicts, success vs η
    Compare(compare_cmd::CompareArgs),
    /// Repository hygiene checks (same as the tidy test).
    Tidy,
}

fn main() -> std::process::ExitCode {
    let cli = Cli::parse();
    // A mistyped or unavailable TVBID_SIMD would otherwise silently fall back to the best level.
    if let Some(Err(e)) = vqbet::simd::env_level() {
        eprintln!("error: {e}");
        return std::process::ExitCode::FAILURE;
    }
    let result = match cli.cmd {
        Cmd::Bid(c) => bid_cmd::run(c),
        Cmd::Sim(c) => sim_cmd::run(c),
        Cmd::Demos(a) => demos_cmd::run(a),
        Cmd::Dataset(c) => dataset_cmd::run(c),
        Cmd::Train(a) => train_cmd::run(a),
        Cmd::Eval(a) => eval_cmd::run(a),
        Cmd::Bench(c) => bench_cmd::run(c),
        Cmd::Policy(c) => policy_cmd::run(c),
        Cmd::ReproduceTable1(a) => reproduce_cmd::run(a),
        Cmd::Merge(a) => reproduce_cmd::merge(a),
        Cmd::Regime(a) => regime_cmd::run(a),
        Cmd::Compare(a) => compare_cmd::run(a),
        Cmd::Tidy => tidy_cmd::run(),
    };
    match result {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {}", one_line(&e));
            std::process::ExitCode::FAILURE
        }
    }
}

/// The error and its causes on one line, `outer: cause: …`, leaving out a cause whose text the line
/// already holds (library errors often print their source inline as well as exposing it).
fn one_line(e: &anyhow::Error) -> String {
    let mut line = String::new();
    for cause in e.chain() {
        let text = cause.to_string();
        if line.contains(&text) {
            continue;
        }
        if !line.is_empty() {
            line.push_str(": ");
        }
        line.push_str(&text);
    }
    line
}
