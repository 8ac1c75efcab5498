//! [`Estimator`]: the pairwise (TV-BID) and sliding-window (SW-BID) TVD estimators of paper §3.
//!
//! **Pairwise** ([`Estimator::pairwise`]). The previous decision drew `prev` (N chunks of PH steps) at
//! time t, the current one draws `curr` at t + AH. They overlap on PH − AH timesteps. For
//! `x = 1..=PH−AH` the histogram of `prev[:, AH+x−1]` is compared with that of `curr[:, x−1]`:
//!
//! `TVD̄ = Σ_x ρ_x · TVD(P^prev_{t+AH+x−1}, P^curr_{t+AH+x−1})`, `ρ_x = γ^x / Σ_{j=1}^{PH−AH} γ^j`.
//!
//! **Sliding window** ([`Estimator::sliding_window`], paper "Sliding Window BID", AH = 1). The set drawn
//! k decisions ago, `P_{t−k}`, predicted the current timestep at its step k. With
//! `K = min(CQ, PH − 1, sets available)`:
//!
//! `TVD̄_t = Σ_{k=1}^{K} ρ_k · TVD(P_t[:, 0], P_{t−k}[:, k])`, `ρ_k = γ^k / Σ_{j=1}^{K} γ^j`.
//!
//! (The paper normalises over `k = 1..PH−1`; with a window of CQ sets, and early in an episode, only K
//! terms exist, so the weights are normalised over those.) With CQ = 1 this is the previous set's
//! prediction for the current step against the current one.
//!
//! The mean is computed as `Σ γ^x·TVD_x / Σ γ^x` (algebraically the same as `Σ ρ_x·TVD_x`), which keeps it
//! in `[0, 1]` under rounding. No overlap (no previous set, or PH − AH = 0) is reported as
//! [`Estimate::NoOverlap`], never as a TVD of 0. γ has no value in the paper; callers default to 0.9.
//!
//! The estimator only holds scratch buffers: the history is passed explicitly, so the same call serves
//! stateless scoring and the stateful trackers ([`crate::PairwiseTracker`], [`crate::WindowTracker`]).
//!
//! ```
//! use tvd::{Chunks, Estimator, Grid};
//! // Two chunks of PH = 3 steps each, drawn one step apart (AH = 1).
//! let prev = [[10.0, 10.0], [100.0, 100.0], [300.0, 300.0], [10.0, 10.0], [100.0, 100.0], [300.0, 300.0]];
//! let curr = [[100.0, 100.0], [300.0, 300.0], [500.0, 500.0], [100.0, 100.0], [500.0, 10.0], [500.0, 500.0]];
//! let mut est = Estimator::new(Grid::pusht(4).unwrap(), 1.0).unwrap();
//! let prev = Chunks::new(&prev, 2, 3).unwrap();
//! let curr = Chunks::new(&curr, 2, 3).unwrap();
//! let e = est.pairwise(Some(prev), curr, 1).unwrap();
//! // Step t+1: both sets put their 2 points in one bin (TVD 0). Step t+2: one of the two moved (TVD 0.5).
//! assert_eq!(e.terms(), &[0.0, 0.5]);
//! assert_eq!(e.mean(), Some(0.25));
//! ```

use crate::weights::raw_weights;
use crate::{Chunks, Error, Grid, Histogram, PastSamples, Result, weights::check_gamma};

/// Why an estimator produced no TVD.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum NoOverlap {
    /// There is no earlier sample set (first decision of an episode).
    NoPrevious,
    /// The sets share no timestep: PH − AH = 0 (pairwise) or PH = 1 (sliding window).
    NoOverlappingSteps,
}

/// The weighted mean TVD and the terms it averages.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Overlap<'a> {
    /// `TVD̄ ∈ [0, 1]`.
    pub mean: f64,
    /// Per-term TVDs: per overlapping step x (pairwise) or per lag k (sliding window), in order.
    pub terms: &'a [f64],
    /// The weights ρ of the terms (they sum to 1).
    pub weights: &'a [f64],
}

/// Result of an estimator: a TVD or an explicit reason why there is none.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Estimate<'a> {
    /// At least one overlapping timestep: a TVD.
    Overlap(Overlap<'a>),
    /// Nothing to compare.
    NoOverlap(NoOverlap),
}

impl<'a> Estimate<'a> {
    /// `TVD̄`, or `None` when there is no overlap.
    pub fn mean(&self) -> Option<f64> {
        match self {
            Estimate::Overlap(o) => Some(o.mean),
            Estimate::NoOverlap(_) => None,
        }
    }

    /// The per-term TVDs (empty when there is no overlap).
    pub fn terms(&self) -> &'a [f64] {
        match self {
            Estimate::Overlap(o) => o.terms,
            Estimate::NoOverlap(_) => &[],
        }
    }
}

