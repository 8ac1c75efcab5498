//! [`Histogram`]: counts of N points on a [`Grid`], read as a probability vector on Δ^{b²} (paper §3).
//!
//! The histogram stores integer counts and the number of points; probabilities are `count / total`.
//! Its total variation distance to another histogram ([`Histogram::tvd`]) is computed from the counts
//! exactly (one rounding at the end): `TVD = Σ_i |c_i·m − d_i·n| / (2·n·m)` for totals `n`, `m`,
//! which equals `½ Σ_i |c_i/n − d_i/m|` (the paper's `½ Σ |P_i − Q_i|`).
//!
//! Buffers are reused: [`Histogram::fill`] overwrites the counts in place and never allocates once
//! its list of occupied cells has grown. Filling and [`Histogram::tvd`] cost O(N), not O(b²): the
//! histogram remembers which cells are occupied, so a fine grid (b = 16) costs no more than a coarse one.
//!
//! ```
//! let g = tvd::Grid::pusht(2).unwrap();
//! let p = tvd::Histogram::from_points(g, &[[10.0, 10.0], [10.0, 300.0]]).unwrap();
//! let q = tvd::Histogram::from_points(g, &[[10.0, 10.0], [400.0, 400.0]]).unwrap();
//! assert_eq!(p.to_probabilities(), vec![0.5, 0.5, 0.0, 0.0]);
//! assert_eq!(p.tvd(&q), 0.5);
//! assert_eq!(p.tvd(&p), 0.0);
//! ```

use crate::{Chunks, Error, Grid, Result};

/// Integer counts of points per cell of a [`Grid`], with their total.
#[derive(Clone, Debug)]
pub struct Histogram {
    grid: Grid,
    counts: Vec<u64>,
    /// Occupied cells (count > 0), each once, in order of first occupation.
    occupied: Vec<usize>,
    total: u64,
}

impl Histogram {
    /// An empty histogram (total 0) on `grid`; fill it with [`Histogram::fill`] or [`Histogram::fill_step`].
    pub fn new(grid: Grid) -> Self {
        Self {
            grid,
            counts: vec![0; grid.len()],
            occupied: Vec::new(),
            total: 0,
        }
    }

    /// The histogram of `points` on `grid`. Errors on an empty slice or a non-finite point.
    pub fn from_points(grid: Grid, points: &[[f32; 2]]) -> Result<Self> {
        let mut h = Self::new(grid);
        h.fill(points)?;
        Ok(h)
    }

    /// Replaces the content with the histogram of `points`.
    ///
    /// Errors: no point ([`Error::EmptySamples`]), a NaN/infinite point ([`Error::NonFinitePoint`],
    /// naming its index). On error the histogram is left empty.
    pub fn fill(&mut self, points: &[[f32; 2]]) -> Result<()> {
        self.fill_from(points.iter().copied())
    }

    /// Replaces the content with the histogram of step `t` of every chunk of `chunks`
    /// (the N actions predicted for one timestep). Panics if `t >= chunks.ph()`.
    pub fn fill_step(&mut self, chunks: Chunks<'_>, t: usize) -> Result<()> {
        self.fill_from(chunks.step(t))
    }

    /// Replaces the content with the histogram of the points yielded by `points`.
    pub fn fill_from<I: IntoIterator<Item = [f32; 2]>>(&mut self, points: I) -> Result<()> {
        self.clear();
        let grid = self.grid;
        let counts = &mut self.counts[..];
        let occupied = &mut self.occupied;
        let points = points.into_iter();
        // Room for every point up front, so the loop below never grows the vector (exact-size inputs).
        occupied.resize(points.size_hint().0, 0);
        let mut n_occupied = 0;
        let mut total = 0u64;
        for (index, p) in points.enumerate() {
            let Some(k) = grid.bin(p) else {
                occupied.truncate(n_occupied);
                self.total = total;
                self.clear();
                return Err(Error::NonFinitePoint {
                    index,
                    x: p[0],
                    y: p[1],
                });
            };
            // Branch-free bookkeeping of newly occupied cells (whether a cell is new is unpredictable).
            if n_occupied == occupied.len() {
                occupied.push(0);
            }
            occupied[n_occupied] = k;
            n_occupied += usize::from(counts[k] == 0);
            counts[k] += 1;
            total += 1;
        }
        occupied.truncate(n_occupied);
        self.total = total;
        if total == 0 {
            return Err(Error::EmptySamples("histogram"));
        }
        Ok(())
    }

