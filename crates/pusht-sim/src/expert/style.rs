//! The per-episode style of a demonstration ([`super::ExpertParams::style_spread`]): a speed scale and
//! a preference weight per outline edge, drawn once per episode from its own stream, so an episode
//! prefers its own faces and routes consistently while the planner keeps choosing by simulation.

use rand::RngExt;
use rand_chacha::ChaCha8Rng;

/// Outline edges of the T (the candidates' `edge` index).
pub(crate) const EDGES: usize = 8;

/// One episode's style.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Style {
    /// Factor on the cruise, entry and push speeds (still capped by `max_step`).
    pub speed_scale: f64,
    /// Factor on the progress score of a push on each edge.
    pub edge_weight: [f64; EDGES],
}

impl Style {
    /// No style: the expert as it plans without one.
    pub(crate) const NONE: Style = Style {
        speed_scale: 1.0,
        edge_weight: [1.0; EDGES],
    };

    /// Draws a style of `spread` from `rng` (nothing is drawn for a spread of 0).
    pub(crate) fn draw(spread: f64, rng: &mut ChaCha8Rng) -> Style {
        if spread == 0.0 {
            return Style::NONE;
        }
        let speed_scale = 1.0 + spread * (2.0 * rng.random::<f64>() - 1.0);
        let edge_weight = std::array::from_fn(|_| (spread * std_normal(rng)).exp());
        Style {
            speed_scale,
            edge_weight,
        }
    }

    /// A progress score weighted by the edge's preference (a gain grows, a loss is left alone, so
    /// the weight never turns a useless push into a useful one).
    pub(crate) fn weigh(&self, score: f64, edge: usize) -> f64 {
        if score > 0.0 {
            score * self.edge_weight[edge]
        } else {
            score
        }
    }
}

/// One standard normal draw (Box-Muller; `u1` in (0, 1]).
pub(crate) fn std_normal(rng: &mut ChaCha8Rng) -> f64 {
    let u1 = 1.0 - rng.random::<f64>();
    let u2 = rng.random::<f64>();
    (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
}
