//! Property tests (1,000 cases each) for the laws the paper relies on (§3): TVD is a bounded, symmetric
//! metric on histograms; the weights ρ and histogram masses are normalised; the estimators stay in
//! [0, 1]; σ = tanh(s·TVD) lies in [0, 1) and is monotone.

use proptest::prelude::*;
use tvd::{Chunks, Estimator, Grid, Histogram, decay_weights, sigma, tvd};

fn cfg() -> ProptestConfig {
    ProptestConfig::with_cases(1000)
}

/// Points mostly inside [0, 512]², some outside (edge bins).
fn point() -> impl Strategy<Value = [f32; 2]> {
    [-50.0f32..560.0, -50.0f32..560.0]
}

fn points(max: usize) -> impl Strategy<Value = Vec<[f32; 2]>> {
    prop::collection::vec(point(), 1..max)
}

fn hist(b: usize, pts: &[[f32; 2]]) -> Histogram {
    Histogram::from_points(Grid::pusht(b).unwrap(), pts).unwrap()
}

/// A sample set of `n` chunks of `ph` steps.
fn set(n: std::ops::Range<usize>, ph: usize) -> impl Strategy<Value = (Vec<[f32; 2]>, usize)> {
    n.prop_flat_map(move |n| (prop::collection::vec(point(), n * ph), Just(n)))
}

proptest! {
    #![proptest_config(cfg())]

    #[test]
    fn tvd_is_in_unit_interval(b in 1usize..17, p in points(30), q in points(30)) {
        let (hp, hq) = (hist(b, &p), hist(b, &q));
        let d = hp.tvd(&hq);
        prop_assert!((0.0..=1.0).contains(&d), "{d}");
        // The exact count formula agrees with ½ Σ |P_i − Q_i| on the probability vectors.
        // On rounded probabilities the plain formula may exceed 1 by an ulp; the count formula may not.
        let d2 = tvd(&hp.to_probabilities(), &hq.to_probabilities());
        prop_assert!((0.0..=1.0 + 1e-12).contains(&d2), "{d2}");
        prop_assert!((d - d2).abs() < 1e-12, "{d} vs {d2}");
    }

    #[test]
    fn tvd_is_symmetric(b in 1usize..17, p in points(30), q in points(30)) {
        let (hp, hq) = (hist(b, &p), hist(b, &q));
        prop_assert_eq!(hp.tvd(&hq), hq.tvd(&hp));
        let (pp, pq) = (hp.to_probabilities(), hq.to_probabilities());
        prop_assert_eq!(tvd(&pp, &pq), tvd(&pq, &pp));
    }

    #[test]
    fn tvd_of_identical_distributions_is_zero(b in 1usize..17, p in points(30), reps in 1usize..4) {
        let hp = hist(b, &p);
        prop_assert_eq!(hp.tvd(&hp), 0.0);
        // Same distribution from a different number of points (each point repeated).
        let rep: Vec<[f32; 2]> = p.iter().flat_map(|&x| std::iter::repeat_n(x, reps)).collect();
        prop_assert_eq!(hp.tvd(&hist(b, &rep)), 0.0);
    }

    #[test]
    fn tvd_satisfies_triangle_inequality(
        b in 1usize..17, p in points(20), q in points(20), r in points(20),
    ) {
        let (hp, hq, hr) = (hist(b, &p), hist(b, &q), hist(b, &r));
        prop_assert!(hp.tvd(&hr) <= hp.tvd(&hq) + hq.tvd(&hr) + 1e-12);
    }

    #[test]
    fn histogram_mass_sums_to_one(b in 1usize..17, p in points(60)) {
        let h = hist(b, &p);
        let total: f64 = h.to_probabilities().iter().sum();
        prop_assert!((total - 1.0).abs() < 1e-12, "{total}");
        prop_assert_eq!(h.counts().iter().sum::<u64>(), p.len() as u64);
    }

    #[test]
    fn decay_weights_sum_to_one(gamma in 1e-3f64..=1.0, k in 1usize..12) {
        let mut w = vec![0.0; k];
        decay_weights(gamma, &mut w).unwrap();
        let total: f64 = w.iter().sum();
        prop_assert!((total - 1.0).abs() < 1e-12, "{total}");
        // Non-increasing for γ ≤ 1: earlier terms are emphasised.
        prop_assert!(w.windows(2).all(|x| x[0] >= x[1]));
    }

    #[test]
    fn pairwise_estimate_is_in_unit_interval(
        b in 1usize..17,
        ah in 1usize..=5,
        gamma in 0.05f64..=1.0,
        prev in set(1..12, 5),
        curr in set(1..12, 5),
    ) {
        let mut est = Estimator::new(Grid::pusht(b).unwrap(), gamma).unwrap();
        let prev = Chunks::new(&prev.0, prev.1, 5).unwrap();
        let curr = Chunks::new(&curr.0, curr.1, 5).unwrap();
        let e = est.pairwise(Some(prev), curr, ah).unwrap();
        match e.mean() {
            Some(m) => {
                prop_assert!((0.0..=1.0).contains(&m), "{m}");
                prop_assert_eq!(e.terms().len(), 5 - ah);
                prop_assert!(e.terms().iter().all(|t| (0.0..=1.0).contains(t)));
            }
            None => prop_assert_eq!(ah, 5),
        }
    }

    #[test]
    fn window_estimate_is_in_unit_interval(
        b in 1usize..17,
        window in 1usize..6,
        gamma in 0.05f64..=1.0,
        sets in prop::collection::vec(set(1..8, 5), 1..6),
        curr in set(1..8, 5),
    ) {
        let mut est = Estimator::new(Grid::pusht(b).unwrap(), gamma).unwrap();
        let past: Vec<Chunks> = sets.iter().map(|(d, n)| Chunks::new(d, *n, 5).unwrap()).collect();
        let curr = Chunks::new(&curr.0, curr.1, 5).unwrap();
        let e = est.sliding_window(past.as_slice(), curr, window).unwrap();
        let m = e.mean().expect("at least one past set and PH > 1");
        prop_assert!((0.0..=1.0).contains(&m), "{m}");
        prop_assert_eq!(e.terms().len(), window.min(4).min(past.len()));
    }

    #[test]
    fn sigma_is_in_unit_interval(s in 0.0f64..10.0, t in 0.0f64..=1.0) {
        let x = sigma(s, t);
        prop_assert!((0.0..1.0).contains(&x), "{x}");
    }

    #[test]
    fn sigma_is_monotone(s in 0.0f64..10.0, ds in 0.0f64..5.0, t in 0.0f64..=1.0, dt in 0.0f64..=1.0) {
        let t2 = (t + dt).min(1.0);
        prop_assert!(sigma(s, t) <= sigma(s, t2));
        prop_assert!(sigma(s, t) <= sigma(s + ds, t));
    }
}