    /// Empties the histogram in O(occupied cells).
    fn clear(&mut self) {
        for &k in &self.occupied {
            self.counts[k] = 0;
        }
        self.occupied.clear();
        self.total = 0;
    }

    /// The grid the histogram lives on.
    pub fn grid(&self) -> &Grid {
        &self.grid
    }

    /// Counts per cell, indexed like [`Grid::bin`].
    pub fn counts(&self) -> &[u64] {
        &self.counts
    }

    /// The occupied cells (count > 0), each once, in order of first occupation.
    pub fn occupied(&self) -> &[usize] {
        &self.occupied
    }

    /// Number of points counted.
    pub fn total(&self) -> u64 {
        self.total
    }

    /// `true` when no point has been counted.
    pub fn is_empty(&self) -> bool {
        self.total == 0
    }

    /// Probability mass of cell `bin` (`count / total`). Panics on an empty histogram.
    #[track_caller]
    pub fn probability(&self, bin: usize) -> f64 {
        assert!(self.total > 0, "probability of an empty histogram");
        self.counts[bin] as f64 / self.total as f64
    }

    /// Writes the probability vector into `out` (length `b²`). Panics on an empty histogram or a wrong length.
    #[track_caller]
    pub fn probabilities_into(&self, out: &mut [f64]) {
        assert!(self.total > 0, "probabilities of an empty histogram");
        assert_eq!(out.len(), self.counts.len(), "output length must be b²");
        let n = self.total as f64;
        for (o, &c) in out.iter_mut().zip(&self.counts) {
            *o = c as f64 / n;
        }
    }

    /// The probability vector as a new `Vec` (length `b²`). Panics on an empty histogram.
    #[track_caller]
    pub fn to_probabilities(&self) -> Vec<f64> {
        let mut out = vec![0.0; self.counts.len()];
        self.probabilities_into(&mut out);
        out
    }

    /// Total variation distance `½ Σ_i |P_i − Q_i|` to `other`, computed exactly from the counts.
    ///
    /// Panics if either histogram is empty or the grids differ (programming errors, not data errors).
    #[track_caller]
    pub fn tvd(&self, other: &Histogram) -> f64 {
        assert!(
            self.total > 0 && other.total > 0,
            "TVD of an empty histogram"
        );
        assert_eq!(
            self.grid, other.grid,
            "TVD between histograms on different grids"
        );
        if self.total == other.total {
            // Same N (the usual case): Σ_i |c_i − d_i| / (2N) over the union of occupied cells.
            let mut s: u64 = 0;
            for &k in &self.occupied {
                s += self.counts[k].abs_diff(other.counts[k]);
            }
            for &k in &other.occupied {
                if self.counts[k] == 0 {
                    s += other.counts[k];
                }
            }
            return s as f64 / (2 * self.total) as f64;
        }
        // Σ_i |c_i·m − d_i·n| / (2nm); integer arithmetic is exact, so the order does not matter.
        let (n, m) = (u128::from(self.total), u128::from(other.total));
        let mut s: u128 = 0;
        for &k in &self.occupied {
            s += (u128::from(self.counts[k]) * m).abs_diff(u128::from(other.counts[k]) * n);
        }
        for &k in &other.occupied {
            if self.counts[k] == 0 {
                s += u128::from(other.counts[k]) * n;
            }
        }
        s as f64 / (2 * n * m) as f64
    }
}

/// Equal when on the same grid with the same counts (the order cells were occupied in is ignored).
impl PartialEq for Histogram {
    fn eq(&self, other: &Self) -> bool {
        self.grid == other.grid && self.total == other.total && self.counts == other.counts
    }
}
