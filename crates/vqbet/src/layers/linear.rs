//! Fully connected layer `y = x W + b` on `[rows x in]` row-major activations.
//!
//! `W` is stored `[in, out]` (exported as PyTorch's `[out, in]` `weight`). Backward:
//! `dW += x^T dy`, `db += sum_rows dy`, `dx = dy W^T`.
//!
//! ```
//! use vqbet::{layers::Linear, params::ParamLayout};
//! let mut layout = ParamLayout::new();
//! let lin = Linear::new(&mut layout, "fc", 2, 3, true);
//! let mut p = vec![0.0f64; layout.len()];
//! p[lin.w..lin.w + 6].copy_from_slice(&[1.0, 0.0, 0.0, 0.0, 1.0, 0.0]); // [in=2, out=3]
//! p[lin.b.unwrap() + 2] = 5.0;
//! let mut y = [0.0; 3];
//! lin.forward(&p, &[2.0, 3.0], &mut y, 1);
//! assert_eq!(y, [2.0, 3.0, 5.0]);
//! ```

use crate::float::Float;
use crate::params::ParamLayout;
use crate::tensor::{Accum, matmul, matmul_nt, matmul_tn_scratch};

/// A linear layer: offsets of its weight and optional bias.
#[derive(Clone, Debug, PartialEq)]
pub struct Linear {
    /// Offset of `W` (`din * dout` scalars, `[in, out]` row-major).
    pub w: usize,
    /// Offset of `b` (`dout` scalars), if the layer has a bias.
    pub b: Option<usize>,
    /// Input features.
    pub din: usize,
    /// Output features.
    pub dout: usize,
}

impl Linear {
    /// Registers `{name}.weight` (`[dout, din]`, weight decay) and `{name}.bias` (`[dout]`, no decay).
    pub fn new(
        layout: &mut ParamLayout,
        name: &str,
        din: usize,
        dout: usize,
        bias: bool,
    ) -> Linear {
        let w = layout.push(format!("{name}.weight"), &[dout, din], true, true);
        let b = bias.then(|| layout.push(format!("{name}.bias"), &[dout], false, false));
        Linear { w, b, din, dout }
    }

    /// The weight `[in, out]`.
    pub fn weight<'a, T>(&self, p: &'a [T]) -> &'a [T] {
        &p[self.w..self.w + self.din * self.dout]
    }

    /// `y[rows x out] = x[rows x in] W + b`.
    pub fn forward<T: Float>(&self, p: &[T], x: &[T], y: &mut [T], rows: usize) {
        matmul(
            y,
            x,
            self.weight(p),
            rows,
            self.din,
            self.dout,
            Accum::Replace,
        );
        if let Some(b) = self.b {
            let b = &p[b..b + self.dout];
            for row in y.chunks_exact_mut(self.dout) {
                for (v, &bb) in row.iter_mut().zip(b) {
                    *v += bb;
                }
            }
        }
    }

    /// Accumulates `dW`, `db` into `g` and, if asked, writes (or adds, per `dx_acc`) `dx = dy W^T`.
    /// `scratch` may receive a transposed copy of `x` ([`matmul_tn_scratch`]).
    pub fn backward<T: Float>(
        &self,
        p: &[T],
        g: &mut [T],
        x: &[T],
        dy: &[T],
        dx: Option<(&mut [T], Accum)>,
        rows: usize,
        scratch: &mut Vec<T>,
    ) {
        let (din, dout) = (self.din, self.dout);
        matmul_tn_scratch(
            &mut g[self.w..self.w + din * dout],
            x,
            dy,
            din,
            rows,
            dout,
            Accum::Add,
            scratch,
        );
        if let Some(b) = self.b {
            let db = &mut g[b..b + dout];
            for row in dy.chunks_exact(dout) {
                for (d, &v) in db.iter_mut().zip(row) {
                    *d += v;
                }
            }
        }
        if let Some((dx, acc)) = dx {
            matmul_nt(dx, dy, self.weight(p), rows, dout, din, acc);
        }
    }
}
