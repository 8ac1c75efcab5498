//! Small 2-d vector helpers on `[f64; 2]` used by the planner's geometry.

/// `a + b`.
#[inline]
pub(crate) fn add(a: [f64; 2], b: [f64; 2]) -> [f64; 2] {
    [a[0] + b[0], a[1] + b[1]]
}

/// `a − b`.
#[inline]
pub(crate) fn sub(a: [f64; 2], b: [f64; 2]) -> [f64; 2] {
    [a[0] - b[0], a[1] - b[1]]
}

/// `k · a`.
#[inline]
pub(crate) fn scale(a: [f64; 2], k: f64) -> [f64; 2] {
    [a[0] * k, a[1] * k]
}

/// `a + k · b`.
#[inline]
pub(crate) fn axpy(a: [f64; 2], k: f64, b: [f64; 2]) -> [f64; 2] {
    [a[0] + k * b[0], a[1] + k * b[1]]
}

/// Dot product.
#[inline]
pub(crate) fn dot(a: [f64; 2], b: [f64; 2]) -> f64 {
    a[0] * b[0] + a[1] * b[1]
}

/// 2-d cross product `a × b` (z component).
#[inline]
pub(crate) fn cross(a: [f64; 2], b: [f64; 2]) -> f64 {
    a[0] * b[1] - a[1] * b[0]
}

/// Euclidean length.
#[inline]
pub(crate) fn norm(a: [f64; 2]) -> f64 {
    a[0].hypot(a[1])
}

/// Distance between two points.
#[inline]
pub(crate) fn dist(a: [f64; 2], b: [f64; 2]) -> f64 {
    norm(sub(a, b))
}

/// `a / |a|`, or `None` for a (near-)zero vector.
#[inline]
pub(crate) fn unit(a: [f64; 2]) -> Option<[f64; 2]> {
    let n = norm(a);
    (n > 1e-12).then(|| scale(a, 1.0 / n))
}

/// `a` rotated by +90° (`(x, y) → (−y, x)`).
#[inline]
pub(crate) fn perp(a: [f64; 2]) -> [f64; 2] {
    [-a[1], a[0]]
}

/// `a` rotated by `angle` (same convention as [`perp`] for `angle = π/2`).
#[inline]
pub(crate) fn rotate(a: [f64; 2], angle: f64) -> [f64; 2] {
    let (s, c) = angle.sin_cos();
    [c * a[0] - s * a[1], s * a[0] + c * a[1]]
}

/// Unsigned angle between two non-zero vectors, in `[0, π]`.
#[inline]
pub(crate) fn angle_between(a: [f64; 2], b: [f64; 2]) -> f64 {
    cross(a, b).atan2(dot(a, b)).abs()
}

/// Distance from `p` to the segment `a → b`.
pub(crate) fn dist_to_segment(p: [f64; 2], a: [f64; 2], b: [f64; 2]) -> f64 {
    let d = sub(b, a);
    let len2 = dot(d, d);
    let t = if len2 > 0.0 {
        (dot(sub(p, a), d) / len2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    dist(p, axpy(a, t, d))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn basic_identities() {
        let a = [3.0, 4.0];
        assert_eq!(norm(a), 5.0);
        assert_eq!(dot(a, perp(a)), 0.0);
        assert!((angle_between(a, scale(a, -1.0)) - std::f64::consts::PI).abs() < 1e-12);
        let r = rotate([1.0, 0.0], std::f64::consts::FRAC_PI_2);
        assert!((r[0] - perp([1.0, 0.0])[0]).abs() < 1e-12 && (r[1] - 1.0).abs() < 1e-12);
        assert_eq!(dist_to_segment([0.0, 1.0], [-1.0, 0.0], [1.0, 0.0]), 1.0);
        assert_eq!(dist_to_segment([3.0, 0.0], [-1.0, 0.0], [1.0, 0.0]), 2.0);
        assert!(unit([0.0, 0.0]).is_none());
    }
}
