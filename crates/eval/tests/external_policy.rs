//! The stages after training for the caller's pixel policy (what `reproduce-table1 --policy
//! lerobot:DIR` runs), on the smoke preset with a scripted pixel stand-in: no demonstrations or
//! training, the report says what was decoded, and a second run reuses the stores.

use eval::reproduce::config::ReproduceConfig;
use eval::reproduce::outcome::Outcome;
use eval::reproduce::pipeline::{Options, evaluate};
use eval::rollouts::policy::{PolicyPair, ScriptedPixelPolicy, ScriptedPolicy};
use vqbet::train::Silent;

mod common;
use common::bytes;

#[test]
fn a_callers_pixel_policy_goes_through_every_stage_after_training() {
    let root = common::tmp("external", "a");
    let mut c = ReproduceConfig::preset("smoke").unwrap();
    c.preset = "smoke-external".into();
    let cfg = c.check().unwrap();
    let strong = ScriptedPixelPolicy::default();
    let weak = ScriptedPixelPolicy(ScriptedPolicy {
        jitter_px: 60.0,
        ..ScriptedPolicy::default()
    });
    let opts = Options {
        policy: Some("a scripted pixel stand-in".into()),
        ..Options::default()
    };
    let run = || {
        evaluate(
            &cfg,
            &root,
            PolicyPair {
                strong: &strong,
                weak: &weak,
            },
            &opts,
            &mut Silent,
        )
        .unwrap()
    };
    let first = run();
    assert!(
        matches!(first.outcome, Outcome::Reported { .. }),
        "{:?}",
        first.outcome
    );
    let paths = cfg.paths(&root);
    assert!(!root.join("data").exists() && !root.join("runs").exists());
    let report = std::fs::read_to_string(paths.results.join("report.md")).unwrap();
    assert!(
        report.contains("the policy decoded is a scripted pixel stand-in"),
        "{report}"
    );
    // The one-episode recorder takes keypoints: a pixel policy's report has no rollout GIF.
    assert!(!paths.results.join("rollout-random.gif").exists());
    let tables = bytes(&paths.results.join("tables.json"));
    let second = run();
    assert!(
        second.stages.iter().all(|s| s.units_run == 0),
        "{:?}",
        second.stages
    );
    assert_eq!(bytes(&paths.results.join("tables.json")), tables);
    std::fs::remove_dir_all(&root).unwrap();
}
