//! A fully connected product whose every output row is computed the same way whatever the row count.
//!
//! `y[r, j] = fma(x[r, din-1], W[din-1, j], ... fma(x[r, 0], W[0, j], b[j]))`: one fused multiply-add
//! chain per output, bias first, `k` ascending. A batched rollout stacks many observation windows into
//! one product; because the chain of a row never depends on which or how many other rows are in the
//! product (nor on the SIMD width: a lane FMA is rounded exactly like `f32::mul_add`), a window's
//! result is bit-identical at batch 1 and at batch 64. General `gemm`s (faer included) pick blockings
//! and kernels by shape, so their per-row rounding may change with the row count.
//!
//! The kernel is register-blocked for speed: [`ROWS`] rows x 2 SIMD vectors of columns accumulate in
//! registers while the `W` panel of those columns (`din x 16` floats with AVX2) stays in L1 (one or
//! two rows: 4 vectors, for more independent FMA chains). Runtime
//! SIMD dispatch is [`pulp`]'s (AVX-512, else AVX2 + FMA, else scalar; [`crate::simd`] can pin a level).

use pulp::{Simd, WithSimd};

/// Rows accumulated together (x 2 vectors: 12 of the 16 AVX2 registers hold accumulators; x 4 with
/// AVX-512's 32).
pub const ROWS: usize = 6;

/// `y[rows x dout] = x[rows x din] W[din x dout] + b` (row-major; `b` optional), with the fixed
/// per-output FMA order of the module docs.
#[track_caller]
pub fn linear_rows(
    x: &[f32],
    w: &[f32],
    b: Option<&[f32]>,
    y: &mut [f32],
    rows: usize,
    din: usize,
    dout: usize,
) {
    assert_eq!(x.len(), rows * din, "linear_rows: x is not {rows}x{din}");
    assert_eq!(w.len(), din * dout, "linear_rows: w is not {din}x{dout}");
    assert_eq!(y.len(), rows * dout, "linear_rows: y is not {rows}x{dout}");
    if let Some(b) = b {
        assert_eq!(b.len(), dout, "linear_rows: bias is not {dout}");
    }
    if rows == 0 || dout == 0 {
        return;
    }
    crate::simd::arch().dispatch(Op {
        x,
        x_stride: din,
        w,
        init: Init::Bias(b),
        y,
        rows,
        din,
        dout,
    });
}

/// Continues each output's chain over `din` more inputs: `y[r, j] = fma(x[r, din-1], W[din-1, j],
/// ... fma(x[r, 0], W[0, j], y[r, j]))`, reading row `r`'s inputs at `x[r * x_stride ..][..din]`.
///
/// A product split into blocks of inputs, each continuing from the last (the first starting from
/// the bias), gives the bits of one [`linear_rows`] call: an `f32` stored between blocks is the
/// chain's value exactly. Blocking the inputs keeps a slice of `W` in L1 while every row block
/// reads it, which matters when `W` streams from memory.
#[track_caller]
pub fn linear_rows_continue(
    x: &[f32],
    x_stride: usize,
    w: &[f32],
    y: &mut [f32],
    rows: usize,
    din: usize,
    dout: usize,
) {
    assert!(
        x_stride >= din,
        "linear_rows_continue: stride {x_stride} < {din}"
    );
    if rows > 0 {
        assert!(
            x.len() >= (rows - 1) * x_stride + din,
            "linear_rows_continue: x holds fewer than {rows} rows of stride {x_stride}"
        );
    }
    assert_eq!(
        w.len(),
        din * dout,
        "linear_rows_continue: w is not {din}x{dout}"
    );
    assert_eq!(
        y.len(),
        rows * dout,
        "linear_rows_continue: y is not {rows}x{dout}"
    );
    if rows == 0 || dout == 0 {
        return;
    }
    crate::simd::arch().dispatch(Op {
        x,
        x_stride,
        w,
        init: Init::Output,
        y,
        rows,
        din,
        dout,
    });
}

