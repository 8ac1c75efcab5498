//! [`ReproduceConfig::check`]: every section checked once, errors naming the field
//! (`demos.episodes`, `eval.rollout.temperature`, `tuning.bins`, …).

use crate::error::{EvalError, Result};
use crate::protocol::stages::Protocol;
use crate::reproduce::config::{ReproduceConfig, TuningSpec};
use crate::rollouts::rollout::{ValidRollout, ValidRun};

/// A configuration that passed [`ReproduceConfig::check`]: what the pipeline runs. Reads as the
/// configuration (`Deref`), and holds the checked parts the stages use.
#[derive(Clone, Debug)]
pub struct ValidReproduceConfig {
    cfg: ReproduceConfig,
    valid_protocol: Protocol,
    valid_rollout: ValidRollout,
    valid_expert: pusht_sim::expert::ValidExpertParams,
    valid_train: vqbet::ValidConfig,
}

impl std::ops::Deref for ValidReproduceConfig {
    type Target = ReproduceConfig;
    fn deref(&self) -> &ReproduceConfig {
        &self.cfg
    }
}

impl ValidReproduceConfig {
    /// The configuration as given.
    pub fn config(&self) -> &ReproduceConfig {
        &self.cfg
    }

    /// The checked start-state layout of both stages.
    pub fn protocol(&self) -> &Protocol {
        &self.valid_protocol
    }

    /// The checked rollout settings of both stages (AH and noise level are set per unit).
    pub fn rollout(&self) -> &ValidRollout {
        &self.valid_rollout
    }

    /// The checked expert parameters.
    pub fn expert(&self) -> &pusht_sim::expert::ValidExpertParams {
        &self.valid_expert
    }

    /// The checked training configuration.
    pub fn train(&self) -> &vqbet::ValidConfig {
        &self.valid_train
    }
}

impl TuningSpec {
    /// Checks the grid for chunks of `ph` actions; errors name the field (`ah`, `noise`, `s`, `bins`,
    /// `window`).
    pub fn check(&self, ph: usize) -> Result<()> {
        let bad = |field: &str, m: String| Err(EvalError::invalid(field, m));
        if self.ah.is_empty() || self.noise.is_empty() {
            return bad("ah", "ah and noise must be non-empty".into());
        }
        if let Some(a) = self.ah.iter().find(|&&a| a == 0 || a > ph) {
            return bad("ah", format!("value {a} outside 1..={ph}"));
        }
        if let Some(n) = self.noise.iter().find(|n| !n.is_finite() || **n < 0.0) {
            return bad("noise", format!("value {n} must be finite and >= 0"));
        }
        if let Some(s) = self.s.iter().find(|s| !s.is_finite() || **s <= 0.0) {
            return bad("s", format!("value {s} must be finite and > 0"));
        }
        if let Some(b) = self.bins.iter().find(|&&b| b == 0) {
            return bad("bins", format!("value {b} must be >= 1"));
        }
        if let Some(w) = self.window.iter().find(|&&w| w == 0) {
            return bad("window", format!("value {w} must be >= 1"));
        }
        Ok(())
    }
}

impl ReproduceConfig {
    /// Checks every section; errors name the field. The result is what [`crate::reproduce::pipeline`]
    /// runs.
    pub fn check(&self) -> Result<ValidReproduceConfig> {
        let bad = |field: &str, m: String| Err(EvalError::invalid(field, m));
        if self.demos.episodes < 2 {
            return bad(
                "demos.episodes",
                "must be >= 2 (one is held out for validation)".into(),
            );
        }
        let drawn = if self.demos.solved {
            crate::reproduce::demos::SOLVED_SEED_FACTOR
        } else {
            1
        };
        crate::reproduce::demos::seed_range(
            self.demos.seed_start,
            drawn * self.demos.episodes as u64,
        )?;
        let expert = self
            .demos
            .expert
            .clone()
            .check()
            .map_err(|e| EvalError::invalid("demos.expert", e.to_string()))?;
        let train = self
            .train
            .clone()
            .check()
            .map_err(|e| EvalError::invalid("train", e.to_string()))?;
        let protocol = self.protocol.check().map_err(|e| e.within("protocol"))?;
        let ph = self.train.data.chunk_len;
        self.tuning.check(ph).map_err(|e| e.within("tuning"))?;
        if self.eval.block == 0 {
            return bad("eval.block", "must be >= 1".into());
        }
        let mut r = self.eval.rollout.clone();
        r.ah = 1;
        let rollout = r.check(ph).map_err(|e| e.within("eval.rollout"))?;
        self.eval
            .selector
            .check()
            .map_err(|e| EvalError::invalid("eval.selector", e.to_string()))?;
        self.check_test(ph)?;
        if self.report.bins == 0 {
            return bad("report.bins", "must be >= 1".into());
        }
        let presets = crate::reproduce::config::presets::PRESETS;
        if let Some(other) = &self.report.compare_with
            && !presets.contains(&other.as_str())
        {
            return bad(
                "report.compare_with",
                format!(
                    "{other:?} is not a preset (expected one of {})",
                    presets.join(", ")
                ),
            );
        }
        if self.report.paired_bootstrap == 0 {
            return bad("report.paired_bootstrap", "must be >= 1".into());
        }
        let cfg = ValidReproduceConfig {
            cfg: self.clone(),
            valid_protocol: protocol,
            valid_rollout: rollout,
            valid_expert: expert,
            valid_train: train,
        };
        // Every configuration's run must check (AH, noise level and selector together); the tuned
        // test rows are tuning configurations at test AHs, which are tuning AHs.
        for config in cfg
            .tuning
            .configs()
            .into_iter()
            .chain(cfg.test_configs(None))
        {
            ValidRun::new(config, &self.eval.rollout, &self.eval.selector, ph)?;
        }
        Ok(cfg)
    }

    fn check_test(&self, ph: usize) -> Result<()> {
        let bad = |field: &str, m: String| Err(EvalError::invalid(field, m));
        let t = &self.test;
        for (field, empty) in [
            ("test.ah", t.ah.is_empty()),
            ("test.noise", t.noise.is_empty()),
            ("test.rows", t.rows.is_empty()),
        ] {
            if empty {
                return bad(field, "must be non-empty".into());
            }
        }
        if let Some(a) = t.ah.iter().find(|&&a| a == 0 || a > ph) {
            return bad("test.ah", format!("value {a} outside 1..={ph}"));
        }
        for (field, levels) in [("test.noise", &t.noise), ("test.eta", &t.eta)] {
            if let Some(n) = levels.iter().find(|n| !n.is_finite() || **n < 0.0) {
                return bad(field, format!("value {n} must be finite and >= 0"));
            }
        }
        if t.tuned {
            if let Some(a) = t.ah.iter().find(|a| !self.tuning.ah.contains(a)) {
                return bad(
                    "test.ah",
                    format!(
                        "value {a} has no tuning (tuning.ah = {:?}); add it there or set test.tuned = false",
                        self.tuning.ah
                    ),
                );
            }
            if self.tuning.s.is_empty() || self.tuning.bins.is_empty() {
                return bad(
                    "test.tuned",
                    "needs non-empty tuning.s and tuning.bins".into(),
                );
            }
        }
        Ok(())
    }
}
