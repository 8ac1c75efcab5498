//! Whether a decision's samples split into two modes: the policy-side figure of the multimodality BID
//! chooses among (the regime study reports the share of such decisions).
//!
//! The points are the N samples' last planned actions (where a chunk's motion ends: two ways around
//! the T part there, while every sample's first action lies near the agent). 2-means, seeded by the
//! two points farthest apart and iterated to a fixed point, splits them in two; the decision is
//! **multimodal** when each group holds at least [`MIN_CLUSTER`] samples and the group means lie at
//! least [`SEPARATION_RATIO`] times the pooled RMS spread of the points about their own group mean
//! *along the line through the two means* apart, and at least [`MIN_SEPARATION_PX`]. Measuring the
//! spread along that line makes the test blind to the cloud's width across it, so an elongated
//! unimodal cloud (samples strung along the motion) is not split. Calibration (20 points,
//! simulated): the ratio of one Gaussian cloud, of any elongation, has median 3.1 and 99th
//! percentile 4.8; two equal Gaussian modes 6 σ apart pass always, 5 σ apart 97 % of the time. A
//! few outliers fail the group size.
//!
//! ```
//! use eval::rollouts::multimodality::is_multimodal;
//! let blob: Vec<[f32; 2]> = (0..20).map(|i| [100.0 + (i % 5) as f32, 200.0 + (i / 5) as f32]).collect();
//! assert!(!is_multimodal(&blob));
//! let two: Vec<[f32; 2]> = blob.iter().enumerate().map(|(i, p)| if i % 2 == 0 { *p } else { [p[0] + 40.0, p[1]] }).collect();
//! assert!(is_multimodal(&two));
//! ```

/// Fewest samples in each of the two groups.
pub const MIN_CLUSTER: usize = 3;
/// Smallest distance between the group means, in pooled RMS spreads along the line through them.
pub const SEPARATION_RATIO: f64 = 5.0;
/// Smallest distance between the group means, pixels.
pub const MIN_SEPARATION_PX: f64 = 4.0;

/// Whether `points` split into two well-separated groups (see the module docs); false for fewer than
/// `2 × MIN_CLUSTER` points.
pub fn is_multimodal(points: &[[f32; 2]]) -> bool {
    let n = points.len();
    if n < 2 * MIN_CLUSTER {
        return false;
    }
    let p = |i: usize| [f64::from(points[i][0]), f64::from(points[i][1])];
    let d2 = |a: [f64; 2], b: [f64; 2]| (a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2);
    // Seeds: the pair farthest apart (first such pair in index order, so ties are deterministic).
    let (mut ia, mut ib, mut best) = (0, 0, -1.0);
    for i in 0..n {
        for j in i + 1..n {
            let d = d2(p(i), p(j));
            if d > best {
                (ia, ib, best) = (i, j, d);
            }
        }
    }
    if best <= 0.0 {
        return false;
    }
    let (mut ca, mut cb) = (p(ia), p(ib));
    let mut assign_b = 0u64; // bit i: point i is in group b (N <= 64 is checked below)
    if n > 64 {
        return false;
    }
    for _ in 0..32 {
        let mut next = 0u64;
        let (mut sa, mut sb, mut na, mut nb) = ([0.0; 2], [0.0; 2], 0usize, 0usize);
        for i in 0..n {
            let q = p(i);
            if d2(q, cb) < d2(q, ca) {
                next |= 1 << i;
                (sb[0], sb[1], nb) = (sb[0] + q[0], sb[1] + q[1], nb + 1);
            } else {
                (sa[0], sa[1], na) = (sa[0] + q[0], sa[1] + q[1], na + 1);
            }
        }
        if na == 0 || nb == 0 {
            return false;
        }
        ca = [sa[0] / na as f64, sa[1] / na as f64];
        cb = [sb[0] / nb as f64, sb[1] / nb as f64];
        if next == assign_b {
            break;
        }
        assign_b = next;
    }
    let nb = assign_b.count_ones() as usize;
    if nb < MIN_CLUSTER || n - nb < MIN_CLUSTER {
        return false;
    }
    let sep = d2(ca, cb).sqrt();
    let axis = [(cb[0] - ca[0]) / sep, (cb[1] - ca[1]) / sep];
    let within: f64 = (0..n)
        .map(|i| {
            let (q, c) = (p(i), if assign_b >> i & 1 == 1 { cb } else { ca });
            ((q[0] - c[0]) * axis[0] + (q[1] - c[1]) * axis[1]).powi(2)
        })
        .sum::<f64>()
        / n as f64;
    sep >= MIN_SEPARATION_PX && sep >= SEPARATION_RATIO * within.sqrt()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A deterministic, roughly Gaussian cloud of `n` points (sums of uniforms from an LCG).
    fn cloud(n: usize, centre: [f32; 2], sd: f32, seed: u64) -> Vec<[f32; 2]> {
        let mut s = seed;
        let mut u = move || {
            s = s
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (s >> 11) as f32 / (1u64 << 53) as f32
        };
        (0..n)
            .map(|_| {
                let g = |u: &mut dyn FnMut() -> f32| (0..12).map(|_| u()).sum::<f32>() - 6.0;
                [centre[0] + sd * g(&mut u), centre[1] + sd * g(&mut u)]
            })
            .collect()
    }

    #[test]
    fn one_gaussian_cloud_is_unimodal_at_any_width() {
        for (k, sd) in [0.5, 3.0, 20.0, 60.0].into_iter().enumerate() {
            assert!(
                !is_multimodal(&cloud(20, [250.0, 250.0], sd, k as u64)),
                "sd {sd}"
            );
            // Strung out five to one along a diagonal.
            let long: Vec<[f32; 2]> = cloud(20, [0.0, 0.0], sd, 10 + k as u64)
                .iter()
                .map(|p| [250.0 + 5.0 * p[0] - p[1], 250.0 + 5.0 * p[0] + p[1]])
                .collect();
            assert!(!is_multimodal(&long), "elongated, sd {sd}");
        }
    }

    #[test]
    fn two_separated_clouds_are_multimodal_and_a_few_outliers_are_not() {
        let mut two = cloud(10, [200.0, 250.0], 3.0, 1);
        two.extend(cloud(10, [260.0, 250.0], 3.0, 2));
        assert!(is_multimodal(&two));
        let mut outliers = cloud(18, [200.0, 250.0], 3.0, 3);
        outliers.extend(cloud(2, [300.0, 250.0], 1.0, 4));
        assert!(!is_multimodal(&outliers));
        // Close modes (4 px apart, 3 px spread) are one.
        let mut close = cloud(10, [200.0, 250.0], 3.0, 5);
        close.extend(cloud(10, [204.0, 250.0], 3.0, 6));
        assert!(!is_multimodal(&close));
    }

    #[test]
    fn identical_points_and_tiny_sets_are_unimodal() {
        assert!(!is_multimodal(&[[1.0, 1.0]; 20]));
        assert!(!is_multimodal(&[[0.0, 0.0], [50.0, 0.0]]));
    }
}
