//! The whole protocol (tuning sweep, selection, test sweep, report) on the hand-written
//! `ScriptedPolicy`, no trained model: `eval::reproduce::pipeline::evaluate` with the `smoke` preset's
//! settings, then Table 1 and the paired claims printed.
//!
//! `cargo run --release -p eval --example scripted_protocol [ROOT]` (default: a temporary folder)

use eval::reproduce::config::ReproduceConfig;
use eval::reproduce::outcome::Outcome;
use eval::reproduce::pipeline::{Options, evaluate};
use eval::rollouts::policy::{PolicyPair, ScriptedPolicy};

fn main() -> eval::Result<()> {
    let root = std::env::args().nth(1).map_or_else(
        || std::env::temp_dir().join(format!("scripted-protocol-{}", std::process::id())),
        std::path::PathBuf::from,
    );
    let mut cfg = ReproduceConfig::preset("smoke")?;
    cfg.preset = "scripted".into();
    cfg.eval.rollout.max_steps = 150;
    let cfg = cfg.check()?;
    let strong = ScriptedPolicy::default();
    let weak = ScriptedPolicy {
        jitter_px: 80.0,
        ..ScriptedPolicy::default()
    };
    let run = evaluate(
        &cfg,
        &root,
        PolicyPair {
            strong: &strong,
            weak: &weak,
        },
        &Options::default(),
        &mut vqbet::train::Silent,
    )?;
    if let Outcome::Reported { report, files } = run.outcome {
        println!("{}\n{}", report.table1_markdown(), report.claims_markdown());
        println!("report: {}", files.html.display());
    }
    Ok(())
}
