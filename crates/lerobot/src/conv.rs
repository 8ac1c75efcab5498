//! 2-d convolution and max pooling on channels-last (`H x W x C`) feature maps, as torch's
//! `Conv2d` and `MaxPool2d` compute them for one image.
//!
//! A convolution is an im2col gather (each output pixel's `k x k x C` receptive field, zero-padded,
//! in `(ky, kx, c)` order) followed by one [`Dense`] product whose rows are the output pixels: the
//! fixed-order kernel makes every output independent of the thread count and SIMD level.
//!
//! ```
//! use lerobot_vqbet::conv::Conv2d;
//! // A 1-channel 3x3 box filter with padding 1 on a 2x2 image of ones.
//! let conv = Conv2d::from_torch(&[1.0; 9], None, 1, 1, 3, 1, 1);
//! let (mut cols, mut y) = (Vec::new(), Vec::new());
//! let (h, w) = conv.forward(&[1.0; 4], 2, 2, &mut cols, &mut y);
//! assert_eq!((h, w, y), (2, 2, vec![4.0; 4]));
//! ```

use crate::dense::Dense;

/// A square convolution (torch `Conv2d` with equal kernel, stride and padding on both axes).
#[derive(Clone, Debug)]
pub struct Conv2d {
    /// Input channels.
    pub cin: usize,
    /// Output channels.
    pub cout: usize,
    /// Kernel size.
    pub k: usize,
    /// Stride.
    pub stride: usize,
    /// Zero padding on every side.
    pub pad: usize,
    dense: Dense,
}

impl Conv2d {
    /// From torch's weight layout `[cout x cin x k x k]` and an optional bias.
    pub fn from_torch(
        w: &[f32],
        b: Option<&[f32]>,
        cin: usize,
        cout: usize,
        k: usize,
        stride: usize,
        pad: usize,
    ) -> Conv2d {
        assert_eq!(w.len(), cout * cin * k * k, "Conv2d: weight shape");
        let din = k * k * cin;
        let mut rows = vec![0.0; din * cout];
        for o in 0..cout {
            for c in 0..cin {
                for ky in 0..k {
                    for kx in 0..k {
                        rows[((ky * k + kx) * cin + c) * cout + o] =
                            w[((o * cin + c) * k + ky) * k + kx];
                    }
                }
            }
        }
        Conv2d {
            cin,
            cout,
            k,
            stride,
            pad,
            dense: Dense::from_rows(&rows, b, din, cout),
        }
    }

    /// Output side for an input side `n`.
    pub fn out_size(&self, n: usize) -> usize {
        (n + 2 * self.pad - self.k) / self.stride + 1
    }

    /// Convolves `x` (`h x w x cin`) into `y` (resized to `ho x wo x cout`); `cols` is scratch.
    /// Returns `(ho, wo)`.
    pub fn forward(
        &self,
        x: &[f32],
        h: usize,
        w: usize,
        cols: &mut Vec<f32>,
        y: &mut Vec<f32>,
    ) -> (usize, usize) {
        assert_eq!(
            x.len(),
            h * w * self.cin,
            "Conv2d: input is not {h}x{w}x{}",
            self.cin
        );
        let (ho, wo) = (self.out_size(h), self.out_size(w));
        y.clear();
        y.resize(ho * wo * self.cout, 0.0);
        if self.k == 1 && self.stride == 1 && self.pad == 0 {
            self.dense.forward(x, ho * wo, y);
            return (ho, wo);
        }
        let (k, c) = (self.k, self.cin);
        let din = k * k * c;
        cols.clear();
        cols.resize(ho * wo * din, 0.0);
        for oy in 0..ho {
            for ox in 0..wo {
                let row = &mut cols[(oy * wo + ox) * din..][..din];
                for ky in 0..k {
                    let iy = (oy * self.stride + ky) as isize - self.pad as isize;
                    if iy < 0 || iy >= h as isize {
                        continue;
                    }
                    for kx in 0..k {
                        let ix = (ox * self.stride + kx) as isize - self.pad as isize;
                        if ix < 0 || ix >= w as isize {
                            continue;
                        }
                        let src = &x[(iy as usize * w + ix as usize) * c..][..c];
                        row[(ky * k + kx) * c..][..c].copy_from_slice(src);
                    }
                }
            }
        }
        self.dense.forward(cols, ho * wo, y);
        (ho, wo)
    }
}

/// torch's `MaxPool2d(kernel_size=3, stride=2, padding=1)` (ResNet's stem) on `h x w x c`;
/// padding never wins (it is `-inf`). Returns `(ho, wo)`.
pub fn max_pool_3x3_s2(
    x: &[f32],
    h: usize,
    w: usize,
    c: usize,
    y: &mut Vec<f32>,
) -> (usize, usize) {
    let (ho, wo) = ((h + 2 - 3) / 2 + 1, (w + 2 - 3) / 2 + 1);
    y.clear();
    y.resize(ho * wo * c, f32::NEG_INFINITY);
    for oy in 0..ho {
        for ox in 0..wo {
            let out = &mut y[(oy * wo + ox) * c..][..c];
            for ky in 0..3 {
                let iy = (oy * 2 + ky) as isize - 1;
                if iy < 0 || iy >= h as isize {
                    continue;
                }
                for kx in 0..3 {
                    let ix = (ox * 2 + kx) as isize - 1;
                    if ix < 0 || ix >= w as isize {
                        continue;
                    }
                    let src = &x[(iy as usize * w + ix as usize) * c..][..c];
                    for (o, &v) in out.iter_mut().zip(src) {
                        // torch propagates NaN; `max` would drop it.
                        if v > *o || v.is_nan() {
                            *o = v;
                        }
                    }
                }
            }
        }
    }
    (ho, wo)
}
