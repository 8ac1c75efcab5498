//! Row-major matrix products on flat slices, through faer with `Par::Seq`.
//!
//! Activations are stored row-major `[rows x features]` in plain `Vec`s and handed to faer as views
//! (docs/reference/rust-notes.md §1: row-major views are 1.5-10x faster than column-major `Mat` for the
//! few-row products of batch-1 inference). Parallelism lives one level up (one batch shard per thread),
//! so every product here is sequential: the same shapes always take the same code path, which keeps
//! training bit-identical for any thread count.
//!
//! ```
//! use vqbet::tensor::{matmul, Accum};
//! let a = [1.0f32, 2.0, 3.0, 4.0]; // 2x2
//! let b = [1.0f32, 0.0, 0.0, 1.0];
//! let mut c = [0.0f32; 4];
//! matmul(&mut c, &a, &b, 2, 2, 2, Accum::Replace);
//! assert_eq!(c, a);
//! ```

use crate::float::Float;
use faer::{MatMut, MatRef, Par};

pub use faer::Accum;

/// `C[m x n] (+)= A[m x k] * B[k x n]`.
#[track_caller]
pub fn matmul<T: Float>(c: &mut [T], a: &[T], b: &[T], m: usize, k: usize, n: usize, acc: Accum) {
    assert_eq!(a.len(), m * k, "matmul: lhs is not {m}x{k}");
    assert_eq!(b.len(), k * n, "matmul: rhs is not {k}x{n}");
    assert_eq!(c.len(), m * n, "matmul: dst is not {m}x{n}");
    if m == 0 || n == 0 {
        return;
    }
    let a = MatRef::from_row_major_slice(a, m, k);
    let b = MatRef::from_row_major_slice(b, k, n);
    let c = MatMut::from_row_major_slice_mut(c, m, n);
    faer::linalg::matmul::matmul(c, acc, a, b, T::ONE, Par::Seq);
}

/// `C[m x n] (+)= A[m x k] * B[n x k]^T` (e.g. `dX = dY W^T`).
#[track_caller]
pub fn matmul_nt<T: Float>(
    c: &mut [T],
    a: &[T],
    b: &[T],
    m: usize,
    k: usize,
    n: usize,
    acc: Accum,
) {
    assert_eq!(a.len(), m * k, "matmul_nt: lhs is not {m}x{k}");
    assert_eq!(b.len(), n * k, "matmul_nt: rhs is not {n}x{k}");
    assert_eq!(c.len(), m * n, "matmul_nt: dst is not {m}x{n}");
    if m == 0 || n == 0 {
        return;
    }
    let a = MatRef::from_row_major_slice(a, m, k);
    let b = MatRef::from_row_major_slice(b, n, k).transpose();
    let c = MatMut::from_row_major_slice_mut(c, m, n);
    faer::linalg::matmul::matmul(c, acc, a, b, T::ONE, Par::Seq);
}

/// `C[m x n] (+)= A[k x m]^T * B[k x n]` (e.g. `dW += X^T dY`).
#[track_caller]
pub fn matmul_tn<T: Float>(
    c: &mut [T],
    a: &[T],
    b: &[T],
    m: usize,
    k: usize,
    n: usize,
    acc: Accum,
) {
    assert_eq!(a.len(), k * m, "matmul_tn: lhs is not {k}x{m}");
    assert_eq!(b.len(), k * n, "matmul_tn: rhs is not {k}x{n}");
    assert_eq!(c.len(), m * n, "matmul_tn: dst is not {m}x{n}");
    if m == 0 || n == 0 {
        return;
    }
    let a = MatRef::from_row_major_slice(a, k, m).transpose();
    let b = MatRef::from_row_major_slice(b, k, n);
    if k == 0 {
        if acc == Accum::Replace {
            c.fill(T::ZERO);
        }
        return;
    }
    let c = MatMut::from_row_major_slice_mut(c, m, n);
    faer::linalg::matmul::matmul(c, acc, a, b, T::ONE, Par::Seq);
}

/// `dst[cols x rows] = src[rows x cols]^T` (row-major), in cache-friendly tiles.
pub fn transpose<T: Float>(src: &[T], rows: usize, cols: usize, dst: &mut [T]) {
    assert_eq!(src.len(), rows * cols);
    assert_eq!(dst.len(), rows * cols);
    const B: usize = 32;
    for i0 in (0..rows).step_by(B) {
        for j0 in (0..cols).step_by(B) {
            for i in i0..(i0 + B).min(rows) {
                let row = &src[i * cols..(i + 1) * cols];
                for j in j0..(j0 + B).min(cols) {
                    dst[j * rows + i] = row[j];
                }
            }
        }
    }
}

/// `C[m x n] (+)= A[k x m]^T * B[k x n]` like [`matmul_tn`], but for wide `m` first transposes `A`
/// into `scratch`: faer multiplies two row-major operands 1.5-2.5x faster than a transposed view
/// when `m` is large (measured on the `[1024 x 640]^T [640 x 1024]` weight gradients of the heads).
/// The choice depends only on the shape, so results stay deterministic.
pub fn matmul_tn_scratch<T: Float>(
    c: &mut [T],
    a: &[T],
    b: &[T],
    m: usize,
    k: usize,
    n: usize,
    acc: Accum,
    scratch: &mut Vec<T>,
) {
    if m < TN_TRANSPOSE_MIN_M || k < 64 {
        return matmul_tn(c, a, b, m, k, n, acc);
    }
    ensure_len(scratch, k * m);
    transpose(a, k, m, scratch);
    matmul(c, scratch, b, m, k, n, acc);
}

