//! Paired binary outcomes: the exact McNemar test, normal quantiles, and the minimum detectable difference.

/// Exact two-sided McNemar p-value for `b` pairs where only the first selector succeeded and `c` where
/// only the second did: `min(1, 2·P[X ≤ min(b, c)])` with X ~ Bin(b + c, ½), as statsmodels'
/// `mcnemar(table, exact=True)`. 1 when there is no discordant pair.
pub fn mcnemar_exact(b: usize, c: usize) -> f64 {
    let n = b + c;
    if n == 0 {
        return 1.0;
    }
    let k = b.min(c);
    // ln of Bin(n, ½) pmf at i = 0..=k; k ≤ n/2 so the terms increase and the last is the largest.
    let mut ln_pmf = Vec::with_capacity(k + 1);
    let mut ln_choose = 0.0f64;
    let ln_half_n = -(n as f64) * std::f64::consts::LN_2;
    for i in 0..=k {
        if i > 0 {
            ln_choose += ((n - i + 1) as f64).ln() - (i as f64).ln();
        }
        ln_pmf.push(ln_choose + ln_half_n);
    }
    let top = ln_pmf[k];
    let rel: f64 = ln_pmf.iter().map(|l| (l - top).exp()).sum();
    (2.0 * (top + rel.ln()).exp()).min(1.0)
}

/// Quantile of the standard normal distribution at `p` ∈ (0, 1) (`scipy.stats.norm.ppf`), by Acklam's
/// rational approximation (relative error < 1.2e-9). NaN outside (0, 1).
pub fn normal_quantile(p: f64) -> f64 {
    const A: [f64; 6] = [
        -3.969_683_028_665_376e1,
        2.209_460_984_245_205e2,
        -2.759_285_104_469_687e2,
        1.383_577_518_672_69e2,
        -3.066_479_806_614_716e1,
        2.506_628_277_459_239,
    ];
    const B: [f64; 5] = [
        -5.447_609_879_822_406e1,
        1.615_858_368_580_409e2,
        -1.556_989_798_598_866e2,
        6.680_131_188_771_972e1,
        -1.328_068_155_288_572e1,
    ];
    const C: [f64; 6] = [
        -7.784_894_002_430_293e-3,
        -3.223_964_580_411_365e-1,
        -2.400_758_277_161_838,
        -2.549_732_539_343_734,
        4.374_664_141_464_968,
        2.938_163_982_698_783,
    ];
    const D: [f64; 4] = [
        7.784_695_709_041_462e-3,
        3.224_671_290_700_398e-1,
        2.445_134_137_142_996,
        3.754_408_661_907_416,
    ];
    const P_LOW: f64 = 0.02425;
    if !(p > 0.0 && p < 1.0) {
        return f64::NAN;
    }
    let tail = |q: f64| {
        let r = (-2.0 * q.ln()).sqrt();
        (((((C[0] * r + C[1]) * r + C[2]) * r + C[3]) * r + C[4]) * r + C[5])
            / ((((D[0] * r + D[1]) * r + D[2]) * r + D[3]) * r + 1.0)
    };
    if p < P_LOW {
        tail(p)
    } else if p > 1.0 - P_LOW {
        -tail(1.0 - p)
    } else {
        let q = p - 0.5;
        let r = q * q;
        (((((A[0] * r + A[1]) * r + A[2]) * r + A[3]) * r + A[4]) * r + A[5]) * q
            / (((((B[0] * r + B[1]) * r + B[2]) * r + B[3]) * r + B[4]) * r + 1.0)
    }
}

