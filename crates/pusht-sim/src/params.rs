//! Environment parameters: `EnvParams` → `check()` → `ValidEnvParams`.
//!
//! The defaults are the reference environment's (300-step episodes) plus the simulator choices that
//! were measured against gym-pusht's golden rollouts (see the crate docs, "Physics fidelity").

use crate::error::{Result, SimError};

/// Which contact solver steps the block.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Engine {
    /// This crate's re-implementation of the part of Chipmunk 7 (pymunk) that Push-T uses: same
    /// step order, contact persistence, warm starting, slop, bias and 10 sequential-impulse
    /// iterations, in `f64`. The closest match to gym-pusht and ~10× faster than rapier in contact.
    #[default]
    Chipmunk,
    /// rapier2d 0.36 (`f32`) as the contact solver, with the timing of [`ContactTiming`].
    Rapier,
}

/// When the block moves relative to the contact solve that pushes it (rapier engine only; the
/// Chipmunk engine always uses Chipmunk's order).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ContactTiming {
    /// Chipmunk's order: every substep first integrates positions (the block with the velocity
    /// solved in the *previous* substep, the agent with its new PD velocity), then detects and
    /// solves contacts. The block lags the agent by one substep and still carries its last solved
    /// velocity into the next action, as in pymunk.
    #[default]
    Lagged,
    /// rapier's own order: solve contacts, then integrate, within the same substep.
    Immediate,
}

/// Environment parameters (unchecked). Build with `EnvParams::default()` and adjust fields.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct EnvParams {
    /// Episode length in actions (`truncated` becomes true at this step count). Default 300.
    pub max_episode_steps: u32,
    /// Contact solver (default [`Engine::Chipmunk`]). The fields below are for [`Engine::Rapier`].
    pub engine: Engine,
    /// Integration order of block and contacts (default [`ContactTiming::Lagged`], the closer
    /// match to gym-pusht).
    pub timing: ContactTiming,
    /// Exact shortcut: skip the contact solve of substeps in which the agent cannot reach the
    /// block and the block is at rest away from the walls (Chipmunk engine: only the broad phase is
    /// kept up to date; rapier engine: rapier is not stepped). Identical results (tested bit for
    /// bit), faster. Default true.
    pub shortcut: bool,
    /// rapier's `length_unit` (pixels per "metre" of its internal tolerances). Default 2, chosen by
    /// replaying the golden rollouts (1, 2, 4, 10, 30, 100 tried): rapier's prediction distance is
    /// then 0.04 px and its corrective velocity cap 6 px/s, closest to Chipmunk's behaviour (no
    /// speculative contacts, slow position correction, slop 0.1 px). 100 ("pixel world") is 10×
    /// worse on the golden rollouts.
    pub length_unit: f32,
    /// rapier's `num_solver_iterations` (substeps of its TGS solver per 10 ms step). Default 4.
    pub solver_iterations: usize,
}

impl Default for EnvParams {
    fn default() -> Self {
        Self {
            max_episode_steps: 300,
            engine: Engine::Chipmunk,
            timing: ContactTiming::Lagged,
            shortcut: true,
            length_unit: 2.0,
            solver_iterations: 4,
        }
    }
}

/// Parameters that passed [`EnvParams::check`].
#[derive(Clone, Debug, PartialEq)]
pub struct ValidEnvParams(EnvParams);

impl std::ops::Deref for ValidEnvParams {
    type Target = EnvParams;
    fn deref(&self) -> &EnvParams {
        &self.0
    }
}

impl EnvParams {
    /// Validates the parameters.
    pub fn check(self) -> Result<ValidEnvParams> {
        if self.max_episode_steps == 0 {
            return Err(SimError::InvalidParam {
                name: "max_episode_steps",
                value: self.max_episode_steps.to_string(),
                reason: "must be at least 1",
            });
        }
        if !(self.length_unit.is_finite() && self.length_unit > 0.0) {
            return Err(SimError::InvalidParam {
                name: "length_unit",
                value: self.length_unit.to_string(),
                reason: "must be finite and positive",
            });
        }
        if !(1..=64).contains(&self.solver_iterations) {
            return Err(SimError::InvalidParam {
                name: "solver_iterations",
                value: self.solver_iterations.to_string(),
                reason: "must be in 1..=64",
            });
        }
        Ok(ValidEnvParams(self))
    }
}

impl TryFrom<EnvParams> for ValidEnvParams {
    type Error = SimError;
    fn try_from(p: EnvParams) -> Result<Self> {
        p.check()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_are_valid_and_bad_values_named() {
        assert!(EnvParams::default().check().is_ok());
        let e = EnvParams {
            max_episode_steps: 0,
            ..Default::default()
        }
        .check()
        .unwrap_err();
        assert!(e.to_string().contains("max_episode_steps"));
        let e = EnvParams {
            length_unit: f32::NAN,
            ..Default::default()
        }
        .check()
        .unwrap_err();
        assert!(e.to_string().contains("length_unit"));
        let e = EnvParams {
            solver_iterations: 0,
            ..Default::default()
        }
        .check()
        .unwrap_err();
        assert!(e.to_string().contains("solver_iterations"));
    }
}
