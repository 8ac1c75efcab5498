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
                if row.step % if row.phase == 1 { 50 } else { 200 } == 0 =>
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
    let mut params = Params::tiny();
    params.phase2.steps = 2000;
    let cfg = params.check()?;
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
        // Mean absolute error of a sampled chunk against the demonstrated one, over every window,
        // compared with the trivial prediction "stay at the current position".
        let mut policy = Policy::load(&strong)?;
        let mut samples = Samples::default();
        let mut rng = <rand_chacha::ChaCha8Rng as rand::SeedableRng>::seed_from_u64(0);
        let (mut err, mut stay, mut n) = (0.0f64, 0.0f64, 0usize);
        for e in 0..demos.n_episodes() {
            let r = demos.episode(e);
            for t in r.clone() {
                let mut w = [[0.0f32; vqbet::OBS_DIM]; 5];
                for (i, o) in w.iter_mut().enumerate() {
                    *o = demos.obs[(t + i + 1).saturating_sub(5).max(r.start)];
                }
                policy.sample(&[w], 1, 1.0, &mut rng, &mut samples)?;
                for (k, p) in samples.chunk(0, 0).iter().enumerate() {
                    let a = demos.actions[(t + k).min(r.end - 1)];
                    let o = demos.obs[t];
                    err += ((a[0] - p[0]).abs() + (a[1] - p[1]).abs()) as f64;
                    stay += ((a[0] - o[18]).abs() + (a[1] - o[19]).abs()) as f64;
                    n += 2;
                }
            }
        }
        println!(
            "sampled chunks vs demonstrations: {:.2} px mean absolute error (staying put: {:.2} px)",
            err / n as f64,
            stay / n as f64
        );
    }
    Ok(())
}
