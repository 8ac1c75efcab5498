//! [`Chunks`]: a borrowed, row-major view of N action chunks of PH two-dimensional actions.
//!
//! A policy that predicts action chunks returns, per decision, `N` chunks of `PH` actions
//! (`N x PH x 2`, pixel coordinates for Push-T). This view lets callers pass such buffers without copies.
//! Element `(i, t)` (chunk `i`, step `t`) lives at `data[i * ph + t]`.
//!
//! ```
//! let data = [[0.0, 0.0], [1.0, 1.0], [2.0, 2.0], [3.0, 3.0], [4.0, 4.0], [5.0, 5.0]];
//! let c = tvd::Chunks::new(&data, 2, 3).unwrap(); // 2 chunks of 3 steps
//! assert_eq!(c.get(1, 0), [3.0, 3.0]);
//! assert_eq!(c.step(2).collect::<Vec<_>>(), vec![[2.0, 2.0], [5.0, 5.0]]);
//! ```

use crate::{Error, Result};

/// `n` chunks of `ph` 2-D actions, row-major (`data[i * ph + t]` is step `t` of chunk `i`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Chunks<'a> {
    data: &'a [[f32; 2]],
    n: usize,
    ph: usize,
}

impl<'a> Chunks<'a> {
    /// A view of `n` chunks of `ph` steps over `data`; `data.len()` must be `n * ph` and `ph >= 1`.
    /// `n = 0` (an empty set) is allowed.
    pub fn new(data: &'a [[f32; 2]], n: usize, ph: usize) -> Result<Self> {
        if ph == 0 {
            return Err(Error::ZeroHorizon);
        }
        if n.checked_mul(ph) != Some(data.len()) {
            return Err(Error::ChunkShape {
                len: data.len(),
                n,
                ph,
            });
        }
        Ok(Self { data, n, ph })
    }

    /// A view over a flat `[x0, y0, x1, y1, ...]` buffer of `n * ph * 2` floats.
    pub fn from_flat(data: &'a [f32], n: usize, ph: usize) -> Result<Self> {
        let (pairs, rest) = data.as_chunks::<2>();
        if !rest.is_empty() {
            return Err(Error::OddFlatLength(data.len()));
        }
        Self::new(pairs, n, ph)
    }

    /// A set holding the single chunk `chunk` (`n = 1`, `ph = chunk.len()`).
    pub fn single(chunk: &'a [[f32; 2]]) -> Result<Self> {
        Self::new(chunk, 1, chunk.len())
    }

    /// Number of chunks `N`.
    pub fn n(&self) -> usize {
        self.n
    }

    /// Steps per chunk `PH`.
    pub fn ph(&self) -> usize {
        self.ph
    }

    /// `true` when the set holds no chunk.
    pub fn is_empty(&self) -> bool {
        self.n == 0
    }

    /// The underlying row-major buffer.
    pub fn as_slice(&self) -> &'a [[f32; 2]] {
        self.data
    }

    /// Chunk `i` as a slice of `ph` actions. Panics if `i >= n`.
    #[track_caller]
    pub fn chunk(&self, i: usize) -> &'a [[f32; 2]] {
        assert!(i < self.n, "chunk index {i} out of range (n = {})", self.n);
        &self.data[i * self.ph..(i + 1) * self.ph]
    }

    /// Step `t` of chunk `i`. Panics if out of range.
    #[track_caller]
    pub fn get(&self, i: usize, t: usize) -> [f32; 2] {
        assert!(t < self.ph, "step {t} out of range (ph = {})", self.ph);
        self.chunk(i)[t]
    }

    /// The `n` actions predicted for step `t`, one per chunk (the points of one histogram). Panics if `t >= ph`.
    #[track_caller]
    pub fn step(&self, t: usize) -> impl ExactSizeIterator<Item = [f32; 2]> + Clone + 'a {
        assert!(t < self.ph, "step {t} out of range (ph = {})", self.ph);
        let data = self.data;
        let ph = self.ph;
        (0..self.n).map(move |i| data[i * ph + t])
    }

    /// Iterates over the chunks.
    pub fn iter(&self) -> impl ExactSizeIterator<Item = &'a [[f32; 2]]> + 'a {
        self.data.chunks_exact(self.ph)
    }

    /// The first `(chunk, step)` holding a NaN or infinite coordinate, if any.
    pub fn first_non_finite(&self) -> Option<(usize, usize)> {
        self.data
            .iter()
            .position(|p| !(p[0].is_finite() && p[1].is_finite()))
            .map(|k| (k / self.ph, k % self.ph))
    }
}
