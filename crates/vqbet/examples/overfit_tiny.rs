//! Trains the `tiny` preset on a synthetic toy task for a few seconds and prints the loss dropping.
//!
//! `cargo run --release -p vqbet --example overfit_tiny [-- <run folder>]`

use vqbet::synthetic::toy_demonstrations;
use vqbet::train::{TrainEvent, TrainObserver, TrainOptions, TrainOutcome, train};
use vqbet::{Params, Policy, Samples};

struct Print;

impl TrainObserver for Print {
    fn on_event(&mut self, e: &TrainEvent<'_>) {
        match e {
            TrainEvent::PhaseStarted {
                phase, total_steps, ..
            } => println!("phase {phase}: {total_steps} steps"),
            TrainEvent::Step { row, steps_per_sec }
                if row.step % 50 == 0 || row.val_loss.is_some() =>
            {
                let val = row
                    .val_loss
                    .map(|v| format!("  val {v:.4} ({:.2} px)", row.val_l1_px.unwrap_or(0.0)))
                    .unwrap_or_default();
                let px = row.recon_px.or(row.offset_l1_px).unwrap_or(0.0);
                println!(
                    "  step {:>4}  loss {:.4}  action error {px:.2} px  lr {:.1e}  {steps_per_sec:.0} steps/s{val}",
                    row.step, row.loss, row.lr
                );
            }
            TrainEvent::CodebookUsage {
                codes_used,
                tuples_used,
            } => println!("codes used per layer {codes_used:?}, tuples {tuples_used}"),
            _ => {}
        }
    }
}

fn main() -> vqbet::Result<()> {
    let dir = std::env::args()
        .nth(1)
        .map(std::path::PathBuf::from)
        .unwrap_or_else(|| std::env::temp_dir().join("vqbet-overfit-tiny"));
    let _ = std::fs::remove_dir_all(&dir);
    let demos = toy_demonstrations(24, 40, 0);
    let cfg = Params::tiny().check()?;
    let t0 = std::time::Instant::now();
    let out = train(
        &cfg,
        &demos,
        &dir,
        &TrainOptions {
            threads: 0,
            resume: false,
        },
        &mut Print,
    )?;
    println!("trained in {:.1} s -> {out:?}", t0.elapsed().as_secs_f64());
    if let TrainOutcome::Finished { strong, .. } = out {
        let mut policy = Policy::load(&strong)?;
        let w = [demos.obs[0]; 5];
        let mut s = Samples::default();
        let mut rng = <rand_chacha::ChaCha8Rng as rand::SeedableRng>::seed_from_u64(0);
        policy.sample(&[w], 4, 1.0, &mut rng, &mut s)?;
        println!(
            "first expert action {:?}, sampled first actions {:?}",
            demos.actions[0],
            (0..4).map(|i| s.chunk(0, i)[0]).collect::<Vec<_>>()
        );
    }
    Ok(())
}
