//! Expert hyper-parameters: `ExpertParams` → `check()` → `ValidExpertParams`.
//!
//! Lengths are world pixels, speeds pixels per control step (10 Hz), angles radians. The defaults
//! are the configuration measured in the crate docs (seeds 0..999, legacy resets).

use super::schedule::NoiseSchedule;
use crate::error::{Result, SimError};
use crate::params::EnvParams;

/// Parameters of the planning expert (unchecked). Build with `ExpertParams::default()` and adjust.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ExpertParams {
    /// The simulator the expert plans in and records from (also its episode step limit,
    /// `max_episode_steps`, default 300).
    pub env: EnvParams,
    /// Seed of the planning randomness (candidate jitter, tie-breaking). Each episode draws from
    /// its own ChaCha8 stream of this seed, selected by the episode's reset seed. Default 0.
    pub seed: u64,

    /// Spacing of the contact points along the T's outline (px). Default 16.
    pub contact_spacing: f64,
    /// Random shift of each contact point along its edge, as a fraction of the spacing (0: fixed
    /// grid, 1: anywhere in its cell). Default 0.6.
    pub contact_jitter: f64,
    /// Gap between the agent disk and the T at the pre-contact point (px). Default 2.
    pub contact_gap: f64,
    /// Push directions, as offsets from the inward edge normal (rad). Default `[−0.35, 0, 0.35]`.
    pub push_angles: Vec<f64>,
    /// Random offset added to every push direction, uniform in `±angle_jitter` (rad). Default 0.05.
    pub angle_jitter: f64,
    /// Target speeds of a push (px/step). Default `[4, 10, 16]`.
    pub push_speeds: Vec<f64>,
    /// Longest push (steps) for each speed of `push_speeds`. Default `[6, 8, 6]`.
    pub push_steps: Vec<u32>,

    /// Candidates re-simulated exactly (stage 2) after the cheap screening. Default 10.
    pub top_k: usize,
    /// Steps added to a primitive's length when scoring progress per step (`(C − C') / (steps +
    /// step_penalty)`): favours longer, decisive pushes over many tiny ones. Default 18.
    pub step_penalty: f64,

    /// Inflation of the T's convex hull around which approaches are routed (px). Default 24.
    pub hull_margin: f64,
    /// Clearance between the agent's centre and the T that a route edge keeps (px). Default 19.
    pub route_clearance: f64,
    /// Length of the straight run-in before the pre-contact point, along the push (px). Default 8.
    pub entry_length: f64,
    /// Radius of the turn that leaves a push and curves into the next approach (px). Default 4.
    pub turn_radius: f64,
    /// Radius of the turn into the run-in, and of the turns at route points on a face (px).
    /// Default 16.
    pub arrival_radius: f64,
    /// Largest change of direction between consecutive target moves on a curve (rad). Default 1.4
    /// (80°: a U-turn takes three moves, none turning by more than 90°).
    pub max_turn: f64,
    /// Cruise speed of the approach (px/step). Default 19.5.
    pub cruise_speed: f64,
    /// Speed on the run-in to the pre-contact point (px/step). Default 16.
    pub entry_speed: f64,
    /// Largest speed-up per step (px/step²); slowing down for curves and pushes ramps at the same
    /// rate. Default 10.
    pub accel: f64,

    /// Largest distance between consecutive targets (px), the mouse-like step bound; every speed
    /// above is capped by it. Default 20.
    pub max_step: f64,
    /// Largest distance between a target and the agent it drives (px). Default 60.
    pub max_lead: f64,

    /// Clearance between the agent disk and the T after escaping an overlapping spawn (px). Default 5.
    pub escape_clearance: f64,
    /// Target speed of that escape (px/step). Default 8.
    pub escape_speed: f64,

    /// Standard deviation of Gaussian noise added to every *executed* target (px, per axis); the
    /// dataset records the clean target the expert chose. Default 0 (off). A few pixels of noise
    /// (DART, Laskey et al. 2017) make the expert visit and correct states a policy drifts into,
    /// which a noise-free expert that plans in the evaluating simulator never shows. With noise a
    /// replay of the recorded actions no longer reproduces the episode exactly.
    pub exec_noise: f64,
    /// Where `exec_noise` applies: every step of every episode (`always`, the default), a fraction
    /// of the episodes, a level drawn per episode, or alternating noisy and clean stretches, so
    /// clean and perturbed behaviour mix in one dataset.
    pub exec_noise_schedule: NoiseSchedule,

    /// Temperature of the choice among the primitives simulated exactly (stage 2): 0 (default)
    /// always takes the best; above 0 a primitive of score `s` is drawn with weight
    /// `exp((s / s_best − 1) / temperature)` among those that make progress, so near-best ways
    /// through a state all appear in the demonstrations. A primitive that reaches the goal is always
    /// taken.
    pub choice_temperature: f64,
    /// Spread of a per-episode style (default 0: none): the episode's speeds (cruise, entry, push)
    /// are scaled by a factor drawn from `[1 − spread, 1 + spread]`, and the scores of pushes on
    /// each of the T's 8 edges by `exp(spread · z)`, `z` ~ N(0, 1) per edge, so each episode
    /// prefers its own faces (and routes) consistently.
    pub style_spread: f64,
    /// Probability of a pause before a primitive (default 0): the target holds still for 1 to
    /// `pause_steps` steps, as a human operator hesitates, and the expert plans from where the
    /// agent stopped.
    pub pause_prob: f64,
    /// Longest pause in steps (default 3).
    pub pause_steps: u32,
}

