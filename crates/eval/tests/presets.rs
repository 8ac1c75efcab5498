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
