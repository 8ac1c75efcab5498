//! [`Grid`]: the fixed b x b binning of the 2-D action space (paper §3, "TV-BID").
//!
//! The paper turns the N actions predicted for one timestep into a distribution on the simplex
//! Δ^{b²} by binning them on a b x b grid. The grid covers fixed bounds (default `[0, 512]²`, the pixel
//! space of Push-T actions), so bin edges never depend on the data.
//!
//! **Bin of a coordinate.** On an axis with bounds `[lo, hi]` and `b` bins, coordinate `x` falls into
//! `floor((x - lo) / (hi - lo) * b)` clamped to `[0, b - 1]` (computed in `f64` exactly as written).
//! So points outside the bounds land in the edge bins, and `x = hi` lands in the last bin.
//! The flat bin index of a point `(x, y)` is `ix * b + iy` (row-major over x, then y, like
//! `numpy.histogram2d(x, y)[0].ravel()`). A NaN or infinite coordinate has no bin ([`Grid::bin`]
//! returns `None`; histogram filling reports an error).
//!
//! ```
//! let g = tvd::Grid::pusht(4).unwrap(); // 4 x 4 bins over [0, 512]^2, 128 px each
//! assert_eq!(g.bin([0.0, 0.0]), Some(0));
//! assert_eq!(g.bin([130.0, 511.0]), Some(1 * 4 + 3));
//! assert_eq!(g.bin([-7.0, 900.0]), Some(3)); // clamped into the edge bins
//! assert_eq!(g.bin([f32::NAN, 1.0]), None);
//! ```

use crate::{Error, Result};

/// Lower corner of the Push-T action space in pixels.
pub const PUSHT_LO: [f64; 2] = [0.0, 0.0];
/// Upper corner of the Push-T action space in pixels.
pub const PUSHT_HI: [f64; 2] = [512.0, 512.0];
/// Largest accepted number of bins per axis (a 1024 x 1024 grid already has a million bins).
pub const MAX_BINS: usize = 1024;

/// `b x b` bins over the rectangle `[lo[0], hi[0]] x [lo[1], hi[1]]`; checked once at construction.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Grid {
    bins: usize,
    lo: [f64; 2],
    hi: [f64; 2],
}

impl Grid {
    /// A grid of `bins x bins` cells over `[lo, hi]`.
    ///
    /// Errors: `bins == 0` ([`Error::InvalidBins`]), `bins > MAX_BINS` ([`Error::TooManyBins`]),
    /// an axis whose bounds are not finite or not increasing ([`Error::InvalidBounds`]).
    pub fn new(bins: usize, lo: [f64; 2], hi: [f64; 2]) -> Result<Self> {
        if bins == 0 {
            return Err(Error::InvalidBins(bins));
        }
        if bins > MAX_BINS {
            return Err(Error::TooManyBins {
                bins,
                max: MAX_BINS,
            });
        }
        for axis in 0..2 {
            let (l, h) = (lo[axis], hi[axis]);
            // The width must be finite too, or every finite point would map to bin 0.
            if !(l.is_finite() && h.is_finite() && l < h && (h - l).is_finite()) {
                return Err(Error::InvalidBounds { axis, lo: l, hi: h });
            }
        }
        Ok(Self { bins, lo, hi })
    }

    /// A grid of `bins x bins` cells over the Push-T action space `[0, 512]²`.
    pub fn pusht(bins: usize) -> Result<Self> {
        Self::new(bins, PUSHT_LO, PUSHT_HI)
    }

    /// Bins per axis `b`.
    pub fn bins(&self) -> usize {
        self.bins
    }

    /// Total number of cells `b²` (the length of a histogram's probability vector).
    pub fn len(&self) -> usize {
        self.bins * self.bins
    }

    /// Always `false`: a grid has at least one cell. (Present for API symmetry with `len`.)
    pub fn is_empty(&self) -> bool {
        false
    }

    /// Lower corner.
    pub fn lo(&self) -> [f64; 2] {
        self.lo
    }

    /// Upper corner.
    pub fn hi(&self) -> [f64; 2] {
        self.hi
    }

    /// Bin of a finite coordinate `x` on `axis` (0 = x, 1 = y):
    /// `floor((x - lo) / (hi - lo) * b)` clamped to `[0, b - 1]`. A NaN maps to bin 0; use [`Grid::bin`]
    /// to reject non-finite points.
    #[inline]
    pub fn axis_bin(&self, axis: usize, x: f64) -> usize {
        let b = self.bins as f64;
        let t = (x - self.lo[axis]) / (self.hi[axis] - self.lo[axis]) * b;
        // For t >= 0, truncation equals floor (and avoids a libm call on baseline x86-64);
        // floor(t) >= b exactly when t >= b, and floor(t) < 0 exactly when t < 0.
        if t >= b {
            self.bins - 1
        } else if t >= 0.0 {
            t as usize
        } else {
            // Below the bounds (and NaN, which callers exclude beforehand).
            0
        }
    }

    /// Flat bin index `ix * b + iy` of point `p`, or `None` if a coordinate is NaN or infinite.
    #[inline]
    pub fn bin(&self, p: [f32; 2]) -> Option<usize> {
        if !(p[0].is_finite() && p[1].is_finite()) {
            return None;
        }
        let ix = self.axis_bin(0, f64::from(p[0]));
        let iy = self.axis_bin(1, f64::from(p[1]));
        Some(ix * self.bins + iy)
    }
}
