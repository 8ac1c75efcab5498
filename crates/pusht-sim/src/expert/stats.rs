//! How mouse-like a demonstration's actions are, and summaries over many demonstrations.
//!
//! Per step `t`: the *move* `a_t − a_{t−1}` of the target (with `a_{−1}` = the agent's first
//! position, where a mouse would start), its length (the step size), and the *lead*
//! `|a_t − agent_t|` (target to the agent it drives, from the recorded state). A move of at least
//! [`MOVING_EPS`] px is a *moving step*; its *turn* is the angle to the previous moving step's
//! move (pauses do not hide a reversal). The quality bars count moving steps turning by more than
//! 90° and reversals (more than 150°).

use super::episode::Demo;
use super::vec2::{angle_between, norm, sub};

/// Shortest target move counted as a moving step (px).
pub const MOVING_EPS: f64 = 1.0;
/// Turn above which a moving step is a sharp turn (rad, 90°).
pub const SHARP_TURN: f64 = std::f64::consts::FRAC_PI_2;
/// Turn above which a moving step is a reversal (rad, 150°).
pub const REVERSAL: f64 = 150.0 * std::f64::consts::PI / 180.0;

/// Step, lead and turning counts of one action sequence.
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize)]
pub struct Smoothness {
    /// Actions.
    pub actions: usize,
    /// Moving steps (move ≥ [`MOVING_EPS`]).
    pub moving: usize,
    /// Moving steps with a previous moving step (those whose turn is defined).
    pub turns: usize,
    /// Moving steps turning by more than 90°.
    pub sharp: usize,
    /// Moving steps turning by more than 150°.
    pub reversals: usize,
    /// Longest move (px).
    pub max_step: f64,
    /// Largest lead (px).
    pub max_lead: f64,
}

impl Smoothness {
    /// Adds another sequence's counts.
    pub fn merge(&mut self, o: &Smoothness) {
        self.actions += o.actions;
        self.moving += o.moving;
        self.turns += o.turns;
        self.sharp += o.sharp;
        self.reversals += o.reversals;
        self.max_step = self.max_step.max(o.max_step);
        self.max_lead = self.max_lead.max(o.max_lead);
    }

    /// Fraction of moving steps turning by more than 90°.
    pub fn sharp_fraction(&self) -> f64 {
        self.sharp as f64 / self.moving.max(1) as f64
    }

    /// Fraction of moving steps turning by more than 150°.
    pub fn reversal_fraction(&self) -> f64 {
        self.reversals as f64 / self.moving.max(1) as f64
    }
}

/// Measures one episode: `state[t]` is the state before `action[t]`.
pub fn smoothness(state: &[[f32; 5]], action: &[[f32; 2]]) -> Smoothness {
    let mut s = Smoothness {
        actions: action.len(),
        ..Smoothness::default()
    };
    let Some(first) = state.first() else { return s };
    let mut prev = [f64::from(first[0]), f64::from(first[1])];
    let mut last_move: Option<[f64; 2]> = None;
    for (st, a) in state.iter().zip(action) {
        let a = [f64::from(a[0]), f64::from(a[1])];
        let agent = [f64::from(st[0]), f64::from(st[1])];
        s.max_lead = s.max_lead.max(norm(sub(a, agent)));
        let m = sub(a, prev);
        let len = norm(m);
        s.max_step = s.max_step.max(len);
        if len >= MOVING_EPS {
            s.moving += 1;
            if let Some(lm) = last_move {
                s.turns += 1;
                let turn = angle_between(lm, m);
                s.sharp += usize::from(turn > SHARP_TURN);
                s.reversals += usize::from(turn > REVERSAL);
            }
            last_move = Some(m);
        }
        prev = a;
    }
    s
}

/// Mean, median, 90th percentile and maximum of a sample (nearest rank).
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize)]
pub struct Quantiles {
    /// Mean.
    pub mean: f64,
    /// Median (nearest rank).
    pub p50: f64,
    /// 90th percentile (nearest rank).
    pub p90: f64,
    /// Maximum.
    pub max: f64,
}

impl Quantiles {
    /// Of `values` (all zero when empty).
    pub fn of(values: &[f64]) -> Self {
        if values.is_empty() {
            return Self::default();
        }
        let mut v = values.to_vec();
        v.sort_by(f64::total_cmp);
        let rank = |q: f64| v[((q * v.len() as f64).ceil() as usize).clamp(1, v.len()) - 1];
        Self {
            mean: v.iter().sum::<f64>() / v.len() as f64,
            p50: rank(0.5),
            p90: rank(0.9),
            max: v[v.len() - 1],
        }
    }
}