/// Scratch for the TVD estimators on a fixed grid and decay γ. Reuses its buffers across calls.
#[derive(Clone, Debug)]
pub struct Estimator {
    grid: Grid,
    gamma: f64,
    reference: Histogram,
    other: Histogram,
    terms: Vec<f64>,
    weights: Vec<f64>,
}

/// Checks that the sliding window length CQ is at least 1.
pub fn check_window(window: usize) -> Result<()> {
    if window == 0 {
        return Err(Error::InvalidWindow(window));
    }
    Ok(())
}

impl Estimator {
    /// An estimator on `grid` with decay `gamma ∈ (0, 1]` ([`Error::InvalidGamma`] otherwise).
    pub fn new(grid: Grid, gamma: f64) -> Result<Self> {
        check_gamma(gamma)?;
        Ok(Self {
            grid,
            gamma,
            reference: Histogram::new(grid),
            other: Histogram::new(grid),
            terms: Vec::with_capacity(8),
            weights: Vec::with_capacity(8),
        })
    }

    /// The grid.
    pub fn grid(&self) -> &Grid {
        &self.grid
    }

    /// The decay γ.
    pub fn gamma(&self) -> f64 {
        self.gamma
    }

    /// Pairwise TVD between the previous decision's set `prev` (drawn at t) and `curr` (drawn at t + `ah`).
    ///
    /// Errors: `ah` outside `1..=PH`, an empty set, `prev` with another PH, a non-finite point.
    /// `None` for `prev` gives [`NoOverlap::NoPrevious`]; `ah == PH` gives [`NoOverlap::NoOverlappingSteps`].
    pub fn pairwise(
        &mut self,
        prev: Option<Chunks<'_>>,
        curr: Chunks<'_>,
        ah: usize,
    ) -> Result<Estimate<'_>> {
        let ph = curr.ph();
        if ah == 0 || ah > ph {
            return Err(Error::InvalidAh { ah, ph });
        }
        if curr.is_empty() {
            return Err(Error::EmptySamples("current sample set"));
        }
        let Some(prev) = prev else {
            return Ok(Estimate::NoOverlap(NoOverlap::NoPrevious));
        };
        if prev.ph() != ph {
            return Err(Error::PhMismatch {
                what: "previous sample set",
                expected: ph,
                got: prev.ph(),
            });
        }
        if prev.is_empty() {
            return Err(Error::EmptySamples("previous sample set"));
        }
        let overlap = ph - ah;
        if overlap == 0 {
            return Ok(Estimate::NoOverlap(NoOverlap::NoOverlappingSteps));
        }
        self.terms.clear();
        for x in 1..=overlap {
            self.reference.fill_step(curr, x - 1)?;
            self.other.fill_step(prev, ah + x - 1)?;
            self.terms.push(self.reference.tvd(&self.other));
        }
        Ok(self.finish())
    }

    /// Sliding-window TVD of `curr` against the last `window` (CQ) sets of `past` (AH = 1: the set
    /// drawn k decisions ago is read at its step k).
    ///
    /// Errors: `window == 0`, an empty set, a past set with another PH, a non-finite point.
    pub fn sliding_window<P: PastSamples + ?Sized>(
        &mut self,
        past: &P,
        curr: Chunks<'_>,
        window: usize,
    ) -> Result<Estimate<'_>> {
        check_window(window)?;
        if curr.is_empty() {
            return Err(Error::EmptySamples("current sample set"));
        }
        let ph = curr.ph();
        if past.count() == 0 {
            return Ok(Estimate::NoOverlap(NoOverlap::NoPrevious));
        }
        let k_max = window.min(ph - 1).min(past.count());
        if k_max == 0 {
            return Ok(Estimate::NoOverlap(NoOverlap::NoOverlappingSteps));
        }
        self.reference.fill_step(curr, 0)?;
        self.terms.clear();
        for k in 1..=k_max {
            let set = past.back(k).expect("k <= past.count()");
            if set.ph() != ph {
                return Err(Error::PhMismatch {
                    what: "past sample set",
                    expected: ph,
                    got: set.ph(),
                });
            }
            if set.is_empty() {
                return Err(Error::EmptySamples("past sample set"));
            }
            self.other.fill_step(set, k)?;
            self.terms.push(self.reference.tvd(&self.other));
        }
        Ok(self.finish())
    }

    /// Weights and weighted mean of `self.terms`.
    fn finish(&mut self) -> Estimate<'_> {
        self.weights.resize(self.terms.len(), 0.0);
        let total = raw_weights(self.gamma, &mut self.weights);
        let weighted: f64 = self
            .weights
            .iter()
            .zip(&self.terms)
            .map(|(w, t)| w * t)
            .sum();
        let mean = weighted / total;
        for w in &mut self.weights {
            *w /= total;
        }
        Estimate::Overlap(Overlap {
            mean,
            terms: &self.terms,
            weights: &self.weights,
        })
    }
}
