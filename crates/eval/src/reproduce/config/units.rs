//! The units of work of both sweep stages, and the checked run of each.

use crate::error::{EvalError, Result};
use crate::protocol::selection::{Family, Selection};
use crate::protocol::stages::Stage;
use crate::reproduce::config::{ReproduceConfig, ValidReproduceConfig};
use crate::rollouts::rollout::ValidRun;
use crate::rollouts::spec::{RunConfig, SelectorSpec, WorkUnit, units_of};

impl ReproduceConfig {
    /// The tuning units in canonical order ([`crate::reproduce::config::TuningSpec::configs`]).
    pub fn tuning_units(&self) -> Vec<WorkUnit> {
        units_of(
            &self.tuning.configs(),
            self.protocol.tuning.seeds,
            self.protocol.tuning.episodes as usize,
            self.eval.block,
        )
    }

    /// The test configurations in canonical order (per AH, per noise level ascending: Table 1's fixed
    /// rows, the η axis' fixed rows, then the tuned rows), each once. `selections`: the tuned
    /// configurations ([`crate::protocol::selection::select_all`]); `None` gives the rows that do not depend on
    /// tuning (what a `--shard` run evaluates before the tuning stage is complete).
    pub fn test_configs(&self, selections: Option<&[Selection]>) -> Vec<RunConfig> {
        let t = &self.test;
        let mut levels: Vec<f64> = t.noise.iter().chain(&t.eta).copied().collect();
        levels.sort_by(f64::total_cmp);
        levels.dedup();
        let mut out: Vec<RunConfig> = Vec::new();
        for &ah in &t.ah {
            for &noise in &levels {
                let mut specs: Vec<SelectorSpec> = Vec::new();
                if t.noise.contains(&noise) {
                    specs.extend(&t.rows);
                }
                if t.eta.contains(&noise) {
                    specs.extend(&t.eta_rows);
                }
                if t.tuned {
                    for family in [Family::TvBid, Family::SwBid] {
                        specs.extend(
                            selections
                                .unwrap_or(&[])
                                .iter()
                                .filter(|s| s.ah == ah && s.family == family)
                                .map(|s| s.spec),
                        );
                    }
                }
                for selector in specs {
                    // ACT's temporal ensembling is defined for AH = 1 only.
                    if selector == SelectorSpec::TemporalEnsemble && ah != 1 {
                        continue;
                    }
                    let c = RunConfig {
                        ah,
                        noise,
                        selector,
                        temperature: None,
                    };
                    if !out.iter().any(|o| o.key() == c.key()) {
                        out.push(c);
                    }
                }
            }
        }
        out
    }

    /// The test units of [`ReproduceConfig::test_configs`].
    pub fn test_units(&self, selections: Option<&[Selection]>) -> Vec<WorkUnit> {
        units_of(
            &self.test_configs(selections),
            self.protocol.test.seeds,
            self.protocol.test.episodes as usize,
            self.eval.block,
        )
    }

    /// Whether `config` is a Table 1 cell (its noise level is one of `test.noise`), not only a point of
    /// the η axis.
    pub fn in_table1(&self, config: &RunConfig) -> bool {
        self.test.noise.contains(&config.noise)
    }
}

impl ValidReproduceConfig {
    /// The checked run of `unit` in `stage`: AH and noise level of its configuration, start states of
    /// its evaluation seed ([`crate::protocol::stages::Protocol::env_seed_start`]).
    pub fn run_for(&self, stage: Stage, unit: &WorkUnit) -> Result<ValidRun> {
        let mut r = (**self.rollout()).clone();
        r.env_seed_start = self
            .protocol()
            .env_seed_start(stage, unit.seed)
            .ok_or_else(|| {
                EvalError::Records(format!(
                    "{}: seed {} is not a {} seed of the protocol",
                    unit.key(),
                    unit.seed,
                    stage.as_str()
                ))
            })?;
        ValidRun::new(
            unit.config,
            &r,
            &self.eval.selector,
            self.rollout().chunk_len(),
        )
    }

    /// The runs of `units` in `stage`, in order.
    pub fn runs_for(&self, stage: Stage, units: &[WorkUnit]) -> Result<Vec<ValidRun>> {
        units.iter().map(|u| self.run_for(stage, u)).collect()
    }
}
