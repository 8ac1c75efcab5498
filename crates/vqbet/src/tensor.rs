//! Row-major matrix products on flat slices, through faer with `Par::Seq`.
//!
//! Activations are stored row-major `[rows x features]` in plain `Vec`s and handed to faer as views
//! (rust-stack.md §2a: row-major views are 1.5-10x faster than column-major `Mat` for the few-row
//! products of batch-1 inference). Parallelism lives one level up (one batch shard per thread), so every
//! product here is sequential: the same shapes always take the same code path, which keeps training
//! bit-identical for any thread count.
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
