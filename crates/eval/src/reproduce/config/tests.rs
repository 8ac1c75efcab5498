//! Tests of the reproduction's configuration: presets, checks, cache keys and unit lists.

use super::presets::{PRESETS, QUICK_TRAIN_STEPS};
use super::*;
use crate::protocol::claims::PAPER_TV_BID;
use crate::protocol::selection::{Family, Selection};
use crate::protocol::stages::Stage;
use std::path::Path;

fn paths(c: &ReproduceConfig) -> paths::Paths {
    c.check().unwrap().paths(Path::new("r"))
}

#[test]
fn presets_are_valid_and_round_trip() {
    for name in PRESETS {
        let c = ReproduceConfig::preset(name).unwrap();
        c.check().unwrap();
        assert_eq!(ReproduceConfig::from_toml_str(&c.to_toml()).unwrap(), c);
        assert_eq!(
            ReproduceConfig::from_toml_str(&c.to_documented_toml()).unwrap(),
            c
        );
    }
    assert!(ReproduceConfig::preset("full").is_err());
}

#[test]
fn cache_keys_follow_the_stages_they_depend_on() {
    let a = ReproduceConfig::preset("quick").unwrap();
    let mut b = a.clone();
    b.eval.block += 1;
    let (pa, pb) = (paths(&a), paths(&b));
    assert_eq!(pa.dataset, pb.dataset);
    assert_eq!(pa.run_dir, pb.run_dir);
    assert_ne!(pa.results, pb.results);
    let mut c = a.clone();
    c.demos.episodes += 1;
    let pc = paths(&c);
    assert_ne!(pa.dataset, pc.dataset);
    assert_ne!(pa.run_dir, pc.run_dir);
    let mut d = a.clone();
    d.demos.expert.exec_noise += 1.0;
    assert_ne!(pa.dataset, paths(&d).dataset);
}

#[test]
fn unknown_and_bad_fields_are_named() {
    let c = ReproduceConfig::preset("quick").unwrap();
    let text = c.to_toml().replace("[demos]", "[demos]\nepisodez = 3");
    assert!(
        ReproduceConfig::from_toml_str(&text)
            .unwrap_err()
            .to_string()
            .contains("episodez")
    );
    let msg = |c: &ReproduceConfig| c.check().unwrap_err().to_string();
    let mut bad = c.clone();
    bad.tuning.bins = vec![0];
    assert!(msg(&bad).starts_with("tuning.bins:"), "{}", msg(&bad));
    let mut bad = c.clone();
    bad.protocol.test.episodes = bad.protocol.stride + 1;
    assert!(
        msg(&bad).starts_with("protocol.test.episodes:") && msg(&bad).contains("stride"),
        "{}",
        msg(&bad)
    );
    let mut bad = c.clone();
    bad.test.ah = vec![2];
    assert!(
        msg(&bad).starts_with("test.ah: value 2 has no tuning"),
        "{}",
        msg(&bad)
    );
    let mut bad = c.clone();
    bad.test.eta = vec![-1.0];
    assert!(msg(&bad).starts_with("test.eta:"), "{}", msg(&bad));
    let mut bad = c.clone();
    bad.demos.expert.exec_noise = -2.0;
    assert!(
        msg(&bad).starts_with("demos.expert:") && msg(&bad).contains("exec_noise"),
        "{}",
        msg(&bad)
    );
    let mut bad = c.clone();
    bad.eval.rollout.temperature = 0.0;
    assert!(
        msg(&bad).starts_with("eval.rollout.temperature:"),
        "{}",
        msg(&bad)
    );
    let mut bad = c.clone();
    bad.eval.rollout.noise.scheme = crate::rollouts::noise::NoiseScheme::Official { window: 0 };
    assert!(
        msg(&bad).starts_with("eval.rollout.noise.window:"),
        "{}",
        msg(&bad)
    );
}