/// Summary of a batch of demonstrations (what `cargo xtask demos` prints).
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize)]
pub struct DemoSummary {
    /// Episodes run.
    pub episodes: usize,
    /// Episodes that covered the goal.
    pub successes: usize,
    /// Episodes whose agent spawned overlapping the block.
    pub escaped: usize,
    /// Episode lengths in steps, all episodes (a failure counts with its full length).
    pub length: Quantiles,
    /// Target move per step (px), over all actions.
    pub step: Quantiles,
    /// Target-to-agent distance per step (px), over all actions.
    pub lead: Quantiles,
    /// Push primitives per episode.
    pub primitives: Quantiles,
    /// Turning counts over all episodes.
    pub smoothness: Smoothness,
}

impl DemoSummary {
    /// Summarises `demos`.
    pub fn of(demos: &[Demo]) -> Self {
        let mut steps = Vec::new();
        let mut leads = Vec::new();
        let mut smooth = Smoothness::default();
        for d in demos {
            smooth.merge(&smoothness(&d.state, &d.action));
            if let Some(first) = d.state.first() {
                let mut prev = [f64::from(first[0]), f64::from(first[1])];
                for (st, a) in d.state.iter().zip(&d.action) {
                    let a = [f64::from(a[0]), f64::from(a[1])];
                    steps.push(norm(sub(a, prev)));
                    leads.push(norm(sub(a, [f64::from(st[0]), f64::from(st[1])])));
                    prev = a;
                }
            }
        }
        let lengths: Vec<f64> = demos.iter().map(|d| d.len() as f64).collect();
        let prims: Vec<f64> = demos.iter().map(|d| f64::from(d.primitives)).collect();
        Self {
            episodes: demos.len(),
            successes: demos.iter().filter(|d| d.success).count(),
            escaped: demos.iter().filter(|d| d.escaped).count(),
            length: Quantiles::of(&lengths),
            step: Quantiles::of(&steps),
            lead: Quantiles::of(&leads),
            primitives: Quantiles::of(&prims),
            smoothness: smooth,
        }
    }

    /// Fraction of successful episodes.
    pub fn success_rate(&self) -> f64 {
        self.successes as f64 / self.episodes.max(1) as f64
    }
}

impl std::fmt::Display for DemoSummary {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let s = &self.smoothness;
        writeln!(
            f,
            "success    {}/{} ({:.1} %), {} spawned overlapping the block",
            self.successes,
            self.episodes,
            100.0 * self.success_rate(),
            self.escaped
        )?;
        writeln!(
            f,
            "length     p50 {:.0}, p90 {:.0}, max {:.0}, mean {:.1} steps; {:.1} primitives per episode",
            self.length.p50,
            self.length.p90,
            self.length.max,
            self.length.mean,
            self.primitives.mean
        )?;
        writeln!(
            f,
            "step       p50 {:.1}, p90 {:.1}, max {:.2} px (target move per step)",
            self.step.p50, self.step.p90, self.step.max
        )?;
        writeln!(
            f,
            "lead       p50 {:.1}, p90 {:.1}, max {:.2} px (target to agent)",
            self.lead.p50, self.lead.p90, self.lead.max
        )?;
        write!(
            f,
            "turning    {} moving steps: {:.2} % turn > 90°, {:.2} % reverse > 150°",
            s.moving,
            100.0 * s.sharp_fraction(),
            100.0 * s.reversal_fraction()
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn counts_turns_across_pauses() {
        let state = [[0.0f32, 0.0, 200.0, 200.0, 0.0]; 5];
        // +x, +x, pause, −x (a reversal across the pause), +y (90°, not sharp).
        let action = [
            [10.0f32, 0.0],
            [20.0, 0.0],
            [20.2, 0.0],
            [10.0, 0.0],
            [10.0, 10.0],
        ];
        let s = smoothness(&state, &action);
        assert_eq!(
            (s.actions, s.moving, s.turns, s.sharp, s.reversals),
            (5, 4, 3, 1, 1)
        );
        assert!((s.max_step - 10.2).abs() < 1e-5);
        assert!((s.max_lead - 20.2).abs() < 1e-5);
    }

    #[test]
    fn quantiles_nearest_rank() {
        let q = Quantiles::of(&[5.0, 1.0, 3.0, 2.0, 4.0, 6.0, 7.0, 8.0, 9.0, 10.0]);
        assert_eq!((q.p50, q.p90, q.max, q.mean), (5.0, 9.0, 10.0, 5.5));
    }
}
