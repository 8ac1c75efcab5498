//! Stateful estimators: [`PairwiseTracker`] and [`WindowTracker`] remember past sample sets themselves.
//!
//! Feed each decision's samples to `observe`: it estimates the TVD against the remembered sets, then
//! records the new set. Call `reset` at the start of every episode.
//!
//! ```
//! use tvd::{Chunks, Grid, PairwiseTracker};
//! let mut t = PairwiseTracker::new(Grid::pusht(8).unwrap(), 0.9, 1).unwrap();
//! let a = [[100.0, 100.0]; 5];
//! assert_eq!(t.observe(Chunks::new(&a, 1, 5).unwrap()).unwrap().mean(), None); // first decision
//! assert_eq!(t.observe(Chunks::new(&a, 1, 5).unwrap()).unwrap().mean(), Some(0.0)); // nothing moved
//! ```

use crate::{Chunks, Error, Estimate, Estimator, Grid, History, PastSamples, Result, check_window};

/// Pairwise TVD (TV-BID) between each decision's set and the previous decision's set.
#[derive(Clone, Debug)]
pub struct PairwiseTracker {
    estimator: Estimator,
    ah: usize,
    history: History,
}

impl PairwiseTracker {
    /// A tracker on `grid` with decay `gamma`, for decisions `ah >= 1` steps apart.
    pub fn new(grid: Grid, gamma: f64, ah: usize) -> Result<Self> {
        if ah == 0 {
            return Err(Error::InvalidAh { ah, ph: 0 });
        }
        Ok(Self {
            estimator: Estimator::new(grid, gamma)?,
            ah,
            history: History::new(1),
        })
    }

    /// TVD of `curr` against the previous set, then records `curr`. On error nothing is recorded.
    pub fn observe(&mut self, curr: Chunks<'_>) -> Result<Estimate<'_>> {
        let e = self
            .estimator
            .pairwise(self.history.back(1), curr, self.ah)?;
        self.history.push(curr);
        Ok(e)
    }

    /// Forgets the previous set (start of an episode).
    pub fn reset(&mut self) {
        self.history.clear();
    }
}

/// Sliding-window TVD (SW-BID) of each decision's set against the last CQ sets.
#[derive(Clone, Debug)]
pub struct WindowTracker {
    estimator: Estimator,
    window: usize,
    history: History,
}

impl WindowTracker {
    /// A tracker on `grid` with decay `gamma` over the last `window >= 1` sets.
    pub fn new(grid: Grid, gamma: f64, window: usize) -> Result<Self> {
        check_window(window)?;
        Ok(Self {
            estimator: Estimator::new(grid, gamma)?,
            window,
            history: History::new(window),
        })
    }

    /// TVD of `curr` against the remembered sets, then records `curr`. On error nothing is recorded.
    pub fn observe(&mut self, curr: Chunks<'_>) -> Result<Estimate<'_>> {
        let e = self
            .estimator
            .sliding_window(&self.history, curr, self.window)?;
        self.history.push(curr);
        Ok(e)
    }

    /// Forgets every set (start of an episode).
    pub fn reset(&mut self) {
        self.history.clear();
    }
}
