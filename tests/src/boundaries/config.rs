//! Configuration files: `reproduce-table1 --config` and `regime --config` TOML, parsed and checked as
//! the CLI does (`from_toml_str` then `check`).

use eval::reproduce::config::ReproduceConfig;
use eval::reproduce::regime::spec::StudyFile;

/// Parses `data` as both kinds of configuration; a valid reproduce configuration must survive its
/// own TOML round trip.
pub fn config(data: &[u8]) {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    if let Ok(valid) = ReproduceConfig::from_toml_str(text).and_then(|c| c.check()) {
        let again = ReproduceConfig::from_toml_str(&valid.config().to_toml())
            .expect("a checked configuration's TOML parses");
        assert_eq!(&again, valid.config(), "TOML round trip");
        again.check().expect("a checked configuration checks again");
    }
    let _ = StudyFile::from_toml_str(text).and_then(|f| f.check());
}
