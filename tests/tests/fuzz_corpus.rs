//! Replays every kept fuzz input on stable: each target's minimised corpus (`fuzz/corpus/<target>/`)
//! and every input that once crashed it (`fuzz/regressions/<target>/`) goes through the same harness
//! the target runs (`integration_tests::boundaries`), which must not panic.

use std::path::{Path, PathBuf};

use integration_tests::boundaries::TARGETS;

fn fuzz_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../fuzz")
}

/// The files of `dir`, sorted (none when it does not exist).
fn inputs(dir: &Path) -> Vec<PathBuf> {
    let mut files: Vec<PathBuf> = std::fs::read_dir(dir)
        .map(|d| d.filter_map(|e| e.ok().map(|e| e.path())).collect())
        .unwrap_or_default();
    files.retain(|p| p.is_file());
    files.sort();
    files
}

#[test]
fn every_kept_fuzz_input_replays_without_a_panic() {
    let mut failures = Vec::new();
    let mut counts = Vec::new();
    for (name, run) in TARGETS {
        let corpus = inputs(&fuzz_dir().join("corpus").join(name));
        let regressions = inputs(&fuzz_dir().join("regressions").join(name));
        assert!(!corpus.is_empty(), "fuzz/corpus/{name} holds no input");
        for path in corpus.iter().chain(&regressions) {
            let bytes = std::fs::read(path).expect("readable input");
            if std::panic::catch_unwind(|| run(&bytes)).is_err() {
                failures.push(path.display().to_string());
            }
        }
        counts.push(format!("{name}: {}+{}", corpus.len(), regressions.len()));
    }
    assert!(failures.is_empty(), "inputs that panic: {failures:#?}");
    eprintln!("replayed (corpus+regressions) {}", counts.join(", "));
}

#[test]
fn the_fuzz_crate_has_one_target_per_harness() {
    let manifest = std::fs::read_to_string(fuzz_dir().join("Cargo.toml")).expect("fuzz/Cargo.toml");
    for (name, _) in TARGETS {
        assert!(
            manifest.contains(&format!("name = \"{name}\"")),
            "fuzz/Cargo.toml has no [[bin]] {name}"
        );
        let target = fuzz_dir().join("fuzz_targets").join(format!("{name}.rs"));
        let text = std::fs::read_to_string(&target).expect("the target's source");
        assert!(
            text.contains(&format!("boundaries::{name}(data)")),
            "{}",
            target.display()
        );
    }
}

/// Writes the seed inputs of every target into `fuzz/corpus/<target>/` (what `cargo fuzz cmin` then
/// minimises): `cargo test --release -p integration-tests --test fuzz_corpus -- --ignored`.
#[test]
#[ignore = "regenerates the seed corpus"]
fn write_seed_corpus() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    let put = |target: &str, name: &str, bytes: &[u8]| {
        let dir = fuzz_dir().join("corpus").join(target);
        std::fs::create_dir_all(&dir).unwrap();
        std::fs::write(dir.join(format!("seed-{name}")), bytes).unwrap();
    };
    for entry in std::fs::read_dir(root.join("configs")).unwrap() {
        let path = entry.unwrap().path();
        if path.extension().is_some_and(|e| e == "toml") {
            let name = path.file_name().unwrap().to_string_lossy().into_owned();
            put("config", &name, &std::fs::read(&path).unwrap());
        }
    }
    seeds::stores(&put);
    seeds::serve(&put);
    seeds::requests(&put);
    seeds::checkpoint(&put);
    seeds::dataset(&put);
}

/// The seed inputs other than the shipped configurations.
mod seeds {
    use eval::rollouts::records::{EpisodeResult, UnitRecord};
    use eval::rollouts::spec::{RunConfig, SelectorSpec, WorkUnit};

    type Put<'a> = &'a dyn Fn(&str, &str, &[u8]);

    fn record(seed: u64, episodes: usize, win: bool) -> String {
        let unit = WorkUnit {
            config: RunConfig {
                ah: 2,
                noise: 0.5,
                selector: SelectorSpec::TvBid { s: 1.0, bins: 12 },
                temperature: None,
            },
            seed,
            first_episode: 0,
            episodes,
        };
        let rec = UnitRecord {
            key: unit.key(),
            unit,
            episodes: (0..episodes)
                .map(|i| EpisodeResult {
                    episode: i,
                    env_seed: 100 + i as u64,
                    success: win,
                    steps: 40,
                    max_coverage: 0.75,
                    final_coverage: 0.5,
                    decisions: 20,
                    mean_tvd: Some(0.25),
                    mean_sigma: Some(0.2),
                    mean_latent_diff: None,
                    noise_size: None,
                    multimodal_share: None,
                    diversity: None,
                })
                .collect(),
        };
        serde_json::to_string(&rec).unwrap()
    }

    pub fn stores(put: Put<'_>) {
        let (a, b, c) = (record(0, 2, true), record(1, 1, false), record(0, 2, false));
        put("store", "one", format!("{a}\n{b}\n").as_bytes());
        put(
            "store",
            "torn",
            format!("{a}\n{}", &b[..b.len() / 2]).as_bytes(),
        );
        put("store", "merge", format!("{a}\n\0{b}\n{a}\n").as_bytes());
        put("store", "conflict", format!("{a}\n\0{c}\n").as_bytes());
    }

