//! Rectified linear unit, in place: `y = max(x, 0)`; backward `dx = dy * [y > 0]`.

use crate::float::Float;

/// `x <- max(x, 0)`.
#[inline]
pub fn relu_forward<T: Float>(x: &mut [T]) {
    for v in x {
        *v = v.max(T::ZERO);
    }
}

/// `dy <- dy * [y > 0]`, given the forward output `y`.
#[inline]
pub fn relu_backward<T: Float>(y: &[T], dy: &mut [T]) {
    for (d, &v) in dy.iter_mut().zip(y) {
        if v <= T::ZERO {
            *d = T::ZERO;
        }
    }
}
