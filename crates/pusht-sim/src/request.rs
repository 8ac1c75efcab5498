//! The request of `cargo xtask sim rollout` (an initial state and actions, as JSON on stdin), parsed
//! and checked once here so the CLI and the fuzz harness take the same path.
//!
//! ```
//! use pusht_sim::request::RolloutRequest;
//! use pusht_sim::{EnvParams, PushTEnv};
//! let req: RolloutRequest = serde_json::from_str(
//!     r#"{"init": [100, 100, 300, 300, 0.5], "actions": [[120, 110], [130, 115]]}"#,
//! ).unwrap();
//! let mut env = PushTEnv::new(EnvParams::default()).unwrap();
//! assert_eq!(req.check().unwrap().replay(&mut env).unwrap().steps.len(), 2);
//! assert!(serde_json::from_str::<RolloutRequest>(r#"{"init": [1], "actions": []}"#)
//!     .unwrap().check().unwrap_err().to_string().contains("init must have 5 numbers"));
//! ```

use serde::Deserialize;

use crate::env::{PushTEnv, ResetOrder};
use crate::episode::{Replay, replay};
use crate::error::{Result, SimError};

/// `{"init": [ax, ay, bx, by, angle], "actions": [[x, y], ...], "order": "legacy"|"exact"}` as read.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RolloutRequest {
    /// The state to reset to.
    pub init: Vec<f64>,
    /// Absolute target positions, one per step.
    pub actions: Vec<Vec<f64>>,
    /// `legacy` (default, gym-pusht's `reset_to_state`) or `exact`.
    #[serde(default)]
    pub order: Option<String>,
}

/// A [`RolloutRequest`] whose numbers are all finite and of the right count.
#[derive(Clone, Debug, PartialEq)]
pub struct ValidRolloutRequest {
    /// The state to reset to.
    pub init: [f64; 5],
    /// How the block is placed.
    pub order: ResetOrder,
    /// The actions.
    pub actions: Vec<[f64; 2]>,
}

impl RolloutRequest {
    /// Checks the counts, finiteness and order; errors name the field (`init`, `actions[k]`, `order`).
    pub fn check(&self) -> Result<ValidRolloutRequest> {
        let order = match self.order.as_deref() {
            None | Some("legacy") => ResetOrder::Legacy,
            Some("exact") => ResetOrder::Exact,
            Some(other) => {
                return Err(SimError::Input {
                    field: "order".into(),
                    reason: format!("must be \"legacy\" or \"exact\", got {other:?}"),
                });
            }
        };
        Ok(ValidRolloutRequest {
            init: fixed("init", &self.init)?,
            order,
            actions: actions_of("actions", &self.actions)?,
        })
    }
}

impl ValidRolloutRequest {
    /// Resets `env` and applies the actions.
    pub fn replay(&self, env: &mut PushTEnv) -> Result<Replay> {
        replay(env, self.init, self.order, &self.actions)
    }
}

/// `values` as `[f64; N]`, checking the count and that every number is finite.
pub fn fixed<const N: usize>(what: &str, values: &[f64]) -> Result<[f64; N]> {
    if values.len() != N {
        return Err(SimError::Input {
            field: what.into(),
            reason: format!("must have {N} numbers, got {}", values.len()),
        });
    }
    if let Some(i) = values.iter().position(|v| !v.is_finite()) {
        return Err(SimError::Input {
            field: format!("{what}[{i}]"),
            reason: format!("must be finite, got {}", values[i]),
        });
    }
    Ok(std::array::from_fn(|i| values[i]))
}

/// Rows of `[x, y]` actions named `what[k]` in errors.
pub fn actions_of(what: &str, rows: &[Vec<f64>]) -> Result<Vec<[f64; 2]>> {
    rows.iter()
        .enumerate()
        .map(|(k, a)| fixed::<2>(&format!("{what}[{k}]"), a))
        .collect()
}
