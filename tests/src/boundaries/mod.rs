//! The input boundaries as byte-level harnesses: what the fuzz targets (`fuzz/`) run and what
//! `tests/tests/fuzz_corpus.rs` replays on stable for every kept corpus and regression input.
//!
//! Each harness takes arbitrary bytes through the same parse + check a user's input takes and panics
//! only when the code under test breaks a promise (a panic inside it, or an invariant such as "one
//! answer per request line"). Bad input must come back as a clean error.
//!
//! ```
//! integration_tests::boundaries::bid_score(br#"{"selector": "random", "candidates": []}"#);
//! for (name, run) in integration_tests::boundaries::TARGETS {
//!     run(b"not even json");
//!     assert!(!name.is_empty());
//! }
//! ```

mod checkpoint;
mod config;
mod dataset;
mod scratch;
mod serve;
mod sim;
mod store;

pub use checkpoint::checkpoint;
pub use config::config;
pub use dataset::{dataset, pack_dir};
pub use serve::serve;
pub use sim::{bid_score, sim_rollout};
pub use store::store;

/// A harness: takes any bytes, panics only on a bug.
pub type Harness = fn(&[u8]);

/// Every fuzz target by name (the names of `fuzz/fuzz_targets/*.rs` and the corpus folders).
pub const TARGETS: [(&str, Harness); 7] = [
    ("config", config),
    ("store", store),
    ("serve", serve),
    ("sim_rollout", sim_rollout),
    ("bid_score", bid_score),
    ("checkpoint", checkpoint),
    ("dataset", dataset),
];
