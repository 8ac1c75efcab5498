//! What a run of the pipeline did: each stage's timing and whether it was cached, and how it ended.

use crate::protocol::claims::ProtocolReport;
use crate::report::document::ReportFiles;
use crate::reproduce::config::paths::Paths;

/// What one stage did.
#[derive(Clone, Debug, PartialEq)]
pub struct StageRun {
    /// `demos`, `train`, `tuning`, `test` or `report`.
    pub stage: &'static str,
    /// Whether its artifact was reused as is.
    pub cached: bool,
    /// Sweep units evaluated (0 for the other stages).
    pub units_run: usize,
    /// Wall time, seconds.
    pub seconds: f64,
}

/// How [`crate::reproduce::pipeline::reproduce`] ended.
#[derive(Clone, Debug)]
pub enum Outcome {
    /// `prepare_only`: demonstrations and checkpoints are in place.
    Prepared,
    /// A shard's slice is done; merge the shard stores, then run unsharded.
    ShardDone,
    /// Stopped by the observer; rerunning continues where it stopped.
    Interrupted {
        /// The stage that was running.
        stage: &'static str,
        /// Units (or training: 0) done of `total`.
        done: usize,
        /// Units of the stage.
        total: usize,
    },
    /// The report was written.
    Reported {
        /// Its content.
        report: Box<ProtocolReport>,
        /// Its files.
        files: ReportFiles,
    },
}

/// What [`crate::reproduce::pipeline::reproduce`] did.
#[derive(Clone, Debug)]
pub struct Run {
    /// The artifacts' paths.
    pub paths: Paths,
    /// The stages, in order.
    pub stages: Vec<StageRun>,
    /// How it ended.
    pub outcome: Outcome,
}