/// The scalar definition the kernel must match bit for bit (tests and documentation).
pub fn linear_rows_reference(
    x: &[f32],
    w: &[f32],
    b: Option<&[f32]>,
    y: &mut [f32],
    rows: usize,
    din: usize,
    dout: usize,
) {
    for r in 0..rows {
        for j in 0..dout {
            let mut acc = b.map_or(0.0, |b| b[j]);
            for k in 0..din {
                acc = x[r * din + k].mul_add(w[k * dout + j], acc);
            }
            y[r * dout + j] = acc;
        }
    }
}

/// Where each chain starts.
#[derive(Clone, Copy)]
enum Init<'a> {
    /// At the bias (zero without one).
    Bias(Option<&'a [f32]>),
    /// At the value already in `y`.
    Output,
}

struct Op<'a> {
    x: &'a [f32],
    x_stride: usize,
    w: &'a [f32],
    init: Init<'a>,
    y: &'a mut [f32],
    rows: usize,
    din: usize,
    dout: usize,
}

impl WithSimd for Op<'_> {
    type Output = ();

    #[inline(always)]
    fn with_simd<S: Simd>(self, simd: S) {
        let Op {
            x,
            x_stride,
            w,
            init,
            y,
            rows,
            din,
            dout,
        } = self;
        let lanes = S::F32_LANES;
        // Plain loops (no closures): everything must inline into this SIMD-enabled function. Rows go
        // in blocks of up to ROWS; one or two rows take 4-vector panels (more independent FMA chains),
        // then 2-vector panels, then single (partial) vectors. The panel width never changes an
        // output's FMA chain, only how many are computed together.
        let mut r0 = 0;
        while r0 < rows {
            let n = ROWS.min(rows - r0);
            let (x, y) = (&x[r0 * x_stride..], &mut y[r0 * dout..]);
            let mut j = 0;
            if n <= 2 {
                while j + 4 * lanes <= dout {
                    match n {
                        2 => panel_block::<S, 2, 4>(simd, x, x_stride, w, init, y, din, dout, j),
                        _ => panel_block::<S, 1, 4>(simd, x, x_stride, w, init, y, din, dout, j),
                    }
                    j += 4 * lanes;
                }
            }
            if n > 2 && S::REGISTER_COUNT >= 32 {
                // AVX-512 has 32 registers: 6 x 4 accumulators.
                while j + 4 * lanes <= dout {
                    match n {
                        6 => panel_block::<S, 6, 4>(simd, x, x_stride, w, init, y, din, dout, j),
                        5 => panel_block::<S, 5, 4>(simd, x, x_stride, w, init, y, din, dout, j),
                        4 => panel_block::<S, 4, 4>(simd, x, x_stride, w, init, y, din, dout, j),
                        _ => panel_block::<S, 3, 4>(simd, x, x_stride, w, init, y, din, dout, j),
                    }
                    j += 4 * lanes;
                }
            }
            while j + 2 * lanes <= dout {
                match n {
                    6 => panel_block::<S, 6, 2>(simd, x, x_stride, w, init, y, din, dout, j),
                    5 => panel_block::<S, 5, 2>(simd, x, x_stride, w, init, y, din, dout, j),
                    4 => panel_block::<S, 4, 2>(simd, x, x_stride, w, init, y, din, dout, j),
                    3 => panel_block::<S, 3, 2>(simd, x, x_stride, w, init, y, din, dout, j),
                    2 => panel_block::<S, 2, 2>(simd, x, x_stride, w, init, y, din, dout, j),
                    _ => panel_block::<S, 1, 2>(simd, x, x_stride, w, init, y, din, dout, j),
                }
                j += 2 * lanes;
            }
            while j < dout {
                let width = lanes.min(dout - j);
                match n {
                    6 => tail_block::<S, 6>(simd, x, x_stride, w, init, y, din, dout, j, width),
                    5 => tail_block::<S, 5>(simd, x, x_stride, w, init, y, din, dout, j, width),
                    4 => tail_block::<S, 4>(simd, x, x_stride, w, init, y, din, dout, j, width),
                    3 => tail_block::<S, 3>(simd, x, x_stride, w, init, y, din, dout, j, width),
                    2 => tail_block::<S, 2>(simd, x, x_stride, w, init, y, din, dout, j, width),
                    _ => tail_block::<S, 1>(simd, x, x_stride, w, init, y, din, dout, j, width),
                }
                j += width;
            }
            r0 += n;
        }
    }
}

