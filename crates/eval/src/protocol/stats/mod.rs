//! Summary statistics for success rates: spread over seeds, bootstrap intervals, paired tests, power.
//!
//! * [`mean_std`] (population std, ddof = 0) and [`mean_sample_std`] (sample std, ddof = 1). The paper's
//!   "± std over three seeds" is the **sample** std: enumerating every triple of per-seed rates of 50
//!   episodes (steps of 2 %) with the reported mean, 10 of its 15 Table 1 cells are reproduced exactly
//!   by ddof = 1 and none by ddof = 0. Tables should use ddof = 1 and say so.
//! * [`bootstrap_ci`]: 95 % percentile-bootstrap interval of a pooled success rate, resampling *episodes*
//!   within each seed (stratified).
//! * [`paired_bootstrap_ci`]: 95 % percentile-bootstrap interval of the difference of two success rates
//!   measured on the same start states, resampling the *pairs* (start states) within each seed, so the
//!   correlation between the two selectors' outcomes on one start state is kept.
//! * [`mcnemar_exact`]: exact McNemar p-value on the discordant pairs, the two-sided binomial test of
//!   statsmodels' `mcnemar(table, exact=True)`: `p = min(1, 2·P[X ≤ min(b, c)])`, X ~ Bin(b + c, ½).
//! * [`mde_paired`]: minimum detectable difference of a paired binary design (see below).
//!
//! **Minimum detectable difference.** For n pairs with discordant-pair rate ψ = (b + c)/n, the
//! sample-size formula for McNemar's test of Connor (1987, *Biometrics* 43:207–211) is
//! `n = [z_{1−α/2}·√ψ + z_{1−β}·√(ψ − δ²)]² / δ²`, δ = p₁₀ − p₀₁ the true difference of success rates.
//! [`mde_paired`] inverts it for δ (it is increasing in δ on [0, ψ]; solved by bisection): the smallest
//! difference that a two-sided level-α test detects with probability 1 − β. Reported for α = 0.05 and
//! power 0.8 in percentage points. By simulation (numpy, 40 000 replicates) the rule "95 % paired CI
//! excludes 0" has power 0.80–0.83 at this δ for (n, ψ) ∈ {(600, 0.2), (300, 0.1), (150, 0.3)}; the exact
//! McNemar test, being conservative, has 0.76–0.78. ψ is estimated from the data; with no discordant
//! pair ψ would be 0, so ψ is floored at 3/n, the rule-of-three 95 % upper bound of a zero count: the MDE
//! never claims a resolution the data cannot support.
//!
//! Every bootstrap is deterministic: a `ChaCha8Rng` seeded from the caller's seed.
//!
//! ```
//! let (m, s) = eval::protocol::stats::mean_std(&[60.0, 70.0, 80.0]);
//! assert_eq!(m, 70.0);
//! assert!((s - 8.16496580927726).abs() < 1e-12);
//! let (_, s1) = eval::protocol::stats::mean_sample_std(&[60.0, 70.0, 80.0]);
//! assert!((s1 - 10.0).abs() < 1e-12);
//! // 3 vs 10 discordant pairs: p = 0.0923 (statsmodels).
//! assert!((eval::protocol::stats::mcnemar_exact(3, 10) - 0.09228515625).abs() < 1e-12);
//! ```

mod mcnemar;

pub use mcnemar::{mcnemar_exact, mde_paired, normal_quantile};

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

