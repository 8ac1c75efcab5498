//! Fully connected products on [`vqbet::rowkernel::linear_rows`], split across threads without
//! changing a bit.
//!
//! `linear_rows` computes every output as one fused multiply-add chain (bias first, inputs in
//! ascending order) whatever the row count and SIMD level. Splitting a product into blocks of rows
//! and panels of output columns therefore changes which thread computes an output, never how: the
//! result is bit-identical for any thread count. The weights are stored as column panels of
//! [`PANEL`] columns (`din x width`, row-major), the layout the kernel reads.
//!
//! ```
//! use lerobot_vqbet::dense::Dense;
//! // torch's Linear(3, 2): weight [out x in] = [[1, 0, 0], [0, 1, 1]], bias [0.5, -1].
//! let d = Dense::from_torch(&[1.0, 0.0, 0.0, 0.0, 1.0, 1.0], Some(&[0.5, -1.0]), 3, 2);
//! let mut y = vec![0.0; 2];
//! d.forward(&[2.0, 3.0, 4.0], 1, &mut y);
//! assert_eq!(y, vec![2.5, 6.0]);
//! ```

use rayon::prelude::*;
use vqbet::rowkernel::linear_rows;

/// Output columns per weight panel (a multiple of every SIMD width).
pub const PANEL: usize = 64;
/// Rows per parallel task when a product has many rows (convolutions of the early layers).
const ROW_BLOCK: usize = 48;

/// A fully connected layer `y = x W + b` with `W` as column panels.
#[derive(Clone, Debug)]
pub struct Dense {
    /// Input width.
    pub din: usize,
    /// Output width.
    pub dout: usize,
    /// Panel `p`: columns `p * PANEL ..`, `din x width` row-major.
    panels: Vec<Vec<f32>>,
    /// Bias of each panel.
    biases: Option<Vec<Vec<f32>>>,
}

impl Dense {
    /// From a `[din x dout]` row-major matrix (inputs along rows) and an optional bias.
    pub fn from_rows(w: &[f32], b: Option<&[f32]>, din: usize, dout: usize) -> Dense {
        assert_eq!(w.len(), din * dout, "Dense: weight is not {din}x{dout}");
        let mut panels = Vec::new();
        let mut biases = Vec::new();
        let mut c0 = 0;
        while c0 < dout {
            let width = PANEL.min(dout - c0);
            let mut p = Vec::with_capacity(din * width);
            for k in 0..din {
                p.extend_from_slice(&w[k * dout + c0..k * dout + c0 + width]);
            }
            panels.push(p);
            if let Some(b) = b {
                biases.push(b[c0..c0 + width].to_vec());
            }
            c0 += width;
        }
        Dense {
            din,
            dout,
            panels,
            biases: b.map(|_| biases),
        }
    }

    /// From torch's `Linear` layout: weight `[dout x din]` row-major.
    pub fn from_torch(w: &[f32], b: Option<&[f32]>, din: usize, dout: usize) -> Dense {
        assert_eq!(w.len(), din * dout, "Dense: weight is not {dout}x{din}");
        let mut t = vec![0.0; din * dout];
        for o in 0..dout {
            for k in 0..din {
                t[k * dout + o] = w[o * din + k];
            }
        }
        Dense::from_rows(&t, b, din, dout)
    }

    /// `y[rows x dout] = x[rows x din] W + b`.
    pub fn forward(&self, x: &[f32], rows: usize, y: &mut [f32]) {
        assert_eq!(
            x.len(),
            rows * self.din,
            "Dense: x is not {rows}x{}",
            self.din
        );
        assert_eq!(
            y.len(),
            rows * self.dout,
            "Dense: y is not {rows}x{}",
            self.dout
        );
        let blocks = rows.div_ceil(ROW_BLOCK).max(1);
        let tasks: Vec<(usize, usize)> = (0..blocks)
            .flat_map(|r| (0..self.panels.len()).map(move |p| (r, p)))
            .collect();
        let run = |&(r, p): &(usize, usize)| {
            let r0 = r * ROW_BLOCK;
            let n = ROW_BLOCK.min(rows - r0);
            let width = self.panels[p].len() / self.din;
            let mut out = vec![0.0; n * width];
            let b = self.biases.as_ref().map(|b| b[p].as_slice());
            linear_rows(
                &x[r0 * self.din..(r0 + n) * self.din],
                &self.panels[p],
                b,
                &mut out,
                n,
                self.din,
                width,
            );
            out
        };
        // One task runs here; several go to rayon (results do not depend on who computes them).
        let outs: Vec<Vec<f32>> = if tasks.len() == 1 {
            tasks.iter().map(run).collect()
        } else {
            tasks.par_iter().map(run).collect()
        };
        for (&(r, p), out) in tasks.iter().zip(&outs) {
            let r0 = r * ROW_BLOCK;
            let width = self.panels[p].len() / self.din;
            let c0 = p * PANEL;
            for (i, row) in out.chunks_exact(width).enumerate() {
                y[(r0 + i) * self.dout + c0..(r0 + i) * self.dout + c0 + width]
                    .copy_from_slice(row);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use vqbet::rowkernel::linear_rows_reference;

    #[test]
    fn panels_and_row_blocks_give_the_kernels_bits() {
        let (rows, din, dout) = (101, 37, 150);
        let x: Vec<f32> = (0..rows * din)
            .map(|i| ((i * 7919) % 113) as f32 / 57.0 - 1.0)
            .collect();
        let w: Vec<f32> = (0..din * dout)
            .map(|i| ((i * 104729) % 97) as f32 / 49.0 - 1.0)
            .collect();
        let b: Vec<f32> = (0..dout).map(|i| i as f32 / 10.0).collect();
        let mut want = vec![0.0; rows * dout];
        linear_rows_reference(&x, &w, Some(&b), &mut want, rows, din, dout);
        let d = Dense::from_rows(&w, Some(&b), din, dout);
        let mut y = vec![0.0; rows * dout];
        d.forward(&x, rows, &mut y);
        assert_eq!(
            y.iter().map(|v| v.to_bits()).collect::<Vec<_>>(),
            want.iter().map(|v| v.to_bits()).collect::<Vec<_>>()
        );
    }
}
