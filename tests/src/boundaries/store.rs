//! Results stores: JSON-lines files of `UnitRecord`s, opened (torn tails dropped) and merged as
//! `reproduce-table1` and `cargo xtask merge` do.

use eval::rollouts::records::UnitRecord;
use eval::rollouts::store::{Store, merge};

use super::scratch::scratch;

/// Splits `data` at NUL bytes into up to three store files, opens each and merges them.
pub fn store(data: &[u8]) {
    let dir = scratch("store");
    let mut inputs = Vec::new();
    for (i, part) in data.splitn(3, |&b| b == 0).enumerate() {
        let path = dir.join(format!("in{i}.jsonl"));
        std::fs::write(&path, part).expect("scratch write");
        inputs.push(path);
    }
    let mut opened = Vec::new();
    for path in &inputs {
        let before = std::fs::read(path).expect("scratch read");
        match Store::<UnitRecord>::open(path) {
            Ok(s) => {
                // Opening drops exactly a torn tail; the file is then the good prefix, which reopens
                // with the same records and nothing to drop.
                let after = std::fs::read(path).expect("scratch read");
                assert_eq!(after.len() + s.recovered_bytes(), before.len());
                assert_eq!(after[..], before[..after.len()]);
                let again = Store::<UnitRecord>::open(path).expect("a recovered store reopens");
                assert_eq!(again.len(), s.len());
                assert_eq!(again.recovered_bytes(), 0);
                opened.push(s.len());
            }
            Err(e) => {
                assert!(!e.to_string().is_empty());
                // A refused store is left as it was.
                assert_eq!(std::fs::read(path).expect("scratch read"), before);
            }
        }
    }
    let out = dir.join("merged.jsonl");
    if let Ok(written) = merge::<UnitRecord>(&inputs, &out) {
        let merged = Store::<UnitRecord>::open(&out).expect("a merged store opens");
        assert_eq!(merged.len(), written);
        assert!(
            opened.iter().all(|&n| n <= written),
            "merge keeps every record"
        );
        // Merging again adds nothing.
        assert_eq!(merge::<UnitRecord>(&inputs, &out).expect("merges again"), 0);
    }
}