/// Mean and sample standard deviation (ddof = 1, `numpy.std(xs, ddof=1)`), the paper's "± std over
/// seeds"; the std is NaN for fewer than two values (as numpy's), both are NaN for an empty slice.
pub fn mean_sample_std(xs: &[f64]) -> (f64, f64) {
    if xs.is_empty() {
        return (f64::NAN, f64::NAN);
    }
    let n = xs.len() as f64;
    let mean = xs.iter().sum::<f64>() / n;
    if xs.len() < 2 {
        return (mean, f64::NAN);
    }
    let ss = xs.iter().map(|x| (x - mean) * (x - mean)).sum::<f64>();
    (mean, (ss / (n - 1.0)).sqrt())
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

/// 95 % percentile-bootstrap interval of `rate(a) − rate(b)` in percentage points, for pairs
/// `(a succeeded, b succeeded)` on the same start state, one slice of pairs per seed. Each resample
/// draws, within every seed, as many pairs as it has, with replacement (a start state keeps both
/// outcomes). `(NaN, NaN)` without pairs or resamples. Deterministic given `seed`.
pub fn paired_bootstrap_ci(
    groups: &[Vec<(bool, bool)>],
    resamples: usize,
    seed: u64,
) -> (f64, f64) {
    let total: usize = groups.iter().map(Vec::len).sum();
    if total == 0 || resamples == 0 {
        return (f64::NAN, f64::NAN);
    }
    // Per pair: +1 when only a succeeded, −1 when only b did, 0 when they agree.
    let diffs: Vec<Vec<i32>> = groups
        .iter()
        .filter(|g| !g.is_empty())
        .map(|g| {
            g.iter()
                .map(|&(a, b)| i32::from(a) - i32::from(b))
                .collect()
        })
        .collect();
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut means = Vec::with_capacity(resamples);
    for _ in 0..resamples {
        let mut sum = 0i64;
        for g in &diffs {
            for _ in 0..g.len() {
                sum += i64::from(g[rng.random_range(0..g.len())]);
            }
        }
        means.push(100.0 * sum as f64 / total as f64);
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
    fn sample_std_matches_numpy_ddof1() {
        // numpy 2.4.6:
        //   for xs in ([60,70,80], [56.0,62.0,48.0], [0.5,0.25], [44.2,54.4,50.0,47.6]):
        //       print(np.mean(xs), np.std(xs, ddof=1))
        for (xs, mean, std) in [
            (&[60.0, 70.0, 80.0][..], 70.0, 10.0),
            (
                &[56.0, 62.0, 48.0][..],
                55.333333333333336,
                7.023769168568493,
            ),
            (&[0.5, 0.25][..], 0.375, 0.1767766952966369),
            (&[44.2, 54.4, 50.0, 47.6][..], 49.05, 4.287578959428423),
        ] {
            let (m, s) = mean_sample_std(xs);
            assert!(
                (m - mean).abs() < 1e-12 && (s - std).abs() < 1e-12,
                "{xs:?}"
            );
            // ddof = 1 is wider than ddof = 0 by √(n / (n − 1)).
            let n = xs.len() as f64;
            assert!((s / mean_std(xs).1 - (n / (n - 1.0)).sqrt()).abs() < 1e-12);
        }
        let (m, s) = mean_sample_std(&[42.0]);
        assert_eq!(m, 42.0);
        assert!(s.is_nan());
        assert!(mean_sample_std(&[]).0.is_nan());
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

    /// 3 seeds, each with 30 pairs where only `a` succeeds and 17 where only `b` does.
    fn discordant_30_17() -> Vec<Vec<(bool, bool)>> {
        (0..3)
            .map(|_| {
                let mut g = vec![(true, false); 30];
                g.extend(vec![(false, true); 17]);
                g
            })
            .collect()
    }

    #[test]
    fn paired_interval_matches_the_normal_approximation() {
        // 600 pairs, 90 (a only) vs 50 (b only), spread evenly over 3 seeds of 200:
        // numpy: d = (90 − 50)/600, ψ = 140/600, se = sqrt((ψ − d²)/600);
        //   100·(d, d − 1.96 se, d + 1.96 se) = (6.667, 2.838, 10.495).
        let mut groups = Vec::new();
        for s in 0..3 {
            let mut g = vec![(true, false); 30];
            g.extend(vec![(false, true); [17, 17, 16][s]]);
            g.extend(vec![(true, true); 60]);
            g.resize(200, (false, false));
            groups.push(g);
        }
        let (lo, hi) = paired_bootstrap_ci(&groups, 4000, 7);
        assert!((lo - 2.838).abs() < 0.5, "lo {lo}");
        assert!((hi - 10.495).abs() < 0.5, "hi {hi}");
        assert_eq!(paired_bootstrap_ci(&groups, 4000, 7), (lo, hi));
    }

    #[test]
    fn paired_interval_is_narrower_than_unpaired_when_outcomes_agree() {
        // Two selectors that agree on most start states: the paired interval of the difference is much
        // narrower than what the two marginal intervals would suggest.
        let groups = discordant_30_17();
        let mut agree = groups.clone();
        for g in &mut agree {
            g.extend(vec![(true, true); 100]);
            g.extend(vec![(false, false); 100]);
        }
        let (lo, hi) = paired_bootstrap_ci(&agree, 2000, 3);
        let a: Vec<Vec<bool>> = agree
            .iter()
            .map(|g| g.iter().map(|p| p.0).collect())
            .collect();
        let b: Vec<Vec<bool>> = agree
            .iter()
            .map(|g| g.iter().map(|p| p.1).collect())
            .collect();
        let (alo, ahi) = bootstrap_ci(&a, 2000, 3);
        let (blo, bhi) = bootstrap_ci(&b, 2000, 3);
        let unpaired_half = ((ahi - alo).powi(2) + (bhi - blo).powi(2)).sqrt() / 2.0;
        assert!(
            (hi - lo) / 2.0 < 0.8 * unpaired_half,
            "{lo} {hi} vs ±{unpaired_half}"
        );
        // Identical outcomes: the difference is exactly 0 in every resample.
        let same = vec![vec![(true, true), (false, false), (true, true)]; 2];
        assert_eq!(paired_bootstrap_ci(&same, 100, 0), (0.0, 0.0));
        assert!(paired_bootstrap_ci(&[], 100, 0).0.is_nan());
    }
}
