//! The preset files in the repository's `configs/` folder are the built-in presets: each parses back to
//! its preset and is exactly what `--print-config` prints (regenerate one with
//! `cargo xtask reproduce-table1 --preset NAME --print-config > configs/NAME.toml`).

use eval::reproduce::config::ReproduceConfig;
use eval::reproduce::config::presets::PRESETS;

#[test]
fn config_files_are_the_built_in_presets() {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../configs");
    for name in PRESETS {
        let path = dir.join(format!("{name}.toml"));
        let text = std::fs::read_to_string(&path)
            .unwrap_or_else(|e| panic!("{}: {e} (the preset's file is missing)", path.display()));
        let preset = ReproduceConfig::preset(name).unwrap();
        assert_eq!(
            ReproduceConfig::from_toml_str(&text).unwrap(),
            preset,
            "{} differs from the built-in preset",
            path.display()
        );
        assert_eq!(
            text,
            preset.to_documented_toml(),
            "{} is not what --print-config prints: regenerate it",
            path.display()
        );
        preset.check().unwrap();
    }
}

/// `quick` and `paper` train the configuration the diversity screen chose, so the screen's entry and the
/// presets share their demonstrations and checkpoints (one training serves both).
#[test]
fn the_screen_chose_what_quick_trains() {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../configs");
    let text = std::fs::read_to_string(dir.join("regime-diversity.toml")).unwrap();
    let study = eval::reproduce::regime::spec::StudyFile::from_toml_str(&text)
        .unwrap()
        .check()
        .unwrap();
    let chosen = study
        .entries
        .iter()
        .find(|e| e.name == "dart12-gt")
        .expect("the screen has the chosen configuration");
    let root = std::path::Path::new("r");
    let quick = ReproduceConfig::preset("quick").unwrap().check().unwrap();
    let (a, b) = (chosen.config.paths(root), quick.paths(root));
    assert_eq!(a.dataset, b.dataset);
    assert_eq!(a.run_dir, b.run_dir);
    let paper = ReproduceConfig::preset("paper").unwrap();
    assert_eq!(paper.demos, quick.demos);
    assert_eq!(paper.train.loss, quick.train.loss);
    // The screen's reference configuration is not what `quick` trains.
    let reference = study.entries.iter().find(|e| e.name == "dart12").unwrap();
    assert_ne!(reference.config.paths(root).run_dir, b.run_dir);
}

/// The fast-expert presets are `quick` and `paper` of before the screen: the fast expert's
/// demonstrations and the `cpu` recipe with offsets at sampled codes, each beside its successor in the
/// successor's report.
#[test]
fn the_fast_expert_presets_keep_the_old_regime() {
    let root = std::path::Path::new("r");
    let p = |n: &str| ReproduceConfig::preset(n).unwrap();
    let (qf, pf) = (p("quick-fast-expert"), p("paper-fast-expert"));
    assert_eq!(qf.demos, pf.demos);
    assert_eq!(qf.demos.expert.exec_noise, 4.0);
    assert!(!qf.demos.solved);
    assert_eq!(pf.train, vqbet::Params::cpu());
    assert_eq!(qf.train.loss, vqbet::Params::cpu().loss);
    let paths = |c: &ReproduceConfig| c.check().unwrap().paths(root);
    assert_eq!(paths(&qf).dataset, paths(&pf).dataset);
    assert_ne!(paths(&qf).dataset, paths(&p("quick")).dataset);
    assert_eq!(
        p("quick").report.compare_with.as_deref(),
        Some("quick-fast-expert")
    );
    assert_eq!(
        p("paper").report.compare_with.as_deref(),
        Some("paper-fast-expert")
    );
}