/// `R` rows x `V` full vectors of columns starting at `j`.
#[inline(always)]
fn panel_block<S: Simd, const R: usize, const V: usize>(
    simd: S,
    x: &[f32],
    xs: usize,
    w: &[f32],
    init: Init<'_>,
    y: &mut [f32],
    din: usize,
    dout: usize,
    j: usize,
) {
    let lanes = S::F32_LANES;
    let mut acc = match init {
        // From the bias (or zero), the same for every row.
        Init::Bias(b) => {
            let mut start = [simd.splat_f32s(0.0); V];
            if let Some(b) = b {
                let (v, _) = S::as_simd_f32s(&b[j..j + V * lanes]);
                start.copy_from_slice(&v[..V]);
            }
            [start; R]
        }
        // From what `y` holds.
        Init::Output => {
            let mut acc = [[simd.splat_f32s(0.0); V]; R];
            for (r, a) in acc.iter_mut().enumerate() {
                let (v, _) = S::as_simd_f32s(&y[r * dout + j..r * dout + j + V * lanes]);
                a.copy_from_slice(&v[..V]);
            }
            acc
        }
    };
    // One slice of exactly `din` inputs per row: the compiler then drops the bounds checks of
    // `xr[r][k]` (on a single slice with a stride it kept six per step, each with a stack load).
    let xr: [&[f32]; R] = core::array::from_fn(|r| &x[r * xs..r * xs + din]);
    for k in 0..din {
        let (wv, _) = S::as_simd_f32s(&w[k * dout + j..k * dout + j + V * lanes]);
        let wv: &[S::f32s] = &wv[..V];
        for r in 0..R {
            let xv = simd.splat_f32s(xr[r][k]);
            for v in 0..V {
                acc[r][v] = simd.mul_add_f32s(xv, wv[v], acc[r][v]);
            }
        }
    }
    for (r, a) in acc.iter().enumerate() {
        let (yv, _) = S::as_mut_simd_f32s(&mut y[r * dout + j..r * dout + j + V * lanes]);
        yv[..V].copy_from_slice(a);
    }
}

