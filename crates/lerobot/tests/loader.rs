//! Checkpoint folders: both layouts load to the same network, and every defect of a folder is an
//! error naming the file, field or tensor.

mod common;

use std::path::Path;

use common::{frames, small, temp_dir};
use lerobot_vqbet::config::Layout;
use lerobot_vqbet::random::{random_tensors, to_bytes, write_folder};
use lerobot_vqbet::{Model, WEIGHTS_FILE};

/// An edit of a parsed `config.json`.
type Edit = Box<dyn Fn(&mut serde_json::Value)>;

fn load_err(dir: &Path) -> String {
    Model::load(dir).map(|_| ()).unwrap_err().to_string()
}

fn rewrite_config(dir: &Path, edit: impl FnOnce(&mut serde_json::Value)) {
    let p = dir.join("config.json");
    let mut v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&p).unwrap()).unwrap();
    edit(&mut v);
    std::fs::write(&p, serde_json::to_string(&v).unwrap()).unwrap();
}

#[test]
fn both_layouts_load_the_same_network() {
    let (f, s) = frames();
    let w: Vec<&[u8]> = f.iter().map(|x| x.as_slice()).collect();
    let mut outs = Vec::new();
    for layout in [Layout::Y2024, Layout::V04] {
        let dir = temp_dir(&format!("layout-{layout:?}"));
        let cfg = small(layout);
        write_folder(&dir, &cfg, 8).unwrap();
        let m = Model::load(&dir).unwrap();
        assert_eq!(m.cfg, cfg);
        let t = m.trace(&w, &s).unwrap();
        outs.push((t.gpt, m.chunk_at(&t.heads, 4, &[1, 2])));
        std::fs::remove_dir_all(&dir).unwrap();
    }
    // The two generations' min-max formulas differ by their epsilon only.
    for (a, b) in outs[0]
        .0
        .iter()
        .zip(&outs[1].0)
        .chain(outs[0].1.iter().zip(&outs[1].1))
    {
        assert!((a - b).abs() <= 1e-4 * b.abs().max(1.0), "{a} vs {b}");
    }
}

#[test]
fn lerobots_own_processor_files_and_config_load() {
    // Written by LeRobot 0.4.4 itself (scripts/lerobot_parity.py): config.json and the processors.
    let proc = common::data().join("processors");
    let cfg = lerobot_vqbet::config::Config::parse(
        &std::fs::read_to_string(proc.join("config.json")).unwrap(),
        &proc.join("config.json"),
    )
    .unwrap();
    let mut want = lerobot_vqbet::config::Config::pusht(Layout::V04);
    want.temperature = cfg.temperature;
    assert_eq!(cfg, want);
    let stats = lerobot_vqbet::stats::Stats::from_processors(&cfg, &proc).unwrap();
    assert_eq!(stats.action.a, vec![12.0, 25.0]);
    assert_eq!(stats.image.a, vec![0.5; 3]);
}

#[test]
fn missing_unexpected_and_misshapen_tensors_are_named() {
    let cfg = small(Layout::V04);
    let dir = temp_dir("tensors");
    write_folder(&dir, &cfg, 1).unwrap();
    let full = random_tensors(&cfg, 1);
    let write = |t: &[lerobot_vqbet::random::RawTensor]| {
        std::fs::write(dir.join(WEIGHTS_FILE), to_bytes(t)).unwrap()
    };

    let missing: Vec<_> = full
        .iter()
        .filter(|t| t.0 != "vqbet.policy.transformer.h.1.ln_2.bias")
        .cloned()
        .collect();
    write(&missing);
    let e = load_err(&dir);
    assert!(
        e.contains("vqbet.policy.transformer.h.1.ln_2.bias") && e.contains("missing"),
        "{e}"
    );

    let mut extra = full.clone();
    extra.push((
        "vqbet.extra_head.weight".into(),
        safetensors::Dtype::F32,
        vec![1],
        vec![0; 4],
    ));
    write(&extra);
    let e = load_err(&dir);
    assert!(
        e.contains("vqbet.extra_head.weight") && e.contains("unexpected"),
        "{e}"
    );

    let mut shaped = full.clone();
    let i = shaped
        .iter()
        .position(|t| t.0 == "vqbet.action_token")
        .unwrap();
    shaped[i].2 = vec![1, 2, cfg.gpt_input_dim / 2];
    write(&shaped);
    let e = load_err(&dir);
    assert!(
        e.contains("vqbet.action_token") && e.contains("shape"),
        "{e}"
    );

    std::fs::write(dir.join(WEIGHTS_FILE), b"not safetensors").unwrap();
    assert!(load_err(&dir).contains("safetensors"));
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn unsupported_or_missing_config_values_and_files_are_named() {
    let cfg = small(Layout::V04);
    let dir = temp_dir("config");
    write_folder(&dir, &cfg, 1).unwrap();
    let original = std::fs::read_to_string(dir.join("config.json")).unwrap();
    let cases: Vec<(&str, Edit)> = vec![
        (
            "vision_backbone",
            Box::new(|v| v["vision_backbone"] = "resnet34".into()),
        ),
        (
            "sequentially_select",
            Box::new(|v| v["sequentially_select"] = true.into()),
        ),
        (
            "gpt_n_layer",
            Box::new(|v| {
                v.as_object_mut().unwrap().remove("gpt_n_layer");
            }),
        ),
        (
            "crop_shape",
            Box::new(|v| v["crop_shape"] = serde_json::json!([100, 84])),
        ),
        (
            "normalization_mapping.STATE",
            Box::new(|v| v["normalization_mapping"]["STATE"] = "QUANTILES".into()),
        ),
        (
            "input_features",
            Box::new(|v| {
                v["input_features"]["observation.image2"] =
                    v["input_features"]["observation.image"].clone();
            }),
        ),
        ("type", Box::new(|v| v["type"] = "act".into())),
    ];
    for (field, edit) in cases {
        std::fs::write(dir.join("config.json"), &original).unwrap();
        rewrite_config(&dir, edit);
        let e = load_err(&dir);
        assert!(
            e.contains(field) && e.contains("config.json"),
            "{field}: {e}"
        );
    }
    std::fs::write(dir.join("config.json"), &original).unwrap();
    rewrite_config(&dir, |v| v["gpt_n_layer"] = 3.into());
    let e = load_err(&dir);
    assert!(
        e.contains("vqbet.policy.transformer.h.2") && e.contains("missing"),
        "{e}"
    );

    std::fs::write(dir.join("config.json"), &original).unwrap();
    std::fs::remove_file(dir.join("policy_postprocessor.json")).unwrap();
    assert!(load_err(&dir).contains("policy_postprocessor.json"));
    std::fs::remove_file(dir.join("config.json")).unwrap();
    assert!(load_err(&dir).contains("config.json"));
    std::fs::remove_dir_all(&dir).unwrap();
}
