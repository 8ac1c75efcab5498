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

/// The precomputed tables of a 512 × 512 → `width × height` resize.
#[derive(Clone, Debug)]
pub(crate) struct Resize {
    pub width: usize,
    pub height: usize,
    x: Axis,
    y: Axis,
    /// Per output column, which weight sum `a0 + a1` (2047, 2048, 2049) it has.
    class: Vec<u8>,
    /// The class of every column, when they all have the same (the usual case).
    one_class: Option<u8>,
    /// `last[x]`: one past the last output column whose right source column is ≤ `x`.
    last: Vec<u16>,
}

/// The weight sums a pair of rounded weights can have.
const SUMS: [i32; 3] = [2047, 2048, 2049];

impl Resize {
    /// Tables for a `width × height` output (both ≥ 1).
    pub(crate) fn new(width: usize, height: usize) -> Self {
        let x = Axis::new(width, true);
        let class: Vec<u8> = x
            .taps
            .iter()
            .map(|&(_, _, a0, a1)| {
                SUMS.iter()
                    .position(|&s| s == a0 + a1)
                    .expect("rounded weights sum to 2048 ± 1") as u8
            })
            .collect();
        let one_class = class.iter().all(|&c| c == class[0]).then_some(class[0]);
        let mut last = vec![0u16; SRC];
        let mut d = 0;
        for (xs, l) in last.iter_mut().enumerate() {
            while d < width && x.taps[d].1 as usize <= xs {
                d += 1;
            }
            *l = d as u16;
        }
        Self {
            width,
            height,
            x,
            y: Axis::new(height, false),
            class,
            one_class,
            last,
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
    ///
    /// Where the four source pixels of a run of output pixels all have one palette colour (most of
    /// the frame), the result depends only on that colour, the row's weights and the column's
    /// weight sum: such runs are found on the source rows and filled from a per-row table; the
    /// other pixels get the full formula.
    pub(crate) fn run(&self, canvas: &Canvas, out: &mut [u8]) {
        let row_len = self.width * 3;
        debug_assert_eq!(out.len(), self.height * row_len);
        let colours = canvas.colours();
        let n_pal = PALETTE_LEN.min(colours.len());
        let mut uniform = [[[0u8; 3]; 3]; PALETTE_LEN];
        for (dy, dst) in out.chunks_exact_mut(row_len).enumerate() {
            let (r0, r1, b0, b1) = self.y.taps[dy];
            let top = canvas
                .row(r0 as usize)
                .expect("the canvas keeps every row the resize reads");
            let bot = canvas
                .row(r1 as usize)
                .expect("the canvas keeps every row the resize reads");
            let vert = |s0: i32, s1: i32| -> u8 {
                let v = (((s0 >> 4) * b0) >> 16) + (((s1 >> 4) * b1) >> 16);
                ((v + 2) >> 2).clamp(0, 255) as u8
            };
            for (c, u) in colours[..n_pal].iter().zip(uniform.iter_mut()) {
                for (cls, sum) in SUMS.iter().enumerate() {
                    if self.one_class.is_some_and(|one| one as usize != cls) {
                        continue;
                    }
                    for k in 0..3 {
                        let s = i32::from(c[k]) * sum;
                        u[cls][k] = vert(s, s);
                    }
                }
            }
            let mut dx = 0;
            while dx < self.width {
                let (x0, x1, a0, a1) = self.x.taps[dx];
                let (x0, x1) = (x0 as usize, x1 as usize);
                let (i00, i01, i10, i11) = (top[x0], top[x1], bot[x0], bot[x1]);
                if i00 == i01 && i10 == i11 && i00 == i10 && (i00 as usize) < n_pal {
                    // Every output column up to the end of this uniform source run.
                    let end = (self.last[run_end(top, bot, x1, i00)] as usize).max(dx + 1);
                    let u = &uniform[i00 as usize];
                    let span = &mut dst[3 * dx..3 * end];
                    match self.one_class {
                        Some(cls) => {
                            let rgb = u[cls as usize];
                            for p in span.chunks_exact_mut(3) {
                                p.copy_from_slice(&rgb);
                            }
                        }
                        None => {
                            for (p, &cls) in span.chunks_exact_mut(3).zip(&self.class[dx..end]) {
                                p.copy_from_slice(&u[cls as usize]);
                            }
                        }
                    }
                    dx = end;
                } else {
                    let (c00, c01) = (colours[i00 as usize], colours[i01 as usize]);
                    let (c10, c11) = (colours[i10 as usize], colours[i11 as usize]);
                    let d = &mut dst[3 * dx..3 * dx + 3];
                    for k in 0..3 {
                        let s0 = i32::from(c00[k]) * a0 + i32::from(c01[k]) * a1;
                        let s1 = i32::from(c10[k]) * a0 + i32::from(c11[k]) * a1;
                        d[k] = vert(s0, s1);
                    }
                    dx += 1;
                }
            }
        }
    }
}

/// The last column `e ≥ from` such that both rows hold `c` on `from..=e` (given they do at `from`),
/// comparing 8 columns at a time.
fn run_end(top: &[u8], bot: &[u8], from: usize, c: u8) -> usize {
    let wide = u64::from_ne_bytes([c; 8]);
    let mut x = from + 1;
    while x + 8 <= SRC {
        let t = u64::from_ne_bytes(top[x..x + 8].try_into().expect("8 bytes"));
        let b = u64::from_ne_bytes(bot[x..x + 8].try_into().expect("8 bytes"));
        if t != wide || b != wide {
            break;
        }
        x += 8;
    }
    while x < SRC && top[x] == c && bot[x] == c {
        x += 1;
    }
    x - 1
}

/// Entries of the fixed palette (indices above are antialiased blends).
const PALETTE_LEN: usize = super::PALETTE.len();