    fn obs(t: usize) -> serde_json::Value {
        let o: Vec<Vec<f32>> = (0..5)
            .map(|k| {
                (0..20)
                    .map(|i| 150.0 + (7 * (t + k) + 11 * i) as f32)
                    .collect()
            })
            .collect();
        serde_json::json!(o)
    }

    pub fn serve(put: Put<'_>) {
        let one = |s: &str, t: usize, mode: &str| serde_json::json!({"session": s, "obs": obs(t), "reset": t == 0, "mode": mode});
        let lines = [
            one("a", 0, "select"),
            one("a", 1, "select"),
            one("b", 0, "samples"),
            serde_json::json!({"batch": [one("c", 0, "select"), one("d", 0, "select"), one("a", 2, "select")]}),
            serde_json::json!({"session": "a", "obs": obs(3), "prior": vec![[200.0, 210.0]; 3]}),
            one("e", 0, "select"),
            one("f", 0, "select"),
        ];
        let mut text: String = lines.iter().map(|l| format!("{l}\n")).collect();
        put("serve", "sessions", text.as_bytes());
        text.push_str("not json\n\n{\"obs\": [[1.0]]}\r\n{\"batch\": []}\n");
        put("serve", "mixed", text.as_bytes());
        // A pixel policy's requests: simulator states (the harness serves every input to both kinds).
        let states: Vec<[f64; 5]> = (0..5)
            .map(|t| [100.0 + t as f64, 200.0, 300.0, 310.0, 0.5])
            .collect();
        let lines = [
            serde_json::json!({"session": "a", "states": states}),
            serde_json::json!({"session": "a", "states": states, "mode": "samples"}),
            serde_json::json!({"batch": [{"session": "b", "states": states}, {"session": "c", "states": states, "reset": true}]}),
            serde_json::json!({"session": "a", "states": states, "obs": [obs(0)]}),
            serde_json::json!({"states": vec![[1e5; 5]; 5]}),
        ];
        let text: String = lines.iter().map(|l| format!("{l}\n")).collect();
        put("serve", "states", text.as_bytes());
    }

    pub fn requests(put: Put<'_>) {
        let rollout = serde_json::json!({
            "init": [100.0, 120.0, 300.0, 280.0, 0.7],
            "actions": [[110.0, 125.0], [150.0, 160.0], [260.0, 250.0], [300.0, 270.0]],
            "order": "exact",
        });
        put("sim_rollout", "exact", rollout.to_string().as_bytes());
        let chunks = |off: f64| {
            (0..3)
                .map(|k| {
                    (0..4)
                        .map(|t| vec![100.0 + off + 9.0 * k as f64, 200.0 + 5.0 * t as f64])
                        .collect::<Vec<_>>()
                })
                .collect::<Vec<_>>()
        };
        for selector in [
            "random",
            "coherence",
            "contrast",
            "bid",
            "tv-bid",
            "sw-bid",
            "bid-reference",
        ] {
            let req = serde_json::json!({
                "selector": selector,
                "candidates": chunks(0.0),
                "weak": chunks(30.0),
                "prior": [[104.0, 210.0], [104.0, 215.0]],
                "previous_samples": [chunks(3.0), chunks(6.0)],
                "ah": if selector == "sw-bid" { 1 } else { 2 },
                "params": {"bins": 6, "window": 2, "knn": "half"},
            });
            put("bid_score", selector, req.to_string().as_bytes());
        }
    }

    pub fn checkpoint(put: Put<'_>) {
        let mut p = vqbet::Params::tiny();
        p.vqvae.latent_dim = 4;
        p.vqvae.encoder_hidden = vec![8];
        p.vqvae.decoder_hidden = vec![8];
        p.vqvae.codes = 4;
        p.gpt.n_embd = 8;
        p.gpt.output_dim = 8;
        p.heads.hidden = vec![8];
        let cfg = p.check().unwrap();
        let policy = vqbet::bench::random_policy(&cfg, 1);
        let bytes = vqbet::checkpoint::to_bytes(policy.model(), None, &[]);
        put("checkpoint", "model", &bytes);
    }

    pub fn dataset(put: Put<'_>) {
        let mut ds = pusht_sim::dataset::PushTDataset::default();
        for e in 0..2 {
            let n = 3 + e;
            let state: Vec<[f32; 5]> = (0..n)
                .map(|t| [100.0 + t as f32, 120.0, 300.0, 280.0, 0.1 * t as f32])
                .collect();
            let action: Vec<[f32; 2]> = (0..n).map(|t| [110.0 + t as f32, 130.0]).collect();
            ds.push_episode(&state, &action, None, None).unwrap();
        }
        let dir = std::env::temp_dir().join(format!("tvbid-seed-dataset-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        ds.write(dir.join("d.zarr")).unwrap();
        let packed = integration_tests::boundaries::pack_dir(&dir.join("d.zarr")).unwrap();
        put("dataset", "two-episodes", &packed);
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
