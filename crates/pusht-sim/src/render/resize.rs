//! OpenCV 4's `cv2.resize(..., INTER_LINEAR)` of a `uint8` image, bit for bit
//! (`docs/reference/gym-pusht.md` §8).
//!
//! OpenCV samples the source at `(d + 0.5)·src/dst − 0.5` (computed in `float`), keeps the two
//! neighbouring pixels with 11-bit weights `rint((1 − f)·2048)` and `rint(f·2048)` (each rounded
//! on its own, so a pair may sum to 2047 or 2049), resizes rows exactly in integers
//! (`S = p0·a0 + p1·a1`) and then columns with its 16-bit SIMD rounding
//! `(((S0 >> 4)·b0 >> 16) + ((S1 >> 4)·b1 >> 16) + 2) >> 2` — used for every pixel, the scalar
//! tail included. Only the two source columns and rows of each output pixel are ever read, which
//! is why the canvas keeps only those rows for a small observation.

use super::canvas::Canvas;
use super::pygame::SIDE;

const SRC: usize = SIDE as usize;

/// One axis of the resize: for each output index, the two source indices and their weights.
#[derive(Clone, Debug, PartialEq)]
struct Axis {
    taps: Vec<(u16, u16, i32, i32)>,
}

impl Axis {
    /// `clamp_fraction`: the horizontal pass sets the weight to (1, 0) at the borders, the vertical
    /// pass only clamps the rows.
    fn new(dst: usize, clamp_fraction: bool) -> Self {
        let scale = 1.0 / (dst as f64 / SRC as f64);
        let taps = (0..dst)
            .map(|d| {
                let mut f = ((d as f64 + 0.5) * scale - 0.5) as f32;
                let mut s = f.floor() as i32;
                f -= s as f32;
                if clamp_fraction {
                    if s < 0 {
                        f = 0.0;
                        s = 0;
                    }
                    if s >= SRC as i32 - 1 {
                        f = 0.0;
                        s = SRC as i32 - 1;
                    }
                }
                let w0 = ((1.0 - f) * 2048.0).round_ties_even() as i32;
                let w1 = (f * 2048.0).round_ties_even() as i32;
                let clamp = |i: i32| i.clamp(0, SRC as i32 - 1) as u16;
                (clamp(s), clamp(s + 1), w0, w1)
            })
            .collect();
        Self { taps }
    }
}

/// The precomputed tables of a 512 × 512 → `width × height` resize and its two row buffers.
#[derive(Clone, Debug)]
pub(crate) struct Resize {
    pub width: usize,
    pub height: usize,
    x: Axis,
    y: Axis,
    /// Row-resized source rows `[2][width·3]` and the source row each holds.
    hrows: Vec<i32>,
    tags: [usize; 2],
}

impl Resize {
    /// Tables for a `width × height` output (both ≥ 1).
    pub(crate) fn new(width: usize, height: usize) -> Self {
        Self {
            width,
            height,
            x: Axis::new(width, true),
            y: Axis::new(height, false),
            hrows: vec![0; 2 * width * 3],
            tags: [usize::MAX; 2],
        }
    }

    /// Which of the 512 canvas rows the resize reads.
    pub(crate) fn rows_read(&self) -> Vec<bool> {
        let mut keep = vec![false; SRC];
        for &(r0, r1, _, _) in &self.y.taps {
            keep[r0 as usize] = true;
            keep[r1 as usize] = true;
        }
        keep
    }

    /// Resizes `canvas` into `out` (`height × width × 3`, RGB).
    pub(crate) fn run(&mut self, canvas: &Canvas, out: &mut [u8]) {
        let row_len = self.width * 3;
        debug_assert_eq!(out.len(), self.height * row_len);
        self.tags = [usize::MAX; 2];
        for (dy, dst) in out.chunks_exact_mut(row_len).enumerate() {
            let (r0, r1, b0, b1) = self.y.taps[dy];
            let (s0, s1) = self.hrows_for(canvas, r0 as usize, r1 as usize);
            let (lo, hi) = self.hrows.split_at(row_len);
            let (h0, h1) = match (s0, s1) {
                (0, 1) => (lo, hi),
                (1, 0) => (hi, lo),
                (0, 0) => (lo, lo),
                _ => (hi, hi),
            };
            for ((d, &a), &b) in dst.iter_mut().zip(h0).zip(h1) {
                let v = (((a >> 4) * b0) >> 16) + (((b >> 4) * b1) >> 16);
                *d = ((v + 2) >> 2).clamp(0, 255) as u8;
            }
        }
    }

    /// The buffer slots holding source rows `r0` and `r1` resized horizontally, computing the
    /// missing ones (consecutive output rows share rows when enlarging).
    fn hrows_for(&mut self, canvas: &Canvas, r0: usize, r1: usize) -> (usize, usize) {
        let find = |tags: &[usize; 2], r: usize| tags.iter().position(|&t| t == r);
        let s0 = match find(&self.tags, r0) {
            Some(s) => s,
            None => {
                let s = if self.tags[0] == r1 { 1 } else { 0 };
                self.hrow(canvas, s, r0);
                s
            }
        };
        let s1 = match find(&self.tags, r1) {
            Some(s) => s,
            None => {
                self.hrow(canvas, 1 - s0, r1);
                1 - s0
            }
        };
        (s0, s1)
    }

    /// Resizes source row `r` horizontally into buffer slot `s`.
    fn hrow(&mut self, canvas: &Canvas, s: usize, r: usize) {
        self.tags[s] = r;
        let row_len = self.width * 3;
        let dst = &mut self.hrows[s * row_len..(s + 1) * row_len];
        let src = canvas
            .row(r)
            .expect("the canvas keeps every row the resize reads");
        let colours = canvas.colours();
        for (d, &(x0, x1, a0, a1)) in dst.chunks_exact_mut(3).zip(&self.x.taps) {
            let (i0, i1) = (src[x0 as usize], src[x1 as usize]);
            let c0 = colours[i0 as usize];
            if i0 == i1 {
                let a = a0 + a1;
                for k in 0..3 {
                    d[k] = i32::from(c0[k]) * a;
                }
            } else {
                let c1 = colours[i1 as usize];
                for k in 0..3 {
                    d[k] = i32::from(c0[k]) * a0 + i32::from(c1[k]) * a1;
                }
            }
        }
    }
}