#[test]
fn test_rows_share_the_cells_where_eta_meets_table1() {
    let c = ReproduceConfig::preset("paper").unwrap();
    let fixed = c.test_configs(None);
    let keys: std::collections::BTreeSet<String> = fixed.iter().map(RunConfig::key).collect();
    assert_eq!(keys.len(), fixed.len(), "no cell twice");
    // Per AH: 3 Table 1 levels × fixed rows (8 at AH = 1, 7 without temporal ensembling at AH = 3)
    // plus the 3 η levels that are not Table 1 levels × 3 η rows.
    assert_eq!(fixed.len(), (3 * 8 + 3 * 3) + (3 * 7 + 3 * 3));
    assert!(
        !fixed
            .iter()
            .any(|c| c.ah == 3 && c.selector == SelectorSpec::TemporalEnsemble)
    );
    let sel = |ah, family, spec| Selection {
        ah,
        family,
        spec,
        mean_success: 0.0,
        per_noise: vec![],
        candidates: 1,
        runner_up: None,
    };
    // A tuned TV-BID equal to the fixed paper configuration adds cells only on the η axis' levels
    // that Table 1's rows lack; a different SW-BID adds one per level at AH = 1.
    let sw = SelectorSpec::SwBid {
        s: 2.0,
        bins: 8,
        window: 3,
    };
    let sels = [
        sel(1, Family::TvBid, PAPER_TV_BID),
        sel(3, Family::TvBid, PAPER_TV_BID),
        sel(1, Family::SwBid, sw),
    ];
    let all = c.test_configs(Some(&sels));
    assert_eq!(all.len(), fixed.len() + 2 * 3 + 6);
    assert!(all.iter().filter(|c| c.selector == sw).all(|c| c.ah == 1));
    // Units: seeds × blocks per configuration.
    assert_eq!(c.test_units(None).len(), fixed.len() * 3 * 20);
}

#[test]
fn quick_trains_the_cpu_model_for_its_own_steps() {
    let q = ReproduceConfig::preset("quick").unwrap();
    let mut cpu = vqbet::Params::cpu();
    (cpu.phase1.steps, cpu.phase2.steps) = QUICK_TRAIN_STEPS;
    assert_eq!(
        ReproduceConfig::preset("quick-fast-expert").unwrap().train,
        cpu
    );
    // The screen's choice: the same recipe with the offsets read at the ground-truth codes.
    cpu.loss.offset_codes = vqbet::OffsetCodes::GroundTruth;
    assert_eq!(q.train, cpu);
    assert_eq!(q.demos.episodes, 200);
    assert!(q.protocol.test.seeds >= 3 && q.protocol.test.episodes >= 100);
    let p = ReproduceConfig::preset("paper").unwrap();
    assert!(p.protocol.test.seeds * p.protocol.test.episodes >= 600);
    assert!(p.protocol.tuning.seeds >= 3 && p.protocol.tuning.episodes >= 50);
    assert_eq!(p.tuning, TuningSpec::paper());
    // 16 TV-BID configurations per noise level at both AH, 64 SW-BID at AH = 1.
    assert_eq!(p.tuning.configs().len(), 3 * (16 + 64) + 3 * 16);
}

#[test]
fn rollouts_start_from_the_stage_start_states() {
    let c = ReproduceConfig::preset("smoke").unwrap().check().unwrap();
    let u = c.tuning_units()[0];
    assert!(Family::TvBid.contains(&u.config.selector));
    let r = c.run_for(Stage::Tuning, &u).unwrap();
    assert_eq!(r.rollout().env_seed_start, 200_000 + u.seed * 200);
    let mut v = c.test_units(None)[1];
    let r = c.run_for(Stage::Test, &v).unwrap();
    let r = r.rollout();
    assert_eq!((r.ah, r.noise.level), (v.config.ah, v.config.noise));
    assert_eq!(r.env_seed_start, 100_000 + v.seed * 200);
    v.seed = 9;
    assert!(c.run_for(Stage::Test, &v).is_err());
}

/// A misspelt key is an error in every section of the file, nested ones and the first of each array
/// of tables included (`[eval.rollout]`, its noise, `[demos.expert.env]` and the execution-noise
/// schedule once ignored one silently, so a typo ran the default).
#[test]
fn a_typo_in_any_section_is_an_error_naming_it() {
    let text = ReproduceConfig::preset("quick").unwrap().to_toml();
    let sections: Vec<&str> = text.lines().filter(|l| l.starts_with('[')).collect();
    assert!(sections.len() > 15, "{sections:?}");
    for section in sections {
        let edited = text.replacen(
            &format!("{section}\n"),
            &format!("{section}\nzz_typo = 1\n"),
            1,
        );
        let err = ReproduceConfig::from_toml_str(&edited)
            .err()
            .unwrap_or_else(|| panic!("a typo in {section} was accepted"));
        assert!(err.to_string().contains("zz_typo"), "{section}: {err}");
    }
}
