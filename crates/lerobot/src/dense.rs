//! Fully connected products on [`vqbet::rowkernel::linear_rows`], split across threads without
//! changing a bit.
//!
//! `linear_rows` computes every output as one fused multiply-add chain (bias first, inputs in
//! ascending order) whatever the row count and SIMD level. Splitting a product into blocks of rows
//! and panels of output columns therefore changes which thread computes an output, never how: the
//! result is bit-identical for any thread count. The weights are stored as column panels
//! (`din x width`, row-major) as wide as the kernel's register block ([`panel_width`]: 16 columns
//! with AVX2, 64 with AVX-512), so the kernel reads each panel front to back; and a product runs in
//! blocks of [`KC`] inputs, each continuing the chains of the last
//! ([`vqbet::rowkernel::linear_rows_continue`], the same bits), so the slice of a panel that every
//! row block reads stays in L1. At one decision most weights are read once, from memory: reading
//! them in order, once, is most of the speed.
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
use vqbet::rowkernel::linear_rows_continue;
use vqbet::simd::Level;

/// Rows per parallel task when a product has many rows (convolutions of the early layers).
const ROW_BLOCK: usize = 48;
/// Inputs per block of a product: `KC x 16` floats of a panel (8 KB with AVX2) stay in L1.
pub const KC: usize = 128;

/// Output columns per weight panel at the SIMD level in use: the kernel's widest register block
/// (2 vectors of 8 with AVX2, 4 of 16 with AVX-512). Only speed depends on it, never a bit.
pub fn panel_width() -> usize {
    match vqbet::simd::current() {
        Level::X86V4 => 64,
        Level::X86V3 | Level::Scalar => 16,
    }
}

/// A fully connected layer `y = x W + b` with `W` as column panels.
#[derive(Clone, Debug)]
pub struct Dense {
    /// Input width.
    pub din: usize,
    /// Output width.
    pub dout: usize,
    /// Columns per panel (the last may be narrower).
    panel: usize,
    /// Panel `p`: columns `p * panel ..`, `din x width` row-major.
    panels: Vec<Vec<f32>>,
    /// Bias of each panel.
    biases: Option<Vec<Vec<f32>>>,
}

impl Dense {
    /// From a `[din x dout]` row-major matrix (inputs along rows) and an optional bias.
    pub fn from_rows(w: &[f32], b: Option<&[f32]>, din: usize, dout: usize) -> Dense {
        assert_eq!(w.len(), din * dout, "Dense: weight is not {din}x{dout}");
        let panel = panel_width();
        let mut panels = Vec::new();
        let mut biases = Vec::new();
        let mut c0 = 0;
        while c0 < dout {
            let width = panel.min(dout - c0);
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
            panel,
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
        let din = self.din;
        let run = |&(r, p): &(usize, usize)| {
            let r0 = r * ROW_BLOCK;
            let n = ROW_BLOCK.min(rows - r0);
            let panel = &self.panels[p];
            let width = panel.len() / din;
            // Every chain starts at its bias (or zero), then continues block by block.
            let mut out = match &self.biases {
                Some(b) => b[p].repeat(n),
                None => vec![0.0; n * width],
            };
            let mut k0 = 0;
            while k0 < din {
                let kl = KC.min(din - k0);
                linear_rows_continue(
                    &x[r0 * din + k0..],
                    din,
                    &panel[k0 * width..(k0 + kl) * width],
                    &mut out,
                    n,
                    kl,
                    width,
                );
                k0 += kl;
            }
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
            let c0 = p * self.panel;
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
        // Inputs within one block and across several (a tail block included), with and without bias.
        for (rows, din, dout) in [(101, 37, 150), (15, 2 * KC + 44, 40), (1, KC, 7)] {
            let x: Vec<f32> = (0..rows * din)
                .map(|i| ((i * 7919) % 113) as f32 / 57.0 - 1.0)
                .collect();
            let w: Vec<f32> = (0..din * dout)
                .map(|i| ((i * 104729) % 97) as f32 / 49.0 - 1.0)
                .collect();
            let b: Vec<f32> = (0..dout).map(|i| i as f32 / 10.0).collect();
            for bias in [Some(&b[..]), None] {
                let mut want = vec![0.0; rows * dout];
                linear_rows_reference(&x, &w, bias, &mut want, rows, din, dout);
                let d = Dense::from_rows(&w, bias, din, dout);
                let mut y = vec![f32::NAN; rows * dout];
                d.forward(&x, rows, &mut y);
                assert_eq!(
                    y.iter().map(|v| v.to_bits()).collect::<Vec<_>>(),
                    want.iter().map(|v| v.to_bits()).collect::<Vec<_>>(),
                    "{rows} x {din} x {dout}, bias {}",
                    bias.is_some()
                );
            }
        }
    }
}
