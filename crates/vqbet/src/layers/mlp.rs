//! ReLU multi-layer perceptron `Linear (ReLU Linear)*`, used for the VQ-VAE encoder/decoder and the
//! code/offset heads (torchvision-style `MLP` of the reference, dropout 0).
//!
//! Forward keeps every hidden activation (post-ReLU) in an [`MlpCache`] for backward.

use super::Linear;
use super::relu::{relu_backward, relu_forward};
use crate::float::Float;
use crate::params::ParamLayout;
use crate::tensor::{Accum, ensure_len};

/// A stack of linear layers with ReLU between them (none after the last).
#[derive(Clone, Debug, PartialEq)]
pub struct Mlp {
    /// The layers, input to output.
    pub layers: Vec<Linear>,
}

/// Saved activations of one [`Mlp`] forward (sized for up to `rows` rows).
#[derive(Clone, Debug, Default)]
pub struct MlpCache<T> {
    /// Post-ReLU output of each hidden layer.
    pub hidden: Vec<Vec<T>>,
    /// Final output.
    pub out: Vec<T>,
    /// Backward scratch: gradient w.r.t. the current layer's output and input.
    d_a: Vec<T>,
    d_b: Vec<T>,
    transposed: Vec<T>,
}

impl Mlp {
    /// Registers layers `{name}.{i}` with widths `din, hidden..., dout`.
    pub fn new(
        layout: &mut ParamLayout,
        name: &str,
        din: usize,
        hidden: &[usize],
        dout: usize,
    ) -> Mlp {
        let mut dims = vec![din];
        dims.extend_from_slice(hidden);
        dims.push(dout);
        let layers = dims
            .windows(2)
            .enumerate()
            .map(|(i, w)| Linear::new(layout, &format!("{name}.{i}"), w[0], w[1], true))
            .collect();
        Mlp { layers }
    }

    /// Input width.
    pub fn din(&self) -> usize {
        self.layers[0].din
    }

    /// Output width.
    pub fn dout(&self) -> usize {
        self.layers.last().expect("non-empty").dout
    }

    /// A cache for up to `rows` rows.
    pub fn cache<T: Float>(&self, rows: usize) -> MlpCache<T> {
        let mut c = MlpCache {
            hidden: Vec::new(),
            out: Vec::new(),
            d_a: Vec::new(),
            transposed: Vec::new(),
            d_b: Vec::new(),
        };
        self.resize_cache(&mut c, rows);
        c
    }

    /// Resizes a cache for exactly `rows` rows (allocation only when it grows).
    pub fn resize_cache<T: Float>(&self, c: &mut MlpCache<T>, rows: usize) {
        let n = self.layers.len();
        c.hidden.resize_with(n - 1, Vec::new);
        for (h, l) in c.hidden.iter_mut().zip(&self.layers) {
            ensure_len(h, rows * l.dout);
        }
        ensure_len(&mut c.out, rows * self.dout());
        let widest = self
            .layers
            .iter()
            .map(|l| l.dout.max(l.din))
            .max()
            .unwrap_or(0);
        ensure_len(&mut c.d_a, rows * widest);
        ensure_len(&mut c.d_b, rows * widest);
    }

    /// Forward on `rows` rows of `x`; the result is `cache.out[..rows * dout]`.
    pub fn forward<T: Float>(&self, p: &[T], x: &[T], c: &mut MlpCache<T>, rows: usize) {
        let n = self.layers.len();
        for (i, l) in self.layers.iter().enumerate() {
            let (done, rest) = c.hidden.split_at_mut(i);
            let input: &[T] = if i == 0 {
                &x[..rows * l.din]
            } else {
                &done[i - 1][..rows * l.din]
            };
            if i + 1 == n {
                l.forward(p, input, &mut c.out[..rows * l.dout], rows);
            } else {
                let y = &mut rest[0][..rows * l.dout];
                l.forward(p, input, y, rows);
                relu_forward(y);
            }
        }
    }

    /// Backward from `dout` (gradient of the output); accumulates parameter gradients into `g` and,
    /// if `dx` is given, writes or adds the input gradient.
    pub fn backward<T: Float>(
        &self,
        p: &[T],
        g: &mut [T],
        x: &[T],
        dout: &[T],
        c: &mut MlpCache<T>,
        dx: Option<(&mut [T], Accum)>,
        rows: usize,
    ) {
        let n = self.layers.len();
        let MlpCache {
            hidden,
            d_a,
            d_b,
            transposed,
            ..
        } = c;
        let mut dx = dx;
        for i in (0..n).rev() {
            let l = &self.layers[i];
            let input: &[T] = if i == 0 {
                &x[..rows * l.din]
            } else {
                &hidden[i - 1][..rows * l.din]
            };
            let dy: &[T] = if i + 1 == n {
                &dout[..rows * l.dout]
            } else {
                &d_a[..rows * l.dout]
            };
            if i == 0 {
                l.backward(p, g, input, dy, dx.take(), rows, transposed);
            } else {
                let dxi = &mut d_b[..rows * l.din];
                l.backward(
                    p,
                    g,
                    input,
                    dy,
                    Some((dxi, Accum::Replace)),
                    rows,
                    transposed,
                );
                relu_backward(&hidden[i - 1][..rows * l.din], dxi);
                std::mem::swap(d_a, d_b);
            }
        }
    }
}