/// `R` rows x one vector of `width <= lanes` columns starting at `j`.
#[inline(always)]
fn tail_block<S: Simd, const R: usize>(
    simd: S,
    x: &[f32],
    xs: usize,
    w: &[f32],
    init: Init<'_>,
    y: &mut [f32],
    din: usize,
    dout: usize,
    j: usize,
    width: usize,
) {
    let mut acc = [simd.splat_f32s(0.0); R];
    for (r, a) in acc.iter_mut().enumerate() {
        *a = match init {
            Init::Bias(Some(b)) => simd.partial_load_f32s(&b[j..j + width]),
            Init::Bias(None) => simd.splat_f32s(0.0),
            Init::Output => simd.partial_load_f32s(&y[r * dout + j..r * dout + j + width]),
        };
    }
    let xr: [&[f32]; R] = core::array::from_fn(|r| &x[r * xs..r * xs + din]);
    for k in 0..din {
        let wv = simd.partial_load_f32s(&w[k * dout + j..k * dout + j + width]);
        for r in 0..R {
            let xv = simd.splat_f32s(xr[r][k]);
            acc[r] = simd.mul_add_f32s(xv, wv, acc[r]);
        }
    }
    for (r, a) in acc.iter().enumerate() {
        simd.partial_store_f32s(&mut y[r * dout + j..r * dout + j + width], *a);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn data(n: usize, seed: usize) -> Vec<f32> {
        (0..n)
            .map(|i| (((i * 7919 + seed * 104_729) % 2003) as f32 / 1001.0 - 1.0) * 1.7)
            .collect()
    }

    #[test]
    fn matches_the_scalar_fma_chain_bit_for_bit_for_every_shape() {
        // Widths around the panel (16 with AVX2) and tail sizes; row counts around the block of 6.
        for &(din, dout) in &[
            (20, 128),
            (128, 384),
            (7, 33),
            (16, 5),
            (3, 120),
            (130, 320),
        ] {
            for rows in [1, 2, 5, 6, 7, 13, 25] {
                let x = data(rows * din, 1);
                let w = data(din * dout, 2);
                let b = data(dout, 3);
                for bias in [Some(&b[..]), None] {
                    let mut got = vec![f32::NAN; rows * dout];
                    let mut want = vec![0.0; rows * dout];
                    linear_rows(&x, &w, bias, &mut got, rows, din, dout);
                    linear_rows_reference(&x, &w, bias, &mut want, rows, din, dout);
                    let same = got
                        .iter()
                        .zip(&want)
                        .all(|(a, b)| a.to_bits() == b.to_bits());
                    assert!(same, "din {din} dout {dout} rows {rows}");
                }
            }
        }
    }

    #[test]
    fn continuing_over_blocks_of_inputs_gives_the_bits_of_one_call() {
        // Input blocks of several sizes (a tail included), rows read at a stride wider than a block.
        for &(rows, din, dout) in &[(15, 512, 48), (7, 37, 33), (1, 130, 16), (25, 64, 5)] {
            let x = data(rows * din, 9);
            let w = data(din * dout, 10);
            let b = data(dout, 11);
            let mut want = vec![0.0; rows * dout];
            linear_rows_reference(&x, &w, Some(&b), &mut want, rows, din, dout);
            for block in [1, 5, 64, din] {
                let mut got: Vec<f32> = (0..rows).flat_map(|_| b.iter().copied()).collect();
                let mut k0 = 0;
                while k0 < din {
                    let n = block.min(din - k0);
                    linear_rows_continue(
                        &x[k0..],
                        din,
                        &w[k0 * dout..(k0 + n) * dout],
                        &mut got,
                        rows,
                        n,
                        dout,
                    );
                    k0 += n;
                }
                let same = got
                    .iter()
                    .zip(&want)
                    .all(|(a, b)| a.to_bits() == b.to_bits());
                assert!(same, "rows {rows} din {din} dout {dout} block {block}");
            }
        }
    }

    #[test]
    fn a_row_does_not_depend_on_the_other_rows() {
        let (din, dout) = (128, 512);
        let w = data(din * dout, 4);
        let b = data(dout, 5);
        let x = data(64 * din, 6);
        let mut all = vec![0.0; 64 * dout];
        linear_rows(&x, &w, Some(&b), &mut all, 64, din, dout);
        for r in [0, 5, 6, 37, 63] {
            let mut one = vec![0.0; dout];
            linear_rows(
                &x[r * din..(r + 1) * din],
                &w,
                Some(&b),
                &mut one,
                1,
                din,
                dout,
            );
            assert_eq!(one, all[r * dout..(r + 1) * dout], "row {r}");
        }
    }

    #[test]
    fn agrees_with_faer_to_rounding() {
        let (rows, din, dout) = (9, 64, 48);
        let (x, w) = (data(rows * din, 7), data(din * dout, 8));
        let mut got = vec![0.0; rows * dout];
        let mut want = vec![0.0; rows * dout];
        linear_rows(&x, &w, None, &mut got, rows, din, dout);
        crate::tensor::matmul(
            &mut want,
            &x,
            &w,
            rows,
            din,
            dout,
            crate::tensor::Accum::Replace,
        );
        for (a, b) in got.iter().zip(&want) {
            assert!((a - b).abs() <= 1e-4 * b.abs().max(1.0), "{a} vs {b}");
        }
    }
}