/// Minimum detectable difference of success rates (as a fraction, 0.05 = 5 points) for `n` paired
/// episodes of which `discordant` had different outcomes, at two-sided level `alpha` and `power`
/// ∈ (0.5, 1): the δ solving Connor's (1987) `√n·δ = z_{1−α/2}·√ψ + z_{power}·√(ψ − δ²)`, with
/// ψ = max(discordant, 3)/n capped at 1 (the floor is the rule-of-three bound of a zero count; module
/// docs of [`crate::protocol::stats`]). `None` when even δ = ψ (every discordant pair one way) is not detectable
/// at this n, or when an argument is out of range (n = 0, alpha ∉ (0, 1), power ∉ (0.5, 1)).
pub fn mde_paired(n: usize, discordant: usize, alpha: f64, power: f64) -> Option<f64> {
    if n == 0 || !(alpha > 0.0 && alpha < 1.0) || !(power > 0.5 && power < 1.0) {
        return None;
    }
    let psi = (discordant.max(3) as f64 / n as f64).min(1.0);
    let za = normal_quantile(1.0 - alpha / 2.0);
    let zb = normal_quantile(power);
    let sqrt_n = (n as f64).sqrt();
    // Increasing in δ on [0, ψ]: √n·δ grows and −z_b·√(ψ − δ²) grows (z_b > 0).
    let f = |d: f64| sqrt_n * d - za * psi.sqrt() - zb * (psi - d * d).max(0.0).sqrt();
    if f(psi) < 0.0 {
        return None;
    }
    let (mut lo, mut hi) = (0.0, psi);
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if f(mid) < 0.0 {
            lo = mid;
        } else {
            hi = mid;
        }
        if hi - lo < 1e-15 {
            break;
        }
    }
    Some(0.5 * (lo + hi))
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{RngExt, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    #[test]
    fn mcnemar_matches_statsmodels() {
        // statsmodels 0.15.0, scipy 1.17.1:
        //   from statsmodels.stats.contingency_tables import mcnemar
        //   for b, c in [...]: print(mcnemar([[5, b], [c, 5]], exact=True).pvalue)
        for (b, c, want) in [
            (0, 0, 1.0),
            (1, 0, 1.0),
            (3, 10, 0.09228515625),
            (12, 25, 0.04703102743951604),
            (50, 80, 0.010694055123829345),
            (0, 30, 1.862645149230957e-09),
            (200, 260, 0.0058839224731039984),
            (7, 7, 1.0),
            (600, 640, 0.26805950270208656),
            (1000, 1100, 0.03072070786424249),
        ] {
            let p = mcnemar_exact(b, c);
            assert!(
                (p - want).abs() <= 1e-10 * want,
                "b {b} c {c}: {p} vs {want}"
            );
            assert_eq!(p, mcnemar_exact(c, b), "symmetric");
        }
    }

    #[test]
    fn normal_quantile_matches_scipy() {
        // scipy 1.17.1: scipy.stats.norm.ppf(q)
        for (q, want) in [
            (0.975, 1.959963984540054),
            (0.8, 0.8416212335729143),
            (0.5, 0.0),
            (1e-6, -4.753424308822899),
            (0.02, -2.053748910631823),
            (0.999999, 4.753424308817087),
        ] {
            let z = normal_quantile(q);
            assert!((z - want).abs() < 1e-8, "q {q}: {z} vs {want}");
        }
        assert!(normal_quantile(0.0).is_nan() && normal_quantile(1.0).is_nan());
    }

    #[test]
    fn mde_matches_scipy_root_of_connors_equation() {
        // scipy 1.17.1:
        //   za, zb = norm.ppf(0.975), norm.ppf(0.8)
        //   f = lambda d: sqrt(n)*d - za*sqrt(psi) - zb*sqrt(psi - d*d)
        //   brentq(f, 0, psi, xtol=1e-14)   (None if f(psi) < 0)
        for (n, psi, want) in [
            (600, 0.2, Some(0.0510492762831693)),
            (600, 0.05, Some(0.02552463814158528)),
            (150, 0.3, Some(0.12430853132643781)),
            (300, 0.1, Some(0.05094896979822093)),
            (1800, 0.25, Some(0.032995378203410905)),
            (5, 0.2, None),
            (100, 1.0, Some(0.27686844212772915)),
        ] {
            let discordant = (psi * n as f64).round() as usize;
            let got = mde_paired(n, discordant, 0.05, 0.8);
            match (got, want) {
                (Some(g), Some(w)) => assert!((g - w).abs() < 1e-8, "n {n} ψ {psi}: {g} vs {w}"),
                (None, None) => {}
                _ => panic!("n {n} ψ {psi}: {got:?} vs {want:?}"),
            }
        }
        // More episodes detect smaller differences; zero discordance is floored at 3 pairs.
        assert!(mde_paired(1200, 240, 0.05, 0.8) < mde_paired(600, 120, 0.05, 0.8));
        assert_eq!(mde_paired(600, 0, 0.05, 0.8), mde_paired(600, 3, 0.05, 0.8));
        assert_eq!(mde_paired(0, 0, 0.05, 0.8), None);
        assert_eq!(mde_paired(100, 10, 0.05, 0.4), None);
    }

    #[test]
    fn ci_rule_has_80_percent_power_at_the_mde() {
        // Simulated paired designs at δ = MDE: the rule "95 % normal CI of the paired difference excludes 0"
        // (what the bootstrap interval approximates) rejects in ≈ 80 % of replicates (numpy gave 0.804 for
        // n = 600, ψ = 0.2 with 40 000 replicates), and the exact McNemar test, conservative, slightly less
        // (numpy: 0.779).
        let (n, discordant) = (600usize, 120usize);
        let psi = discordant as f64 / n as f64;
        let d = mde_paired(n, discordant, 0.05, 0.8).unwrap();
        let (p10, p01) = ((psi + d) / 2.0, (psi - d) / 2.0);
        let mut rng = ChaCha8Rng::seed_from_u64(2024);
        let reps = 4000;
        let (mut ci_hits, mut exact_hits) = (0usize, 0usize);
        let z = normal_quantile(0.975);
        for _ in 0..reps {
            let (mut b, mut c) = (0usize, 0usize);
            for _ in 0..n {
                let u: f64 = rng.random();
                if u < p10 {
                    b += 1;
                } else if u < p10 + p01 {
                    c += 1;
                }
            }
            let dh = (b as f64 - c as f64) / n as f64;
            let ph = (b + c) as f64 / n as f64;
            let se = ((ph - dh * dh).max(0.0) / n as f64).sqrt();
            ci_hits += usize::from(dh.abs() > z * se);
            exact_hits += usize::from(mcnemar_exact(b, c) < 0.05);
        }
        let ci_power = ci_hits as f64 / reps as f64;
        let exact_power = exact_hits as f64 / reps as f64;
        // Monte-Carlo sd ≈ 0.0063 at 4000 replicates.
        assert!((ci_power - 0.80).abs() < 0.03, "CI power {ci_power}");
        assert!(
            (exact_power - 0.78).abs() < 0.03,
            "exact power {exact_power}"
        );
        assert!(exact_power <= ci_power);
    }
}