impl Default for ExpertParams {
    fn default() -> Self {
        Self {
            env: EnvParams::default(),
            seed: 0,
            contact_spacing: 16.0,
            contact_jitter: 0.6,
            contact_gap: 2.0,
            push_angles: vec![-0.35, 0.0, 0.35],
            angle_jitter: 0.05,
            push_speeds: vec![4.0, 10.0, 16.0],
            push_steps: vec![6, 8, 6],
            top_k: 10,
            step_penalty: 18.0,
            hull_margin: 24.0,
            route_clearance: 19.0,
            entry_length: 8.0,
            turn_radius: 4.0,
            arrival_radius: 16.0,
            max_turn: 1.4,
            cruise_speed: 19.5,
            entry_speed: 16.0,
            accel: 10.0,
            max_step: 20.0,
            max_lead: 60.0,
            escape_clearance: 5.0,
            escape_speed: 8.0,
            exec_noise: 0.0,
            exec_noise_schedule: NoiseSchedule::Always,
            choice_temperature: 0.0,
            style_spread: 0.0,
            pause_prob: 0.0,
            pause_steps: 3,
        }
    }
}

/// Fields of [`ExpertParams`] a command line sets one by one; each `Some` replaces the value.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ExpertOverrides {
    /// [`ExpertParams::seed`].
    pub seed: Option<u64>,
    /// [`ExpertParams::max_step`].
    pub max_step: Option<f64>,
    /// [`ExpertParams::max_lead`].
    pub max_lead: Option<f64>,
    /// [`ExpertParams::exec_noise`].
    pub exec_noise: Option<f64>,
}

impl ExpertOverrides {
    /// `params` with the given fields replaced (check the result with [`ExpertParams::check`]).
    pub fn apply(&self, mut params: ExpertParams) -> ExpertParams {
        if let Some(v) = self.seed {
            params.seed = v;
        }
        if let Some(v) = self.max_step {
            params.max_step = v;
        }
        if let Some(v) = self.max_lead {
            params.max_lead = v;
        }
        if let Some(v) = self.exec_noise {
            params.exec_noise = v;
        }
        params
    }
}

