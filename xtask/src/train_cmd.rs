//! `cargo xtask train`: train VQ-BeT (phase 1 RVQ, phase 2 GPT) on a Push-T zarr dataset.

use anyhow::{Context, Result, bail};
use indicatif::ProgressBar;
use std::path::{Path, PathBuf};

use vqbet::train::{CheckpointKind, TrainEvent, TrainObserver, TrainOptions, TrainOutcome};

use crate::progress::{bar, say};

/// Arguments of `train`.
#[derive(clap::Args)]
#[command(
    long_about = "Train VQ-BeT on a Push-T dataset in the diffusion_policy zarr layout (ours from \
`cargo xtask demos`, or pusht_cchi_v7_replay.zarr). Phase 1 fits the residual VQ-VAE on action chunks, \
phase 2 the GPT and heads. The run folder gets config.toml, loss.csv, loss.svg, periodic checkpoints, \
weak.safetensors (early phase-2 checkpoint, the weak policy of forward contrast) and strong.safetensors \
(final). Ctrl-C saves a resumable checkpoint; --resume continues bit-identically."
)]
pub struct TrainArgs {
    /// Dataset (zarr directory).
    #[arg(long)]
    data: PathBuf,
    /// Configuration TOML (e.g. configs/vqbet-cpu.toml); overrides --preset.
    #[arg(long)]
    config: Option<PathBuf>,
    /// Built-in configuration when no --config is given: cpu, official or tiny.
    #[arg(long, default_value = "cpu")]
    preset: String,
    /// Run folder.
    #[arg(long, default_value = "runs/vqbet")]
    out: PathBuf,
    /// Continue the run found in --out.
    #[arg(long)]
    resume: bool,
    /// Worker threads (0 = all cores; results do not depend on it).
    #[arg(long, default_value_t = 0)]
    threads: usize,
}

/// Shows training progress on a bar and stops on Ctrl-C.
pub struct BarObserver {
    pb: ProgressBar,
    quiet: bool,
}

impl BarObserver {
    /// A hidden bar until the first phase starts.
    pub fn new(quiet: bool) -> Self {
        Self {
            pb: ProgressBar::hidden(),
            quiet,
        }
    }
}

impl TrainObserver for BarObserver {
    fn on_event(&mut self, event: &TrainEvent<'_>) {
        match event {
            TrainEvent::PhaseStarted {
                phase,
                start_step,
                total_steps,
            } => {
                self.pb.finish_and_clear();
                self.pb = bar(
                    *total_steps as u64,
                    if *phase == 1 {
                        "phase 1 RVQ"
                    } else {
                        "phase 2 GPT"
                    },
                );
                self.pb.set_position(*start_step as u64);
            }
            TrainEvent::Step { row, steps_per_sec } => {
                self.pb.set_position(row.step as u64);
                let val = row
                    .val_loss
                    .map_or(String::new(), |v| format!(" val {v:.4}"));
                let px = row
                    .offset_l1_px
                    .or(row.recon_px)
                    .map_or(String::new(), |v| format!(" {v:.1}px"));
                self.pb.set_message(format!(
                    "loss {:.4}{px}{val} lr {:.2e} {:.1} steps/s",
                    row.loss, row.lr, steps_per_sec
                ));
            }
            TrainEvent::CodebookUsage {
                codes_used,
                tuples_used,
            } => {
                if !self.quiet {
                    say(
                        &self.pb,
                        format!(
                            "codebook usage: {codes_used:?} codes per layer, {tuples_used} tuples"
                        ),
                    );
                }
            }
            TrainEvent::CheckpointSaved { path, kind } => {
                if !self.quiet && *kind != CheckpointKind::Periodic {
                    say(
                        &self.pb,
                        format!("saved {kind:?} checkpoint {}", path.display()),
                    );
                }
            }
            TrainEvent::Resumed { path, phase, step } => {
                say(
                    &self.pb,
                    format!(
                        "resuming from {} (phase {phase}, step {step})",
                        path.display()
                    ),
                );
            }
        }
    }

    fn should_stop(&mut self) -> bool {
        crate::interrupt::requested()
    }
}

impl Drop for BarObserver {
    fn drop(&mut self) {
        self.pb.finish_and_clear();
    }
}

/// Loads a configuration from a TOML file or a preset name.
pub fn load_config(config: Option<&Path>, preset: &str) -> Result<vqbet::ValidConfig> {
    let params = match config {
        Some(p) => vqbet::Params::load(p).with_context(|| format!("--config {}", p.display()))?,
        None => vqbet::Params::preset(preset).context("--preset")?,
    };
    params.check().context("invalid training configuration")
}

/// Runs `train`.
pub fn run(a: TrainArgs) -> Result<()> {
    let cfg = load_config(a.config.as_deref(), &a.preset)?;
    let ds = pusht_sim::dataset::PushTDataset::read(&a.data)
        .with_context(|| format!("--data {}", a.data.display()))?;
    let demos = eval::reproduce::bridge::demonstrations(&ds)?;
    crate::interrupt::flag();
    let start = std::time::Instant::now();
    let mut obs = BarObserver::new(false);
    let outcome = vqbet::train::train(
        &cfg,
        &demos,
        &a.out,
        &TrainOptions {
            threads: a.threads,
            resume: a.resume,
        },
        &mut obs,
    )?;
    drop(obs);
    match outcome {
        TrainOutcome::Finished { strong, weak } => {
            eprintln!(
                "trained in {:.1} min: strong {} weak {}",
                start.elapsed().as_secs_f64() / 60.0,
                strong.display(),
                weak.display()
            );
            Ok(())
        }
        TrainOutcome::Stopped { checkpoint } => bail!(
            "interrupted; resumable checkpoint {} (rerun with --resume)",
            checkpoint.display()
        ),
    }
}
