//! Chipmunk's `cpVect` arithmetic on `[f64; 2]`, in the same operation order as the C code (each
//! operation rounds as there, which keeps the solver bit-faithful).

#[inline]
pub(super) fn cross(a: [f64; 2], b: [f64; 2]) -> f64 {
    a[0] * b[1] - a[1] * b[0]
}
#[inline]
pub(super) fn dot(a: [f64; 2], b: [f64; 2]) -> f64 {
    a[0] * b[0] + a[1] * b[1]
}
#[inline]
pub(super) fn sub(a: [f64; 2], b: [f64; 2]) -> [f64; 2] {
    [a[0] - b[0], a[1] - b[1]]
}
#[inline]
pub(super) fn add(a: [f64; 2], b: [f64; 2]) -> [f64; 2] {
    [a[0] + b[0], a[1] + b[1]]
}
#[inline]
pub(super) fn scale(a: [f64; 2], s: f64) -> [f64; 2] {
    [a[0] * s, a[1] * s]
}
#[inline]
pub(super) fn perp(a: [f64; 2]) -> [f64; 2] {
    [-a[1], a[0]]
}
/// Chipmunk's `cpfmax` / `cpfmin` (plain comparisons, as in C).
#[inline]
pub(super) fn fmax(a: f64, b: f64) -> f64 {
    if a > b { a } else { b }
}
#[inline]
pub(super) fn fmin(a: f64, b: f64) -> f64 {
    if a < b { a } else { b }
}