/// Parameters that passed [`ExpertParams::check`].
#[derive(Clone, Debug, PartialEq)]
pub struct ValidExpertParams(ExpertParams);

impl std::ops::Deref for ValidExpertParams {
    type Target = ExpertParams;
    fn deref(&self) -> &ExpertParams {
        &self.0
    }
}

impl TryFrom<ExpertParams> for ValidExpertParams {
    type Error = SimError;
    fn try_from(p: ExpertParams) -> Result<Self> {
        p.check()
    }
}

fn invalid(name: &'static str, value: impl std::fmt::Display, reason: &'static str) -> SimError {
    SimError::InvalidParam {
        name,
        value: value.to_string(),
        reason,
    }
}

/// `value` must be finite and in `[lo, hi]`.
fn in_range(name: &'static str, value: f64, lo: f64, hi: f64, reason: &'static str) -> Result<()> {
    if value.is_finite() && (lo..=hi).contains(&value) {
        Ok(())
    } else {
        Err(invalid(name, value, reason))
    }
}

impl ExpertParams {
    /// Validates the parameters; the error names the first offending field.
    pub fn check(self) -> Result<ValidExpertParams> {
        // The simulator's own parameters are checked (and named) by `EnvParams::check`.
        self.env.clone().check()?;
        let big = 512.0;
        in_range(
            "contact_spacing",
            self.contact_spacing,
            2.0,
            120.0,
            "must be in [2, 120] px",
        )?;
        in_range(
            "contact_jitter",
            self.contact_jitter,
            0.0,
            1.0,
            "must be in [0, 1]",
        )?;
        in_range(
            "contact_gap",
            self.contact_gap,
            0.0,
            50.0,
            "must be in [0, 50] px",
        )?;
        if self.push_angles.is_empty() {
            return Err(invalid("push_angles", "[]", "needs at least one direction"));
        }
        for &a in &self.push_angles {
            in_range(
                "push_angles",
                a,
                -1.2,
                1.2,
                "every offset must be in [-1.2, 1.2] rad",
            )?;
        }
        in_range(
            "angle_jitter",
            self.angle_jitter,
            0.0,
            0.5,
            "must be in [0, 0.5] rad",
        )?;
        in_range(
            "exec_noise",
            self.exec_noise,
            0.0,
            50.0,
            "must be in [0, 50] px",
        )?;
        match self.exec_noise_schedule {
            NoiseSchedule::Episodes { fraction } => in_range(
                "exec_noise_schedule.fraction",
                fraction,
                0.0,
                1.0,
                "must be in [0, 1]",
            )?,
            NoiseSchedule::Segments { on, off } if on == 0 || off == 0 => {
                return Err(invalid(
                    "exec_noise_schedule",
                    format!("on = {on}, off = {off}"),
                    "segments need on >= 1 and off >= 1 steps",
                ));
            }
            _ => {}
        }
        in_range(
            "choice_temperature",
            self.choice_temperature,
            0.0,
            10.0,
            "must be in [0, 10]",
        )?;
        in_range(
            "style_spread",
            self.style_spread,
            0.0,
            0.9,
            "must be in [0, 0.9] (speeds stay positive)",
        )?;
        in_range("pause_prob", self.pause_prob, 0.0, 1.0, "must be in [0, 1]")?;
        if !(1..=50).contains(&self.pause_steps) {
            return Err(invalid(
                "pause_steps",
                self.pause_steps,
                "must be in 1..=50",
            ));
        }
        in_range(
            "max_step",
            self.max_step,
            1.0,
            big,
            "must be in [1, 512] px",
        )?;
        in_range(
            "max_lead",
            self.max_lead,
            self.max_step,
            big,
            "must be in [max_step, 512] px",
        )?;
        if self.push_speeds.is_empty() {
            return Err(invalid("push_speeds", "[]", "needs at least one speed"));
        }
        for &s in &self.push_speeds {
            in_range(
                "push_speeds",
                s,
                0.5,
                512.0,
                "every speed must be in [0.5, 512] px/step",
            )?;
        }
        if self.push_steps.len() != self.push_speeds.len() {
            return Err(invalid(
                "push_steps",
                format!("{} entries", self.push_steps.len()),
                "needs one entry per push speed",
            ));
        }
        if let Some(&k) = self.push_steps.iter().find(|&&k| !(1..=50).contains(&k)) {
            return Err(invalid("push_steps", k, "every entry must be in 1..=50"));
        }
        if !(1..=1000).contains(&self.top_k) {
            return Err(invalid("top_k", self.top_k, "must be in 1..=1000"));
        }
        in_range(
            "step_penalty",
            self.step_penalty,
            0.0,
            1000.0,
            "must be in [0, 1000] steps",
        )?;
        in_range(
            "hull_margin",
            self.hull_margin,
            15.0,
            100.0,
            "must be in [15, 100] px (the agent radius is 15)",
        )?;
        in_range(
            "route_clearance",
            self.route_clearance,
            15.0,
            self.hull_margin,
            "must be in [15, hull_margin] px",
        )?;
        in_range(
            "entry_length",
            self.entry_length,
            0.0,
            100.0,
            "must be in [0, 100] px",
        )?;
        in_range(
            "turn_radius",
            self.turn_radius,
            0.5,
            100.0,
            "must be in [0.5, 100] px",
        )?;
        in_range(
            "arrival_radius",
            self.arrival_radius,
            0.5,
            100.0,
            "must be in [0.5, 100] px",
        )?;
        in_range(
            "max_turn",
            self.max_turn,
            0.05,
            1.5,
            "must be in [0.05, 1.5] rad (below 90°)",
        )?;
        in_range(
            "cruise_speed",
            self.cruise_speed,
            1.0,
            512.0,
            "must be in [1, 512] px/step",
        )?;
        in_range(
            "entry_speed",
            self.entry_speed,
            0.5,
            self.cruise_speed,
            "must be in [0.5, cruise_speed] px/step",
        )?;
        in_range(
            "accel",
            self.accel,
            0.1,
            512.0,
            "must be in [0.1, 512] px/step²",
        )?;
        in_range(
            "escape_clearance",
            self.escape_clearance,
            0.0,
            100.0,
            "must be in [0, 100] px",
        )?;
        in_range(
            "escape_speed",
            self.escape_speed,
            0.5,
            512.0,
            "must be in [0.5, 512] px/step",
        )?;
        Ok(ValidExpertParams(self))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_are_valid() {
        assert!(ExpertParams::default().check().is_ok());
    }

    #[test]
    fn errors_name_the_field() {
        let cases: Vec<(ExpertParams, &str)> = vec![
            (
                ExpertParams {
                    contact_spacing: 0.0,
                    ..Default::default()
                },
                "contact_spacing",
            ),
            (
                ExpertParams {
                    push_speeds: vec![4.0, -1.0],
                    push_steps: vec![1, 1],
                    ..Default::default()
                },
                "push_speeds",
            ),
            (
                ExpertParams {
                    push_steps: vec![1],
                    ..Default::default()
                },
                "push_steps",
            ),
            (
                ExpertParams {
                    max_lead: 10.0,
                    ..Default::default()
                },
                "max_lead",
            ),
            (
                ExpertParams {
                    cruise_speed: 0.0,
                    ..Default::default()
                },
                "cruise_speed",
            ),
            (
                ExpertParams {
                    max_turn: f64::NAN,
                    ..Default::default()
                },
                "max_turn",
            ),
            (
                ExpertParams {
                    top_k: 0,
                    ..Default::default()
                },
                "top_k",
            ),
        ];
        for (p, field) in cases {
            let e = p.check().unwrap_err().to_string();
            assert!(e.contains(&format!("`{field}`")), "{e}");
        }
    }
}
