//! The shipped TOML presets equal the built-in ones, parse errors name the field, and the official
//! architecture has the reference parameter counts.

use std::path::PathBuf;
use vqbet::model::PriorArch;
use vqbet::vqvae::VqVaeArch;
use vqbet::{Error, Params};

fn config_dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../configs")
}

#[test]
fn shipped_presets_match_the_builtin_ones() {
    assert_eq!(
        Params::load(&config_dir().join("vqbet-official.toml")).unwrap(),
        Params::official()
    );
    assert_eq!(
        Params::load(&config_dir().join("vqbet-cpu.toml")).unwrap(),
        Params::cpu()
    );
    for p in [Params::official(), Params::cpu(), Params::tiny()] {
        assert_eq!(
            Params::from_toml_str(&p.to_toml(), "round trip").unwrap(),
            p
        );
    }
}

#[test]
fn the_timed_official_config_is_the_official_one_with_a_shorter_schedule() {
    let timed = Params::load(&config_dir().join("vqbet-official-timed.toml")).unwrap();
    let mut want = Params::official();
    want.phase1.steps = 3000;
    want.phase2.steps = 2600;
    want.phase2.checkpoint_every = 500;
    want.phase2.val_every = 500;
    assert_eq!(timed, want);
}

fn parse_err(text: &str) -> String {
    match Params::from_toml_str(text, "test.toml") {
        Err(e @ Error::ConfigParse { .. }) => e.to_string(),
        other => panic!("expected a parse error, got {other:?}"),
    }
}

#[test]
fn parse_errors_name_the_field() {
    let good = Params::cpu().to_toml();
    let typo = good.replace("n_layer = 4", "n_layers = 4");
    let e = parse_err(&typo);
    assert!(e.contains("n_layers") && e.contains("test.toml"), "{e}");
    let missing = good.replace("weak_fraction = 0.1\n", "");
    assert!(parse_err(&missing).contains("weak_fraction"));
    let wrong_type = good.replace("batch_size = 256", "batch_size = \"many\"");
    assert!(parse_err(&wrong_type).contains("batch_size"));
    let bad_enum = good.replace("offset_codes = \"sampled\"", "offset_codes = \"nearest\"");
    assert!(parse_err(&bad_enum).contains("nearest"));
    // Values that parse but are out of range fail in check(), naming the dotted field.
    let zero = good.replace("val_every = 500", "val_every = 0");
    let e = Params::from_toml_str(&zero, "t")
        .unwrap()
        .check()
        .unwrap_err();
    assert!(e.to_string().contains("phase2.val_every"), "{e}");
}

#[test]
fn official_architecture_has_the_reference_parameter_counts() {
    // Counts obtained by instantiating the official repository's own GPT / MLP / EncoderMLP classes
    // (docs/reference/vqbet.md §1.8): GPT 1,083,240; bin head 1,345,568; offset head 1,640,768;
    // VQ encoder 83,968; decoder 83,466.
    let cfg = Params::official().check().unwrap();
    let prior = PriorArch::new(&cfg);
    assert_eq!(prior.layout.count_prefix("gpt."), 1_083_240);
    assert_eq!(prior.layout.count_prefix("bin_head."), 1_345_568);
    assert_eq!(prior.layout.count_prefix("offset_head."), 1_640_768);
    assert_eq!(prior.layout.len(), 4_069_576);
    let vq = VqVaeArch::new(&cfg);
    assert_eq!(vq.layout.count_prefix("vqvae.encoder."), 83_968);
    assert_eq!(vq.layout.count_prefix("vqvae.decoder."), 83_466);
    // The CPU preset is the ~1.19 M-parameter model of the feasibility study (docs/reference/vqbet.md
    // §5). By hand: GPT
    // wte 20*128+128, wpe 5*128, 4 x (2 LN 512 + c_attn 128*384+384 + c_proj 128*128+128
    // + c_fc 128*512+512 + proj 512*128+128), ln_f 256, lm_head 128*256 = 829,440;
    // bin head 2*(256*256+256) + 256*32+32 = 139,808; offset head 2*(256*256+256) + 256*320+320 = 213,824.
    let cpu = PriorArch::new(&Params::cpu().check().unwrap());
    assert_eq!(cpu.layout.count_prefix("gpt."), 829_440);
    assert_eq!(cpu.layout.len(), 829_440 + 139_808 + 213_824);
}
