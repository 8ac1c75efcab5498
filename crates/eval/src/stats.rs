//! Summary statistics for success rates: mean ± std over seeds and a percentile bootstrap interval.
//!
//! The paper reports "mean ± std over three seeds" without saying which std; we use the population
//! standard deviation (`numpy.std`'s default, ddof = 0) and document it in every table. The 95 % interval
//! resamples *episodes* within each seed (stratified bootstrap, deterministic given its seed) and takes
//! the 2.5 / 97.5 percentiles of the mean success.
//!
//! ```
//! let (m, s) = eval::stats::mean_std(&[60.0, 70.0, 80.0]);
//! assert_eq!(m, 70.0);
//! assert!((s - 8.16496580927726).abs() < 1e-12);
//! ```

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// Mean and population standard deviation (ddof = 0); `(NaN, NaN)` for an empty slice.
pub fn mean_std(xs: &[f64]) -> (f64, f64) {
    if xs.is_empty() {
        return (f64::NAN, f64::NAN);
    }
    let n = xs.len() as f64;
    let mean = xs.iter().sum::<f64>() / n;
    let var = xs.iter().map(|x| (x - mean) * (x - mean)).sum::<f64>() / n;
    (mean, var.sqrt())
}

/// 95 % percentile-bootstrap interval of the pooled success rate (in %) of `groups` (one slice of episode
/// outcomes per seed), resampling episodes within each group, `resamples` times, deterministically.
pub fn bootstrap_ci(groups: &[Vec<bool>], resamples: usize, seed: u64) -> (f64, f64) {
    let total: usize = groups.iter().map(Vec::len).sum();
    if total == 0 || resamples == 0 {
        return (f64::NAN, f64::NAN);
    }
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut means = Vec::with_capacity(resamples);
    for _ in 0..resamples {
        let mut hits = 0usize;
        for g in groups.iter().filter(|g| !g.is_empty()) {
            for _ in 0..g.len() {
                hits += usize::from(g[rng.random_range(0..g.len())]);
            }
        }
        means.push(100.0 * hits as f64 / total as f64);
    }
    means.sort_by(f64::total_cmp);
    (percentile(&means, 2.5), percentile(&means, 97.5))
}

/// Linear-interpolated percentile `q` ∈ [0, 100] of sorted data (numpy's default method).
pub fn percentile(sorted: &[f64], q: f64) -> f64 {
    if sorted.is_empty() {
        return f64::NAN;
    }
    let pos = q / 100.0 * (sorted.len() - 1) as f64;
    let lo = pos.floor() as usize;
    let hi = pos.ceil() as usize;
    sorted[lo] + (sorted[hi] - sorted[lo]) * (pos - lo as f64)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn percentile_matches_numpy() {
        // numpy.percentile([1, 2, 3, 4], [0, 25, 50, 90, 100]) = [1, 1.75, 2.5, 3.7, 4]
        let xs = [1.0, 2.0, 3.0, 4.0];
        for (q, want) in [
            (0.0, 1.0),
            (25.0, 1.75),
            (50.0, 2.5),
            (90.0, 3.7),
            (100.0, 4.0),
        ] {
            assert!((percentile(&xs, q) - want).abs() < 1e-12, "q {q}");
        }
    }

    #[test]
    fn bootstrap_interval_brackets_the_rate_and_shrinks_with_data() {
        let small = vec![vec![true, false, true, true, false]; 3];
        let big = vec![[true, false, true, true, false].repeat(20); 3];
        let (lo_s, hi_s) = bootstrap_ci(&small, 2000, 1);
        let (lo_b, hi_b) = bootstrap_ci(&big, 2000, 1);
        assert!(lo_s < 60.0 && 60.0 < hi_s);
        assert!(lo_b < 60.0 && 60.0 < hi_b);
        assert!(hi_b - lo_b < hi_s - lo_s);
        assert_eq!(bootstrap_ci(&big, 500, 9), bootstrap_ci(&big, 500, 9));
        // All-success data has a degenerate interval.
        assert_eq!(bootstrap_ci(&[vec![true; 10]], 100, 0), (100.0, 100.0));
    }
}