/// Width from which [`matmul_tn_scratch`] transposes explicitly.
pub const TN_TRANSPOSE_MIN_M: usize = 768;

/// `sum_i a_i b_i` with 8 independent partial sums (a fixed order that the compiler can vectorise;
/// a single running sum would serialise on the addition latency).
#[inline]
pub fn dot<T: Float>(a: &[T], b: &[T]) -> T {
    let mut acc = [T::ZERO; 8];
    let (ca, cb) = (a.chunks_exact(8), b.chunks_exact(8));
    let (ra, rb) = (ca.remainder(), cb.remainder());
    for (x, y) in ca.zip(cb) {
        for l in 0..8 {
            acc[l] += x[l] * y[l];
        }
    }
    let mut s = ((acc[0] + acc[4]) + (acc[1] + acc[5])) + ((acc[2] + acc[6]) + (acc[3] + acc[7]));
    for (x, y) in ra.iter().zip(rb) {
        s += *x * *y;
    }
    s
}

/// `sum_i a_i` with 8 independent partial sums (see [`dot`]).
#[inline]
pub fn sum<T: Float>(a: &[T]) -> T {
    let mut acc = [T::ZERO; 8];
    let c = a.chunks_exact(8);
    let r = c.remainder();
    for x in c {
        for l in 0..8 {
            acc[l] += x[l];
        }
    }
    let mut s = ((acc[0] + acc[4]) + (acc[1] + acc[5])) + ((acc[2] + acc[6]) + (acc[3] + acc[7]));
    for x in r {
        s += *x;
    }
    s
}

/// Sum of squares in `f64`, in a fixed order.
pub fn sum_sq<T: Float>(x: &[T]) -> f64 {
    x.iter()
        .map(|v| {
            let v = v.to_f64();
            v * v
        })
        .sum()
}

/// Resizes `v` to `n` elements (zero-filled when it grows); no reallocation when capacity suffices.
pub fn ensure_len<T: Float>(v: &mut Vec<T>, n: usize) {
    if v.len() != n {
        v.resize(n, T::ZERO);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn naive(a: &[f64], b: &[f64], m: usize, k: usize, n: usize) -> Vec<f64> {
        let mut c = vec![0.0; m * n];
        for i in 0..m {
            for j in 0..n {
                for p in 0..k {
                    c[i * n + j] += a[i * k + p] * b[p * n + j];
                }
            }
        }
        c
    }

    fn transpose(a: &[f64], r: usize, c: usize) -> Vec<f64> {
        let mut t = vec![0.0; r * c];
        for i in 0..r {
            for j in 0..c {
                t[j * r + i] = a[i * c + j];
            }
        }
        t
    }

    #[test]
    fn three_product_forms_agree_with_naive_loops() {
        let (m, k, n) = (7, 5, 3);
        let a: Vec<f64> = (0..m * k).map(|i| (i as f64 * 0.37).sin()).collect();
        let b: Vec<f64> = (0..k * n).map(|i| (i as f64 * 0.91).cos()).collect();
        let want = naive(&a, &b, m, k, n);
        let mut c = vec![0.0; m * n];
        matmul(&mut c, &a, &b, m, k, n, Accum::Replace);
        for (x, y) in c.iter().zip(&want) {
            assert!((x - y).abs() < 1e-12);
        }
        let bt = transpose(&b, k, n);
        matmul_nt(&mut c, &a, &bt, m, k, n, Accum::Replace);
        for (x, y) in c.iter().zip(&want) {
            assert!((x - y).abs() < 1e-12);
        }
        let at = transpose(&a, m, k);
        matmul_tn(&mut c, &at, &b, m, k, n, Accum::Replace);
        for (x, y) in c.iter().zip(&want) {
            assert!((x - y).abs() < 1e-12);
        }
        // Accumulation adds on top.
        matmul(&mut c, &a, &b, m, k, n, Accum::Add);
        for (x, y) in c.iter().zip(&want) {
            assert!((x - 2.0 * y).abs() < 1e-12);
        }
    }
}

#[cfg(test)]
mod transpose_tests {
    use super::*;

    #[test]
    fn wide_tn_products_take_the_transposed_path_and_agree() {
        let (m, k, n) = (TN_TRANSPOSE_MIN_M + 3, 70, 5);
        let a: Vec<f64> = (0..k * m)
            .map(|i| ((i * 37) % 101) as f64 / 101.0 - 0.5)
            .collect();
        let b: Vec<f64> = (0..k * n)
            .map(|i| ((i * 53) % 97) as f64 / 97.0 - 0.5)
            .collect();
        let mut want = vec![0.0; m * n];
        matmul_tn(&mut want, &a, &b, m, k, n, Accum::Replace);
        let mut got = vec![1.0; m * n];
        let mut scratch = Vec::new();
        matmul_tn_scratch(&mut got, &a, &b, m, k, n, Accum::Add, &mut scratch);
        assert_eq!(scratch.len(), k * m, "the transposed path was not taken");
        for (g, w) in got.iter().zip(&want) {
            assert!((g - 1.0 - w).abs() < 1e-12);
        }
    }
}
